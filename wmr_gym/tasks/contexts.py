"""Task-and-payload contexts for contextual tuning, with a fixed train/test split.

A :class:`Context` is a trajectory family (S-shape, circle, figure-8) with a
speed and a size, plus a payload. :class:`ContextDistribution` builds a pool of
contexts from its seed and splits it once: the first ``1 - test_fraction`` are the
training contexts, the rest are held out. ``WMRTrack-v0`` with ``contexts=...``
draws one per episode and shows it in the observation, so a policy can learn to
map a trajectory it has never seen to good gains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from wmr_gym.config import PlantOptions
from wmr_gym.tasks.trajectories import PAPER_TASKS, Task, circle, figure8, s_shape

__all__ = ["Context", "ContextDistribution", "FAMILIES", "CONTEXT_FEATURES"]

FAMILIES = PAPER_TASKS  # the paper's three shapes
CONTEXT_FEATURES = FAMILIES + ("speed", "size", "payload", "duration_min")
_BASE_SIZE = {"s_shape": 0.25, "circle": 0.5, "figure8": 1.0}  # arc radius, radius, width (m)


@dataclass(frozen=True)
class Context:
    """One trajectory and payload.

    family: one of FAMILIES; speed: reference speed, m/s (the figure-8's mean
    speed approximately); size: multiplier of the family's base size (S-shape arc
    radius 0.25 m, circle radius 0.5 m, figure-8 width 1 m); payload: mass factor
    of the plant (the inertia grows by half as much).
    """

    family: str
    speed: float
    size: float
    payload: float

    def task(self) -> Task:
        base = _BASE_SIZE[self.family] * self.size
        if self.family == "s_shape":
            return s_shape(speed=self.speed, radius=base)
        if self.family == "circle":
            return circle(radius=base, speed=self.speed)
        # the mean speed of x = w sin(a t), y = w/2 sin(2 a t) is ~0.95 w a
        return figure8(period=0.95 * 2 * math.pi * base / self.speed, width=base, height=base / 2)

    def plant(self) -> PlantOptions:
        return PlantOptions(mass_factor=self.payload, inertia_factor=1.0 + 0.5 * (self.payload - 1.0))

    def features(self) -> np.ndarray:
        one_hot = [1.0 if self.family == f else 0.0 for f in FAMILIES]
        return np.array([*one_hot, self.speed, self.size, self.payload, self.task().duration / 60.0], dtype=np.float32)


@dataclass(frozen=True)
class ContextDistribution:
    """A pool of contexts drawn from uniform ranges, split once into train and test."""

    families: tuple[str, ...] = FAMILIES
    speed: tuple[float, float] = (0.12, 0.22)
    size: tuple[float, float] = (0.7, 1.3)
    payload: tuple[float, float] = (0.8, 1.6)
    pool_size: int = 256
    test_fraction: float = 0.25
    seed: int = 0

    def __post_init__(self) -> None:
        bad = [f for f in self.families if f not in FAMILIES]
        if bad or not self.families:
            raise ValueError(f"unknown context families {bad}; valid: {list(FAMILIES)}")
        for name, low in (("speed", 0.0), ("size", 0.0), ("payload", 0.0)):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and low < lo <= hi):
                raise ValueError(f"ContextDistribution.{name} must be a range with {low} < low <= high")
        if not (isinstance(self.pool_size, int) and self.pool_size >= 2):
            raise ValueError("ContextDistribution.pool_size must be an integer >= 2")
        if not 0 < self.test_fraction < 1:
            raise ValueError("ContextDistribution.test_fraction must be in (0, 1)")

    @cached_property
    def pool(self) -> tuple[Context, ...]:
        rng = np.random.default_rng(self.seed)
        out = []
        for _ in range(self.pool_size):
            fam = self.families[int(rng.integers(len(self.families)))]
            u = rng.random(3)
            out.append(
                Context(
                    family=fam,
                    speed=float(self.speed[0] + (self.speed[1] - self.speed[0]) * u[0]),
                    size=float(self.size[0] + (self.size[1] - self.size[0]) * u[1]),
                    payload=float(self.payload[0] + (self.payload[1] - self.payload[0]) * u[2]),
                )
            )
        return tuple(out)

    def split(self, name: str) -> tuple[Context, ...]:
        """The "train" or "test" contexts (or "all")."""
        n_test = max(1, int(round(self.test_fraction * self.pool_size)))
        if name == "train":
            return self.pool[:-n_test]
        if name == "test":
            return self.pool[-n_test:]
        if name == "all":
            return self.pool
        raise ValueError(f"unknown split {name!r}; valid: ['train', 'test', 'all']")

    def sample(self, rng: np.random.Generator, split: str = "train") -> Context:
        contexts = self.split(split)
        return contexts[int(rng.integers(len(contexts)))]
