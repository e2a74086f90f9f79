"""Limits on what a run may demand of the robot, and how tuners see a violation
(docs/design.md#constraints-and-pareto-fronts).

A constraint bounds one per-run metric of :class:`wmr_gym.SimResult` (the peak
wheel torque, say): ``{"peak_torque": 10.0}`` asks for ``peak_torque <= 10 N m``.
The violation of a run is relative, ``max(0, metric / limit - 1)`` (0.1: 10 %
over), so limits in N m and N add up; the total violation is their sum.

Tuners minimise one number per run, the *fitness*. Two ways to make it:

* ``"feasibility"`` (the default; Deb, CMAME 186 (2000) 311-338): a feasible run
  beats every infeasible one, and among infeasible runs the smaller total
  violation wins. Written as one number: the cost if feasible, else
  ``ceiling + violation``, where ``ceiling`` bounds every cost
  (``2 * SimConfig.worst_tracking_cost``, the divergence penalty's maximum). Every
  tuner that compares or ranks costs (all the registered ones) therefore applies
  Deb's rules with no change to its code.
* ``"penalty"``: a static multiplicative penalty,
  ``cost * (1 + penalty_weight * violation)``; the default weight 10 doubles the
  cost of a run 10 % over its limit. Scale-free (tasks' costs differ by decades)
  but soft: the best run may sit slightly over a limit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from wmr_gym.simulator import SimResult

__all__ = ["CONSTRAINT_METRICS", "HANDLINGS", "Assessment", "Constraints", "assess_result", "make_constraints"]

#: The metrics a constraint may bound: per-run fields of SimResult (units: N m, N, m/s, rad/s, (N or N m)^2).
CONSTRAINT_METRICS: tuple[str, ...] = ("peak_torque", "peak_force", "peak_speed", "peak_turn_rate", "effort")
#: How tuners see a violation (module docstring).
HANDLINGS: tuple[str, ...] = ("feasibility", "penalty")


@dataclass(frozen=True)
class Constraints:
    """Upper limits on per-run metrics, and how a violation enters the fitness.

    Attributes
    ----------
    limits : tuple of (metric, limit) pairs
        Each metric one of :data:`CONSTRAINT_METRICS`, once; each limit finite and > 0.
    handling : str
        ``"feasibility"`` (Deb's rules) or ``"penalty"`` (module docstring).
    penalty_weight : float
        The penalty's weight (> 0); used by ``"penalty"`` only.
    """

    limits: tuple[tuple[str, float], ...]
    handling: str = "feasibility"
    penalty_weight: float = 10.0

    def __post_init__(self) -> None:
        names = [str(name) for name, _ in self.limits]
        if not names:
            raise ValueError("give at least one constraint, e.g. {'peak_torque': 10.0}")
        bad = [n for n in names if n not in CONSTRAINT_METRICS]
        if bad:
            raise ValueError(f"unknown constraint metric(s) {bad}; valid: {list(CONSTRAINT_METRICS)}")
        if len(set(names)) != len(names):
            raise ValueError(f"a metric is constrained twice: {names}")
        pairs = tuple((name, _check_limit(name, limit)) for name, (_, limit) in zip(names, self.limits, strict=True))
        if self.handling not in HANDLINGS:
            raise ValueError(f"unknown constraint handling {self.handling!r}; valid: {list(HANDLINGS)}")
        if not (math.isfinite(self.penalty_weight) and self.penalty_weight > 0):
            raise ValueError(f"penalty_weight must be finite and > 0, got {self.penalty_weight!r}")
        object.__setattr__(self, "limits", pairs)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.limits)

    def as_dict(self) -> dict:
        """The JSON form: ``{"limits": {metric: limit}, "handling": ..., "penalty_weight": ...}``."""
        return {"limits": dict(self.limits), "handling": self.handling, "penalty_weight": self.penalty_weight}

    def violations(self, result: SimResult) -> np.ndarray:
        """Relative violations (n, m), columns in the order of ``limits``; 0 where a limit holds."""
        cols = [getattr(result, name) / limit - 1.0 for name, limit in self.limits]
        v = np.maximum(np.stack(cols, axis=1), 0.0)
        return np.where(np.isfinite(v), v, np.finfo(float).max / 4)  # an inf metric is violated hugely, not NaN

    def fitness(self, cost: np.ndarray, violation: np.ndarray, ceiling: float) -> np.ndarray:
        """What tuners minimise, from costs (n,) and total violations (n,) (module docstring)."""
        if self.handling == "feasibility":
            return np.where(violation > 0, ceiling + violation, cost)
        return cost * (1.0 + self.penalty_weight * violation)


@dataclass(frozen=True)
class Assessment:
    """A batch of runs judged against constraints: :meth:`wmr_gym.Objective.assess`.

    cost (n,) tracking cost; violations (n, m) relative, columns ``names``;
    fitness (n,) what the tuners minimise; result the runs' :class:`SimResult`.
    """

    cost: np.ndarray
    violations: np.ndarray
    fitness: np.ndarray
    names: tuple[str, ...]
    result: SimResult

    @property
    def violation(self) -> np.ndarray:
        """Total violation per run (n,)."""
        return self.violations.sum(axis=1)

    @property
    def feasible(self) -> np.ndarray:
        return self.violation == 0.0

    def violation_dict(self, i: int) -> dict[str, float]:
        return {name: float(self.violations[i, j]) for j, name in enumerate(self.names)}


def assess_result(result: SimResult, constraints: Constraints | None, worst_cost: float) -> Assessment:
    """``result`` judged against ``constraints``; ``worst_cost`` is SimConfig.worst_tracking_cost."""
    if constraints is None:
        return Assessment(result.cost, np.zeros((len(result), 0)), result.cost, (), result)
    v = constraints.violations(result)
    fitness = constraints.fitness(result.cost, v.sum(axis=1), 2.0 * worst_cost)
    return Assessment(result.cost, v, fitness, constraints.names, result)


def make_constraints(spec) -> Constraints | None:
    """``None``, a :class:`Constraints`, ``{metric: limit}`` or the JSON form of :meth:`Constraints.as_dict`."""
    if spec is None or isinstance(spec, Constraints):
        return spec
    if not isinstance(spec, Mapping):
        raise ValueError(f"constraints must be a dict {{metric: limit}}, got {type(spec).__name__}")
    if "limits" in spec:
        extra = set(spec) - {"limits", "handling", "penalty_weight"}
        if extra:
            raise ValueError(f"unknown constraints field(s) {sorted(extra)}; valid: limits, handling, penalty_weight")
        options = {k: v for k, v in spec.items() if k != "limits"}
        return Constraints(tuple(dict(spec["limits"]).items()), **options)
    return Constraints(tuple(spec.items()))


def _check_limit(name, limit) -> float:
    try:
        value = float(limit)
    except (TypeError, ValueError):
        raise ValueError(f"the limit of {name!r} must be a number, got {limit!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"the limit of {name!r} must be finite and > 0, got {limit!r}")
    return value
