"""Gradient tuners: L-BFGS-B with restarts (``gradient``) and DiffTune's projected gradient descent (``difftune``).

The third family beside the metaheuristics and RL (docs/design.md#exact-gradients). Both work in
the box scaled to [0, 1]^d and take the gradient of the objective the run is scored
by when it offers one (``value_and_grad``, the protocol of
:meth:`~tuners.contract.budget.BudgetedObjective.value_and_grad`): one value and
gradient of a point counts as one evaluation, DiffTune's premise (a gradient from
one measured trajectory and the model). Without one (ask/tell with no objective, a
constrained objective, a plain function) they take central differences through the
asks, counted in the budget: 2d + 1 evaluations a gradient.

A non-finite exact gradient stops the run cleanly (``extra["stopped"]``), the best point kept; a
non-finite cost inside a finite-difference stencil ends that descent, and the next starts elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from scipy.optimize import minimize

from tuners.contract.base import (
    BudgetedObjective,
    BudgetExhausted,
    Tuner,
    check_float_option,
    check_int_option,
)

__all__ = ["GradientTuner", "LBFGSBTuner", "DiffTuneTuner", "NonFiniteGradient"]

#: The central-difference step of the fallback, in the unit box.
FD_STEP = 1e-6


class _EndDescent(Exception):
    """The current descent cannot go on (a non-finite cost inside a finite-difference stencil)."""


class NonFiniteGradient(Exception):
    """A gradient with NaN or inf entries: the run stops, its best point kept."""


class GradientTuner(Tuner):
    """What both gradient tuners share: the unit box, the exact gradient or its fallback, restarts."""

    #: 2: the value read off the complex twins' real parts, first-order twins (the exact gradients as of
    #: docs/decisions/0020-exact-gradients-by-the-complex-step.md); rows of version 1 are stale.
    version: ClassVar[int] = 2

    def _start_point(self, f: BudgetedObjective, bounds: np.ndarray, restart: int) -> np.ndarray:
        """The first start is the warm start's first row (if any); every other start a uniform draw."""
        lo, width = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
        u = self.rng.random(bounds.shape[0])
        if restart == 0 and f.x0 is not None:
            return (f.x0[0] - lo) / width
        return u

    def _value_and_grad(self, f: BudgetedObjective, bounds: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost and unit-box gradient at u (one evaluation if exact, else 2d + 1 through the asks)."""
        lo, width = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
        x = lo + np.clip(u, 0.0, 1.0) * width
        if f.has_gradient and not self._no_exact:
            try:
                cost, grad = f.value_and_grad(x[None, :])
                g = grad[0] * width
                if not np.all(np.isfinite(g)):
                    raise NonFiniteGradient(f"non-finite gradient at {x.tolist()}")
                return float(cost[0]), g
            except ValueError:
                self._no_exact = True  # e.g. a constrained objective: central differences from here on
        d = u.size
        h = FD_STEP
        up = np.clip(u[None, :] + h * np.eye(d), 0.0, 1.0)
        down = np.clip(u[None, :] - h * np.eye(d), 0.0, 1.0)
        costs = f(lo + np.vstack([u[None, :], up, down]) * width)
        if not np.all(np.isfinite(costs)):
            if f.remaining <= 0:  # the budget ended inside the stencil: the run is over, its best kept
                raise BudgetExhausted
            raise _EndDescent  # a non-finite cost near u: this descent ends, the next starts elsewhere
        span = np.maximum(np.diag(up - down), 1e-300)
        return float(costs[0]), (costs[1 : d + 1] - costs[d + 1 :]) / span

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        self._no_exact = False
        restarts, stopped, descents = 0, None, []
        limit = self.options["restarts"]
        try:
            while f.remaining > 0 and (limit < 0 or restarts <= limit):
                try:
                    descents.append(self._descent(f, bounds, self._start_point(f, bounds, restarts)))
                except _EndDescent:
                    pass
                restarts += 1
        except NonFiniteGradient as exc:
            stopped = str(exc)
        except BudgetExhausted:
            pass
        extra: dict[str, Any] = {"restarts": max(0, restarts - 1), "gradient": "finite differences" if
                                 (self._no_exact or not f.has_gradient) else "exact"}  # fmt: skip
        if stopped:
            extra["stopped"] = stopped
        return extra

    def _descent(self, f: BudgetedObjective, bounds: np.ndarray, u0: np.ndarray) -> int:
        """One local descent from u0 until it converges or the budget ends; returns its evaluations."""
        raise NotImplementedError

    def _check_options(self, options: dict[str, Any]) -> None:
        r = options["restarts"]
        if not isinstance(r, (int, np.integer)) or isinstance(r, bool) or r < -1:
            raise ValueError(f"option 'restarts' must be an integer >= 0 (or -1: as many as fit), got {r!r}")


@dataclass(frozen=True)
class LBFGSBOptions:
    """L-BFGS-B's options: scipy's tolerances (``ftol`` is small because the costs are, ~1e-4), its iterations per
    start, and the restarts (-1: as many as the budget allows; 0: one descent, the rest of the budget unspent)."""

    ftol: float = 1e-12
    gtol: float = 1e-10
    maxiter: int = 200
    restarts: int = -1


class LBFGSBTuner(GradientTuner):
    """L-BFGS-B (scipy's) in the unit box with exact gradients, restarted from uniform points until the budget ends.

    Every start is a uniform point (the first one the warm start's first row, if given). A descent ends
    when scipy's L-BFGS-B converges (``ftol``, ``gtol``) or after ``maxiter`` iterations; the next starts
    from a new point. Its options are :class:`LBFGSBOptions`.
    """

    name = "gradient"
    Options = LBFGSBOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        check_float_option(options, "ftol", 0.0, 1.0)
        check_float_option(options, "gtol", 0.0, 1.0)
        check_int_option(options, "maxiter", 1)

    def _descent(self, f: BudgetedObjective, bounds: np.ndarray, u0: np.ndarray) -> int:
        calls = [0]

        def fun(u):
            calls[0] += 1
            return self._value_and_grad(f, bounds, u)

        o = self.options
        minimize(fun, u0, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * u0.size,
                 options={"ftol": o["ftol"], "gtol": o["gtol"], "maxiter": o["maxiter"]})  # fmt: skip
        return calls[0]


@dataclass(frozen=True)
class DiffTuneOptions:
    """DiffTune's options: the step size, the largest step (a fraction of the box), the steps without progress
    before a restart, and the restarts (-1: until the budget)."""

    lr: float = 0.05
    max_step: float = 0.1
    patience: int = 10
    restarts: int = -1


class DiffTuneTuner(GradientTuner):
    """DiffTune's projected gradient descent (Cheng et al., arXiv 2209.10021) in the unit box, with step clipping.

    ``u <- clip(u - s, 0, 1)`` with ``s = lr * g / J`` (the gradient of log J, so that one learning rate
    fits costs of any scale), its norm clipped at ``max_step`` (DiffTune clips its steps so that one bad
    gradient cannot throw the gains away). A descent restarts from a uniform point after ``patience`` steps
    without a relative improvement of 1e-6. Its options are :class:`DiffTuneOptions`.
    """

    name = "difftune"
    Options = DiffTuneOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        check_float_option(options, "lr", 1e-9, 1e3)
        check_float_option(options, "max_step", 1e-9, 10.0)
        check_int_option(options, "patience", 1)

    def _descent(self, f: BudgetedObjective, bounds: np.ndarray, u0: np.ndarray) -> int:
        o = self.options
        u, best, stale, steps = u0.copy(), np.inf, 0, 0
        while stale < o["patience"]:
            cost, g = self._value_and_grad(f, bounds, u)
            steps += 1
            if cost < best * (1 - 1e-6):
                best, stale = cost, 0
            else:
                stale += 1
            step = o["lr"] * g / max(cost, 1e-300)
            norm = float(np.linalg.norm(step))
            if norm > o["max_step"]:
                step *= o["max_step"] / norm
            u = np.clip(u - step, 0.0, 1.0)
        return steps
