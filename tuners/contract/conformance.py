"""A reusable conformance suite that every registered tuner must pass.

In the manner of ``optuna.testing``: each ``check_*`` function takes a tuner
factory ``make(seed) -> Tuner`` and raises AssertionError when the tuner breaks
the contract of :class:`tuners.contract.base.Tuner`. ``tests/test_tuner_conformance.py``
runs all of them over ``available_tuners()``; a user who registers a tuner can
run them on it::

    from tuners.contract.conformance import CHECKS
    for check in CHECKS:
        check(lambda seed: MyTuner(seed=seed))
"""

from __future__ import annotations

import random
import sys
import warnings
from collections.abc import Callable

import numpy as np

from tuners.contract.base import Tuner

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
    "check_respects_an_objective_that_offers_no_native_env",
    "check_ask_tell_matches_minimize",
    "check_checkpoint_round_trip",
    "check_bad_tells_are_refused",
    "check_warm_start",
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


def check_respects_an_objective_that_offers_no_native_env(make: Factory, budget: int = 40) -> None:
    """An objective whose ``native_vector_env`` declines (returns None) is minimised through the asks.

    (The protocol of :mod:`tuners.algorithms.sb3_base`; a tuner without a native path ignores it.)
    """

    class Declines(RecordingObjective):
        def native_vector_env(self, num_envs, bounds):
            return None

    f = Declines(lambda x: 1000.0 * sphere(x))
    result = make(0).minimize(f, _box(3), budget)
    assert len(f.evaluated) == result.evaluations, "the tuner evaluated points it did not ask for"
    assert np.isclose(result.best_cost, 1000.0 * sphere(result.best_x[None])[0], rtol=1e-9)


def _drive(tuner, f, stop_after: int | None = None) -> int:
    """Ask and tell until done (or ``stop_after`` tells); returns the tells made."""
    tells = 0
    while not tuner.done and (stop_after is None or tells < stop_after):
        x = tuner.ask()
        tuner.tell(x, f(x))
        tells += 1
    return tells


def _same(a, b) -> bool:
    return (
        np.array_equal(a.best_x, b.best_x)
        and a.best_cost == b.best_cost
        and a.evaluations == b.evaluations
        and np.array_equal(a.history, b.history)
    )


def check_ask_tell_matches_minimize(make: Factory, budget: int = 130) -> None:
    """An outside ask/tell loop ends exactly where minimize does; each ask fits the remaining budget."""
    bounds = _box(4)
    reference = make(5).minimize(sphere, bounds, budget)
    tuner = make(5)
    tuner.start(bounds, budget)
    told = 0
    while not tuner.done:
        x = tuner.ask()
        assert 1 <= x.shape[0] <= budget - told and x.shape[1] == 4
        assert np.array_equal(tuner.ask(), x), "ask changed before a tell"
        tuner.tell(x, sphere(x))
        told += x.shape[0]
    assert _same(tuner.result(), reference), "ask/tell and minimize differ"


def check_checkpoint_round_trip(make: Factory, budget: int = 130) -> None:
    """A run stopped after any tell, saved as JSON and restored into a new tuner, ends as an uninterrupted one."""
    import json

    bounds = _box(3)
    reference = make(2).minimize(sphere, bounds, budget)
    for stop in (1, 3):
        first = make(2)
        first.start(bounds, budget)
        if _drive(first, sphere, stop) < stop:
            continue  # the run ended sooner
        state = json.loads(json.dumps(first.state_dict()))
        first.close()
        second = make(2)
        second.load_state_dict(state)
        _drive(second, sphere)
        assert _same(second.result(), reference), f"restored after {stop} tell(s), the run differs"


def check_bad_tells_are_refused(make: Factory) -> None:
    """tell with wrong rows or counts, before start or after done: a message, never a silent wrong state."""
    import pytest

    tuner = make(0)
    with pytest.raises(RuntimeError, match="start"):
        tuner.ask()
    tuner.start(_box(2), 30)
    x = tuner.ask()
    with pytest.raises(ValueError, match="cost"):
        tuner.tell(x, np.zeros(x.shape[0] + 1))
    with pytest.raises(ValueError, match="not asked|shape"):
        tuner.tell(x + 0.01 * (x < 0.5) - 0.01 * (x >= 0.5), sphere(x))
    with pytest.raises(ValueError, match="shape"):
        tuner.tell(x[:, :1], sphere(x))
    tuner.tell(x, np.full(x.shape[0], np.nan))  # NaN: the worst cost, as in minimize
    _drive(tuner, sphere)
    with pytest.raises(RuntimeError, match="done"):
        tuner.tell(x, sphere(x))
    with warnings.catch_warnings():  # a tuner that asked its whole budget in the NaN batch saw no finite cost:
        warnings.simplefilter("ignore", RuntimeWarning)  # it says so (tested in test_leaderboard_and_compare)
        assert tuner.result().evaluations <= 30
    state = tuner.state_dict()
    with pytest.raises(ValueError, match="cannot be loaded"):
        make(0).load_state_dict({**state, "tuner": "not-" + tuner.name})
    with pytest.raises(ValueError, match="version"):
        make(0).load_state_dict({**state, "version": 999})
    with pytest.raises(ValueError, match="not a tuner checkpoint"):
        make(0).load_state_dict({"weights": []})


def check_warm_start(make: Factory, budget: int = 60) -> None:
    """x0 is evaluated in the first batch; a wrong width names it; rows outside the bounds are clipped."""
    import pytest

    bounds = _box(3)
    x0 = np.array([[0.3, 0.3, 0.3]])  # the sphere's optimum
    f = RecordingObjective()
    result = make(0).minimize(f, bounds, budget, x0=x0)
    # evaluated in the first batch (to rounding: scipy's DE and cma work in the box scaled to [0, 1])
    assert np.abs(f.points[0] - x0).max(axis=1).min() < 1e-12, "x0 is not in the first batch"
    assert result.best_cost < 1e-20
    with pytest.raises(ValueError, match=r"\(k, 3\)"):
        make(0).minimize(sphere, bounds, budget, x0=np.zeros((1, 4)))
    with pytest.warns(UserWarning, match="clipped"):
        make(0).minimize(sphere, bounds, budget, x0=np.array([[9.0, 0.3, 0.3]]))


CHECKS = (
    check_same_seed_same_result,
    check_global_rngs_untouched,
    check_budget_never_exceeded,
    check_points_inside_bounds,
    check_improves_on_sphere,
    check_dimensions,
    check_survives_non_finite_costs,
    check_respects_an_objective_that_offers_no_native_env,
    check_ask_tell_matches_minimize,
    check_checkpoint_round_trip,
    check_bad_tells_are_refused,
    check_warm_start,
)
