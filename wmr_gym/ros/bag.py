"""A simulated run as a rosbag2 (MCAP), and the odometry of a recorded one, through the ``rosbags`` library.

:func:`write_run` writes one run's traces (:class:`wmr_gym.Traces`, one run) with stamps in simulated time
from 0, one message a control period on each topic:

* ``/odom`` (``nav_msgs/Odometry``, odom -> base_link: the pose and the body speeds);
* ``/reference_pose`` (``geometry_msgs/PoseStamped``, the reference sample of the same stamp);
* ``/reference_path`` (``nav_msgs/Path``, once, at t = 0: every reference sample);
* ``/wheel_efforts`` (``std_msgs/Float64MultiArray``, [tau_L, tau_R] as applied, N m);
* ``/control_input`` (``std_msgs/Float64MultiArray``, the model's whole input [F_L, F_R, tau_L, tau_R] as applied,
  eq. 22's four, which the simulator's effort term weighs);
* ``/joint_states`` (``sensor_msgs/JointState``, the wheels' speeds and efforts, by joint name);
* ``/tf`` (``tf2_msgs/TFMessage``, odom -> base_link).

Foxglove, PlotJuggler and rviz2 open it as it is. :func:`read_odometry` reads a bag's odometry topic back
(stamps and poses), refusing a bag without it (with the topics it has) or with another type on it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wmr_gym.ros.messages import measurement_of_odometry, quaternion_of_yaw, seconds_of_stamp, stamp_of_seconds

__all__ = ["TOPICS", "first_stamp", "read_efforts", "read_reference", "read_odometry", "typestore", "write_run"]

#: The topics :func:`write_run` writes, with their types.
TOPICS = {
    "/odom": "nav_msgs/msg/Odometry",
    "/reference_pose": "geometry_msgs/msg/PoseStamped",
    "/reference_path": "nav_msgs/msg/Path",
    "/wheel_efforts": "std_msgs/msg/Float64MultiArray",
    "/control_input": "std_msgs/msg/Float64MultiArray",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/tf": "tf2_msgs/msg/TFMessage",
}


def typestore():
    """rosbags' typestore of ROS 2 Humble's message types (ImportError naming the extra if rosbags is missing)."""
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:  # pragma: no cover - the ros extra is missing
        raise ImportError("rosbag2 files need the rosbags library: pip install -e '.[ros]'") from exc
    return get_typestore(Stores.ROS2_HUMBLE)


class _Messages:
    """The messages of one sample, built from a typestore's types."""

    def __init__(self, store, frame: str, child: str, joints: tuple[str, str]) -> None:
        self.t, self.frame, self.child, self.joints = store.types, frame, child, joints

    def header(self, stamp, frame=None):
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame or self.frame)

    def pose(self, x, y, theta):
        qx, qy, qz, qw = quaternion_of_yaw(theta)
        return self.t["geometry_msgs/msg/Pose"](
            position=self.t["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
            orientation=self.t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def odometry(self, stamp, pose, velocity):
        vec = self.t["geometry_msgs/msg/Vector3"]
        twist = self.t["geometry_msgs/msg/Twist"](
            linear=vec(x=float(velocity[0]), y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=float(velocity[1]))
        )
        zeros = np.zeros(36)
        return self.t["nav_msgs/msg/Odometry"](
            header=self.header(stamp),
            child_frame_id=self.child,
            pose=self.t["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(*pose), covariance=zeros),
            twist=self.t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=zeros),
        )

    def stamped(self, stamp, pose):
        return self.t["geometry_msgs/msg/PoseStamped"](header=self.header(stamp), pose=self.pose(*pose))

    def tf(self, stamp, pose):
        qx, qy, qz, qw = quaternion_of_yaw(pose[2])
        transform = self.t["geometry_msgs/msg/Transform"](
            translation=self.t["geometry_msgs/msg/Vector3"](x=float(pose[0]), y=float(pose[1]), z=0.0),
            rotation=self.t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )
        ts = self.t["geometry_msgs/msg/TransformStamped"](
            header=self.header(stamp), child_frame_id=self.child, transform=transform
        )
        return self.t["tf2_msgs/msg/TFMessage"](transforms=[ts])

    def joint_states(self, stamp, speeds, torques):
        return self.t["sensor_msgs/msg/JointState"](
            header=self.header(stamp, ""),
            name=list(self.joints),
            position=np.zeros(2),
            velocity=np.asarray(speeds, dtype=np.float64),
            effort=np.asarray(torques, dtype=np.float64),
        )

    def efforts(self, torques):
        layout = self.t["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
        return self.t["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.asarray(torques, dtype=np.float64))


def write_run(
    path: str | Path,
    traces,
    *,
    frame: str = "odom",
    child: str = "base_link",
    joints: tuple[str, str] = ("left_wheel_joint", "right_wheel_joint"),
) -> Path:
    """Write one run's traces (``traces.pose`` (1, T, 3) etc.) as a rosbag2 folder in MCAP (module docstring)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = Path(path)
    store = typestore()
    m = _Messages(store, frame, child, joints)
    ref = traces.reference if traces.reference.ndim == 2 else traces.reference[0]
    pose, state, torques = traces.pose[0], traces.state[0], traces.torques[0]
    inputs = np.concatenate([traces.forces[0], torques], axis=1)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = {topic: writer.add_connection(topic, msgtype, typestore=store) for topic, msgtype in TOPICS.items()}

        def put(topic, t, msg):
            writer.write(conn[topic], int(round(t * 1e9)), store.serialize_cdr(msg, TOPICS[topic]))

        stamp0 = stamp_of_seconds(0.0, store.types)
        path_msg = store.types["nav_msgs/msg/Path"](
            header=m.header(stamp0),
            poses=[
                m.stamped(stamp_of_seconds(t, store.types), r[:3]) for t, r in zip(traces.t, ref, strict=True)
            ],  # fmt: skip
        )
        put("/reference_path", 0.0, path_msg)
        for k, t in enumerate(traces.t):
            stamp = stamp_of_seconds(t, store.types)
            put("/odom", t, m.odometry(stamp, pose[k], state[k, :2]))
            put("/reference_pose", t, m.stamped(stamp, ref[k, :3]))
            put("/wheel_efforts", t, m.efforts(torques[k]))
            put("/control_input", t, m.efforts(inputs[k]))
            put("/joint_states", t, m.joint_states(stamp, state[k, 2:4], torques[k]))
            put("/tf", t, m.tf(stamp, pose[k]))
    return path


def _connections(reader, path, topic: str, msgtype: str):
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        have = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
        raise ValueError(f"{path}: no topic {topic!r}; the bag has {have}")
    wrong = [c.msgtype for c in conns if c.msgtype != msgtype]
    if wrong:
        raise ValueError(f"{path}: {topic} carries {wrong[0]}, not {msgtype}")
    return conns


def read_odometry(path: str | Path, topic: str = "/odom", *, twist: bool = False):
    """(stamps (n,), poses (n, 3)) of a bag's ``nav_msgs/Odometry`` topic, in the order recorded, and the body
    speeds (n, 2) [V, omega] too with ``twist``; ValueError for a bag without the topic (naming those it has) or
    with another type on it."""
    from rosbags.highlevel import AnyReader

    store = typestore()
    stamps, poses, speeds = [], [], []
    with AnyReader([Path(path)], default_typestore=store) as reader:
        conns = _connections(reader, path, topic, "nav_msgs/msg/Odometry")
        for conn, _, raw in reader.messages(connections=conns):
            t, pose, velocity = measurement_of_odometry(reader.deserialize(raw, conn.msgtype))
            stamps.append(t)
            poses.append(pose)
            speeds.append(velocity)
    out = (np.array(stamps), np.array(poses).reshape(-1, 3))
    return (*out, np.array(speeds).reshape(-1, 2)) if twist else out


def read_reference(path: str | Path, topic: str = "/reference_pose") -> tuple[np.ndarray, np.ndarray]:
    """(stamps (n,), poses (n, 3)) of a bag's ``geometry_msgs/PoseStamped`` topic (the reference it tracked)."""
    from rosbags.highlevel import AnyReader

    from wmr_gym.ros.messages import yaw_of_quaternion

    stamps, poses = [], []
    with AnyReader([Path(path)], default_typestore=typestore()) as reader:
        conns = _connections(reader, path, topic, "geometry_msgs/msg/PoseStamped")
        for c, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, c.msgtype)
            q = msg.pose.orientation
            stamps.append(seconds_of_stamp(msg.header.stamp))
            poses.append([msg.pose.position.x, msg.pose.position.y, yaw_of_quaternion(q.x, q.y, q.z, q.w)])
    return np.array(stamps), np.array(poses).reshape(-1, 3)


def first_stamp(path: str | Path, topic: str = "/reference_pose") -> float | None:
    """The header stamp (s) of a bag's first ``geometry_msgs/PoseStamped`` on ``topic``; None without the topic."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)], default_typestore=typestore()) as reader:
        if topic not in {c.topic for c in reader.connections}:
            return None
        conns = _connections(reader, path, topic, "geometry_msgs/msg/PoseStamped")
        for c, _, raw in reader.messages(connections=conns):
            return seconds_of_stamp(reader.deserialize(raw, c.msgtype).header.stamp)
    return None


def read_efforts(path: str | Path, topic: str = "/wheel_efforts", width: int = 2):
    """(times (m,), rows (m, ``width``)) of a bag's ``std_msgs/Float64MultiArray`` topic (the wheel efforts
    [tau_L, tau_R]; ``/control_input`` with width 4), the times those the bag logged; None without the topic."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)], default_typestore=typestore()) as reader:
        if topic not in {c.topic for c in reader.connections}:
            return None
        conns = _connections(reader, path, topic, "std_msgs/msg/Float64MultiArray")
        times, rows = [], []
        for c, t, raw in reader.messages(connections=conns):
            times.append(t * 1e-9)
            rows.append(np.asarray(reader.deserialize(raw, c.msgtype).data, dtype=float)[:width])
    return np.array(times), np.array(rows).reshape(-1, width)
