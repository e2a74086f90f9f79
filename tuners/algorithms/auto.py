"""``auto``: a portfolio that picks one tuner by the budget and the problem, from the project's own evidence.

A robot's owner should not have to read the study to choose a tuner. ``auto`` reads three facts of the
run it is given and hands the whole run to one registered tuner (:meth:`Tuner.run_on`, from the same
seed, so that its asks are the delegate's own):

1. **Exact gradients** (the objective's ``value_and_grad`` and its ``gradient_available``: a deterministic
   ``wmr_gym`` objective of a differentiable controller), up to :data:`LONG_RUN` episodes: ``gradient``
   (L-BFGS-B on exact gradients with restarts). The evidence: on the deterministic twin it leads every
   column at 20, 50 and 110 episodes (``docs/results/hardware/``); in the study it scores 0.000 on the
   four problems of the paper's box at 300 to 3,000 episodes (``docs/results/study/report.md``).
2. **No exact gradient, a short run** (the noisy twin, a robot, a plain function; at most
   :data:`BO_UP_TO` episodes): ``bo``, GP Bayesian optimisation, when the ``bo`` extra is installed. The
   evidence: on the noisy twin of the paper's box it leads every column at 110 episodes and is within 1 %
   of the best at 20; at 50, ``turbo`` (run after these rules were set) beats it by 3 % and 1.48 times.
   Its own compute grows with its points (a second a proposal near 110), which is why the range ends there.
3. **No exact gradient, a longer run, up to** :data:`LONG_RUN`: ``pso`` below :data:`DE_FROM` episodes
   (the best gradient-free method of the paper's box at 300), ``de`` from there (it leads the wide boxes
   at 1,000 and 3,000).
4. **Past** :data:`LONG_RUN` **episodes**: ``cma`` (0.000 on the paper's box at 10,000, and it leads the
   wide S-shape at 10,000 and 30,000; the gradient tuners were run to 3,000 only).

What no rule of the budget can see is the wide boxes' many minima, where ``gradient`` stalls (the
study's wide problems at 300 to 3,000): the misses are measured in ``docs/results/auto.md``.

``TunerResult.extra`` names the ``delegate`` and ``why``, beside the delegate's own outcomes.
``delegate_options`` passes options to a delegate by name (``{"bo": {"population": 16}}``). Where
``auto`` misses the winner of a cell, by how much, is measured in ``docs/results/auto.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tuners.contract.base import Tuner
from tuners.contract.budget import BudgetedObjective, BudgetExhausted
from tuners.contract.registry import available_tuners, make_tuner

__all__ = ["AutoTuner", "choose", "LONG_RUN", "BO_UP_TO", "DE_FROM"]

#: Past this budget ``cma`` runs (the study ran the gradient tuners to 3,000 episodes).
LONG_RUN = 3000
#: The largest budget ``bo`` is chosen for (the hardware regime: 10 x d for 11 gains, and BO's compute).
BO_UP_TO = 200
#: The budget from which ``de`` is chosen over ``pso`` when there is no exact gradient.
DE_FROM = 1000


def _have_bo() -> bool:
    if "bo" not in available_tuners():
        return False
    try:
        import botorch  # noqa: F401
    except ImportError:
        return False
    return True


def choose(budget: int, *, exact_gradient: bool, bo_installed: bool | None = None) -> tuple[str, str]:
    """The tuner ``auto`` runs for this budget, and why (module docstring)."""
    if budget > LONG_RUN:
        return "cma", f"budget {budget} > {LONG_RUN}"
    if exact_gradient:
        return "gradient", f"exact gradients, budget {budget} <= {LONG_RUN}"
    if budget <= BO_UP_TO:
        if _have_bo() if bo_installed is None else bo_installed:
            return "bo", f"no exact gradient, budget {budget} <= {BO_UP_TO}"
        return "pso", f"no exact gradient, budget {budget} <= {BO_UP_TO}, but the 'bo' extra is not installed"
    if budget < DE_FROM:
        return "pso", f"no exact gradient, budget {budget} < {DE_FROM}"
    return "de", f"no exact gradient, budget {budget} in [{DE_FROM}, {LONG_RUN}]"


@dataclass(frozen=True)
class AutoOptions:
    """The portfolio's one option: each delegate's own options, by the delegate's name."""

    delegate_options: dict = field(default_factory=dict)


class AutoTuner(Tuner):
    """The portfolio of the module docstring: one delegate per run, chosen by the budget and the gradient."""

    name = "auto"
    Options = AutoOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        given = options["delegate_options"]
        if not isinstance(given, dict) or not all(isinstance(v, dict) for v in given.values()):
            raise ValueError(f"option 'delegate_options' must map tuner names to option dicts, got {given!r}")
        unknown = sorted(set(given) - set(available_tuners()))
        if unknown:
            raise ValueError(f"delegate_options names unknown tuner(s) {unknown}; valid: {list(available_tuners())}")

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        name, why = choose(f.budget.budget, exact_gradient=f.exact_gradient)
        delegate = make_tuner(name, seed=self.seed, **self.options["delegate_options"].get(name, {}))
        try:
            extra = delegate.run_on(f, bounds)
        except BudgetExhausted:  # the delegate ran to the end of the budget
            extra = {}
        return {"delegate": name, "why": why, **extra}
