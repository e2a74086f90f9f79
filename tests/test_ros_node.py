"""The ROS 2 node's logic (:mod:`wmr_gym.ros.node_core`) on rosbags' real ROS 2 message types, and its package.

What these tests do not run: rclpy, the node's executable, a launch or a ROS 2 graph (ROS 2 is not installed
here). They drive the class the node's rclpy shell hands every message to, and check the package's files.
"""

from __future__ import annotations

import ast
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("rosbags")

from wmr_gym import controller_spec, make_problem  # noqa: E402
from wmr_gym.ros.bag import typestore  # noqa: E402
from wmr_gym.ros.messages import quaternion_of_yaw, stamp_of_seconds  # noqa: E402
from wmr_gym.ros.node_core import NodeParameters, TrackerLoop, points_of_path, retarget  # noqa: E402
from wmr_gym.runtime.gains_file import gains_document  # noqa: E402
from wmr_gym.runtime.tracker import load_tracker  # noqa: E402

PACKAGE = Path(__file__).resolve().parents[1] / "ros2" / "wmrtrack_controller"
T = typestore().types


def _odom(t, x=0.0, y=0.0, theta=0.0, v=0.0, w=0.0):
    vec, point = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Point"]
    return T["nav_msgs/msg/Odometry"](
        header=T["std_msgs/msg/Header"](stamp=stamp_of_seconds(t, T), frame_id="odom"),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=point(x=x, y=y, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](*quaternion_of_yaw(theta)),
            ),
            covariance=np.zeros(36),
        ),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=vec(x=v, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=w)),
            covariance=np.zeros(36),
        ),
    )


def _joints(left=0.0, right=0.0, names=("left_wheel_joint", "right_wheel_joint")):
    return T["sensor_msgs/msg/JointState"](
        header=T["std_msgs/msg/Header"](stamp=stamp_of_seconds(0.0, T), frame_id=""),
        name=list(names),
        position=np.zeros(len(names)),
        velocity=np.array([left, right][: len(names)], dtype=float),
        effort=np.zeros(len(names)),
    )


@pytest.fixture(scope="module")
def gains_file(tmp_path_factory):
    problem = make_problem(controller="bsc_fopid", task="circle")
    path = tmp_path_factory.mktemp("gains") / "gains.yaml"
    path.write_text(yaml.safe_dump(gains_document(problem, np.asarray(controller_spec("bsc_fopid").default))))
    return path


def _loop(gains_file, **params):
    logs = []
    p = NodeParameters(gains_file=str(gains_file), **params)
    return TrackerLoop(p, load_tracker(gains_file), T, log=logs.append), logs


def test_fresh_messages_give_the_trackers_own_torque(gains_file):
    loop, logs = _loop(gains_file)
    twin = load_tracker(gains_file)
    start = twin.reference(0.0)[:3]
    twin.reset(pose=start)
    for k in range(5):
        t = 10.0 + 0.02 * k
        loop.on_odometry(_odom(t, *start, v=0.1, w=0.05))
        loop.on_joint_states(_joints(1.0, 1.2))
        msg = loop.tick(t + 0.001)
        want = twin.step(0.02 * k, start, (0.1, 0.05), (1.0, 1.2))
        assert np.allclose(msg.data, want, rtol=0, atol=1e-12)
        assert loop.reference_message(t + 0.001).header.stamp.sec == 10
    assert logs == []


@pytest.mark.parametrize("problem", ["stale", "nan", "none", "joints"])
def test_stale_nan_or_missing_measurements_command_zero_and_log_once(gains_file, problem):
    loop, logs = _loop(gains_file)
    for k in range(4):
        t = 1.0 + 0.02 * k
        if problem == "nan":
            loop.on_odometry(_odom(t, x=math.nan))
        elif problem == "stale":
            loop.on_odometry(_odom(t - 0.5))  # half a second old at every tick
        elif problem != "none":
            loop.on_odometry(_odom(t))
        loop.on_joint_states(_joints(names=("left_wheel_joint",)) if problem == "joints" else _joints())
        assert list(loop.tick(t).data) == [0.0, 0.0]
    assert len(logs) == 1 if problem != "nan" else len(logs) == 2  # nan: the bad message, then the staleness
    assert loop.reference_message(2.0) is None


def test_out_of_order_odometry_is_dropped_logged_once_and_cleared(gains_file):
    loop, logs = _loop(gains_file)
    loop.on_joint_states(_joints())
    loop.on_odometry(_odom(2.0))
    loop.on_odometry(_odom(1.9))
    loop.on_odometry(_odom(1.8))
    assert len(logs) == 1 and "1.9" in logs[0]
    loop.tick(2.01)  # the 2.0 s message is the one kept: fresh, so the tracker starts
    assert loop.reference_message(2.01) is not None
    loop.on_odometry(_odom(2.02))
    assert logs[-1] == "odometry out of order cleared"


def test_twist_output_publishes_the_kinematic_loops_command(gains_file):
    loop, _ = _loop(gains_file, output="twist")
    twin = load_tracker(gains_file)
    start = twin.reference(0.0)[:3]
    twin.reset(pose=start)
    loop.on_odometry(_odom(0.0, *start))
    loop.on_joint_states(_joints())
    msg = loop.tick(0.0)
    twin.step(0.0, start, (0.0, 0.0), (0.0, 0.0))
    assert msg.linear.x == pytest.approx(twin.velocity_command[0]) and msg.angular.z == pytest.approx(
        twin.velocity_command[1]
    )
    assert loop.zero().linear.x == 0.0


def test_a_path_message_retargets_the_tracker_from_its_stamps_or_the_speed(gains_file):
    poses = [
        T["geometry_msgs/msg/PoseStamped"](
            header=T["std_msgs/msg/Header"](stamp=stamp_of_seconds(2.0 * i, T), frame_id="odom"),
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=0.5 * i, y=0.0, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](0.0, 0.0, 0.0, 1.0),
            ),
        )
        for i in range(5)
    ]
    path = T["nav_msgs/msg/Path"](
        header=T["std_msgs/msg/Header"](stamp=stamp_of_seconds(0, T), frame_id="odom"), poses=poses
    )
    points = points_of_path(path)
    assert points.shape == (5, 3) and points[-1].tolist() == [2.0, 0.0, 8.0]
    trk = retarget(str(gains_file), points)
    assert trk.duration == pytest.approx(8.0, abs=0.5)
    with pytest.raises(ValueError, match="reference_speed"):
        retarget(str(gains_file), points[:, :2])  # a built-in task has no path speed
    assert retarget(str(gains_file), points[:, :2], 0.25).duration > 8.0


def test_node_parameters_are_validated_with_the_reason():
    with pytest.raises(ValueError, match="output must be one of effort, twist"):
        NodeParameters(output="torque")
    with pytest.raises(ValueError, match="odom_timeout must be > 0"):
        NodeParameters(odom_timeout=0.0)
    with pytest.raises(ValueError, match="must be a str"):
        NodeParameters(odom_topic=5)
    with pytest.raises(ValueError, match=r"unknown parameters \['gains'\]"):
        NodeParameters.from_mapping({"gains": "x"})
    assert NodeParameters(odom_timeout=1).odom_timeout == 1.0


def test_the_package_is_an_ament_python_package_whose_config_is_the_file_tune_writes():
    root = ET.parse(PACKAGE / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == "wmrtrack_controller"
    assert root.find("export/build_type").text == "ament_python"
    assert {e.text for e in root.findall("exec_depend")} >= {"rclpy", "nav_msgs", "sensor_msgs", "std_msgs"}
    assert (PACKAGE / "resource" / "wmrtrack_controller").exists()
    setup = (PACKAGE / "setup.py").read_text()
    assert "tracker = wmrtrack_controller.node:main" in setup and "launch/*.launch.py" in setup
    node = ast.parse((PACKAGE / "wmrtrack_controller" / "node.py").read_text())
    assert "main" in {f.name for f in node.body if isinstance(f, ast.FunctionDef)}
    ast.parse((PACKAGE / "launch" / "tracker.launch.py").read_text())
    config = yaml.safe_load((PACKAGE / "config" / "tracker.yaml").read_text())
    assert config == {"wmr_tracker": {"ros__parameters": NodeParameters().as_dict()}}


def test_a_clock_that_goes_back_commands_zero_once_and_starts_the_reference_again(gains_file):
    loop, logs = _loop(gains_file)
    loop.on_joint_states(_joints())
    loop.on_odometry(_odom(5.0))
    loop.tick(5.0)
    loop.on_odometry(_odom(5.02))
    loop.tick(5.02)
    assert list(loop.tick(4.0).data) == [0.0, 0.0] and len(logs) == 1 and "back" in logs[0]
    assert loop.reference_message(5.03) is None  # the reference starts again at the next fresh tick
