"""Fractional-order operators, discretised for a sampled controller (FOPID, eq. 24).

Definitions
-----------
For a signal e(t) sampled every h seconds, t_n = n h:

* the Riemann-Liouville fractional integral of order lambda in [0, 1],
  ``D^-lambda e(t) = 1/Gamma(lambda) int_0^t (t - s)^(lambda - 1) e(s) ds``
  (lambda = 0 is the identity, lambda = 1 the ordinary integral);
* the Caputo fractional derivative of order mu in [0, 1],
  ``D^mu e(t) = 1/Gamma(1 - mu) int_0^t (t - s)^(-mu) e'(s) ds``
  (mu = 1 is the ordinary derivative, mu = 0 gives e(t) - e(0)). Caputo, not
  Riemann-Liouville/Grunwald-Letnikov: it gives no infinite kick at t = 0 when
  e(0) != 0, which is what a controller wants; the two agree when e(0) = 0, as on
  every built-in task (the robot starts on the path).

Discretisation
--------------
Both are convolutions with the kernel k_a(t) = t^(a - 1) / Gamma(a) (a = lambda,
resp. 1 - mu) of the piecewise-linear interpolant of the samples (resp. its
piecewise-constant derivative: the L1 scheme). Each sample's convolution is split

* the newest interval [t_{n-1}, t_n] is integrated exactly against the true kernel
  (product integration), which is what makes orders near 0 and near 1 exact;
* the whole older history uses a sum-of-exponentials (SOE) approximation
  k_a(t) ~= sum_j w_j(a) exp(-rho_j t), valid for t in [h, horizon], obtained from
  k_a(t) = sin(pi a)/pi int_0^inf rho^-a e^(-rho t) d rho by the trapezoidal rule in
  log(rho) plus one lumped node for the low-frequency tail. Each exponential mode
  is advanced exactly by a recursion, so the cost per sample is O(J) with J ~ 20,
  and the memory is the whole history: nothing of the accumulated integral is
  thrown away (a short-memory Grunwald-Letnikov window would).

The kernel error is below 1e-3 relative on [h, horizon] for every order in [0, 1]
(``tests/test_fractional.py`` holds the operators to the closed forms
D^-lambda t = t^(1+lambda)/Gamma(2+lambda), D^mu t = t^(1-mu)/Gamma(2-mu)).
References: Jiang, Zhang, Zhang and Zhang, Commun. Comput. Phys. 21 (2017) 650
(the SOE split); Li, SIAM J. Sci. Comput. 31 (2010) 4696 (the diffusive form).
"""

from __future__ import annotations

import numpy as np
from scipy.special import gamma

__all__ = ["soe_nodes", "soe_weights", "FractionalMemory"]

_LOG_STEP = 1.0  # trapezoid step in log(rho)
_TAIL = 1e-3  # rho_min * horizon: where the lumped low-frequency tail starts
_TOP = 36.0  # rho_max * h: exp(-36) is negligible
#: The memory is built for at least this long a horizon, s, so that runs of
#: different episode lengths share the same nodes (and give identical results
#: alone or batched together); longer episodes extend it.
MIN_HORIZON = 128.0


def soe_nodes(h: float, horizon: float) -> np.ndarray:
    """Decay rates rho_j (1/s) of the SOE kernel approximation on [h, horizon].

    The first node is the lumped tail; the others are spaced evenly in log(rho).
    """
    if not (h > 0 and horizon >= h):
        raise ValueError(f"need 0 < h <= horizon, got h={h!r}, horizon={horizon!r}")
    x_lo = np.log(_TAIL / horizon)
    x_hi = np.log(_TOP / h)
    x = np.arange(x_lo, x_hi + _LOG_STEP, _LOG_STEP)
    rho_min = np.exp(x_lo - 0.5 * _LOG_STEP)
    return np.concatenate([[rho_min / 3.0], np.exp(x)])


def soe_weights(order: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Weights w_j(a) of k_a(t) ~= sum_j w_j exp(-rho_j t) for orders a in [0, 1].

    ``order`` has shape (n,); the result has shape (n, J). Built from the nodes of
    :func:`soe_nodes`: the trapezoid weights ``step sin(pi a)/pi rho_j^(1-a)`` and
    the tail weight ``sinc(1 - a) rho_min^(1-a)`` (exact zeroth moment of the
    tail, which carries all of the kernel at a = 1).
    """
    a = np.asarray(order, dtype=float)[:, None]
    rho_min = rho[0] * 3.0
    trap = _LOG_STEP * np.sin(np.pi * a) / np.pi * rho[None, 1:] ** (1.0 - a)
    tail = np.sinc(1.0 - a) * rho_min ** (1.0 - a)
    return np.concatenate([tail, trap], axis=1)


def _check_orders(name: str, order: np.ndarray) -> np.ndarray:
    order = np.asarray(order, dtype=float)
    if order.ndim != 1:
        raise ValueError(f"{name} must have shape (n,), got {order.shape}")
    if not np.all(np.isfinite(order)) or np.any(order < 0) or np.any(order > 1):
        raise ValueError(f"{name} orders must lie in [0, 1], got {order}")
    return order


class FractionalMemory:
    """Batched D^-lambda (integral) and Caputo D^mu (derivative) of C signals.

    One instance holds n runs (each with its own orders) and C channels per run
    (e.g. the two FOPID loops of the hybrid controller), all sharing one memory
    of exponential modes.

    Parameters
    ----------
    lam, mu : ndarray, shape (n,)
        Integral and derivative orders, each in [0, 1].
    n_channels : int
        Number of signals per run.
    h : float
        Sample period, s.
    horizon : float
        Longest time the memory must represent, s (the episode length); at
        least :data:`MIN_HORIZON` is used.
    """

    def __init__(self, lam: np.ndarray, mu: np.ndarray, n_channels: int, h: float, horizon: float) -> None:
        lam = _check_orders("lambda", lam)
        mu = _check_orders("mu", mu)
        if lam.shape != mu.shape:
            raise ValueError(f"lambda and mu shapes differ: {lam.shape} vs {mu.shape}")
        self.n_runs, self.n_channels, self.h = lam.shape[0], int(n_channels), float(h)
        rho = soe_nodes(h, max(horizon, MIN_HORIZON, h))
        z = rho * h
        decay = np.exp(-z)
        m0 = h * np.where(z > 0, -np.expm1(-z) / np.where(z > 0, z, 1.0), 1.0)
        small = z < 1e-2
        zs = np.where(small, 1.0, z)
        m1 = h * np.where(small, 0.5 - z / 3 + z * z / 8 - z**3 / 30, (1 - decay - z * decay) / (zs * zs))
        # Memory layout (J, C * n): the mode axis outermost keeps numpy's inner loops long.
        self._rho = rho
        self._decay = decay[:, None]
        self._m1, self._m0m1 = m1[:, None], (m0 - m1)[:, None]
        w_int = soe_weights(lam, rho)  # (n, J)
        w_der = soe_weights(1.0 - mu, rho)
        self._w_der = w_der
        c = self.n_channels
        # History sums read the modes *before* the newest interval, so fold in decay.
        self._w_hist_int = np.tile((w_int * decay).T, (1, c))  # (J, C n)
        self._w_hist_der = np.tile((-(w_der * decay * rho)).T, (1, c))
        self._sum_der = np.tile((w_der * decay).sum(axis=1), c)  # (C n,)
        self._lam = np.tile(lam, c)
        self._c_int = np.tile(h**lam / gamma(lam + 2.0), c)
        self._c_der = np.tile(h ** (-mu) / gamma(2.0 - mu), c)
        self._identity = np.tile(lam == 0.0, c)
        self.reset()

    def reset(self) -> None:
        """Forget the history (before the first sample)."""
        self._modes = np.zeros((self._rho.size, self.n_channels * self.n_runs))
        self._e0 = None
        self._prev = None
        self._k = 0

    def __call__(self, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Take the next sample e (n, C); return (D^-lambda e, D^mu e) at it, each (n, C)."""
        e = np.asarray(e, dtype=float)
        flat = e.T.reshape(-1)  # channel-major (C n,)
        if self._prev is None:
            self._e0 = flat.copy()
            self._prev = flat.copy()
            self._k = 1
            return np.where(self._identity, flat, 0.0).reshape(self.n_channels, -1).T, np.zeros_like(e)
        prev = self._prev
        modes = self._modes
        integral = np.einsum("jk,jk->k", modes, self._w_hist_int)
        integral += self._c_int * (flat + self._lam * prev)
        # Caputo history from the same modes: V_j = e(t) - e(0) exp(-rho_j t) - rho_j U_j.
        derivative = np.einsum("jk,jk->k", modes, self._w_hist_der)
        derivative += self._sum_der * prev + self._c_der * (flat - prev)
        if np.any(self._e0):
            tail0 = self._w_der @ np.exp(-self._rho * (self._k * self.h))  # (n,)
            derivative -= np.tile(tail0, self.n_channels) * self._e0
        modes *= self._decay
        modes += self._m1 * prev
        modes += self._m0m1 * flat
        self._prev = flat
        self._k += 1
        c = self.n_channels
        return integral.reshape(c, -1).T, derivative.reshape(c, -1).T
