"""An actuation delay: the robot applies each command a whole number of control periods after it was computed.

A real robot's command crosses a bus, a motor driver and a current loop before it turns a wheel. The plants
apply u within the period it was computed; :class:`ActuationDelay` wraps any :class:`Controller` so that the
input reaching the plant at sample k is the one the controller computed at k - ``periods`` (zero before the
first). Wrapping the controller rather than the plant keeps every plant and loop as it is: the delayed input is
what the loop saturates, applies and records. The wrapper has no compiled form, so a delayed run takes the
numpy loop (a MuJoCo plant takes it anyway).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from wmr_gym.controllers.base import Controller

__all__ = ["ActuationDelay"]


class ActuationDelay(Controller):
    """``controller``'s inputs, ``periods`` control periods late (module docstring).

    Parameters
    ----------
    controller : Controller
    periods : int
        Whole control periods of delay, >= 0 (0: the controller as it is).
    """

    def __init__(self, controller: Controller, periods: int = 1) -> None:
        if not isinstance(periods, int | np.integer) or isinstance(periods, bool) or periods < 0:
            raise ValueError(f"an actuation delay is a whole number of periods >= 0, got {periods!r}")
        self.inner, self.periods = controller, int(periods)
        self.n_runs = controller.n_runs
        self._queue: deque = deque()

    @property
    def command(self):
        return self.inner.command

    def reset(self, *, dt: float, horizon: float, pose: np.ndarray, x: np.ndarray) -> None:
        self.inner.reset(dt=dt, horizon=horizon, pose=pose, x=x)
        self._queue = deque(np.zeros((self.n_runs, 4)) for _ in range(self.periods))

    def preview(self, refs: np.ndarray) -> None:
        if hasattr(self.inner, "preview"):
            self.inner.preview(refs)

    def step(self, ref: np.ndarray, pose: np.ndarray, x: np.ndarray) -> np.ndarray:
        u = np.asarray(self.inner.step(ref, pose, x), dtype=float)
        if not self.periods:
            return u
        self._queue.append(u.copy())
        return self._queue.popleft()
