"""The C library's elementary functions, element by element, for the numpy loop.

The compiled loop's kernels call ``math.atan``, ``np.exp`` of a float and the like, which numba
lowers to the C library (libm). numpy's vectorised ufuncs are its own code on machines with
AVX-512: there ``np.exp`` differs from libm in the last bit for about one argument in 22,
``np.arctan`` for one in 160 to 800, ``np.expm1`` for up to one in 11 and ``np.tanh`` for one in
2 to 4 (measured 2026-12-19 on numpy 2.4.6, 100,000 arguments of each magnitude from 1e-3 to 10;
``np.sin``, ``np.cos`` and ``np.arctan2`` agreed on every one). A
closed loop whose torques saturate amplifies a last-bit difference to percent in the cost, so the
numpy loop computes the transcendental functions of its per-step data here, with the same libm,
and the two paths agree bit for bit on any machine
(``docs/decisions/0006-the-numpy-loop-calls-libm.md``). The cost is a Python
call per element, which the reference path can afford; functions of constants (the memory's
modes, the plant's factors) are computed once for both paths and need none of this.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["atan", "exp", "log"]


def _elementwise(f, x) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    return np.fromiter(map(f, a.ravel().tolist()), dtype=float, count=a.size).reshape(a.shape)


def atan(x) -> np.ndarray:
    """``math.atan`` of every element of ``x`` (an array of its shape)."""
    return _elementwise(math.atan, x)


def exp(x) -> np.ndarray:
    """``math.exp`` of every element of ``x`` (an array of its shape)."""
    return _elementwise(math.exp, x)


def log(x) -> np.ndarray:
    """``math.log`` of every element of ``x`` (an array of its shape)."""
    return _elementwise(math.log, x)
