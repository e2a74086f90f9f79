"""Anytime measures drawn: the ERT table and the runtime-ECDF and fixed-budget figures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tuners.analysis.anytime import (
    WITHIN,
    Targets,
    ecdf,
    ert,
    median_band,
    targets_for,
)
from tuners.harness.rows import LeaderboardRow
from tuners.reporting.plotting import new_axes, save
from tuners.reporting.summary import plot_best_so_far


def anytime_markdown(rows: list[LeaderboardRow]) -> str:
    """Markdown: per (task, budget) and tuner, ERT to within 20, 5 and 1 % of the best cost any run found,
    and the fraction of the (run, target) pairs of the 20 log-spaced targets hit by the end."""
    groups: dict[tuple[str, int], list[LeaderboardRow]] = {}
    for r in rows:
        groups.setdefault((r.task, r.budget), []).append(r)
    lines = []
    for (task, budget), rs in sorted(groups.items()):
        targets = targets_for(rs)
        if targets is None:
            lines += [f"### {task}, budget {budget}: anytime\n", "- no finite positive cost: no targets", ""]
            continue
        best = targets.values[-1]
        within = np.array([best * (1 + w) for w in WITHIN])
        head = " | ".join(f"ERT to {w:.0%}" for w in WITHIN)
        lines += [f"### {task}, budget {budget}: anytime\n", f"| tuner | runs | {head} | targets hit by the end |"]
        lines.append("|---|" + "---:|" * (len(WITHIN) + 2))
        for name in sorted({r.tuner for r in rs}):
            tr = [r for r in rs if r.tuner == name]
            e = ert(tr, within)
            cells = " | ".join("inf" if not math.isfinite(v) else f"{v:.0f}" for v in e)
            final = ecdf(tr, targets.values, np.array([float(max(r.evaluations for r in tr))]))[0]
            lines.append(f"| {name} | {len(tr)} | {cells} | {final:.2f} |")
        lines += [
            "",
            f"- ERT: evaluations spent by all runs until they hit the target (or ran out), over the runs that hit it; "
            f"inf if none did. Targets: {targets.values.size}, log-spaced from {targets.values[0]:.4g} "
            f"({targets.easy_from}) to {best:.4g} (the best cost found).",
            "",
        ]
    return "\n".join(lines)


def _plot_ecdf(rs: list[LeaderboardRow], targets: Targets, task: str, budget: int, path: Path) -> Path:
    grid = np.unique(np.geomspace(1, budget, 120).round())
    fig, ax = new_axes()
    for name in sorted({r.tuner for r in rs}):
        ax.plot(grid, ecdf([r for r in rs if r.tuner == name], targets.values, grid), lw=1.6, label=name)
    ax.set_xscale("log")
    ax.set_ylim(0, 1)
    span = f"targets from {targets.values[0]:.3g} to {targets.values[-1]:.3g}"
    return save(
        fig,
        ax,
        path,
        xlabel="evaluations (episodes)",
        ylabel=f"fraction of (run, target) pairs hit, {targets.values.size} targets",
        title=f"{task}: ECDF of runtimes ({span})",
    )


def _plot_fixed_budget(rs: list[LeaderboardRow], task: str, budget: int, path: Path) -> Path:
    grid = np.unique(np.linspace(1, budget, 100).round())
    title = f"{task}: fixed budget, median and its 95 % interval"
    return plot_best_so_far(rs, grid, lambda c: median_band(np.where(np.isnan(c), np.inf, c)), path, title=title)


def plot_anytime(rows: list[LeaderboardRow], task: str, budget: int, out: str | Path) -> list[Path]:
    """Write ``ecdf_<task>_<budget>.png`` and ``fixed_budget_<task>_<budget>.png``; returns their paths."""
    rs = [r for r in rows if r.task == task and r.budget == budget]
    targets = targets_for(rs)
    if targets is None:
        return []
    out = Path(out)
    return [
        _plot_ecdf(rs, targets, task, budget, out / f"ecdf_{task}_{budget}.png"),
        _plot_fixed_budget(rs, task, budget, out / f"fixed_budget_{task}_{budget}.png"),
    ]
