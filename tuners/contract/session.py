"""One run of a tuner, driven from outside: the machinery behind ``Tuner.start/ask/tell``.

Every tuner's algorithm is written as a loop that calls the budgeted objective
``f(X)`` (:meth:`tuners.contract.base.Tuner._minimize`). A :class:`Session` runs that loop
in a thread of its own and turns each ``f(X)`` into an *ask*: the thread waits
until the caller *tells* the costs of exactly those rows, then goes on. So
ask/tell needs nothing from an algorithm (scipy's DE and stable-baselines3's PPO
included), and ``minimize`` (a loop of ask, evaluate, tell) gives the same
results as the algorithm calling the objective itself: the rows, the order of
the random draws, the budget boundary and the NaN rule are the same code.

A checkpoint is the record of what was told (:meth:`Session.log`). Restoring
replays it: the algorithm is run again from its seed and fed the recorded costs,
without calling the objective, and each ask must equal the recorded one, bit for
bit (else the code changed and the checkpoint is refused). Restoring costs the
algorithm's own computation for the recorded asks, not the episodes; this is how
Optuna restores a study from its trials.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Any

import numpy as np

from tuners.contract.budget import BudgetedObjective, BudgetExhausted, EvaluationBudget

__all__ = ["Session"]


class _Aborted(BaseException):
    """Ends the algorithm's thread when the session is closed before the run is done."""


class Session:
    """A tuner's run in its own thread, exchanging asks and tells with the caller."""

    def __init__(self, tuner, bounds: np.ndarray, budget: int, x0, progress, objective) -> None:
        self.tuner, self.bounds = tuner, bounds
        self.counter = EvaluationBudget(int(budget), progress)
        self.f = BudgetedObjective(self._exchange, bounds, self.counter)
        self.f.target = objective  # the objective the asks are scored by, when the caller knows it (minimize)
        self.f.x0 = x0
        self._to_caller: queue.Queue = queue.Queue()
        self._to_algorithm: queue.Queue = queue.Queue()
        self.pending: np.ndarray | None = None
        self.finished = False
        self.extra: dict[str, Any] = {}
        self.log_x: list[np.ndarray] = []
        self.log_cost: list[np.ndarray] = []
        self.t0, self.c0 = time.perf_counter(), time.process_time()
        self.wall = self.cpu = 0.0
        self._thread = threading.Thread(target=self._run, name=f"tuner-{tuner.name}", daemon=True)
        self._thread.start()
        self._next()

    # --- the algorithm's side (its thread) ------------------------------------------------------------------

    def _exchange(self, x: np.ndarray) -> np.ndarray:
        self._to_caller.put(("ask", np.array(x, dtype=float)))
        kind, value = self._to_algorithm.get()
        if kind == "abort":
            raise _Aborted
        return value

    def _run(self) -> None:
        try:
            extra = self.tuner._minimize(self.f, self.bounds) or {}
        except BudgetExhausted:
            extra = {}
        except _Aborted:
            return
        except BaseException as exc:  # handed to the caller, raised there
            self._to_caller.put(("error", exc))
            return
        self._to_caller.put(("done", extra))

    # --- the caller's side ----------------------------------------------------------------------------------

    def _next(self) -> None:
        kind, value = self._to_caller.get()
        if kind == "ask":
            self.pending = value
            return
        self.pending, self.finished = None, True
        self.wall, self.cpu = time.perf_counter() - self.t0, time.process_time() - self.c0
        if kind == "error":
            raise value
        self.extra = value

    def tell(self, x: np.ndarray, costs: np.ndarray) -> None:
        """Check that ``x`` is the pending ask and ``costs`` one per row, then hand them to the algorithm."""
        if self.finished:
            raise RuntimeError("the run is done: tell after done (call result(), or start a new run)")
        pending = self.pending
        x = np.asarray(x, dtype=float)
        if x.shape != pending.shape:
            raise ValueError(f"tell got rows of shape {x.shape}; the pending ask has shape {pending.shape}")
        if not np.array_equal(x, pending):
            raise ValueError("tell got rows that were not asked: pass the array ask() returned, in its order")
        c = np.asarray(costs, dtype=float).reshape(-1) if np.ndim(costs) else np.asarray([costs], dtype=float)
        if c.shape != (pending.shape[0],):
            raise ValueError(f"tell got {c.size} cost(s) for the {pending.shape[0]} asked row(s)")
        self.log_x.append(pending)
        self.log_cost.append(c.copy())
        self.pending = None
        self._to_algorithm.put(("costs", c))
        self._next()

    def close(self) -> None:
        """End the algorithm's thread if the run is not done (nothing else is kept)."""
        if not self.finished and self._thread.is_alive():
            self._to_algorithm.put(("abort", None))
            self._thread.join(timeout=5)
            self.finished = True
