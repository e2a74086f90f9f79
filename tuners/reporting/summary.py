"""Per-tuner summaries drawn: text, markdown and CSV tables, and the best-so-far figures."""

from __future__ import annotations

import csv
import io
import math
from collections import defaultdict
from dataclasses import fields
from pathlib import Path

import numpy as np

from tuners.analysis.summary import (
    REFERENCE,
    TunerSummary,
    best_so_far,
    quartile_band,
)
from tuners.harness.rows import LeaderboardRow
from tuners.reporting.plotting import new_axes, save


def _ci(lo: float, hi: float) -> str:
    return "-" if math.isnan(lo) else f"[{lo:.3e}, {hi:.3e}]"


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
    """The leaderboard as Markdown: one table per (task, budget), each with its notes.

    Parameters
    ----------
    summaries : list of TunerSummary
        What :func:`~tuners.analysis.summary.summarise` returns.

    Returns
    -------
    str
    """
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
    return plot_best_so_far(rs, grid, quartile_band, path, title=title)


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
