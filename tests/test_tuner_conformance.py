"""Every registered tuner passes the conformance suite of :mod:`tuners.contract.conformance`."""

import pytest

from tuners import available_tuners, make_tuner
from tuners.contract.conformance import CHECKS

# their own computation: TPE ~28 s per 1,000 trials in 11 dimensions; SAC and TD3 a gradient step per few episodes
# bo: a GP fit and an acquisition per proposal, ~0.3 s each (a few minutes for the suite)
# ngopt: its metamodel, ~20 ms an evaluation; auto: bo on the suite's short gradient-free runs
SLOW_TUNERS = {"tpe", "optuna_cmaes", "sac", "td3", "ngopt", "bo", "turbo", "auto"}
NAMES = [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_TUNERS else n for n in available_tuners()]
#: Options the suite runs a tuner with, where its defaults would take minutes per check: bo proposes one point
#: a GP fit by default (the hardware regime); in batches of 16, a light fit and acquisition, the suite's 80-600
#: evaluations take seconds to a minute a check.
_BO_LIGHT = {"population": 16, "max_points": 48, "restarts": 1, "raw_samples": 32}
SUITE_OPTIONS = {"bo": _BO_LIGHT, "turbo": _BO_LIGHT, "auto": {"delegate_options": {"bo": _BO_LIGHT}}}


@pytest.mark.parametrize("check", CHECKS, ids=[c.__name__ for c in CHECKS])
@pytest.mark.parametrize("name", NAMES)
def test_tuner_conforms(name, check):
    check(lambda seed: make_tuner(name, seed=seed, **SUITE_OPTIONS.get(name, {})))


@pytest.mark.parametrize("name", NAMES)
def test_tuner_minimises_a_wmr_gym_objective_subclass_it_is_given(name):
    """A subclass of ``wmr_gym.Objective`` that redefines the cost is what the tuner minimises and reports."""
    import numpy as np

    from wmr_gym import Objective, make_problem

    class Scaled(Objective):
        def __call__(self, gains):
            return 1000.0 * super().__call__(gains)

    objective = Scaled(make_problem("circle", sim={"dt": 0.2}))
    result = make_tuner(name, seed=0).minimize(objective, objective.bounds, 40)
    assert np.isclose(result.best_cost, objective(result.best_x[None])[0], rtol=1e-9), (
        "best cost is not the objective's"
    )
