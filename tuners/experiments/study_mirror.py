"""The study's mirror test: a tuner on a problem and on its mirror image (``python tools/mirror_test.py``).

The mirror image of a problem f on the box [lo, hi] is f(lo + hi - x): the same landscape
with every coordinate reversed, its optimum at the reflected point. A tuner whose moves do
not depend on where the coordinates' origin lies (or on which wall is "low") ends at the
same costs on both, up to its seeds' spread. Grey wolves do not: their step
D = |C X_leader - X| scales the leader's absolute position by C in [0, 2], which pulls the
pack towards x = 0 (Niu et al., "The defect of the Grey Wolf optimization algorithm and its
verification method", Knowledge-Based Systems 171, 2019). In the paper's box x = 0 is the
lower corner (every lower bound is 0 or 0.1); in the unit box of a log-scaled problem it
is the lower corner too.

Problems: ``sphere`` (log10 of the squared distance to 0.2 in [0, 1]^11, so its mirror's
optimum is at 0.8), the paper's S-shape, and the wide S-shape (log-scaled, under the 60 N
limit; its fitness by Deb's rules), each in the coordinates the study's tuners see
(:func:`wmr_gym.search_space.search_view`). The same seeds on both sides; per (problem,
method): the median final cost of each side, the decades between them (mirror minus
original: positive means the original, whose optimum lies nearer the origin, is easier),
and the two-sided Mann-Whitney p-value.
"""

from __future__ import annotations

import numpy as np

from tuners.analysis.statistics import mann_whitney
from tuners.contract.registry import make_tuner
from tuners.experiments.study import PRESETS, StudyCell, study_objective
from tuners.experiments.study_settings import settings_of
from wmr_gym.search_space import search_view

__all__ = ["PROBLEMS", "METHODS", "Mirrored", "sphere", "target", "final_costs", "markdown"]

PROBLEMS = ("sphere", "s_shape", "wide_s_shape")
METHODS = ("igwo", "gwo", "pso", "cma", "de", "ngopt", "random", "gradient")
SPHERE_DIM, SPHERE_CENTRE = 11, 0.2


class Mirrored:
    """``f(lo + hi - x)`` on the box ``bounds``; its gradient too when ``f`` has one."""

    def __init__(self, f, bounds) -> None:
        self.f, self.bounds = f, np.asarray(bounds, dtype=float)
        self.flip = self.bounds[:, 0] + self.bounds[:, 1]
        if hasattr(f, "value_and_grad"):
            self.value_and_grad = self._value_and_grad

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.f(self.flip - np.asarray(x, dtype=float))

    def _value_and_grad(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cost, grad = self.f.value_and_grad(self.flip - np.asarray(x, dtype=float))
        return cost, -grad


def sphere(x: np.ndarray) -> np.ndarray:
    """log10 of the squared distance to SPHERE_CENTRE (a floor at 1e-12)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    return np.log10(1e-12 + ((x - SPHERE_CENTRE) ** 2).sum(axis=1))


def target(problem: str):
    """(f, bounds) of ``problem`` in the coordinates the study's tuners see."""
    if problem == "sphere":
        return sphere, np.tile([0.0, 1.0], (SPHERE_DIM, 1))
    preset = PRESETS["full"]
    cell = StudyCell("random", problem, 0, 1000, {}, preset.robust_k, preset.test_k)
    view = search_view(study_objective(cell))
    return view.target, view.bounds


def final_costs(method: str, problem: str, budget: int, seeds: int) -> tuple[list[float], list[float]]:
    """The final costs of ``seeds`` runs on the problem and on its mirror image."""
    f, bounds = target(problem)
    sides: tuple[list[float], list[float]] = ([], [])
    for side, g in zip(sides, (f, Mirrored(f, bounds)), strict=True):
        for seed in range(seeds):
            tuner = make_tuner(method, seed=seed, **settings_of(method, True))
            side.append(float(tuner.minimize(g, bounds, budget).best_cost))
    return sides


def markdown(table, budget: int, seeds: int) -> str:
    lines = [
        f"{seeds} seeds x {budget:,} evaluations a side, the study's frozen settings "
        "(`python tools/mirror_test.py`); costs are the problem's own (the sphere's in decades).",
        "",
        "| problem | method | median, original | median, mirror | decades, mirror - original | p (Mann-Whitney) |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for problem, method, orig, mirror in table:
        a, b = np.median(orig), np.median(mirror)
        gap = (b - a) if problem == "sphere" else np.log10(b / a)
        lines.append(f"| {problem} | {method} | {a:.4g} | {b:.4g} | {gap:+.2f} | {mann_whitney(orig, mirror):.3g} |")
    return "\n".join(lines) + "\n"
