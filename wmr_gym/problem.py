"""One tuning problem: task + controller + robot + plant + config + cost, for parameter vectors.

:class:`TuningProblem` is what the env, the vector env and the plain objective
share, so that all three run the same simulator with the same options. It holds
a registered :class:`~wmr_gym.controllers.registry.ControllerSpec` (the paper's
11-gain hybrid by default) and maps (n, k) physical parameter vectors of that
controller to a :class:`SimResult`.
"""

from __future__ import annotations

import difflib
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, TypedDict

import numpy as np

from wmr_gym.config import ControllerConfig, PlantOptions, RobotParams, SimConfig, check_config_kwargs
from wmr_gym.controllers import DEFAULT_CONTROLLER, ControllerSpec, controller_spec
from wmr_gym.controllers.base import Controller
from wmr_gym.jit import BACKENDS
from wmr_gym.search_space import SearchSpace
from wmr_gym.simulator import SimResult, simulate
from wmr_gym.tasks.trajectories import Task, make_task

__all__ = ["PROBLEM_OPTIONS", "PROBLEM_VERSION", "ProblemOptions", "SimClock", "TuningProblem", "check_problem_options",
           "make_problem"]  # fmt: skip


class ProblemOptions(TypedDict, total=False):
    """The options of a tuning problem, written once: :func:`make_problem`'s keywords, which
    :func:`wmr_gym.make_objective`, :func:`wmr_gym.make_robust_objective` and ``gym.make("WMRTrack-v0")`` take
    too (their ``**options``).

    * ``controller``: a registered controller's name (``wmr_gym.available_controllers()``, default
      ``"lqr_fopid"``) or a :class:`~wmr_gym.controllers.registry.ControllerSpec`;
    * ``robot``, ``controller_config``, ``sim``: :class:`RobotParams`, :class:`ControllerConfig`,
      :class:`SimConfig`, or a dict of their fields;
    * ``plant``: :class:`PlantOptions`, a dict of its fields, or a plant model's name;
    * ``bounds``: the search box (k, 2) (default: the spec's);
    * ``initial_offset``: the robot's start pose relative to the reference's (3,);
    * ``task_kwargs``: the task constructor's keywords;
    * ``backend``: ``"compiled"`` or ``"numpy"``;
    * ``log_scale``: the parameters searched on a log scale (default: the spec's).
    """

    controller: str | ControllerSpec
    robot: RobotParams | dict
    plant: PlantOptions | dict | str
    controller_config: ControllerConfig | dict
    sim: SimConfig | dict
    bounds: Any
    initial_offset: Any
    task_kwargs: dict
    backend: str
    log_scale: tuple[str, ...]


#: The names of :class:`ProblemOptions`, in order.
PROBLEM_OPTIONS: tuple[str, ...] = tuple(ProblemOptions.__annotations__)


def check_problem_options(options: Mapping[str, Any], where: str = "options") -> None:
    """TypeError (as for any unexpected keyword) for a name that is not one of :data:`PROBLEM_OPTIONS`, naming the
    closest one and the valid ones."""
    for name in options:
        if name not in PROBLEM_OPTIONS:
            close = difflib.get_close_matches(name, PROBLEM_OPTIONS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise TypeError(f"{where}: unknown problem option {name!r}{hint}; valid: {', '.join(PROBLEM_OPTIONS)}")


#: The version of what an episode computes (model, laws, cost). A change that moves any cost bumps it, so a
#: results store never mixes rows of two versions under one cell key (``tuners.harness.rows.cell_key``).
#: 1: the paper's model, laws and cost as the study ran them; 2: the runaway rule
#: (:meth:`wmr_gym.config.SimConfig.runaway_bounds`), a run past ten times the reference's speed or turn rate
#: diverges. A problem that turns the rule off (``SimConfig(runaway=False)``, the study's) computes version 1.
PROBLEM_VERSION = 2


def _as_config(cls, value, name):
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if cls is PlantOptions and isinstance(value, str):  # a plant model's name (wmr_gym.available_plants())
        return PlantOptions(model=value)
    if isinstance(value, dict):
        check_config_kwargs(cls, value)
        return cls(**value)
    extra = " or a plant model's name" if cls is PlantOptions else ""
    raise ValueError(f"{name} must be a {cls.__name__}{extra} or a dict of its fields, got {type(value).__name__}")


def _default_spec() -> ControllerSpec:
    return controller_spec(DEFAULT_CONTROLLER)


@dataclass
class SimClock:
    """Seconds a :class:`TuningProblem` spent building controllers and simulating, and the episodes.

    An instrument, not configuration: the study gives each cell one, so that the
    tuner's own compute is the cell's wall time less these seconds.
    """

    seconds: float = 0.0
    episodes: int = 0


@dataclass(frozen=True)
class TuningProblem:
    """The closed loop of one controller on one task, as a function of its parameters.

    ``controller`` is the spec being tuned; ``controller_config`` its fixed
    settings; ``bounds`` (k, 2) the search box; ``log_scale`` the parameters
    searched on a log scale (None: the spec's; :mod:`wmr_gym.search_space`);
    ``backend`` the simulator
    (``"compiled"``, ``"numpy"`` or None for the default, see :mod:`wmr_gym.jit`).
    """

    task: Task
    controller: ControllerSpec = field(default_factory=_default_spec)
    robot: RobotParams = field(default_factory=RobotParams)
    plant: PlantOptions = field(default_factory=PlantOptions)
    controller_config: ControllerConfig = field(default_factory=ControllerConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    bounds: np.ndarray | None = None
    initial_offset: tuple[float, float, float] | None = None
    backend: str | None = None
    log_scale: tuple | None = None
    clock: SimClock | None = field(default=None, compare=False, repr=False)  # if given, every run is timed

    def __post_init__(self) -> None:
        b = self.controller.bounds if self.bounds is None else self.bounds
        object.__setattr__(self, "bounds", self.controller.check_bounds(b))
        if self.log_scale is not None:
            object.__setattr__(self, "log_scale", tuple(self.log_scale))
        object.__setattr__(self, "_space", self.controller.search_space(self.bounds, self.log_scale))
        if self.backend is not None and self.backend not in BACKENDS:
            raise ValueError(f"unknown backend {self.backend!r}; valid: {list(BACKENDS)} or None")

    @property
    def dim(self) -> int:
        return self.controller.dim

    @property
    def space(self) -> SearchSpace:
        """The box tuners search, with each parameter's scale."""
        return self._space  # type: ignore[attr-defined]

    def build(self, params: np.ndarray) -> Controller:
        """The batched controller of (n, k) parameters (checked against the domain)."""
        t0 = time.perf_counter()
        ctrl = self.controller.controller(params, self.robot, self.controller_config, self.plant)
        if self.clock is not None:  # the controllers' design (the LQR solve) is the simulator's time too
            self.clock.seconds += time.perf_counter() - t0
        return ctrl

    def evaluate(self, params: np.ndarray, *, seeds=None, record: bool = False) -> SimResult:
        """Simulate (n, k) physical parameter vectors; ``seeds`` (n,) for a noisy plant."""
        return self.run(self.build(params), seeds=seeds, record=record)

    def start_offset(self, initial_offset=None) -> np.ndarray | None:
        """The offset added to the task's start pose: the problem's plus ``initial_offset`` ((3,) or (n, 3));
        None when it is zero."""
        if self.initial_offset is None and initial_offset is None:
            return None
        offset = np.zeros(3) if self.initial_offset is None else np.asarray(self.initial_offset, dtype=float)
        if initial_offset is not None:
            offset = offset + np.asarray(initial_offset, dtype=float)
        return offset if np.any(offset) else None

    def run(
        self,
        controller: Controller,
        *,
        seeds=None,
        record: bool = False,
        task=None,
        plant=None,
        initial_offset=None,
    ) -> SimResult:
        """Simulate any batched :class:`Controller` on this problem's task, plant and config.

        ``task``, ``plant`` (one or one per run) and ``initial_offset`` ((3,) or
        (n, 3), added to the problem's own offset) override the problem's for
        scenarios and contexts.
        """
        offset = self.start_offset(initial_offset)
        t0 = time.perf_counter()
        result = simulate(
            controller,
            self.task if task is None else task,
            robot=self.robot,
            plant=self.plant if plant is None else plant,
            sim=self.sim,
            seeds=seeds,
            initial_offset=offset,
            record=record,
            backend=self.backend,
        )
        if self.clock is not None:
            self.clock.seconds += time.perf_counter() - t0
            self.clock.episodes += len(result)
        return result


def _as_spec(controller) -> ControllerSpec:
    if controller is None:
        return _default_spec()
    if isinstance(controller, (ControllerConfig, dict)):
        raise ValueError(
            "controller= names a registered controller (wmr_gym.available_controllers()) or is a ControllerSpec; "
            "pass the fixed settings (lookahead, feedforward, derivative_filter) as controller_config="
        )
    return controller_spec(controller)


def make_problem(task: str | Task = "s_shape", *, controller=None, robot=None, plant=None, controller_config=None,
                 sim=None, bounds=None, initial_offset=None, task_kwargs: dict | None = None,
                 backend: str | None = None, log_scale=None) -> TuningProblem:  # fmt: skip
    """Build a :class:`TuningProblem` from names and dicts (or config objects).

    Parameters
    ----------
    task : str or Task
        A registered task's name or a :class:`~wmr_gym.tasks.trajectories.Task`.
    controller : str or ControllerSpec, optional
        A registered name (``wmr_gym.available_controllers()``, default ``"lqr_fopid"``) or a spec; a dict of
        fields stands for any config dataclass below, and a bad field is a ValueError listing the valid ones.
    robot, plant, controller_config, sim : dataclass or dict, optional
        :class:`RobotParams`, :class:`PlantOptions` (or a plant's name), :class:`ControllerConfig`, :class:`SimConfig`.
    bounds, initial_offset, task_kwargs, backend, log_scale : optional
        The box (k, 2), the start's offset (3,), the task's keywords, ``"compiled"``/``"numpy"``, log-scale names.

    Returns
    -------
    TuningProblem

    Raises
    ------
    ValueError
        For an unknown name or a bad field (the message lists the valid ones).

    Examples
    --------
    >>> make_problem("circle", plant="physical").controller.dim
    11
    """
    spec = _as_spec(controller)
    t = make_task(task, **(task_kwargs or {}))
    off = None
    if initial_offset is not None:
        arr = np.asarray(initial_offset, dtype=float)
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"initial_offset must be 3 finite numbers [dX, dY, dtheta], got {initial_offset!r}")
        off = tuple(float(v) for v in arr)
    return TuningProblem(
        task=t,
        controller=spec,
        robot=_as_config(RobotParams, robot, "robot"),
        plant=_as_config(PlantOptions, plant, "plant"),
        controller_config=_as_config(ControllerConfig, controller_config, "controller_config"),
        sim=_as_config(SimConfig, sim, "sim"),
        bounds=bounds,
        initial_offset=off,
        backend=backend,
        log_scale=log_scale,
    )
