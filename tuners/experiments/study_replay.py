"""Committed study cells re-simulated at this code: does each row's best point still cost what it stored?

:func:`replay` rebuilds a row's problem from its recorded options (the study problem, its robust
scenarios) and evaluates its ``best_x`` alone, outside any budget: the nominal run's tracking cost
and divergence, and the tuning objective's value (the fitness under limits, the scenario mean of the
robust task). A row stores the nominal cost as the same single-run re-simulation gave it when the row
was made (``extra["nominal_cost"]``): equal bit for bit means the problem's code has not moved under
the row; a difference means a change moved what an episode computes (bump
:data:`wmr_gym.PROBLEM_VERSION` and regenerate, or revert). The stored ``best_cost`` is what the tuner
saw in a batch, whose last bits can differ from a run alone (the batched cost's matrix products), so it
is held to 1e-9 relative. ``sim`` overrides the problem's simulation settings, to ask what a changed
rule (the runaway rule turned on, say) would say of the stored points.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tuners.experiments.study import StudyCell, study_objective
from tuners.harness.rows import LeaderboardRow

__all__ = ["Replayed", "cell_of", "replay"]


@dataclass(frozen=True)
class Replayed:
    """What a row's best point gives now: the objective's ``value``, the nominal run's ``nominal_cost`` and
    whether it ``diverged``."""

    row: LeaderboardRow
    value: float
    nominal_cost: float
    diverged: bool

    @property
    def equal(self) -> bool:
        """The stored single-run nominal cost, bit for bit, and the stored best cost to 1e-9 relative."""
        stored = self.row.extra.get("nominal_cost")
        return stored == self.nominal_cost and bool(np.isclose(self.value, self.row.best_cost, rtol=1e-9, atol=0))

    @property
    def relabelled(self) -> bool:
        """The divergence flag differs from the stored one."""
        return self.diverged != self.row.diverged


def cell_of(row: LeaderboardRow) -> StudyCell:
    """The study cell a row is the result of (from its recorded options)."""
    opts = row.options
    return StudyCell(row.tuner, row.task, row.seed, row.budget, opts.get("options", {}),
                     robust_k=opts.get("robust_k", 8), test_k=opts.get("test_k", 32),
                     task_kwargs=opts.get("task_kwargs", {}))  # fmt: skip


def replay(row: LeaderboardRow, sim: dict[str, Any] | None = None) -> Replayed:
    """Re-simulate ``row``'s best point (module docstring); ``sim``: SimConfig fields to override."""
    cell = cell_of(row)
    objective = study_objective(cell, sim=sim)
    nominal = study_objective(replace(cell, task="s_shape"), sim=sim) if cell.problem.robust else objective
    x = np.asarray(row.best_x, dtype=float)[None, :]
    run = nominal.evaluate(x)
    return Replayed(row, float(objective(x)[0]), float(run.cost[0]), bool(run.diverged[0]))
