"""The comparison statistics against hand computations and scipy."""

import math

import numpy as np
import pytest
from scipy import stats

from tuners.analysis.statistics import bootstrap_ci, holm, iqm, mann_whitney, probability_of_improvement


def test_holm_steps_down_and_keeps_the_order():
    p = np.array([0.01, 0.04, 0.03, np.nan, 0.2])
    # sorted 0.01, 0.03, 0.04, 0.2 with m = 4: 0.04, 0.09, max(0.09, 0.08) = 0.09, max(0.09, 0.2) = 0.2
    np.testing.assert_allclose(holm(p), [0.04, 0.09, 0.09, np.nan, 0.2])
    assert np.isnan(holm([np.nan])).all()


def test_probability_of_improvement_counts_ties_half():
    assert probability_of_improvement([1, 2], [2, 3]) == pytest.approx((1 + 1 + 0.5 + 1) / 4)
    assert probability_of_improvement([1.0], [1.0]) == 0.5
    assert probability_of_improvement([np.nan], [1.0]) == 0.0  # a NaN cost is the worst
    assert math.isnan(probability_of_improvement([], [1.0]))


def test_mann_whitney_is_scipys_two_sided_test():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0, 1, 12), rng.normal(1, 1, 15)
    assert mann_whitney(a, b) == pytest.approx(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)
    assert math.isnan(mann_whitney([1.0], [1.0, 2.0]))
    assert mann_whitney([1.0, 1.0], [1.0, 1.0]) == 1.0


def test_iqm_trims_a_quarter_each_side():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(np.mean([3, 4, 5, 6]))
    assert iqm([3.0]) == 3.0


def test_bootstrap_interval_is_seeded_and_brackets_the_statistic():
    x = np.random.default_rng(1).lognormal(0, 1, 30)
    lo, hi = bootstrap_ci(x, "median", seed=3)
    assert (lo, hi) == bootstrap_ci(x, "median", seed=3) == bootstrap_ci(x[::-1], "median", seed=3)
    assert lo <= np.median(x) <= hi
    lo, hi = bootstrap_ci(x, "iqm")
    assert lo <= iqm(x) <= hi
    assert all(math.isnan(v) for v in bootstrap_ci([1.0, 2.0, 3.0], "median"))
    assert all(math.isnan(v) for v in bootstrap_ci([1.0, 2.0, 3.0, np.inf], "median"))
    with pytest.raises(ValueError, match="valid"):
        bootstrap_ci(x, "mean")
