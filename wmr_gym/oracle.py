"""An independent reference implementation of the closed loop, by ``solve_ivp``.

The controller is a digital controller: it is sampled every ``dt`` and its input
is held between samples (zero-order hold). :func:`simulate` advances the plant
over each period by its closed form (:class:`wmr_gym.plants.paper.Eq22Step`); here the
plant's differential equations (eq. 6 and eq. 22, :func:`wmr_gym.model.state_derivative`)
are integrated instead by ``scipy.integrate.solve_ivp`` (DOP853) at tight
tolerance, sample by sample. It shares the controller, the task and the cost
with the fast simulator and nothing of its time stepping, so it is the accuracy
oracle of the tests and the speed baseline of ``python -m wmr_gym.bench``. With a
small ``dt`` it also approximates the continuous-time controller of the paper.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from wmr_gym.config import PlantOptions, RobotParams, SimConfig
from wmr_gym.controllers.base import Controller
from wmr_gym.cost import tracking_cost
from wmr_gym.model import dynamics_matrices, state_derivative
from wmr_gym.simulator import Actuation, SimResult, sample_times
from wmr_gym.tasks.trajectories import Task
from wmr_gym.tracking_errors import world_errors

__all__ = ["simulate_reference"]


def simulate_reference(
    controller: Controller,
    task: Task,
    *,
    robot: RobotParams | None = None,
    plant: PlantOptions | None = None,
    sim: SimConfig | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> SimResult:
    """Simulate like :func:`wmr_gym.simulate`, integrating the plant with solve_ivp.

    No sensor noise and no divergence handling: meant for runs that track.
    """
    robot = robot or RobotParams()
    plant = plant or PlantOptions()
    sim = sim or SimConfig()
    if plant.noisy:
        raise ValueError("the reference implementation has no sensor noise")
    n = controller.n_runs
    dt = sim.dt
    t = sample_times(task.duration, dt)
    refs = task.reference(t)
    a, b = dynamics_matrices(plant.plant_params(robot))
    actuate = Actuation(plant)
    pose = np.tile(task.start_pose, (n, 1))
    x = np.zeros((n, 4))
    controller.reset(dt=dt, horizon=t.size * dt, pose=pose, x=x)
    sq = np.zeros((n, 3))
    effort = np.zeros(n)
    peak_u = np.zeros((n, 4))
    peak_x = np.zeros((n, 2))

    def rhs(_t, y, u):
        y = y.reshape(n, 7)
        pose_dot, x_dot = state_derivative(y[:, :3], y[:, 3:], u, a, b)
        return np.concatenate([pose_dot, x_dot], axis=1).ravel()

    y = np.concatenate([pose, x], axis=1).ravel()
    for k in range(t.size):
        state = y.reshape(n, 7)
        pose, x = state[:, :3], state[:, 3:]
        err = world_errors(refs[k], pose)
        u = actuate(controller.step(refs[k], pose, x))
        sq += err * err
        effort += (u * u).sum(axis=1)
        np.maximum(peak_u, np.abs(u), out=peak_u)
        np.maximum(peak_x, np.abs(x[:, :2]), out=peak_x)
        sol = solve_ivp(rhs, (t[k], t[k] + dt), y, method="DOP853", rtol=rtol, atol=atol, args=(u,))
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed at t={t[k]:.3f}: {sol.message}")
        y = sol.y[:, -1]
    return _as_result(sq, effort, peak_u, peak_x, t.size, task, sim)


def _as_result(sq, effort, peak_u, peak_x, samples: int, task: Task, sim: SimConfig) -> SimResult:
    """The :class:`SimResult` of the accumulated squares, effort and peaks (no run diverges here)."""
    n = sq.shape[0]
    mse = sq / samples
    effort = effort / (4 * samples)
    diverged = np.zeros(n, dtype=bool)
    return SimResult(
        cost=tracking_cost(mse, effort, diverged, np.full(n, task.duration), task.duration, sim),
        mse=mse,
        effort=effort,
        diverged=diverged,
        diverge_time=np.full(n, float(task.duration)),
        peak_torque=peak_u[:, 2:].max(axis=1),
        peak_force=peak_u[:, :2].max(axis=1),
        peak_speed=peak_x[:, 0],
        peak_turn_rate=peak_x[:, 1],
    )
