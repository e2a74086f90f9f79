"""Landscape cards: what a multistart bounded descent says of a problem (docs/design.md#problems-that-discriminate).

From ``starts`` scrambled-Sobol points of the unit box, L-BFGS-B (scipy's, with
bounds) descends on forward finite differences: one batch of d + 1 rollouts per
value and gradient, the step ``h = 1e-7`` in unit coordinates (taken backwards at
an upper bound), about the square root of the double precision times the
cost's relative noise floor. A card reports

* the distinct end costs, clustered (two ends within ``cluster_rtol`` relative
  of each other are one, :data:`CLUSTER_RTOL` = 0.1 % by default; with the starts that
  reached each);
* the share of starts that end within 1 % of the best end;
* rollouts per descent (median and max);
* the share of descents that end at a diverged run;
* how many parameters of the best end sit on a bound (within ``1e-6`` of it in
  unit coordinates);

The best end is the best these starts reached, not the problem's optimum: descents from
other starts can end lower (on the wide figure-8, one reaches 46 % below its card's best).

And a label: "one basin, optimum on the bounds" when at least 90 % of the
non-diverged starts end within 1 % of the best and at least half its parameters
sit on a bound; "one basin" or "multimodal (N distinct ends)" otherwise.

:func:`landscape_card` takes the evaluation as a callable on unit-box points and
returns data; the study builds that callable for each of its problems
(``python -m tuners.study --cards``) and its report draws the table.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

__all__ = ["LandscapeCard", "landscape_card", "descend", "cluster_costs", "WITHIN", "FD_STEP", "CLUSTER_RTOL"]

WITHIN = 0.01  # "within 1 % of the best"
#: Two end costs within this relative distance of each other are one "distinct end" of a card.
CLUSTER_RTOL = 1e-3
FD_STEP = 1e-7
BOUND_TOL = 1e-6

#: (U (n, d) unit-box points) -> (costs (n,), diverged (n,) bool)
Evaluate = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class LandscapeCard:
    """One problem's card (module docstring); ``clusters`` are (cost, starts) pairs, best first."""

    problem: str
    dim: int
    starts: int
    best_cost: float
    clusters: tuple[tuple[float, int], ...]
    share_within: float
    rollouts_median: float
    rollouts_max: int
    diverged_share: float
    on_bounds: int
    label: str
    seconds: float = math.nan

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> LandscapeCard:
        return cls(**{**d, "clusters": tuple(tuple(c) for c in d["clusters"])})


def _value_and_gradient(evaluate: Evaluate, u: np.ndarray, counter: list[int]) -> tuple[float, np.ndarray]:
    d = u.size
    steps = np.where(u + FD_STEP <= 1.0, FD_STEP, -FD_STEP)
    batch = np.vstack([u, u + np.diag(steps)])
    costs, _ = evaluate(batch)
    counter[0] += d + 1
    return float(costs[0]), (costs[1:] - costs[0]) / steps


def descend(evaluate: Evaluate, u0: np.ndarray, *, maxiter: int = 200) -> tuple[np.ndarray, float, bool, int]:
    """One bounded L-BFGS-B descent from ``u0``: (end point, end cost, whether it diverged, rollouts)."""
    counter = [0]
    res = minimize(
        lambda u: _value_and_gradient(evaluate, np.clip(u, 0.0, 1.0), counter),
        u0,
        jac=True,
        method="L-BFGS-B",
        bounds=[(0.0, 1.0)] * u0.size,
        options={"maxiter": maxiter, "ftol": 1e-12, "gtol": 1e-14},  # costs are ~1e-4 to 1e-9: scale-free stops
    )
    end = np.clip(res.x, 0.0, 1.0)
    cost, diverged = evaluate(end[None])
    return end, float(cost[0]), bool(diverged[0]), counter[0] + 1


def cluster_costs(costs: np.ndarray, rtol: float) -> tuple[tuple[float, int], ...]:
    """Sorted finite costs grouped when each is within ``rtol`` (relative) of the group's first: (first, count)."""
    out: list[list] = []
    for c in np.sort(costs[np.isfinite(costs)]):
        if out and c <= out[-1][0] * (1 + rtol) + 1e-300:
            out[-1][1] += 1
        else:
            out.append([float(c), 1])
    return tuple((c, n) for c, n in out)


def landscape_card(
    name: str, evaluate: Evaluate, dim: int, *, starts: int = 32, seed: int = 0, cluster_rtol: float = CLUSTER_RTOL
) -> LandscapeCard:
    """The card of a problem whose evaluation on the unit box is ``evaluate`` (module docstring)."""
    import time

    if starts < 2:
        raise ValueError(f"a landscape card needs at least 2 starts, got {starts}")
    t0 = time.perf_counter()
    points = qmc.Sobol(dim, scramble=True, seed=seed).random(starts)
    ends, costs, diverged, rollouts = zip(*(descend(evaluate, u0) for u0 in points), strict=True)
    ends_arr, cost_arr, diverged = np.array(ends), np.array(costs), np.array(diverged)
    best_i = int(np.argmin(cost_arr))
    best = float(cost_arr[best_i])
    within = cost_arr <= best * (1 + WITHIN)
    alive = ~diverged
    on_bounds = int(np.sum((ends_arr[best_i] <= BOUND_TOL) | (ends_arr[best_i] >= 1 - BOUND_TOL)))
    clusters = cluster_costs(cost_arr, cluster_rtol)
    share_alive = float(within[alive].mean()) if alive.any() else 0.0
    if share_alive >= 0.9:
        label = "one basin, optimum on the bounds" if on_bounds >= dim / 2 else "one basin"
    else:
        label = f"multimodal ({len(clusters)} distinct ends)"
    return LandscapeCard(
        problem=name,
        dim=dim,
        starts=starts,
        best_cost=best,
        clusters=clusters,
        share_within=float(within.mean()),
        rollouts_median=float(np.median(rollouts)),
        rollouts_max=int(max(rollouts)),
        diverged_share=float(diverged.mean()),
        on_bounds=on_bounds,
        label=label,
        seconds=time.perf_counter() - t0,
    )
