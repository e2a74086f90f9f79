"""TuRBO-1 (``turbo``): its trust region's rules, and the run that follows them."""

import numpy as np
import pytest

from tuners import make_tuner

pytest.importorskip("botorch")

from tuners.algorithms.turbo import TrustRegion  # noqa: E402

LIGHT = {"restarts": 1, "raw_samples": 16, "mc_samples": 8}


def region(**kw):
    return TrustRegion(**{"length": 0.8, "length_min": 0.5**7, "length_max": 1.6, "success_tolerance": 3,
                          "failure_tolerance": 4, **kw})  # fmt: skip


def test_successes_double_the_region_and_failures_halve_it():
    r = region()
    for _ in range(3):
        r.update(True)
    assert r.length == 1.6 and r.successes == 0
    for _ in range(3):
        r.update(True)
    assert r.length == 1.6  # capped at length_max
    for _ in range(3):
        r.update(False)
    r.update(True)  # a success ends a run of failures
    assert r.length == 1.6 and r.failures == 0
    for _ in range(4):
        r.update(False)
    assert r.length == 0.8 and not r.collapsed
    for _ in range(4 * 7):
        r.update(False)
    assert r.length == 0.8 / 2**7 and r.collapsed


def test_the_box_is_shaped_by_the_length_scales_and_has_the_lengths_volume():
    r = region(length=0.2)
    centre = np.full(3, 0.5)
    ls = np.array([1.0, 4.0, 0.25])
    lower, upper = r.box(centre, ls)
    sides = upper - lower
    assert np.isclose(np.prod(sides), 0.2**3)
    assert np.allclose(sides / sides[0], ls / ls[0])  # a longer length scale, a longer side
    lower, upper = r.box(np.array([0.0, 1.0, 0.5]), ls)  # at the cube's corner: clipped into it
    assert lower[0] == 0.0 and upper[1] == 1.0 and np.all((lower >= 0) & (upper <= 1))


@pytest.mark.parametrize(
    "options, message",
    [
        ({"length_init": 2.0}, "length_min < length_init <= length_max"),
        ({"length_min": 0.0}, "length_min < length_init <= length_max"),
        ({"length_init": float("nan")}, "must be numbers"),
        ({"failure_tolerance": 0}, "failure_tolerance"),
        ({"success_tolerance": 0}, "success_tolerance"),
    ],
)
def test_bad_region_options_are_refused_with_their_names(options, message):
    with pytest.raises(ValueError, match=message):
        make_tuner("turbo", **options)


@pytest.mark.slow
def test_on_a_flat_cost_the_region_halves_to_its_floor_then_restarts():
    """Every proposal fails on a constant cost: the region halves every 4 proposals (4 / q, d = 2) until it is
    below 0.5**7 (7 halvings, 28 proposals), then a new 5-point design starts a new region."""
    result = make_tuner("turbo", seed=0, **LIGHT).minimize(lambda x: np.ones(len(x)), np.array([[0, 1.0]] * 2), 40)
    assert result.extra["shrinks"] == 7 and result.extra["restarts"] == 1
    assert result.extra["proposals"] == 28 + (40 - 5 - 28 - 5)
    again = make_tuner("turbo", seed=0, **LIGHT).minimize(lambda x: np.ones(len(x)), np.array([[0, 1.0]] * 2), 40)
    assert again.extra == {**result.extra, "proposal_seconds_mean": again.extra["proposal_seconds_mean"],
                           "proposal_seconds_max": again.extra["proposal_seconds_max"]}  # fmt: skip


def test_a_budget_within_the_design_is_bos_design_exactly():
    """At 20 episodes in 11 dimensions both run only their 23-point Sobol design, drawn from the same seed:
    the hardware tables give turbo no column of its own there."""
    f = lambda x: np.sum((x - 0.3) ** 2, axis=1)  # noqa: E731
    box = np.array([[0.0, 1.0]] * 11)
    bo, turbo = (make_tuner(name, seed=4).minimize(f, box, 20) for name in ("bo", "turbo"))
    assert bo.best_cost == turbo.best_cost and np.array_equal(bo.best_x, turbo.best_x)
    assert np.array_equal(bo.history, turbo.history)
