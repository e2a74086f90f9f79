"""Interchangeable tuners of batched objectives, one leaderboard, and the compare harness.

>>> from tuners import make_tuner, available_tuners
>>> available_tuners()  # metaheuristics, reference optimisers, RL agents, TPE, NGOpt, gradient tuners
('cma', 'de', 'difftune', 'gradient', 'gwo', 'igwo', 'ngopt', 'optuna_cmaes', 'ppo', 'pso', 'random', 'sac',
 'sobol', 'td3', 'tpe')
>>> result = make_tuner("igwo", seed=0).minimize(objective, bounds, budget=600)

Names are case-insensitive (``make_tuner("IGWO")``); a misspelt one is refused with the closest names.

Every tuner maps ``objective(X (n, d)) -> (n,)`` costs over ``bounds (d, 2)`` within
``budget`` evaluations; see :class:`tuners.contract.base.Tuner`.

This package's root is its public API: users import from here (``from tuners import read_rows``), never from the
rooms below, whose paths may move (docs/architecture.md, "The rooms and their rules"). The tuners and their
contract load with the package; the names of the harness, the analysis and the reporting (:data:`LAZY`) load on
first use, so that ``import tuners`` stays light and the root imports no room above the algorithms.
"""

from tuners.algorithms.auto import AutoTuner
from tuners.algorithms.gradient import DiffTuneTuner, LBFGSBTuner
from tuners.algorithms.gwo import GWO, IGWO
from tuners.algorithms.pso import PSO
from tuners.algorithms.reference import CMAES, DifferentialEvolution, RandomSearch, SobolSearch
from tuners.contract.base import BudgetExhausted, PopulationTuner, Tuner, TunerResult
from tuners.contract.checkpoint import load as load_checkpoint
from tuners.contract.checkpoint import save as save_checkpoint
from tuners.contract.conformance import CHECKS as CONFORMANCE_CHECKS
from tuners.contract.registry import available_tuners, make_tuner, register_tuner, resolve_tuner, tuner_class

__all__ = [
    "Tuner",
    "PopulationTuner",
    "TunerResult",
    "BudgetExhausted",
    "make_tuner",
    "available_tuners",
    "register_tuner",
    "resolve_tuner",
    "tuner_class",
    "save_checkpoint",
    "load_checkpoint",
    "CONFORMANCE_CHECKS",
    "IGWO",
    "GWO",
    "PSO",
    "CMAES",
    "DifferentialEvolution",
    "RandomSearch",
    "SobolSearch",
    "LBFGSBTuner",
    "DiffTuneTuner",
]

#: Public names that load on first use: name -> (module, attribute).
LAZY: dict[str, tuple[str, str]] = {
    "read_rows": ("tuners.harness.store", "read_rows"),
    "read_cells": ("tuners.harness.committed_cells", "read_cells"),
    "LeaderboardRow": ("tuners.harness.rows", "LeaderboardRow"),
    "summarise": ("tuners.analysis.summary", "summarise"),
    "to_markdown": ("tuners.reporting.summary", "to_markdown"),
    "SB3VecEnvAdapter": ("tuners.algorithms.one_step_env", "SB3VecEnvAdapter"),
    "ShapedReward": ("tuners.algorithms.rewards", "ShapedReward"),
    "CellSpec": ("tuners.harness.cells", "CellSpec"),
    "run_cell": ("tuners.harness.cells", "run_cell"),
    "Experiment": ("tuners.harness.experiment", "Experiment"),
    "run_experiment_main": ("tuners.harness.experiment", "main"),
    "tune": ("tuners.experiments.tune", "tune"),
}
__all__ += list(LAZY)


def __getattr__(name: str):
    if name in LAZY:
        import importlib

        module, attribute = LAZY[name]
        value = getattr(importlib.import_module(module), attribute)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tuners' has no attribute {name!r}")


def _extra(name: str, extra: str, module: str, cls: str):
    """A factory of the tuner ``cls`` of ``module``, imported on first use; a missing ``extra`` is an ImportError
    that names it (the command lines then leave the tuner out, or refuse it, with that one line)."""

    def build(seed: int = 0, **options) -> Tuner:
        import importlib

        try:
            tuner_type = getattr(importlib.import_module(module), cls)
        except ImportError as exc:
            raise ImportError(
                f"the {name} tuner needs the '{extra}' extra: pip install -e '.[{extra}]' ({exc})"
            ) from exc
        return tuner_type(seed=seed, **options)

    return build


def _ngopt(seed: int = 0, **options) -> Tuner:
    # Nevergrad is the optional `hpo` extra: its absence is an ImportError naming the extra, at build time
    from tuners.algorithms.ngopt import NGOptTuner, require_nevergrad

    require_nevergrad()
    return NGOptTuner(seed=seed, **options)


for _cls in (IGWO, GWO, PSO, CMAES, DifferentialEvolution, RandomSearch, SobolSearch, LBFGSBTuner, DiffTuneTuner):
    register_tuner(_cls.name, _cls)
register_tuner("bo", _extra("bo", "bo", "tuners.algorithms.bo", "BayesianOptimization"))
register_tuner("turbo", _extra("turbo", "bo", "tuners.algorithms.turbo", "TrustRegionBO"))
register_tuner("ppo", _extra("ppo", "rl", "tuners.algorithms.ppo", "PPOTuner"))
register_tuner("sac", _extra("sac", "rl", "tuners.algorithms.offpolicy", "SACTuner"))
register_tuner("td3", _extra("td3", "rl", "tuners.algorithms.offpolicy", "TD3Tuner"))
register_tuner("tpe", _extra("tpe", "hpo", "tuners.algorithms.optuna_samplers", "TPETuner"))
register_tuner("optuna_cmaes", _extra("optuna_cmaes", "hpo", "tuners.algorithms.optuna_samplers", "OptunaCmaEsTuner"))
register_tuner("ngopt", _ngopt)
register_tuner("auto", AutoTuner)
