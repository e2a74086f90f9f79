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
  the comparisons of the table (:mod:`tuners.statistics` says why unpaired: the
  seed seeds only the tuner, so runs of two tuners share nothing to pair by).

A statistic that cannot be computed (one run, no IGWO in the table, diverged runs
in an interval) is printed as "-" and a note under the table says why; an infinite
cost (every run diverged and scored inf) as "inf". A table whose rows come from
different code (package versions, backend or git revision, :mod:`tuners.provenance`)
says so in a warning under it.
"""

from __future__ import annotations

import csv
import io
import math
from collections import defaultdict
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from scipy import stats

from tuners.leaderboard import LeaderboardRow
from tuners.plotting import new_axes, save
from tuners.provenance import fingerprint
from tuners.statistics import bootstrap_ci, holm, iqm, mann_whitney, probability_of_improvement

__all__ = ["TunerSummary", "summarise", "to_markdown", "to_csv", "to_text", "plot_convergence", "best_so_far"]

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
    """One :class:`TunerSummary` per (task, budget, tuner), sorted by task, budget, mean rank."""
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


def _ci(lo: float, hi: float) -> str:
    return "-" if math.isnan(lo) else f"[{lo:.3e}, {hi:.3e}]"


# (header, cell) per column: what the terminal and Markdown tables show
COLUMNS = (
    ("tuner", lambda s: s.tuner),
    ("runs", lambda s: str(s.runs)),
    ("median cost", lambda s: _num(s.median, "{:.4e}")),
    ("median 95% CI", lambda s: _ci(s.median_ci_low, s.median_ci_high)),
    ("IQM", lambda s: _num(s.iqm, "{:.4e}")),
    ("IQM 95% CI", lambda s: _ci(s.iqm_ci_low, s.iqm_ci_high)),
    ("sd", lambda s: _num(s.sd, "{:.2e}")),
    ("best", lambda s: _num(s.best, "{:.4e}")),
    ("worst", lambda s: _num(s.worst, "{:.4e}")),
    ("mean rank", lambda s: _num(s.mean_rank, "{:.2f}")),
    ("evals to 5%", lambda s: "never" if s.evals_to_5pct == math.inf else _num(s.evals_to_5pct, "{:.0f}")),
    ("reached", lambda s: str(s.reached_5pct)),
    (f"P(<{REFERENCE})", lambda s: _num(s.p_improve, "{:.2f}")),
    ("p (Holm)", lambda s: _num(s.p_holm, "{:.2g}")),
    ("evals/s", lambda s: _num(s.evals_per_second, "{:.0f}")),
)


def _num(v: float, fmt: str) -> str:
    if math.isnan(v):
        return "-"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return fmt.format(v)


def _by_group(summaries):
    groups = defaultdict(list)
    for s in summaries:
        groups[(s.task, s.budget)].append(s)
    return groups


def _notes(ss: list[TunerSummary]) -> list[str]:
    """What the table cannot show, and why."""
    notes = []
    tests = [s for s in ss if not math.isnan(s.p_holm)]
    if not any(s.tuner == REFERENCE for s in ss):
        notes.append(f"no {REFERENCE} runs in this table: no comparison with the reference")
    elif tests:
        notes.append(
            f"P(<{REFERENCE}): probability that a run ends below a {REFERENCE} run; p: two-sided Mann-Whitney U "
            f"against {REFERENCE}, unpaired (the seed seeds only the tuner), Holm-corrected over {len(tests)} tests"
        )
    few = sorted(s.tuner for s in ss if s.runs < 4)
    if few:
        notes.append(f"fewer than 4 runs ({', '.join(few)}): no bootstrap interval; one run: no sd and no test")
    diverged = sorted(s.tuner for s in ss if not math.isfinite(s.worst))
    if diverged:
        notes.append(f"runs with an infinite cost ({', '.join(diverged)}): no interval, they count as the worst")
    versions = ss[0].code_versions if ss else ()
    if len(versions) > 1:
        notes.append(
            f"WARNING: this table mixes rows from {len(versions)} code versions: "
            + "; ".join(f"({v})" for v in versions)
        )
    return notes


def _fixed_width(header: list[str], body: list[list[str]]) -> list[str]:
    widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(header)]

    def line(cells):
        return "  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths, strict=True)))

    return [line(header), "  ".join("-" * w for w in widths), *(line(r) for r in body)]


def to_text(summaries: list[TunerSummary]) -> str:
    """Fixed-width tables, one per (task, budget), for the terminal, each with its notes."""
    lines = []
    for (task, budget), ss in _by_group(summaries).items():
        lines.append(f"task {task}, budget {budget} evaluations")
        lines.extend(_fixed_width([h for h, _ in COLUMNS], [[cell(s) for _, cell in COLUMNS] for s in ss]))
        lines.extend(f"  note: {n}" for n in _notes(ss))
        lines.append("")
    return "\n".join(lines)


def to_markdown(summaries: list[TunerSummary]) -> str:
    """Markdown tables, one per (task, budget), each with its notes."""
    lines = []
    for (task, budget), ss in _by_group(summaries).items():
        lines.append(f"### {task}, budget {budget} evaluations\n")
        lines.append("| " + " | ".join(h for h, _ in COLUMNS) + " |")
        lines.append("|" + "|".join("---" if i == 0 else "---:" for i in range(len(COLUMNS))) + "|")
        for s in ss:
            lines.append("| " + " | ".join(cell(s).replace("|", "\\|") for _, cell in COLUMNS) + " |")
        lines.append("")
        lines.extend(f"- {n}" for n in _notes(ss))
        lines.append("")
    return "\n".join(lines)


def to_csv(summaries: list[TunerSummary]) -> str:
    """All summaries as CSV (raw numbers, one row per task, budget and tuner)."""
    buf = io.StringIO()
    names = [f.name for f in fields(TunerSummary)]
    writer = csv.writer(buf)
    writer.writerow(names)
    for s in summaries:
        writer.writerow([getattr(s, f) for f in names])
    return buf.getvalue()


def _quartile_band(curves: np.ndarray):
    import warnings

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns before a tuner's first evaluation
        return (
            np.nanmedian(curves, axis=0),
            np.nanpercentile(curves, 25, axis=0),
            np.nanpercentile(curves, 75, axis=0),
        )


def plot_best_so_far(rows: list[LeaderboardRow], grid: np.ndarray, band, path: str | Path, *, title: str) -> Path:
    """PNG: per tuner, ``band(curves) -> (centre, low, high)`` of the best-so-far curves on ``grid``."""
    fig, ax = new_axes()
    for name in sorted({r.tuner for r in rows}):
        curves = np.array([best_so_far(r.history, grid) for r in rows if r.tuner == name])
        if not np.isfinite(curves).any():
            continue
        centre, low, high = band(curves)
        (line,) = ax.plot(grid, centre, lw=1.6, label=f"{name} ({curves.shape[0]} runs)")
        ax.fill_between(grid, low, high, color=line.get_color(), alpha=0.15, lw=0)
    ax.set_yscale("log")
    return save(fig, ax, path, xlabel="evaluations (episodes)", ylabel="best cost so far", title=title)


def plot_convergence(rows: list[LeaderboardRow], task: str, budget: int, path: str | Path) -> Path:
    """PNG: median and interquartile band of best-so-far cost against evaluations, per tuner."""
    rs = [r for r in rows if r.task == task and r.budget == budget]
    grid = np.unique(np.linspace(1, budget, 200).round())
    title = f"{task}: median and interquartile range over seeds"
    return plot_best_so_far(rs, grid, _quartile_band, path, title=title)
