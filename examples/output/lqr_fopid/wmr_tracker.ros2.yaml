wmr_tracker:
  ros__parameters:
    controller: lqr_fopid
    gains.kp: 1.4880079517163096
    gains.ki: 0.21075259958460932
    gains.kd: 0.7430573707083562
    gains.lambda: 0.020731458116255968
    gains.mu: 0.059436367234607324
    gains.q1: 14.325688917078766
    gains.q2: 10.94506635039368
    gains.q3: 19.877056528658468
    gains.q4: 11.533518399167704
    gains.r_force: 3.4559386134228274
    gains.r_torque: 0.22977697897094518
    lqr_gain: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 23.575231963906, -4.027685403787, 0.0, 0.0, 23.575231963906,
      4.027685403787, 0.0, 0.0]
    limits.max_torque: 5.0
    control_period: 0.02
