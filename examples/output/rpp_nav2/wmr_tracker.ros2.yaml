wmr_tracker:
  ros__parameters: {gains_file: gains.yaml, output: effort, odom_topic: /odom, joint_states_topic: /joint_states,
    reference_topic: '', effort_topic: /effort_controller/commands, cmd_vel_topic: /cmd_vel, reference_pose_topic: /reference_pose,
    reference_speed: 0.0, left_wheel_joint: left_wheel_joint, right_wheel_joint: right_wheel_joint, odom_timeout: 0.1}
