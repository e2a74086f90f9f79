"""Summaries of a leaderboard: statistics per task and tuner, tables and convergence plots.

For each (task, budget) and tuner, over its runs (one a seed): median cost with a
bootstrap 95 % interval, interquartile mean (IQM) with its interval, mean, sd,
best and worst; the mean rank (tuners ranked by cost within each seed, 1 = best,
averaged: descriptive only); the median number of evaluations to come within 5 %
of the best cost that any tuner found on that task and budget ("never" when fewer
than half of the runs got there; the lower median, so exactly half is enough) and
how many runs did; and the comparison with the reference tuner (IGWO):

* ``p_improve``: P(a run of this tuner ends below a run of IGWO), ties one half;
* ``p_holm``: the two-sided Mann-Whitney U test against IGWO, Holm-corrected over
  the comparisons of the table (:mod:`tuners.analysis.statistics` says why unpaired: the
  seed seeds only the tuner, so runs of two tuners share nothing to pair by).

A statistic that cannot be computed (one run, no IGWO in the table, diverged runs
in an interval) is printed as "-" and a note under the table says why; an infinite
cost (every run diverged and scored inf) as "inf". A table whose rows come from
different code (package versions, backend or git revision, :mod:`tuners.harness.provenance`)
says so in a warning under it.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np
from scipy import stats

from tuners.analysis.statistics import bootstrap_ci, holm, iqm, mann_whitney, probability_of_improvement
from tuners.harness.rows import LeaderboardRow, fingerprint

__all__ = ["TunerSummary", "summarise", "best_so_far", "quartile_band"]

REFERENCE = "igwo"
WITHIN = 0.05


@dataclass
class TunerSummary:
    task: str
    budget: int
    tuner: str
    runs: int
    median: float
    median_ci_low: float
    median_ci_high: float
    iqm: float
    iqm_ci_low: float
    iqm_ci_high: float
    mean: float
    sd: float  # NaN with one run
    best: float
    worst: float
    mean_rank: float
    evals_to_5pct: float  # lower median over runs; inf if fewer than half reached it
    reached_5pct: int
    p_improve: float  # P(cost < IGWO's cost); NaN for IGWO itself or without IGWO
    p_mann_whitney: float  # raw two-sided p against IGWO
    p_holm: float  # Holm-corrected over the table's comparisons
    median_wall_time: float
    evals_per_second: float
    code_versions: tuple[str, ...] = ()  # distinct provenance fingerprints of the table's rows


def best_so_far(history: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Best cost after ``grid`` evaluations, from a history [[evals, best], ...] (NaN before the first)."""
    history = np.asarray(history, dtype=float).reshape(-1, 2)
    idx = np.searchsorted(history[:, 0], grid, side="right") - 1
    out = np.where(idx >= 0, history[np.clip(idx, 0, None), 1], np.nan)
    return out


def _evals_to_reach(history, target: float) -> float:
    history = np.asarray(history, dtype=float).reshape(-1, 2)
    hit = np.flatnonzero(history[:, 1] <= target)
    return float(history[hit[0], 0]) if hit.size else math.inf


def _lower_median(x: np.ndarray) -> float:
    """The lower median: finite when at least half of the values are (inf marks a run that never got there)."""
    s = np.sort(np.asarray(x, dtype=float))
    return float(s[(s.size - 1) // 2]) if s.size else math.nan


def _mean_ranks(rs: list[LeaderboardRow]) -> dict[str, float]:
    by_seed: dict[int, dict[str, float]] = defaultdict(dict)
    for r in rs:
        by_seed[r.seed][r.tuner] = r.best_cost
    ranks: dict[str, list[float]] = defaultdict(list)
    for costs in by_seed.values():
        names = sorted(costs)
        for name, rank in zip(names, stats.rankdata([costs[n] for n in names]), strict=True):
            ranks[name].append(float(rank))
    return {name: float(np.mean(v)) for name, v in ranks.items()}


def _summary(task, budget, name, trs, target, rank, ref_costs) -> TunerSummary:
    c = np.array([r.best_cost for r in trs], dtype=float)
    reach = np.array([_evals_to_reach(r.history, target) for r in trs])
    walls = np.array([r.wall_time for r in trs])
    compare = ref_costs is not None and name != REFERENCE
    with np.errstate(all="ignore"):
        sd = float(np.std(c, ddof=1)) if c.size > 1 and np.all(np.isfinite(c)) else math.nan
        mean = float(np.mean(c))
    return TunerSummary(
        task=task,
        budget=budget,
        tuner=name,
        runs=len(trs),
        median=float(np.median(c)),
        median_ci_low=(ci := bootstrap_ci(c, "median"))[0],
        median_ci_high=ci[1],
        iqm=iqm(c),
        iqm_ci_low=(ci := bootstrap_ci(c, "iqm"))[0],
        iqm_ci_high=ci[1],
        mean=mean,
        sd=sd,
        best=float(np.min(c)),
        worst=float(np.max(c)),
        mean_rank=rank,
        evals_to_5pct=_lower_median(reach),
        reached_5pct=int(np.isfinite(reach).sum()),
        p_improve=probability_of_improvement(c, ref_costs) if compare else math.nan,
        p_mann_whitney=mann_whitney(c, ref_costs) if compare else math.nan,
        p_holm=math.nan,
        median_wall_time=float(np.median(walls)),
        evals_per_second=float(sum(r.evaluations for r in trs) / max(walls.sum(), 1e-12)),
    )


def summarise(rows: list[LeaderboardRow]) -> list[TunerSummary]:
    """The leaderboard's numbers: one :class:`TunerSummary` per (task, budget, tuner).

    Parameters
    ----------
    rows : list of LeaderboardRow
        A store's rows (:func:`~tuners.harness.store.read_rows`), of any tasks and budgets.

    Returns
    -------
    list of TunerSummary
        Sorted by task, budget and mean rank: medians and IQMs with bootstrap intervals, the unpaired test
        against IGWO with Holm's correction, evaluations to targets.
    """
    groups: dict[tuple[str, int], list[LeaderboardRow]] = defaultdict(list)
    for r in rows:
        groups[(r.task, r.budget)].append(r)
    out: list[TunerSummary] = []
    for (task, budget), rs in sorted(groups.items()):
        finite = [r.best_cost for r in rs if math.isfinite(r.best_cost)]
        best_any = min(finite) if finite else math.inf
        target = best_any + WITHIN * abs(best_any) if finite else -math.inf
        ranks = _mean_ranks(rs)
        per_tuner: dict[str, list[LeaderboardRow]] = defaultdict(list)
        for r in rs:
            per_tuner[r.tuner].append(r)
        ref = per_tuner.get(REFERENCE)
        ref_costs = np.array([r.best_cost for r in ref]) if ref else None
        group = [_summary(task, budget, n, trs, target, ranks[n], ref_costs) for n, trs in per_tuner.items()]
        versions = tuple(sorted({fingerprint(r.provenance) for r in rs}))
        for s, p in zip(group, holm([s.p_mann_whitney for s in group]), strict=True):
            s.p_holm = float(p)
            s.code_versions = versions
        out.extend(sorted(group, key=lambda s: (s.mean_rank, s.median)))
    return out


# (header, cell) per column: what the terminal and Markdown tables show


def quartile_band(curves: np.ndarray):
    import warnings

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns before a tuner's first evaluation
        return (
            np.nanmedian(curves, axis=0),
            np.nanpercentile(curves, 25, axis=0),
            np.nanpercentile(curves, 75, axis=0),
        )
