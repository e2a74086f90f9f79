"""The gains file, ``gains.yaml``: everything a tracker needs to rebuild the tuned controller, nothing implicit.

Format ``wmrtrack-gains/2`` (:data:`GAINS_FORMAT`), written by ``wmrtrack tune`` and read by
:func:`wmr_gym.runtime.load_tracker`. Its sections:

* ``controller`` and ``parameters``: the registered controller's name and its tuned parameters (name to value,
  in the spec's order);
* ``controller_settings``: the fixed settings the parameters were tuned with (the lookahead, the feed-forward
  switch, the derivative filter: :class:`~wmr_gym.config.ControllerConfig`), and for a fractional-order law its
  discretisation (the sum-of-exponentials memory: its horizon and number of modes);
* ``robot``: the model the controller designs with (mass, body and wheel inertia, wheel radius, track,
  friction), and ``plant``: the plant it was tuned on, with the motors' torque limit;
* ``dt``: the control period, and ``cost_weights``: the cost's MSE weights and effort weight (a file without
  them scores with :class:`~wmr_gym.config.SimConfig`'s);
* ``reference``: how to rebuild the reference (a built-in task's name, or the path's points, speed, accel,
  smoothing and hold), the SHA-256 of that definition (:func:`reference_sha256`), its start pose, its duration
  and the reference at five times (``check_samples``): the reader refuses an edited definition, and a rebuilt
  reference more than :data:`CHECK_TOLERANCE` from the samples (another version of the path code);
* ``conventions``: the frames (REP 103: x forward, y left, z up, theta counter-clockwise from x, in the odom
  frame), the order and units of the measured state and of the command;
* ``lqr_gain`` (when the controller has one), and what ``wmrtrack tune`` adds: the limits, the tuner, the
  revision, the tuned run's figures and the verdict.

A version 1 file (``wmrtrack-gains/1``) has no reference or settings to rebuild the controller from: it is
refused with the command that writes a version 2 file.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from wmr_gym.config import ControllerConfig, PlantOptions, RobotParams, SimConfig
from wmr_gym.controllers.registry import available_controllers, controller_spec
from wmr_gym.input_files import load_yaml, read_text
from wmr_gym.problem import TuningProblem, make_problem
from wmr_gym.simulator import sample_times
from wmr_gym.tasks.paths import PathTask
from wmr_gym.tasks.trajectories import Task, available_tasks, make_task

__all__ = [
    "CHECK_TOLERANCE",
    "CONVENTIONS",
    "GAINS_FORMAT",
    "GainsFile",
    "gains_document",
    "problem_of",
    "read_gains",
    "reference_document",
    "check_reference",
    "reference_sha256",
    "task_of",
]

#: The gains file's format and version.
GAINS_FORMAT = "wmrtrack-gains/2"
#: The conventions every gains file states (REP 103 frames; SI units).
CONVENTIONS = {
    "frames": "REP 103: x forward, y left, z up; theta counter-clockwise from x; poses in the odom frame",
    "pose": ["x (m)", "y (m)", "theta (rad)"],
    "velocity": ["V (m/s), forward speed of base_link", "omega (rad/s), yaw rate"],
    "wheel_speeds": ["omega_L (rad/s)", "omega_R (rad/s)"],
    "reference": ["x_r (m)", "y_r (m)", "theta_r (rad)", "v_r (m/s)", "omega_r (rad/s)"],
    "command": ["tau_L (N m)", "tau_R (N m)"],
}


def reference_sha256(definition: dict) -> str:
    """SHA-256 of a reference's definition (its kind and what rebuilds it), as canonical JSON: the same on every
    machine, whatever its floating-point library gives for the sampled table."""
    return hashlib.sha256(json.dumps(definition, sort_keys=True).encode()).hexdigest()


#: Where a gains file samples its reference, as fractions of its duration: the reader checks them.
CHECK_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: How far (m, rad, m/s, rad/s) a rebuilt reference may be from the file's check samples: a last-bit difference of
#: another machine's floating point passes, another version of the path code does not.
CHECK_TOLERANCE = 1e-9


def reference_document(task: Task, start_offset) -> dict:
    """The ``reference`` section of a task (module docstring)."""
    if isinstance(task, PathTask):
        doc: dict = {
            "kind": "path",
            "points": np.asarray(task.points, dtype=float).tolist(),
            "speed": task.speed,
            "accel": task.accel,
            "smoothing": task.smoothing,
            "hold": task.hold,
        }
    elif task.name in available_tasks():
        doc = {"kind": "task", "name": task.name}
    else:
        raise ValueError(f"task {task.name!r} is neither a path nor a registered task: it cannot be written")
    doc["sha256"] = reference_sha256(doc)
    offset = np.zeros(3) if start_offset is None else np.asarray(start_offset, dtype=float)
    doc["start_pose"] = (np.asarray(task.start_pose, dtype=float) + offset).tolist()
    doc["duration_s"] = float(task.duration)
    t = np.array(CHECK_FRACTIONS) * task.duration
    doc["check_samples"] = {"t": t.tolist(), "reference": np.asarray(task.reference(t), dtype=float).tolist()}
    return doc


def _definition(reference: dict) -> dict:
    keys = (
        ("kind", "points", "speed", "accel", "smoothing", "hold")
        if reference.get("kind") == "path"
        else ("kind", "name")
    )
    return {k: reference.get(k) for k in keys}


def check_reference(task: Task, reference: dict, where: str) -> None:
    """ValueError unless ``reference`` is unedited (its hash) and ``task`` rebuilds its check samples."""
    if reference_sha256(_definition(reference)) != reference.get("sha256"):
        raise ValueError(
            f"{where}: the reference does not match its sha256 (edited by hand?); tune again, or pass path="
        )
    samples = reference.get("check_samples") or {}
    t, stored = np.asarray(samples.get("t", []), dtype=float), np.asarray(samples.get("reference", []), dtype=float)
    if t.size == 0 or stored.shape != (t.size, 5):
        raise ValueError(f"{where}: the reference has no check samples; tune again")
    again = np.asarray(task.reference(t), dtype=float)
    if not np.allclose(again, stored, rtol=0.0, atol=CHECK_TOLERANCE):
        worst = float(np.abs(again - stored).max())
        raise ValueError(
            f"{where}: the reference rebuilt here differs from the file's samples by {worst:.3g} (written by another "
            "version of the path code?); tune again with this version, or pass path="
        )


def _fractional_settings(problem: TuningProblem) -> dict | None:
    """The sum-of-exponentials memory of a fractional-order law, as the controller built it for this problem."""
    from wmr_gym.fractional import mode_constants

    if not any(name.startswith("lambda") for name in problem.controller.param_names):
        return None  # no fractional order among its parameters
    horizon = sample_times(problem.task.duration, problem.sim.dt).size * problem.sim.dt
    rho = mode_constants(problem.sim.dt, max(horizon, 128.0, problem.sim.dt))[0]
    return {
        "method": "sum of exponentials of the Caputo kernel (wmr_gym.fractional), reset at t = 0",
        "memory_horizon_s": float(max(horizon, 128.0, problem.sim.dt)),
        "modes": int(rho.size),
    }


def gains_document(problem: TuningProblem, params, *, wheel_inertia: float | None = None) -> dict:
    """The gains file's rebuildable core (module docstring) for ``params`` (k,) of ``problem``'s controller."""
    spec = problem.controller
    x = np.asarray(params, dtype=float).reshape(-1)
    robot = asdict(problem.robot)
    robot["wheel_inertia"] = wheel_inertia
    settings = asdict(problem.controller_config)
    fractional = _fractional_settings(problem)
    sim = problem.sim
    if fractional is not None:
        settings["fractional_memory"] = fractional
    return {
        "format": GAINS_FORMAT,
        "controller": spec.name,
        "parameters": {n: float(v) for n, v in zip(spec.param_names, x, strict=True)},
        "controller_settings": settings,
        "robot": robot,
        "plant": {"model": problem.plant.model, "torque_limit": problem.plant.torque_limit},
        "dt": float(problem.sim.dt),
        "cost_weights": {"mse_weights": list(sim.mse_weights), "effort_weight": float(sim.effort_weight)},
        "reference": reference_document(problem.task, problem.initial_offset),
        "conventions": CONVENTIONS,
    }


class GainsFile:
    """A read gains file: the document, where it came from, and the problem it rebuilds."""

    def __init__(self, doc: dict, where: str) -> None:
        self.doc, self.where = doc, where

    @property
    def controller(self) -> str:
        return self.doc["controller"]

    @property
    def params(self) -> np.ndarray:
        """The parameters (k,) in the controller spec's order."""
        values = self.doc["parameters"]
        return np.array([float(values[n]) for n in controller_spec(self.controller).param_names])


def _need(doc: dict, key: str, where: str):
    if key not in doc:
        raise ValueError(f"{where}: the gains file has no {key!r}; it is not a complete {GAINS_FORMAT} file")
    return doc[key]


def read_gains(path: str | Path) -> GainsFile:
    """Read and check a gains file; ValueError naming the file (and "format" for a file of another format)."""
    path = Path(path)
    where = str(path)
    doc = load_yaml(read_text(path, "gains file"), where)
    if not isinstance(doc, dict) or not isinstance(doc.get("format"), str):
        raise ValueError(f"{where}: not a gains file (no 'format: {GAINS_FORMAT}')")
    if doc["format"] == "wmrtrack-gains/1":
        raise ValueError(
            f"{where}: format wmrtrack-gains/1 has no reference or fixed settings to rebuild the controller from; "
            f"write a {GAINS_FORMAT} file by tuning again (python -m tuners.tune PROBLEM.yaml --out DIR)"
        )
    if doc["format"] != GAINS_FORMAT:
        raise ValueError(f"{where}: format {doc['format']!r} is not one this version reads ({GAINS_FORMAT})")
    name = _need(doc, "controller", where)
    if name not in available_controllers():
        raise ValueError(f"{where}: controller {name!r} is unknown; valid: {', '.join(available_controllers())}")
    spec = controller_spec(name)
    params = _need(doc, "parameters", where)
    if not isinstance(params, dict) or sorted(params) != sorted(spec.param_names):
        raise ValueError(f"{where}: parameters must be {', '.join(spec.param_names)}, each once")
    bad = [k for k in spec.param_names if isinstance(params[k], bool) or not isinstance(params[k], int | float)]
    if bad:
        raise ValueError(f"{where}: parameters.{bad[0]} must be a number, got {params[bad[0]]!r}")
    for key in ("controller_settings", "robot", "plant", "dt", "reference"):
        _need(doc, key, where)
    return GainsFile(doc, where)


def task_of(reference: dict, where: str = "reference") -> Task:
    """The task a ``reference`` section rebuilds (without checking its hash)."""
    kind = reference.get("kind")
    if kind == "task":
        return make_task(reference["name"])
    if kind == "path":
        return PathTask(
            np.asarray(reference["points"], dtype=float),
            speed=reference["speed"],
            accel=reference["accel"] if reference["accel"] is not None else 0.4,
            smoothing=reference["smoothing"],
            hold=reference["hold"],
            where=where,
        )
    raise ValueError(f"{where}: reference.kind must be 'path' or 'task', got {kind!r}")


def problem_of(gains: GainsFile, task: Task | None = None) -> TuningProblem:
    """The problem ``gains`` was tuned on (``task``: another reference through the same robot and controller);
    ValueError if the rebuilt reference's hash differs from the file's."""
    doc, where = gains.doc, gains.where
    settings = {k: v for k, v in doc["controller_settings"].items() if k != "fractional_memory"}
    robot = {k: v for k, v in doc["robot"].items() if k != "wheel_inertia"}
    plant = doc["plant"]
    wheel_inertia = doc["robot"].get("wheel_inertia")
    model_params = None if wheel_inertia is None or plant["model"] == "paper" else {"wheel_inertia": wheel_inertia}
    ref = doc["reference"]
    own = task is None
    task = task_of(ref, f"{where}: reference") if own else task
    dt = float(doc["dt"])
    offset = None
    if own:
        check_reference(task, ref, f"{where}: reference")
        delta = np.asarray(ref["start_pose"], dtype=float) - np.asarray(task.start_pose, dtype=float)
        offset = None if not np.any(delta) else tuple(float(d) for d in delta)
    return make_problem(
        task,
        controller=doc["controller"],
        robot=RobotParams(**robot),
        plant=PlantOptions(model=plant["model"], model_params=model_params, torque_limit=plant["torque_limit"]),
        controller_config=ControllerConfig(**settings),
        sim=SimConfig(dt=dt, **doc.get("cost_weights", {})),
        initial_offset=offset,
    )
