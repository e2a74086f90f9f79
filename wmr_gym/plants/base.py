"""What a plant is to the simulator: a registered spec and the per-batch step it builds.

A :class:`PlantSpec` names a plant model, its parameters and how it is stepped; it
is registered like a controller (:func:`wmr_gym.plants.register_plant`). The
simulator asks the spec for a :class:`PlantStep` of one batch (the nominal robot,
the run's :class:`~wmr_gym.config.PlantOptions` and the control period) and calls it
once a control period:

* every plant has a numpy form, ``step(pose, x, u) -> (pose, x)`` over a batch;
* a plant with a compiled form gives ``kernel``, a function compiled with
  :func:`wmr_gym.jit.kernel` and called by the compiled loop once a run and period as
  ``kernel(params[i], u, pose, x, scratch)`` (it advances ``pose`` (3,) and ``x`` (4,)
  in place; ``scratch`` is a work array of 4), with ``params = step.packed(n)``;
* a plant with hidden state (a physics engine's full state) gives
  :meth:`PlantStep.start`, which returns a fresh stepper for one episode.

Every plant takes the controllers' four commands ``u = [F_L, F_R, tau_L, tau_R]``
(saturated and disturbed by the loop) and reports the measured dynamic state
``x = [V, omega, omega_L, omega_R]`` the controllers read; what it does with the
commands is its own (``docs/design.md#plants``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from wmr_gym.config import PlantOptions, RobotParams
from wmr_gym.jit import kernel

__all__ = ["PlantSpec", "PlantStep", "arc_pose", "arc_pose_step", "integral_factors", "plants_of"]


class PlantStep(ABC):
    """One batch's plant over one control period (see the module docstring)."""

    #: The compiled step (``kernel(params_row, u, pose, x, scratch)``), or None for a numpy-only plant.
    kernel: Callable | None = None

    @abstractmethod
    def __call__(self, pose: np.ndarray, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance pose (n, 3) and x (n, 4) by one period under the inputs u (n, 4)."""

    def packed(self, n: int) -> np.ndarray:
        """The compiled step's parameters, one row a run (n, P)."""
        raise NotImplementedError(f"{type(self).__name__} has no compiled form")

    def start(self, pose: np.ndarray, x: np.ndarray) -> PlantStep:
        """The stepper of one episode from pose (n, 3), x (n, 4): ``self`` for a plant without hidden state."""
        return self


Maker = Callable[[RobotParams, "PlantOptions | Sequence[PlantOptions]", float], PlantStep]


@dataclass(frozen=True)
class PlantSpec:
    """A registered plant model.

    name: what ``PlantOptions(model=...)``, ``make_objective(plant=...)`` and
    ``gym.make("WMRTrack-v0", plant=...)`` take; description: one line; state: the
    plant's own state (every plant reports the measured pose and
    ``x = [V, omega, omega_L, omega_R]``; its state may be fewer, or more, numbers);
    inputs: the actuator inputs the plant takes (its motors); params_type: the
    frozen dataclass of the model's own parameters (``PlantOptions.model_params``),
    or None; make: ``make(robot, plant, dt) -> PlantStep`` for one shared
    :class:`PlantOptions` or one per run; compiled: whether its steps have a
    compiled form; extra: the pip extra a numpy-only plant needs, if any.
    """

    name: str
    description: str
    state: tuple[str, ...]
    inputs: tuple[str, ...]
    make: Maker
    params_type: type | None = None
    compiled: bool = True
    extra: str | None = None


def plants_of(plant: PlantOptions | Sequence[PlantOptions]) -> list[PlantOptions]:
    """The per-run options as a list (one shared option: a list of one)."""
    return [plant] if isinstance(plant, PlantOptions) else list(plant)


def integral_factors(a: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact ZOH factors of xdot = a x + c over [0, h], element-wise in a.

    Returns (e^{a h}, phi, psi) with x(h) = x0 e^{a h} + c phi and the integral
    int_0^h x = x0 phi + c psi: phi = (e^{a h} - 1) / a (h at a = 0) and
    psi = (e^{a h} - 1 - a h) / a^2 (h^2 / 2 at a = 0, a series where a h is small,
    which the closed form would lose to cancellation).
    """
    a = np.asarray(a, dtype=float)
    ah = a * h
    safe = np.where(a == 0.0, 1.0, a)
    phi = np.where(a == 0.0, h, np.expm1(ah) / safe)
    series = h * h * (0.5 + ah / 6.0 + ah * ah / 24.0 + ah**3 / 120.0 + ah**4 / 720.0)
    psi = np.where(np.abs(ah) < 1e-3, series, (np.expm1(ah) - ah) / (safe * safe))
    return np.exp(ah), phi, psi


def arc_pose(pose: np.ndarray, dist: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
    """The poses (n, 3) after travelling ``dist`` (n,) with heading change ``dtheta`` (n,): :func:`arc_pose_step`
    for a batch, in numpy."""
    half = 0.5 * dtheta
    mid = pose[:, 2] + half
    # chord of the arc: dist * sin(half) / half (= dist for a straight step)
    chord = dist * np.divide(np.sin(half), half, out=np.ones_like(half), where=half != 0.0)
    new_pose = np.empty_like(pose)
    new_pose[:, 0] = pose[:, 0] + chord * np.cos(mid)
    new_pose[:, 1] = pose[:, 1] + chord * np.sin(mid)
    new_pose[:, 2] = pose[:, 2] + dtheta
    return new_pose


@kernel(inline="always")
def arc_pose_step(pose, dist, dtheta):
    """Advance pose (3,) in place by a travelled distance and a heading change over one period.

    The position moves along the chord of the arc of the mean speed and turn rate:
    ``dist sinc(dtheta / 2) (cos, sin)(theta + dtheta / 2)``, exact for constant body
    speeds and O(h^3) a step otherwise (``docs/design.md#the-robot``).
    """
    half = 0.5 * dtheta
    mid = pose[2] + half
    chord = dist * (math.sin(half) / half) if half != 0.0 else dist
    pose[0] = pose[0] + chord * math.cos(mid)
    pose[1] = pose[1] + chord * math.sin(mid)
    pose[2] = pose[2] + dtheta
