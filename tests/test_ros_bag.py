"""ROS 2 messages and rosbag2 files on the real ROS 2 message types of the ``rosbags`` library (no ROS 2 here).

What these tests do not run: rclpy, a ROS 2 node or a ROS 2 graph. They hold the conversions such a node makes
and the bags it would record to the simulator's numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rosbags")

from wmr_gym import PathTask, make_problem  # noqa: E402
from wmr_gym.ros.bag import TOPICS, read_odometry, typestore, write_run  # noqa: E402
from wmr_gym.ros.messages import (  # noqa: E402
    effort_message,
    measurement_of_odometry,
    quaternion_of_yaw,
    twist_message,
    wheel_speeds_of_joint_states,
    yaw_of_quaternion,
)

ROBOT = {"wheel_radius": 0.08, "track_width": 0.4, "mass": 12.0, "inertia": 0.4, "friction": 0.05}


def _run():
    task = PathTask([[0, 0], [0.8, 0], [1.4, 0.5], [1.6, 1.2]], speed=0.3)
    problem = make_problem(task, controller="bsc_fopid", robot=ROBOT, plant={"model": "physical", "torque_limit": 5})
    return problem.evaluate(np.asarray(problem.controller.default)[None], record=True)


@pytest.mark.parametrize("theta", [0.0, 0.3, -2.9, math.pi - 1e-9, 1.7])
def test_the_yaw_survives_its_quaternion(theta):
    assert yaw_of_quaternion(*quaternion_of_yaw(theta)) == pytest.approx(theta, abs=1e-12)


def test_messages_convert_on_the_real_ros2_types():
    store = typestore()
    t = store.types
    vec, point, quat = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Point"], t["geometry_msgs/msg/Quaternion"]
    stamp = t["builtin_interfaces/msg/Time"](sec=3, nanosec=250_000_000)
    odom = t["nav_msgs/msg/Odometry"](
        header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="odom"),
        child_frame_id="base_link",
        pose=t["geometry_msgs/msg/PoseWithCovariance"](
            pose=t["geometry_msgs/msg/Pose"](
                position=point(x=1.0, y=2.0, z=0.0), orientation=quat(*quaternion_of_yaw(0.7))
            ),
            covariance=np.zeros(36),
        ),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](linear=vec(x=0.3, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=-0.2)),
            covariance=np.zeros(36),
        ),
    )
    raw = store.serialize_cdr(odom, "nav_msgs/msg/Odometry")  # through the wire format and back
    stamp_s, pose, velocity = measurement_of_odometry(store.deserialize_cdr(raw, "nav_msgs/msg/Odometry"))
    assert stamp_s == 3.25 and pose == pytest.approx([1.0, 2.0, 0.7]) and velocity.tolist() == [0.3, -0.2]
    joints = t["sensor_msgs/msg/JointState"](
        header=t["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
        name=["caster", "right_wheel_joint", "left_wheel_joint"],
        position=np.zeros(3),
        velocity=np.array([9.0, 4.0, 3.0]),
        effort=np.zeros(3),
    )
    assert wheel_speeds_of_joint_states(joints, ("left_wheel_joint", "right_wheel_joint")).tolist() == [3.0, 4.0]
    with pytest.raises(ValueError, match=r"name no \['left'\]"):
        wheel_speeds_of_joint_states(joints, ("left", "right_wheel_joint"))
    odom.twist.twist.linear.x = math.nan
    with pytest.raises(ValueError, match="odometry twist is not finite"):
        measurement_of_odometry(odom)
    effort = effort_message([0.5, -0.25], t)
    assert store.deserialize_cdr(store.serialize_cdr(effort, "std_msgs/msg/Float64MultiArray"),
                                 "std_msgs/msg/Float64MultiArray").data.tolist() == [0.5, -0.25]  # fmt: skip
    assert twist_message(0.2, 0.1, t).angular.z == 0.1


def test_a_run_written_as_a_bag_reads_back_to_the_simulators_rms_error(tmp_path):
    from rosbags.highlevel import AnyReader

    run = _run()
    bag = write_run(tmp_path / "run", run.traces)
    stamps, poses = read_odometry(bag)
    np.testing.assert_allclose(stamps, run.traces.t, rtol=0, atol=1e-9)
    store = typestore()
    with AnyReader([bag], default_typestore=store) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        refs = [
            reader.deserialize(raw, c.msgtype).pose.position
            for c, _, raw in reader.messages(
                connections=[c for c in reader.connections if c.topic == "/reference_pose"]
            )
        ]
    ref = np.array([[p.x, p.y] for p in refs])
    rms = math.sqrt(float(np.mean(np.sum((ref - poses[:, :2]) ** 2, axis=1))))
    assert rms == pytest.approx(float(run.rms_position_error[0]), rel=1e-9)


def test_a_bag_without_odometry_or_with_another_type_on_it_is_refused(tmp_path):
    bag = write_run(tmp_path / "run", _run().traces)
    with pytest.raises(ValueError, match=r"no topic '/odometry'; the bag has /control_input, /joint_states, /odom, "):
        read_odometry(bag, "/odometry")
    with pytest.raises(ValueError, match="/reference_pose carries geometry_msgs/msg/PoseStamped"):
        read_odometry(bag, "/reference_pose")
