format: wmrtrack-gains/1
controller: bsc_fopid
parameters: {k1: 4.083833592373617, k2: 75.19828058907267, k3: 13.509273041480242, kp_v: 5.927610133414285,
  ki_v: 19.67735708878341, kd_v: 0.00011066472584666605, lambda_v: 0.8092507431574943, mu_v: 0.1383268482318183,
  kp_w: 0.5376631419225115, ki_w: 19.809968455958167, kd_w: 0.29846056533142695, lambda_w: 0.6490134468085049,
  mu_w: 0.022372462639175965}
limits: {max_torque: 5.0, handling: saturate}
robot: {mass: 12.0, body_inertia: 0.4, wheel_radius: 0.08, track: 0.4, wheel_inertia: 0.002, friction: 0.05}
plant: physical
dt: 0.02
path: {file: path.csv, sha256: e39608d8052af0c46c62847d264f5841f53ac8e60e14326027a1d81623010e33, duration_s: 21.202487511869244}
tuner: {name: cma, budget: 300, seed: 0, evaluations: 300}
revision: 0c7c5ecf81e5f8c1011bbfd3b0c45767394f5c94
result: {cost: 3.3787245320643564e-07, rms_position_error_m: 0.00011752261373449921, peak_torque_Nm: 0.3857303615012488,
  peak_force_N: 0.24862793220311996, peak_speed_mps: 0.4002203267014701, diverged: false}
verdict:
  ready: true
  checks: ['nominal    PASS  1/1 pass; RMS error 0.01 cm, peak torque 0.386 N m', 'mujoco     PASS  1/1
      pass; RMS error 0.01 cm, peak torque 0.386 N m', 'perturbed  PASS  20/20 pass; worst RMS error 0.01
      cm, worst peak torque 0.484 N m (mass +-20%, inertia +-30%, friction +-50%)', 'verdict    READY
      for a first trial on the robot (start slow, with a hand on the stop)']
