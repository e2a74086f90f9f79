"""Particle swarm optimisation with the Clerc-Kennedy constriction."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from tuners.contract.base import BudgetedObjective, PopulationTuner, check_float_option, uniform_population

__all__ = ["PSO"]


@dataclass(frozen=True)
class PSOOptions:
    """PSO's options: the swarm's size, the constriction coefficients (Clerc and Kennedy 2002's 0.7298 and
    1.49618), and the largest velocity as a fraction of each dimension's width."""

    population: int = 20
    inertia: float = 0.7298
    cognitive: float = 1.49618
    social: float = 1.49618
    vmax_fraction: float = 0.5


class PSO(PopulationTuner):
    """Global-best PSO, Clerc and Kennedy, IEEE Trans. Evol. Comput. 6 (2002) 58-73.

    v <- w v + c1 r1 (p_best - x) + c2 r2 (g_best - x), x <- x + v, with the
    constriction defaults w = 0.7298, c1 = c2 = 1.49618 and fresh r1, r2 per
    particle and dimension.

    Velocity limit: each component is clamped to +-``vmax_fraction`` (0.5) of the
    box width. Boundary handling: positions are clamped to the bounds and the
    velocity component that hit a wall is set to zero ("absorbing walls").
    Initial velocities are uniform in +-0.1 box width. Warm start: the rows of
    ``x0`` are the first particles of the initial swarm.

    Its options are :class:`PSOOptions`.
    """

    name = "pso"
    Options = PSOOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        check_float_option(options, "inertia", 0.0, 2.0)
        check_float_option(options, "cognitive", 0.0, 10.0)
        check_float_option(options, "social", 0.0, 10.0)
        check_float_option(options, "vmax_fraction", 1e-6, 10.0)

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        o = self.options
        n, d = self.population, bounds.shape[0]
        lo, hi = bounds[:, 0], bounds[:, 1]
        width = hi - lo
        vmax = o["vmax_fraction"] * width
        x = uniform_population(self.rng, bounds, n, f.x0)
        v = (self.rng.random((n, d)) * 2.0 - 1.0) * 0.1 * width
        cost = f(x)
        p_best, p_cost = x.copy(), cost.copy()
        iterations = 1
        while f.remaining > 0:
            g_best = p_best[np.argmin(p_cost)]
            r1, r2 = self.rng.random((n, d)), self.rng.random((n, d))
            v = o["inertia"] * v + o["cognitive"] * r1 * (p_best - x) + o["social"] * r2 * (g_best - x)
            v = np.clip(v, -vmax, vmax)
            x = x + v
            hit = (x < lo) | (x > hi)
            x = np.clip(x, lo, hi)
            v[hit] = 0.0
            cost = f(x)
            better = cost < p_cost
            p_best[better], p_cost[better] = x[better], cost[better]
            iterations += 1
        return {"iterations": iterations}
