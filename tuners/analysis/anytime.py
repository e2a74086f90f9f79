"""Anytime performance: fixed-target runtimes (ERT, ECDFs) and fixed-budget curves, per task and budget.

A single target ("evals to 5 %") says little about how a tuner behaves over its
run. As COCO and IOHanalyzer do, we judge runs over many targets:

* the targets are :data:`N_TARGETS` costs spaced logarithmically from the median
  final cost of random search on the task (the easiest) down to the best cost any
  run found (the hardest); without random search in the table, from the median
  final cost of the worst tuner;
* a run's runtime to a target is the number of evaluations after which its best
  cost so far is at or below it (its budget, censored, if never);
* ERT (expected running time) to a target = the evaluations that all runs spent
  until they hit it or ran out, divided by the number of runs that hit it
  (Hansen et al., COCO); infinite if none did;
* the ECDF of runtimes: for each evaluation count, the fraction of (run, target)
  pairs already hit;
* the fixed-budget curve: the median best cost so far against evaluations, with a
  distribution-free 95 % interval of the median from order statistics.

:func:`plot_anytime` writes the ECDF and fixed-budget figures beside the
convergence plot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from tuners.harness.rows import LeaderboardRow

__all__ = [
    "N_TARGETS",
    "WITHIN",
    "Targets",
    "targets_for",
    "runtimes",
    "ert",
    "ecdf",
    "median_band",
]

N_TARGETS = 20
EASY_REFERENCE = "random"
#: ERT columns of the summary: within these fractions of the best cost any run found.
WITHIN = (0.20, 0.05, 0.01)


@dataclass(frozen=True)
class Targets:
    """The targets of one (task, budget): costs, easiest first, and where the easy end came from."""

    values: np.ndarray
    easy_from: str


def _final(rows: list[LeaderboardRow]) -> np.ndarray:
    return np.array([r.best_cost for r in rows], dtype=float)


def targets_for(rows: list[LeaderboardRow], n: int = N_TARGETS) -> Targets | None:
    """Log-spaced targets for the rows of one (task, budget); None if there are no positive finite costs."""
    costs = _final(rows)
    finite = costs[np.isfinite(costs) & (costs > 0)]
    if finite.size == 0:
        return None
    hard = float(finite.min())
    reference = [r for r in rows if r.tuner == EASY_REFERENCE and math.isfinite(r.best_cost)]
    if reference:
        easy, source = float(np.median(_final(reference))), f"median final cost of {EASY_REFERENCE}"
    else:
        by_tuner: dict[str, list[float]] = {}
        for r in rows:
            if math.isfinite(r.best_cost):
                by_tuner.setdefault(r.tuner, []).append(r.best_cost)
        easy = max(float(np.median(v)) for v in by_tuner.values())
        source = "median final cost of the worst tuner (no random search in the table)"
    if not easy > hard:
        easy = hard * 1.0001  # every tuner ended at the same cost: one narrow band of targets
    return Targets(values=np.geomspace(easy, hard, n), easy_from=source)


def runtimes(history, targets: np.ndarray, spent: int) -> tuple[np.ndarray, np.ndarray]:
    """(evaluations to reach each target, hit mask) of one run; a miss counts all ``spent`` evaluations."""
    h = np.asarray(history, dtype=float).reshape(-1, 2)
    best = np.minimum.accumulate(h[:, 1]) if h.size else np.array([])
    out = np.full(targets.shape, float(spent))
    hit = np.zeros(targets.shape, dtype=bool)
    for j, t in enumerate(targets):
        idx = np.flatnonzero(best <= t)
        if idx.size:
            out[j], hit[j] = h[idx[0], 0], True
    return out, hit


def ert(rows: list[LeaderboardRow], targets: np.ndarray) -> np.ndarray:
    """Expected running time (evaluations) to each target over the runs; inf where no run hit it."""
    spent = np.zeros(targets.shape)
    hits = np.zeros(targets.shape)
    for r in rows:
        rt, hit = runtimes(r.history, targets, r.evaluations)
        spent += rt
        hits += hit
    with np.errstate(divide="ignore"):
        return np.where(hits > 0, spent / np.maximum(hits, 1), np.inf)


def ecdf(rows: list[LeaderboardRow], targets: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Fraction of (run, target) pairs hit within each evaluation count of ``grid``."""
    if not rows:
        return np.full(grid.shape, np.nan)
    times = [np.where(hit, rt, np.inf) for rt, hit in (runtimes(r.history, targets, r.evaluations) for r in rows)]
    all_times = np.concatenate(times)
    return (all_times[None, :] <= grid[:, None]).mean(axis=1)


def median_band(curves: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median over runs (axis 0) and a distribution-free interval from order statistics, per column.

    The interval [x_(l), x_(u)] holds the median with probability >= ``level``, with
    l, u from the binomial(n, 1/2) quantiles; with fewer than 6 runs it is the range.
    """
    x = np.sort(curves, axis=0)
    n = x.shape[0]
    med = np.median(curves, axis=0)
    if n < 6:
        return med, x[0], x[-1]
    lo = int(stats.binom.ppf((1 - level) / 2, n, 0.5))
    hi = int(stats.binom.isf((1 - level) / 2, n, 0.5))
    return med, x[max(lo - 1, 0)], x[min(hi, n - 1)]
