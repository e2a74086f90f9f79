"""Reference trajectories (paper section 5) and the task registry.

A task gives its ``duration`` (s), its ``start_pose`` [X, Y, theta] and
``reference(t)``: an array (..., 5) of [X_d, Y_d, theta_d, v_d, omega_d] at the
times t (any shape), in metres, radians and SI speeds. Tasks are registered by
name, in the manner of Gymnasium's ``register``:

>>> import wmr_gym
>>> wmr_gym.available_tasks()
('circle', 'figure8', 's_shape')
>>> task = wmr_gym.make_task("s_shape")
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "PAPER_TASKS",
    "Task",
    "Segment",
    "SegmentTask",
    "ParametricTask",
    "register_task",
    "make_task",
    "available_tasks",
    "S_SHAPE_TABLE",
]

FEATURE_NAMES = ("duration", "path_length", "mean_speed", "max_speed", "mean_abs_turn_rate", "max_abs_turn_rate")


class Task(ABC):
    """A reference trajectory."""

    name: str = "task"

    @property
    @abstractmethod
    def duration(self) -> float:
        """Length of the episode, s."""

    @abstractmethod
    def reference(self, t: np.ndarray) -> np.ndarray:
        """[X_d, Y_d, theta_d, v_d, omega_d] at times t, shape t.shape + (5,)."""

    @property
    def start_pose(self) -> np.ndarray:
        """Where the robot starts (at rest): the reference pose at t = 0."""
        return self.reference(np.zeros(1))[0, :3].copy()

    def features(self) -> np.ndarray:
        """A fixed description of the task (the env's observation), see FEATURE_NAMES."""
        t = np.linspace(0.0, self.duration, 2001)
        ref = self.reference(t)
        v, w = ref[:, 3], np.abs(ref[:, 4])
        length = float(np.trapezoid(v, t))
        return np.array([self.duration, length, v.mean(), v.max(), w.mean(), w.max()], dtype=np.float32)


@dataclass(frozen=True)
class Segment:
    """A piece of constant speed v (m/s) and turn rate omega (rad/s) for ``duration`` s."""

    v: float
    omega: float
    duration: float


class SegmentTask(Task):
    """A trajectory made of constant-(v, omega) segments: lines and circular arcs.

    The pose is integrated exactly (unicycle, eq. 6) from ``start``; theta_d is
    continuous (not wrapped). Past the end the last segment is continued.
    """

    def __init__(self, name: str, start: Sequence[float], segments: Sequence[Segment]) -> None:
        if not segments:
            raise ValueError("a SegmentTask needs at least one segment")
        self.name = name
        self.segments = tuple(segments)
        durations = np.array([s.duration for s in self.segments], dtype=float)
        if np.any(durations <= 0):
            raise ValueError("segment durations must be > 0")
        self._t0 = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
        self._v = np.array([s.v for s in self.segments], dtype=float)
        self._w = np.array([s.omega for s in self.segments], dtype=float)
        self._duration = float(durations.sum())
        starts = [np.asarray(start, dtype=float)]
        for seg, d in zip(self.segments, durations, strict=True):
            starts.append(self._advance(starts[-1], seg.v, seg.omega, d))
        self._starts = np.array(starts[:-1])
        self.end_poses = np.array(starts[1:])

    @property
    def segment_starts(self) -> np.ndarray:
        """The time (s) at which each segment begins (the first is 0)."""
        return self._t0.copy()

    @staticmethod
    def _advance(pose, v, w, tau):
        x, y, th = pose[..., 0], pose[..., 1], pose[..., 2]
        th1 = th + w * tau
        # (sin(th1) - sin(th)) / w, written to stay exact as w -> 0.
        half = 0.5 * w * tau
        sinc_half = np.sinc(half / np.pi)
        mid = th + half
        dx = v * tau * sinc_half * np.cos(mid)
        dy = v * tau * sinc_half * np.sin(mid)
        return np.stack([x + dx, y + dy, th1], axis=-1)

    @property
    def duration(self) -> float:
        return self._duration

    def reference(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(self._t0, t, side="right") - 1, 0, len(self.segments) - 1)
        tau = t - self._t0[k]
        v, w = self._v[k], self._w[k]
        pose = self._advance(self._starts[k], v, w, tau)
        return np.concatenate([pose, v[..., None], w[..., None]], axis=-1)


class ParametricTask(Task):
    """A trajectory given as a smooth curve p(t) = (x(t), y(t)) with its derivatives.

    theta_d = atan2(ydot, xdot) (wrapped to (-pi, pi]), v_d = |(xdot, ydot)| and
    omega_d = (xdot yddot - ydot xddot) / v_d^2. Where the curve is at rest (v_d = 0, a start from rest)
    theta_d is the direction it sets off in, atan2(yddot, xddot), and omega_d is 0.
    """

    def __init__(self, name: str, duration: float, curve: Callable[[np.ndarray], tuple]) -> None:
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"task {name!r}: the duration must be a finite number > 0, got {duration!r}")
        self.name = name
        self._duration = float(duration)
        self._curve = curve

    @property
    def duration(self) -> float:
        return self._duration

    def reference(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        x, y, xd, yd, xdd, ydd = self._curve(t)
        v = np.hypot(xd, yd)
        moving = v > 0
        theta = np.where(moving, np.arctan2(yd, xd), np.arctan2(ydd, xdd))
        omega = np.divide(xd * ydd - yd * xdd, v**2, out=np.zeros_like(v), where=moving)
        return np.stack([x, y, theta, v, omega], axis=-1)


# --- the built-in tasks ------------------------------------------------------------

V_S = 0.15  # m/s on every S-shape segment (paper section 5)
W_S = 0.6  # rad/s on the S-shape arcs: radius 0.25 m
#: docs/design.md#reference-trajectories segment table: kind, start (x, y, theta), end (x, y). Table 2 of
#: the paper prints S6 as [0 8 pi] (a typo for [0 0.8 pi]) and S9 as [0 1.6 0]
#: (off by the arc radius; the arcs end at y = 1.55).
S_SHAPE_TABLE = (
    ("line", (0.0, 0.0, 0.0), (0.5, 0.0)),
    ("arc_left", (0.5, 0.0, 0.0), (0.75, 0.25)),
    ("line", (0.75, 0.25, math.pi / 2), (0.75, 0.55)),
    ("arc_left", (0.75, 0.55, math.pi / 2), (0.5, 0.8)),
    ("line", (0.5, 0.8, math.pi), (0.0, 0.8)),
    ("arc_right", (0.0, 0.8, math.pi), (-0.25, 1.05)),
    ("line", (-0.25, 1.05, math.pi / 2), (-0.25, 1.3)),
    ("arc_right", (-0.25, 1.3, math.pi / 2), (0.0, 1.55)),
    ("line", (0.0, 1.55, 0.0), (0.5, 1.55)),
)


def _segments_from_table(table, v, w) -> list[Segment]:
    segments = []
    for kind, start, end in table:
        if kind == "line":
            length = math.hypot(end[0] - start[0], end[1] - start[1])
            segments.append(Segment(v, 0.0, length / v))
        else:
            sign = 1.0 if kind == "arc_left" else -1.0
            segments.append(Segment(v, sign * w, (math.pi / 2) / w))
    return segments


def s_shape(speed: float = V_S, radius: float = V_S / W_S) -> SegmentTask:
    """The paper's S-shape (Table 2, docs/design.md#reference-trajectories): 9 segments, ~24.14 s.

    ``speed`` (m/s) and the arc ``radius`` (m) default to the paper's 0.15 and
    0.25; other values give the same line lengths with other arcs (a family of
    S-shapes for contextual tuning).
    """
    if speed <= 0 or radius <= 0:
        raise ValueError("s_shape speed and radius must be > 0")
    return SegmentTask("s_shape", S_SHAPE_TABLE[0][1], _segments_from_table(S_SHAPE_TABLE, speed, speed / radius))


def circle(radius: float = 0.5, speed: float = 0.15) -> SegmentTask:
    """One counter-clockwise lap of radius 0.5 m at 0.15 m/s from (0.5, 0), heading pi/2."""
    if radius <= 0 or speed <= 0:
        raise ValueError("circle radius and speed must be > 0")
    omega = speed / radius
    return SegmentTask("circle", (radius, 0.0, math.pi / 2), [Segment(speed, omega, 2 * math.pi / omega)])


def figure8(period: float = 40.0, width: float = 1.0, height: float = 0.5) -> ParametricTask:
    """x = sin(2 pi t / 40), y = 0.5 sin(4 pi t / 40) (m), one 40 s period (ours; [5]'s is unknown)."""
    if period <= 0 or width <= 0 or height <= 0:
        raise ValueError("figure8 period, width and height must be > 0")
    a = 2 * math.pi / period

    def curve(t):
        return (
            width * np.sin(a * t),
            height * np.sin(2 * a * t),
            width * a * np.cos(a * t),
            2 * a * height * np.cos(2 * a * t),
            -width * a * a * np.sin(a * t),
            -4 * a * a * height * np.sin(2 * a * t),
        )

    return ParametricTask("figure8", period, curve)


_REGISTRY: dict[str, Callable[..., Task]] = {}


def register_task(name: str, factory: Callable[..., Task], *, overwrite: bool = False) -> None:
    """Register a task factory under ``name``; ``make_task(name, **kwargs)`` then calls it.

    Parameters
    ----------
    name : str
        A non-empty name; a task's name is a cell's key in the results store.
    factory : callable
        ``factory(**kwargs) -> Task``.
    overwrite : bool
        Replace a task already registered under ``name``.

    Raises
    ------
    ValueError
        For an empty name, or a registered one without ``overwrite``.
    """
    if not isinstance(name, str) or not name:
        raise ValueError("a task name must be a non-empty string")
    if name in _REGISTRY and not overwrite:
        raise ValueError(f"task {name!r} is already registered (pass overwrite=True to replace it)")
    _REGISTRY[name] = factory


def available_tasks() -> tuple[str, ...]:
    """Names of the registered tasks, sorted.

    Returns
    -------
    tuple of str
        Each a name :func:`make_task` and ``make_objective`` take.
    """
    return tuple(sorted(_REGISTRY))


def make_task(name: str | Task, **kwargs) -> Task:
    """Build a registered task by name (a Task instance passes through).

    Parameters
    ----------
    name : str or Task
        A registered task (:func:`available_tasks`), or a task (returned as it is).
    **kwargs
        The factory's options (a circle's radius, the S-shape's speed, ...); none with a Task.

    Returns
    -------
    Task
        Its duration and, vectorised over t, the reference [X_d, Y_d, theta_d, v_d, omega_d].

    Raises
    ------
    ValueError
        For an unknown name (the message lists the registered ones), or options given with a Task.

    Examples
    --------
    >>> task = make_task("circle")
    >>> round(task.duration, 2)
    20.94
    """
    if isinstance(name, Task):
        if kwargs:
            raise ValueError("task options go with a task name, not a Task instance")
        return name
    if name not in _REGISTRY:
        raise ValueError(f"unknown task {name!r}; available tasks: {list(available_tasks())}")
    return _REGISTRY[name](**kwargs)


#: The paper's three reference trajectories (section 5), in its order.
PAPER_TASKS: tuple[str, ...] = ("s_shape", "circle", "figure8")

register_task("s_shape", s_shape)
register_task("circle", circle)
register_task("figure8", figure8)
