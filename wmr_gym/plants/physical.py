"""The physically consistent plant: a differential-drive robot whose wheels roll without slipping.

Two motors, one per wheel, and the ground moves the body through the wheels (the
standard nonholonomic model of a differential drive with its centre of mass on the
wheel axle, e.g. Fierro and Lewis 1997). With the no-slip constraint
``omega_R = (V + b omega) / r``, ``omega_L = (V - b omega) / r`` (b = D / 2), each wheel
``I_w omegadot_i = tau_i - r F_i - f omega_i`` (the wheel row of eq. 22, F_i now the
ground's traction, a constraint force), and the body ``m Vdot = F_L + F_R``,
``I omegadot = b (F_R - F_L)``, eliminating the tractions gives

    (m + 2 I_w / r^2) Vdot        = (tau_L + tau_R) / r   - (2 f / r^2) V
    (I + 2 I_w b^2 / r^2) omegadot = b (tau_R - tau_L) / r - (2 f b^2 / r^2) omega

Both rows are linear with a constant diagonal A, so the step is exact over the zero-order
hold (:func:`~wmr_gym.plants.base.integral_factors`) and the position takes the arc of the
mean speed, as the paper's plant does. The wheel speeds follow the body (no state of their own).

The controllers command four inputs; this plant has two motors. The rule (``docs/design.md#plants``):
the motors apply the commanded wheel torques ``tau_L``, ``tau_R``, and the body forces ``F_L``,
``F_R`` are dropped. In eq. 22 tau_i is the torque on the wheel and F_i the force the wheel
puts on the body; on a real robot the second follows from the first through the ground, so the
wheel torque is the only command a motor can carry. The torque limits, the disturbance torque
and the peak-torque metric therefore all mean the motor's torque on this plant.

Parameters: m, I, r, D and f are the nominal robot's (paper Table 1 and our f), with the
:class:`~wmr_gym.config.PlantOptions` factors; I_w, the wheel's spin inertia, is
:class:`PhysicalParams`' (the paper's I = 2.5 kg m^2 for a wheel of 5 cm radius is not a
physical value, so this plant does not use it for the wheels).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wmr_gym.config import PlantOptions, RobotParams
from wmr_gym.jit import kernel
from wmr_gym.plants.base import PlantStep, arc_pose, arc_pose_step, integral_factors, plants_of

__all__ = ["PhysicalParams", "NoSlipStep", "body_matrices", "no_slip_step_kernel", "make_no_slip_step"]

#: Columns of a packed row: decay, phi, psi of (V, omega), torque gains (V, omega), r, b.
PACKED_WIDTH = 10


@dataclass(frozen=True)
class PhysicalParams:
    """The physical plant's own parameters.

    wheel_inertia : float
        I_w, each wheel's spin inertia about its axle, kg m^2. 2.5e-4: a 0.2 kg solid
        disc of the paper's radius (r = 0.05 m), 1/2 m r^2 (our choice; the paper gives none).
    """

    wheel_inertia: float = 2.5e-4

    def __post_init__(self) -> None:
        if not (self.wheel_inertia >= 0.0 and np.isfinite(self.wheel_inertia)):
            raise ValueError(f"PhysicalParams.wheel_inertia must be finite and >= 0, got {self.wheel_inertia!r}")


def body_matrices(robot: RobotParams, params: PhysicalParams) -> tuple[np.ndarray, np.ndarray]:
    """(a (2,), g (2,)) of the body rows: [Vdot, omegadot] = a [V, omega] + g [tau_L + tau_R, tau_R - tau_L]."""
    r, b, f, iw = robot.wheel_radius, 0.5 * robot.track_width, robot.friction, params.wheel_inertia
    m_v = robot.mass + 2.0 * iw / r**2
    m_w = robot.inertia + 2.0 * iw * b * b / r**2
    a = np.array([-2.0 * f / (r * r * m_v), -2.0 * f * b * b / (r * r * m_w)])
    g = np.array([1.0 / (r * m_v), b / (r * m_w)])
    return a, g


class NoSlipStep(PlantStep):
    """The exact ZOH step of the no-slip plant for one batch (one shared plant or one per run)."""

    def __init__(self, robots: Sequence[RobotParams], params: PhysicalParams, h: float) -> None:
        self.h = float(h)
        rows = []
        for robot in robots:
            a, g = body_matrices(robot, params)
            decay, phi, psi = integral_factors(a, self.h)
            rows.append(np.concatenate([decay, phi, psi, g, [robot.wheel_radius, 0.5 * robot.track_width]]))
        self._rows = np.array(rows)

    @property
    def kernel(self):
        return no_slip_step_kernel

    def packed(self, n: int) -> np.ndarray:
        """[e^{a h} (2), phi (2), psi (2), g (2), r, b] per run, (n, 10)."""
        return np.array(np.broadcast_to(self._rows, (n, PACKED_WIDTH)))  # a writable copy: the loop's type

    def __call__(self, pose: np.ndarray, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = np.broadcast_to(self._rows, (pose.shape[0], PACKED_WIDTH))
        decay, phi, psi, g = p[:, 0:2], p[:, 2:4], p[:, 4:6], p[:, 6:8]
        r, b = p[:, 8], p[:, 9]
        c = g * np.stack([u[:, 2] + u[:, 3], u[:, 3] - u[:, 2]], axis=1)
        body = x[:, :2]
        travel = body * phi + c * psi  # [distance, heading change]
        new_pose = arc_pose(pose, travel[:, 0], travel[:, 1])
        v, w = (body * decay + c * phi).T
        new_x = np.stack([v, w, (v - b * w) / r, (v + b * w) / r], axis=1)
        return new_pose, new_x


@kernel
def no_slip_step_kernel(pl, u, pose, x, scratch):
    """Compiled :class:`NoSlipStep` for one run; ``pl`` is its packed row."""
    c_v = pl[6] * (u[2] + u[3])
    c_w = pl[7] * (u[3] - u[2])
    dist = x[0] * pl[2] + c_v * pl[4]
    dtheta = x[1] * pl[3] + c_w * pl[5]
    arc_pose_step(pose, dist, dtheta)
    v = x[0] * pl[0] + c_v * pl[2]
    w = x[1] * pl[1] + c_w * pl[3]
    r, b = pl[8], pl[9]
    x[0] = v
    x[1] = w
    x[2] = (v - b * w) / r
    x[3] = (v + b * w) / r


def make_no_slip_step(robot: RobotParams, plant: PlantOptions | Sequence[PlantOptions], dt: float) -> NoSlipStep:
    """The no-slip plant's step: the nominal robot with each run's factors, the model's own parameters."""
    plants = plants_of(plant)
    params = plants[0].model_params or PhysicalParams()
    robots = [p.plant_params(robot) for p in plants]
    if all(rb == robots[0] for rb in robots):
        robots = robots[:1]
    return NoSlipStep(robots, params, dt)
