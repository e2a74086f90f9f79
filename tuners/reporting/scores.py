"""The across-task aggregate drawn: its markdown table and the performance-profile figure."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tuners.analysis.scores import TAUS, normalised_scores, stratified_iqm
from tuners.harness.rows import LeaderboardRow
from tuners.reporting.plotting import new_axes, save


def aggregate_markdown(rows: list[LeaderboardRow]) -> str:
    """Markdown: per budget, the IQM of normalised scores across tasks with its interval, per tuner."""
    lines = []
    for budget, tuners in sorted(normalised_scores(rows).items()):
        tasks = sorted({t for per in tuners.values() for t in per})
        full = {n: per for n, per in tuners.items() if set(per) == set(tasks)}
        lines += [f"### across tasks, budget {budget} ({len(tasks)} task(s): {', '.join(tasks)})\n"]
        lines += [
            "| tuner | runs | IQM of normalised scores | 95 % CI | runs with score <= 0.1 |",
            "|---|---:|---:|---:|---:|",
        ]
        ranked = []
        for name, per in full.items():
            point, lo, hi = stratified_iqm(per)
            pooled = np.concatenate(list(per.values()))
            ranked.append((point, name, pooled.size, lo, hi, float(np.mean(pooled <= 0.1))))
        for point, name, n, lo, hi, good in sorted(ranked):
            ci = "-" if math.isnan(lo) else f"[{lo:.3f}, {hi:.3f}]"
            lines.append(f"| {name} | {n} | {point:.3f} | {ci} | {good:.2f} |")
        lines.append("")
        lines.append(
            "- score = (cost - best cost found) / (median random-search cost - best cost found), per task: "
            "0 = the best found, 1 = random search's median; interval: stratified bootstrap over runs within tasks."
        )
        left = sorted(set(tuners) - set(full))
        if left:
            lines.append(f"- left out (not run on every task of this budget): {', '.join(left)}")
        lines.append("")
    return "\n".join(lines)


def plot_profiles(rows: list[LeaderboardRow], budget: int, path: str | Path) -> Path | None:
    """PNG: performance profiles (fraction of runs with normalised score <= tau) of one budget."""
    tuners = normalised_scores(rows).get(budget)
    if not tuners:
        return None
    fig, ax = new_axes()
    tasks = sorted({t for per in tuners.values() for t in per})
    for name, per in sorted(tuners.items()):
        if set(per) != set(tasks):
            continue
        pooled = np.concatenate(list(per.values()))
        ax.plot(TAUS, (pooled[None, :] <= TAUS[:, None]).mean(axis=1), lw=1.6, label=name)
    ax.set_ylim(0, 1)
    return save(
        fig,
        ax,
        path,
        xlabel="normalised score tau (0 = best found, 1 = random search's median)",
        ylabel="fraction of runs with score <= tau",
        title=f"performance profiles, budget {budget}, {len(tasks)} task(s)",
    )
