"""The LQR dynamic loop with feed-forward (paper eqs. 26-29, DESIGN section 4)."""

from __future__ import annotations

import numpy as np

from wmr_gym.config import ControllerConfig, RobotParams
from wmr_gym.controllers.base import DynamicLaw
from wmr_gym.lqr import lqr_gains
from wmr_gym.model import InverseDynamics, dynamics_matrices, wheel_speeds

__all__ = ["LQRDynamics"]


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
        self.a, self.b = dynamics_matrices(robot)
        self.inverse = InverseDynamics(robot)
        self.k = lqr_gains(self.a, self.b, q_diag, r_diag)  # (n, 4, 4)
        self._filter_state: np.ndarray | None = None

    def reset(self, *, dt: float, horizon: float, x: np.ndarray) -> None:
        self._filter_state = np.array(x, dtype=float, copy=True)
        self._alpha = -np.expm1(-dt / self.config.derivative_filter)
        self._inv_dt = 1.0 / dt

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
        return u_ff - np.einsum("nij,nj->ni", self.k, x - x_ref)
