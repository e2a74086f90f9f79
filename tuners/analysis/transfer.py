"""Whether tuned gains transfer: per controller, tuning plant and scoring plant, what the tuned runs score.

Takes the scores each cell recorded of its best gains on every scoring plant and returns the table's
entries: the median cost (a diverged run counts with its divergence penalty), the share that diverged,
and the median peak wheel torque of the runs that did not diverge (a diverged run's peak stops at its
divergence). No file is written and nothing is drawn here (:mod:`tuners.reporting.transfer` does that).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

__all__ = ["TransferRecord", "TransferEntry", "summarise_transfer"]


@dataclass(frozen=True)
class TransferRecord:
    """One tuned run: where it was tuned and its best gains' scores on each scoring plant.

    ``scores`` maps a scoring plant's label to ``{"cost", "diverged", "peak_torque", ...}``.
    """

    controller: str
    task: str
    tuner: str
    seed: int
    tuned_on: str
    scores: dict


@dataclass(frozen=True)
class TransferEntry:
    """One line of the table: the runs of one controller and task tuned on one plant, scored on another."""

    controller: str
    task: str
    tuned_on: str
    scored_on: str
    runs: int
    diverged: int
    median_cost: float
    best_cost: float
    median_peak_torque: float | None

    @property
    def divergence_rate(self) -> float:
        return self.diverged / self.runs if self.runs else float("nan")


def summarise_transfer(records: Iterable[TransferRecord], scored_on: Iterable[str]) -> list[TransferEntry]:
    """The entries of every (controller, task, tuned_on) group and scoring plant, in first-seen order."""
    groups: dict[tuple[str, str, str], list[TransferRecord]] = {}
    for r in records:
        groups.setdefault((r.controller, r.task, r.tuned_on), []).append(r)
    plants = tuple(scored_on)
    out = []
    for (controller, task, tuned_on), runs in groups.items():
        for plant in plants:
            scored = [r.scores[plant] for r in runs if plant in r.scores]
            if not scored:
                continue
            costs = np.array([s["cost"] for s in scored], dtype=float)
            diverged = np.array([bool(s["diverged"]) for s in scored])
            peaks = [float(s["peak_torque"]) for s, d in zip(scored, diverged, strict=True) if not d]
            out.append(
                TransferEntry(
                    controller=controller,
                    task=task,
                    tuned_on=tuned_on,
                    scored_on=plant,
                    runs=len(scored),
                    diverged=int(diverged.sum()),
                    median_cost=float(np.median(costs)),
                    best_cost=float(costs.min()),
                    median_peak_torque=float(np.median(peaks)) if peaks else None,
                )
            )
    return out
