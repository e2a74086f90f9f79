"""Launch the tracker with a parameter file: ros2 launch wmrtrack_controller tracker.launch.py params:=FILE."""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default = str(Path(get_package_share_directory("wmrtrack_controller")) / "config" / "tracker.yaml")
    return LaunchDescription(
        [
            DeclareLaunchArgument("params", default_value=default, description="the node's parameter file"),
            DeclareLaunchArgument("name", default_value="wmr_tracker", description="the node's name"),
            Node(
                package="wmrtrack_controller",
                executable="tracker",
                name=LaunchConfiguration("name"),
                parameters=[LaunchConfiguration("params")],
                output="screen",
            ),
        ]
    )
