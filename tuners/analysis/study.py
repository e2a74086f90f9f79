"""The study's tables as numbers: headlines, crossovers, targets, compute, revisions.

The study's design: docs/design.md#the-rl-study and docs/design.md#problems-that-discriminate.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from tuners.analysis.anytime import EASY_REFERENCE
from tuners.analysis.scores import normalised_scores, stratified_iqm
from tuners.analysis.statistics import iqm
from tuners.harness.rows import LeaderboardRow

__all__ = [
    "StudyContext",
    "TARGET_GAPS",
    "headline",
    "crossovers",
    "time_to_targets",
    "family_headlines",
    "unreferenced_budgets",
    "igwo_against_gwo",
    "revisions",
    "compute_per_evaluation",
    "ProblemCompute",
    "compute_per_problem",
    "compute_left",
    "by_cell",
    "CellStats",
    "cell_stats",
]


#: Targets: within 1 %, 5 % and 20 % of the best cost known on the task.
TARGET_GAPS: tuple[float, ...] = (0.01, 0.05, 0.2)


@dataclass(frozen=True)
class StudyContext:
    """What the tables need to know of the study, passed in by the experiment (tuners.experiments.study).

    ``methods``: the display order (metaheuristics first, then the RL agents); ``rl_methods``; ``families``:
    problem -> family; ``descriptions``: problem -> one line; ``settings``: the frozen settings, the first
    search's, the candidates, the searches and the unavailable methods, as the report prints them.
    """

    methods: tuple[str, ...]
    rl_methods: tuple[str, ...]
    families: Mapping[str, str] = field(default_factory=dict)
    descriptions: Mapping[str, str] = field(default_factory=dict)
    settings: Mapping[str, object] = field(default_factory=dict)

    def order(self, methods) -> list[str]:
        """Methods in the study's order, unknown ones last."""
        known = self.methods
        return sorted(set(methods), key=lambda m: (known.index(m) if m in known else len(known), m))

    def family_of(self, task: str) -> str:
        return self.families.get(task, "other")


def headline(rows: list[LeaderboardRow], *, log: bool = True) -> dict[int, dict[str, tuple[float, float, float]]]:
    """{budget: {method: (IQM, low, high)}} of normalised scores, for methods run on every task of that budget.

    ``log`` (the default): scores of the log costs (:func:`tuners.analysis.scores.normalised_scores`).
    """
    out: dict[int, dict[str, tuple[float, float, float]]] = {}
    for budget, methods in normalised_scores(rows, log=log).items():
        tasks = {t for per in methods.values() for t in per}
        out[budget] = {m: stratified_iqm(per) for m, per in methods.items() if set(per) == tasks}
    return out


def crossovers(
    head: dict[int, dict[str, tuple[float, float, float]]], ctx: StudyContext
) -> list[tuple[str, str, int | None, bool]]:
    """(RL method, other method, first budget where the RL method's IQM is lower or None, ahead from there on)."""
    budgets = sorted(head)
    methods = ctx.order({m for per in head.values() for m in per})
    out = []
    for rl in (m for m in methods if m in ctx.rl_methods):
        for other in (m for m in methods if m != rl):
            shared = [b for b in budgets if rl in head[b] and other in head[b]]
            wins = [b for b in shared if head[b][rl][0] < head[b][other][0]]
            first = wins[0] if wins else None
            stays = first is not None and all(head[b][rl][0] < head[b][other][0] for b in shared if b >= first)
            out.append((rl, other, first, stays))
    return out


def _reach(row: LeaderboardRow, target: float) -> tuple[float, float] | None:
    """(episodes, seconds) at which the run's best first came within ``target``; None if never."""
    seconds = row.extra.get("history_seconds", [])
    for i, (evals, best) in enumerate(row.history):
        if best <= target:
            return float(evals), float(seconds[i]) if i < len(seconds) else math.nan
    return None


def time_to_targets(rows: list[LeaderboardRow]) -> dict[tuple[str, str], dict]:
    """{(task, method): {"budget", "runs", gap: (hits, median episodes, median seconds)}} at its largest budget."""
    best_known = {}
    for r in rows:
        best_known[r.task] = min(best_known.get(r.task, math.inf), r.best_cost)
    out = {}
    by = defaultdict(list)
    for r in rows:
        by[(r.task, r.tuner)].append(r)
    for (task, method), rs in by.items():
        top = max(r.budget for r in rs)
        runs = [r for r in rs if r.budget == top]
        entry: dict = {"budget": top, "runs": len(runs)}
        for gap in TARGET_GAPS:
            hits = [h for h in (_reach(r, best_known[task] * (1 + gap)) for r in runs) if h is not None]
            if hits:
                entry[gap] = (len(hits), float(np.median([h[0] for h in hits])), float(np.median([h[1] for h in hits])))
            else:
                entry[gap] = (0, math.nan, math.nan)
        out[(task, method)] = entry
    return out


def by_cell(rows: list[LeaderboardRow]) -> dict[tuple[str, str, int], list[LeaderboardRow]]:
    g = defaultdict(list)
    for r in rows:
        g[(r.task, r.tuner, r.budget)].append(r)
    return g


def compute_per_evaluation(rows) -> dict[tuple[str, str], tuple[float, float, int, int]]:
    """{(task, method): (tuner ms per evaluation, simulator ms per evaluation, evaluations, episodes)}."""
    acc: dict[tuple[str, str], list[float]] = defaultdict(lambda: [0.0, 0.0, 0, 0])
    for r in rows:
        a = acc[(r.task, r.tuner)]
        a[0] += r.extra.get("tuner_seconds", math.nan)
        a[1] += r.extra.get("sim_seconds", math.nan)
        a[2] += r.evaluations
        a[3] += r.extra.get("sim_episodes", 0)
    return {k: (1e3 * t / n, 1e3 * s / n, int(n), int(e)) for k, (t, s, n, e) in acc.items() if n}


@dataclass(frozen=True)
class ProblemCompute:
    """What a problem's stored cells cost: ``cells`` of ``planned``, their summed core-seconds
    (:attr:`~tuners.harness.rows.LeaderboardRow.core_seconds`: CPU seconds, or wall seconds for rows that
    predate them), and each method's share of it (largest first)."""

    cells: int
    planned: int
    core_seconds: float
    shares: tuple[tuple[str, float], ...]


def compute_per_problem(rows, planned: Mapping[str, int]) -> dict[str, ProblemCompute]:
    """{problem: ProblemCompute} for every problem of ``planned`` (its cells in the grid), stored or not."""
    seconds: dict[str, dict[str, float]] = {t: defaultdict(float) for t in planned}
    counts: dict[str, int] = defaultdict(int)
    for r in rows:
        if r.task in seconds:
            seconds[r.task][r.tuner] += r.core_seconds
            counts[r.task] += 1
    out = {}
    for task, by_method in seconds.items():
        total = sum(by_method.values())
        shares = sorted(((m, s / total) for m, s in by_method.items()), key=lambda kv: -kv[1]) if total else []
        out[task] = ProblemCompute(counts[task], planned[task], total, tuple(shares))
    return out


def compute_left(rows, missing) -> dict[str, tuple[int, float]]:
    """{problem: (cells left, estimated core-seconds)} for the grid cells not stored, ``missing``: an iterable of
    (problem, method, budget).

    A missing cell costs its budget times the median seconds per evaluation of the stored cells of its problem
    and method at their largest stored budget (a method's cost per evaluation grows with its budget: TPE's does);
    with none of them stored, the median over every stored cell of its problem; with none, nan. One core each.
    """
    per_eval: dict[tuple[str, str, int], list[float]] = defaultdict(list)
    per_problem: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        if r.evaluations > 0:
            per_eval[(r.task, r.tuner, r.budget)].append(r.core_seconds / r.evaluations)
            per_problem[r.task].append(r.core_seconds / r.evaluations)
    largest: dict[tuple[str, str], int] = {}
    for task, method, budget in per_eval:
        largest[(task, method)] = max(budget, largest.get((task, method), budget))
    out: dict[str, list] = {}
    for task, method, budget in missing:
        top = largest.get((task, method))
        seconds = per_eval[(task, method, top)] if top is not None else per_problem.get(task, [])
        left = out.setdefault(task, [0, 0.0])
        left[0] += 1
        left[1] += budget * float(np.median(seconds)) if seconds else math.nan
    return {task: (n, s) for task, (n, s) in out.items()}


def family_headlines(rows, ctx: StudyContext) -> dict[str, dict]:
    """{family: headline of its problems' rows}, then "overall" (every problem)."""
    out = {}
    for family in sorted({ctx.family_of(r.task) for r in rows}):
        out[family] = headline([r for r in rows if ctx.family_of(r.task) == family])
    out["overall"] = headline(rows)
    return out


def unreferenced_budgets(rows) -> list[int]:
    """The budgets at which some problem of ``rows`` has no run of the reference (random search): there the
    headline's 1 is the worst method's median, not random search's (:func:`normalised_scores`)."""
    tasks: dict[int, set[str]] = defaultdict(set)
    referenced: dict[int, set[str]] = defaultdict(set)
    for r in rows:
        tasks[r.budget].add(r.task)
        if r.tuner == EASY_REFERENCE and math.isfinite(r.best_cost):
            referenced[r.budget].add(r.task)
    return sorted(b for b, ts in tasks.items() if ts - referenced[b])


def igwo_against_gwo(rows) -> dict[str, list[tuple[int, float, float]]]:
    """{problem: [(budget, IGWO's IQM final cost, GWO's), ...]} where both ran."""
    grid = by_cell(rows)
    out: dict[str, list[tuple[int, float, float]]] = {}
    for task in sorted({r.task for r in rows}):
        for b in sorted({r.budget for r in rows if r.task == task}):
            a, g = grid.get((task, "igwo", b)), grid.get((task, "gwo", b))
            if a and g:
                out.setdefault(task, []).append((b, iqm([r.best_cost for r in a]), iqm([r.best_cost for r in g])))
    return out


def revisions(rows) -> dict[str, int]:
    """{code revision (with "+dirty" if uncommitted changes): rows}."""
    out: dict[str, int] = defaultdict(int)
    for r in rows:
        p = r.provenance or {}
        rev = (p.get("git_revision") or "unknown")[:12] + ("+dirty" if p.get("git_dirty") else "")
        out[rev] += 1
    return dict(sorted(out.items()))


@dataclass(frozen=True)
class CellStats:
    """What the report says of one (problem, method, budget) cell of the study, over its runs."""

    runs: int
    iqm: float
    iqm_low: float
    iqm_high: float
    median: float
    tuner_seconds: float  # medians over the runs
    sim_seconds: float
    nominal_cost: float
    unseen_mean: float
    unseen_ratio: float  # median of unseen mean / nominal cost
    feasible_share: float | None  # None for a problem without limits
    diverged_share: float  # of the runs whose final gains diverge on the nominal task


def cell_stats(rows) -> dict[tuple[str, str, int], CellStats]:
    """{(task, method, budget): CellStats} of the study's rows (costs: the final cost, the fitness under limits)."""
    from tuners.analysis.statistics import bootstrap_ci

    out = {}
    for key, rs in sorted(by_cell(rows).items()):
        costs = [r.best_cost for r in rs]
        lo, hi = bootstrap_ci(costs, "iqm")
        limited = all("constraints" in r.extra for r in rs)

        def med(field: str, rs=rs) -> float:
            return float(np.median([r.extra.get(field, math.nan) for r in rs]))

        out[key] = CellStats(
            runs=len(rs),
            iqm=iqm(costs),
            iqm_low=lo,
            iqm_high=hi,
            median=float(np.median(costs)),
            tuner_seconds=med("tuner_seconds"),
            sim_seconds=med("sim_seconds"),
            nominal_cost=med("nominal_cost"),
            unseen_mean=med("unseen_mean"),
            unseen_ratio=float(np.median([r.extra["unseen_mean"] / r.extra["nominal_cost"] for r in rs])),
            feasible_share=float(np.mean([r.extra["constraints"]["feasible"] for r in rs])) if limited else None,
            diverged_share=float(np.mean([bool(r.metrics.get("diverged", False)) for r in rs])),
        )
    return out
