"""The batched closed-loop simulator.

:func:`simulate` runs n closed loops (one controller batch of n parameter sets)
on one task in a single vectorised pass over time. Per control sample it

1. measures the pose and dynamic state (plus sensor noise, if any),
2. asks the controller for u = [F_L, F_R, tau_L, tau_R],
3. checks each run for divergence (non-finite values, a position error beyond
   ``SimConfig.max_position_error`` or an input beyond ``SimConfig.max_control``);
   a diverged run is frozen and scored by :func:`wmr_gym.cost.tracking_cost`,
4. saturates u and adds the disturbance torque (:class:`PlantOptions`),
5. advances the plant exactly over the period (:class:`wmr_gym.model.PlantStep`).

The controller sees the nominal robot; the plant is the robot with the
:class:`PlantOptions` mismatch factors.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wmr_gym.config import PlantOptions, RobotParams, SimConfig
from wmr_gym.controllers.base import Controller
from wmr_gym.cost import tracking_cost
from wmr_gym.errors import world_errors
from wmr_gym.model import PlantStep, dynamics_matrices
from wmr_gym.trajectories import Task

__all__ = ["Traces", "SimResult", "Actuation", "simulate", "sample_times"]


@dataclass(frozen=True)
class Traces:
    """Time traces of a batch, for plotting. Shapes: n runs, T samples.

    t (T,) s; reference (T, 5) [X_d, Y_d, theta_d, v_d, omega_d] (or (n, T, 5) when
    the runs have their own tasks); pose (n, T, 3);
    errors (n, T, 3) world-frame [e_x, e_y, e_theta]; state (n, T, 4)
    [V, omega, omega_L, omega_R]; command (n, T, 2) [V_c, omega_c]; inputs (n, T, 4)
    [F_L, F_R, tau_L, tau_R] as applied. Samples after a run diverged repeat its
    frozen state.
    """

    t: np.ndarray
    reference: np.ndarray
    pose: np.ndarray
    errors: np.ndarray
    state: np.ndarray
    command: np.ndarray
    inputs: np.ndarray

    @property
    def wheel_speeds(self) -> np.ndarray:
        """[omega_L, omega_R] (n, T, 2), rad/s."""
        return self.state[..., 2:4]

    @property
    def forces(self) -> np.ndarray:
        """[F_L, F_R] (n, T, 2), N."""
        return self.inputs[..., 0:2]

    @property
    def torques(self) -> np.ndarray:
        """[tau_L, tau_R] (n, T, 2), N m."""
        return self.inputs[..., 2:4]


@dataclass(frozen=True)
class SimResult:
    """Per-run outcome of :func:`simulate`; arrays have leading dimension n.

    cost (n,); mse (n, 3) [MSE e_x, MSE e_y, MSE e_theta]; effort (n,) mean |u|^2/4;
    diverged (n,) bool; diverge_time (n,) s (the duration where not diverged);
    peak_torque (n,) N m; peak_force (n,) N; peak_speed (n,) m/s; peak_turn_rate
    (n,) rad/s; traces (or None).
    """

    cost: np.ndarray
    mse: np.ndarray
    effort: np.ndarray
    diverged: np.ndarray
    diverge_time: np.ndarray
    peak_torque: np.ndarray
    peak_force: np.ndarray
    peak_speed: np.ndarray
    peak_turn_rate: np.ndarray
    traces: Traces | None = None


class Actuation:
    """What reaches the plant: u saturated at the force and torque limits, plus the
    disturbance torque (:class:`PlantOptions`). The identity by default.

    ``plant`` is one :class:`PlantOptions` for every run, or a sequence of n (one a run).
    """

    def __init__(self, plant: PlantOptions | Sequence[PlantOptions]) -> None:
        plants = [plant] if isinstance(plant, PlantOptions) else list(plant)
        lim_f = np.array([np.inf if p.force_limit is None else p.force_limit for p in plants])
        lim_t = np.array([np.inf if p.torque_limit is None else p.torque_limit for p in plants])
        dist = np.array([p.disturbance_torque for p in plants])
        self.limits = np.stack([lim_f, lim_f, lim_t, lim_t], axis=1)
        self.disturbance = np.stack([0 * dist, 0 * dist, dist, dist], axis=1)
        if isinstance(plant, PlantOptions):
            self.limits, self.disturbance = self.limits[0], self.disturbance[0]
        self.saturate = bool(np.isfinite(self.limits).any())
        self.disturbed = bool(np.any(self.disturbance != 0.0))

    def __call__(self, u: np.ndarray) -> np.ndarray:
        if self.saturate:
            u = np.clip(u, -self.limits, self.limits)
        if self.disturbed:
            u = u + self.disturbance
        return u


def plant_matrices(robot: RobotParams, plant: PlantOptions | Sequence[PlantOptions]):
    """Diagonal of A and B of the simulated plant: (4,), (4, 4) shared, or (n, 4), (n, 4, 4)."""
    if isinstance(plant, PlantOptions):
        a, b = dynamics_matrices(plant.plant_params(robot))
        return np.diag(a).copy(), b
    mats = [dynamics_matrices(p.plant_params(robot)) for p in plant]
    return np.stack([np.diag(a) for a, _ in mats]), np.stack([b for _, b in mats])


def sample_times(duration: float, dt: float) -> np.ndarray:
    """Control sample times 0, dt, ..., (N - 1) dt with N = floor(duration / dt)."""
    n = max(int(np.floor(duration / dt + 1e-9)), 1)
    return np.arange(n) * dt


def _noise(plants: list[PlantOptions], seeds, n_runs: int, n_steps: int) -> np.ndarray | None:
    pose_sd = np.array([p.pose_noise_sd for p in plants])
    vel_sd = np.array([p.velocity_noise_sd for p in plants])
    if not (np.any(pose_sd > 0) or np.any(vel_sd > 0)):
        return None
    if seeds is None:
        raise ValueError("a noisy plant needs explicit seeds (one per run)")
    if len(seeds) != n_runs:
        raise ValueError(f"need {n_runs} seeds, got {len(seeds)}")
    gens = [s if isinstance(s, np.random.Generator) else np.random.default_rng(int(s)) for s in seeds]
    z = np.stack([g.standard_normal((n_steps, 7)) for g in gens], axis=1)
    z[..., :3] *= pose_sd[None, :, None]
    z[..., 3:] *= vel_sd[None, :, None]
    return z


def simulate(
    controller: Controller,
    task: Task | Sequence[Task],
    *,
    robot: RobotParams | None = None,
    plant: PlantOptions | Sequence[PlantOptions] | None = None,
    sim: SimConfig | None = None,
    seeds: Sequence[int] | Sequence[np.random.Generator] | None = None,
    initial_offset: np.ndarray | None = None,
    record: bool = False,
) -> SimResult:
    """Simulate ``controller.n_runs`` closed loops on ``task``.

    Parameters
    ----------
    controller : Controller
        A batch of n controllers (its own nominal model inside).
    task : Task or sequence of n Tasks
        One task for every run, or one per run (then each run is scored over its
        own duration, and the batch runs as long as the longest).
    robot : RobotParams
        The nominal robot; the plant applies ``plant``'s factors to it.
    plant : PlantOptions or sequence of n PlantOptions
        One plant for every run, or one per run (scenarios).
    sim : SimConfig
    seeds : sequence of n ints or Generators, optional
        Per-run noise streams; required when the plant is noisy.
    initial_offset : array (3,) or (n, 3), optional
        Added to the task's start pose [X, Y, theta].
    record : bool
        Return :class:`Traces` as well.
    """
    robot = robot or RobotParams()
    plant = plant or PlantOptions()
    sim = sim or SimConfig()
    n = controller.n_runs
    dt = sim.dt
    plants = [plant] * n if isinstance(plant, PlantOptions) else list(plant)
    if len(plants) != n:
        raise ValueError(f"need one PlantOptions or {n}, got {len(plants)}")
    if all(p == plants[0] for p in plants):
        plant = plants[0]  # one plant for all: the shared (faster) path
    if isinstance(task, Task):
        duration = float(task.duration)
        t = sample_times(duration, dt)
        run_steps = np.full(n, t.size)
        refs = task.reference(t)
        pose = np.tile(task.start_pose, (n, 1))
    else:
        tasks = list(task)
        if len(tasks) != n:
            raise ValueError(f"need one Task or {n}, got {len(tasks)}")
        duration = np.array([tk.duration for tk in tasks], dtype=float)
        run_steps = np.array([sample_times(d, dt).size for d in duration])
        t = np.arange(run_steps.max()) * dt
        refs = np.stack([tk.reference(t) for tk in tasks], axis=1)  # (T, n, 5)
        pose = np.stack([tk.start_pose for tk in tasks])
    n_steps = t.size
    ragged = bool(np.any(run_steps != n_steps))
    if initial_offset is not None:
        off = np.asarray(initial_offset, dtype=float)
        if off.shape not in ((3,), (n, 3)) or not np.all(np.isfinite(off)):
            raise ValueError(f"initial_offset must be finite with shape (3,) or ({n}, 3), got {off.shape}")
        pose = pose + off
    x = np.zeros((n, 4))
    advance = PlantStep(*plant_matrices(robot, plant), dt)
    noise = _noise(plants, seeds, n, n_steps)
    controller.reset(dt=dt, horizon=n_steps * dt, pose=pose, x=x)

    sq = np.zeros((n, 3))
    effort = np.zeros(n)
    peak_u = np.zeros((n, 4))
    peak_x = np.zeros((n, 2))
    alive = np.ones(n, dtype=bool)
    all_alive = True
    t_div = np.broadcast_to(np.asarray(duration, dtype=float), (n,)).copy()
    bound2 = sim.max_position_error**2
    actuate = Actuation(plant)
    if record:
        fields = (("pose", 3), ("errors", 3), ("state", 4), ("command", 2), ("inputs", 4))
        rec = {key: np.zeros((n_steps, n, d)) for key, d in fields}

    with np.errstate(all="ignore"):
        for k in range(n_steps):
            ref = refs[k]
            err = world_errors(ref, pose)
            if noise is None:
                u = controller.step(ref, pose, x)
            else:
                u = controller.step(ref, pose + noise[k, :, :3], x + noise[k, :, 3:])
            # NaN and inf fail the comparisons, so these also catch non-finite values
            bad = ~(np.abs(u).max(axis=1) <= sim.max_control)
            bad |= ~(err[:, 0] ** 2 + err[:, 1] ** 2 <= bound2)
            if bad.any():
                bad &= alive if not ragged else alive & (k < run_steps)
                alive &= ~bad
                t_div[bad] = t[k]
                all_alive = False
                u = np.where(alive[:, None], u, 0.0)
            u = actuate(u)
            if ragged and k == run_steps.min():
                all_alive = False  # from here on some runs are past their end
            if all_alive:
                sq += err * err
                effort += (u * u).sum(axis=1)
                np.maximum(peak_u, np.abs(u), out=peak_u)
                np.maximum(peak_x, np.abs(x[:, :2]), out=peak_x)
            else:
                live = alive & (k < run_steps) if ragged else alive
                sq += np.where(live[:, None], err * err, 0.0)
                effort += np.where(live, (u * u).sum(axis=1), 0.0)
                np.maximum(peak_u, np.where(live[:, None], np.abs(u), 0.0), out=peak_u)
                np.maximum(peak_x, np.where(live[:, None], np.abs(x[:, :2]), 0.0), out=peak_x)
            if record:
                rec["pose"][k], rec["errors"][k], rec["state"][k], rec["inputs"][k] = pose, err, x, u
                if controller.command is not None:
                    rec["command"][k] = controller.command
            new_pose, new_x = advance(pose, x, u)
            if all_alive or alive.all():  # all_alive skips the check in the usual case
                pose, x = new_pose, new_x
            else:
                if not alive.any():
                    if record:
                        for key in rec:
                            rec[key][k + 1 :] = rec[key][k]
                    break
                pose = np.where(alive[:, None], new_pose, pose)
                x = np.where(alive[:, None], new_x, x)

    diverged = ~alive
    mse = sq / run_steps[:, None]
    effort = effort / (4 * run_steps)
    cost = tracking_cost(mse, effort, diverged, t_div, duration, sim)
    traces = None
    if record:
        tr = {key: np.ascontiguousarray(np.swapaxes(v, 0, 1)) for key, v in rec.items()}
        traces = Traces(t=t, reference=refs if refs.ndim == 2 else np.swapaxes(refs, 0, 1), **tr)
    return SimResult(
        cost=cost,
        mse=np.where(diverged[:, None], np.nan_to_num(mse, nan=np.inf, posinf=np.inf), mse),
        effort=np.nan_to_num(effort, nan=np.inf),
        diverged=diverged,
        diverge_time=t_div,
        peak_torque=peak_u[:, 2:].max(axis=1),
        peak_force=peak_u[:, :2].max(axis=1),
        peak_speed=peak_x[:, 0],
        peak_turn_rate=peak_x[:, 1],
        traces=traces,
    )
