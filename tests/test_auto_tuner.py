"""``auto``, the portfolio: its rules, its delegate's run bit for bit, its fallback without the ``bo`` extra."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import wmr_gym
from tuners import make_tuner
from tuners.algorithms.auto import BO_UP_TO, DE_FROM, LONG_RUN, choose


@pytest.mark.parametrize(
    ("budget", "gradient", "bo", "expected"),
    [
        (20, True, True, "gradient"),
        (LONG_RUN, True, True, "gradient"),
        (LONG_RUN + 1, True, True, "cma"),
        (LONG_RUN + 1, False, True, "cma"),
        (20, False, True, "bo"),
        (BO_UP_TO, False, True, "bo"),
        (BO_UP_TO, False, False, "pso"),
        (BO_UP_TO + 1, False, True, "pso"),
        (DE_FROM - 1, False, True, "pso"),
        (DE_FROM, False, True, "de"),
        (LONG_RUN, False, True, "de"),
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


def _row(tuner, task, seed, budget, cost):
    from tuners import LeaderboardRow

    return LeaderboardRow(tuner, task, seed, budget, cost, budget, 0.1, [0.0], [[budget, cost]])


def test_a_portfolio_scores_as_its_delegate_and_misses_past_the_tolerance():
    """Log-normalised: random's median 1e-2 is 1, the best 1e-6 is 0; a delegate at 1e-5 scores 0.25."""
    from tuners.analysis.portfolio import score_portfolio

    rows = [_row("random", "t", s, 50, 1e-2) for s in range(4)] + [_row("de", "t", s, 50, 1e-6) for s in range(4)]
    rows += [_row("pso", "t", s, 50, 1e-5) for s in range(4)] + [_row("pso", "t", s, 500, 1e-6) for s in range(4)]
    rows += [_row("random", "t", s, 500, 1e-2) for s in range(4)]
    rows += [_row("de", "t", s, 500, 1.5e-6) for s in range(4)]
    cells = score_portfolio(rows, lambda budget: "pso", grid="g")
    first, second = cells
    assert (first.winner, first.delegate, first.own_runs) == ("de", "pso", False)
    assert first.iqm == pytest.approx(0.25) and first.miss
    assert second.winner == "pso" and second.gap == 0.0 and not second.miss
    own = rows + [_row("auto", "t", s, 50, 1e-6) for s in range(4)]
    assert not score_portfolio(own, lambda budget: "pso", grid="g")[0].miss  # its own runs, when the grid has them
