<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wmrtrack_controller</name>
  <version>0.1.0</version>
  <description>Runs gains tuned by WMRTrack on a differential-drive robot: odometry and wheel joint states in,
    wheel efforts (ros2_control's JointGroupEffortController) or cmd_vel out, at the gains file's period.</description>
  <maintainer email="wmrtrack@example.org">WMRTrack</maintainer>
  <license>MIT</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- the tracker itself: pip install wmrtrack (the python package of this repository) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
