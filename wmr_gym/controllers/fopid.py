"""The FOPID kinematic loop of the hybrid controller (paper eq. 24, docs/design.md#the-hybrid-controller)."""

from __future__ import annotations

import math

import numpy as np

import wmr_gym.libm as libm
from wmr_gym.controllers.base import KinematicLaw, LawKernel
from wmr_gym.fractional import (
    FractionalMemory,
    channel_block_size,
    channel_state_size,
    fractional_step2,
    n_modes,
    pack_channel,
)
from wmr_gym.jit import kernel
from wmr_gym.loops.layout import REF_WIDTH

__all__ = ["fopid", "FOPIDKinematics", "fopid_kinematics_step"]


def fopid(e: np.ndarray, e_int: np.ndarray, e_der: np.ndarray, kp, ki, kd) -> np.ndarray:
    """C(e) = kp e + ki D^-lambda e + kd D^mu e (eq. 24), given the fractional terms."""
    return kp * e + ki * e_int + kd * e_der


class FOPIDKinematics(KinematicLaw):
    """Two FOPID loops sharing one parameter set, each with its own memory.

    ``V_c = v_d cos(e3) + C_V(e1)`` and
    ``omega_c = omega_d + C_w(e3 + atan(e2 / L))``: the along-track error drives the
    speed, the heading error plus a line-of-sight term of the cross-track error
    (look-ahead L) drives the turn rate.

    Parameters
    ----------
    params : ndarray (n, 5)
        kp, ki, kd, lambda, mu per run.
    lookahead : float
        L, m.
    """

    def __init__(self, params: np.ndarray, lookahead: float) -> None:
        p = np.atleast_2d(np.asarray(params, dtype=float))
        self.kp, self.ki, self.kd = p[:, 0:1], p[:, 1:2], p[:, 2:3]
        self.lam, self.mu = p[:, 3], p[:, 4]
        self.lookahead = float(lookahead)
        self._memory: FractionalMemory | None = None

    def reset(self, *, dt: float, horizon: float, n_runs: int) -> None:
        self._memory = FractionalMemory(self.lam, self.mu, 2, dt, horizon)

    def kernel(self, *, dt: float, horizon: float, n_runs: int) -> LawKernel:
        """Rows [kp, ki, kd, L, channel block (shared by both loops)]; state: two channel memories."""
        n, j = self.lam.shape[0], n_modes(dt, horizon)
        params = np.empty((n, 4 + channel_block_size(j)))
        params[:, 0], params[:, 1], params[:, 2] = self.kp[:, 0], self.ki[:, 0], self.kd[:, 0]
        params[:, 3] = self.lookahead
        params[:, 4:] = pack_channel(self.lam, self.mu, dt, horizon)  # its per-mode view needs a contiguous block
        state = np.zeros((n, 2 * channel_state_size(j)))
        return LawKernel(fopid_kinematics_step, params, state, tail_memory=(float(dt), float(horizon)))

    def __call__(self, err: np.ndarray, ref: np.ndarray) -> np.ndarray:
        e = np.empty((err.shape[0], 2))
        e[:, 0] = err[:, 0]
        e[:, 1] = err[:, 2] + libm.atan(err[:, 1] / self.lookahead)
        e_int, e_der = self._memory(e)
        c = fopid(e, e_int, e_der, self.kp, self.ki, self.kd)
        c[:, 0] += ref[..., 3] * np.cos(err[:, 2])
        c[:, 1] += ref[..., 4]
        return c


@kernel
def fopid_kinematics_step(p, s, err, ref, out):
    """Compiled :meth:`FOPIDKinematics.__call__` for one run (rows of :meth:`FOPIDKinematics.kernel`)."""
    kp, ki, kd, lookahead = p[0], p[1], p[2], p[3]
    e_v = err[0]
    e_w = err[2] + math.atan(err[1] / lookahead)
    # both loops share the orders; the loop's tail row, if any, follows the reference sample
    i_v, d_v, i_w, d_w = fractional_step2(p, 4, s, 0, e_v, e_w, ref, REF_WIDTH)
    out[0] = kp * e_v + ki * i_v + kd * d_v + ref[3] * math.cos(err[2])
    out[1] = kp * e_w + ki * i_w + kd * d_w + ref[4]
