"""A tuner's options as a frozen dataclass of typed fields (``Tuner.Options``): written once, checked by type."""

from __future__ import annotations

from dataclasses import fields

import pytest

from tuners import available_tuners, make_tuner

TYPED = [n for n in available_tuners() if make_tuner(n).settings is not None]


def test_every_tuner_declares_its_options_as_typed_fields():
    assert set(TYPED) == set(available_tuners())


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


@pytest.mark.parametrize(
    ("name", "option", "value", "message"),
    [
        ("ppo", "n_envs", 2.5, "must be int"),
        ("sac", "ent_coef", True, "must be str or float"),
        ("td3", "policy_kwargs", [1], "must be dict or None"),
        ("ppo", "callbacks", 3, "must be list or tuple or None"),
        ("sac", "tensorboard_log", 3, "must be str or None"),
    ],
)
def test_an_rl_tuners_options_are_typed_too(name, option, value, message):
    with pytest.raises(ValueError, match=f"option '{option}' of tuner '{name}' {message}"):
        make_tuner(name, **{option: value})


def test_a_checked_range_still_applies_after_the_type():
    with pytest.raises(ValueError, match="'ent_coef' must be 'auto' or a number > 0"):
        make_tuner("sac", ent_coef="often")
    assert make_tuner("sac", ent_coef=0.01).settings.ent_coef == 0.01
