"""Backstepping kinematic laws: Kanayama et al. (1990) and an integral variant after [11]."""

from __future__ import annotations

import math

import numpy as np

from wmr_gym.controllers.base import KinematicLaw, LawKernel
from wmr_gym.jit import kernel

__all__ = ["BacksteppingKinematics", "backstepping_step"]


class BacksteppingKinematics(KinematicLaw):
    """Kanayama's tracking law, optionally with integral action on its errors.

    ``v = v_r cos e3 + k1 (e1 + ki1 z1)`` and
    ``w = w_r + v_r (k2 (e2 + ki2 z2) + k3 sin e3)``, with z1, z2 the running
    integrals of the along- and cross-track errors e1, e2 (trapezoidal rule over
    the control samples). With ki1 = ki2 = 0 it is Kanayama, Kimura, Miyazaki and
    Noguchi, "A stable tracking control method for an autonomous mobile robot",
    IEEE ICRA 1990.

    The integral variant stands for Rabbani and Memon's recursive integral
    backstepping ([11], Electronics 10(16) 1992, 2021; the paper's reference list
    says 10(5)), whose equations are not available here: integral action on the
    Kanayama errors is the standard form of integral backstepping for a
    unicycle, and the label says "after [11]".

    Parameters
    ----------
    params : ndarray (n, 5)
        k1 (1/s), k2 (1/m^2), k3 (1/m), ki1 (1/s), ki2 (1/s) per run.
    """

    def __init__(self, params: np.ndarray) -> None:
        p = np.atleast_2d(np.asarray(params, dtype=float))
        if p.shape[1] != 5:
            raise ValueError(f"BacksteppingKinematics params must have shape (n, 5), got {p.shape}")
        self.k1, self.k2, self.k3, self.ki1, self.ki2 = (p[:, i] for i in range(5))
        self._dt = 0.0
        self._z = np.zeros((p.shape[0], 2))
        self._prev: np.ndarray | None = None

    def reset(self, *, dt: float, horizon: float, n_runs: int) -> None:
        self._dt = float(dt)
        self._z = np.zeros((n_runs, 2))
        self._prev = None

    def kernel(self, *, dt: float, horizon: float, n_runs: int) -> LawKernel:
        """Rows [k1, k2, k3, ki1, ki2, dt]; state [started, z1, z2, e1_prev, e2_prev]."""
        n = self.k1.shape[0]
        params = np.column_stack([self.k1, self.k2, self.k3, self.ki1, self.ki2, np.full(n, float(dt))])
        return LawKernel(backstepping_step, params, np.zeros((n, 5)))

    def __call__(self, err: np.ndarray, ref: np.ndarray) -> np.ndarray:
        e12 = err[:, :2]
        if self._prev is not None:
            self._z += 0.5 * self._dt * (e12 + self._prev)
        self._prev = e12.copy()
        v_r, w_r = ref[..., 3], ref[..., 4]
        e3 = err[:, 2]
        v = v_r * np.cos(e3) + self.k1 * (e12[:, 0] + self.ki1 * self._z[:, 0])
        w = w_r + v_r * (self.k2 * (e12[:, 1] + self.ki2 * self._z[:, 1]) + self.k3 * np.sin(e3))
        return np.stack([v, w], axis=1)


@kernel
def backstepping_step(p, s, err, ref, out):
    """Compiled :meth:`BacksteppingKinematics.__call__` for one run."""
    k1, k2, k3, ki1, ki2, dt = p[0], p[1], p[2], p[3], p[4], p[5]
    if s[0] != 0.0:
        s[1] += 0.5 * dt * (err[0] + s[3])
        s[2] += 0.5 * dt * (err[1] + s[4])
    s[0] = 1.0
    s[3], s[4] = err[0], err[1]
    v_r, w_r, e3 = ref[3], ref[4], err[2]
    out[0] = v_r * math.cos(e3) + k1 * (err[0] + ki1 * s[1])
    out[1] = w_r + v_r * (k2 * (err[1] + ki2 * s[2]) + k3 * math.sin(e3))
