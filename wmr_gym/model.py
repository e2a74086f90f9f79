"""The robot model: kinematics (paper eq. 6) and dynamics (paper eq. 22).

State order (docs/design.md#the-robot): the dynamic state is
``x = [V, omega, omega_L, omega_R]`` and the input ``u = [F_L, F_R, tau_L, tau_R]``.
Eq. (9) prints x3, x4 as [omega_R, omega_L], but eqs. (11), (18), (19) and (23) all
pair x3 with the left wheel; we follow the equations. The pose is
``q = [X, Y, theta]``.

The model has no no-slip coupling between the body speeds and the wheel speeds:
that is the paper's model, kept as the default plant; its exact step over a control
period is :class:`wmr_gym.plants.paper.Eq22Step`, the other plants are in :mod:`wmr_gym.plants`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from wmr_gym.config import RobotParams
from wmr_gym.jit import fixed, kernel

__all__ = [
    "dynamics_matrices",
    "kinematics",
    "state_derivative",
    "wheel_speeds",
    "InverseDynamics",
    "inverse_dynamics_step",
    "wheel_speed_pair",
]


def dynamics_matrices(robot: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """A and B of the dynamic model xdot = A x + B u (paper eq. 22).

    Returns
    -------
    A, B : ndarray, shape (4, 4)
    """
    r, d, m, inertia, f = (
        robot.wheel_radius,
        robot.track_width,
        robot.mass,
        robot.inertia,
        robot.friction,
    )
    a = np.diag([0.0, 0.0, -f / inertia, -f / inertia])
    b = np.array(
        [
            [1.0 / m, 1.0 / m, 0.0, 0.0],
            [-d / (2.0 * inertia), d / (2.0 * inertia), 0.0, 0.0],
            [-r / inertia, 0.0, 1.0 / inertia, 0.0],
            [0.0, -r / inertia, 0.0, 1.0 / inertia],
        ]
    )
    return a, b


def kinematics(pose: np.ndarray, v: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Pose derivative [Xdot, Ydot, thetadot] = [V cos theta, V sin theta, omega] (eq. 6).

    ``pose`` has shape (..., 3); ``v`` and ``omega`` shape (...).
    """
    theta = pose[..., 2]
    return np.stack([v * np.cos(theta), v * np.sin(theta), omega], axis=-1)


def state_derivative(pose: np.ndarray, x: np.ndarray, u: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Continuous-time right-hand side of the whole plant (eq. 6 and eq. 22).

    Returns (pose_dot, x_dot) for pose (..., 3), x (..., 4), u (..., 4).
    """
    x_dot = x @ a.T + u @ b.T
    return kinematics(pose, x[..., 0], x[..., 1]), x_dot


def wheel_speeds(v: np.ndarray, omega: np.ndarray, robot: RobotParams) -> np.ndarray:
    """Wheel speeds [omega_L, omega_R] that realise body speeds (V, omega) (eq. 1-4).

    Eq. (4) of the paper prints omega = (V_R + V_L) / D; the correct relation,
    which eq. (5) uses, is V = (V_R + V_L) / 2.
    """
    half = 0.5 * robot.track_width * np.asarray(omega)
    out = np.empty(np.broadcast_shapes(np.shape(v), half.shape) + (2,))
    np.subtract(v, half, out=out[..., 0])
    np.add(v, half, out=out[..., 1])
    out /= robot.wheel_radius
    return out


class InverseDynamics:
    """The input that gives a wanted state derivative: ``u = B^-1 (xdot - A x)`` (eq. 22 inverted).

    B is invertible for any positive parameters; A is diagonal. :meth:`of` gives the
    cached instance of a robot (configs are frozen).
    """

    @staticmethod
    @lru_cache(maxsize=256)
    def of(robot: RobotParams) -> InverseDynamics:
        return InverseDynamics(robot)

    def __init__(self, robot: RobotParams) -> None:
        a, b = (np.array(m, dtype=float) for m in dynamics_matrices(robot))
        a.setflags(write=False)  # shared by every controller of this robot (and known to the LQR solve by identity)
        b.setflags(write=False)
        self._a, self._b = a, b
        self.a_diag = np.diag(a).copy()
        self.b_inv_t = np.linalg.inv(b).T

    def __call__(self, xdot: np.ndarray, x: np.ndarray) -> np.ndarray:
        """u (n, 4) for wanted derivatives xdot (n, 4) at states x (n, 4).

        Summed term by term in a fixed order (not BLAS), so a run's input does not
        depend on the batch it is in and equals the compiled loop's bit for bit.
        """
        d = xdot - self.a_diag * x
        return (d[:, :, None] * self.b_inv_t[None]).sum(axis=1)

    def packed(self) -> np.ndarray:
        """[A diagonal (4), B^-T row-major (16)] for :func:`inverse_dynamics_step`."""
        return np.concatenate([self.a_diag, self.b_inv_t.ravel()])

    @property
    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of the robot (eq. 22)."""
        return self._a, self._b


@kernel(inline="always")
def inverse_dynamics_step(p, po, xdot, x, out):
    """Compiled :class:`InverseDynamics` for one run; ``p[po:]`` is its :meth:`~InverseDynamics.packed` form."""
    for j in range(4):
        acc = 0.0
        for i in range(4):
            acc += (xdot[i] - fixed(p[po + i]) * x[i]) * fixed(p[po + 4 + 4 * i + j])
        out[j] = acc


@kernel(inline="always")
def wheel_speed_pair(v, omega, radius, track):
    """Compiled :func:`wheel_speeds` for one (V, omega): (omega_L, omega_R)."""
    half = 0.5 * track * omega
    return (v - half) / radius, (v + half) / radius
