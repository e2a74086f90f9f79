"""Where tuners search: a box of physical parameters, each on a linear or a log scale.

Gains and weights that span decades (an LQR weight over [1e-3, 1e3], say) are
searched on a log scale: the unit interval is mapped *log-affinely* onto
``[lo, hi]``, ``x = lo * (hi / lo) ** u``, so that every decade gets the same
share of the box. Linear parameters keep the affine map ``x = lo + u (hi - lo)``.

A problem whose box is all linear is searched in its physical coordinates, as
it always was: :func:`search_view` hands tuners the objective itself and its
physical bounds, so every stored result of such a problem is unchanged. A
problem with a log-scale parameter is searched in the unit box: the view maps
each point to physical parameters before simulating, and the harness maps the
best point back (:meth:`SearchView.to_physical`), so rows and ``info`` keep
physical values. The env's action ``a in [-1, 1]`` is ``u = (a + 1) / 2``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["SearchSpace", "SearchView", "make_search_space", "search_view"]


@dataclass(frozen=True, eq=False)
class SearchSpace:
    """A box (k, 2) of physical bounds and a log-scale flag per parameter (names for messages)."""

    bounds: np.ndarray
    log: np.ndarray
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        b = np.array(self.bounds, dtype=float)
        log = np.array(self.log, dtype=bool).reshape(-1)
        if b.ndim != 2 or b.shape[1] != 2 or log.shape != (b.shape[0],) or len(self.names) != b.shape[0]:
            raise ValueError(f"a search space needs (k, 2) bounds, k log flags and k names; got {b.shape}, {log.shape}")
        bad = [f"{n} (lower bound {b[i, 0]:g})" for i, n in enumerate(self.names) if log[i] and not b[i, 0] > 0]
        if bad:
            raise ValueError(f"a log-scale parameter needs a lower bound > 0: {', '.join(bad)}")
        b.setflags(write=False)
        log.setflags(write=False)
        object.__setattr__(self, "bounds", b)
        object.__setattr__(self, "log", log)
        # what every action's map reads, made once (an env step maps one action): the same bits as made each time
        object.__setattr__(self, "_any_log", bool(log.any()))
        object.__setattr__(self, "_lo", b[:, 0])
        object.__setattr__(self, "_span", b[:, 1] - b[:, 0])

    @property
    def dim(self) -> int:
        return self.bounds.shape[0]

    @property
    def any_log(self) -> bool:
        return self._any_log

    def from_unit(self, u) -> np.ndarray:
        """Physical parameters of unit-box points (..., k)."""
        u = np.asarray(u, dtype=float)
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        linear = lo + u * (hi - lo)
        if not self.any_log:
            return linear
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # masked out where linear
            logged = lo * (hi / lo) ** u
        return np.where(self.log, logged, linear)

    def to_unit(self, x) -> np.ndarray:
        """Unit-box coordinates of physical parameters (..., k); the inverse of :meth:`from_unit`."""
        x = np.asarray(x, dtype=float)
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        linear = (x - lo) / (hi - lo)
        if not self.any_log:
            return linear
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # masked out where linear
            logged = np.log(x / lo) / np.log(hi / lo)
        return np.where(self.log, logged, linear)

    def from_action(self, a) -> np.ndarray:
        """Physical parameters of actions in [-1, 1] (SB3's convention); affine where linear."""
        a = np.asarray(a, dtype=float)
        if not self._any_log:  # the historical formula, kept so that linear boxes give the same bits
            return self._lo + 0.5 * (a + 1.0) * self._span
        return self.from_unit(0.5 * (a + 1.0))

    def to_action(self, x) -> np.ndarray:
        """Actions in [-1, 1] of physical parameters; the inverse of :meth:`from_action`."""
        return 2.0 * self.to_unit(x) - 1.0

    def unit_jacobian(self, x) -> np.ndarray:
        """d x / d u at physical points x (..., k) (diagonal): ``hi - lo``, or ``x log(hi / lo)`` on a log scale.

        A gradient in physical coordinates times this is the gradient in the unit box (the chain rule).
        """
        x = np.asarray(x, dtype=float)
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        linear = np.broadcast_to(hi - lo, x.shape)
        if not self.any_log:
            return np.array(linear)
        with np.errstate(divide="ignore", invalid="ignore"):
            logged = x * np.log(hi / lo)
        return np.where(self.log, logged, linear)


def make_search_space(names: Sequence[str], bounds, log_scale=None) -> SearchSpace:
    """A :class:`SearchSpace` from names, (k, 2) bounds and ``log_scale``: None, k bools, or parameter names."""
    names = tuple(names)
    if log_scale is None:
        log = np.zeros(len(names), dtype=bool)
    else:
        items = list(log_scale)
        if all(isinstance(v, str) for v in items):  # names (an empty tuple: none)
            unknown = [v for v in items if v not in names]
            if unknown:
                raise ValueError(f"log_scale names unknown parameter(s) {unknown}; valid: {list(names)}")
            log = np.array([n in items for n in names])
        elif len(items) == len(names) and all(isinstance(v, (bool, np.bool_)) for v in items):
            log = np.array(items, dtype=bool)
        else:
            raise ValueError(f"log_scale must be parameter names or {len(names)} bools, got {log_scale!r}")
    return SearchSpace(np.asarray(bounds, dtype=float), log, names)


class SearchView:
    """An objective as tuners see it: ``target(X)`` over ``bounds``, with the maps to and from physical.

    For an all-linear space the target *is* the objective and the bounds are
    physical (nothing changes); otherwise the target takes unit-box points.
    """

    def __init__(self, objective: Callable[[np.ndarray], np.ndarray], space: SearchSpace) -> None:
        self.objective = objective
        self.space = space
        self.unit = space.any_log
        self.bounds = np.tile([0.0, 1.0], (space.dim, 1)) if self.unit else np.array(space.bounds)
        self.target = UnitTarget(self) if self.unit else objective

    def to_physical(self, x) -> np.ndarray:
        """Physical parameters of points in the tuner's coordinates."""
        if not self.unit:
            return np.asarray(x, dtype=float)
        return self.space.from_unit(np.clip(np.asarray(x, dtype=float), 0.0, 1.0))

    def to_search(self, x) -> np.ndarray:
        """The tuner's coordinates of physical parameters (a warm start, say)."""
        return self.space.to_unit(x) if self.unit else np.asarray(x, dtype=float)


class UnitTarget:
    """The objective on the unit box of a log-scaled space: ``target(U)``, and ``value_and_grad(U)`` by the chain
    rule (``d/du = d/dx * dx/du``, :meth:`SearchSpace.unit_jacobian`) when the objective has one."""

    def __init__(self, view: SearchView) -> None:
        self.view = view

    def __call__(self, u: np.ndarray) -> np.ndarray:
        return self.view.objective(self.view.to_physical(u))

    def value_and_grad(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        inner = getattr(self.view.objective, "value_and_grad", None)
        if inner is None:
            raise ValueError(f"{type(self.view.objective).__name__} offers no gradient")
        x = self.view.to_physical(u)
        cost, grad = inner(x)
        return cost, grad * self.view.space.unit_jacobian(x)


def search_view(objective) -> SearchView:
    """The :class:`SearchView` of an objective with a ``space`` (a wmr_gym objective), or of one with ``bounds``."""
    space = getattr(objective, "space", None)
    if space is None:
        b = np.asarray(objective.bounds, dtype=float)
        space = SearchSpace(b, np.zeros(b.shape[0], dtype=bool), tuple(f"x{i}" for i in range(b.shape[0])))
    return SearchView(objective, space)
