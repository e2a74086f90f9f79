"""Interchangeable tuners of batched objectives, one leaderboard, and the compare harness.

>>> from tuners import make_tuner, available_tuners
>>> available_tuners()  # metaheuristics, reference optimisers, RL agents, TPE, NGOpt, gradient tuners
('cma', 'de', 'difftune', 'gradient', 'gwo', 'igwo', 'ngopt', 'optuna_cmaes', 'ppo', 'pso', 'random', 'sac',
 'sobol', 'td3', 'tpe')
>>> result = make_tuner("igwo", seed=0).minimize(objective, bounds, budget=600)

Names are case-insensitive (``make_tuner("IGWO")``); a misspelt one is refused with the closest names.

Every tuner maps ``objective(X (n, d)) -> (n,)`` costs over ``bounds (d, 2)`` within
``budget`` evaluations; see :class:`tuners.contract.base.Tuner`.
"""

from tuners.algorithms.gradient import DiffTuneTuner, LBFGSBTuner
from tuners.algorithms.gwo import GWO, IGWO
from tuners.algorithms.pso import PSO
from tuners.algorithms.reference import CMAES, DifferentialEvolution, RandomSearch, SobolSearch
from tuners.contract.base import BudgetExhausted, PopulationTuner, Tuner, TunerResult
from tuners.contract.registry import available_tuners, make_tuner, register_tuner, tuner_class

__all__ = [
    "Tuner",
    "PopulationTuner",
    "TunerResult",
    "BudgetExhausted",
    "make_tuner",
    "available_tuners",
    "register_tuner",
    "tuner_class",
]


def _ppo(seed: int = 0, **options) -> Tuner:
    # imported on first use: stable-baselines3 and torch are the optional `rl` extra
    from tuners.algorithms.ppo import PPOTuner

    return PPOTuner(seed=seed, **options)


def _sac(seed: int = 0, **options) -> Tuner:
    from tuners.algorithms.offpolicy import SACTuner

    return SACTuner(seed=seed, **options)


def _td3(seed: int = 0, **options) -> Tuner:
    from tuners.algorithms.offpolicy import TD3Tuner

    return TD3Tuner(seed=seed, **options)


def _tpe(seed: int = 0, **options) -> Tuner:
    # imported on first use: Optuna is the optional `hpo` extra
    from tuners.algorithms.optuna_samplers import TPETuner

    return TPETuner(seed=seed, **options)


def _ngopt(seed: int = 0, **options) -> Tuner:
    # Nevergrad is the optional `hpo` extra: its absence is an ImportError naming the extra, at build time
    from tuners.algorithms.ngopt import NGOptTuner, require_nevergrad

    require_nevergrad()
    return NGOptTuner(seed=seed, **options)


def _optuna_cmaes(seed: int = 0, **options) -> Tuner:
    from tuners.algorithms.optuna_samplers import OptunaCmaEsTuner

    return OptunaCmaEsTuner(seed=seed, **options)


for _cls in (IGWO, GWO, PSO, CMAES, DifferentialEvolution, RandomSearch, SobolSearch, LBFGSBTuner, DiffTuneTuner):
    register_tuner(_cls.name, _cls)
register_tuner("ppo", _ppo)
register_tuner("sac", _sac)
register_tuner("td3", _td3)
register_tuner("tpe", _tpe)
register_tuner("optuna_cmaes", _optuna_cmaes)
register_tuner("ngopt", _ngopt)
