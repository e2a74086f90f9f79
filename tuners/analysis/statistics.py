"""Statistics for comparing tuners' final costs: unpaired tests, effect sizes, corrections, intervals.

The runs of two tuners are independent samples: a seed seeds only the tuner, and
every cell evaluates the same deterministic objective, so nothing pairs run i of
one tuner with run i of another. Hence:

* :func:`mann_whitney`: the two-sided Mann-Whitney U test (``scipy.stats``);
* :func:`probability_of_improvement`: P(cost_A < cost_B) for a random run of each,
  ties counted one half (the U statistic divided by n_A n_B; Agarwal et al.,
  "Deep RL at the Edge of the Statistical Precipice", NeurIPS 2021);
* :func:`holm`: Holm's step-down correction of a family of p-values (it controls
  the family-wise error rate without assuming independence between the tests,
  which share the reference tuner's runs; Benjamini-Hochberg would control the
  false discovery rate instead and is less strict);
* :func:`iqm` and :func:`bootstrap_ci`: the interquartile mean (mean of the middle
  50 %) and percentile-bootstrap 95 % intervals (``scipy.stats.bootstrap``, from an
  explicit seed).

Every function returns NaN where the statistic is not defined (too few runs,
identical samples for a test); callers print "-" for it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

__all__ = ["mann_whitney", "probability_of_improvement", "holm", "iqm", "bootstrap_ci", "BOOTSTRAP_RESAMPLES"]

BOOTSTRAP_RESAMPLES = 2000


def _finite_or_inf(x) -> np.ndarray:
    a = np.asarray(x, dtype=float).ravel()
    return np.where(np.isnan(a), np.inf, a)  # a NaN cost is the worst cost


def mann_whitney(a, b) -> float:
    """Two-sided Mann-Whitney U p-value of two samples; NaN with fewer than 2 runs in either."""
    a, b = _finite_or_inf(a), _finite_or_inf(b)
    if a.size < 2 or b.size < 2:
        return math.nan
    if np.all(a == a[0]) and np.all(b == a[0]):
        return 1.0  # identical samples: no evidence of a difference
    return float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)


def probability_of_improvement(a, b) -> float:
    """P(a random run of A ends below a random run of B), ties one half; NaN if either is empty."""
    a, b = _finite_or_inf(a), _finite_or_inf(b)
    if a.size == 0 or b.size == 0:
        return math.nan
    less = (a[:, None] < b[None, :]).sum()
    ties = (a[:, None] == b[None, :]).sum()
    return float((less + 0.5 * ties) / (a.size * b.size))


def holm(pvalues) -> np.ndarray:
    """Holm-adjusted p-values (same order); NaN entries are left out of the family and stay NaN."""
    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, math.nan)
    ok = np.flatnonzero(~np.isnan(p))
    m = ok.size
    if m == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    running = 0.0
    for rank, idx in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[idx]))
        out[idx] = running
    return out


def iqm(x) -> float:
    """Interquartile mean: the mean of the middle 50 % of the values (25 % trimmed each side)."""
    a = _finite_or_inf(x)
    if a.size == 0:
        return math.nan
    if a.size < 4:
        return float(np.median(a))
    return float(stats.trim_mean(a, 0.25))


_STATISTICS = {
    "median": lambda s, axis=-1: np.median(s, axis=axis),
    "iqm": lambda s, axis=-1: stats.trim_mean(s, 0.25, axis=axis),
}


def bootstrap_ci(x, statistic: str, *, seed: int = 0, level: float = 0.95) -> tuple[float, float]:
    """Percentile-bootstrap interval of the "median" or the "iqm" of x; NaN with < 4 runs or non-finite ones."""
    if statistic not in _STATISTICS:
        raise ValueError(f"unknown statistic {statistic!r}; valid: {list(_STATISTICS)}")
    a = np.sort(np.asarray(x, dtype=float).ravel())  # sorted: the interval does not depend on the runs' order
    if a.size < 4 or not np.all(np.isfinite(a)):
        return math.nan, math.nan  # too few runs, or diverged ones (inf): no interval worth printing
    if np.all(a == a[0]):
        return float(a[0]), float(a[0])
    res = stats.bootstrap(
        (a,),
        _STATISTICS[statistic],
        n_resamples=BOOTSTRAP_RESAMPLES,
        confidence_level=level,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)
