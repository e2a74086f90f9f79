"""The paper's plant (eq. 22 with eq. 6): four independent inputs, the default.

Its matrices are :func:`wmr_gym.model.dynamics_matrices`; this module steps them exactly
over a control period (:class:`Eq22Step`, with its compiled form) and builds the step of a batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from wmr_gym.config import PlantOptions, RobotParams
from wmr_gym.jit import kernel
from wmr_gym.model import dynamics_matrices
from wmr_gym.plants.base import PlantStep, arc_pose, arc_pose_step, integral_factors

__all__ = ["Eq22Step", "eq22_step_kernel", "plant_matrices", "make_paper_step"]


class Eq22Step(PlantStep):
    """Zero-order-hold step of the paper's plant (eq. 22) over one control period.

    With u held constant over [0, h] the dynamic state has a closed form because A
    is diagonal (eq. 22): ``x(s) = x0 e^{a s} + (B u) phi(a, s)`` with
    ``phi(a, s) = (e^{a s} - 1) / a`` (= s for a = 0): exact. The body speeds V and
    omega have a = 0, so they are linear in s and the heading is exactly
    quadratic. The position, the integral of V (cos theta, sin theta), is taken as
    an arc of the mean speed and mean turn rate, ``mean(V) h sinc(dtheta / 2)
    (cos, sin)(theta_mid)``: exact when V and omega are constant over the period and
    O(h^3) per step otherwise (``tests/test_simulator.py`` holds the whole loop to
    a solve_ivp integration at rtol 1e-10). The plant may differ per run (``b`` of
    shape (n, 4, 4), ``a_diag`` (n, 4)) or be shared ((4, 4) and (4,)).
    """

    def __init__(self, a_diag: np.ndarray, b: np.ndarray, h: float) -> None:
        a_diag = np.asarray(a_diag, dtype=float)
        if np.any(a_diag[..., :2] != 0.0):
            raise ValueError("Eq22Step needs an undamped body: A[0, 0] = A[1, 1] = 0 (eq. 22)")
        self.b = np.asarray(b, dtype=float)
        self.h = float(h)
        self._decay, self._phi, _ = integral_factors(a_diag, self.h)

    @property
    def kernel(self):
        return eq22_step_kernel

    def packed(self, n: int) -> np.ndarray:
        """[exp(a h) (4), phi (4), B row-major (16), h, h^2 / 2] per run, (n, 26), for :func:`eq22_step_kernel`."""
        b = np.broadcast_to(self.b, (n, 4, 4)).reshape(n, 16)
        h = np.broadcast_to(np.array([self.h, 0.5 * self.h * self.h]), (n, 2))
        return np.concatenate([np.broadcast_to(self._decay, (n, 4)), np.broadcast_to(self._phi, (n, 4)), b, h], axis=1)

    def forced(self, u: np.ndarray) -> np.ndarray:
        """B u for a batch of inputs u (n, 4), row by row in a fixed order (independent of the batch)."""
        b = self.b if self.b.ndim == 3 else self.b[None]
        return (b * u[:, None, :]).sum(axis=2)

    def __call__(self, pose: np.ndarray, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance pose (n, 3) and x (n, 4) by one period under inputs u (n, 4)."""
        bu = self.forced(u)
        h = self.h
        dtheta = h * x[:, 1] + (0.5 * h * h) * bu[:, 1]
        dist = h * x[:, 0] + (0.5 * h * h) * bu[:, 0]
        return arc_pose(pose, dist, dtheta), x * self._decay + bu * self._phi


@kernel(inline="always")
def eq22_step_kernel(pl, u, pose, x, bu):
    """Compiled :class:`Eq22Step` for one run; ``pl`` is its :meth:`~Eq22Step.packed` row.

    B u, then the body speeds' exact integrals (V and omega are linear in time over the
    period: A[0, 0] = A[1, 1] = 0), the arc of the mean speed, and the exact decay of x.
    """
    for r in range(4):
        a = 0.0
        for j in range(4):
            a += pl[8 + 4 * r + j] * u[j]
        bu[r] = a
    dt, half_h2 = pl[24], pl[25]
    dtheta = dt * x[1] + half_h2 * bu[1]
    dist = dt * x[0] + half_h2 * bu[0]
    arc_pose_step(pose, dist, dtheta)
    for j in range(4):
        x[j] = x[j] * pl[j] + bu[j] * pl[4 + j]


def plant_matrices(robot: RobotParams, plant: PlantOptions | Sequence[PlantOptions]):
    """Diagonal of A and B of the simulated plant: (4,), (4, 4) shared, or (n, 4), (n, 4, 4)."""
    if isinstance(plant, PlantOptions):
        a, b = dynamics_matrices(plant.plant_params(robot))
        return np.diag(a).copy(), b
    mats = [_diagonal_and_b(robot, p) for p in plant]  # a robust batch repeats its K scenarios' plants
    return np.stack([a for a, _ in mats]), np.stack([b for _, b in mats])


@lru_cache(maxsize=256)
def _diagonal_and_b(robot: RobotParams, plant: PlantOptions) -> tuple[np.ndarray, np.ndarray]:
    """One plant's diagonal of A and its B, read-only (configs are frozen, so one solve serves every run)."""
    a, b = dynamics_matrices(plant.plant_params(robot))
    out = np.diag(a).copy(), b.copy()
    for arr in out:
        arr.setflags(write=False)
    return out


@lru_cache(maxsize=256)
def _shared(robot: RobotParams, plant: PlantOptions, dt: float) -> Eq22Step:
    return Eq22Step(*plant_matrices(robot, plant), dt)


def make_paper_step(robot: RobotParams, plant: PlantOptions | Sequence[PlantOptions], dt: float) -> Eq22Step:
    """The exact ZOH step of eq. 22 for one shared plant (cached: configs are frozen) or one per run."""
    if isinstance(plant, PlantOptions):
        return _shared(robot, plant, float(dt))
    return Eq22Step(*plant_matrices(robot, plant), dt)
