"""The paper's reported numbers that the reproduction report sets beside ours (Hussein, FME Transactions 2023).

Read off the paper (section 5, Fig. 4-9 and Table 3; how they are read: docs/design.md#reference-trajectories
and docs/design.md#baselines):

* S-shape, ours (section 5): MSE (e_x, e_y, e_theta) = 6.589e-4 m^2, 8.421e-5 m^2,
  4.01e-3 rad^2; peak start-up errors 0.008 m, 7e-4 m, 0.025 rad; "all errors go to
  zero after about 3 s"; wheel torques "< 0.2 N m" (Fig. 7);
* circle (Fig. 8-9): ours settles in about 1 s; [11]'s errors stay in (-0.01, 0) m;
* 8-shape (Table 3): MSE of BSC-FOPID [5] 1.642e-3, 5.087e-3, 4.051e-3 and of ours
  6.225e-4, 8.157e-4, 6.041e-4.
"""

from __future__ import annotations

from wmr_gym.tasks.trajectories import PAPER_TASKS

__all__ = ["PAPER", "SETTLE_TOL", "TASKS"]

#: The tasks of the paper's three comparisons, in its order.
TASKS = PAPER_TASKS  # written once, in wmr_gym.tasks.trajectories

PAPER = {
    "s_shape_mse": (6.589e-4, 8.421e-5, 4.01e-3),
    "s_shape_max_err": (0.008, 7e-4, 0.025),
    "s_shape_settle": 3.0,
    "s_shape_peak_torque": 0.2,
    "circle_settle_ours": 1.0,
    "circle_band_11": (-0.01, 0.0),
    "figure8_bsc_fopid": (1.642e-3, 5.087e-3, 4.051e-3),
    "figure8_ours": (6.225e-4, 8.157e-4, 6.041e-4),
}

#: The position error (m) under which the report counts the start-up as settled.
SETTLE_TOL = 2e-3
