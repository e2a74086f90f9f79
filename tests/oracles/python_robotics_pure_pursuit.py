"""PythonRobotics' pure pursuit target search and steering, as the oracle of :mod:`wmr_gym.controllers.pursuit_nav2`.

Transcribed from AtsushiSakai/PythonRobotics, ``PathTracking/pure_pursuit/pure_pursuit.py`` at b38c510e083d
(MIT License, Copyright (c) 2016 - now Atsushi Sakai and other contributors): ``TargetCourse.search_target_index``
(its first call: the nearest point, then the first point at least ``Lf`` away) and the steering of
``pure_pursuit_steer_control`` written as the curvature it asks of a differential drive,
``tan(delta) / WB = 2 sin(alpha) / Lf``. The rear axle is the robot's position here (a differential drive turns
about its axle's centre). Only what the tests compare is kept; the plotting and the vehicle are left out.
"""

from __future__ import annotations

import math

import numpy as np


def search_target_index(rear_x: float, rear_y: float, cx, cy, lf: float) -> int:
    """The first call of ``TargetCourse.search_target_index``: the nearest point, then on while closer than Lf."""
    d = np.hypot([rear_x - icx for icx in cx], [rear_y - icy for icy in cy])
    ind = int(np.argmin(d))
    while lf > math.hypot(rear_x - cx[ind], rear_y - cy[ind]):
        if (ind + 1) >= len(cx):
            break
        ind += 1
    return ind


def curvature(rear_x: float, rear_y: float, yaw: float, cx, cy, lf: float) -> tuple[float, int]:
    """(2 sin(alpha) / Lf, the target index) of ``pure_pursuit_steer_control``, unclipped."""
    ind = search_target_index(rear_x, rear_y, cx, cy, lf)
    alpha = math.atan2(cy[ind] - rear_y, cx[ind] - rear_x) - yaw
    return 2.0 * math.sin(alpha) / lf, ind
