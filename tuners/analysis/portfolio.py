"""A portfolio tuner scored against the winner of every cell: where ``auto`` misses, and by how much.

A cell is one (task, budget) of one grid. Every method's runs there are normalised on the log scale
(:func:`tuners.analysis.scores.normalised_scores`: 0 is the best cost any run found, 1 random search's
median) and summarised by their IQM. The winner is the method of the lowest IQM. The portfolio's IQM is
that of its own runs when the grid holds them, else that of the runs of the tuner it delegates to there
(``delegate``: a function of the budget), which are the same runs bit for bit when it hands the whole run
to that tuner from the same seed (``auto`` does: ``tests/test_auto_tuner.py``). A cell is a miss when the
portfolio's IQM is more than ``tolerance`` (0.05 of the scale from the best to random search's median)
above the winner's.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from tuners.analysis.scores import normalised_scores
from tuners.analysis.statistics import iqm
from tuners.harness.rows import LeaderboardRow

__all__ = ["PortfolioCell", "score_portfolio", "TOLERANCE"]

#: A cell is a miss when the portfolio's normalised IQM exceeds the winner's by more than this.
TOLERANCE = 0.05


@dataclass(frozen=True)
class PortfolioCell:
    """The portfolio in one (task, budget) cell of a grid."""

    grid: str
    task: str
    budget: int
    winner: str
    winner_iqm: float
    delegate: str
    iqm: float
    own_runs: bool  # the portfolio's own runs (True) or its delegate's (False)
    runs: int

    @property
    def gap(self) -> float:
        return self.iqm - self.winner_iqm

    @property
    def miss(self) -> bool:
        return self.gap > TOLERANCE


def score_portfolio(
    rows: Iterable[LeaderboardRow],
    delegate: Callable[[int], str],
    *,
    grid: str,
    name: str = "auto",
) -> list[PortfolioCell]:
    """One :class:`PortfolioCell` per (task, budget) of ``rows`` where the portfolio or its delegate ran."""
    rows = list(rows)
    others = [r for r in rows if r.tuner != name]
    scores = normalised_scores(others, log=True)
    own = normalised_scores(others + [r for r in rows if r.tuner == name], log=True)
    cells = []
    for budget in sorted(scores):
        for task in sorted({t for per_task in scores[budget].values() for t in per_task}):
            iqms = {m: iqm(per_task[task]) for m, per_task in scores[budget].items() if task in per_task}
            winner = min(sorted(iqms), key=iqms.get)
            chosen = delegate(budget)
            mine = own[budget].get(name, {}).get(task)
            if mine is None and chosen not in iqms:
                continue
            value = iqm(mine) if mine is not None else iqms[chosen]
            runs = len(mine) if mine is not None else len(scores[budget][chosen][task])
            cells.append(PortfolioCell(grid, task, budget, winner, iqms[winner], chosen, value, mine is not None,
                                       runs))  # fmt: skip
    return cells
