"""The Stanley tracker (Thrun et al., "Stanley: the robot that won the DARPA Grand Challenge", J. Field
Robotics 23(9), 2006, eq. 1), adapted to a differential drive, as a kinematic law.

Stanley steers a car's front wheels to ``delta = psi + atan(k e / (k_soft + v))``: the heading error plus
the angle that brings the front axle's cross-track error ``e`` to zero, softened at low speed. A
differential drive has no steering angle; it turns at a rate. So the same angle becomes a heading target
that a proportional yaw loop follows, on top of the reference's own turn rate (as PythonRobotics'
``stanley_controller`` does with a steering angle):

    omega_c = omega_d + k_heading (e3 + atan(k_cross e2 / (k_soft + |v_d|)))
    V_c     = v_d cos e3 + k_along e1

with e1, e2, e3 the reference's along-track, cross-track and heading errors in the robot's frame. The
commands go to a velocity loop, as Stanley's go to its throttle and steering.
"""

from __future__ import annotations

import math

import numpy as np

from wmr_gym.controllers.base import KinematicLaw, LawKernel
from wmr_gym.jit import kernel

__all__ = ["STANLEY_PARAMS", "StanleyKinematics", "stanley_step"]

#: The law's parameters, in order, and their defaults (PythonRobotics' k = 0.5; softening 1 m/s).
STANLEY_PARAMS = ("k_cross", "k_soft", "k_heading", "k_along")
STANLEY_DEFAULT = (0.5, 1.0, 2.0, 1.0)


class StanleyKinematics(KinematicLaw):
    """Stanley, for a differential drive (module docstring).

    Parameters
    ----------
    params : ndarray (n, 4)
        k_cross (1), k_soft (m/s), k_heading (1/s), k_along (1/s) per run.
    """

    def __init__(self, params: np.ndarray) -> None:
        p = np.atleast_2d(np.asarray(params, dtype=float))
        if p.shape[1] != 4:
            raise ValueError(f"StanleyKinematics params must have shape (n, 4), got {p.shape}")
        self.p = p

    def reset(self, *, dt: float, horizon: float, n_runs: int) -> None:
        pass

    def kernel(self, *, dt: float, horizon: float, n_runs: int) -> LawKernel:
        """Rows [k_cross, k_soft, k_heading, k_along]; no state."""
        return LawKernel(stanley_step, self.p, np.zeros((self.p.shape[0], 0)))

    def __call__(self, err: np.ndarray, ref: np.ndarray) -> np.ndarray:
        k_cross, k_soft, k_heading, k_along = (self.p[:, i] for i in range(4))
        v_d, w_d = ref[..., 3], ref[..., 4]
        steer = err[:, 2] + np.arctan(k_cross * err[:, 1] / (k_soft + np.abs(v_d)))
        return np.stack([v_d * np.cos(err[:, 2]) + k_along * err[:, 0], w_d + k_heading * steer], axis=1)


@kernel
def stanley_step(p, s, err, ref, out):
    """Compiled :meth:`StanleyKinematics.__call__` for one run."""
    k_cross, k_soft, k_heading, k_along = p[0], p[1], p[2], p[3]
    v_d, w_d = ref[3], ref[4]
    steer = err[2] + math.atan(k_cross * err[1] / (k_soft + abs(v_d)))
    out[0] = v_d * math.cos(err[2]) + k_along * err[0]
    out[1] = w_d + k_heading * steer
