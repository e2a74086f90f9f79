"""ROS 2 without rclpy: the message conversions a node makes (:mod:`wmr_gym.ros.messages`) and rosbag2 files of
runs (:mod:`wmr_gym.ros.bag`, through the ``rosbags`` library, the ``ros`` extra). Nothing of the simulator
imports this package."""
