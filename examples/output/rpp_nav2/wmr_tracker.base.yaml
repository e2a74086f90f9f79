# Parameters of rpp_nav2 with no Nav2 counterpart, for the robot's base: kp_v, ki_v, kd_v, lambda_v, mu_v, kp_w,
# ki_w, kd_w, lambda_w, mu_w. The velocity gains are the base's velocity loop (one FOPID per channel, on V and
# omega: kp, ki, kd, lambda, mu), at the period dt, fed by Nav2's cmd_vel.
wmr_tracker:
  ros__parameters: {dt: 0.02, kp_v: 19.4609591377233, ki_v: 12.817027264497213, kd_v: 0.6846218344010158,
    lambda_v: 0.29689632753898, mu_v: 0.2471129154255824, kp_w: 4.3767432331546, ki_w: 8.359592796079978,
    kd_w: 0.8726279162417994, lambda_w: 0.130849612397186, mu_w: 0.15919264314338066}
