"""Algorithm-specific checks beyond the shared conformance suite."""

import time

import numpy as np
import pytest

from tuners import make_tuner
from tuners.contract.conformance import CHECKS, RecordingObjective, sphere


@pytest.mark.parametrize("check", CHECKS, ids=[c.__name__ for c in CHECKS])
def test_igwo_with_two_draws_conforms(check):
    check(lambda seed: make_tuner("igwo", seed=seed, shared_draw=False))


def test_igwo_eq36_coefficients():
    tuner = make_tuner("igwo", seed=0)
    for t in (0, 5, 40):
        r1, r2 = tuner._coefficients(t, (3, 200, 11))
        assert r1 is r2  # r1 = r2: one shared draw (the default reading)
        floor = 0.165 * np.exp(-t / 11)
        assert r1.min() >= floor and r1.max() <= 0.835 + floor
        assert r1.mean() == pytest.approx(0.835 / 2 + floor, abs=0.01)
    r1, r2 = make_tuner("igwo", seed=0, shared_draw=False)._coefficients(3, (3, 50, 11))
    assert not np.array_equal(r1, r2)


def test_gwo_draws_fresh_uniform_coefficients():
    r1, r2 = make_tuner("gwo", seed=0)._coefficients(0, (3, 400, 5))
    assert not np.array_equal(r1, r2)
    assert 0 <= r1.min() and r1.max() <= 1 and r1.mean() == pytest.approx(0.5, abs=0.01)


def test_gwo_iterations_fit_the_budget():
    rec = RecordingObjective()
    make_tuner("gwo", seed=0, population=7).minimize(rec, np.tile([-1.0, 1.0], (2, 1)), 30)
    assert [p.shape[0] for p in rec.points] == [7, 7, 7, 7, 2]  # the last iteration is cut


def test_pso_respects_its_velocity_limit():
    rec = RecordingObjective()
    bounds = np.tile([-5.0, 5.0], (3, 1))
    make_tuner("pso", seed=0, population=10, vmax_fraction=0.1).minimize(rec, bounds, 200)
    steps = np.abs(np.diff(np.stack(rec.points), axis=0))
    assert steps.max() <= 0.1 * 10.0 + 1e-12


def test_pso_constriction_defaults():
    t = make_tuner("pso")
    assert (t.options["inertia"], t.options["cognitive"], t.options["social"]) == (0.7298, 1.49618, 1.49618)


def test_tuner_result_reports_name_options_and_speed():
    res = make_tuner("cma", seed=4, population=8).minimize(sphere, np.tile([-1.0, 1.0], (3, 1)), 40)
    assert res.name == "cma" and res.options == {"seed": 4, "population": 8, "sigma0": 0.3}
    assert res.wall_time > 0 and res.evaluations_per_second > 0 and res.budget == 40


def _sleeping(x):
    time.sleep(0.1)
    return sphere(x)


def _spinning(x):
    start = time.process_time()
    while time.process_time() - start < 0.1:
        pass
    return sphere(x)


def test_tuner_result_tells_cpu_seconds_from_wall_seconds():
    bounds = np.tile([-1.0, 1.0], (2, 1))
    slept = make_tuner("random", seed=0).minimize(_sleeping, bounds, 3)  # one batch of 3: 0.1 s asleep
    spun = make_tuner("random", seed=0).minimize(_spinning, bounds, 3)  # 0.1 s on a core
    assert slept.wall_time >= 0.1 and 0 <= slept.cpu_time < slept.wall_time / 2  # asleep: wall, not CPU
    assert spun.cpu_time >= 0.1


def test_history_has_evaluation_resolution():
    from tuners.contract.base import EvaluationBudget

    budget = EvaluationBudget(10)
    budget.take(4)
    budget.record(np.zeros((4, 2)), np.array([5.0, 3.0, 4.0, 1.0]))
    budget.take(3)
    budget.record(np.zeros((3, 2)), np.array([2.0, 0.5, 0.7]))
    budget.take(3)
    budget.record(np.zeros((3, 2)), np.array([9.0, 9.0, 9.0]))
    assert budget.history == [(1, 5.0), (2, 3.0), (4, 1.0), (6, 0.5), (7, 0.5), (10, 0.5)]
    assert budget.best_cost == 0.5
