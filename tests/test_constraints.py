"""Constraints in the objective and the env: violations, Deb's rules, the penalty, bad input."""

import gymnasium as gym
import numpy as np
import pytest

from tuners.contract.registry import available_tuners, make_tuner
from tuners.harness.cells import CellSpec, run_cell
from wmr_gym import make_objective
from wmr_gym.constraints import CONSTRAINT_METRICS, Constraints, make_constraints

# its peak torque can be brought under tens of N m (the LQR loops' cannot: docs/design.md#constraints-and-pareto-fronts)
CTRL = "bsc_fopid"


def batch(objective, n=64, seed=0):
    rng = np.random.default_rng(seed)
    b = objective.bounds
    return b[:, 0] + rng.random((n, b.shape[0])) * (b[:, 1] - b[:, 0])


@pytest.fixture(scope="module")
def judged():
    f = make_objective("s_shape", controller=CTRL, constraints={"peak_torque": 60.0, "peak_force": 300.0})
    return f, f.assess(batch(f))


def test_violations_are_relative_and_zero_within_the_limits(judged):
    f, a = judged
    r = a.result
    assert a.names == ("peak_torque", "peak_force")
    np.testing.assert_allclose(a.violations[:, 0], np.maximum(r.peak_torque / 60.0 - 1, 0))
    np.testing.assert_allclose(a.violations[:, 1], np.maximum(r.peak_force / 300.0 - 1, 0))
    assert np.array_equal(a.feasible, (r.peak_torque <= 60.0) & (r.peak_force <= 300.0))
    assert 0 < a.feasible.sum() < len(a.feasible)  # the batch has both kinds, or the next tests prove nothing


def test_feasibility_rules_order_runs_as_deb(judged):
    f, a = judged
    feasible, v, fit, cost = a.feasible, a.violation, a.fitness, a.cost
    assert fit[feasible].max() < fit[~feasible].min()  # every feasible run beats every infeasible one
    np.testing.assert_array_equal(fit[feasible], cost[feasible])  # among feasible: the cost
    order = np.argsort(fit[~feasible])
    assert np.all(np.diff(v[~feasible][order]) >= 0)  # among infeasible: the smaller violation wins


def test_a_call_returns_the_fitness_and_the_cost_is_the_unconstrained_one(judged):
    f, a = judged
    x = batch(f)
    np.testing.assert_array_equal(f(x), a.fitness)
    np.testing.assert_array_equal(make_objective("s_shape", controller=CTRL)(x), a.cost)


def test_penalty_multiplies_the_cost_by_the_violation():
    f = make_objective("s_shape", controller=CTRL, constraints={"limits": {"peak_torque": 60.0}, "handling": "penalty"})
    a = f.assess(batch(f, 16))
    np.testing.assert_allclose(a.fitness, a.cost * (1 + 10.0 * a.violation))


@pytest.mark.parametrize(
    "spec, message",
    [
        ({"torque": 5.0}, "valid: \\['peak_torque'"),
        ({"peak_torque": 0.0}, "finite and > 0"),
        ({"peak_torque": -3.0}, "finite and > 0"),
        ({"peak_torque": float("inf")}, "finite and > 0"),
        ({"peak_torque": float("nan")}, "finite and > 0"),
        ({"peak_torque": "ten"}, "must be a number"),
        ({}, "at least one"),
        ({"limits": {"peak_torque": 5.0}, "handling": "death"}, "valid: \\['feasibility', 'penalty'\\]"),
        ({"limits": {"peak_torque": 5.0}, "penalty_weight": 0}, "penalty_weight"),
        ({"limits": {"peak_torque": 5.0}, "rho": 1}, "unknown constraints field"),
        ([("peak_torque", 5.0)], "must be a dict"),
    ],
)
def test_bad_constraints_are_value_errors_that_say_what_is_valid(spec, message):
    with pytest.raises(ValueError, match=message):
        make_objective("s_shape", constraints=spec)


def test_every_metric_can_be_constrained_and_the_json_form_round_trips():
    for name in CONSTRAINT_METRICS:
        c = make_constraints({name: 1.0})
        assert make_constraints(c.as_dict()) == c
    assert Constraints((("peak_torque", 5),)).limits == (("peak_torque", 5.0),)


def test_env_info_has_the_violations_and_the_reward_is_the_fitness():
    limits = {"peak_torque": 60.0}
    env = gym.make("WMRTrack-v0", controller=CTRL, constraints=limits)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    _, reward, _, _, info = env.step(action)
    f = make_objective("s_shape", controller=CTRL, constraints=limits)
    a = f.assess(np.asarray(info["gains"])[None])
    assert reward == -a.fitness[0] and info["fitness"] == a.fitness[0] and info["cost"] == a.cost[0]
    assert info["feasible"] == bool(a.feasible[0])
    assert info["violations"] == {"peak_torque": float(a.violations[0, 0])}
    venv = gym.make_vec("WMRTrack-v0", num_envs=3, vectorization_mode="vector_entry_point", controller=CTRL,
                        constraints=limits)  # fmt: skip
    venv.reset(seed=0)
    _, rewards, _, _, infos = venv.step(np.zeros((3, *env.action_space.shape), dtype=np.float32))
    np.testing.assert_array_equal(rewards, -infos["fitness"])
    assert set(infos["violations"]) == {"peak_torque"} and infos["feasible"].shape == (3,)
    plain = gym.make("WMRTrack-v0", controller=CTRL)
    plain.reset(seed=0)
    assert "violations" not in plain.step(action)[4]


def test_a_constrained_tuning_ends_within_the_limit_and_its_row_says_so():
    spec = CellSpec("igwo", "s_shape", 0, 400, {}, {"controller": CTRL, "constraints": {"peak_torque": 50.0}})
    row = run_cell(spec)
    c = row.extra["constraints"]
    assert c["feasible"] and c["limits"] == {"peak_torque": 50.0} and c["handling"] == "feasibility"
    assert row.extra["peaks"]["peak_torque"] <= 50.0
    assert row.best_cost == c["tracking_cost"]  # feasible: the fitness is the cost
    free = run_cell(CellSpec("igwo", "s_shape", 0, 400, {}, {"controller": CTRL}))
    assert free.extra["peaks"]["peak_torque"] > 50.0 and "constraints" not in free.extra


@pytest.mark.slow
def test_ppo_under_constraints_minimises_the_fitness():
    f = make_objective("s_shape", controller=CTRL, constraints={"peak_torque": 30.0})
    res = make_tuner("ppo", seed=0, n_steps=8, n_envs=4).minimize(f, f.bounds, 64)
    a = f.assess(res.best_x[None])
    assert res.best_cost == a.fitness[0]
    assert not a.feasible[0] and a.fitness[0] != a.cost[0]  # so a tuner that saw the raw cost would differ


@pytest.mark.slow
@pytest.mark.parametrize("name", available_tuners())
def test_every_tuner_reports_the_fitness_of_its_best_point(name):
    f = make_objective("s_shape", controller=CTRL, sim={"dt": 0.05}, constraints={"peak_torque": 40.0})
    res = make_tuner(name, seed=0).minimize(f, f.bounds, 64)
    assert res.best_cost == f(res.best_x[None])[0]
    assert res.best_cost == min(c for _, c in res.history.tolist())
