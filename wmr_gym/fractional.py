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

import math
from functools import lru_cache

import numpy as np
from scipy.special import gamma

import wmr_gym.libm as libm
from wmr_gym.jit import call_compiled, fixed, kernel

__all__ = [
    "soe_nodes",
    "soe_weights",
    "mode_constants",
    "memory_horizon",
    "pack_channel",
    "n_modes",
    "channel_block_size",
    "channel_state_size",
    "fractional_step",
    "fractional_step2",
    "channel_state_len",
    "tail_table",
    "tail_factors",
    "TAIL_HEAD",
    "FractionalMemory",
]

_LOG_STEP = 1.0  # trapezoid step in log(rho)
_TAIL = 1e-3  # rho_min * horizon: where the lumped low-frequency tail starts
_TOP = 36.0  # rho_max * h: exp(-36) is negligible
_EPS = float(np.finfo(float).eps)  # what np.sinc puts for a zero argument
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
    tail, which carries all of the kernel at a = 1). Computed by the compiled
    :func:`_soe_weight`, as :func:`pack_channel` computes them.
    """
    a = np.asarray(order, dtype=float)
    rho = np.ascontiguousarray(rho, dtype=float)
    out = np.empty((a.shape[0], rho.size))
    call_compiled(_fill_weights, a, rho, out)
    return out


@kernel(inline="always")
def _order_factors(a):
    """An order's own factors of its weights: (sinc(1 - a), step sin(pi a) / pi, 1 - a).

    ``np.sinc`` written out, with its guard of a zero argument (eps, so that a = 1 gives exactly 1).
    """
    rest = 1.0 - a
    x = np.pi * rest
    if x == 0.0:
        x = _EPS
    return math.sin(x) / x, _LOG_STEP * math.sin(np.pi * a) / np.pi, rest


@kernel(inline="always")
def _soe_weight(factors, rho, m):
    """w_m(a) from :func:`_order_factors`: the tail's weight for m = 0, the trapezoid's after."""
    sinc, step, rest = factors
    if m == 0:
        return sinc * (rho[0] * 3.0) ** rest
    return step * rho[m] ** rest


@kernel
def _fill_weights(order, rho, out):
    """Compiled: ``out[i, m] = w_m(order[i])`` (:func:`soe_weights`)."""
    for i in range(order.shape[0]):
        f = _order_factors(order[i])
        for m in range(rho.shape[0]):
            out[i, m] = _soe_weight(f, rho, m)


def memory_horizon(h: float, horizon: float) -> float:
    """The horizon the memory is built for: at least :data:`MIN_HORIZON` and one period."""
    return float(max(horizon, MIN_HORIZON, h))


@lru_cache(maxsize=64)
def mode_constants(h: float, horizon: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-mode constants of the recursion: rho_j, exp(-rho_j h) and the two quadrature moments.

    Over one period, a mode driven by the linear interpolant of (e_prev, e) moves
    by ``U <- decay U + m1 e_prev + (m0 - m1) e`` with ``m0 = int_0^h exp(-rho s) ds``
    and ``m1 = int_0^h (1 - s/h) exp(-rho s) ds``. Cached per (h, horizon); read-only.
    """
    rho = soe_nodes(h, horizon)
    z = rho * h
    decay = np.exp(-z)
    m0 = h * np.where(z > 0, -np.expm1(-z) / np.where(z > 0, z, 1.0), 1.0)
    small = z < 1e-2
    zs = np.where(small, 1.0, z)
    m1 = h * np.where(small, 0.5 - z / 3 + z * z / 8 - z**3 / 30, (1 - decay - z * decay) / (zs * zs))
    for arr in (rho, decay, m0, m1):
        arr.setflags(write=False)
    return rho, decay, m0, m1


#: Per-channel parameter block of the compiled operator (see :func:`pack_channel`):
#: lambda, c_int, c_der, sum_der, identity flag, h, J, then 7 arrays of J.
_BLOCK_HEAD = 7
#: Per-channel state of the compiled operator: sample count, e(0), previous e, J modes.
_STATE_HEAD = 3


def n_modes(h: float, horizon: float) -> int:
    """J, the number of exponential modes of the memory for period h and an episode of horizon s."""
    return int(mode_constants(float(h), memory_horizon(h, horizon))[0].size)


def channel_block_size(n_modes: int) -> int:
    """Length of one channel's packed parameters for J modes."""
    return _BLOCK_HEAD + 7 * n_modes


def channel_state_size(n_modes: int) -> int:
    """Length of one channel's state for J modes."""
    return _STATE_HEAD + n_modes


def _check_orders(name: str, order: np.ndarray) -> np.ndarray:
    order = np.asarray(order, dtype=float)
    if order.ndim != 1:
        raise ValueError(f"{name} must have shape (n,), got {order.shape}")
    if not ((order >= 0.0) & (order <= 1.0)).all():  # NaN fails both comparisons
        raise ValueError(f"{name} orders must lie in [0, 1], got {order}")
    return order


def pack_channel(lam: np.ndarray, mu: np.ndarray, h: float, horizon: float) -> np.ndarray:
    """The compiled operator's parameters for n runs with their own orders: (n, block size).

    The coefficients :class:`FractionalMemory` uses, laid out per run for
    :func:`fractional_step`: a head [lambda, c_int, c_der, sum_der, identity, h, J],
    then per mode j the 7 numbers [w_int decay, -w_der decay rho, w_der, rho, decay,
    m1, m0 - m1] side by side, so that one pass over the modes reads contiguous memory.
    The order-dependent numbers are filled in by one compiled call (:func:`_fill_blocks`);
    the sum over the modes stays numpy's, and so does the Gamma function (scipy's).
    """
    lam = np.asarray(lam, dtype=float)
    mu = np.asarray(mu, dtype=float)
    if lam.ndim != 1 or mu.ndim != 1 or lam.shape != mu.shape:
        _refuse_orders(lam, mu)
    span = memory_horizon(h, horizon)
    rho = mode_constants(float(h), span)[0]
    template = _block_template(float(h), span)
    n = lam.shape[0]
    out = np.empty((n, template.size))
    w_der_decay = np.empty((n, int(template[6])))
    g = gamma(np.concatenate([lam + 2.0, 2.0 - mu]))
    if not call_compiled(_fill_blocks, lam, mu, g, float(h), rho, template, w_der_decay, out):
        _refuse_orders(lam, mu)
    out[:, 3] = w_der_decay.sum(axis=1)
    return out


def _refuse_orders(lam: np.ndarray, mu: np.ndarray) -> None:
    """Raise the ValueError that names what is wrong with the orders (checked in compiled code first)."""
    _check_orders("lambda", lam)
    _check_orders("mu", mu)
    raise ValueError(f"lambda and mu shapes differ: {lam.shape} vs {mu.shape}")


@kernel
def _fill_blocks(lam, mu, g, h, rho, template, w_der_decay, out):
    """Compiled: each run's block from the template and its orders (:func:`pack_channel`); False if an
    order is outside [0, 1] (NaN included), True otherwise. ``w_der_decay`` gets w_der,j decay_j, whose sum
    over j is the block's ``sum_der``."""
    n, j = lam.shape[0], rho.shape[0]
    ok = True
    for r in range(n):
        lam_r, mu_r = lam[r], mu[r]
        if not (lam_r >= 0.0 and lam_r <= 1.0 and mu_r >= 0.0 and mu_r <= 1.0):
            ok = False
        out[r, :] = template
        out[r, 0] = lam_r
        out[r, 1] = h**lam_r / g[r]
        out[r, 2] = h ** (-mu_r) / g[n + r]
        out[r, 4] = 1.0 if lam_r == 0.0 else 0.0
        f_int = _order_factors(lam_r)
        f_der = _order_factors(1.0 - mu_r)
        for m in range(j):
            c = _BLOCK_HEAD + 7 * m
            decay = template[c + 4]
            out[r, c] = _soe_weight(f_int, rho, m) * decay
            w_der = _soe_weight(f_der, rho, m)
            w_der_decay[r, m] = w_der * decay
            out[r, c + 1] = -(w_der_decay[r, m] * rho[m])
            out[r, c + 2] = w_der
    return ok


@lru_cache(maxsize=64)
def _block_template(h: float, span: float) -> np.ndarray:
    """One channel block with what no order moves filled in: h, J and per mode [rho, decay, m1, m0 - m1]."""
    rho, decay, m0, m1 = mode_constants(h, span)
    j = rho.size
    out = np.zeros(channel_block_size(j))
    out[5] = h
    out[6] = j
    per_mode = out[_BLOCK_HEAD:].reshape(j, 7)
    per_mode[:, 3] = rho
    per_mode[:, 4] = decay
    per_mode[:, 5] = m1
    per_mode[:, 6] = m0 - m1
    out.setflags(write=False)
    return out


@kernel(inline="always")
def channel_state_len(p, po):
    """Compiled: the state length of the channel whose block starts at ``p[po]``."""
    return _STATE_HEAD + int(p[po + 6])


#: Head of a tail row (:func:`tail_table`): t_k, rho_0, J; the J factors exp(-rho_j t_k) follow.
TAIL_HEAD = 3


@kernel(inline="always")
def _tail_factor(rho, t):
    """exp(-rho t): one mode's share of Caputo's e(0) correction at time t (one expression for both paths)."""
    return np.exp(-rho * t)


def tail_factors(rho: np.ndarray, t: float) -> np.ndarray:
    """exp(-rho_j t) for every mode j, as :func:`_tail_factor` computes them in the compiled path.

    The numpy path's Caputo correction: libm's exp (:mod:`wmr_gym.libm`), not numpy's, so that the
    two paths agree bit for bit on machines where the two exps differ in the last bit.
    """
    return libm.exp(-np.asarray(rho, dtype=float) * t)


@kernel(inline="always")
def _history_tail(p, po, k, e0):
    """Caputo's correction for e(0) != 0: e(0) sum_j w_der,j exp(-rho_j t_k)."""
    t = k * fixed(p[po + 5])
    tail0 = 0.0
    for m in range(int(p[po + 6])):
        c = po + _BLOCK_HEAD + 7 * m
        tail0 += p[c + 2] * _tail_factor(fixed(p[c + 3]), t)
    return tail0 * e0


@kernel(inline="always")
def _row_fits(p, po, k, aux, ao):
    """Whether ``aux[ao:]`` is the tail row of this channel's sample k: same t_k, first node and J."""
    if ao < 0 or aux.shape[0] < ao + TAIL_HEAD + int(p[po + 6]):
        return False
    return aux[ao] == k * fixed(p[po + 5]) and aux[ao + 1] == p[po + _BLOCK_HEAD + 3] and aux[ao + 2] == p[po + 6]


@kernel(inline="always")
def _history_tail_row(p, po, k, aux, ao):
    """:func:`_history_tail` (for e(0) = 1) with the factors read from a tail row that fits, else computed.

    The row's factors are :func:`_tail_factor` of the same rho_j and t_k, so the sum is the same, bit for bit:
    the J exponentials a sample costs are computed once per batch instead of once per run and sample."""
    if not _row_fits(p, po, k, aux, ao):
        return _history_tail(p, po, k, 1.0)
    tail0 = 0.0
    for m in range(int(p[po + 6])):
        tail0 += p[po + _BLOCK_HEAD + 7 * m + 2] * fixed(aux[ao + TAIL_HEAD + m])
    return tail0 * 1.0


@kernel
def _fill_tail_table(rho, h, out):
    for k in range(out.shape[0]):
        t = float(k) * h
        out[k, 0] = t
        out[k, 1] = rho[0]
        out[k, 2] = rho.size
        for m in range(rho.size):
            out[k, TAIL_HEAD + m] = _tail_factor(rho[m], t)


@lru_cache(maxsize=16)
def tail_table(h: float, horizon: float, n_steps: int) -> np.ndarray:
    """The tail rows of a memory of period h and ``horizon`` for samples k < n_steps: (n_steps, 3 + J), read-only.

    Row k is [t_k, rho_0, J, exp(-rho_j t_k) for j < J], the factors of Caputo's e(0) correction, which
    depend on the sample only, not on the run: a loop hands row k to the law after its reference sample
    (:attr:`wmr_gym.controllers.base.LawKernel.tail_memory`) and :func:`fractional_step2` reads them
    there, where t_k, rho_0 and J match its own, instead of computing J exponentials per run and sample.
    """
    rho = mode_constants(float(h), memory_horizon(h, horizon))[0]
    out = np.empty((int(n_steps), TAIL_HEAD + rho.size))
    _fill_tail_table(rho, float(h), out)
    out.setflags(write=False)
    return out


@kernel(inline="always")
def fractional_step(p, po, s, so, e):
    """Compiled twin of :meth:`FractionalMemory.__call__` for one channel of one run.

    ``p[po:]`` is the channel's block (:func:`pack_channel`), ``s[so:]`` its state
    (zeros before the first sample); returns (D^-lambda e, D^mu e) at the sample
    e and advances the state. The same operations in the same order as the numpy
    path (the history sums run over j = 0..J-1), fused into one pass over the modes.
    """
    k = s[so]
    if k == 0.0:
        s[so] = 1.0
        s[so + 1] = e
        s[so + 2] = e
        return (e if p[po + 4] != 0.0 else 0.0), 0.0
    prev = s[so + 2]
    integral = 0.0
    derivative = 0.0
    modes = so + _STATE_HEAD
    for m in range(int(p[po + 6])):
        c = po + _BLOCK_HEAD + 7 * m
        u = s[modes + m]
        integral += u * p[c]
        derivative += u * p[c + 1]
        u = u * fixed(p[c + 4])
        u += fixed(p[c + 5]) * prev
        u += fixed(p[c + 6]) * e
        s[modes + m] = u
    integral += p[po + 1] * (e + p[po] * prev)
    derivative += p[po + 3] * prev + p[po + 2] * (e - prev)
    e0 = s[so + 1]
    if e0 != 0.0:
        derivative -= _history_tail(p, po, k, e0)
    s[so + 2] = e
    s[so] = k + 1.0
    return integral, derivative


@kernel(inline="always")
def fractional_step2(p, po, s, so, e_a, e_b, aux, ao):
    """:func:`fractional_step` for two channels with the same orders (one block, two memories).

    The second channel's state follows the first's; one pass over the modes serves both. ``aux[ao:]``
    may hold this sample's tail row (:func:`tail_table`; ``ao`` < 0: none), read where it fits.
    """
    k = s[so]
    sb = so + channel_state_len(p, po)
    if k == 0.0:
        s[so], s[so + 1], s[so + 2] = 1.0, e_a, e_a
        s[sb], s[sb + 1], s[sb + 2] = 1.0, e_b, e_b
        ident = p[po + 4] != 0.0
        return (e_a if ident else 0.0), 0.0, (e_b if ident else 0.0), 0.0
    prev_a, prev_b = s[so + 2], s[sb + 2]
    int_a = der_a = int_b = der_b = 0.0
    ma, mb = so + _STATE_HEAD, sb + _STATE_HEAD
    for m in range(int(p[po + 6])):
        c = po + _BLOCK_HEAD + 7 * m
        w_i, w_d, dec, m1, m01 = p[c], p[c + 1], fixed(p[c + 4]), fixed(p[c + 5]), fixed(p[c + 6])
        u = s[ma + m]
        v = s[mb + m]
        int_a += u * w_i
        der_a += u * w_d
        int_b += v * w_i
        der_b += v * w_d
        u = u * dec
        u += m1 * prev_a
        u += m01 * e_a
        v = v * dec
        v += m1 * prev_b
        v += m01 * e_b
        s[ma + m] = u
        s[mb + m] = v
    c_int, lam, c_der, sum_der = p[po + 1], p[po], p[po + 2], p[po + 3]
    int_a += c_int * (e_a + lam * prev_a)
    int_b += c_int * (e_b + lam * prev_b)
    der_a += sum_der * prev_a + c_der * (e_a - prev_a)
    der_b += sum_der * prev_b + c_der * (e_b - prev_b)
    e0_a, e0_b = s[so + 1], s[sb + 1]
    if e0_a != 0.0 or e0_b != 0.0:  # one sum of J exponentials serves both channels (their orders are shared)
        tail = _history_tail_row(p, po, k, aux, ao)
        if e0_a != 0.0:
            der_a -= tail * e0_a
        if e0_b != 0.0:
            der_b -= tail * e0_b
    s[so + 2], s[sb + 2] = e_a, e_b
    s[so], s[sb] = k + 1.0, k + 1.0
    return int_a, der_a, int_b, der_b


def _ordered_sum(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """sum_j a[j] * b[j] over the first axis, j = 0, 1, ... in order, whatever the other axis's length: the last
    row of a running sum, which is defined in order (numpy's ``sum(axis=0)`` picks its order by the shape: a
    single column pairwise)."""
    return np.add.accumulate(a * b, axis=0)[-1]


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
        # One source of the coefficients for both simulators: the compiled operator's packed block.
        block = pack_channel(lam, mu, h, horizon)
        n, j = self.n_runs, int(block[0, 6]) if self.n_runs else n_modes(h, horizon)
        per_mode = block[:, _BLOCK_HEAD:].reshape(n, j, 7)
        rho, decay, m1, m0m1 = (
            mode_constants(self.h, memory_horizon(h, horizon))[0],
            *(per_mode[0, :, i] for i in (4, 5, 6)),
        )
        # Memory layout (J, C * n): the mode axis outermost keeps numpy's inner loops long.
        self._rho = rho
        self._decay = decay[:, None]
        self._m1, self._m0m1 = m1[:, None], m0m1[:, None]
        self._w_der = per_mode[:, :, 2]
        c = self.n_channels
        # History sums read the modes *before* the newest interval, so decay is folded in.
        self._w_hist_int = np.tile(per_mode[:, :, 0].T, (1, c))  # (J, C n)
        self._w_hist_der = np.tile(per_mode[:, :, 1].T, (1, c))
        self._sum_der = np.tile(block[:, 3], c)  # (C n,)
        self._lam = np.tile(lam, c)
        self._c_int = np.tile(block[:, 1], c)
        self._c_der = np.tile(block[:, 2], c)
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
        # sums over the modes j = 0..J-1 in order (not BLAS, nor numpy's pairwise sum, which it takes for a
        # single column): batch-independent, equal to the compiled loop
        integral = _ordered_sum(modes, self._w_hist_int)
        integral += self._c_int * (flat + self._lam * prev)
        # Caputo history from the same modes: V_j = e(t) - e(0) exp(-rho_j t) - rho_j U_j.
        derivative = _ordered_sum(modes, self._w_hist_der)
        derivative += self._sum_der * prev + self._c_der * (flat - prev)
        if np.any(self._e0):
            tail0 = _ordered_sum(self._w_der.T, tail_factors(self._rho, self._k * self.h)[:, None])  # (n,)
            derivative -= np.tile(tail0, self.n_channels) * self._e0
        modes *= self._decay
        modes += self._m1 * prev
        modes += self._m0m1 * flat
        self._prev = flat
        self._k += 1
        c = self.n_channels
        return integral.reshape(c, -1).T, derivative.reshape(c, -1).T
