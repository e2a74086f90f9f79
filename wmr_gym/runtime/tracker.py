"""The tuned controller outside the simulator: one control period at a time, on measured poses and speeds.

:func:`load_tracker` reads a gains file (:mod:`wmr_gym.runtime.gains_file`) and returns a :class:`Tracker`
that a robot's control loop calls every ``dt`` seconds::

    trk = load_tracker("runs/tune/gains.yaml")
    trk.reset(pose=(x, y, theta))
    u = trk.step(t, pose=(x, y, theta), velocity=(V, omega), wheel_speeds=(w_L, w_R))   # [tau_L, tau_R], N m

The tracker runs the same controller object the simulator's numpy loop runs, built from the same parameters,
robot model and settings, so driven against the simulator's plant it reproduces the simulated closed loop (the
oracle test holds poses and torques to 1e-12). It is numpy only: with numba absent it loads and runs the
same; with numba present it calls no compiled loop.

Timing. ``t`` is seconds since :meth:`Tracker.reset` on the robot's clock; the reference is sampled at ``t``.
Each call is one control period of the controller's memory (the fractional-order integral and derivative, the
derivative filter). A call more than 1.5 periods after the previous one (a missed period) still advances the
memory by one period; :attr:`Tracker.missed_periods` counts them, and the robot's loop decides what to do (the
ROS 2 node logs them). Time that goes backwards, a non-finite or wrong-length measurement, is a ValueError and
leaves the tracker as it was. The command is clipped to the motors' torque limit; a controller whose output is
not finite returns zero torque and sets :attr:`Tracker.fault`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wmr_gym.controllers.base import CascadeController
from wmr_gym.runtime.gains_file import GainsFile, problem_of, read_gains, task_of
from wmr_gym.simulator import reference_samples, sample_times

__all__ = ["COMMANDS", "Tracker", "load_tracker"]

#: What a tracker commands: the two wheel torques, N m, [tau_L, tau_R].
COMMANDS = ("wheel_torque",)


def _vector(value, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} numbers, got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


class Tracker:
    """A tuned controller for one robot and one reference (module docstring); make it with :func:`load_tracker`.

    Attributes
    ----------
    dt : float
        The control period, s.
    duration : float
        The reference's duration, s (past it the reference holds its last pose at rest).
    n_steps : int
        The control periods of the reference (its samples at t = k dt).
    command : str
        ``"wheel_torque"``: :meth:`step` returns [tau_L, tau_R] in N m.
    velocity_command : ndarray (2,) or None
        The (V_c, omega_c) a cascade controller's kinematic loop gave its velocity loop at the last step.
    missed_periods : int
        Calls more than 1.5 periods after the previous one since :meth:`reset`.
    fault : bool
        True once the controller gave a non-finite output (then the command is zero).
    has_velocity_loop : bool
        True for a cascade controller: its kinematic loop's (V_c, omega_c) is :attr:`velocity_command`, which a
        robot base with its own velocity loop can take instead of torques.
    """

    command = "wheel_torque"

    def __init__(self, gains: GainsFile, path=None) -> None:
        task = None if path is None else task_of(path, "path") if isinstance(path, dict) else path
        self.problem = problem_of(gains, task)
        self.gains = gains
        self.dt = float(self.problem.sim.dt)
        self.duration = float(self.problem.task.duration)
        self.n_steps = sample_times(self.duration, self.dt).size
        self._refs = reference_samples(self.problem.task, self.dt, self.n_steps)
        self._controller = self.problem.build(gains.params[None, :])
        self.has_velocity_loop = isinstance(self._controller, CascadeController)
        limit = self.problem.plant.torque_limit
        self.torque_limit = np.inf if limit is None else float(limit)
        self._last_t: float | None = None
        self.velocity_command: np.ndarray | None = None
        self.missed_periods = 0
        self.fault = False
        self.reset()

    def reference(self, t: float) -> np.ndarray:
        """[x_r, y_r, theta_r, v_r, omega_r] at time ``t`` (s), (5,); the table's sample at a multiple of ``dt``."""
        t = float(t)
        k = t / self.dt
        i = int(round(k))
        if abs(k - i) < 1e-9 and 0 <= i < self.n_steps:
            return self._refs[i].copy()
        return np.asarray(self.problem.task.reference(np.array([t])), dtype=float)[0]

    def reset(self, pose=None) -> None:
        """Start the reference again (t = 0) from ``pose`` (x, y, theta), default the reference's start pose."""
        start = self.problem.task.start_pose if pose is None else _vector(pose, 3, "pose")
        self._controller.reset(
            dt=self.dt, horizon=self.n_steps * self.dt, pose=np.asarray(start, float)[None], x=np.zeros((1, 4))
        )
        if hasattr(self._controller, "preview"):  # a controller that plans ahead reads the whole reference
            self._controller.preview(self._refs)
        self._last_t = None
        self.velocity_command = None
        self.missed_periods = 0
        self.fault = False

    def step(self, t: float, pose, velocity, wheel_speeds) -> np.ndarray:
        """The wheel torques [tau_L, tau_R] (N m), (2,), for the measurements at time ``t`` (module docstring)."""
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        if self._last_t is not None and t < self._last_t:
            raise ValueError(f"time went backwards: t = {t!r} after {self._last_t!r}; reset() to start again")
        p = _vector(pose, 3, "pose")[None]
        x = np.concatenate([_vector(velocity, 2, "velocity"), _vector(wheel_speeds, 2, "wheel_speeds")])[None]
        if self._last_t is not None and t - self._last_t > 1.5 * self.dt:
            self.missed_periods += 1
        self._last_t = t
        with np.errstate(all="ignore"):
            u = np.asarray(self._controller.step(self.reference(t), p, x), dtype=float)[0]
        command = getattr(self._controller, "command", None)
        self.velocity_command = None if command is None else np.asarray(command, dtype=float)[0].copy()
        torque = u[2:4]
        if not np.all(np.isfinite(torque)):
            self.fault = True
            return np.zeros(2)
        return np.clip(torque, -self.torque_limit, self.torque_limit)


def load_tracker(gains_path: str | Path, path=None) -> Tracker:
    """The :class:`Tracker` of a gains file (``wmrtrack-gains/2``).

    Parameters
    ----------
    gains_path : str or Path
        The ``gains.yaml`` that ``wmrtrack tune`` wrote.
    path : Task, dict or None
        Another reference for the same robot and controller: a :class:`~wmr_gym.tasks.trajectories.Task`
        (a :class:`~wmr_gym.PathTask` through new points, say) or a ``reference`` section of a gains file.
        None: the gains file's own reference, checked against its SHA-256.

    Returns
    -------
    Tracker

    Raises
    ------
    ValueError
        For a file of another format or version (the message says "format"), an unknown controller (the
        message lists the valid ones), or a reference that does not match its hash.

    Examples
    --------
    >>> trk = load_tracker("examples/output/lqr_fopid/gains.yaml")
    >>> trk.dt
    0.02
    >>> trk.step(0.0, pose=trk.reference(0.0)[:3], velocity=(0, 0), wheel_speeds=(0, 0)).shape
    (2,)
    """
    return Tracker(read_gains(gains_path), path)
