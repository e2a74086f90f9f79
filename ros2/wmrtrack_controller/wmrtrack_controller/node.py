"""The rclpy shell of the tracker node: parameters, subscriptions, a timer and publishers, nothing else.

Everything the node decides (parsing messages, stale or bad odometry, when to start the reference, what to
publish) is :class:`wmr_gym.ros.node_core.TrackerLoop`, which WMRTrack's tests run on the real ROS 2 message
types of the ``rosbags`` library. This file is not run by those tests (ROS 2 is not installed where they run):
it only moves messages between rclpy and that class.

    ros2 run wmrtrack_controller tracker --ros-args --params-file runs/tune/wmr_tracker.ros2.yaml
"""

from __future__ import annotations

import array

import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Twist, Vector3
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header, MultiArrayLayout

from wmr_gym import load_tracker
from wmr_gym.ros.node_core import NodeParameters, TrackerLoop, retarget


def _float64_array(layout, data):
    # rclpy's sequences take array.array (or lists), not numpy arrays
    return Float64MultiArray(layout=layout, data=array.array("d", (float(x) for x in data)))


TYPES = {
    "std_msgs/msg/Float64MultiArray": _float64_array,
    "std_msgs/msg/MultiArrayLayout": MultiArrayLayout,
    "std_msgs/msg/Header": Header,
    "geometry_msgs/msg/Twist": Twist,
    "geometry_msgs/msg/Vector3": Vector3,
    "geometry_msgs/msg/PoseStamped": PoseStamped,
    "geometry_msgs/msg/Pose": Pose,
    "geometry_msgs/msg/Point": Point,
    "geometry_msgs/msg/Quaternion": Quaternion,
    "builtin_interfaces/msg/Time": Time,
}


class TrackerNode(Node):
    def __init__(self) -> None:
        super().__init__("wmr_tracker")
        defaults = NodeParameters().as_dict()
        values = {name: self.declare_parameter(name, value).value for name, value in defaults.items()}
        params = NodeParameters.from_mapping(values)  # a bad value stops the node here, with the reason
        tracker = load_tracker(params.gains_file)
        self.loop = TrackerLoop(
            params,
            tracker,
            TYPES,
            log=self.get_logger().warning,
            retarget=lambda points: retarget(params.gains_file, points, params.reference_speed),
        )
        sensors = qos_profile_sensor_data
        self.create_subscription(Odometry, params.odom_topic, self.loop.on_odometry, sensors)
        self.create_subscription(JointState, params.joint_states_topic, self.loop.on_joint_states, sensors)
        if params.reference_topic:
            self.create_subscription(Path, params.reference_topic, self.loop.on_path, 1)
        if params.output == "twist":
            self.command = self.create_publisher(Twist, params.cmd_vel_topic, 1)
        else:
            self.command = self.create_publisher(Float64MultiArray, params.effort_topic, 1)
        self.reference = self.create_publisher(PoseStamped, params.reference_pose_topic, 10)
        self.create_timer(tracker.dt, self.tick)
        self.get_logger().info(f"tracking {params.gains_file} every {tracker.dt:g} s, publishing {params.output}")

    def tick(self) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        self.command.publish(self.loop.tick(now))
        ref = self.loop.reference_message(now)
        if ref is not None:
            self.reference.publish(ref)

    def stop(self) -> None:
        """Publish one zero command (the node is going down)."""
        self.command.publish(self.loop.zero())


def main(args=None) -> None:
    rclpy.init(args=args)
    node = TrackerNode()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.stop()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
