"""Every registered tuner passes the conformance suite of :mod:`tuners.testing`."""

import pytest

from tuners import available_tuners, make_tuner
from tuners.testing import CHECKS


@pytest.mark.parametrize("check", CHECKS, ids=[c.__name__ for c in CHECKS])
@pytest.mark.parametrize("name", available_tuners())
def test_tuner_conforms(name, check):
    check(lambda seed: make_tuner(name, seed=seed))
