"""The mirror test (tuners.experiments.study_mirror): the reflection, and the grey wolves' pull towards x = 0."""

import numpy as np
import pytest

from tuners.analysis.statistics import mann_whitney
from tuners.experiments.study_mirror import Mirrored, final_costs, sphere, target


def test_the_mirror_image_is_the_problem_at_the_reflected_point():
    f, bounds = target("wide_s_shape")  # the unit box of a log-scaled problem under a limit
    u = np.random.default_rng(3).random((4, bounds.shape[0]))
    np.testing.assert_array_equal(Mirrored(f, bounds)(u), f(1.0 - u))
    twice = Mirrored(Mirrored(f, bounds), bounds)
    np.testing.assert_array_equal(twice(u), f(u))


def test_the_mirror_image_of_a_differentiable_problem_has_the_reflected_gradient():
    f, bounds = target("s_shape")  # the paper's box, physical coordinates
    lo, hi = bounds[:, 0], bounds[:, 1]
    x = lo + (hi - lo) * np.random.default_rng(4).uniform(0.2, 0.8, (2, bounds.shape[0]))
    cost, grad = Mirrored(f, bounds).value_and_grad(x)
    inner_cost, inner_grad = f.value_and_grad(lo + hi - x)
    np.testing.assert_array_equal(cost, inner_cost)
    np.testing.assert_array_equal(grad, -inner_grad)
    assert not hasattr(Mirrored(sphere, np.tile([0.0, 1.0], (3, 1))), "value_and_grad")


@pytest.mark.parametrize("method, budget", [("gwo", 1000), ("igwo", 500)])
def test_grey_wolves_find_an_optimum_near_the_origin_more_easily_than_its_mirror_image(method, budget):
    original, mirror = final_costs(method, "sphere", budget, 10)
    assert np.median(mirror) - np.median(original) > 0.5  # decades of squared distance
    assert mann_whitney(original, mirror) < 0.01


def test_differential_evolution_does_not_care_where_the_origin_is():
    original, mirror = final_costs("de", "sphere", 1000, 10)
    assert abs(np.median(mirror) - np.median(original)) < 0.2
    assert mann_whitney(original, mirror) > 0.2
