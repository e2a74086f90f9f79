"""Nevergrad's NGOpt, the wizard that picks an optimiser for the problem, as a tuner (the ``hpo`` extra).

Each generation asks ``population`` candidates (``num_workers`` = the batch, so
NGOpt chooses among optimisers that allow that much parallelism), evaluates them
in one batch and tells their costs; non-finite costs are told as +inf. The box is
one bounded ``ng.p.Array``; its random state is seeded from the tuner's seed, and
the global RNGs (which some of NGOpt's members touch) are restored afterwards.

Compatibility: Nevergrad <= 1.0.12 calls ``float()`` on the one-element array a
scikit-learn model predicts, in its metamodel (``learn_on_k_best``), which NGOpt
runs at small budgets; numpy 2.4 refuses that conversion (upstream
facebookresearch/nevergrad#1612). :func:`metamodel_float_shim` fixes that one
call, and only while NGOpt runs: it gives the module ``nevergrad.optimization.
metamodel`` its own ``float`` that takes a one-element array as its element, and
removes it afterwards. It is applied only where the installed pair needs it
(:func:`shim_needed`); remove it when a Nevergrad release fixes the conversion
(the test ``test_ngopt_shim_is_still_needed`` then fails and says so).
"""

from __future__ import annotations

import builtins
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from tuners.contract.base import BudgetedObjective, PopulationTuner
from tuners.contract.rng import preserved_global_rngs

__all__ = ["NGOptTuner", "metamodel_float_shim", "require_nevergrad", "shim_needed"]

#: What NGOpt is told for a non-finite cost: finite (its metamodels rescale losses by their range), and worse
#: than any cost of this project (a diverged run costs ~10).
NON_FINITE_LOSS = 1e30


def require_nevergrad() -> None:
    """ImportError naming the ``hpo`` extra unless Nevergrad imports."""
    _nevergrad()


def _nevergrad():
    try:
        import nevergrad as ng
    except ImportError as exc:
        raise ImportError("the ngopt tuner needs Nevergrad: pip install -e '.[hpo]' (the hpo extra)") from exc
    return ng


def _element_float(value: Any = 0.0) -> float:
    """``float`` that also takes a one-element array (as numpy < 2 did)."""
    if isinstance(value, np.ndarray) and value.ndim > 0 and value.size == 1:
        value = value.reshape(())
    return builtins.float(value)


def shim_needed() -> bool:
    """Whether this Nevergrad's metamodel meets a numpy that refuses ``float()`` of a one-element array."""
    try:
        builtins.float(np.zeros(1))
    except TypeError:
        pass
    else:
        return False  # an older numpy: the conversion works as Nevergrad expects
    from nevergrad.optimization import metamodel

    return "float(model.predict(" in _source(metamodel.learn_on_k_best)


def _source(fn) -> str:
    import inspect

    try:
        return inspect.getsource(fn)
    except (OSError, TypeError):  # no source shipped: assume the old code
        return "float(model.predict("


@contextmanager
def metamodel_float_shim(enabled: bool | None = None) -> Iterator[None]:
    """Within the block, Nevergrad's metamodel module sees :func:`_element_float` as ``float`` (module docstring).

    ``enabled=None`` applies it only if :func:`shim_needed`; ``False`` never (to show the failure).
    """
    from nevergrad.optimization import metamodel

    apply = shim_needed() if enabled is None else enabled
    had = "float" in vars(metamodel)
    previous = vars(metamodel).get("float")
    if apply:
        metamodel.float = _element_float  # shadows the builtin in that module's globals only
    try:
        yield
    finally:
        if apply:
            if had:
                metamodel.float = previous
            else:
                del metamodel.float


@dataclass(frozen=True)
class NGOptOptions:
    """NGOpt's options: the points per batch (also NGOpt's ``num_workers``) and Nevergrad's optimizer, any name of
    ``ng.optimizers.registry`` (e.g. "NGOpt39" to pin a version of the wizard)."""

    population: int = 20
    optimizer: str = "NGOpt"


class NGOptTuner(PopulationTuner):
    """Nevergrad's ``NGOpt`` under the budget rule, ``population`` candidates per batch.

    Warm start: the rows of ``x0`` are suggested (``optimizer.suggest``), so they are
    the first candidates asked. Its options are :class:`NGOptOptions`.
    """

    name = "ngopt"
    Options = NGOptOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        if not isinstance(options["optimizer"], str):
            raise ValueError(
                f"option 'optimizer' must be a registered Nevergrad optimizer name, got {options['optimizer']!r}"
            )

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        ng = _nevergrad()
        name = self.options["optimizer"]
        if name not in ng.optimizers.registry:
            raise ValueError(f"unknown Nevergrad optimizer {name!r} (ng.optimizers.registry)")
        with preserved_global_rngs(), metamodel_float_shim(), warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)  # its metamodel's inner line searches overflow
            param = ng.p.Array(init=bounds.mean(axis=1), lower=bounds[:, 0], upper=bounds[:, 1])
            param.random_state.seed(int(self.rng.integers(2**31 - 1)))
            opt = ng.optimizers.registry[name](
                parametrization=param, budget=f.budget.budget, num_workers=self.population
            )
            for row in [] if f.x0 is None else f.x0:
                opt.suggest(np.asarray(row, dtype=float))
            generations = 0
            while f.remaining > 0:
                cands = [opt.ask() for _ in range(min(self.population, f.remaining))]
                x = np.clip(np.array([c.value for c in cands], dtype=float), bounds[:, 0], bounds[:, 1])
                for c, cost in zip(cands, f(x), strict=True):
                    opt.tell(c, float(cost) if np.isfinite(cost) else NON_FINITE_LOSS)
                generations += 1
            chosen = type(getattr(opt, "optim", opt)).__name__
        return {"generations": generations, "chosen": chosen}
