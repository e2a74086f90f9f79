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

The same two steps are also compiled (:func:`riccati_rows`, numba, one row at a
time). For small batches (at most :data:`COMPILED_MAX_ROWS` rows: a single env
step, a small population) that is ~50 us against ~110-150 us of numpy call
overhead; for larger batches the numpy batch is faster (~20 us a row). The choice
depends on the batch size only, never on the simulator backend, so both backends
see the same K. ``python -m wmr_gym.bench`` times both.
"""

from __future__ import annotations

import control
import numpy as np

from wmr_gym.jit import compiled_available, kernel

__all__ = ["lqr_gain", "lqr_gains", "riccati_rows", "COMPILED_MAX_ROWS"]

#: Batches up to this many rows use the compiled solve when numba works.
COMPILED_MAX_ROWS = 8


def lqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """K (m, n) from ``control.lqr`` for one (Q, R); Q, R full matrices."""
    k, _, _ = control.lqr(a, b, q, r)
    return np.asarray(k, dtype=float)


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
        Use :func:`riccati_rows` or the numpy batch (None: compiled for batches of at
        most :data:`COMPILED_MAX_ROWS` rows when numba works).
    """
    q_diag = np.atleast_2d(np.asarray(q_diag, dtype=float))
    r_diag = np.atleast_2d(np.asarray(r_diag, dtype=float))
    if np.any(~np.isfinite(q_diag)) or np.any(q_diag < 0):
        raise ValueError("Q weights must be finite and >= 0")
    if np.any(~np.isfinite(r_diag)) or np.any(r_diag <= 0):
        raise ValueError("R weights must be finite and > 0")
    if compiled is None:
        compiled = q_diag.shape[0] <= COMPILED_MAX_ROWS and compiled_available()
    if compiled:
        k = np.empty((q_diag.shape[0], b.shape[1], a.shape[0]))
        try:
            riccati_rows(np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float), q_diag, r_diag, k)
            return k
        except Exception:  # a singular row (or numba failing): the numpy batch, row by row where needed
            pass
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


@kernel
def riccati_rows(a, b, q_diag, r_diag, out):
    """Compiled :func:`_solve_batch` + :func:`_newton_refine`, one (Q, R) row at a time, into out (N, m, n)."""
    n, m = a.shape[0], b.shape[1]
    eye = np.eye(n)
    for row in range(q_diag.shape[0]):
        r_inv = 1.0 / r_diag[row]
        s = (b * r_inv) @ b.T  # B R^-1 B^T
        ham = np.zeros((2 * n, 2 * n), dtype=np.complex128)
        ham[:n, :n] = a
        ham[:n, n:] = -s
        ham[n:, n:] = -a.T
        for i in range(n):
            ham[n + i, i] = -q_diag[row, i]
        w, v = np.linalg.eig(ham)
        stable = np.argsort(w.real)[:n]
        x1 = np.ascontiguousarray(v[:n][:, stable])
        x2 = np.ascontiguousarray(v[n:][:, stable])
        p = np.linalg.solve(x1.T.copy(), x2.T.copy()).T.real.copy()  # X2 X1^-1
        p = 0.5 * (p + p.T)
        # one Newton-Kleinman step: (A - B K)^T P' + P' (A - B K) = -(Q + K^T R K)
        k = r_inv.reshape(m, 1) * (b.T @ p)
        acl_t = (a - b @ k).T.copy()
        rhs = -(k.T @ (k * r_diag[row].reshape(m, 1)))
        for i in range(n):
            rhs[i, i] -= q_diag[row, i]
        lyap = np.kron(eye, acl_t) + np.kron(acl_t, eye)
        sol = np.linalg.solve(lyap, rhs.reshape(n * n).copy()).reshape(n, n)
        p = 0.5 * (sol + sol.T)
        out[row] = r_inv.reshape(m, 1) * (b.T @ p)
