"""The problem file: one YAML file describes one robot's tuning job (docs/tune-your-robot.md).

>>> from wmr_gym import load_problem, load_job
>>> problem = load_problem("examples/robot.yaml")   # the TuningProblem that ``wmrtrack tune`` tunes
>>> job = load_job("examples/robot.yaml")           # the same, with the tuner, budget, limits and checks

The schema (:class:`ProblemFile`, version :data:`SCHEMA_VERSION`) is validated by pydantic;
units are SI (kg, m, s, N m, rad/s). Every error is a :class:`ValueError` with a one-line
message that names the key (``robot.mass: must be > 0``) or the CSV line, and a misspelt
key gets the closest valid one. The command line turns the same message into exit 2.

The robot's keys map onto the simulator as follows (the paper's eq. 22 has one inertia I for
the body's yaw and for each wheel; the file keeps the two apart):

* ``mass``, ``body_inertia``, ``wheel_radius``, ``track``, ``friction`` are the controller's
  model (:class:`~wmr_gym.config.RobotParams`: ``body_inertia`` is its ``inertia``) and the
  simulated robot's;
* ``wheel_inertia`` is the physical and MuJoCo plants' wheel spin inertia
  (:class:`~wmr_gym.plants.PhysicalParams`); eq. 22, the paper's plant, has no separate one.

``motors.max_torque`` is each wheel motor's limit. ``motors.handling: saturate`` (the default)
simulates motors that saturate there, as real ones do; ``constrain`` simulates unlimited motors
and asks the tuner for gains that never command more (Deb's feasibility rules,
:mod:`wmr_gym.constraints`). A path whose own accelerations ask more torque than the motors
give, whatever the gains, is refused before any tuning (:meth:`PathTask.motor_demand`).
"""

from __future__ import annotations

import difflib
import hashlib
import re
from dataclasses import dataclass
from dataclasses import replace as replace_config
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from wmr_gym.config import ControllerConfig, PlantOptions, RobotParams, SimConfig
from wmr_gym.controllers.lqr_tracking import lqr_config_for_plant
from wmr_gym.controllers.registry import available_controllers, controller_spec
from wmr_gym.input_files import MAX_PROBLEM_BYTES, load_yaml, read_text, resolve_inside
from wmr_gym.plants.registry import available_plants, plant_spec
from wmr_gym.problem import TuningProblem, make_problem
from wmr_gym.tasks.paths import DEFAULT_ACCEL, PathTask, read_path_csv, round_corners, stray
from wmr_gym.tasks.trajectories import Task, available_tasks, make_task

__all__ = [
    "MAX_BUDGET",
    "MAX_DURATION",
    "MAX_STEPS",
    "MIN_DT",
    "MIN_SPEED",
    "AUTO",
    "AUTO_CANDIDATES",
    "SCHEMA_VERSION",
    "ProblemFile",
    "TuningJob",
    "VerdictSettings",
    "load_job",
    "load_problem",
    "parse_job",
    "path_warnings",
]

#: The version of the problem file's schema; a file may state it as ``version: 1``.
SCHEMA_VERSION = 1
#: ``controller: auto``: tune the candidate controllers within the budget and keep the one that passes best.
AUTO = "auto"
#: The controllers ``controller: auto`` tries, in this order (a tie keeps the first).
AUTO_CANDIDATES = ("bsc_fopid", "lqr_fopid", "stanley", "pid_lqr", "rpp")
#: The largest ``budget`` (evaluations): about a day of robust tuning on 2 cores.
MAX_BUDGET = 1_000_000
#: The longest reference a problem may have, s (its duration, the hold included).
MAX_DURATION = 6 * 3600.0
#: The most control periods of one episode (the path's duration over dt).
MAX_STEPS = 2_000_000
#: The shortest control period, s.
MIN_DT = 1e-4
#: The slowest cruise speed, m/s.
MIN_SPEED = 1e-3
#: A ROS 2 node name: letters, digits and underscores, not starting with a digit, short enough for a file name.
NODE_PATTERN = r"^[A-Za-z_][A-Za-z0-9_]{0,199}$"

_Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Strict(BaseModel):
    # strict: a boolean is no number and a float no integer (``max_torque: true`` is refused, not 1 N m)
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class RobotSection(_Strict):
    """The robot: its mass and inertias, its wheels."""

    mass: float = Field(gt=0, allow_inf_nan=False, description="kg")
    body_inertia: float = Field(gt=0, allow_inf_nan=False, description="kg m^2 about the vertical axis")
    wheel_radius: float = Field(gt=0, allow_inf_nan=False, description="m")
    track: float = Field(gt=0, allow_inf_nan=False, description="m between the wheels")
    wheel_inertia: float = Field(2.5e-4, ge=0, allow_inf_nan=False, description="kg m^2 per wheel with its motor")
    friction: float = Field(0.05, ge=0, allow_inf_nan=False, description="viscous wheel friction, N m s/rad")


class MotorsSection(_Strict):
    """Each wheel motor's limits."""

    max_torque: float | None = Field(None, gt=0, allow_inf_nan=False, description="N m per wheel")
    max_speed: float | None = Field(None, gt=0, allow_inf_nan=False, description="rad/s per wheel")
    handling: Literal["saturate", "constrain"] = "saturate"


class PathSection(_Strict):
    """The path: a CSV file, waypoints or a built-in task's name (exactly one)."""

    csv: str | None = None
    waypoints: list[list[float]] | None = None
    task: str | None = None
    speed: float | None = Field(None, ge=MIN_SPEED, allow_inf_nan=False, description="m/s along the path")
    accel: float = Field(DEFAULT_ACCEL, gt=0, allow_inf_nan=False, description="m/s^2 at start and stop")
    smoothing: float = Field(0.0, ge=0, allow_inf_nan=False, description="m: 0 passes through every point")
    hold: float = Field(0.0, ge=0, allow_inf_nan=False, description="s at rest at the end, scored (the horizon)")
    start: list[_Finite] | None = Field(None, description="[x, y, theta] of the robot at t = 0; default the path's")
    corner_radius: float | Literal["auto"] | None = Field(
        None, description="m: round each corner with an arc of this radius (auto: speed^2 / accel); none: a spline"
    )
    tolerance: float = Field(0.05, gt=0, allow_inf_nan=False, description="m the reference may stray from the points")

    @model_validator(mode="after")
    def _one_source(self):
        given = [k for k in ("csv", "waypoints", "task") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of csv, waypoints or task, got {given or 'none'}")
        if self.start is not None and len(self.start) != 3:
            raise ValueError("start must be [x, y, theta]")
        return self


class NoiseSection(_Strict):
    """Sensor noise and a constant disturbance, as the robot's sensors and floor give them."""

    pose_sd: float = Field(0.0, ge=0, allow_inf_nan=False, description="m and rad, per control sample")
    velocity_sd: float = Field(0.0, ge=0, allow_inf_nan=False, description="m/s and rad/s, per sample")
    disturbance_torque: float = Field(0.0, allow_inf_nan=False, description="N m on both wheels")
    redraw: bool = Field(False, description="new noise and disturbance (+-disturbance_torque) at every evaluation")


class VerdictSection(_Strict):
    """When gains hold: the checks after tuning (:class:`VerdictSettings`)."""

    max_rms_error: float = Field(0.05, gt=0, allow_inf_nan=False, description="m of RMS position error")
    max_saturation: float = Field(0.05, ge=0, le=1, description="fraction of the time a motor may sit at its limit")
    perturbed: int = Field(20, ge=0, le=1000, description="perturbed robots to check")
    mass: float = Field(0.2, ge=0, lt=1, description="+- fraction of the mass")
    inertia: float = Field(0.3, ge=0, lt=1, description="+- fraction of the body inertia")
    friction: float = Field(0.5, ge=0, lt=1, description="+- fraction of the friction")
    mujoco: bool = True


class RobustSection(_Strict):
    """Tune on several robots at once: each evaluation runs the gains on ``scenarios`` robots drawn (once, from
    the seed) within the verdict's ranges of mass, inertia and friction, and scores their mean (or CVaR)."""

    scenarios: int = Field(16, ge=0, le=256, description="robots per evaluation; 0: the nominal robot only")
    risk: Literal["mean", "cvar"] = "mean"


class CostSection(_Strict):
    """The tuned cost: the paper's MSE of the errors plus ``effort_weight`` times the mean squared input
    (:class:`~wmr_gym.config.SimConfig`). The small default makes a loop that chatters between the torque limits
    (which tracks in simulation, its motors pinned at the limit) cost several times a smooth one, and moves a
    smooth loop's cost by about 10 %."""

    effort_weight: float = Field(1e-5, ge=0, allow_inf_nan=False)


class ProblemFile(_Strict):
    """One tuning job (module docstring). Keys and units are those of the documented example."""

    version: Literal[1] = SCHEMA_VERSION
    robot: RobotSection
    motors: MotorsSection = MotorsSection()
    path: PathSection
    plant: str = "physical"
    controller: str = "lqr_fopid"
    tuner: str = "cma"
    budget: int = Field(300, ge=1, le=MAX_BUDGET)
    seed: int = Field(0, ge=0)
    dt: float = Field(0.02, ge=MIN_DT, le=0.5, allow_inf_nan=False, description="control period, s")
    noise: NoiseSection = NoiseSection()
    verdict: VerdictSection = VerdictSection()
    robust: RobustSection = RobustSection()
    cost: CostSection = CostSection()
    node: str = Field("wmr_tracker", description="the ROS 2 node's name")
    lqr_model: Literal["auto", "eq22", "no_slip"] = Field(
        "auto", description="what the LQR laws design with; auto: the robot's own two-motor model on such a plant"
    )
    search: dict[str, list[float]] | None = Field(
        None, description="the search box per parameter, {name: [low, high]} (default: the controller's box)"
    )

    @field_validator("node")
    @classmethod
    def _node(cls, v: str) -> str:
        if not re.fullmatch(NODE_PATTERN, v):
            raise ValueError(
                f"{v[:40] + ('...' if len(v) > 40 else '')!r} is not a ROS 2 node name: 1-200 letters, digits and "
                "underscores, not starting with a digit"
            )
        return v

    @field_validator("plant")
    @classmethod
    def _plant(cls, v: str) -> str:
        return _known(v, available_plants(), "plant")

    @field_validator("controller")
    @classmethod
    def _controller(cls, v: str) -> str:
        return v if v == AUTO else _known(v, (*available_controllers(), AUTO), "controller")


def _known(value: str, names, what: str) -> str:
    if value not in names:
        close = difflib.get_close_matches(value, names, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown {what} {value!r}{hint} valid: {', '.join(names)}")
    return value


@dataclass(frozen=True)
class VerdictSettings:
    """The checks that say whether tuned gains will hold on the robot: the nominal problem, MuJoCo (when
    installed and ``mujoco``), and ``perturbed`` robots with mass, body inertia and friction drawn uniformly
    within +- the given fractions; each passes when it does not diverge, stays within the motors' torque, sits
    at the torque limit at most ``max_saturation`` of the time and tracks within ``max_rms_error`` m (RMS of the
    position error)."""

    max_rms_error: float = 0.05
    max_saturation: float = 0.05
    perturbed: int = 20
    mass: float = 0.2
    inertia: float = 0.3
    friction: float = 0.5
    mujoco: bool = True


@dataclass(frozen=True)
class TuningJob:
    """What a problem file asks: the problem, the constraint, the tuner and its budget, the checks.

    ``constraints`` is ``{"peak_torque": max_torque}`` under ``motors.handling: constrain``, else None;
    ``max_torque`` is the motors' limit (None: unlimited); ``robust_scenarios`` and ``risk`` the robust tuning
    (:class:`RobustSection`: 0 scenarios tune on the nominal robot); ``noisy`` the noisy twin
    (``noise.redraw``: new noise at every evaluation); ``path_sha256`` the hash of the path file (None
    without one); ``source`` the problem file; ``settings`` the validated file as a dict (for the gains file);
    ``auto`` whether the file asked for ``controller: auto`` (then ``problem`` holds the first candidate);
    ``warnings`` what the file's values suggest is wrong though valid (:func:`path_warnings`); ``stray_m`` the
    largest distance between the reference and the given points (None for a built-in task).
    """

    problem: TuningProblem
    constraints: dict | None
    tuner: str
    budget: int
    seed: int
    max_torque: float | None
    verdict: VerdictSettings
    robust_scenarios: int
    risk: str
    noisy: bool
    node: str
    source: Path | None
    path_file: Path | None
    path_sha256: str | None
    settings: dict
    auto: bool = False
    warnings: tuple[str, ...] = ()
    stray_m: float | None = None


def _first_error(exc: ValidationError, where: str) -> str:
    errors = exc.errors()
    # a misspelt key shows as an unknown key and a missing one: name the unknown one, with its suggestion
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = ".".join(str(p) for p in err["loc"])
    if err["type"] == "extra_forbidden":
        parent, key = err["loc"][:-1], str(err["loc"][-1])
        model: type[BaseModel] = ProblemFile
        for part in parent:
            model = model.model_fields[str(part)].annotation  # type: ignore[assignment]
        close = difflib.get_close_matches(key, list(model.model_fields), n=1, cutoff=0.5)
        hint = f"; did you mean {'.'.join([*map(str, parent), close[0]])!r}?" if close else ""
        return f"{where}: unknown key {loc!r}{hint}"
    if err["type"] == "missing":
        return f"{where}: missing key {loc!r}"
    if err["type"] in ("float_type", "int_type") and isinstance(err.get("input"), bool):
        message = f"expected a number, got {str(err['input']).lower()}"
    elif err["type"] == "int_type" and isinstance(err.get("input"), float):
        message = f"expected a whole number, got {err['input']!r}"
    else:
        message = err["msg"].removeprefix("Value error, ")
    return f"{where}: {loc}: {message}" if loc else f"{where}: {message}"


def _task_of(path: PathSection, base: Path, where: str, allow_outside: bool):
    """(task, the path file or None, the given points or None) of the path section."""
    if path.task is not None:
        if path.task not in available_tasks():
            raise ValueError(f"{where}: path.task: {_known_message(path.task, available_tasks(), 'task')}")
        return make_task(path.task), None, None
    if path.csv is not None:
        file = resolve_inside(path.csv, base, key="path.csv", where=where, allow_outside=allow_outside)
        points = read_path_csv(file, quote=file.is_relative_to(Path(base).resolve()))
        source, label = file, file.name
    else:
        points, source, label = np.asarray(path.waypoints, dtype=float), None, f"{where}: path.waypoints"
    if points.ndim == 2 and points.shape[1] == 2 and path.speed is None:
        raise ValueError(f"{where}: path.speed is needed when the path has no t column")
    given = points
    if path.corner_radius is not None:
        if points.ndim != 2 or points.shape[1] != 2:
            raise ValueError(f"{where}: path.corner_radius: rounds the corners of x,y points, not of timed ones")
        radius = path.speed**2 / path.accel if path.corner_radius == "auto" else float(path.corner_radius)
        if not radius > 0:
            raise ValueError(f"{where}: path.corner_radius: must be > 0, got {path.corner_radius!r}")
        points = round_corners(_check_given(points, label), radius)
    task = PathTask(points, speed=path.speed, accel=path.accel, smoothing=path.smoothing, hold=path.hold, where=label)
    if task.duration > MAX_DURATION:
        raise ValueError(
            f"{where}: path: the reference lasts {task.duration:.4g} s, more than the {MAX_DURATION:g} s a problem may "
            "have; are the units metres and m/s?"
        )
    return task, source, given


def _check_given(points: np.ndarray, where: str) -> np.ndarray:
    """The given points as a PathTask would take them (finite, consecutive duplicates dropped)."""
    return PathTask(points, speed=1.0, where=where).points


def path_warnings(
    f: ProblemFile, task: Task, given: np.ndarray | None, where: str, *, stated: bool = False
) -> tuple[tuple[str, ...], float | None]:
    """What a valid file's values suggest is wrong, one line each, and the reference's largest distance from the
    given points (m; None for a built-in task). ``stated``: the file gives ``path.tolerance`` itself, which then
    holds: a reference that strays further is a ValueError, not a warning."""
    out = []
    stray_m = None if given is None or not isinstance(task, PathTask) else stray(task, given)
    if stray_m is not None and stray_m > f.path.tolerance and stated:
        raise ValueError(
            f"{where}: path.tolerance: the reference strays up to {100 * stray_m:.1f} cm from the given points, more "
            f"than the {100 * f.path.tolerance:g} cm stated; give path.corner_radius, add points, or raise it"
        )
    if stray_m is not None and stray_m > f.path.tolerance and f.path.corner_radius is None:
        out.append(
            f"{where}: path: the smoothed reference strays up to {100 * stray_m:.1f} cm from the given points (more "
            f"than path.tolerance, {100 * f.path.tolerance:g} cm): the spline swings at the corners; give "
            "path.corner_radius (m, or auto) to round the corners instead"
        )
    if isinstance(task, PathTask):
        if task.length > 1000.0 or task.duration > 3600.0:
            out.append(
                f"{where}: path: {task.length:,.0f} m long and {task.duration / 3600:.2f} h to drive: are its units "
                "metres and m/s?"
            )
        if task.speed is not None and task.peak_speed < task.speed * (1 - 1e-9):
            out.append(
                f"{where}: path.speed: the path is too short to reach {task.speed:g} m/s at path.accel "
                f"{task.accel:g} m/s^2; it peaks at {task.peak_speed:.3g} m/s"
            )
        if task.speed is None and f.path.speed is not None:
            out.append(f"{where}: path.speed: not used, the path's t column sets its timing")
        if given is not None and given.shape[1] == 3 and given[0, 2] != 0:
            out.append(f"{where}: path: the t column starts at {given[0, 2]:g} s; the reference starts there at t = 0")
    if f.robot.mass > 1000.0:
        out.append(f"{where}: robot.mass: {f.robot.mass:g} kg, over a tonne: is the unit kg?")
    return tuple(out), stray_m


def _known_message(value, names, what) -> str:
    try:
        _known(value, names, what)
    except ValueError as exc:
        return str(exc)
    return ""


def _check_motors(task: Task, robot: RobotParams, f: ProblemFile, where: str) -> None:
    """Refuse a path that no gains can follow within the motors (its own inverse dynamics)."""
    if not isinstance(task, PathTask):
        return
    if f.motors.max_torque is not None:
        peak, at = task.motor_demand(robot, f.robot.wheel_inertia)
        if peak > f.motors.max_torque:
            raise ValueError(
                f"{where}: motors.max_torque: following the path asks {peak:.3g} N m of a wheel at t = {at:.3g} s, "
                f"more than the motors' {f.motors.max_torque:g}; lower path.speed or path.accel"
            )
    if f.motors.max_speed is not None:
        ref = task.reference(np.linspace(0.0, task.duration, 2001))
        wheel = (np.abs(ref[:, 3]) + 0.5 * robot.track_width * np.abs(ref[:, 4])) / robot.wheel_radius
        if wheel.max() > f.motors.max_speed:
            raise ValueError(
                f"{where}: motors.max_speed: the path asks {wheel.max():.3g} rad/s of a wheel, more than the "
                f"motors' {f.motors.max_speed:g}; lower path.speed"
            )


def _robot_of(r: RobotSection) -> RobotParams:
    """The controller's model of the robot (``body_inertia`` is its I: module docstring)."""
    return RobotParams(
        wheel_radius=r.wheel_radius, track_width=r.track, mass=r.mass, inertia=r.body_inertia, friction=r.friction
    )


def _controller_config_of(f: ProblemFile) -> ControllerConfig:
    """The LQR laws design on the robot's own model (two wheel torques, no slip), sampled at the control period,
    on a plant that takes only wheel torques, unless the file asks for eq. 22 (``lqr_model``); on the paper's
    plant, eq. 22 (:func:`~wmr_gym.controllers.lqr_tracking.lqr_config_for_plant`)."""
    if f.lqr_model == "eq22":
        return ControllerConfig(wheel_inertia=f.robot.wheel_inertia)
    config = lqr_config_for_plant(_plant_of(f), f.dt)
    if f.lqr_model == "no_slip" and config.lqr_model != "no_slip":
        raise ValueError(f"lqr_model: no_slip needs a plant driven by wheel torques alone, not {f.plant!r}")
    return replace_config(config, wheel_inertia=f.robot.wheel_inertia)


def _plant_of(f: ProblemFile) -> PlantOptions:
    """The simulated robot: the plant model with the wheel inertia, the motors' saturation, the noise."""
    model_params = {"wheel_inertia": f.robot.wheel_inertia} if plant_spec(f.plant).params_type is not None else None
    return PlantOptions(
        model=f.plant,
        model_params=model_params,
        torque_limit=f.motors.max_torque if f.motors.handling == "saturate" else None,
        pose_noise_sd=f.noise.pose_sd,
        velocity_noise_sd=f.noise.velocity_sd,
        disturbance_torque=f.noise.disturbance_torque,
    )


def _bounds_of(f: ProblemFile, controller: str, where: str) -> np.ndarray | None:
    """The search box: the controller's, with the rows that ``search`` names replaced."""
    if not f.search:
        return None
    if f.controller == AUTO:
        raise ValueError(f"{where}: search: names one controller's parameters; give a controller, not auto")
    spec = controller_spec(controller)
    box = np.array(spec.bounds, dtype=float)
    for name, pair in f.search.items():
        if name not in spec.param_names:
            close = difflib.get_close_matches(name, spec.param_names, n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ValueError(
                f"{where}: search.{name}: not a parameter of {controller}{hint} ({', '.join(spec.param_names)})"
            )
        if len(pair) != 2 or not all(np.isfinite(pair)) or not pair[0] < pair[1]:
            raise ValueError(f"{where}: search.{name}: give [low, high] with low < high, got {pair}")
        box[spec.param_names.index(name)] = pair
    try:
        return spec.check_bounds(box)
    except ValueError as exc:
        raise ValueError(f"{where}: search: {exc}") from None


def _problem_of(f: ProblemFile, task: Task, where: str) -> TuningProblem:
    """The problem of a validated file and its task: the period's count, the motors, the start, the box."""
    steps = task.duration / f.dt
    if steps > MAX_STEPS:
        raise ValueError(
            f"{where}: dt: {task.duration:.4g} s of path at dt = {f.dt:g} s is {steps:,.0f} control periods, more "
            f"than {MAX_STEPS:,}; raise dt or shorten the path"
        )
    robot = _robot_of(f.robot)
    _check_motors(task, robot, f, where)
    offset = None
    if f.path.start is not None:
        offset = tuple(float(a - b) for a, b in zip(f.path.start, task.start_pose, strict=True))
    controller = AUTO_CANDIDATES[0] if f.controller == AUTO else f.controller
    return make_problem(
        task,
        controller=controller,
        robot=robot,
        plant=_plant_of(f),
        controller_config=_controller_config_of(f),
        sim=SimConfig(dt=f.dt, effort_weight=f.cost.effort_weight),
        initial_offset=offset,
        bounds=_bounds_of(f, controller, where),
    )


def _check_combinations(f: ProblemFile, data: dict, where: str) -> None:
    """Refuse keys that are valid alone and contradict each other."""
    if f.noise.redraw and "robust" in data and f.robust.scenarios:
        raise ValueError(f"{where}: noise.redraw: the noisy twin tunes one robot; set robust.scenarios: 0")
    if f.motors.handling == "constrain" and "robust" in data and f.robust.scenarios:
        raise ValueError(f"{where}: robust.scenarios: robust tuning needs motors.handling: saturate")
    if f.controller != AUTO and not controller_spec(f.controller).tunable:
        raise ValueError(f"{where}: controller: {f.controller!r} has fixed parameters; pick a tunable one")


def parse_job(
    data: dict,
    *,
    base: Path | str = ".",
    where: str = "problem",
    source: Path | None = None,
    allow_outside_paths: bool = False,
) -> TuningJob:
    """The :class:`TuningJob` of a problem file's parsed content; paths are relative to ``base`` and must stay
    inside it unless ``allow_outside_paths``."""
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a mapping of keys (robot, motors, path, ...), got {type(data).__name__}")
    try:
        f = ProblemFile.model_validate(data)
    except ValidationError as exc:
        raise ValueError(_first_error(exc, where)) from None
    task, path_file, given = _task_of(f.path, Path(base), where, allow_outside_paths)
    problem = _problem_of(f, task, where)
    stated = isinstance(data.get("path"), dict) and "tolerance" in data["path"]
    warnings, stray_m = path_warnings(f, task, given, where, stated=stated)
    constraints = None
    if f.motors.max_torque is not None and f.motors.handling != "saturate":
        constraints = {"peak_torque": f.motors.max_torque}
    _check_combinations(f, data, where)
    digest = hashlib.sha256(path_file.read_bytes()).hexdigest() if path_file is not None else None
    return TuningJob(
        problem=problem,
        constraints=constraints,
        tuner=f.tuner,
        budget=f.budget,
        seed=f.seed,
        max_torque=f.motors.max_torque,
        verdict=VerdictSettings(**f.verdict.model_dump()),
        robust_scenarios=0 if f.noise.redraw or f.motors.handling != "saturate" else f.robust.scenarios,
        noisy=f.noise.redraw,
        risk=f.robust.risk,
        node=f.node,
        source=source,
        path_file=path_file,
        path_sha256=digest,
        settings=f.model_dump(),
        auto=f.controller == AUTO,
        warnings=warnings,
        stray_m=stray_m,
    )


def load_job(path: str | Path, *, allow_outside_paths: bool = False) -> TuningJob:
    """Read and check a problem file (module docstring).

    The file and the path file it names are read by :mod:`wmr_gym.input_files`: regular files within the size
    limit, UTF-8 (a byte-order mark is accepted), YAML without duplicate keys.

    Parameters
    ----------
    path : str or Path
        The problem file.
    allow_outside_paths : bool
        Let the file name a path file outside its own folder.

    Returns
    -------
    TuningJob
        The problem, the tuner, its budget and seed, the motors' limits and the verdict's settings.

    Raises
    ------
    ValueError
        One line naming the file, the line and the key, for any bad input, before any work.

    Examples
    --------
    >>> job = load_job("examples/robot.yaml")
    >>> job.tuner, job.budget, job.max_torque
    ('cma', 300, 5.0)
    """
    path = Path(path)
    data = load_yaml(read_text(path, "problem file", MAX_PROBLEM_BYTES), str(path))
    return parse_job(
        data,
        base=path.resolve().parent,
        where=str(path),
        source=path.resolve(),
        allow_outside_paths=allow_outside_paths,
    )


def load_problem(path: str | Path) -> TuningProblem:
    """The :class:`~wmr_gym.problem.TuningProblem` a problem file describes (what ``wmrtrack tune`` tunes).

    Parameters
    ----------
    path : str or Path
        The problem file (YAML, ``docs/tune-your-robot.md``).

    Returns
    -------
    TuningProblem

    Raises
    ------
    ValueError
        As :func:`load_job`.

    Examples
    --------
    >>> load_problem("examples/robot.yaml").controller.name
    'lqr_fopid'
    """
    return load_job(path).problem
