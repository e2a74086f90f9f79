"""Every registered tuner passes the conformance suite of :mod:`tuners.contract.conformance`."""

import pytest

from tuners import available_tuners, make_tuner
from tuners.contract.conformance import CHECKS

# their own computation: TPE ~28 s per 1,000 trials in 11 dimensions; SAC and TD3 a gradient step per few episodes
SLOW_TUNERS = {"tpe", "optuna_cmaes", "sac", "td3", "ngopt"}  # ngopt: its metamodel, ~20 ms an evaluation
NAMES = [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_TUNERS else n for n in available_tuners()]


@pytest.mark.parametrize("check", CHECKS, ids=[c.__name__ for c in CHECKS])
@pytest.mark.parametrize("name", NAMES)
def test_tuner_conforms(name, check):
    check(lambda seed: make_tuner(name, seed=seed))
