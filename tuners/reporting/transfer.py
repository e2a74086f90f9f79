"""The transfer table as markdown and CSV, and the figure of the paths (no statistic is computed here)."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tuners.analysis.transfer import TransferEntry
from tuners.reporting.plotting import new_axes, save
from wmr_gym.atomic import atomic_open

__all__ = ["transfer_markdown", "write_transfer_csv", "plot_paths", "CSV_HEADER"]

CSV_HEADER = (
    "controller",
    "task",
    "tuned_on",
    "scored_on",
    "runs",
    "diverged",
    "median_cost",
    "best_cost",
    "median_peak_torque",
)


def write_transfer_csv(entries: Sequence[TransferEntry], path: Path) -> None:
    with atomic_open(path) as fh:
        w = csv.writer(fh)
        w.writerow(CSV_HEADER)
        for e in entries:
            w.writerow([getattr(e, name) for name in CSV_HEADER])


def _cell(e: TransferEntry | None) -> str:
    if e is None:
        return "-"
    peak = "-" if e.median_peak_torque is None else f"{e.median_peak_torque:.3g}"
    return f"{e.median_cost:.3g} / {e.diverged}/{e.runs} / {peak}"


def transfer_markdown(entries: Sequence[TransferEntry], *, scored_on: Sequence[str], header: str) -> str:
    """Per task, a (controller, tuned on) x scoring plant table: median cost / diverged / median peak torque."""
    index = {(e.controller, e.task, e.tuned_on, e.scored_on): e for e in entries}
    lines = [header.rstrip(), ""]
    for task in dict.fromkeys(e.task for e in entries):
        lines += [f"## {task}", "", "| controller | tuned on | " + " | ".join(scored_on) + " |"]
        lines.append("|---|---|" + "---:|" * len(scored_on))
        for controller, tuned_on in dict.fromkeys((e.controller, e.tuned_on) for e in entries if e.task == task):
            cells = [_cell(index.get((controller, task, tuned_on, p))) for p in scored_on]
            lines.append(f"| {controller} | {tuned_on} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines) + "\n"


def plot_paths(reference: np.ndarray, paths: dict[str, np.ndarray], path: Path, *, title: str) -> Path:
    """The reference (T, 2) and each labelled path (T, 2) in the plane."""
    fig, ax = new_axes(figsize=(6.5, 5.5))
    ax.plot(reference[:, 0], reference[:, 1], "k--", lw=1.5, label="reference")
    for label, xy in paths.items():
        ax.plot(xy[:, 0], xy[:, 1], lw=1.2, label=label)
    ax.set_aspect("equal", adjustable="datalim")
    return save(fig, ax, path, xlabel="X [m]", ylabel="Y [m]", title=title)
