"""What one episode of WMRTrack-v0 simulates: shared by the env and its vector env.

An episode is the problem's task and plant, unless the env was made with
``scenarios`` (plant variation, initial offset and noise drawn from the episode's
seed) or ``contexts`` (a trajectory and payload drawn at reset and shown in the
observation), or both.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from wmr_gym.problem import TuningProblem
from wmr_gym.simulator import SimResult
from wmr_gym.tasks.contexts import Context, ContextDistribution
from wmr_gym.tasks.scenarios import ScenarioDistribution, make_scenarios

__all__ = ["EpisodeSource"]


@lru_cache(maxsize=1024)
def _context_task(context: Context):
    return context.task()


@lru_cache(maxsize=1024)
def _context_features(context: Context) -> np.ndarray:
    return context.features()


class EpisodeSource:
    """Draws and simulates episodes for a batch of sub-envs."""

    def __init__(self, problem: TuningProblem, scenarios=None, contexts=None, split: str = "train") -> None:
        self.problem = problem
        self.scenarios: ScenarioDistribution | None = None if scenarios is None else make_scenarios(scenarios)
        if contexts is not None and not isinstance(contexts, ContextDistribution):
            if contexts is True or contexts == "default":
                contexts = ContextDistribution()
            elif isinstance(contexts, dict):
                contexts = ContextDistribution(**contexts)
            else:
                raise ValueError("contexts must be a ContextDistribution, a dict of its fields, True or None")
        self.contexts: ContextDistribution | None = contexts
        if contexts is not None:
            contexts.split(split)  # validates the name
        self.split = split
        if self.scenarios is not None and problem.plant != type(problem.plant)():
            raise ValueError("give the plant variation as scenarios, not as plant options too")
        self._task_features = problem.task.features()

    @property
    def contextual(self) -> bool:
        return self.contexts is not None

    @property
    def seeded(self) -> bool:
        """Whether an episode reads its seed: a noisy plant, drawn scenarios or contexts (else it is not drawn)."""
        return self.problem.plant.noisy or self.scenarios is not None or self.contexts is not None

    def draw_context(self, rng: np.random.Generator) -> Context | None:
        return self.contexts.sample(rng, self.split) if self.contexts is not None else None

    def observation(self, context: Context | None) -> np.ndarray:
        return (_context_features(context) if context is not None else self._task_features).copy()

    def run(self, gains: np.ndarray, contexts, episode_seeds, *, record: bool = False) -> SimResult:
        """Simulate n episodes: parameters (n, k), their contexts (or None) and episode seeds."""
        p = self.problem
        n = gains.shape[0]
        ctrl = p.build(gains)
        if not self.contextual and self.scenarios is None:
            return p.run(ctrl, seeds=list(episode_seeds) if p.plant.noisy else None, record=record)
        tasks = [_context_task(c) for c in contexts] if self.contextual else None
        plants = [c.plant() for c in contexts] if self.contextual else [p.plant] * n
        seeds = list(episode_seeds)
        offsets = None
        if self.scenarios is not None:
            drawn = [self.scenarios.sample(np.random.default_rng(s)) for s in episode_seeds]
            plants = [
                replace(
                    sc.plant,
                    mass_factor=sc.plant.mass_factor * base.mass_factor,
                    inertia_factor=sc.plant.inertia_factor * base.inertia_factor,
                    friction_factor=sc.plant.friction_factor * base.friction_factor,
                )
                for sc, base in zip(drawn, plants, strict=True)
            ]
            offsets = np.array([sc.initial_offset for sc in drawn])
            seeds = [sc.noise_seed for sc in drawn]
        noisy = any(pl.noisy for pl in plants)
        return p.run(
            ctrl,
            task=tasks,
            plant=plants,
            seeds=seeds if noisy else None,
            initial_offset=offsets,
            record=record,
        )
