"""``auto``, the portfolio: its rules, its delegate's run bit for bit, its fallback without the ``bo`` extra."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import wmr_gym
from tuners import make_tuner
from tuners.algorithms.auto import BO_UP_TO, DE_FROM, GRADIENT_UP_TO, choose


@pytest.mark.parametrize(
    ("budget", "gradient", "bo", "expected"),
    [
        (20, True, True, "gradient"),
        (GRADIENT_UP_TO, True, True, "gradient"),
        (GRADIENT_UP_TO + 1, True, True, "de"),
        (20, False, True, "bo"),
        (BO_UP_TO, False, True, "bo"),
        (BO_UP_TO, False, False, "pso"),
        (BO_UP_TO + 1, False, True, "pso"),
        (DE_FROM, False, True, "de"),
    ],
)
def test_the_rules_choose_by_budget_and_gradient(budget, gradient, bo, expected):
    name, why = choose(budget, exact_gradient=gradient, bo_installed=bo)
    assert name == expected and str(budget) in why


def test_on_exact_gradients_auto_is_the_gradient_tuners_run_bit_for_bit():
    objective = wmr_gym.make_objective("circle", sim={"dt": 0.1})
    auto = make_tuner("auto", seed=4).minimize(objective, objective.bounds, 40)
    alone = make_tuner("gradient", seed=4).minimize(objective, objective.bounds, 40)
    assert auto.extra["delegate"] == "gradient"
    np.testing.assert_array_equal(auto.history, alone.history)
    np.testing.assert_array_equal(auto.best_x, alone.best_x)
    assert auto.evaluations == alone.evaluations <= 40


def test_without_exact_gradients_a_long_run_goes_to_de_and_matches_it():
    def sphere(x):
        return ((x - 0.2) ** 2).sum(axis=1)

    bounds = np.array([[-1.0, 1.0]] * 4)
    auto = make_tuner("auto", seed=1).minimize(sphere, bounds, DE_FROM)
    alone = make_tuner("de", seed=1).minimize(sphere, bounds, DE_FROM)
    assert auto.extra["delegate"] == "de"
    np.testing.assert_array_equal(auto.history, alone.history)


def test_the_noisy_twin_has_no_exact_gradient():
    noisy = wmr_gym.make_objective("circle", noisy=True, plant={"pose_noise_sd": 0.001})
    assert not noisy.gradient_available and wmr_gym.make_objective("circle").gradient_available


def test_without_the_bo_extra_a_short_gradient_free_run_goes_to_pso():
    code = textwrap.dedent(
        """
        import sys
        sys.modules["botorch"] = None  # the bo extra is not installed
        import numpy as np
        from tuners import make_tuner
        r = make_tuner("auto", seed=0).minimize(lambda x: (x ** 2).sum(axis=1), np.array([[-1.0, 1.0]] * 3), 60)
        print(r.extra["delegate"], "|", r.extra["why"])
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.strip().startswith("pso |") and "'bo' extra is not installed" in out.stdout


def test_delegate_options_naming_an_unknown_tuner_are_refused():
    with pytest.raises(ValueError, match="unknown tuner"):
        make_tuner("auto", delegate_options={"nope": {}})
    with pytest.raises(ValueError, match="delegate_options"):
        make_tuner("auto", delegate_options={"bo": 3})
