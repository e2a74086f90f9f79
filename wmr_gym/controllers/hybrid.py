"""The paper's hybrid controller: FOPID kinematic loop + LQR dynamic loop (section 3)."""

from __future__ import annotations

import numpy as np

from wmr_gym.config import ControllerConfig, RobotParams
from wmr_gym.controllers.base import CascadeController
from wmr_gym.controllers.fopid import FOPIDKinematics
from wmr_gym.controllers.lqr_tracking import LQRDynamics
from wmr_gym.gains import HYBRID_PARAM_NAMES, expand_gains

__all__ = ["HybridController"]


class HybridController(CascadeController):
    """LQR-FOPID for a batch of parameter sets.

    Parameters
    ----------
    params : ndarray (n, 13)
        kp, ki, kd, lambda, mu, q1..q4, r1..r4 per run (see :mod:`wmr_gym.gains`).
        Use :meth:`from_gains` for the 11-dim gain vectors.
    robot : RobotParams
        The model the controller designs with.
    config : ControllerConfig
    """

    param_names = HYBRID_PARAM_NAMES

    def __init__(
        self,
        params: np.ndarray,
        robot: RobotParams | None = None,
        config: ControllerConfig | None = None,
    ) -> None:
        p = np.atleast_2d(np.asarray(params, dtype=float))
        if p.shape[1] != len(HYBRID_PARAM_NAMES):
            raise ValueError(f"HybridController params must have shape (n, 13), got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError("HybridController params must be finite")
        robot = robot or RobotParams()
        config = config or ControllerConfig()
        self.params = p
        super().__init__(
            FOPIDKinematics(p[:, :5], config.lookahead),
            LQRDynamics(p[:, 5:9], p[:, 9:13], robot, config),
            n_runs=p.shape[0],
        )

    @classmethod
    def from_gains(cls, gains: np.ndarray, robot=None, config=None) -> HybridController:
        """Build from (n, 11) gain vectors (R = diag(r_force, r_force, r_torque, r_torque))."""
        return cls(expand_gains(gains), robot, config)
