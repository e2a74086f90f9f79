"""The one budget boundary every tuner goes through (see :mod:`tuners.contract.base`)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

__all__ = ["Objective", "BudgetExhausted", "EvaluationBudget", "BudgetedObjective"]

Objective = Callable[[np.ndarray], np.ndarray]


class BudgetExhausted(Exception):
    """Raised by :class:`BudgetedObjective` once no evaluation is left."""


class EvaluationBudget:
    """Counts evaluations against a budget and keeps the best point and the history.

    ``history`` is a list of (evaluations used, best cost so far) pairs at evaluation
    resolution: the first evaluation, every evaluation that improved on the best
    (a batch's rows count in the order they were passed), and the end of every
    batch. So a best-so-far curve, a runtime to a target or an IOHprofiler log read
    from it is exact to the evaluation. ``history_seconds`` holds, beside each
    entry, the wall-clock seconds since the budget was made (time to a target).
    """

    def __init__(self, budget: int, progress: Callable[[int], None] | None = None) -> None:
        if not isinstance(budget, (int, np.integer)) or isinstance(budget, bool) or budget < 1:
            raise ValueError(f"budget must be an integer >= 1, got {budget!r}")
        self.budget = int(budget)
        self.used = 0
        self.best_cost = np.inf
        self.best_x: np.ndarray | None = None
        self.history: list[tuple[int, float]] = []
        self.history_seconds: list[float] = []
        self._progress = progress
        self._t0 = time.perf_counter()

    @property
    def remaining(self) -> int:
        return self.budget - self.used

    def take(self, n: int) -> int:
        """Reserve up to n evaluations; return how many were granted (0 when exhausted)."""
        k = max(0, min(int(n), self.remaining))
        self.used += k
        return k

    def record(self, x: np.ndarray, costs: np.ndarray) -> None:
        """Record the k points x (k, d) just evaluated (the last k of ``used``) and their costs (k,)."""
        if costs.size:
            start = self.used - costs.size  # evaluations before this batch
            best = self.best_cost
            now = time.perf_counter() - self._t0
            for j, c in enumerate(costs):
                if c < best or not self.history:
                    best = min(best, float(c))
                    self.history.append((start + j + 1, best))
                    self.history_seconds.append(now)
            i = int(np.argmin(costs))
            if self.best_x is None or costs[i] < self.best_cost:
                self.best_cost = float(costs[i])
                self.best_x = np.array(x[i], dtype=float)
            if self.history[-1][0] != self.used:
                self.history.append((self.used, self.best_cost))
                self.history_seconds.append(now)
            if self._progress is not None:
                self._progress(costs.size)


class BudgetedObjective:
    """The objective as every tuner sees it: budgeted, bounds-checked, NaN-safe.

    Calling it with X (n, d) returns n costs; rows beyond the remaining budget are
    not evaluated and come back as +inf (the call that exhausts the budget still
    returns; the next one raises :class:`BudgetExhausted`).
    """

    def __init__(self, objective: Objective, bounds: np.ndarray, budget: EvaluationBudget) -> None:
        self.objective = objective
        self.bounds = bounds
        self.budget = budget
        self.dim = bounds.shape[0]
        self.target: Objective | None = None  # the objective the points are scored by, when known
        self.x0: np.ndarray | None = None  # the warm start, (k, d) inside the bounds

    @property
    def remaining(self) -> int:
        return self.budget.remaining

    def _check_points(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.dim:
            raise ValueError(f"the tuner passed points of shape {x.shape}, expected (n, {self.dim})")
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        if not (np.all(np.isfinite(x)) and np.all(x >= lo) and np.all(x <= hi)):
            raise RuntimeError("the tuner evaluated points outside the bounds (a bug in the tuner)")
        if self.budget.remaining <= 0:
            raise BudgetExhausted
        return x

    @property
    def has_gradient(self) -> bool:
        """Whether the objective the points are scored by offers exact gradients (``value_and_grad``)."""
        return callable(getattr(self.target, "value_and_grad", None))

    @property
    def exact_gradient(self) -> bool:
        """Whether the target's ``value_and_grad`` gives exact gradients here: it offers one and does not say
        otherwise through its ``gradient_available`` (False for ``wmr_gym``'s noisy twin, a controller without
        a compiled form, or a subclass that redefines the cost)."""
        return self.has_gradient and bool(getattr(self.target, "gradient_available", True))

    def value_and_grad(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Costs (n,) and gradients (n, d) from the target's ``value_and_grad``: one evaluation a row.

        The protocol (like ``native_vector_env``): an objective may offer ``value_and_grad(X) -> (costs,
        grads)``; :attr:`has_gradient` says whether it does. Rows past the budget come back as +inf with a
        zero gradient; a non-finite cost counts as +inf, a non-finite gradient is returned as it is (the
        tuner decides). The target may raise ValueError (no gradient for this controller or objective).
        """
        x = self._check_points(x)
        k = self.budget.take(x.shape[0])
        costs, grads = np.full(x.shape[0], np.inf), np.zeros(x.shape)
        if k:
            try:
                raw, g = self.target.value_and_grad(x[:k])
            except Exception:
                self.budget.used -= k  # nothing was evaluated
                raise
            costs[:k] = np.where(np.isfinite(raw), raw, np.inf)
            grads[:k] = np.asarray(g, dtype=float).reshape(k, self.dim)
            self.budget.record(x[:k], costs[:k])
        return costs, grads

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = self._check_points(x)
        k = self.budget.take(x.shape[0])
        costs = np.full(x.shape[0], np.inf)
        if k:
            raw = np.asarray(self.objective(x[:k]), dtype=float).reshape(-1)
            if raw.shape != (k,):
                raise ValueError(f"the objective returned shape {raw.shape} for {k} points")
            costs[:k] = np.where(np.isfinite(raw), raw, np.inf)
            self.budget.record(x[:k], costs[:k])
        return costs
