"""ROS 2 messages to the tracker's measurements and back, with no rclpy: the conversions a ROS 2 node makes.

A node (or a recorded bag) hands the tracker (:func:`wmr_gym.runtime.load_tracker`) what its sensors publish:

* :func:`measurement_of_odometry`: ``nav_msgs/Odometry`` to its stamp, the pose [x, y, theta] (the yaw of the
  orientation quaternion, REP 103) and the body speeds [V, omega] (the twist's linear x and angular z, in
  base_link, REP 105);
* :func:`wheel_speeds_of_joint_states`: ``sensor_msgs/JointState`` to [omega_L, omega_R], picked by joint name
  in the gains file's wheel order;
* :func:`effort_message` and :func:`twist_message`: a command to ``std_msgs/Float64MultiArray`` (ros2_control's
  ``effort_controllers/JointGroupEffortController``) or ``geometry_msgs/Twist`` (``cmd_vel``).

The message classes come from a typestore: rosbags' (``rosbags.typesys.get_typestore``), which carries the real
ROS 2 definitions, or any object with the same fields (rclpy's own messages have them). A NaN, an inf, a missing
joint or a stamp that goes back is a ``ValueError``, which a node turns into a zero command.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "effort_message",
    "measurement_of_odometry",
    "pose_stamped",
    "quaternion_of_yaw",
    "stamp_of_seconds",
    "seconds_of_stamp",
    "twist_message",
    "wheel_speeds_of_joint_states",
    "yaw_of_quaternion",
]


def yaw_of_quaternion(x: float, y: float, z: float, w: float) -> float:
    """The yaw (rad, counter-clockwise about z) of a unit quaternion: atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_of_yaw(theta: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``theta`` about z."""
    return 0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta)


def seconds_of_stamp(stamp) -> float:
    """A ``builtin_interfaces/Time``'s seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def stamp_of_seconds(t: float, types):
    """A ``builtin_interfaces/Time`` of ``t`` seconds (``types``: a typestore's ``types`` mapping)."""
    ns = int(round(float(t) * 1e9))
    return types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _finite(values, what: str) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} is not finite: {a.tolist()}")
    return a


def measurement_of_odometry(msg) -> tuple[float, np.ndarray, np.ndarray]:
    """(stamp seconds, pose [x, y, theta], velocity [V, omega]) of a ``nav_msgs/Odometry``."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    pose = _finite([p.x, p.y, yaw_of_quaternion(q.x, q.y, q.z, q.w)], "odometry pose")
    tw = msg.twist.twist
    velocity = _finite([tw.linear.x, tw.angular.z], "odometry twist")
    return seconds_of_stamp(msg.header.stamp), pose, velocity


def wheel_speeds_of_joint_states(msg, joints: tuple[str, str]) -> np.ndarray:
    """[omega_L, omega_R] (rad/s) of a ``sensor_msgs/JointState``, by the names of the left and right wheel joints."""
    names = list(msg.name)
    missing = [j for j in joints if j not in names]
    if missing:
        raise ValueError(f"joint states name no {missing}; they name {names}")
    velocity = np.asarray(msg.velocity, dtype=float)
    if velocity.size != len(names):
        raise ValueError(f"joint states carry {velocity.size} velocities for {len(names)} joints")
    return _finite([velocity[names.index(j)] for j in joints], "wheel speeds")


def effort_message(torque, types):
    """A ``std_msgs/Float64MultiArray`` of the wheel torques [tau_L, tau_R] (N m), for a JointGroupEffortController
    whose joints are listed left, right."""
    layout = types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return types["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.asarray(torque, dtype=np.float64))


def pose_stamped(t: float, pose, frame: str, types):
    """A ``geometry_msgs/PoseStamped`` of [x, y, theta] at ``t`` s in ``frame``."""
    qx, qy, qz, qw = quaternion_of_yaw(float(pose[2]))
    return types["geometry_msgs/msg/PoseStamped"](
        header=types["std_msgs/msg/Header"](stamp=stamp_of_seconds(t, types), frame_id=frame),
        pose=types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](x=float(pose[0]), y=float(pose[1]), z=0.0),
            orientation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )


def twist_message(v: float, omega: float, types):
    """A ``geometry_msgs/Twist`` of the body speeds (m/s, rad/s), for ``cmd_vel``."""
    vec = types["geometry_msgs/msg/Vector3"]
    return types["geometry_msgs/msg/Twist"](
        linear=vec(x=float(v), y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=float(omega))
    )
