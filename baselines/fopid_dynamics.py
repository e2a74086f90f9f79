"""A FOPID dynamic loop per velocity channel, for the BSC-FOPID baseline after [5]."""

from __future__ import annotations

import numpy as np

from wmr_gym.config import RobotParams
from wmr_gym.controllers.base import DynamicLaw
from wmr_gym.controllers.fopid import fopid
from wmr_gym.fractional import FractionalMemory
from wmr_gym.model import InverseDynamics, wheel_speeds

__all__ = ["FOPIDVelocityDynamics"]


class FOPIDVelocityDynamics(DynamicLaw):
    """Two FOPID loops (eq. 24) on the velocity errors, turned into forces and torques.

    e_V = V_c - V and e_w = omega_c - omega each drive their own FOPID (own gains
    and orders), whose outputs are the commanded accelerations a_V (m/s^2) and
    a_w (rad/s^2). The wheels are asked for the matching accelerations
    ((a_V -+ a_w D/2) / r), and the inputs follow by inverting the nominal model
    (eq. 22): ``u = B^-1 (xdot_des - A x)``.

    Xu et al. ([5], Syst. Sci. Control Eng. 10(1) 134-141, 2022) put FOPIDs on the
    dynamic loop of a backstepping controller; their equations and gains are not
    available here, and this model inversion is our assumption of how the FOPID
    outputs become the four inputs of this paper's model.

    Parameters
    ----------
    params : ndarray (n, 10)
        kp, ki, kd, lambda, mu of the V loop, then of the omega loop.
    robot : RobotParams
        The nominal model.
    """

    def __init__(self, params: np.ndarray, robot: RobotParams) -> None:
        p = np.atleast_2d(np.asarray(params, dtype=float))
        if p.shape[1] != 10:
            raise ValueError(f"FOPIDVelocityDynamics params must have shape (n, 10), got {p.shape}")
        self.p = p
        self.robot = robot
        self.inverse = InverseDynamics(robot)
        self._memories: list[FractionalMemory] = []

    def reset(self, *, dt: float, horizon: float, x: np.ndarray) -> None:
        self._memories = [FractionalMemory(self.p[:, 5 * c + 3], self.p[:, 5 * c + 4], 1, dt, horizon) for c in (0, 1)]

    def __call__(self, command: np.ndarray, x: np.ndarray) -> np.ndarray:
        acc = np.empty_like(command)
        for c, mem in enumerate(self._memories):
            e = (command[:, c] - x[:, c])[:, None]
            e_int, e_der = mem(e)
            g = self.p[:, 5 * c : 5 * c + 3]
            acc[:, c] = fopid(e, e_int, e_der, g[:, 0:1], g[:, 1:2], g[:, 2:3])[:, 0]
        wheel_acc = wheel_speeds(acc[:, 0], acc[:, 1], self.robot)
        xdot_des = np.concatenate([acc, wheel_acc], axis=1)
        return self.inverse(xdot_des, x)
