"""The controller interface the simulator calls, and the cascade of two loops.

A :class:`Controller` is batched: it holds the parameters of n runs and maps the
measured pose (n, 3) and dynamic state (n, 4) at each control sample to the input
u = [F_L, F_R, tau_L, tau_R] (n, 4). Every controller of the project (the paper's
hybrid controller and the baselines) runs on the same plant and tasks through it.

Most tracking controllers of a WMR are a :class:`CascadeController`: a
:class:`KinematicLaw` turns the robot-frame errors into commanded body speeds
(V_c, omega_c), and a :class:`DynamicLaw` turns those into wheel forces and torques.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from wmr_gym.tracking_errors import robot_frame_errors, world_errors

__all__ = ["Controller", "KinematicLaw", "DynamicLaw", "CascadeController", "LawKernel"]


@dataclass(frozen=True)
class LawKernel:
    """The compiled form of a batched law: a step function and packed per-run rows.

    ``step`` is a function compiled with :func:`wmr_gym.jit.kernel`, called once a
    run and control sample as ``step(params[i], state[i], inp, aux, out)``:

    * a kinematic law: ``inp`` the robot-frame errors [e1, e2, e3], ``aux`` the
      reference sample [X_d, Y_d, theta_d, v_d, omega_d], ``out`` (V_c, omega_c);
    * a dynamic law: ``inp`` the command (V_c, omega_c), ``aux`` the measured
      state x (4,), ``out`` the input u (4,).

    ``params`` (n, P) holds what the law reads (gains, LQR gains, quadrature
    weights), ``state`` (n, S) its memory at the first sample; the kernel updates
    a copy of ``state`` in place. Both are float64; P and S may be 0.

    ``tail_memory`` (h, horizon), for a kinematic law with a fractional memory of period h built for
    ``horizon``: the loop then appends that memory's tail row of each sample
    (:func:`wmr_gym.fractional.tail_table`) to ``aux`` after the reference sample, and the law reads its
    Caputo factors there instead of computing them for every run (the results are the same, bit for bit).
    """

    step: Callable
    params: np.ndarray
    state: np.ndarray
    tail_memory: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("params", "state"):
            arr = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if arr.ndim != 2:
                raise ValueError(f"LawKernel.{name} must be 2-D (n, k), got shape {arr.shape}")
            object.__setattr__(self, name, arr)
        if self.params.shape[0] != self.state.shape[0]:
            raise ValueError(f"LawKernel params and state rows differ: {self.params.shape} vs {self.state.shape}")


class Controller(ABC):
    """A batched sampled-data controller.

    Attributes
    ----------
    n_runs : int
        Batch size n.
    command : ndarray (n, 2) or None
        The body speeds (V_c, omega_c) commanded at the last sample, for traces.
    """

    n_runs: int
    command: np.ndarray | None = None

    @abstractmethod
    def reset(self, *, dt: float, horizon: float, pose: np.ndarray, x: np.ndarray) -> None:
        """Prepare for an episode of ``horizon`` s sampled every ``dt`` s."""

    @abstractmethod
    def step(self, ref: np.ndarray, pose: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Input u (n, 4) from the reference sample ref (5,) and the measurements."""

    def kernels(self, *, dt: float, horizon: float, x: np.ndarray) -> tuple[LawKernel, LawKernel] | None:
        """The compiled (kinematic, dynamic) pair that runs this controller, or None (numpy only)."""
        return None


class KinematicLaw(ABC):
    """Robot-frame errors [e1, e2, e3] (n, 3) and reference -> (V_c, omega_c) (n, 2)."""

    @abstractmethod
    def reset(self, *, dt: float, horizon: float, n_runs: int) -> None: ...

    @abstractmethod
    def __call__(self, err: np.ndarray, ref: np.ndarray) -> np.ndarray: ...

    def kernel(self, *, dt: float, horizon: float, n_runs: int) -> LawKernel | None:
        """The compiled form of this law (see :class:`LawKernel`), or None if it has none."""
        return None


class DynamicLaw(ABC):
    """Commanded speeds (n, 2) and measured state x (n, 4) -> input u (n, 4)."""

    @abstractmethod
    def reset(self, *, dt: float, horizon: float, x: np.ndarray) -> None: ...

    @abstractmethod
    def __call__(self, command: np.ndarray, x: np.ndarray) -> np.ndarray: ...

    def kernel(self, *, dt: float, horizon: float, x: np.ndarray) -> LawKernel | None:
        """The compiled form of this law (see :class:`LawKernel`), or None if it has none."""
        return None


class CascadeController(Controller):
    """A kinematic loop feeding a dynamic loop, on the errors of eq. (25)."""

    def __init__(self, kinematic: KinematicLaw, dynamic: DynamicLaw, n_runs: int) -> None:
        self.kinematic = kinematic
        self.dynamic = dynamic
        self.n_runs = int(n_runs)

    def reset(self, *, dt: float, horizon: float, pose: np.ndarray, x: np.ndarray) -> None:
        self.kinematic.reset(dt=dt, horizon=horizon, n_runs=self.n_runs)
        self.dynamic.reset(dt=dt, horizon=horizon, x=x)
        self.command = None

    def step(self, ref: np.ndarray, pose: np.ndarray, x: np.ndarray) -> np.ndarray:
        err = robot_frame_errors(world_errors(ref, pose), pose[:, 2])
        self.command = self.kinematic(err, ref)
        return self.dynamic(self.command, x)

    def kernels(self, *, dt: float, horizon: float, x: np.ndarray) -> tuple[LawKernel, LawKernel] | None:
        kin = self.kinematic.kernel(dt=dt, horizon=horizon, n_runs=self.n_runs)
        dyn = self.dynamic.kernel(dt=dt, horizon=horizon, x=x)
        return None if kin is None or dyn is None else (kin, dyn)
