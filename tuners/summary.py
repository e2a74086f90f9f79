"""Summaries of a leaderboard: statistics per task and tuner, tables and convergence plots.

For each (task, budget) and tuner, over its seeds: median, mean, sd, best and
worst cost; the mean rank (tuners ranked by cost within each seed, 1 = best,
averaged); the median number of evaluations to reach within 5 % of the best cost
that any tuner found on that task and budget (and how many runs reached it); and
a two-sided test of the tuner against IGWO: the Wilcoxon signed-rank test paired
by seed when at least 5 seeds pair up, else the Mann-Whitney U test
(``scipy.stats``).
"""

from __future__ import annotations

import csv
import io
import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from tuners.leaderboard import LeaderboardRow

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
    mean: float
    sd: float
    best: float
    worst: float
    mean_rank: float
    evals_to_5pct: float  # median over runs; inf if fewer than half reached it
    reached_5pct: int
    p_vs_igwo: float  # NaN for IGWO itself or when no test applies
    test: str
    median_wall_time: float
    evals_per_second: float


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


def _test(ref: dict[int, float], other: dict[int, float]) -> tuple[float, str]:
    common = sorted(set(ref) & set(other))
    if len(common) >= 5:
        a = np.array([ref[s] for s in common])
        b = np.array([other[s] for s in common])
        if np.any(a != b):
            return float(stats.wilcoxon(a, b).pvalue), "wilcoxon"
        return 1.0, "wilcoxon"
    a, b = np.array(list(ref.values())), np.array(list(other.values()))
    if len(a) >= 2 and len(b) >= 2:
        return float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue), "mann-whitney"
    return math.nan, "-"


def summarise(rows: list[LeaderboardRow]) -> list[TunerSummary]:
    """One :class:`TunerSummary` per (task, budget, tuner), sorted by task, budget, mean rank."""
    groups: dict[tuple[str, int], list[LeaderboardRow]] = defaultdict(list)
    for r in rows:
        groups[(r.task, r.budget)].append(r)
    out: list[TunerSummary] = []
    for (task, budget), rs in sorted(groups.items()):
        best_any = min(r.best_cost for r in rs)
        target = best_any + WITHIN * abs(best_any)
        by_seed: dict[int, dict[str, float]] = defaultdict(dict)
        for r in rs:
            by_seed[r.seed][r.tuner] = r.best_cost
        ranks: dict[str, list[float]] = defaultdict(list)
        for costs in by_seed.values():
            names = sorted(costs)
            for name, rank in zip(names, stats.rankdata([costs[n] for n in names]), strict=True):
                ranks[name].append(float(rank))
        per_tuner: dict[str, list[LeaderboardRow]] = defaultdict(list)
        for r in rs:
            per_tuner[r.tuner].append(r)
        ref = {r.seed: r.best_cost for r in per_tuner.get(REFERENCE, [])}
        group = []
        for name, trs in per_tuner.items():
            c = np.array([r.best_cost for r in trs])
            reach = np.array([_evals_to_reach(r.history, target) for r in trs])
            if name == REFERENCE or not ref:
                p, test = math.nan, "-"
            else:
                p, test = _test(ref, {r.seed: r.best_cost for r in trs})
            walls = np.array([r.wall_time for r in trs])
            group.append(
                TunerSummary(
                    task=task,
                    budget=budget,
                    tuner=name,
                    runs=len(trs),
                    median=float(np.median(c)),
                    mean=float(np.mean(c)),
                    sd=float(np.std(c, ddof=1)) if len(c) > 1 else 0.0,
                    best=float(np.min(c)),
                    worst=float(np.max(c)),
                    mean_rank=float(np.mean(ranks[name])),
                    evals_to_5pct=float(np.median(reach)),
                    reached_5pct=int(np.isfinite(reach).sum()),
                    p_vs_igwo=p,
                    test=test,
                    median_wall_time=float(np.median(walls)),
                    evals_per_second=float(sum(r.evaluations for r in trs) / max(walls.sum(), 1e-12)),
                )
            )
        out.extend(sorted(group, key=lambda s: (s.mean_rank, s.median)))
    return out


COLUMNS = (
    ("tuner", "tuner", "{}"),
    ("runs", "runs", "{}"),
    ("median", "median cost", "{:.4e}"),
    ("mean", "mean", "{:.4e}"),
    ("sd", "sd", "{:.2e}"),
    ("best", "best", "{:.4e}"),
    ("worst", "worst", "{:.4e}"),
    ("mean_rank", "mean rank", "{:.2f}"),
    ("evals_to_5pct", "evals to 5%", "{:.0f}"),
    ("reached_5pct", "reached", "{}"),
    ("p_vs_igwo", "p vs igwo", "{:.3f}"),
    ("evals_per_second", "evals/s", "{:.0f}"),
)


def _cells(s: TunerSummary) -> list[str]:
    out = []
    for attr, _, fmt in COLUMNS:
        v = getattr(s, attr)
        if isinstance(v, float) and not math.isfinite(v):
            out.append("-" if math.isnan(v) else "never")
        else:
            out.append(fmt.format(v))
    return out


def _by_group(summaries):
    groups = defaultdict(list)
    for s in summaries:
        groups[(s.task, s.budget)].append(s)
    return groups


def to_text(summaries: list[TunerSummary]) -> str:
    """Fixed-width tables, one per (task, budget), for the terminal."""
    lines = []
    for (task, budget), ss in _by_group(summaries).items():
        header = [h for _, h, _ in COLUMNS]
        body = [_cells(s) for s in ss]
        widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(header)]
        lines.append(f"task {task}, budget {budget} evaluations")
        lines.append(
            "  ".join(h.rjust(w) if i else h.ljust(w) for i, (h, w) in enumerate(zip(header, widths, strict=True)))
        )
        lines.append("  ".join("-" * w for w in widths))
        for r in body:
            lines.append(
                "  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths, strict=True)))
            )
        lines.append("")
    return "\n".join(lines)


def to_markdown(summaries: list[TunerSummary]) -> str:
    """Markdown tables, one per (task, budget)."""
    lines = []
    for (task, budget), ss in _by_group(summaries).items():
        lines.append(f"### {task}, budget {budget} evaluations\n")
        lines.append("| " + " | ".join(h for _, h, _ in COLUMNS) + " |")
        lines.append("|" + "|".join("---" if i == 0 else "---:" for i in range(len(COLUMNS))) + "|")
        for s in ss:
            lines.append("| " + " | ".join(_cells(s)) + " |")
        lines.append("")
    return "\n".join(lines)


def to_csv(summaries: list[TunerSummary]) -> str:
    """All summaries as CSV (raw numbers, one row per task, budget and tuner)."""
    buf = io.StringIO()
    fields = list(TunerSummary.__dataclass_fields__)
    writer = csv.writer(buf)
    writer.writerow(fields)
    for s in summaries:
        writer.writerow([getattr(s, f) for f in fields])
    return buf.getvalue()


def plot_convergence(rows: list[LeaderboardRow], task: str, budget: int, path: str | Path) -> Path:
    """PNG: median and interquartile band of best-so-far cost against evaluations, per tuner."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rs = [r for r in rows if r.task == task and r.budget == budget]
    grid = np.unique(np.linspace(1, budget, 200).round())
    fig = Figure(figsize=(7, 4.5), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for name in sorted({r.tuner for r in rs}):
        curves = np.array([best_so_far(r.history, grid) for r in rs if r.tuner == name])
        with np.errstate(all="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                med = np.nanmedian(curves, axis=0)
                q1, q3 = np.nanpercentile(curves, 25, axis=0), np.nanpercentile(curves, 75, axis=0)
        (line,) = ax.plot(grid, med, lw=1.6, label=f"{name} ({curves.shape[0]} seeds)")
        ax.fill_between(grid, q1, q3, color=line.get_color(), alpha=0.15, lw=0)
    ax.set_yscale("log")
    ax.set_xlabel("evaluations (episodes)")
    ax.set_ylabel("best cost so far")
    ax.set_title(f"{task}: median and interquartile range over seeds")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
