"""Grey wolf optimisers: classic GWO (Mirjalili et al. 2014) and the paper's IGWO (eq. 36).

Both share one loop (:class:`GWO`): the pack of ``population`` wolves is evaluated,
alpha, beta and delta are the three best solutions found so far, and every wolf
moves to the mean of three points drawn around them (eq. 30-35),

    A = 2 a r1 - a,  C = 2 r2,  D_l = |C X_l - X|,  X_l' = X_l - A D_l,
    X(t+1) = (X_alpha' + X_beta' + X_delta') / 3,

with the convergence factor a = 2 - 2 t / T (eq. 34) over the T iterations that the
budget allows (T = ceil(budget / population); the initial pack is iteration 0,
the last iteration is cut to fit), positions clamped to the bounds. They differ
only in how r1 and r2 are drawn.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from tuners.contract.base import BudgetedObjective, PopulationTuner, check_float_option, uniform_population

__all__ = ["GWO", "IGWO"]


class GWO(PopulationTuner):
    """Classic grey wolf optimiser, as Mirjalili, Mirjalili and Lewis, Adv. Eng. Softw. 69 (2014) 46-61.

    r1 and r2 are fresh uniform draws in [0, 1] for every wolf, dimension and
    leader. Alpha, beta and delta are the three best distinct solutions found so
    far, as the paper defines them (the authors' MATLAB code does not demote the
    old alpha to beta when a new alpha is found; we follow the paper's text).

    Warm start: the rows of ``x0`` are the first wolves of the initial pack.

    Its options are :class:`~tuners.contract.base.PopulationOptions`.
    """

    name = "gwo"

    def _coefficients(self, t: int, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        return self.rng.random(shape), self.rng.random(shape)

    def _minimize(self, f: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        n, d = self.population, bounds.shape[0]
        lo, hi = bounds[:, 0], bounds[:, 1]
        total = self.iterations(f.budget.budget, n)
        wolves = uniform_population(self.rng, bounds, n, f.x0)
        leaders = np.empty((0, d))
        leader_cost = np.empty(0)
        for t in range(total):
            cost = f(wolves)
            pool_x = np.vstack([leaders, wolves])
            pool_c = np.concatenate([leader_cost, cost])
            _, first = np.unique(pool_x, axis=0, return_index=True)
            keep = first[np.argsort(pool_c[first], kind="stable")][:3]
            leaders, leader_cost = pool_x[keep], pool_c[keep]
            if leaders.shape[0] < 3:  # fewer than three distinct wolves so far
                pad = 3 - leaders.shape[0]
                leaders = np.vstack([leaders, np.repeat(leaders[:1], pad, axis=0)])
                leader_cost = np.concatenate([leader_cost, np.repeat(leader_cost[:1], pad)])
            if f.remaining <= 0:
                break
            a = 2.0 - 2.0 * t / total
            r1, r2 = self._coefficients(t, (3, n, d))
            big_a = 2.0 * a * r1 - a
            big_c = 2.0 * r2
            dist = np.abs(big_c * leaders[:, None, :] - wolves[None, :, :])
            wolves = np.clip((leaders[:, None, :] - big_a * dist).mean(axis=0), lo, hi)
        return {"iterations": total}


@dataclass(frozen=True)
class IGWOOptions:
    """IGWO's options: the pack's size, one draw for r1 and r2 (eq. 36's r1 = r2) or two, and eq. 36's weights of
    the random and the adaptive parts of r."""

    population: int = 20
    shared_draw: bool = True
    random_weight: float = 0.835
    adaptive_weight: float = 0.165


class IGWO(GWO):
    """The paper's improved GWO (Hussein 2023, section 4, eq. 36).

    r1 = r2 = 0.835 rand(0, 1) + 0.165 exp(-t / N), with t the iteration and N the
    number of optimised parameters (the dimension d; 11 for the robot). Everything
    else is :class:`GWO`.

    Reading: eq. (36) writes r1 = r2, so by default one uniform draw per wolf,
    dimension and leader serves both (``shared_draw=True``); ``shared_draw=False``
    draws r1 and r2 independently, each by eq. (36). The text after eq. (36) calls
    the adaptive part "0.365 e^(-t/N)"; we take eq. (36)'s 0.165 (0.835 + 0.165 = 1
    keeps r in [0, 1]); both weights are options.

    This is not mealpy's ``IGWO`` (Kaveh and Zakian 2018) nor the I-GWO of
    Nadimi-Shahraki, Taghian and Mirjalili (Expert Syst. Appl. 166, 2021), which
    are different algorithms of the same name.

    Its options are :class:`IGWOOptions`.
    """

    name = "igwo"
    Options = IGWOOptions

    def _check_options(self, options: dict[str, Any]) -> None:
        super()._check_options(options)
        if not isinstance(options["shared_draw"], bool):
            raise ValueError(f"option 'shared_draw' must be True or False, got {options['shared_draw']!r}")
        check_float_option(options, "random_weight", 0.0, 1.0)
        check_float_option(options, "adaptive_weight", 0.0, 1.0)

    def _coefficients(self, t: int, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        dim = shape[-1]
        w_rand, w_adapt = self.options["random_weight"], self.options["adaptive_weight"]
        adaptive = w_adapt * np.exp(-t / dim)
        r1 = w_rand * self.rng.random(shape) + adaptive
        if self.options["shared_draw"]:
            return r1, r1
        return r1, w_rand * self.rng.random(shape) + adaptive
