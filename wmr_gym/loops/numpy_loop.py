"""The readable reference loop: one vectorised numpy pass over the runs per control sample.

It computes what the compiled kernel (:mod:`wmr_gym.loops.compiled`) computes, to ~1e-14, and is the
backend when numba is missing (``backend="numpy"``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from wmr_gym.config import SimConfig
from wmr_gym.controllers.base import Controller
from wmr_gym.loops.compiled import LoopOutputs
from wmr_gym.loops.layout import RECORD_FIELDS
from wmr_gym.tracking_errors import world_errors

__all__ = ["BatchLike", "numpy_loop"]


class BatchLike(Protocol):
    """What the loop reads of a batch (:class:`wmr_gym.simulator.Batch` has it; the loop imports no simulator)."""

    n: int
    t: np.ndarray
    dt: float
    refs: np.ndarray
    run_steps: np.ndarray
    noise: np.ndarray | None
    ragged: bool
    pose0: np.ndarray
    x0: np.ndarray
    advance: Any
    duration: Any
    task_index: np.ndarray
    unique_refs: Any
    actuate: Callable[[np.ndarray], np.ndarray]


def _accumulate(sq, effort, peak_u, peak_x, err, u, x, live) -> None:
    """Add one sample to the accumulators, in place; ``live`` (n,) masks the runs that count (None: all)."""
    if live is None:
        sq += err * err
        effort += (u * u).sum(axis=1)
        np.maximum(peak_u, np.abs(u), out=peak_u)
        np.maximum(peak_x, np.abs(x[:, :2]), out=peak_x)
    else:
        sq += np.where(live[:, None], err * err, 0.0)
        effort += np.where(live, (u * u).sum(axis=1), 0.0)
        np.maximum(peak_u, np.where(live[:, None], np.abs(u), 0.0), out=peak_u)
        np.maximum(peak_x, np.where(live[:, None], np.abs(x[:, :2]), 0.0), out=peak_x)


def _record_sample(rec, k, controller, pose, err, x, u, was_alive) -> None:
    """Row k of the traces; a diverged run repeats the sample at which it diverged."""
    command = controller.command if controller.command is not None else np.zeros((pose.shape[0], 2))
    rec[k] = np.concatenate([pose, err, x, command, u], axis=1)
    if was_alive is not None:
        rec[k] = np.where(was_alive[:, None], rec[k], rec[k - 1])


def _leaving(u, err, x, max_control: float, bound2: float, runaway) -> np.ndarray:
    """(n,) runs that leave their bounds at this sample: an input past ``max_control``, a position error past
    the bound, or a body speed or turn rate past the runaway rule's (NaN and inf fail the comparisons, so
    non-finite values are caught too)."""
    bad = ~(np.abs(u).max(axis=1) <= max_control)
    bad |= ~(err[:, 0] ** 2 + err[:, 1] ** 2 <= bound2)
    bad |= ~(np.abs(x[:, :2]) <= runaway).all(axis=1)
    return bad


def numpy_loop(controller: Controller, batch: BatchLike, sim: SimConfig, *, record: bool = False) -> LoopOutputs:
    """The reference loop: one vectorised pass over the runs per control sample."""
    n, t, refs, run_steps, noise = batch.n, batch.t, batch.refs, batch.run_steps, batch.noise
    n_steps, ragged = t.size, batch.ragged
    pose, x = batch.pose0.copy(), batch.x0.copy()
    controller.reset(dt=batch.dt, horizon=n_steps * batch.dt, pose=pose, x=x)
    advance = batch.advance.start(pose, x)  # a plant with hidden state (a physics engine) starts its episode
    if hasattr(controller, "preview"):  # a controller that plans ahead (an MPC) gets the reference samples
        controller.preview(refs)
    sq, effort, peak_u, peak_x = np.zeros((n, 3)), np.zeros(n), np.zeros((n, 4)), np.zeros((n, 2))
    alive = np.ones(n, dtype=bool)
    all_alive = True
    t_div = np.broadcast_to(np.asarray(batch.duration, dtype=float), (n,)).copy()
    bound2 = sim.max_position_error**2
    runaway = sim.runaway_bounds(batch.unique_refs)[batch.task_index]  # (n, 2): the runaway rule on |V|, |omega|
    rec = np.zeros((n_steps, n, sum(w for _, w in RECORD_FIELDS))) if record else None

    with np.errstate(all="ignore"):
        for k in range(n_steps):
            was_alive = alive.copy() if record and not all_alive else None
            err = world_errors(refs[k], pose)
            if noise is None:
                u = controller.step(refs[k], pose, x)
            else:
                u = controller.step(refs[k], pose + noise[k, :, :3], x + noise[k, :, 3:])
            bad = _leaving(u, err, x, sim.max_control, bound2, runaway)
            if bad.any():
                bad &= alive if not ragged else alive & (k < run_steps)
                alive &= ~bad
                t_div[bad] = t[k]
                all_alive = False
            if not all_alive:
                u = np.where(alive[:, None], u, 0.0)
            u = batch.actuate(u)
            if ragged and k == run_steps.min():
                all_alive = False  # from here on some runs are past their end
            live = alive if not ragged else alive & (k < run_steps)
            _accumulate(sq, effort, peak_u, peak_x, err, u, x, None if all_alive else live)
            if record:
                _record_sample(rec, k, controller, pose, err, x, u, was_alive)
            if not alive.any():
                if record:
                    rec[k + 1 :] = rec[k]
                break
            new_pose, new_x = advance(pose, x, u)
            if all_alive or alive.all():  # all_alive skips the check in the usual case
                pose, x = new_pose, new_x
            else:
                pose = np.where(alive[:, None], new_pose, pose)
                x = np.where(alive[:, None], new_x, x)
    return LoopOutputs(
        sq=sq,
        effort=effort,
        peak_u=peak_u,
        peak_x=peak_x,
        alive=alive,
        t_div=t_div,
        rec=None if rec is None else np.ascontiguousarray(np.swapaxes(rec, 0, 1)),
    )
