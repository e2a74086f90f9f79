"""Tracking cost and metrics (docs/design.md#cost-and-metrics).

MSE over the episode's control samples, per component: mean(e_x^2), mean(e_y^2),
mean(e_theta^2) (m^2, m^2, rad^2; the paper labels them m and rad). The cost is
their weighted sum plus an optional control-effort term. A run that diverged gets
``worst * (2 - t_div / T)``: worse than any run that did not (``worst`` bounds those,
:attr:`SimConfig.worst_tracking_cost`), and worse the earlier it diverged, so an
optimiser still sees a slope among bad gains. No NaN ever comes out.
"""

from __future__ import annotations

import numpy as np

from wmr_gym.config import SimConfig

__all__ = ["tracking_cost"]


def tracking_cost(
    mse: np.ndarray,
    effort: np.ndarray,
    diverged: np.ndarray,
    diverge_time: np.ndarray,
    duration: float,
    sim: SimConfig,
) -> np.ndarray:
    """Cost per run from its MSE triple (n, 3), effort (n,) and divergence (n,)."""
    w = np.asarray(sim.mse_weights)
    cost = mse @ w + sim.effort_weight * effort
    if not diverged.any() and np.isfinite(cost).all():  # the usual batch: no entry to replace
        return cost
    penalty = sim.worst_tracking_cost * (2.0 - np.clip(diverge_time / duration, 0.0, 1.0))
    return np.where(diverged | ~np.isfinite(cost), penalty, cost)
