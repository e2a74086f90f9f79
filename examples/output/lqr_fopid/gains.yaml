format: wmrtrack-gains/1
controller: lqr_fopid
parameters: {kp: 1.4920831411559539, ki: 0.16336612475517717, kd: 0.7443891519486153, lambda: 0.01180626945046693,
  mu: 0.10819144904952592, q1: 17.155156798122572, q2: 13.460653331604847, q3: 17.405276954659104, q4: 18.50263285108223,
  r_force: 13.325731629998351, r_torque: 3.334124288874309}
lqr_gain:
  state: [V, omega, omega_L, omega_R]
  K:
  - [0.801713800361, -0.7102474943, -0.041728037598, -0.001968499433]
  - [0.801712475193, 0.710243584046, -0.00195927595, -0.043135622363]
  - [0.061298228241, -0.04942769866, 2.23382786365, -0.00014359933]
  - [0.061381659057, 0.04962592454, -0.00014359933, 2.304680617747]
limits: {max_torque: 5.0, handling: saturate}
robot: {mass: 12.0, body_inertia: 0.4, wheel_radius: 0.08, track: 0.4, wheel_inertia: 0.002, friction: 0.05}
plant: physical
dt: 0.02
path: {file: path.csv, sha256: e39608d8052af0c46c62847d264f5841f53ac8e60e14326027a1d81623010e33, duration_s: 21.202487511869244}
tuner: {name: cma, budget: 300, seed: 0, evaluations: 300}
revision: 0c7c5ecf81e5f8c1011bbfd3b0c45767394f5c94
result: {cost: 4.1559157585796815e-05, rms_position_error_m: 0.005661929522039831, peak_torque_Nm: 0.3697409506892013,
  peak_force_N: 2.2504439047525517, peak_speed_mps: 0.40009918524965454, diverged: false}
verdict:
  ready: true
  checks: ['nominal    PASS  1/1 pass; RMS error 0.57 cm, peak torque 0.37 N m', 'mujoco     PASS  1/1
      pass; RMS error 0.57 cm, peak torque 0.37 N m', 'perturbed  PASS  20/20 pass; worst RMS error 0.60
      cm, worst peak torque 0.462 N m (mass +-20%, inertia +-30%, friction +-50%)', 'verdict    READY
      for a first trial on the robot (start slow, with a hand on the stop)']
