"""WMRTrack: a wheeled-mobile-robot tracking simulator and Gymnasium env for gain tuning.

Reproduces the closed loop of Hussein, "Design a new hybrid controller based on an
improvement version of grey wolf optimization for trajectory tracking of wheeled
mobile robot", FME Transactions 51 (2023) 140-148, doi 10.5937/fme2302140H.
"""

from gymnasium.envs.registration import register

from wmr_gym.config import ControllerConfig, PlantOptions, RobotParams, SimConfig
from wmr_gym.controllers import (
    CascadeController,
    Controller,
    ControllerSpec,
    DynamicLaw,
    HybridController,
    KinematicLaw,
    LawKernel,
    LQRDynamics,
    Param,
    available_controllers,
    controller_spec,
    register_controller,
)
from wmr_gym.controllers.catalog import mppi_spec
from wmr_gym.controllers.mppi import MPPISettings
from wmr_gym.gains import DEFAULT_GAIN_BOUNDS, GAIN_NAMES, PAPER_GAINS, PAPER_HYBRID_PARAMS
from wmr_gym.jit import kernel
from wmr_gym.objective import NoisyObjective, Objective, RobustObjective, make_objective, make_robust_objective
from wmr_gym.plants import PlantSpec, PlantStep, available_plants, plant_spec, register_plant
from wmr_gym.problem import PROBLEM_OPTIONS, PROBLEM_VERSION, ProblemOptions, TuningProblem, make_problem
from wmr_gym.runtime import Tracker, load_tracker
from wmr_gym.simulator import SimResult, Traces, plant_step, simulate
from wmr_gym.tasks.paths import PathTask, path_split, random_path
from wmr_gym.tasks.scenarios import ScenarioDistribution, make_scenarios
from wmr_gym.tasks.trajectories import Task, available_tasks, make_task, register_task

__version__ = "0.1.0"

#: Root names imported on first use: name -> module (pydantic's validation of problem files alone takes a fifth
#: of a second to import; the NMPC's settings, the verdict and the scoring of a run are not needed to simulate).
_LAZY = {
    "TuningJob": "wmr_gym.problem_file",
    "load_job": "wmr_gym.problem_file",
    "load_problem": "wmr_gym.problem_file",
    "NMPCSettings": "wmr_gym.controllers.nmpc",
    "judge": "wmr_gym.runtime.verdict",
    "score_run": "wmr_gym.runtime.score",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'wmr_gym' has no attribute {name!r}")


__all__ = [
    "PROBLEM_VERSION",
    "PROBLEM_OPTIONS",
    "ProblemOptions",
    "Tracker",
    "load_tracker",
    "plant_step",
    "RobotParams",
    "PlantOptions",
    "ControllerConfig",
    "SimConfig",
    "Controller",
    "HybridController",
    "KinematicLaw",
    "DynamicLaw",
    "CascadeController",
    "LawKernel",
    "LQRDynamics",
    "kernel",
    "ControllerSpec",
    "Param",
    "available_controllers",
    "controller_spec",
    "register_controller",
    "MPPISettings",
    "NMPCSettings",
    "judge",
    "score_run",
    "mppi_spec",
    "GAIN_NAMES",
    "DEFAULT_GAIN_BOUNDS",
    "PAPER_HYBRID_PARAMS",
    "PAPER_GAINS",
    "Objective",
    "make_objective",
    "RobustObjective",
    "NoisyObjective",
    "make_robust_objective",
    "PathTask",
    "random_path",
    "path_split",
    "ScenarioDistribution",
    "make_scenarios",
    "PlantSpec",
    "PlantStep",
    "available_plants",
    "plant_spec",
    "register_plant",
    "TuningProblem",
    "make_problem",
    "TuningJob",
    "load_job",
    "load_problem",
    "SimResult",
    "Traces",
    "simulate",
    "Task",
    "available_tasks",
    "make_task",
    "register_task",
]

register(
    id="WMRTrack-v0",
    entry_point="wmr_gym.envs.wmr_track:WMRTrackEnv",
    vector_entry_point="wmr_gym.envs.vector:WMRTrackVectorEnv",
    max_episode_steps=None,
)
