wmr_tracker:
  ros__parameters: {controller: bsc_fopid, gains.k1: 4.083833592373617, gains.k2: 75.19828058907267, gains.k3: 13.509273041480242,
    gains.kp_v: 5.927610133414285, gains.ki_v: 19.67735708878341, gains.kd_v: 0.00011066472584666605,
    gains.lambda_v: 0.8092507431574943, gains.mu_v: 0.1383268482318183, gains.kp_w: 0.5376631419225115,
    gains.ki_w: 19.809968455958167, gains.kd_w: 0.29846056533142695, gains.lambda_w: 0.6490134468085049,
    gains.mu_w: 0.022372462639175965, limits.max_torque: 5.0, control_period: 0.02}
