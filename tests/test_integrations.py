"""Our tuners from inside Optuna and Nevergrad: 100-trial runs on the robot's objective."""

from __future__ import annotations

import numpy as np
import pytest

optuna = pytest.importorskip("optuna")

import wmr_gym  # noqa: E402
from tuners import make_tuner  # noqa: E402
from tuners.integrations.optuna import GWOSampler, IGWOSampler, PSOSampler, search_space_of  # noqa: E402


@pytest.mark.slow
@pytest.mark.parametrize("sampler_class, name", [(IGWOSampler, "igwo"), (GWOSampler, "gwo"), (PSOSampler, "pso")])
def test_a_100_trial_study_runs_the_pack_as_the_tuner_would(sampler_class, name):
    objective = wmr_gym.make_objective("circle", sim={"dt": 0.1})
    space = search_space_of(objective)
    sampler = sampler_class(space, budget=100, seed=3, population=10)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=sampler)

    def trial_cost(trial):
        x = np.array([[trial.suggest_float(n, d.low, d.high) for n, d in space.items()]])
        return float(objective(x)[0])

    study.optimize(trial_cost, n_trials=100)
    assert sampler.done and len(study.trials) == 100
    # the study scores one row per trial, so the direct run does too (the LQR solve's path depends on batch size)
    one_by_one = lambda x: np.concatenate([objective(row[None]) for row in x])  # noqa: E731
    direct = make_tuner(name, seed=3, population=10).minimize(one_by_one, objective.bounds, 100)
    assert study.best_value == direct.best_cost  # the same pack, trial by trial
    assert np.array_equal(sampler.result().best_x, direct.best_x)


def test_the_sampler_refuses_what_it_cannot_search():
    from optuna.distributions import FloatDistribution, IntDistribution

    with pytest.raises(ValueError, match=r"igwo searches float distributions .*not so: k \(a IntDistribution\)"):
        IGWOSampler({"k": IntDistribution(0, 3)}, budget=10)
    with pytest.raises(ValueError, match=r"not so: s \(a step of 0.1\)"):
        PSOSampler({"x": FloatDistribution(0.0, 1.0), "s": FloatDistribution(0.0, 1.0, step=0.1)}, budget=10)
    with pytest.raises(ValueError, match="it is empty"):
        GWOSampler({}, budget=10)


def test_a_log_parameter_is_searched_on_its_log_scale():
    """The sampler's trials are the tuner's run on (log a, b), trial by trial: the pack moves log a."""
    from optuna.distributions import FloatDistribution

    space = {"a": FloatDistribution(1e-3, 1e3, log=True), "b": FloatDistribution(0.0, 1.0)}

    def f(a, b):
        return (np.log10(a) - 1.0) ** 2 + (b - 0.3) ** 2

    sampler = IGWOSampler(space, budget=60, seed=1, population=10)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=sampler)
    study.optimize(lambda t: f(t.suggest_float("a", 1e-3, 1e3, log=True), t.suggest_float("b", 0.0, 1.0)), 60)
    bounds = np.array([[np.log(1e-3), np.log(1e3)], [0.0, 1.0]])
    direct = make_tuner("igwo", seed=1, population=10).minimize(lambda x: f(np.exp(x[:, 0]), x[:, 1]), bounds, 60)
    assert np.log(study.best_params["a"]) == pytest.approx(direct.best_x[0], rel=1e-12)
    assert study.best_value == pytest.approx(direct.best_cost, rel=1e-12)
    a = np.array([t.params["a"] for t in study.trials])
    assert (a < 1e-1).sum() >= 5 and (a > 10.0).sum() >= 5  # spread over the decades, not piled near 1e3


def test_an_inferred_space_warns_of_what_is_left_to_random_sampling():
    from optuna.distributions import IntDistribution  # noqa: F401

    sampler = GWOSampler(seed=0, budget=20, population=5)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=sampler)
    with pytest.warns(UserWarning, match=r"GWOSampler: n \(a IntDistribution\) not searched by the tuner"):
        study.optimize(lambda t: t.suggest_float("x", 0.0, 1.0) + t.suggest_int("n", 0, 3), 6)


def test_the_search_space_of_a_log_scaled_objective_is_log():
    objective = wmr_gym.make_objective("s_shape", log_scale=["q1", "q2"])
    space = search_space_of(objective)
    assert space["q1"].log and space["q2"].log and not space["kp"].log


@pytest.mark.slow
@pytest.mark.parametrize("name", ["igwo", "gwo", "pso"])
def test_a_nevergrad_run_of_100_evaluations_runs_the_pack_as_the_tuner_would(name):
    ng = pytest.importorskip("nevergrad")
    import tuners.integrations.nevergrad  # noqa: F401  (registers the optimizers)

    objective = wmr_gym.make_objective("circle", sim={"dt": 0.1})
    lo, hi = objective.bounds.T
    param = ng.p.Array(shape=(11,), lower=lo, upper=hi)
    param.random_state = np.random.RandomState(5)
    opt = ng.optimizers.registry[f"WMRTrack{name.upper()}"](parametrization=param, budget=100)
    best = opt.minimize(lambda x: float(objective(x[None])[0]))
    seed = int(np.random.RandomState(5).randint(2**31 - 1))  # the seed the optimizer drew
    one_by_one = lambda x: np.concatenate([objective(row[None]) for row in x])  # noqa: E731
    direct = make_tuner(name, seed=seed).minimize(one_by_one, objective.bounds, 100)
    assert np.array_equal(opt.tuner_result().best_x, direct.best_x)
    assert float(objective(best.value[None])[0]) >= direct.best_cost  # Nevergrad's recommendation is one it saw
