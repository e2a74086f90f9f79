"""One tuning problem: task + robot + plant + controller config + cost, for gain vectors.

:class:`TuningProblem` is what the env, the vector env and the plain objective
share, so that all three run the same simulator with the same options. It maps
(n, 11) physical gain vectors to a :class:`SimResult`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wmr_gym.config import ControllerConfig, PlantOptions, RobotParams, SimConfig, check_config_kwargs
from wmr_gym.controllers.base import Controller
from wmr_gym.controllers.hybrid import HybridController
from wmr_gym.gains import DEFAULT_GAIN_BOUNDS, check_bounds, check_gains
from wmr_gym.simulator import SimResult, simulate
from wmr_gym.trajectories import Task, make_task

__all__ = ["TuningProblem", "make_problem"]


def _as_config(cls, value, name):
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, dict):
        check_config_kwargs(cls, value)
        return cls(**value)
    raise ValueError(f"{name} must be a {cls.__name__} or a dict of its fields, got {type(value).__name__}")


@dataclass(frozen=True)
class TuningProblem:
    """The closed loop of the hybrid controller on one task, as a function of the gains."""

    task: Task
    robot: RobotParams = field(default_factory=RobotParams)
    plant: PlantOptions = field(default_factory=PlantOptions)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    bounds: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_GAIN_BOUNDS))
    initial_offset: tuple[float, float, float] | None = None

    def evaluate(self, gains: np.ndarray, *, seeds=None, record: bool = False) -> SimResult:
        """Simulate (n, 11) physical gain vectors; ``seeds`` (n,) for a noisy plant."""
        g = check_gains(gains)
        return self.run(HybridController.from_gains(g, self.robot, self.controller), seeds=seeds, record=record)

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
        offset = np.zeros(3) if self.initial_offset is None else np.asarray(self.initial_offset, dtype=float)
        if initial_offset is not None:
            offset = offset + np.asarray(initial_offset, dtype=float)
        return simulate(
            controller,
            self.task if task is None else task,
            robot=self.robot,
            plant=self.plant if plant is None else plant,
            sim=self.sim,
            seeds=seeds,
            initial_offset=offset if np.any(offset) else None,
            record=record,
        )


def make_problem(
    task: str | Task = "s_shape",
    *,
    robot=None,
    plant=None,
    controller=None,
    sim=None,
    bounds=None,
    initial_offset=None,
    task_kwargs: dict | None = None,
) -> TuningProblem:
    """Build a :class:`TuningProblem` from names and dicts (or config objects).

    ``robot``, ``plant``, ``controller`` and ``sim`` each take the dataclass
    (:class:`RobotParams`, :class:`PlantOptions`, :class:`ControllerConfig`,
    :class:`SimConfig`) or a dict of its fields; a bad field raises ValueError
    listing the valid ones.
    """
    t = make_task(task, **(task_kwargs or {}))
    off = None
    if initial_offset is not None:
        arr = np.asarray(initial_offset, dtype=float)
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"initial_offset must be 3 finite numbers [dX, dY, dtheta], got {initial_offset!r}")
        off = tuple(float(v) for v in arr)
    return TuningProblem(
        task=t,
        robot=_as_config(RobotParams, robot, "robot"),
        plant=_as_config(PlantOptions, plant, "plant"),
        controller=_as_config(ControllerConfig, controller, "controller"),
        sim=_as_config(SimConfig, sim, "sim"),
        bounds=check_bounds(DEFAULT_GAIN_BOUNDS if bounds is None else bounds),
        initial_offset=off,
    )
