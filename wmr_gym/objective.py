"""A plain batched objective for optimisers: (n, 11) physical gains -> (n,) costs."""

from __future__ import annotations

import numpy as np

from wmr_gym.problem import TuningProblem, make_problem
from wmr_gym.simulator import SimResult

__all__ = ["Objective", "make_objective"]


class Objective:
    """Cost of gain vectors on one :class:`TuningProblem` (the env's simulator and options).

    Calling it with an (n, 11) array of physical gains returns the (n,) costs
    (lower is better; finite for any finite input). Rows outside ``bounds`` are
    simulated as given: the bounds are the search box, not a constraint of the
    simulator. With a noisy plant every call uses the same noise for every row
    (common random numbers, from ``seed``), so candidates compare fairly.

    Attributes
    ----------
    bounds : ndarray (11, 2)
    problem : TuningProblem
    """

    def __init__(self, problem: TuningProblem, seed: int = 0) -> None:
        self.problem = problem
        self.bounds = problem.bounds.copy()
        self.seed = int(seed)

    @property
    def dim(self) -> int:
        return self.bounds.shape[0]

    def evaluate(self, gains: np.ndarray, *, record: bool = False) -> SimResult:
        """The full :class:`SimResult` (costs, MSE triples, peaks, optional traces)."""
        g = np.atleast_2d(np.asarray(gains, dtype=float))
        seeds = [self.seed] * g.shape[0] if self.problem.plant.noisy else None
        return self.problem.evaluate(g, seeds=seeds, record=record)

    def __call__(self, gains: np.ndarray) -> np.ndarray:
        return self.evaluate(gains).cost

    def __repr__(self) -> str:
        return f"Objective(task={self.problem.task.name!r}, dt={self.problem.sim.dt})"


def make_objective(task="s_shape", *, seed: int = 0, **options) -> Objective:
    """``make_objective(task=..., **options)`` with the options of ``gym.make("WMRTrack-v0")``.

    Options: robot, plant, controller, sim (dataclass or dict), bounds (11, 2),
    initial_offset (3,), task_kwargs; ``seed`` fixes the noise of a noisy plant.
    """
    return Objective(make_problem(task, **options), seed=seed)
