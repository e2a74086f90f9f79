"""LQR gains of the dynamic loop (paper eqs. 26-29).

``K = R^-1 B^T P`` with P the stabilising solution of the continuous algebraic
Riccati equation ``A^T P + P A - P B R^-1 B^T P + Q = 0``.

:func:`lqr_gain` is the oracle: python-control's ``control.lqr``. The simulator
needs one K per run of a batch (each run has its own Q and R), so
:func:`lqr_gains` solves a whole batch at once by the Hamiltonian eigenvector
method (one batched ``numpy.linalg.eig`` of the 8 x 8 Hamiltonians) followed by one
Newton-Kleinman refinement step (a batched Lyapunov solve), which brings it to the
oracle's precision; ``tests/test_lqr.py`` holds it to ``control.lqr`` at relative
1e-9 over random Q, R within the gain bounds.
"""

from __future__ import annotations

import control
import numpy as np

__all__ = ["lqr_gain", "lqr_gains"]


def lqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """K (m, n) from ``control.lqr`` for one (Q, R); Q, R full matrices."""
    k, _, _ = control.lqr(a, b, q, r)
    return np.asarray(k, dtype=float)


def lqr_gains(a: np.ndarray, b: np.ndarray, q_diag: np.ndarray, r_diag: np.ndarray) -> np.ndarray:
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
    """
    q_diag = np.atleast_2d(np.asarray(q_diag, dtype=float))
    r_diag = np.atleast_2d(np.asarray(r_diag, dtype=float))
    if np.any(~np.isfinite(q_diag)) or np.any(q_diag < 0):
        raise ValueError("Q weights must be finite and >= 0")
    if np.any(~np.isfinite(r_diag)) or np.any(r_diag <= 0):
        raise ValueError("R weights must be finite and > 0")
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
