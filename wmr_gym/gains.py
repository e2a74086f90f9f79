"""The 11-dimensional gain vector of the hybrid controller (docs/design.md#the-hybrid-controller).

The paper tunes "N = 11 parameters" but prints 5 FOPID values and 8 diagonal LQR
weights; we keep 11 and use the robot's left/right symmetry for R:

===== ========= ===================================== ==================
index name      meaning                               bounds (physical)
===== ========= ===================================== ==================
0     kp        FOPID proportional gain               [0, 1.5]  (paper)
1     ki        FOPID integral gain                   [0, 0.25] (paper)
2     kd        FOPID derivative gain                 [0, 0.75] (paper)
3     lambda    integral order                        [0, 0.1]  (paper)
4     mu        derivative order                      [0, 0.125] (paper)
5-8   q1..q4    Q = diag(q1, q2, q3, q4)              [0.1, 20]
9     r_force   R weight of F_L and F_R               [0.1, 20]
10    r_torque  R weight of tau_L and tau_R           [0.1, 20]
===== ========= ===================================== ==================

The controller itself takes the 13 values kp, ki, kd, lambda, mu, q1..q4, r1..r4
(full diagonal R), so the paper's published optimum runs exactly. The domain the
simulator accepts (orders in [0, 1], q >= 0, r > 0) and the checks of a parameter
matrix live in the controller's spec (:mod:`wmr_gym.controllers.catalog`,
``controller_spec("lqr_fopid").check_params``).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "GAIN_NAMES",
    "HYBRID_PARAM_NAMES",
    "DEFAULT_GAIN_BOUNDS",
    "PAPER_HYBRID_PARAMS",
    "PAPER_GAINS",
    "expand_gains",
    "action_to_gains",
    "gains_to_action",
]

GAIN_NAMES: tuple[str, ...] = (
    "kp",
    "ki",
    "kd",
    "lambda",
    "mu",
    "q1",
    "q2",
    "q3",
    "q4",
    "r_force",
    "r_torque",
)
HYBRID_PARAM_NAMES: tuple[str, ...] = GAIN_NAMES[:9] + ("r1", "r2", "r3", "r4")

DEFAULT_GAIN_BOUNDS: tuple[tuple[float, float], ...] = (
    (0.0, 1.5),
    (0.0, 0.25),
    (0.0, 0.75),
    (0.0, 0.1),
    (0.0, 0.125),
    (0.1, 20.0),
    (0.1, 20.0),
    (0.1, 20.0),
    (0.1, 20.0),
    (0.1, 20.0),
    (0.1, 20.0),
)

#: The paper's published optimum (section 5), as the 13 controller parameters.
#: The paper prints no derivative order mu; we take mu = 0 (D^0 is the plain
#: proportional-like term on e - e(0)), and report the spread over mu's range.
PAPER_HYBRID_PARAMS: np.ndarray = np.array(
    [0.8215, 0.09875, 0.3265, 0.02267, 0.0] + [2.895, 5.1181, 1.1147, 4.6028] + [12.5569, 11.2897, 3.6584, 7.5619]
)


#: The published values as the 11 tuned gains (each R pair by its mean; the paper's pairs differ, so this
#: is the nearest symmetric-R point, used as a warm start and a reference, not the published controller).
PAPER_GAINS: np.ndarray = np.r_[
    PAPER_HYBRID_PARAMS[:9],
    (PAPER_HYBRID_PARAMS[9] + PAPER_HYBRID_PARAMS[10]) / 2,
    (PAPER_HYBRID_PARAMS[11] + PAPER_HYBRID_PARAMS[12]) / 2,
]


def expand_gains(gains: np.ndarray) -> np.ndarray:
    """Map (n, 11) gain vectors to the controller's (n, 13) parameters (R symmetric)."""
    g = np.atleast_2d(np.asarray(gains, dtype=float))
    rf, rt = g[:, 9:10], g[:, 10:11]
    return np.concatenate([g[:, :9], rf, rf, rt, rt], axis=1)


def action_to_gains(action: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Affine map of actions in [-1, 1] onto the physical bounds (SB3's convention)."""
    lo, hi = bounds[:, 0], bounds[:, 1]
    return lo + 0.5 * (np.asarray(action, dtype=float) + 1.0) * (hi - lo)


def gains_to_action(gains: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Inverse of :func:`action_to_gains`."""
    lo, hi = bounds[:, 0], bounds[:, 1]
    return 2.0 * (np.asarray(gains, dtype=float) - lo) / (hi - lo) - 1.0
