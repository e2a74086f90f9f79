"""A FOPID dynamic loop per velocity channel, for the BSC-FOPID baseline after [5]."""

from __future__ import annotations

import numpy as np

from wmr_gym.config import RobotParams
from wmr_gym.controllers.base import DynamicLaw, LawKernel
from wmr_gym.controllers.fopid import fopid
from wmr_gym.fractional import (
    FractionalMemory,
    channel_block_size,
    channel_state_len,
    channel_state_size,
    fractional_step,
    n_modes,
    pack_channel,
)
from wmr_gym.jit import kernel
from wmr_gym.model import InverseDynamics, inverse_dynamics_step, wheel_speed_pair, wheel_speeds

__all__ = ["FOPIDVelocityDynamics", "fopid_velocity_step"]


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
        self.inverse = InverseDynamics.of(robot)
        self._memories: list[FractionalMemory] = []

    def reset(self, *, dt: float, horizon: float, x: np.ndarray) -> None:
        self._memories = [FractionalMemory(self.p[:, 5 * c + 3], self.p[:, 5 * c + 4], 1, dt, horizon) for c in (0, 1)]

    def kernel(self, *, dt: float, horizon: float, x: np.ndarray) -> LawKernel:
        """Rows [gains of V (3), gains of omega (3), r, D, inverse dynamics (20), block V, block omega].

        State: the two channels' memories, then scratch for the wanted derivative (4).
        """
        p = self.p
        n = p.shape[0]
        head = np.column_stack(
            [p[:, 0:3], p[:, 5:8], np.tile([self.robot.wheel_radius, self.robot.track_width], (n, 1))]
        )
        blocks = [pack_channel(p[:, 5 * c + 3], p[:, 5 * c + 4], dt, horizon) for c in (0, 1)]
        params = np.concatenate([head, np.tile(self.inverse.packed(), (n, 1)), *blocks], axis=1)
        assert params.shape[1] == 28 + 2 * channel_block_size(n_modes(dt, horizon))
        state = np.zeros((n, 2 * channel_state_size(n_modes(dt, horizon)) + 4))
        return LawKernel(fopid_velocity_step, params, state)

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


@kernel
def fopid_velocity_step(p, s, command, x, out):
    """Compiled :meth:`FOPIDVelocityDynamics.__call__` for one run."""
    block_v = 28
    block_w = block_v + (p.shape[0] - block_v) // 2
    state_w = channel_state_len(p, block_v)
    xdot = s[2 * state_w : 2 * state_w + 4]
    e_v = command[0] - x[0]
    i_v, d_v = fractional_step(p, block_v, s, 0, e_v)
    e_w = command[1] - x[1]
    i_w, d_w = fractional_step(p, block_w, s, state_w, e_w)
    xdot[0] = p[0] * e_v + p[1] * i_v + p[2] * d_v
    xdot[1] = p[3] * e_w + p[4] * i_w + p[5] * d_w
    xdot[2], xdot[3] = wheel_speed_pair(xdot[0], xdot[1], p[6], p[7])
    inverse_dynamics_step(p, 8, xdot, x, out)
