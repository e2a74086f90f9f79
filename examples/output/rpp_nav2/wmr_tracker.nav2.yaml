# Nav2 (jazzy) Regulated Pure Pursuit, tuned by wmrtrack; parameter names from https://github.com/ros-
# navigation/navigation2, nav2_regulated_pure_pursuit_controller/src/parameter_handler.cpp at
# f4108e5b1c2bce804a1aa0c7be6673a8eb4a1501.
controller_server:
  ros__parameters:
    controller_frequency: 50.0
    controller_plugins: [FollowPath]
    FollowPath: {plugin: 'nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController', desired_linear_vel: 0.40286472097891046,
      lookahead_time: 1.1930253675229565, min_lookahead_dist: 0.5618444774032931, max_lookahead_dist: 0.5618444774032931,
      regulated_linear_scaling_min_radius: 2.6843419912867907, regulated_linear_scaling_min_speed: 0.8970430320460833,
      use_velocity_scaled_lookahead_dist: true, use_regulated_linear_velocity_scaling: true, use_cost_regulated_linear_velocity_scaling: false,
      use_rotate_to_heading: true, rotate_to_heading_angular_vel: 1.8, rotate_to_heading_min_angle: 0.785,
      max_angular_accel: 3.2, approach_velocity_scaling_dist: 0.6, min_approach_linear_velocity: 0.05,
      max_robot_pose_search_dist: 1.5, allow_reversing: false, use_fixed_curvature_lookahead: false, stateful: true}
