format: wmrtrack-gains/2
controller: bsc_fopid
parameters: {k1: 4.083833592373617, k2: 75.19828058907267, k3: 13.509273041480242, kp_v: 5.927610133414285,
  ki_v: 19.67735708878341, kd_v: 0.00011066472584666605, lambda_v: 0.8092507431574943, mu_v: 0.1383268482318183,
  kp_w: 0.5376631419225115, ki_w: 19.809968455958167, kd_w: 0.29846056533142695, lambda_w: 0.6490134468085049,
  mu_w: 0.022372462639175965}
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
revision: 2e4b65d5caaeca1a21c65aed73059019ce1ea6e6
result: {cost: 3.3787245320643564e-07, rms_position_error_m: 0.00011752261373449921, peak_torque_Nm: 0.3857303615012488,
  peak_force_N: 0.24862793220311996, peak_speed_mps: 0.4002203267014701, diverged: false}
verdict:
  ready: true
  checks: ['nominal    PASS  1/1 pass; RMS error 0.01 cm, peak torque 0.386 N m', 'mujoco     PASS  1/1
      pass; RMS error 0.01 cm, peak torque 0.386 N m', 'perturbed  PASS  20/20 pass; worst RMS error 0.01
      cm, worst peak torque 0.484 N m (mass +-20%, inertia +-30%, friction +-50%)', 'verdict    READY
      for a first trial on the robot (start slow, with a hand on the stop)']
