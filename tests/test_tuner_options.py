"""A tuner's options as a frozen dataclass of typed fields (``Tuner.Options``): written once, checked by type."""

from __future__ import annotations

from dataclasses import fields

import pytest

from tuners import available_tuners, make_tuner

TYPED = [n for n in available_tuners() if make_tuner(n).settings is not None]


def test_every_tuner_but_the_rl_ones_declares_its_options_as_typed_fields():
    assert set(available_tuners()) - set(TYPED) <= {"ppo", "sac", "td3"}  # the RL ones pass through to SB3


@pytest.mark.parametrize("name", TYPED)
def test_the_defaults_are_the_fields_and_the_settings_are_typed(name):
    tuner = make_tuner(name)
    assert tuner.defaults == {f.name: getattr(tuner.settings, f.name) for f in fields(tuner.settings)}
    assert tuner.get_options() == {"seed": 0, **tuner.defaults}  # what the store's keys are made of


@pytest.mark.parametrize("name", [n for n in TYPED if "population" in make_tuner(n).defaults])
def test_an_option_of_the_wrong_type_is_refused_naming_it(name):
    with pytest.raises(ValueError, match="option 'population'.*must be int"):
        make_tuner(name, population="20")
    with pytest.raises(ValueError, match="must be int"):
        make_tuner(name, population=True)  # a bool is not a number
