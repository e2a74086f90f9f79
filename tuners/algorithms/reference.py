"""Reference optimisers from well-kept libraries, under the same budget rule as ours.

They keep the comparison honest: a metaheuristic that does not beat CMA-ES or
differential evolution at equal budget, or random search, says so.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import cma
import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from tuners.contract.base import (
    BudgetedObjective,
    PopulationTuner,
    check_float_option,
    check_int_option,
    uniform_population,
)
from tuners.contract.rng import preserved_global_rngs

__all__ = ["CMAES", "DifferentialEvolution", "RandomSearch", "SobolSearch"]


@dataclass(frozen=True)
class CMAESOptions:
    """CMA-ES's options: the population and the initial step size as a fraction of the box."""

    population: int = 20
    sigma0: float = 0.3


@dataclass(frozen=True)
class DEOptions:
    """DE's options: the population (at least 5), the dithered mutation factor's range and the crossover rate."""

    population: int = 20
    mutation: tuple[float, float] = (0.5, 1.0)
    recombination: float = 0.7


@dataclass(frozen=True)
class SobolOptions:
    """Sobol search's options: the points per batch (a power of 2 keeps the sequence balanced)."""

    population: int = 32


class CMAES(PopulationTuner):
    """CMA-ES (Hansen), from the ``cma`` package, in the box scaled to [0, 1]^d.

    Starts at a uniform random point with step size ``sigma0`` (0.3 of the box);
    cma's own bound handling keeps every candidate inside. When cma's stopping
    rules fire before the budget is spent, it restarts from a new random point.
    ``cma`` draws from numpy's global RNG, seeded from our seed; the caller's
    global state is restored afterwards.

    Warm start: the first restart's mean is the mean of the rows of ``x0`` (at
    most ``population``), with the same ``sigma0``, and the rows themselves are
    its first candidates (cma's ``inject``).

    Its options are :class:`CMAESOptions`.
    """

    name = "cma"

    Options = CMAESOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        check_int_option(options, "population", 2)
        check_float_option(options, "sigma0", 1e-6, 1.0)

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        lo, width = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
        d = bounds.shape[0]
        restarts = 0
        warm = None if f.x0 is None else (f.x0.mean(axis=0) - lo) / width
        with preserved_global_rngs():
            while f.remaining > 0:
                x0 = self.rng.random(d)
                if warm is not None:  # the first restart starts at the warm start's mean
                    x0, warm = warm, None
                opts = {
                    "bounds": [0.0, 1.0],
                    "popsize": self.population,
                    "seed": int(self.rng.integers(1, 2**31 - 1)),
                    "verbose": -9,
                }
                es = cma.CMAEvolutionStrategy(x0, self.options["sigma0"], opts)
                if restarts == 0 and f.x0 is not None:
                    es.inject(list((f.x0 - lo) / width), force=True)  # the warm start's rows: the first candidates
                while not es.stop() and f.remaining > 0:
                    z = np.clip(np.asarray(es.ask()), 0.0, 1.0)
                    cost = f(lo + z * width)
                    finite = np.isfinite(cost)
                    worst = cost[finite].max() if finite.any() else 1.0
                    es.tell(list(z), list(np.where(finite, cost, 10.0 * abs(worst) + 1.0)))
                restarts += 1
        return {"restarts": restarts - 1}


class DifferentialEvolution(PopulationTuner):
    """Differential evolution, ``scipy.optimize.differential_evolution`` (best1bin).

    The initial population is ``population`` uniform points from our seed (the
    rows of a warm start ``x0`` first); the
    population is evaluated as one batch per generation (``vectorized=True``,
    ``updating="deferred"``); no polishing (it would spend evaluations outside the
    budget rule's batches) and no convergence stop (``tol = 0``).

    Its options are :class:`DEOptions`.
    """

    name = "de"
    Options = DEOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        check_int_option(options, "population", 5)
        check_float_option(options, "recombination", 0.0, 1.0)
        m = options["mutation"]
        values = m if isinstance(m, (tuple, list)) else (m,)
        if len(values) not in (1, 2) or not all(isinstance(v, (int, float)) and 0 <= v <= 2 for v in values):
            raise ValueError(f"option 'mutation' must be a number or a pair in [0, 2], got {m!r}")

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        init = uniform_population(self.rng, bounds, self.population, f.x0)
        mutation = self.options["mutation"]
        differential_evolution(
            lambda x: f(np.asarray(x).T),
            bounds=[tuple(b) for b in bounds],
            init=init,
            maxiter=f.budget.budget,
            tol=0.0,
            atol=0.0,
            mutation=tuple(mutation) if isinstance(mutation, (list, tuple)) else mutation,
            recombination=self.options["recombination"],
            polish=False,
            vectorized=True,
            updating="deferred",
            rng=np.random.default_rng(int(self.rng.integers(2**63 - 1))),
        )
        return {}


class RandomSearch(PopulationTuner):
    """Uniform random search, in batches of ``population`` (20) points; ``x0`` rows first."""

    name = "random"

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        x0 = f.x0
        while f.remaining > 0:
            f(uniform_population(self.rng, bounds, self.population, x0))
            x0 = None
        return {}


class SobolSearch(PopulationTuner):
    """Scrambled Sobol' sequence (``scipy.stats.qmc.Sobol``), in batches of ``population`` (32); ``x0`` rows first."""

    name = "sobol"
    Options = SobolOptions

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        sampler = qmc.Sobol(bounds.shape[0], scramble=True, rng=self.rng)
        x0 = f.x0
        while f.remaining > 0:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # balance needs powers of 2; batches need not be
                z = sampler.random(self.population)
            x = qmc.scale(z, bounds[:, 0], bounds[:, 1])
            if x0 is not None:  # the warm start replaces the first points of the first batch
                x[: len(x0)] = x0
                x0 = None
            f(x)
        return {}
