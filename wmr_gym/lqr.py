"""LQR gains of the dynamic loop (paper eqs. 26-29).

``K = R^-1 B^T P`` with P the stabilising solution of the continuous algebraic
Riccati equation ``A^T P + P A - P B R^-1 B^T P + Q = 0``.

:func:`lqr_gain` is the oracle: python-control's ``control.lqr``. The simulator
needs one K per run of a batch (each run has its own Q and R), so
:func:`lqr_gains` solves a whole batch at once by the Hamiltonian eigenvector
method (one batched ``numpy.linalg.eig`` of the 8 x 8 Hamiltonians) followed by one
Newton-Kleinman refinement step (a batched Lyapunov solve), which brings it to the
oracle's precision; ``tests/test_model_and_lqr.py`` holds it to ``control.lqr`` at
relative 1e-9 over random Q, R within the gain bounds.

Where numba works, every batch is solved instead by compiled Newton-Kleinman iterations
(:func:`riccati_rows`; it needs B square and invertible, as the robot's is), row by row, so
that a row's K does not depend on the batch it is in: bit for bit, which a closed loop
that amplifies rounding (a saturated plant's chattering) needs for a tuner's cost and its
re-simulation to agree. Measured (2 cores, one run): 41 us a row at N = 20 against 61 us
for the numpy batch, 39 against 42 at N = 300, 170 against 471 for one row. The numpy batch
(:func:`_solve_batch`) remains for numba-less installs and for a row the iterations do not
solve; ``tests/test_model_and_lqr.py`` holds both to ``control.lqr``.
"""

from __future__ import annotations

import contextlib
import contextvars

import numpy as np

from wmr_gym.jit import call_compiled, kernel

__all__ = ["lqr_gain", "lqr_gains", "lqr_gain_tangents", "riccati_rows", "skip_solve", "COMPILED_MAX_ROWS"]

_SKIP_SOLVE = contextvars.ContextVar("wmrtrack_skip_riccati", default=False)


@contextlib.contextmanager
def skip_solve():
    """Inside it, :func:`lqr_gains` returns zeros without solving: for controllers built only to read their
    other constants (the gradient's stencil, :mod:`wmr_gym.gradients.rollout`, whose K comes from
    :func:`lqr_gain_tangents`). Never around a simulation. Scoped to the context (thread- and task-safe)."""
    token = _SKIP_SOLVE.set(True)
    try:
        yield
    finally:
        _SKIP_SOLVE.reset(token)


#: Batches up to this many rows used the compiled solve before it took every batch (kept for old imports).
COMPILED_MAX_ROWS = 8


def lqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """K (m, n) from ``control.lqr`` for one (Q, R); Q, R full matrices (python-control, imported here: it
    takes seconds to import and only this oracle needs it)."""
    import control

    k, _, _ = control.lqr(a, b, q, r)
    return np.asarray(k, dtype=float)


def _distinct_rows(q_diag: np.ndarray, r_diag: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The distinct (Q, R) weight rows (compared by their bytes) and the index of each row among them."""
    both = np.ascontiguousarray(np.concatenate([q_diag, r_diag], axis=1))
    key = both.view(np.dtype((np.void, both.dtype.itemsize * both.shape[1]))).ravel()
    _, first, index = np.unique(key, return_index=True, return_inverse=True)
    return q_diag[first], r_diag[first], index.ravel()


def lqr_gains(
    a: np.ndarray, b: np.ndarray, q_diag: np.ndarray, r_diag: np.ndarray, *, compiled: bool | None = None
) -> np.ndarray:
    """Batched K for diagonal Q = diag(q_diag[i]) and R = diag(r_diag[i]).

    Parameters
    ----------
    a, b : ndarray, shape (n, n) and (n, m)
        The shared plant.
    q_diag : ndarray, shape (N, n), entries >= 0
    r_diag : ndarray, shape (N, m), entries > 0

    Returns
    -------
    K : ndarray, shape (N, m, n)
        Rows whose Riccati equation cannot be solved in floating point (weights
        far outside any sensible range, e.g. 1e300) come back as NaN, and the
        simulator scores such a run as diverged.
    compiled : bool or None
        True or None: :func:`riccati_rows` (compiled when numba works, else its Python function, which gives the
        same bits); False: the numpy batch (an independent solve, for tests).
    """
    q_diag = np.atleast_2d(np.asarray(q_diag, dtype=float))
    r_diag = np.atleast_2d(np.asarray(r_diag, dtype=float))
    # finite and >= 0 (> 0) as two reductions: a NaN makes min() NaN, which fails the comparison
    if q_diag.size and not (q_diag.min() >= 0 and np.isfinite(q_diag.max())):
        raise ValueError("Q weights must be finite and >= 0")
    if r_diag.size and not (r_diag.min() > 0 and np.isfinite(r_diag.max())):
        raise ValueError("R weights must be finite and > 0")
    if _SKIP_SOLVE.get():
        return np.zeros((q_diag.shape[0], b.shape[1], a.shape[0]))
    if q_diag.shape[0] > 1:  # a robust batch repeats each candidate's weights for its K scenarios: solve each once
        q_one, r_one, index = _distinct_rows(q_diag, r_diag)
        if q_one.shape[0] < q_diag.shape[0]:
            return lqr_gains(a, b, q_one, r_one, compiled=compiled)[index]
    plant = _square_plant(a, b) if compiled is not False else None
    if plant is not None:
        k = np.empty((q_diag.shape[0], b.shape[1], a.shape[0]))
        # compiled when numba works, else its Python function: the same operations, the same bits (a tracker on a
        # robot without numba designs the gain the simulator designed)
        call_compiled(riccati_rows, *plant, np.ascontiguousarray(q_diag), np.ascontiguousarray(r_diag), k)
        if not np.isfinite(k.sum()):  # some rows the iterations did not solve: by the numpy batch, one by one
            bad = ~np.isfinite(k).all(axis=(1, 2))  # none, when only the sum overflowed
            if bad.any():
                k[bad] = lqr_gains(a, b, q_diag[bad], r_diag[bad], compiled=False)
        return k
    with np.errstate(all="ignore"):
        try:
            k = _solve_batch(a, b, q_diag, r_diag)
        except np.linalg.LinAlgError:
            # One ill-posed row must not sink the batch: solve row by row.
            k = np.full((q_diag.shape[0], b.shape[1], a.shape[0]), np.nan)
            for i in range(q_diag.shape[0]):
                try:
                    k[i] = _solve_batch(a, b, q_diag[i : i + 1], r_diag[i : i + 1])[0]
                except np.linalg.LinAlgError:
                    pass
    return k


def lqr_gain_tangents(
    a: np.ndarray, b: np.ndarray, r_diag: np.ndarray, k: np.ndarray, dq: np.ndarray, dr: np.ndarray
) -> np.ndarray:
    """Exact directional derivatives of K for diagonal weights: dK (N, D, m, n).

    Differentiating the Riccati equation ``A^T P + P A - P B R^-1 B^T P + Q = 0`` along
    ``(dQ, dR) = (diag(dq[i, d]), diag(dr[i, d]))`` gives the Lyapunov equation
    ``Acl^T dP + dP Acl = -(dQ + K^T dR K)`` with ``Acl = A - B K`` (stable), and
    ``K = R^-1 B^T P`` gives ``dK = R^-1 (B^T dP - dR K)``. One 16 x 16 Kronecker
    system per run, solved for its D right-hand sides at once.

    Parameters
    ----------
    a, b : (n, n), (n, m) the plant; r_diag : (N, m); k : (N, m, n) the gains of :func:`lqr_gains`;
    dq : (N, D, n), dr : (N, D, m) the directions.
    """
    n = a.shape[0]
    batch, dirs = dq.shape[0], dq.shape[1]
    acl_t = np.swapaxes(a[None] - np.einsum("im,Nmj->Nij", b, k), 1, 2)  # (N, n, n)
    eye = np.eye(n)
    lyap = np.einsum("ik,Njl->Nijkl", eye, acl_t) + np.einsum("Nik,jl->Nijkl", acl_t, eye)
    lyap = lyap.reshape(batch, n * n, n * n)  # row-major vec of Acl^T X + X Acl
    rhs = -np.einsum("Nmi,NDm,Nmj->NDij", k, dr, k)
    idx = np.arange(n)
    rhs[:, :, idx, idx] -= dq
    dp = np.linalg.solve(lyap, rhs.reshape(batch, dirs, n * n).transpose(0, 2, 1)).transpose(0, 2, 1)
    dp = dp.reshape(batch, dirs, n, n)
    dp = 0.5 * (dp + np.swapaxes(dp, 2, 3))
    bt_dp = np.einsum("im,NDij->NDmj", b, dp)
    return (bt_dp - dr[:, :, :, None] * k[:, None]) / r_diag[:, None, :, None]


_SQUARE: dict[bytes, tuple | None] = {}


_SQUARE_SEEN: dict[tuple[int, int], tuple] = {}


def _square_plant(a: np.ndarray, b: np.ndarray):
    """(A, B, B^-1) as contiguous floats when B is square and well conditioned, else None; cached by value, and
    by the arrays themselves for the read-only matrices a controller passes every time (no bytes to compare)."""
    seen = _SQUARE_SEEN.get((id(a), id(b)))
    if seen is not None and seen[0] is a and seen[1] is b:
        return seen[2]
    key = a.tobytes() + b.tobytes() + bytes(str(a.shape + b.shape), "ascii")
    if key not in _SQUARE:
        a_, b_ = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
        ok = a_.shape == b_.shape and a_.ndim == 2 and a_.shape[0] == a_.shape[1] and np.linalg.cond(b_) < 1e12
        _SQUARE[key] = (a_, b_, np.linalg.inv(b_)) if ok else None
    if not (a.flags.writeable or b.flags.writeable) and len(_SQUARE_SEEN) < 256:  # read-only: the value cannot change
        _SQUARE_SEEN[(id(a), id(b))] = (a, b, _SQUARE[key])
    return _SQUARE[key]


def _solve_batch(a, b, q_diag, r_diag):
    n = a.shape[0]
    batch = q_diag.shape[0]
    r_inv = 1.0 / r_diag  # (N, m)
    s = np.einsum("im,Nm,jm->Nij", b, r_inv, b)  # B R^-1 B^T, (N, n, n)
    ham = np.empty((batch, 2 * n, 2 * n))
    ham[:, :n, :n] = a
    ham[:, :n, n:] = -s
    ham[:, n:, :n] = 0.0
    idx = np.arange(n)
    ham[:, n + idx, idx] = -q_diag
    ham[:, n:, n:] = -a.T
    w, v = np.linalg.eig(ham)
    order = np.argsort(w.real, axis=1)[:, :n]  # the n stable eigenvalues
    vs = np.take_along_axis(v, order[:, None, :], axis=2)
    x1, x2 = vs[:, :n, :], vs[:, n:, :]
    p = np.real(np.linalg.solve(np.swapaxes(x1, 1, 2), np.swapaxes(x2, 1, 2)))
    p = np.swapaxes(p, 1, 2)
    p = 0.5 * (p + np.swapaxes(p, 1, 2))
    p = _newton_refine(a, b, q_diag, r_inv, p)
    return r_inv[:, :, None] * np.einsum("im,Nij->Nmj", b, p)


def _newton_refine(a, b, q_diag, r_inv, p):
    """One Newton-Kleinman step: solve (A-BK)^T P' + P'(A-BK) = -(Q + K^T R K)."""
    n = a.shape[0]
    batch = p.shape[0]
    k = r_inv[:, :, None] * np.einsum("im,Nij->Nmj", b, p)  # (N, m, n)
    acl = a[None] - np.einsum("im,Nmj->Nij", b, k)
    rhs = -(np.einsum("Nmi,Nm,Nmj->Nij", k, 1.0 / r_inv, k))
    idx = np.arange(n)
    rhs[:, idx, idx] -= q_diag
    eye = np.eye(n)
    # vec(Acl^T P + P Acl) = (I kron Acl^T + Acl^T kron I) vec(P) (row-major vec).
    acl_t = np.swapaxes(acl, 1, 2)
    lyap = np.einsum("ik,Njl->Nijkl", eye, acl_t) + np.einsum("Nik,jl->Nijkl", acl_t, eye)
    lyap = lyap.reshape(batch, n * n, n * n)
    sol = np.linalg.solve(lyap, rhs.reshape(batch, n * n, 1)).reshape(batch, n, n)
    return 0.5 * (sol + np.swapaxes(sol, 1, 2))


@kernel(inline="always")
def _solve_in_place(m, v):
    """Gaussian elimination with partial pivoting: v <- m^-1 v (m is overwritten). False if singular."""
    k = m.shape[0]
    for col in range(k):
        piv, best = col, abs(m[col, col])
        for r in range(col + 1, k):
            if abs(m[r, col]) > best:
                piv, best = r, abs(m[r, col])
        if not (best > 0.0 and best < np.inf):
            return False
        if piv != col:
            for c in range(k):
                m[col, c], m[piv, c] = m[piv, c], m[col, c]
            v[col], v[piv] = v[piv], v[col]
        for r in range(col + 1, k):
            f = m[r, col] / m[col, col]
            for c in range(col, k):
                m[r, c] -= f * m[col, c]
            v[r] -= f * v[col]
    for r in range(k - 1, -1, -1):
        acc = v[r]
        for c in range(r + 1, k):
            acc -= m[r, c] * v[c]
        v[r] = acc / m[r, r]
    return True


@kernel
def riccati_rows(a, b, b_inv, q_diag, r_diag, out):
    """Compiled CARE solve per (Q, R) row by Newton-Kleinman iterations, into out (N, m, n).

    For a square invertible B, ``K0 = B^-1 (A + I)`` makes ``A - B K0 = -I`` stable,
    and each step solves ``(A - B K)^T P + P (A - B K) = -(Q + K^T R K)`` (a 16 x 16
    linear system) and sets ``K = R^-1 B^T P``: monotone, quadratic convergence to
    the stabilising solution (Kleinman 1968), ~9 steps here (at most 12 seen). A row that has not
    converged in 60 steps is left NaN (the caller solves it with the numpy batch).
    """
    n = a.shape[0]
    nn = n * n
    lyap = np.empty((nn, nn))
    rhs = np.empty(nn)
    k = np.empty((n, n))
    acl_t = np.empty((n, n))
    for row in range(q_diag.shape[0]):
        k[:, :] = b_inv @ (a + np.eye(n))
        converged = False
        for _ in range(60):
            acl = a - b @ k
            for i in range(n):
                for j in range(n):
                    acl_t[i, j] = acl[j, i]
            for i in range(n):  # -(Q + K^T R K), row-major
                for j in range(n):
                    acc = 0.0
                    for m in range(n):
                        acc += k[m, i] * r_diag[row, m] * k[m, j]
                    rhs[i * n + j] = -acc - (q_diag[row, i] if i == j else 0.0)
            lyap[:, :] = 0.0  # vec(Acl^T P + P Acl) = (I kron Acl^T + Acl^T kron I) vec(P)
            for i in range(n):
                for j in range(n):
                    for l in range(n):
                        lyap[i * n + j, i * n + l] += acl_t[j, l]
                        lyap[i * n + j, l * n + j] += acl_t[i, l]
            if not _solve_in_place(lyap, rhs):
                break
            change, scale = 0.0, 0.0
            for i in range(n):
                for j in range(n):
                    kij = 0.0
                    for m in range(n):
                        kij += b[m, i] * 0.5 * (rhs[m * n + j] + rhs[j * n + m])
                    kij /= r_diag[row, i]
                    change = max(change, abs(kij - k[i, j]))
                    scale = max(scale, abs(kij))
                    acl_t[i, j] = kij
            k[:, :] = acl_t
            if change <= 1e-14 * scale:
                converged = True
                break
        for i in range(n):
            for j in range(n):
                out[row, i, j] = k[i, j] if converged else np.nan
