format: wmrtrack-gains/2
controller: rpp_nav2
parameters: {desired_linear_vel: 0.40286472097891046, lookahead_time: 1.1930253675229565, min_lookahead_dist: 0.7522103530771084,
  max_lookahead_dist: 0.5618444774032931, regulated_linear_scaling_min_radius: 2.6843419912867907, regulated_linear_scaling_min_speed: 0.8970430320460833,
  kp_v: 19.4609591377233, ki_v: 12.817027264497213, kd_v: 0.6846218344010158, lambda_v: 0.29689632753898,
  mu_v: 0.2471129154255824, kp_w: 4.3767432331546, ki_w: 8.359592796079978, kd_w: 0.8726279162417994,
  lambda_w: 0.130849612397186, mu_w: 0.15919264314338066}
controller_settings:
  lookahead: 0.1
  feedforward: true
  derivative_filter: 0.1
  lqr_model: no_slip
  wheel_inertia: 0.002
  design_period: 0.02
  fractional_memory: {method: 'sum of exponentials of the Caputo kernel (wmr_gym.fractional), reset at
      t = 0', memory_horizon_s: 128.0, modes: 22}
robot: {wheel_radius: 0.08, track_width: 0.4, mass: 12.0, inertia: 0.4, friction: 0.05, wheel_inertia: 0.002}
plant: {model: physical, torque_limit: 5.0}
dt: 0.02
cost_weights:
  mse_weights: [1.0, 1.0, 1.0]
  effort_weight: 1.0e-05
reference:
  kind: path
  points:
  - [0.0, 0.0]
  - [1.0, 0.0]
  - [2.0, 0.5]
  - [2.5, 1.5]
  - [2.0, 2.5]
  - [1.0, 2.8]
  - [0.0, 2.5]
  - [-0.5, 1.5]
  speed: 0.4
  accel: 0.4
  smoothing: 0.0
  hold: 0.0
  sha256: bf50d87d3c26b65b9c233c20dc503a06e8f28022ec3d2b9d188b656f4a17f82f
  start_pose: [-8.581291150038041e-18, -4.290645575019021e-18, -0.1949140780531923]
  duration_s: 21.202487511869244
  check_samples:
    t: [0.0, 5.300621877967311, 10.601243755934622, 15.901865633901933, 21.202487511869244]
    reference:
    - [-8.581291150038041e-18, -4.290645575019021e-18, -0.1949140780531923, 0.0, 0.0]
    - [1.6862563543736302, 0.2636570911153226, 0.5434757458856047, 0.4, 0.202795365202184]
    - [2.36186766313581, 2.0560102432738585, 2.043545730887402, 0.4, 0.29296593304907326]
    - [0.5266311943584622, 2.7381124161580597, -2.890894923119508, 0.4, 0.21460467700525931]
    - [-0.5, 1.5, -1.5738720524814311, 0.0, 0.0]
conventions:
  frames: 'REP 103: x forward, y left, z up; theta counter-clockwise from x; poses in the odom frame'
  pose: [x (m), y (m), theta (rad)]
  velocity: ['V (m/s), forward speed of base_link', 'omega (rad/s), yaw rate']
  wheel_speeds: [omega_L (rad/s), omega_R (rad/s)]
  reference: [x_r (m), y_r (m), theta_r (rad), v_r (m/s), omega_r (rad/s)]
  command: [tau_L (N m), tau_R (N m)]
limits: {max_torque: 5.0, handling: saturate}
path: {file: path.csv, sha256: e39608d8052af0c46c62847d264f5841f53ac8e60e14326027a1d81623010e33, duration_s: 21.202487511869244}
tuner: {name: cma, budget: 300, seed: 0, evaluations: 300}
revision: 41967f766df6e1ecf774a0cf2f3a31947c1138d0
result: {cost: 0.03466427357640317, rms_position_error_m: 0.16238734834011548, peak_torque_Nm: 5.0, peak_force_N: 47.718612816765216,
  peak_speed_mps: 0.5237340971775438, diverged: false}
verdict:
  ready: false
  checks: ['nominal    FAIL  0/1 pass; RMS error 16.24 cm, peak torque 5 N m, at the torque limit 88%
      of the time', 'mujoco     FAIL  0/1 pass; RMS error 30.35 cm, peak torque 5 N m, at the torque limit
      78% of the time', 'perturbed  FAIL  0/20 pass; worst RMS error 18.86 cm, worst peak torque 5 N m,
      worst at the torque limit 93% of the time (mass +-20%, inertia +-30%, friction +-50%)', 'verdict    NOT
      READY: nominal, mujoco, perturbed failed; the measured remedies follow, and are in report.md']
