"""The portfolio's cells (:mod:`tuners.analysis.portfolio`) as Markdown: every cell, then the misses."""

from __future__ import annotations

from tuners.analysis.portfolio import TOLERANCE, PortfolioCell

__all__ = ["cells_table", "misses_summary"]


def cells_table(cells: list[PortfolioCell]) -> list[str]:
    """One line per cell: the winner and its IQM, the portfolio's delegate, IQM and gap, and whether it misses."""
    out = ["| grid | task | budget | winner (IQM) | auto runs | auto's IQM | gap | miss |",
           "|---|---|---:|---|---|---:|---:|---|"]  # fmt: skip
    for c in cells:
        source = f"{c.delegate}, {c.runs} own runs" if c.own_runs else f"{c.delegate}'s {c.runs} runs"
        out.append(f"| {c.grid} | {c.task} | {c.budget:,} | {c.winner} ({c.winner_iqm:.3f}) | {source} | "
                   f"{c.iqm:.3f} | {c.gap:+.3f} | {'**miss**' if c.miss else ''} |")  # fmt: skip
    return out


def misses_summary(cells: list[PortfolioCell]) -> list[str]:
    """How many cells are within the tolerance of their winner, and each miss in one line."""
    misses = [c for c in cells if c.miss]
    out = [f"{len(cells) - len(misses)} of {len(cells)} cells within {TOLERANCE} of the winner's normalised IQM; "
           f"{len(misses)} misses{':' if misses else '.'}", ""]  # fmt: skip
    out += [f"- {c.grid}, {c.task}, {c.budget:,} episodes: {c.delegate} {c.iqm:.3f} against {c.winner} "
            f"{c.winner_iqm:.3f} (gap {c.gap:.3f})" for c in misses]  # fmt: skip
    return out
