"""Our tuners from inside Optuna: a 100-trial study on the robot's objective."""

from __future__ import annotations

import numpy as np
import pytest

optuna = pytest.importorskip("optuna")

import wmr_gym  # noqa: E402
from tuners import make_tuner  # noqa: E402
from tuners.integrations.optuna import GWOSampler, IGWOSampler, PSOSampler, search_space_of  # noqa: E402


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
