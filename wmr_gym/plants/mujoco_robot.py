"""A MuJoCo plant: the MJCF robot of ``assets/diff_drive.xml``, stepped by MuJoCo (the ``mujoco`` extra).

Each control period (``SimConfig.dt``, 20 ms) the loop's four commands are mapped to the two wheel
motors by the physical plant's rule (the wheel torques drive the motors, the body forces are dropped:
:mod:`wmr_gym.plants.physical`), held over :attr:`MujocoParams.substeps` MuJoCo steps, and the pose and
the measured state ``x = [V, omega, omega_L, omega_R]`` are read back:

* the pose: the chassis' position and its yaw, unwrapped so that theta is continuous, as in the other plants;
* V: the chassis' velocity along its heading; omega: its yaw rate; omega_L, omega_R: the hinge speeds.

A batch is stepped by :func:`mujoco.rollout.rollout` over all runs at once, one call a control period,
on its persistent thread pool (``nthread`` threads, by default the machine's cores, each with its own
``MjData``). A run's plant options (mass, inertia and friction factors) give it its own ``MjModel``;
the rollout takes one model a run. Numpy backend only: the loop calls back into Python each period.

With a high floor friction and torques the tyres can carry, the motion agrees with the compiled
physical plant (``tests/test_plants.py`` holds the two to a stated tolerance under the same torques):
that is the oracle of both.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from string import Template

import numpy as np

from wmr_gym.config import PlantOptions, RobotParams
from wmr_gym.plants.base import PlantStep, plants_of

__all__ = ["MujocoParams", "MujocoStep", "mjcf", "make_mujoco_step", "require_mujoco", "GRAVITY"]

MJCF_TEMPLATE = Path(__file__).with_name("assets") / "diff_drive.xml"
GRAVITY = 9.81


def require_mujoco():
    """The ``mujoco`` module, or an ImportError that names the extra to install."""
    try:
        import mujoco
        from mujoco import rollout  # noqa: F401 - the batched stepping this plant uses
    except ImportError as exc:  # pragma: no cover - exercised where mujoco is missing
        raise ImportError(
            "the 'mujoco' plant needs the mujoco package: pip install 'wmrtrack[mujoco]' (or pip install mujoco)"
        ) from exc
    return mujoco


@dataclass(frozen=True)
class MujocoParams:
    """The MuJoCo plant's own parameters (our choices; the paper has no such robot).

    floor_friction : float
        Sliding friction coefficient of the tyres on the floor (1.0: rubber on concrete;
        the transfer table's "low friction" takes 0.1).
    wheel_inertia, wheel_mass : float
        Each wheel's spin inertia (kg m^2) and mass (kg): the physical plant's 0.2 kg solid disc.
        The wheels' mass is part of the robot's m and their yaw inertia part of its I.
    timestep : float
        MuJoCo's step, s; ``substeps`` of them make one control period (checked against ``SimConfig.dt``).
    substeps : int
        MuJoCo steps per control period (20: 1 ms steps in the 20 ms period).
    solref_timeconst : float
        Contact stiffness as MuJoCo's solref time constant, s (at least two steps).
    caster_radius, caster_x : float
        The two frictionless casters' radius and distance ahead of and behind the axle, m.
    nthread : int or None
        Threads of the batched rollout; None: the machine's cores.
    """

    floor_friction: float = 1.0
    wheel_inertia: float = 2.5e-4
    wheel_mass: float = 0.2
    timestep: float = 0.001
    substeps: int = 20
    solref_timeconst: float = 0.004
    caster_radius: float = 0.02
    caster_x: float = 0.12
    nthread: int | None = None

    def __post_init__(self) -> None:
        for name in ("floor_friction", "wheel_inertia", "wheel_mass", "timestep", "caster_radius", "caster_x"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"MujocoParams.{name} must be finite and > 0, got {value!r}")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ValueError(f"MujocoParams.substeps must be an integer >= 1, got {self.substeps!r}")
        if not self.solref_timeconst >= 2 * self.timestep:
            raise ValueError(
                f"MujocoParams.solref_timeconst ({self.solref_timeconst}) must be at least two steps "
                f"({2 * self.timestep}): MuJoCo's contacts are unstable below"
            )
        if self.nthread is not None and not (isinstance(self.nthread, int) and self.nthread >= 1):
            raise ValueError(f"MujocoParams.nthread must be None or an integer >= 1, got {self.nthread!r}")


def mjcf(robot: RobotParams, plant: PlantOptions, params: MujocoParams) -> str:
    """The MJCF text of one run's robot: the template filled from the robot, its factors and ``params``."""
    body = plant.plant_params(robot)  # m, I and f with the run's factors
    b = 0.5 * body.track_width
    iperp = 0.5 * params.wheel_inertia  # a thin disc: half its spin inertia about a diameter
    chassis_mass = body.mass - 2 * params.wheel_mass
    chassis_izz = body.inertia - 2 * (iperp + params.wheel_mass * b * b)
    if chassis_mass <= 0 or chassis_izz <= 0:
        raise ValueError("MujocoParams: the wheels weigh more than the robot (or carry all its yaw inertia)")
    values = {
        "timestep": params.timestep,
        "impratio": 10,
        "solref": params.solref_timeconst,
        "mu": params.floor_friction,
        "wheel_radius": body.wheel_radius,
        "chassis_mass": chassis_mass,
        "chassis_ixx": 0.6 * chassis_izz,
        "chassis_iyy": 0.6 * chassis_izz,
        "chassis_izz": chassis_izz,
        "caster_radius": params.caster_radius,
        "caster_x": params.caster_x,
        "caster_z": params.caster_radius - body.wheel_radius,
        "half_track": b,
        "damping": body.friction,
        "wheel_mass": params.wheel_mass,
        "wheel_inertia": params.wheel_inertia,
        "wheel_iperp": iperp,
    }
    return Template(MJCF_TEMPLATE.read_text(encoding="utf-8")).substitute(
        {k: repr(float(v)) for k, v in values.items()}
    )


@lru_cache(maxsize=64)
def _model(robot: RobotParams, plant: PlantOptions, params: MujocoParams):
    mujoco = require_mujoco()
    return mujoco.MjModel.from_xml_string(mjcf(robot, plant, params))


def _yaw(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat.T
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class MujocoStep(PlantStep):
    """The MuJoCo plant of one batch: one model a run; :meth:`start` gives the stepper of an episode."""

    kernel = None

    def __init__(self, robot: RobotParams, plants: Sequence[PlantOptions], params: MujocoParams, dt: float) -> None:
        self.mujoco = require_mujoco()
        if abs(params.substeps * params.timestep - dt) > 1e-9 * dt:
            raise ValueError(
                f"MujocoParams: {params.substeps} substeps of {params.timestep} s do not make the control period "
                f"{dt} s; set substeps * timestep = SimConfig.dt"
            )
        self.params = params
        self.models = [_model(robot, p, params) for p in plants]
        self.radius = robot.wheel_radius

    def __call__(self, pose, x, u):
        raise RuntimeError("the MuJoCo plant has hidden state: step the stepper that start(pose, x) returns")

    def start(self, pose: np.ndarray, x: np.ndarray) -> _Episode:
        return _Episode(self, pose, x)


class _Episode(PlantStep):
    """One episode of a :class:`MujocoStep` batch: the full MuJoCo state of every run between periods."""

    def __init__(self, owner: MujocoStep, pose: np.ndarray, x: np.ndarray) -> None:
        mj = owner.mujoco
        from mujoco import rollout

        self._rollout = rollout.rollout
        n = pose.shape[0]
        models = owner.models if len(owner.models) == n else owner.models * n
        self.models = models
        nthread = owner.params.nthread or os.cpu_count() or 1
        self.datas = [mj.MjData(models[0]) for _ in range(max(1, min(nthread, n)))]
        spec = mj.mjtState.mjSTATE_FULLPHYSICS
        self.substeps = owner.params.substeps
        nq, nv = models[0].nq, models[0].nv
        self._qpos = slice(1, 1 + nq)  # FULLPHYSICS: [time, qpos, qvel, act, ...]
        self._qvel = slice(1 + nq, 1 + nq + nv)
        self.state = np.zeros((n, mj.mj_stateSize(models[0], spec)))
        data = self.datas[0]
        for i in range(n):
            mj.mj_resetData(models[i], data)
            data.qpos[0:3] = (pose[i, 0], pose[i, 1], owner.radius)
            data.qpos[3:7] = (np.cos(pose[i, 2] / 2), 0.0, 0.0, np.sin(pose[i, 2] / 2))
            data.qvel[0:2] = x[i, 0] * np.cos(pose[i, 2]), x[i, 0] * np.sin(pose[i, 2])
            data.qvel[5] = x[i, 1]
            data.qvel[6:8] = x[i, 2:4]
            mj.mj_getState(models[i], data, self.state[i], spec)
        self.theta = pose[:, 2].astype(float).copy()
        self._buffer = np.zeros((n, self.substeps, self.state.shape[1]))
        self.warnings = 0  # MuJoCo's warnings during the episode (its instabilities), counted, not printed
        self.period = self.substeps * models[0].opt.timestep
        self.blown = np.zeros(n, dtype=bool)

    def __call__(self, pose: np.ndarray, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        motors = np.ascontiguousarray(u[:, None, 2:4])  # the wheel torques drive the motors (physical.py's rule)
        due = self.state[:, 0] + self.period
        with _warnings_counted() as count:
            self._rollout(
                self.models,
                self.datas,
                self.state,
                motors,
                nstep=self.substeps,
                state=self._buffer,
                persistent_pool=True,
            )
        self.state = self._buffer[:, -1, :].copy()
        # MuJoCo resets a run whose accelerations blew up (and warns once): its clock then restarts
        self.blown |= self.state[:, 0] < due - 0.5 * self.period
        self.warnings += count[0]
        return self.observe()

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """(pose (n, 3), x (n, 4)) of the current MuJoCo state, theta unwrapped."""
        qpos, qvel = self.state[:, self._qpos], self.state[:, self._qvel]
        yaw = _yaw(qpos[:, 3:7])
        self.theta = self.theta + (np.mod(yaw - self.theta + np.pi, 2 * np.pi) - np.pi)
        c, s = np.cos(self.theta), np.sin(self.theta)
        w, xq, yq, zq = qpos[:, 3:7].T
        # the chassis' angular velocity is in its own frame; the world z row of its rotation matrix gives the yaw rate
        r20, r21, r22 = 2 * (xq * zq - w * yq), 2 * (yq * zq + w * xq), 1 - 2 * (xq * xq + yq * yq)
        yaw_rate = r20 * qvel[:, 3] + r21 * qvel[:, 4] + r22 * qvel[:, 5]
        speed = qvel[:, 0] * c + qvel[:, 1] * s
        pose = np.stack([qpos[:, 0], qpos[:, 1], self.theta], axis=1)
        x = np.stack([speed, yaw_rate, qvel[:, 6], qvel[:, 7]], axis=1)
        if self.blown.any():  # a blown-up run reads NaN from then on: the loop scores it as diverged
            pose[self.blown] = np.nan
            x[self.blown] = np.nan
        return pose, x


@contextlib.contextmanager
def _warnings_counted():
    """MuJoCo's warnings counted, not printed, while the block runs (the previous handler restored after)."""
    mujoco = require_mujoco()
    count = [0]

    def handler(message: str) -> None:
        count[0] += 1

    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(handler)
    try:
        yield count
    finally:
        mujoco.set_mju_user_warning(previous)


def make_mujoco_step(robot: RobotParams, plant: PlantOptions | Sequence[PlantOptions], dt: float) -> MujocoStep:
    """The MuJoCo plant of a batch (one shared plant option or one a run)."""
    plants = plants_of(plant)
    params = plants[0].model_params or MujocoParams()
    return MujocoStep(robot, plants, params, dt)
