"""A reusable conformance suite that every registered tuner must pass.

In the manner of ``optuna.testing``: each ``check_*`` function takes a tuner
factory ``make(seed) -> Tuner`` and raises AssertionError when the tuner breaks
the contract of :class:`tuners.base.Tuner`. ``tests/test_tuner_conformance.py``
runs all of them over ``available_tuners()``; a user who registers a tuner can
run them on it::

    from tuners.testing import CHECKS
    for check in CHECKS:
        check(lambda seed: MyTuner(seed=seed))
"""

from __future__ import annotations

import random
import sys
from collections.abc import Callable

import numpy as np

from tuners.base import Tuner

__all__ = [
    "CHECKS",
    "RecordingObjective",
    "sphere",
    "check_same_seed_same_result",
    "check_global_rngs_untouched",
    "check_budget_never_exceeded",
    "check_points_inside_bounds",
    "check_improves_on_sphere",
    "check_dimensions",
    "check_survives_non_finite_costs",
    "check_respects_the_objective_it_is_given",
]

Factory = Callable[[int], Tuner]


def sphere(x: np.ndarray, centre: float = 0.3) -> np.ndarray:
    """Shifted sphere, minimum 0 at x = centre."""
    return ((np.asarray(x) - centre) ** 2).sum(axis=1)


class RecordingObjective:
    """Wraps an objective and keeps every point it was asked to evaluate."""

    def __init__(self, fn: Callable[[np.ndarray], np.ndarray] = sphere) -> None:
        self.fn = fn
        self.points: list[np.ndarray] = []

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.points.append(np.array(x, copy=True))
        return self.fn(x)

    @property
    def evaluated(self) -> np.ndarray:
        return np.vstack(self.points) if self.points else np.empty((0, 0))


def _box(d: int) -> np.ndarray:
    return np.tile([-5.0, 5.0], (d, 1))


def check_same_seed_same_result(make: Factory, budget: int = 120) -> None:
    a = make(3).minimize(sphere, _box(4), budget)
    b = make(3).minimize(sphere, _box(4), budget)
    assert a.best_cost == b.best_cost, (a.best_cost, b.best_cost)
    np.testing.assert_array_equal(a.best_x, b.best_x)
    np.testing.assert_array_equal(a.history, b.history)
    # the same tuner object run twice restarts from its seed
    t = make(3)
    first, second = t.minimize(sphere, _box(4), budget), t.minimize(sphere, _box(4), budget)
    assert first.best_cost == second.best_cost


def check_global_rngs_untouched(make: Factory, budget: int = 80) -> None:
    np_state = np.random.get_state()  # noqa: NPY002  (checking the legacy global RNG)
    py_state = random.getstate()
    torch = sys.modules.get("torch")
    torch_state = torch.get_rng_state() if torch is not None else None
    make(5).minimize(sphere, _box(3), budget)
    after = np.random.get_state()  # noqa: NPY002
    assert np.array_equal(np_state[1], after[1]) and np_state[2:] == after[2:], "numpy's global RNG was touched"
    assert random.getstate() == py_state, "Python's global RNG was touched"
    if torch_state is not None:
        assert bool((sys.modules["torch"].get_rng_state() == torch_state).all()), "torch's global RNG was touched"


def check_budget_never_exceeded(make: Factory) -> None:
    for budget in (1, 3, 7, 37, 101):
        rec = RecordingObjective()
        result = make(0).minimize(rec, _box(3), budget)
        n = rec.evaluated.shape[0]
        assert n <= budget, f"evaluated {n} points with budget {budget}"
        assert result.evaluations == n, (result.evaluations, n)
        assert result.history.shape[1] == 2 and np.all(np.diff(result.history[:, 0]) > 0)
        assert result.history[-1, 0] == n and np.all(np.diff(result.history[:, 1]) <= 0)
        assert result.best_cost == sphere(result.best_x[None, :])[0]


def check_points_inside_bounds(make: Factory, budget: int = 200) -> None:
    bounds = np.array([[0.0, 1.0], [-3.0, -2.0], [10.0, 1000.0]])
    rec = RecordingObjective(lambda x: ((x - bounds[:, 1]) ** 2).sum(axis=1))  # optimum on a corner
    make(1).minimize(rec, bounds, budget)
    pts = rec.evaluated
    assert np.all(pts >= bounds[:, 0]) and np.all(pts <= bounds[:, 1])


def check_improves_on_sphere(make: Factory, budget: int = 600) -> None:
    d = 5
    rng = np.random.default_rng(123)
    random_costs = sphere(rng.uniform(-5, 5, (2000, d)))
    result = make(2).minimize(sphere, _box(d), budget)
    assert result.best_cost < 0.1 * np.median(random_costs), (result.best_cost, np.median(random_costs))


def check_dimensions(make: Factory) -> None:
    for d, budget in ((1, 60), (30, 300)):
        result = make(0).minimize(sphere, _box(d), budget)
        assert result.best_x.shape == (d,) and np.isfinite(result.best_cost)
        assert result.evaluations <= budget


def check_survives_non_finite_costs(make: Factory, budget: int = 150) -> None:
    def hostile(x):
        c = sphere(x)
        c[x[:, 0] > 2.0] = np.nan
        c[x[:, 1] < -2.0] = np.inf
        return c

    result = make(0).minimize(hostile, _box(3), budget)
    assert np.isfinite(result.best_cost) and np.all(np.isfinite(result.history[:, 1][-1:]))
    assert result.best_x[0] <= 2.0 and result.best_x[1] >= -2.0


def check_respects_the_objective_it_is_given(make: Factory, budget: int = 40) -> None:
    """A subclass of ``wmr_gym.Objective`` that redefines the cost is what the tuner minimises and reports."""
    from wmr_gym import Objective, make_problem

    class Scaled(Objective):
        def __call__(self, gains):
            return 1000.0 * super().__call__(gains)

    objective = Scaled(make_problem("circle", sim={"dt": 0.2}))
    result = make(0).minimize(objective, objective.bounds, budget)
    assert np.isclose(result.best_cost, objective(result.best_x[None])[0], rtol=1e-9), (
        "best cost is not the objective's"
    )


CHECKS = (
    check_same_seed_same_result,
    check_global_rngs_untouched,
    check_budget_never_exceeded,
    check_points_inside_bounds,
    check_improves_on_sphere,
    check_dimensions,
    check_survives_non_finite_costs,
    check_respects_the_objective_it_is_given,
)
