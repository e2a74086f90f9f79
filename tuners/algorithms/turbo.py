"""Trust-region Bayesian optimisation (TuRBO-1, Eriksson et al. 2019), on the ``bo`` tuner's GP and acquisition.

Why it is here. In the hardware preset, the global GP of ``bo`` ties the gradient tuner in the paper's box
from 50 episodes, but on the wide figure-8 (11 gains, six on a log scale over six decades) it ends
behind random search at 110 episodes (docs/results/hardware/README.md). A global model in 11 to 13
dimensions spreads its proposals over the whole box; TuRBO keeps them in a box around the best point,
shaped by the GP's length scales, and resizes that box by how the proposals fare.

* **The region.** A box centred on the best point seen, its sides ``length * w_i`` in the unit cube, with
  ``w`` the GP's length scales divided by their geometric mean (so the box's volume is ``length ** d``),
  clipped to the cube. ``length`` starts at ``length_init`` (0.8).
* **Resizing.** A proposal that improves the best cost by more than 1e-3 of it is a success, any other a
  failure. ``success_tolerance`` successes in a row double the length (at most ``length_max``);
  ``failure_tolerance`` failures in a row (None: max(4, d) over the batch size ``population``) halve
  it. Below ``length_min`` the region restarts: a new Sobol design of ``initial`` points, and the model
  forgets the old points (the run's best is kept by the budget, as for every tuner).
* **The rest is ``bo``'s:** the design, the GP of log cost, noisy expected improvement (BoTorch's
  ``qLogNoisyExpectedImprovement``), maximised inside the region instead of the cube; the seeds, the
  thread count and the reported compute per proposal.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from tuners.algorithms.bo import BayesianOptimization, BOOptions, require_botorch
from tuners.contract.base import check_int_option
from tuners.contract.budget import BudgetedObjective

__all__ = ["TrustRegion", "TrustRegionBO"]

#: A proposal is a success when it improves the best cost by more than this share of it (TuRBO's 1e-3).
SUCCESS_MARGIN = 1e-3


@dataclass
class TrustRegion:
    """TuRBO-1's state: the side length in the unit cube and the runs of successes and failures."""

    length: float
    length_min: float
    length_max: float
    success_tolerance: int
    failure_tolerance: int
    successes: int = 0
    failures: int = 0

    def update(self, improved: bool) -> None:
        """Count one batch; double the length after enough successes, halve it after enough failures."""
        self.successes, self.failures = (self.successes + 1, 0) if improved else (0, self.failures + 1)
        if self.successes >= self.success_tolerance:
            self.length, self.successes = min(2.0 * self.length, self.length_max), 0
        elif self.failures >= self.failure_tolerance:
            self.length, self.failures = self.length / 2.0, 0

    @property
    def collapsed(self) -> bool:
        return self.length < self.length_min

    def box(self, centre: np.ndarray, lengthscales: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the region around ``centre``, its sides scaled by the length scales."""
        w = lengthscales / math.exp(float(np.mean(np.log(lengthscales))))
        half = 0.5 * self.length * w
        return np.clip(centre - half, 0.0, 1.0), np.clip(centre + half, 0.0, 1.0)


@dataclass(frozen=True)
class TuRBOOptions(BOOptions):
    """TuRBO-1's options: ``bo``'s, and the trust region's side (start, least, most, as fractions of the box)
    with the successes and failures in a row that grow or shrink it (None: TuRBO's rule of the dimension)."""

    length_init: float = 0.8
    length_min: float = 0.5**7
    length_max: float = 1.6
    success_tolerance: int = 3
    failure_tolerance: int | None = None


class TrustRegionBO(BayesianOptimization):
    """TuRBO-1 on ``bo``'s GP and noisy expected improvement (module docstring)."""

    name = "turbo"
    Options = TuRBOOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        check_int_option(options, "success_tolerance", 1)
        if options["failure_tolerance"] is not None:
            check_int_option(options, "failure_tolerance", 1)
        lengths = [options[k] for k in ("length_min", "length_init", "length_max")]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in lengths):
            raise ValueError(f"length_min, length_init and length_max must be numbers, got {lengths}")
        if not 0 < lengths[0] < lengths[1] <= lengths[2]:
            raise ValueError(
                f"turbo needs 0 < length_min < length_init <= length_max, got {lengths[0]}, {lengths[1]}, {lengths[2]}"
            )

    def _region(self, d: int) -> TrustRegion:
        o = self.options
        failures = o["failure_tolerance"] or math.ceil(max(4.0 / self.population, d / self.population))
        return TrustRegion(o["length_init"], o["length_min"], o["length_max"], o["success_tolerance"], failures)

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        torch = require_botorch()
        d = bounds.shape[0]
        lo, span, unit_x, costs = self._start(torch, f, bounds)
        design = int(unit_x.shape[0])
        xs, ys = [unit_x], [costs]
        region, seconds, shrinks, restarts = self._region(d), [], 0, 0
        while f.remaining > 0:
            x, y = np.concatenate(xs), np.concatenate(ys)
            best = float(np.min(np.where(np.isfinite(y), y, np.inf)))
            centre = x[int(np.argmin(np.where(np.isfinite(y), y, np.inf)))]
            t0 = time.perf_counter()
            unit_next = self._propose(torch, x, y, self.population, lambda ls, c=centre, r=region: r.box(c, ls))
            seconds.append(time.perf_counter() - t0)
            costs = f(lo + unit_next * span)
            xs.append(unit_next)
            ys.append(costs)
            before = region.length
            region.update(bool(np.min(costs) < best - SUCCESS_MARGIN * abs(best)))
            shrinks += region.length < before
            if region.collapsed and f.remaining > 0:  # restart: a new design, a new region, a model without the old
                restarts += 1
                self._hyper = None
                unit_x = self._design(torch, d, None, lo, span)[: f.remaining]
                xs, ys, region = [unit_x], [f(lo + unit_x * span)], self._region(d)
        return {
            "initial_design": design,
            "proposals": len(seconds),
            "proposal_seconds_mean": float(np.mean(seconds)) if seconds else 0.0,
            "proposal_seconds_max": float(np.max(seconds)) if seconds else 0.0,
            "final_length": float(region.length),
            "shrinks": int(shrinks),
            "restarts": int(restarts),
        }
