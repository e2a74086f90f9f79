"""Optuna's samplers as tuners, through ``study.ask`` / ``study.tell`` in batches (the ``hpo`` extra).

``tpe`` is Optuna's TPESampler and ``optuna_cmaes`` its CmaEsSampler: what a
practitioner would reach for instead of a metaheuristic. Each generation asks
``population`` trials at once (the batch the simulator evaluates together),
tells their costs, and goes on until the budget is spent; the search space is the
box, one ``FloatDistribution`` per coordinate. Non-finite costs are told as +inf
(the worst). The sampler is seeded from the tuner's seed; Optuna's log output is
quietened while the tuner runs and restored afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from tuners.contract.base import BudgetedObjective, PopulationTuner, check_int_option
from tuners.contract.rng import preserved_global_rngs

__all__ = ["OptunaTuner", "TPETuner", "OptunaCmaEsTuner"]


def _optuna():
    try:
        import optuna
    except ImportError as exc:  # pragma: no cover - the extra is missing
        raise ImportError(
            "the tpe and optuna_cmaes tuners need the 'hpo' extra (Optuna): pip install -e '.[hpo]'"
        ) from exc
    return optuna


class OptunaTuner(PopulationTuner):
    """An Optuna sampler under the budget rule; subclasses name the sampler (:meth:`_sampler`).

    Warm start: the rows of ``x0`` are enqueued (``study.enqueue_trial``), so they
    are the first trials of the first batch.
    """

    def __init__(self, seed: int = 0, **options: Any) -> None:
        _optuna()  # a missing extra is said when the tuner is built, not when its run starts
        super().__init__(seed=seed, **options)

    def _sampler(self, optuna, seed: int):
        raise NotImplementedError

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        optuna = _optuna()
        d = bounds.shape[0]
        names = [f"x{i}" for i in range(d)]
        space = {
            n: optuna.distributions.FloatDistribution(float(lo), float(hi))
            for n, (lo, hi) in zip(names, bounds, strict=True)
        }
        verbosity = optuna.logging.get_verbosity()
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        try:
            with preserved_global_rngs():
                study = optuna.create_study(sampler=self._sampler(optuna, int(self.rng.integers(2**31 - 1))))
                for row in [] if f.x0 is None else f.x0:
                    study.enqueue_trial(dict(zip(names, map(float, row), strict=True)))
                generations = 0
                while f.remaining > 0:
                    trials = [study.ask(space) for _ in range(min(self.population, f.remaining))]
                    x = np.array([[t.params[n] for n in names] for t in trials])
                    for t, c in zip(trials, f(np.clip(x, bounds[:, 0], bounds[:, 1])), strict=True):
                        study.tell(t, float(c))
                    generations += 1
        finally:
            optuna.logging.set_verbosity(verbosity)
        return {"generations": generations}


@dataclass(frozen=True)
class TPEOptions:
    """TPE's options: the trials asked per batch, Optuna's random trials before TPE and the multivariate TPE
    (Optuna's defaults)."""

    population: int = 20
    n_startup_trials: int = 10
    multivariate: bool = False


class TPETuner(OptunaTuner):
    """Optuna's tree-structured Parzen estimator (``TPESampler``), batched with the constant liar.

    TPE's own computation grows with the trials told: about 28 s of tuner time per
    1,000 trials in 11 dimensions on this project's machine (IGWO: 0.01 s).

    Its options are :class:`TPEOptions`.
    """

    name = "tpe"
    Options = TPEOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        check_int_option(options, "n_startup_trials", 0)
        if not isinstance(options["multivariate"], bool):
            raise ValueError(f"option 'multivariate' must be True or False, got {options['multivariate']!r}")

    def _sampler(self, optuna, seed: int):
        o = self.options
        return optuna.samplers.TPESampler(
            seed=seed, n_startup_trials=o["n_startup_trials"], multivariate=o["multivariate"], constant_liar=True
        )


class OptunaCmaEsTuner(OptunaTuner):
    """Optuna's CMA-ES sampler (``CmaEsSampler``, on the ``cmaes`` package), one generation per batch.

    Optuna infers the sampler's search space from completed trials, so the first
    batch is sampled at random (Optuna's independent sampler); CMA-ES runs from the
    second batch on.

    Its options are :class:`~tuners.contract.base.PopulationOptions` (the CMA-ES population is the batch).
    """

    name = "optuna_cmaes"

    def _check_options(self, options: dict[str, Any]) -> None:
        check_int_option(options, "population", 2)

    def _sampler(self, optuna, seed: int):
        return optuna.samplers.CmaEsSampler(
            seed=seed, popsize=self.population, n_startup_trials=0, warn_independent_sampling=False
        )
