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

    with pytest.raises(ValueError, match="float distributions"):
        IGWOSampler({"k": IntDistribution(0, 3)}, budget=10)
    with pytest.raises(ValueError, match="float distributions"):
        IGWOSampler({"k": FloatDistribution(1e-3, 1.0, log=True)}, budget=10)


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
