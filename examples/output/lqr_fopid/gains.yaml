format: wmrtrack-gains/2
controller: lqr_fopid
parameters: {kp: 1.4920831411559539, ki: 0.16336612475517717, kd: 0.7443891519486153, lambda: 0.01180626945046693,
  mu: 0.10819144904952592, q1: 17.155156798122572, q2: 13.460653331604847, q3: 17.405276954659104, q4: 18.50263285108223,
  r_force: 13.325731629998351, r_torque: 3.334124288874309}
controller_settings:
  lookahead: 0.1
  feedforward: true
  derivative_filter: 0.1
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
lqr_gain:
  state: [V, omega, omega_L, omega_R]
  K:
  - [0.801713800361, -0.7102474943, -0.041728037598, -0.001968499433]
  - [0.801712475193, 0.710243584046, -0.00195927595, -0.043135622363]
  - [0.061298228241, -0.04942769866, 2.23382786365, -0.00014359933]
  - [0.061381659057, 0.04962592454, -0.00014359933, 2.304680617747]
limits: {max_torque: 5.0, handling: saturate}
path: {file: path.csv, sha256: e39608d8052af0c46c62847d264f5841f53ac8e60e14326027a1d81623010e33, duration_s: 21.202487511869244}
tuner: {name: cma, budget: 300, seed: 0, evaluations: 300}
revision: e2349f9d65dd4bae51d176a680c8812adb6588d7
result: {cost: 4.1559157585796815e-05, rms_position_error_m: 0.005661929522039831, peak_torque_Nm: 0.3697409506892013,
  peak_force_N: 2.2504439047525517, peak_speed_mps: 0.40009918524965454, diverged: false}
verdict:
  ready: true
  checks: ['nominal    PASS  1/1 pass; RMS error 0.57 cm, peak torque 0.37 N m', 'mujoco     PASS  1/1
      pass; RMS error 0.57 cm, peak torque 0.37 N m', 'perturbed  PASS  20/20 pass; worst RMS error 0.60
      cm, worst peak torque 0.462 N m (mass +-20%, inertia +-30%, friction +-50%)', 'verdict    READY
      for a first trial on the robot (start slow, with a hand on the stop)']
