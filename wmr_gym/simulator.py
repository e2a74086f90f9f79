"""The batched closed-loop simulator.

:func:`simulate` runs n closed loops (one controller batch of n parameter sets)
on one task in a single vectorised pass over time. Per control sample it

1. measures the pose and dynamic state (plus sensor noise, if any),
2. asks the controller for u = [F_L, F_R, tau_L, tau_R],
3. checks each run for divergence (non-finite values, a position error beyond
   ``SimConfig.max_position_error``, an input beyond ``SimConfig.max_control``, or a body
   speed or turn rate past the runaway rule's bounds, :meth:`SimConfig.runaway_bounds`);
   a diverged run is frozen and scored by :func:`wmr_gym.cost.tracking_cost`,
4. saturates u and adds the disturbance torque (:class:`PlantOptions`),
5. advances the plant over the period (the batch's plant model, :mod:`wmr_gym.plants`:
   the paper's eq. 22 by default, stepped exactly, :class:`wmr_gym.plants.paper.Eq22Step`).

The controller sees the nominal robot; the plant is the robot with the
:class:`PlantOptions` mismatch factors.

Two backends run that loop (``backend=``, see :mod:`wmr_gym.jit`): ``"compiled"``,
the default, one numba kernel over runs and samples (:mod:`wmr_gym.loops.compiled`),
for every controller whose laws have compiled forms; ``"numpy"``, the readable
reference below (:func:`numpy_loop`), vectorised over the runs. They agree to
1e-9 relative (``tests/test_compiled.py``). :func:`simulate` is four steps: task
preparation (:func:`prepare_batch`), the loop, the metrics (:func:`batch_result`)
and, with ``record=True``, the traces.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache

import numpy as np

from wmr_gym.config import PlantOptions, RobotParams, SimConfig
from wmr_gym.controllers.base import Controller
from wmr_gym.cost import tracking_cost
from wmr_gym.jit import resolve_backend
from wmr_gym.loops.compiled import LoopInputs, LoopOutputs, run_loop
from wmr_gym.loops.layout import RECORD_FIELDS
from wmr_gym.loops.numpy_loop import numpy_loop
from wmr_gym.plants import PlantStep
from wmr_gym.plants import plant_step as _plant_step
from wmr_gym.plants.paper import plant_matrices
from wmr_gym.tasks.trajectories import Task

__all__ = [
    "Traces",
    "SimResult",
    "Actuation",
    "Batch",
    "simulate",
    "sample_times",
    "prepare_batch",
    "numpy_loop",
    "batch_result",
    "loop_inputs",
    "plant_step",
    "plant_matrices",
]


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

    def take(self, index) -> Traces:
        """The traces of runs ``index`` (an int keeps a leading axis of 1)."""
        idx = np.atleast_1d(np.asarray(index, dtype=int))
        ref = self.reference if self.reference.ndim == 2 else self.reference[idx]
        return Traces(
            t=self.t,
            reference=ref,
            pose=self.pose[idx],
            errors=self.errors[idx],
            state=self.state[idx],
            command=self.command[idx],
            inputs=self.inputs[idx],
        )


@dataclass(frozen=True)
class SimResult:
    """Per-run outcome of :func:`simulate`; arrays have leading dimension n.

    cost (n,); mse (n, 3) [MSE e_x, MSE e_y, MSE e_theta], inf for a diverged run
    (it did not track; its cost is the divergence penalty); effort (n,) mean |u|^2/4
    up to the divergence; diverged (n,) bool; diverge_time (n,) s (the duration
    where not diverged);
    peak_torque (n,) N m; peak_force (n,) N; peak_speed (n,) m/s; peak_turn_rate
    (n,) rad/s; traces (or None); controller_stats: per run, what a controller that
    solves online reports of its solves (the NMPC's solve times, iterations and
    failures: :class:`wmr_gym.controllers.nmpc.SolveStats`), or None.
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
    controller_stats: tuple[dict, ...] | None = None

    def __len__(self) -> int:
        return int(self.cost.shape[0])

    @property
    def rms_position_error(self) -> np.ndarray:
        """RMS of the position error per run, m: sqrt(MSE e_x + MSE e_y) (inf for a diverged run)."""
        return np.sqrt(self.mse[:, 0] + self.mse[:, 1])

    def take(self, index) -> SimResult:
        """The results of runs ``index`` (an int or indices; an int keeps a leading axis of 1)."""
        idx = np.atleast_1d(np.asarray(index, dtype=int))
        return SimResult(
            cost=self.cost[idx],
            mse=self.mse[idx],
            effort=self.effort[idx],
            diverged=self.diverged[idx],
            diverge_time=self.diverge_time[idx],
            peak_torque=self.peak_torque[idx],
            peak_force=self.peak_force[idx],
            peak_speed=self.peak_speed[idx],
            peak_turn_rate=self.peak_turn_rate[idx],
            traces=None if self.traces is None else self.traces.take(idx),
            controller_stats=None if self.controller_stats is None else tuple(self.controller_stats[i] for i in idx),
        )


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

    def packed(self, n: int) -> np.ndarray:
        """[limits (4), disturbance (4)] per run, (n, 8), for the compiled loop."""
        return np.concatenate([np.broadcast_to(self.limits, (n, 4)), np.broadcast_to(self.disturbance, (n, 4))], axis=1)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        if self.saturate:
            u = np.clip(u, -self.limits, self.limits)
        if self.disturbed:
            u = u + self.disturbance
        return u


@lru_cache(maxsize=256)
def _shared_actuation(plant: PlantOptions) -> Actuation:
    return Actuation(plant)


def plant_step(robot: RobotParams, plant: PlantOptions | Sequence[PlantOptions], dt: float) -> PlantStep:
    """The step of one batch's plant model (:func:`wmr_gym.plants.plant_step`).

    Parameters
    ----------
    robot : RobotParams
        The nominal robot; each run's plant applies its own factors to it.
    plant : PlantOptions or sequence of PlantOptions
        One for the whole batch, or one per run, all of one model (``PlantOptions.model``).
    dt : float
        The control period (s): the step advances the plant over it with the input held.

    Returns
    -------
    PlantStep
        ``step(pose, x, u)`` in numpy, and the compiled kernel where the model has one.

    Raises
    ------
    ValueError
        For an unknown model, or runs of two models (or two ``model_params``) in one batch.
    """
    return _plant_step(robot, plant, dt)


_REFERENCE_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _task_cache(task: Task) -> dict:
    try:
        return _REFERENCE_CACHE.setdefault(task, {})
    except TypeError:  # a task that cannot be weakly referenced: no cache
        return {}


def start_pose(task: Task) -> np.ndarray:
    """``task.start_pose``, cached per task (read-only)."""
    per_task = _task_cache(task)
    pose = per_task.get("start")
    if pose is None:
        pose = np.array(task.start_pose, dtype=float)
        pose.setflags(write=False)
        per_task["start"] = pose
    return pose


def reference_samples(task: Task, dt: float, n_steps: int) -> np.ndarray:
    """``task.reference`` at the n_steps control samples of period dt, (T, 5); cached per task, read-only."""
    per_task = _task_cache(task)
    key = (float(dt), int(n_steps))
    ref = per_task.get(key)
    if ref is None:
        ref = np.ascontiguousarray(task.reference(np.arange(n_steps) * dt), dtype=float)
        bad = np.flatnonzero(~np.isfinite(ref).all(axis=1))
        if bad.size:
            raise ValueError(f"task {task.name!r}: its reference is not finite at t = {bad[0] * dt:g} s: {ref[bad[0]]}")
        ref.setflags(write=False)
        per_task[key] = ref
    return ref


def sample_times(duration: float, dt: float) -> np.ndarray:
    """Control sample times 0, dt, ..., (N - 1) dt with N = floor(duration / dt); ValueError unless the
    duration is finite and > 0 (a task of no time would score a perfect 0)."""
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"a task's duration must be a finite number > 0, got {duration!r}")
    n = max(int(np.floor(duration / dt + 1e-9)), 1)
    return np.arange(n) * dt


@lru_cache(maxsize=128)
def _standard_normal(seed: int, n_steps: int) -> np.ndarray:
    """The sensor noise's unit draws of an integer seed, (n_steps, 7), read-only: a pure function of its
    arguments, kept because a robust objective (and a noisy nominal one) draws the same seeds at every
    evaluation (at most 128 x n_steps x 7 floats, 9 MB for the S-shape)."""
    z = np.random.default_rng(seed).standard_normal((n_steps, 7))
    z.setflags(write=False)
    return z


def _scale(z: np.ndarray, pose_sd: float, velocity_sd: float) -> np.ndarray:
    """Unit draws (T, 7) scaled in place to the sensor noise: pose columns by pose_sd, state ones by velocity_sd."""
    z[:, :3] *= pose_sd
    z[:, 3:] *= velocity_sd
    return z


@lru_cache(maxsize=256)
def _scaled_normal(seed: int, n_steps: int, pose_sd: float, velocity_sd: float) -> np.ndarray:
    """The sensor noise (n_steps, 7) of an integer seed and a plant's noise levels, read-only: a robust batch
    repeats its K scenarios' seeds for every candidate, and every evaluation meets the same ones."""
    z = _scale(_standard_normal(seed, n_steps).copy(), pose_sd, velocity_sd)
    z.setflags(write=False)
    return z


def _noise(plants: list[PlantOptions], seeds, n_runs: int, n_steps: int) -> np.ndarray | None:
    if not any(p.noisy for p in plants):
        return None
    if seeds is None:
        raise ValueError("a noisy plant needs explicit seeds (one per run)")
    if len(seeds) != n_runs:
        raise ValueError(f"need {n_runs} seeds, got {len(seeds)}")
    draws = [
        _scale(s.standard_normal((n_steps, 7)), p.pose_noise_sd, p.velocity_noise_sd)
        if isinstance(s, np.random.Generator)
        else _scaled_normal(int(s), n_steps, float(p.pose_noise_sd), float(p.velocity_noise_sd))
        for s, p in zip(seeds, plants, strict=True)
    ]
    # (T, n, 7): a view of the run-major array (n, T, 7) the compiled loop reads, not a copy of it
    return np.swapaxes(np.stack(draws), 0, 1)


@dataclass(frozen=True)
class Batch:
    """A batch of n closed loops, prepared: what both loops read.

    t (T,) sample times; unique_refs (n_tasks, T, 5) the reference samples of each
    distinct task and task_index (n,) the task of each run; single_task: one Task
    was given for all runs; run_steps (n,); duration (float or (n,)); pose0 (n, 3);
    x0 (n, 4); advance, the plant step (:class:`wmr_gym.plants.PlantStep`) and
    plant_model its name; actuate, saturation and disturbance; noise (T, n, 7) or None.
    """

    n: int
    dt: float
    t: np.ndarray
    single_task: bool
    unique_refs: np.ndarray
    task_index: np.ndarray
    run_steps: np.ndarray
    duration: float | np.ndarray
    pose0: np.ndarray
    x0: np.ndarray
    advance: PlantStep
    actuate: Actuation
    noise: np.ndarray | None
    plant_model: str = "paper"

    @property
    def ragged(self) -> bool:
        return bool(np.any(self.run_steps != self.t.size))

    @cached_property
    def refs(self) -> np.ndarray:
        """The references the numpy loop reads: (T, 5) for one task, else (T, n, 5) (built on first use)."""
        if self.single_task:
            return self.unique_refs[0]
        return np.ascontiguousarray(np.swapaxes(self.unique_refs[self.task_index], 0, 1))


def _batch_tasks(task, n: int, dt: float):
    """(t, unique_refs, task_index, run_steps, duration, pose0) for one task or one per run."""
    if isinstance(task, Task):
        duration = float(task.duration)
        t = sample_times(duration, dt)
        refs = reference_samples(task, dt, t.size)
        pose = np.tile(start_pose(task), (n, 1))
        return t, refs[None], np.zeros(n, dtype=np.int64), np.full(n, t.size), duration, pose
    tasks = list(task)
    if len(tasks) != n:
        raise ValueError(f"need one Task or {n}, got {len(tasks)}")
    duration = np.array([tk.duration for tk in tasks], dtype=float)
    run_steps = np.array([sample_times(d, dt).size for d in duration])
    t = np.arange(run_steps.max()) * dt
    first: dict[int, int] = {}
    distinct: list[Task] = []
    index = np.empty(n, dtype=np.int64)
    for i, tk in enumerate(tasks):
        if id(tk) not in first:
            first[id(tk)] = len(distinct)
            distinct.append(tk)
        index[i] = first[id(tk)]
    unique = np.stack([reference_samples(tk, dt, t.size) for tk in distinct])  # (n_tasks, T, 5)
    pose = np.stack([start_pose(tk) for tk in tasks])
    return t, unique, index, run_steps, duration, pose


def prepare_batch(
    n: int,
    task: Task | Sequence[Task],
    *,
    robot: RobotParams,
    plant: PlantOptions | Sequence[PlantOptions],
    sim: SimConfig,
    seeds=None,
    initial_offset: np.ndarray | None = None,
) -> Batch:
    """Task preparation: reference samples (cached per task and dt), start poses, plant and noise."""
    dt = sim.dt
    plants = [plant] * n if isinstance(plant, PlantOptions) else list(plant)
    if len(plants) != n:
        raise ValueError(f"need one PlantOptions or {n}, got {len(plants)}")
    if all(p == plants[0] for p in plants):
        plant = plants[0]  # one plant for all: the shared (faster) path
    t, unique, index, run_steps, duration, pose = _batch_tasks(task, n, dt)
    if initial_offset is not None:
        off = np.asarray(initial_offset, dtype=float)
        if off.shape not in ((3,), (n, 3)) or not np.all(np.isfinite(off)):
            raise ValueError(f"initial_offset must be finite with shape (3,) or ({n}, 3), got {off.shape}")
        pose = pose + off
    return Batch(
        n=n,
        dt=dt,
        t=t,
        single_task=isinstance(task, Task),
        unique_refs=unique,
        task_index=index,
        run_steps=run_steps,
        duration=duration,
        pose0=pose,
        x0=np.zeros((n, 4)),
        advance=plant_step(robot, plant, dt),
        actuate=_shared_actuation(plant) if isinstance(plant, PlantOptions) else Actuation(plant),
        noise=_noise(plants, seeds, n, t.size),
        plant_model=plants[0].model,
    )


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
    backend: str | None = None,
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
    backend : "compiled", "numpy" or None
        None: ``$WMRTRACK_BACKEND`` or "compiled". A controller without compiled
        laws (:meth:`Controller.kernels` returns None) runs on numpy unless
        "compiled" is asked for explicitly, which is then a ValueError.
    """
    robot = robot or RobotParams()
    plant = plant or PlantOptions()
    sim = sim or SimConfig()
    chosen = resolve_backend(backend)
    if controller.n_runs == 0:
        return _empty_result(task, sim, record)
    batch, inputs = _prepared(controller.n_runs, task, robot, plant, sim, seeds, initial_offset)
    out = _compiled_outputs(controller, batch, inputs, sim, record, backend) if chosen == "compiled" else None
    if out is None:
        out = numpy_loop(controller, batch, sim, record=record)
    return _with_controller_stats(batch_result(out, batch, sim), controller)


def _compiled_outputs(controller, batch: Batch, inputs, sim: SimConfig, record: bool, backend) -> LoopOutputs | None:
    """The compiled loop's outputs, or None where the controller or the plant has no compiled form (numpy runs)."""
    if hasattr(controller, "preview"):  # a controller that plans ahead (MPPI) packs the reference samples
        controller.preview(batch.refs)
    kernels = controller.kernels(dt=batch.dt, horizon=batch.t.size * batch.dt, x=batch.x0)
    if kernels is None and backend == "compiled":
        raise ValueError(f"{type(controller).__name__} has no compiled form; use backend='numpy'")
    if batch.advance.kernel is None:
        if backend == "compiled":
            raise ValueError(f"the plant {batch.plant_model!r} has no compiled form; use backend='numpy'")
        return None
    if kernels is None:
        return None
    try:
        return run_loop(*kernels, inputs or loop_inputs(batch, sim), record=record, advance=batch.advance.kernel)
    except RuntimeError:
        return None  # the kernel could not be built: warned once, numpy from here on


def _with_controller_stats(result: SimResult, controller: Controller) -> SimResult:
    """The result with what a controller that solves online (the NMPC) reports of its solves, per run."""
    stats = getattr(controller, "stats", None)
    return replace(result, controller_stats=tuple(s.summary() for s in stats)) if stats else result


_MAX_CACHED_BATCHES = 16  # per task


def _prepared(n, task, robot, plant, sim, seeds, initial_offset) -> tuple[Batch, LoopInputs | None]:
    """The prepared batch, reused for the common case: one task and one noise-free plant for all runs.

    The cached batch and its kernel arrays are never written to (the loops copy
    what they change), so repeated calls, e.g. one env step after another, skip
    the preparation.
    """
    shared = isinstance(task, Task) and isinstance(plant, PlantOptions) and not plant.noisy
    if not shared:
        return prepare_batch(
            n, task, robot=robot, plant=plant, sim=sim, seeds=seeds, initial_offset=initial_offset
        ), None
    cache = _task_cache(task)
    last = cache.get("last")  # the same frozen configs as the last call (an env's steps): no hashing of their fields
    if initial_offset is None and last is not None and last[0] == n:
        if last[1] is robot and last[2] is plant and last[3] is sim:
            return last[4]
    off = None if initial_offset is None else np.asarray(initial_offset, dtype=float)
    key = ("batch", n, robot, plant, sim, None if off is None else (off.shape, off.tobytes()))
    hit = cache.get(key)
    if hit is None:
        batch = prepare_batch(n, task, robot=robot, plant=plant, sim=sim, initial_offset=initial_offset)
        for arr in (batch.pose0, batch.x0, batch.task_index, batch.run_steps):
            arr.setflags(write=False)
        hit = (batch, loop_inputs(batch, sim))
        if sum(1 for k in cache if isinstance(k, tuple) and k[0] == "batch") >= _MAX_CACHED_BATCHES:
            for k in [k for k in cache if isinstance(k, tuple) and k[0] == "batch"]:
                del cache[k]
        cache[key] = hit
    if initial_offset is None:
        cache["last"] = (n, robot, plant, sim, hit)
    return hit


def loop_inputs(batch: Batch, sim: SimConfig) -> LoopInputs:
    """The compiled loop's inputs (:class:`~wmr_gym.loops.compiled.LoopInputs`) of a prepared batch."""
    n = batch.n
    noise = None if batch.noise is None else np.ascontiguousarray(np.swapaxes(batch.noise, 0, 1))
    return LoopInputs(
        refs=batch.unique_refs,
        task_index=batch.task_index,
        run_steps=batch.run_steps,
        duration=np.broadcast_to(np.asarray(batch.duration, dtype=float), (n,)),
        t=batch.t,
        pose0=batch.pose0,
        x0=batch.x0,
        plant=batch.advance.packed(n) if batch.advance.kernel is not None else np.zeros((n, 0)),
        actuation=batch.actuate.packed(n),
        noise=noise,
        dt=batch.dt,
        max_control=sim.max_control,
        max_position_error=sim.max_position_error,
        runaway=sim.runaway_bounds(batch.unique_refs)[batch.task_index],
    )


def _empty_result(task, sim: SimConfig, record: bool) -> SimResult:
    """The result of a batch of no runs: every array has leading dimension 0."""
    one = task if isinstance(task, Task) else None
    t = sample_times(float(one.duration), sim.dt) if one is not None else np.zeros(0)
    traces = None
    if record:
        fields = {key: np.zeros((0, t.size, width)) for key, width in RECORD_FIELDS}
        ref = reference_samples(one, sim.dt, t.size) if one is not None else np.zeros((0, 0, 5))
        traces = Traces(t=t, reference=np.array(ref), **fields)
    z = np.zeros(0)
    return SimResult(
        cost=z,
        mse=np.zeros((0, 3)),
        effort=z.copy(),
        diverged=np.zeros(0, dtype=bool),
        diverge_time=z.copy(),
        peak_torque=z.copy(),
        peak_force=z.copy(),
        peak_speed=z.copy(),
        peak_turn_rate=z.copy(),
        traces=traces,
    )


def batch_result(out: LoopOutputs, batch: Batch, sim: SimConfig) -> SimResult:
    """Metrics (MSE, effort, cost, peaks) and traces of a finished loop."""
    diverged = ~out.alive
    with np.errstate(all="ignore"):
        mse = out.sq / batch.run_steps[:, None]
        effort = out.effort / (4 * batch.run_steps)
        cost = tracking_cost(mse, effort, diverged, out.t_div, batch.duration, sim)
    traces = None
    if out.rec is not None:
        fields, start = {}, 0
        for key, width in RECORD_FIELDS:
            fields[key] = np.ascontiguousarray(out.rec[:, :, start : start + width])
            start += width
        reference = batch.unique_refs[0] if batch.single_task else batch.unique_refs[batch.task_index]
        traces = Traces(t=batch.t, reference=np.array(reference), **fields)
    if diverged.any() or not np.isfinite(effort).all():
        mse = np.where(diverged[:, None], np.inf, mse)  # a diverged run did not track: its MSE is inf, not partial
        effort = np.nan_to_num(effort, nan=np.inf)
    return SimResult(
        cost=cost,
        mse=mse,
        effort=effort,
        diverged=diverged,
        diverge_time=out.t_div,
        peak_torque=out.peak_u[:, 2:].max(axis=1),
        peak_force=out.peak_u[:, :2].max(axis=1),
        peak_speed=out.peak_x[:, 0],
        peak_turn_rate=out.peak_x[:, 1],
        traces=traces,
    )
