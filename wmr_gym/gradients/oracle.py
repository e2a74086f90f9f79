"""The gradient's oracle: fourth-order central differences of the plain cost (docs/design.md#exact-gradients).

The step ``rel * max(1, |x_j|)`` with ``rel = 1e-4`` balances the stencil's truncation
error (O(h^4) times the fifth derivative) against rounding (~1e-16 cost / h): both sit
near 1e-9 relative for these costs, where a second-order stencil at 1e-6 leaves ~1e-6.
"""

from __future__ import annotations

import numpy as np

__all__ = ["fourth_order_differences", "relative_errors", "interior_points"]

ORACLE_STEP = 1e-4


def fourth_order_differences(f, x: np.ndarray, rel: float = ORACLE_STEP) -> np.ndarray:
    """The gradient (d,) of a batched objective ``f`` at x (d,) by ``(-f(2h) + 8 f(h) - 8 f(-h) + f(-2h)) / 12h``."""
    d = x.size
    out = np.empty(d)
    for j in range(d):
        h = rel * max(1.0, abs(x[j]))
        e = np.zeros(d)
        e[j] = h
        c = f(np.stack([x + 2 * e, x + e, x - e, x - 2 * e]))
        out[j] = (-c[0] + 8 * c[1] - 8 * c[2] + c[3]) / (12 * h)
    return out


#: An entry is measured against max(|its oracle value|, FLOOR x the row's largest |oracle value|): an entry
#: whose true value is 0 (a peak torque reached at the first sample does not depend on the kinematic gains)
#: has only the stencil's rounding noise in the oracle (~1e-11 against a row of ~0.1).
FLOOR = 1e-6


def relative_errors(f, x: np.ndarray, grad: np.ndarray, floor: float = FLOOR) -> np.ndarray:
    """|oracle - grad| / max(|oracle|, floor max|oracle row|) of every entry of the (n, d) gradients at x (n, d)."""
    errs = []
    for i in range(x.shape[0]):
        ref = fourth_order_differences(f, x[i])
        scale = np.maximum(np.abs(ref), floor * np.abs(ref).max())
        errs.extend(np.abs(ref - grad[i]) / np.maximum(scale, 1e-300))
    return np.array(errs)


def interior_points(bounds: np.ndarray, n: int, seed: int) -> np.ndarray:
    """n uniform points in the middle 60 % of the box (away from the bounds, where the stencils are one-sided)."""
    lo, hi = bounds[:, 0], bounds[:, 1]
    return lo + (0.2 + 0.6 * np.random.default_rng(seed).random((n, bounds.shape[0]))) * (hi - lo)
