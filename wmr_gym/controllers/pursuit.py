"""Regulated Pure Pursuit, after ROS 2 Nav2's ``nav2_regulated_pure_pursuit_controller``, as a kinematic law.

Pure pursuit (Coulter, "Implementation of the pure pursuit path tracking algorithm", CMU-RI-TR-92-01,
1992) steers onto the arc through a lookahead point ``(x_l, y_l)`` in the robot's frame: its curvature
is ``kappa = 2 y_l / (x_l^2 + y_l^2)``. Nav2's regulated variant (Macenski et al., "Regulated pure
pursuit for robot path tracking", Autonomous Robots 47, 2023) adds:

* **a lookahead scaled by speed**: ``L = clamp(v t_L, L_min, L_max)`` (``lookahead_time``,
  ``min_lookahead_dist``, ``max_lookahead_dist``; Nav2's defaults 1.5 s, 0.3 m and 0.9 m);
* **curvature regulation of speed**: on an arc of radius ``r = 1 / |kappa|`` below
  ``regulated_linear_scaling_min_radius`` (0.9 m), the speed is scaled by ``r / r_min``.

Nav2's proximity regulation slows the robot near obstacles in its costmap and near the goal; this
simulator has no costmap, and a timed reference has no goal to approach, so it is not modelled.

Two adaptations make it a trajectory tracker. A timed reference moves on, so the speed is the
reference's plus ``k_along`` times the along-track error (Nav2 follows a path at a desired speed and
cannot fall behind a clock). The controller sees only the current reference sample, so the lookahead
point is that sample advanced ``L`` along its own arc (its heading and curvature ``omega_d / v_d``),
which is exact on the lines and arcs of the paper's tasks. The law's commands ``(V_c, omega_c)`` go to a
velocity loop, as Nav2's ``cmd_vel`` goes to a robot base.
"""

from __future__ import annotations

import math

import numpy as np

from wmr_gym.controllers.base import KinematicLaw, LawKernel
from wmr_gym.jit import kernel

__all__ = ["RPP_PARAMS", "RegulatedPurePursuit", "lookahead_point", "rpp_step"]

#: The law's parameters, in order, with Nav2's defaults (the last is ours).
RPP_PARAMS = ("lookahead_time", "min_lookahead", "max_lookahead", "min_radius", "k_along")
RPP_DEFAULT = (1.5, 0.3, 0.9, 0.9, 1.0)


def lookahead_point(err: np.ndarray, ref: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point ``dist`` ahead of the reference sample along its arc, in the robot's frame (x_l, y_l).

    ``err`` (n, 3) is [e1, e2, e3], the reference's position and heading in the robot's frame.
    """
    v, w = ref[..., 3], ref[..., 4]
    kappa = np.divide(w, v, out=np.zeros_like(np.asarray(w, dtype=float)), where=np.abs(v) > 1e-9)
    turn = kappa * dist
    small = np.abs(turn) < 1e-9
    safe = np.where(small, 1.0, kappa)
    sx = np.where(small, dist, np.sin(turn) / safe)  # the arc's chord in the reference's own frame
    sy = np.where(small, 0.5 * kappa * dist * dist, (1.0 - np.cos(turn)) / safe)
    c, s = np.cos(err[:, 2]), np.sin(err[:, 2])
    return err[:, 0] + c * sx - s * sy, err[:, 1] + s * sx + c * sy


class RegulatedPurePursuit(KinematicLaw):
    """Regulated Pure Pursuit (module docstring).

    Parameters
    ----------
    params : ndarray (n, 5)
        lookahead_time (s), min_lookahead (m), max_lookahead (m), min_radius (m), k_along (1/s) per run.
    """

    def __init__(self, params: np.ndarray) -> None:
        p = np.atleast_2d(np.asarray(params, dtype=float))
        if p.shape[1] != 5:
            raise ValueError(f"RegulatedPurePursuit params must have shape (n, 5), got {p.shape}")
        self.p = p

    def reset(self, *, dt: float, horizon: float, n_runs: int) -> None:
        pass

    def kernel(self, *, dt: float, horizon: float, n_runs: int) -> LawKernel:
        """Rows [lookahead_time, min_lookahead, max_lookahead, min_radius, k_along]; no state."""
        return LawKernel(rpp_step, self.p, np.zeros((self.p.shape[0], 0)))

    def __call__(self, err: np.ndarray, ref: np.ndarray) -> np.ndarray:
        t_l, l_min, l_max, r_min, k_along = (self.p[:, i] for i in range(5))
        v_d = ref[..., 3] * np.ones(err.shape[0])
        dist = np.clip(np.abs(v_d) * t_l, l_min, l_max)
        x_l, y_l = lookahead_point(err, ref, dist)
        kappa = 2.0 * y_l / (x_l * x_l + y_l * y_l)
        v = v_d + k_along * err[:, 0]
        radius = np.divide(1.0, np.abs(kappa), out=np.full_like(kappa, np.inf), where=kappa != 0.0)
        v = v * np.minimum(1.0, radius / r_min)
        return np.stack([v, v * kappa], axis=1)


@kernel
def rpp_step(p, s, err, ref, out):
    """Compiled :meth:`RegulatedPurePursuit.__call__` for one run."""
    t_l, l_min, l_max, r_min, k_along = p[0], p[1], p[2], p[3], p[4]
    v_d, w_d = ref[3], ref[4]
    dist = min(max(abs(v_d) * t_l, l_min), l_max)
    kappa_d = w_d / v_d if abs(v_d) > 1e-9 else 0.0
    turn = kappa_d * dist
    if abs(turn) < 1e-9:
        sx, sy = dist, 0.5 * kappa_d * dist * dist
    else:
        sx, sy = math.sin(turn) / kappa_d, (1.0 - math.cos(turn)) / kappa_d
    c, sn = math.cos(err[2]), math.sin(err[2])
    x_l = err[0] + c * sx - sn * sy
    y_l = err[1] + sn * sx + c * sy
    kappa = 2.0 * y_l / (x_l * x_l + y_l * y_l)
    v = v_d + k_along * err[0]
    if kappa != 0.0:
        radius = 1.0 / abs(kappa)
        if radius < r_min:
            v = v * radius / r_min
    out[0] = v
    out[1] = v * kappa
