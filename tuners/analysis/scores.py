"""Across tasks: normalised scores, their IQM with stratified-bootstrap intervals, performance profiles.

After Agarwal et al., "Deep RL at the Edge of the Statistical Precipice" (NeurIPS
2021), written with numpy and scipy (rliable is archived). Costs of different tasks
are not comparable, so each run's final cost is normalised on its (task, budget):

    score = (cost - best) / (reference - best)

with ``best`` the lowest cost any run found there and ``reference`` the median
final cost of random search (without random search in the table, of the worst
tuner): 0 is the best found, 1 is random search's median; lower is better. Then,
per tuner and budget, over all its runs on all tasks:

* the interquartile mean (IQM) of the scores, with a 95 % interval from a
  stratified bootstrap (runs resampled within each task);
* the performance profile: the fraction of runs with score <= tau, for tau from 0
  to 1.5 (:func:`plot_profiles`).

Only tuners that ran on every task of a budget enter that budget's aggregate; the
table says which were left out.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import replace

import numpy as np
from scipy import stats

from tuners.analysis.anytime import EASY_REFERENCE
from tuners.analysis.statistics import BOOTSTRAP_RESAMPLES, iqm
from tuners.harness.rows import LeaderboardRow

__all__ = ["normalised_scores", "stratified_iqm", "TAUS"]

TAUS = np.linspace(0.0, 1.5, 151)


def normalised_scores(rows: list[LeaderboardRow], *, log: bool = False) -> dict[int, dict[str, dict[str, np.ndarray]]]:
    """{budget: {tuner: {task: scores of its runs}}}; tasks without finite costs are left out.

    ``log=True`` normalises the log costs instead, ``(log c - log best) / (log ref - log best)``: for
    costs that span decades (a local minimum 4x above the best is 0.6 decades, not 0.0 of a random
    median five decades up). Costs must then be > 0.
    """
    groups: dict[tuple[str, int], list[LeaderboardRow]] = defaultdict(list)
    for r in rows:
        groups[(r.task, r.budget)].append(r)
    out: dict[int, dict[str, dict[str, np.ndarray]]] = defaultdict(lambda: defaultdict(dict))
    for (task, budget), rs in groups.items():
        if log:
            rs = [replace(r, best_cost=math.log10(r.best_cost) if r.best_cost > 0 else -math.inf) for r in rs]
        finite = [r.best_cost for r in rs if math.isfinite(r.best_cost)]
        if not finite:
            continue
        best = min(finite)
        ref_rows = [r.best_cost for r in rs if r.tuner == EASY_REFERENCE and math.isfinite(r.best_cost)]
        if ref_rows:
            reference = float(np.median(ref_rows))
        else:
            medians = defaultdict(list)
            for r in rs:
                medians[r.tuner].append(r.best_cost)
            reference = max(float(np.median(v)) for v in medians.values())
        scale = reference - best if reference > best else max(abs(best), 1e-300)
        for tuner in {r.tuner for r in rs}:
            c = np.array([r.best_cost for r in rs if r.tuner == tuner], dtype=float)
            out[budget][tuner][task] = np.maximum((np.where(np.isnan(c), np.inf, c) - best) / scale, 0.0)
    return out


def stratified_iqm(per_task: dict[str, np.ndarray], *, seed: int = 0, level: float = 0.95):
    """(IQM, low, high) over the runs of all tasks; the interval resamples runs within each task."""
    pooled = np.concatenate(list(per_task.values()))
    point = iqm(pooled)
    if pooled.size < 4 or not np.all(np.isfinite(pooled)):
        return point, math.nan, math.nan
    rng = np.random.default_rng(seed)
    tasks = [np.sort(v) for _, v in sorted(per_task.items())]  # sorted: independent of the rows' order
    samples = np.concatenate([t[rng.integers(0, t.size, (BOOTSTRAP_RESAMPLES, t.size))] for t in tasks], axis=1)
    boot = stats.trim_mean(samples, 0.25, axis=1) if samples.shape[1] >= 4 else np.median(samples, axis=1)
    return point, float(np.quantile(boot, (1 - level) / 2)), float(np.quantile(boot, (1 + level) / 2))
