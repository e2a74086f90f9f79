"""The LQR dynamic loop with feed-forward (paper eqs. 26-29, docs/design.md §4)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from wmr_gym.config import ControllerConfig, RobotParams
from wmr_gym.controllers.base import DynamicLaw, LawKernel
from wmr_gym.jit import fixed, kernel
from wmr_gym.lqr import lqr_gain_tangents, lqr_gains
from wmr_gym.model import InverseDynamics, inverse_dynamics_step, wheel_speed_pair, wheel_speeds

__all__ = ["LQRDynamics", "lqr_dynamics_step"]


class LQRDynamics(DynamicLaw):
    """Track x_ref = [V_c, omega_c, omega_L,c, omega_R,c] with LQR plus feed-forward.

    ``u = u_ff - K (x - x_ref)``, ``u_ff = B^-1 (xdot_ref - A x_ref)``, K from the
    Riccati equation (eqs. 28-29) for each run's Q and R. xdot_ref is the
    first-order ("dirty") derivative of the sampled x_ref with time constant
    ``config.derivative_filter``, discretised exactly: the filter state w moves by
    ``alpha (x_ref - w)`` per period (alpha = 1 - exp(-dt / tau)) and xdot_ref is that
    move divided by dt, so under the nominal model the plant, integrated exactly
    over the period, moves with w. The filter state starts at the measured x, so
    the feed-forward carries the start-up. With ``config.feedforward = False`` only the
    static friction term ``-B^-1 A x_ref`` remains.

    Parameters
    ----------
    q_diag, r_diag : ndarray (n, 4)
        Diagonals of Q and R per run.
    robot : RobotParams
        The controller's (nominal) model.
    config : ControllerConfig
    """

    def __init__(self, q_diag: np.ndarray, r_diag: np.ndarray, robot: RobotParams, config: ControllerConfig) -> None:
        self.robot = robot
        self.config = config
        self.inverse = InverseDynamics.of(robot)
        self.a, self.b = self.inverse.matrices
        self.q_diag = np.atleast_2d(np.asarray(q_diag, dtype=float))
        self.r_diag = np.atleast_2d(np.asarray(r_diag, dtype=float))
        self.k = lqr_gains(self.a, self.b, q_diag, r_diag)  # (n, 4, 4)
        self._filter_state: np.ndarray | None = None

    def reset(self, *, dt: float, horizon: float, x: np.ndarray) -> None:
        self._filter_state = np.array(x, dtype=float, copy=True)
        self._alpha = -np.expm1(-dt / self.config.derivative_filter)
        self._inv_dt = 1.0 / dt

    def kernel(self, *, dt: float, horizon: float, x: np.ndarray) -> LawKernel:
        """Rows [r, D, alpha, 1/dt, feedforward, K (16, row-major), inverse dynamics (20)].

        State: the filter w (4), then scratch for x_ref and xdot_ref (no allocation per step).
        """
        n = self.k.shape[0]
        head, inverse = _constant_rows(self.robot, self.config, float(dt))
        params = np.empty((n, head.size + 16 + inverse.size))  # the rows: [head, K, inverse], K the only per-run part
        params[:, : head.size] = head
        params[:, head.size : head.size + 16] = self.k.reshape(n, 16)
        params[:, head.size + 16 :] = inverse
        state = np.zeros((n, 12))
        state[:, :4] = x
        return LawKernel(lqr_dynamics_step, params, state)

    #: The columns of :meth:`kernel`'s rows that hold K (row-major).
    K_COLUMNS = slice(5, 21)

    def gain_tangents(self, dq: np.ndarray, dr: np.ndarray) -> np.ndarray:
        """dK (n, D, 16), row-major like :attr:`K_COLUMNS`, for D directions dQ = diag(dq), dR = diag(dr) (n, D, 4)."""
        dk = lqr_gain_tangents(self.a, self.b, self.r_diag, self.k, dq, dr)
        return dk.reshape(dk.shape[0], dk.shape[1], 16)

    def reference_state(self, command: np.ndarray) -> np.ndarray:
        """x_ref (n, 4) for commanded body speeds (n, 2)."""
        wheels = wheel_speeds(command[:, 0], command[:, 1], self.robot)
        return np.concatenate([command, wheels], axis=1)

    def __call__(self, command: np.ndarray, x: np.ndarray) -> np.ndarray:
        x_ref = self.reference_state(command)
        w = self._filter_state
        step = self._alpha * (x_ref - w)
        xdot_ref = step * self._inv_dt if self.config.feedforward else np.zeros_like(x_ref)
        w += step
        u_ff = self.inverse(xdot_ref, x_ref)
        return u_ff - (self.k * (x - x_ref)[:, None, :]).sum(axis=2)  # fixed order, as the compiled loop


@lru_cache(maxsize=64)
def _constant_rows(robot: RobotParams, config: ControllerConfig, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The parts of :meth:`LQRDynamics.kernel`'s rows no run's weights move: [r, D, alpha, 1/dt, feedforward] and
    the packed inverse dynamics (cached: an env step builds one controller a step)."""
    alpha = -np.expm1(-dt / config.derivative_filter)
    head = np.array([robot.wheel_radius, robot.track_width, alpha, 1.0 / dt, config.feedforward], dtype=float)
    inverse = np.array(InverseDynamics.of(robot).packed(), dtype=float)
    head.setflags(write=False)
    inverse.setflags(write=False)
    return head, inverse


@kernel
def lqr_dynamics_step(p, s, command, x, out):
    """Compiled :meth:`LQRDynamics.__call__` for one run (rows of :meth:`LQRDynamics.kernel`)."""
    w, x_ref, xdot_ref = s[0:4], s[4:8], s[8:12]
    x_ref[0], x_ref[1] = command[0], command[1]
    x_ref[2], x_ref[3] = wheel_speed_pair(command[0], command[1], fixed(p[0]), fixed(p[1]))
    for i in range(4):
        step = fixed(p[2]) * (x_ref[i] - w[i])
        xdot_ref[i] = step * fixed(p[3]) if p[4] != 0.0 else 0.0
        w[i] += step
    inverse_dynamics_step(p, 21, xdot_ref, x_ref, out)
    for i in range(4):
        fb = 0.0
        for j in range(4):
            fb += p[5 + 4 * i + j] * (x[j] - x_ref[j])
        out[i] -= fb
