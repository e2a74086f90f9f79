"""The tuner interface, its result, and the one budget boundary every tuner goes through.

A tuner minimises a batched objective: ``objective(X)`` maps an (n, d) array of
points to n costs (lower is better). :meth:`Tuner.minimize` wraps the objective in
a :class:`BudgetedObjective` before the algorithm sees it, so the budget is
enforced in one place for all tuners, not trusted to each algorithm:

* every evaluated row counts, the initial population included;
* a call that asks for more rows than remain evaluates only the rows that fit
  (the last iteration is cut) and further calls raise :class:`BudgetExhausted`,
  which :meth:`Tuner.minimize` catches: ``evaluations <= budget`` always;
* non-finite costs (NaN, inf) are replaced by +inf, the worst value, so they
  never propagate into an algorithm's arithmetic;
* every evaluated point must lie inside the bounds (a tuner that leaves them is
  a bug, and raises).
"""

from __future__ import annotations

import types
import typing
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from tuners.contract.budget import BudgetedObjective, BudgetExhausted, EvaluationBudget, Objective
from tuners.contract.session import Session

__all__ = [
    "Tuner",
    "PopulationTuner",
    "TunerResult",
    "EvaluationBudget",
    "BudgetedObjective",
    "BudgetExhausted",
    "check_problem",
    "uniform_population",
]


def check_problem(bounds, budget) -> np.ndarray:
    """Validate bounds (d, 2) (finite, lower < upper) and the budget; return the bounds."""
    b = np.array(bounds, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise ValueError(f"bounds must have shape (d, 2), got {b.shape}")
    if not np.all(np.isfinite(b)) or np.any(b[:, 0] >= b[:, 1]):
        raise ValueError("bounds must be finite with lower < upper in every dimension")
    if not isinstance(budget, (int, np.integer)) or isinstance(budget, bool) or budget < 1:
        raise ValueError(f"budget must be an integer >= 1, got {budget!r}")
    return b


@dataclass
class TunerResult:
    """What a tuner found.

    Attributes
    ----------
    best_x : ndarray (d,)
        Best point evaluated.
    best_cost : float
        Its cost (+inf only if every evaluation was non-finite).
    evaluations : int
        Evaluations used, <= budget.
    history : ndarray (k, 2)
        Columns: evaluations used, best cost so far; one row per evaluated batch.
    wall_time : float
        Seconds spent in :meth:`Tuner.minimize`.
    cpu_time : float
        CPU seconds of the process over the same span, all its threads (the core-seconds the run used: below
        ``wall_time`` on a contended machine, above it where the simulator runs threads); nan if not measured.
    name : str
    options : dict
        The tuner's options (seed included).
    budget : int
    extra : dict
        Tuner-specific outcomes (e.g. PPO's final policy).
    history_seconds : ndarray (k,)
        Wall-clock seconds of each history row since the run started.
    """

    best_x: np.ndarray
    best_cost: float
    evaluations: int
    history: np.ndarray
    wall_time: float
    name: str
    options: dict[str, Any]
    budget: int
    extra: dict[str, Any] = field(default_factory=dict)
    history_seconds: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cpu_time: float = float("nan")

    @property
    def evaluations_per_second(self) -> float:
        return self.evaluations / self.wall_time if self.wall_time > 0 else float("inf")


class Tuner(ABC):
    """A minimiser of batched objectives under an evaluation budget.

    Subclasses implement :meth:`_minimize`, which may loop until the budgeted
    objective raises :class:`BudgetExhausted`. Randomness comes only from
    ``self.rng``, a Generator made from ``seed`` at each :meth:`minimize` call, so
    the same seed gives the same result and no global RNG is touched.

    Parameters
    ----------
    seed : int
        Every random choice flows from it.
    **options
        The tuner's options (its ``defaults``; an unknown one is a ValueError).

    Examples
    --------
    The whole run at once, or ask and tell one batch at a time:

    >>> import numpy as np
    >>> from tuners import make_tuner
    >>> bounds = np.array([[-1.0, 1.0]] * 2)
    >>> tuner = make_tuner("random", seed=0)
    >>> tuner.start(bounds, 16)
    >>> while not tuner.done:
    ...     x = tuner.ask()
    ...     tuner.tell(x, (x**2).sum(axis=1))
    >>> tuner.result().evaluations
    16
    """

    name: str = "tuner"
    #: The options a tuner takes and their defaults; ``make_tuner`` rejects others. A tuner that declares
    #: :attr:`Options` has them derived from it.
    defaults: ClassVar[dict[str, Any]] = {}
    #: A frozen dataclass of the tuner's options: each a typed field with its default, written once. The options
    #: a run is given are checked against the fields' types (a ValueError naming the option) and kept typed in
    #: :attr:`settings`; :attr:`options` stays the plain mapping that the store's keys are made of.
    Options: ClassVar[type | None] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("Options") is not None:
            cls.defaults = {f.name: f.default if f.default is not MISSING else f.default_factory()
                            for f in fields(cls.Options)}  # fmt: skip
        elif "defaults" in cls.__dict__:  # a tuner that lists its options as a mapping: no typed fields
            cls.Options = None

    #: The method's version: bump it when a change to the algorithm, or to what it calls (the exact gradients of
    #: the gradient tuners), moves its results. A stored row records the version that produced it and a cell's
    #: key names a version above 1, so the rows of an older version are stale and a resumed grid runs them again
    #: (:func:`tuners.harness.rows.cell_key`).
    version: ClassVar[int] = 1

    def __init__(self, seed: int = 0, **options: Any) -> None:
        if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
            raise ValueError(f"seed must be an integer, got {seed!r}")
        unknown = sorted(set(options) - set(self.defaults))
        if unknown:
            raise ValueError(
                f"unknown option(s) {unknown} for tuner {self.name!r}; valid options: {sorted(self.defaults)}"
            )
        self.seed = int(seed)
        self.options = {**self.defaults, **options}
        self.settings = None if self.Options is None else _typed_options(self.Options, self.options, self.name)
        self._check_options(self.options)
        self.rng = np.random.default_rng(self.seed)

    def _check_options(self, options: dict[str, Any]) -> None:
        """Raise ValueError for a bad option value (override in subclasses)."""
        return None

    def get_options(self) -> dict[str, Any]:
        """The options that define this tuner's run, seed included."""
        return {"seed": self.seed, **self.options}

    # --- ask/tell ---------------------------------------------------------------------------------------------

    def start(
        self,
        bounds,
        budget: int,
        *,
        x0=None,
        progress: Callable[[int], None] | None = None,
        objective: Objective | None = None,
    ) -> None:
        """Begin a run over the box ``bounds`` with at most ``budget`` evaluations (see :meth:`ask`).

        ``x0`` (k, d): points to start from (warm start), used as the tuner's
        documented ``x0`` rule says; rows outside the bounds are clipped, with a
        warning. ``objective``: the objective the asks will be scored by, if the
        caller knows it (:meth:`minimize` passes it; a tuner may use it for a
        faster native path, as PPO does for a ``wmr_gym`` objective).
        """
        b = check_problem(bounds, budget)
        x0 = self.check_x0(x0, b)
        self.close()
        self.rng = np.random.default_rng(self.seed)
        self._session = Session(self, b, int(budget), x0, progress, objective)

    def _live(self):
        session = getattr(self, "_session", None)
        if session is None:
            raise RuntimeError(f"tuner {self.name!r} has no run: call start(bounds, budget) first")
        return session

    def ask(self) -> np.ndarray:
        """The next points to evaluate, (k, d) with 1 <= k <= the remaining budget; the same until told."""
        session = self._live()
        if session.finished:
            raise RuntimeError("the run is done: nothing to ask (call result())")
        return session.pending.copy()

    def tell(self, x: np.ndarray, costs) -> None:
        """The costs (k,) of the points ``x`` that :meth:`ask` returned; NaN and inf count as the worst cost."""
        self._live().tell(x, costs)

    @property
    def done(self) -> bool:
        """True once the budget is spent or the algorithm has stopped."""
        return self._live().finished

    def result(self) -> TunerResult:
        """What the run found (only once :attr:`done`)."""
        session = self._live()
        if not session.finished:
            raise RuntimeError("the run is not done: keep asking and telling until done")
        counter = session.counter
        if counter.best_x is None:
            raise RuntimeError(f"tuner {self.name!r} evaluated nothing")
        if not np.isfinite(counter.best_cost):
            warnings.warn(
                f"tuner {self.name!r}: none of its {counter.used} evaluations gave a finite cost (the objective "
                f"returned NaN or inf at every point); best_cost is {counter.best_cost} and best_x is no finding "
                "(a point it tried, no better than any other)",
                RuntimeWarning,
                stacklevel=2,
            )
        return TunerResult(
            best_x=counter.best_x,
            best_cost=counter.best_cost,
            evaluations=counter.used,
            history=np.array(counter.history, dtype=float).reshape(-1, 2),
            wall_time=session.wall,
            name=self.name,
            options=self.get_options(),
            budget=counter.budget,
            extra={**session.extra, **({"x0_rows": len(session.f.x0)} if session.f.x0 is not None else {})},
            history_seconds=np.array(counter.history_seconds, dtype=float),
            cpu_time=session.cpu,
        )

    def close(self) -> None:
        """Abandon the current run, if any (its thread ends)."""
        session = getattr(self, "_session", None)
        if session is not None:
            session.close()

    def check_x0(self, x0, bounds: np.ndarray) -> np.ndarray | None:
        """x0 as a (k, d) array inside the bounds (clipped, with a warning), or None; ValueError if malformed."""
        if x0 is None:
            return None
        x = np.array(x0, dtype=float)
        d = bounds.shape[0]
        if x.ndim == 1:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != d or x.shape[0] < 1:
            raise ValueError(f"x0 must have shape (k, {d}) (the width of the bounds), got {np.shape(x0)}")
        if not np.all(np.isfinite(x)):
            raise ValueError("x0 has non-finite entries")
        limit = self._x0_limit()
        if limit is not None and x.shape[0] > limit:
            raise ValueError(f"tuner {self.name!r} takes at most {limit} x0 row(s), got {x.shape[0]}")
        clipped = np.clip(x, bounds[:, 0], bounds[:, 1])
        if not np.array_equal(clipped, x):
            rows = int(np.any(clipped != x, axis=1).sum())
            warnings.warn(f"x0: {rows} row(s) outside the bounds were clipped into them", stacklevel=3)
        return clipped

    def _x0_limit(self) -> int | None:
        """The most x0 rows this tuner uses (None: any number)."""
        return None

    def minimum_budget(self) -> int:
        """The smallest budget at which the method is itself (one generation, one rollout, learning started).

        Any budget >= 1 runs (a smaller one is cut short, as the conformance suite
        requires); a study reports a cell below this minimum instead of running it.
        """
        return 1

    def minimize(
        self,
        objective: Objective,
        bounds,
        budget: int,
        *,
        x0=None,
        progress: Callable[[int], None] | None = None,
    ) -> TunerResult:
        """Minimise ``objective`` over the box ``bounds`` with at most ``budget`` evaluations.

        A driver over :meth:`start`, :meth:`ask` and :meth:`tell`. ``x0``: a warm
        start (see :meth:`start`). ``progress``, if given, is called with the
        number of rows of every evaluated batch (for a progress bar).
        """
        self.start(bounds, budget, x0=x0, progress=progress, objective=objective)
        try:
            while not self.done:
                x = self.ask()
                self.tell(x, np.asarray(objective(x), dtype=float))
        finally:
            self.close()
        return self.result()

    # --- checkpoints --------------------------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """The run so far as JSON-serialisable data (no pickle): restore it with :meth:`load_state_dict`."""
        from tuners.contract.checkpoint import state_dict

        return state_dict(self, self._live())

    def load_state_dict(
        self,
        state: dict[str, Any],
        *,
        objective: Objective | None = None,
        progress: Callable[[int], None] | None = None,
    ) -> None:
        """Restore a run from :meth:`state_dict`, in this or another process, to go on asking and telling.

        ``objective`` and ``progress`` as for :meth:`start` (give the same ``objective`` the run was started
        with, if any, so that a tuner with a native path takes it again).
        """
        from tuners.contract.checkpoint import load_state_dict

        load_state_dict(self, state, objective=objective, progress=progress)

    def run_on(self, objective: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any]:
        """Run this tuner's algorithm, from its seed, on a budgeted objective another tuner's run holds (a
        portfolio's delegate: ``auto``). The evaluations count in that run; what the algorithm returns is its
        extra outcomes. The same seed on the same objective asks what :meth:`minimize` would ask."""
        self.rng = np.random.default_rng(self.seed)
        return self._minimize(objective, np.asarray(bounds, dtype=float)) or {}

    @abstractmethod
    def _minimize(self, objective: BudgetedObjective, bounds: np.ndarray) -> dict[str, Any] | None:
        """Run the algorithm on the budgeted objective; may return extra outcomes."""

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.get_options().items())
        return f"{type(self).__name__}({opts})"


def check_int_option(options: dict[str, Any], name: str, minimum: int) -> None:
    """Raise ValueError unless options[name] is an integer >= minimum."""
    v = options[name]
    if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < minimum:
        raise ValueError(f"option {name!r} must be an integer >= {minimum}, got {v!r}")


def check_float_option(options: dict[str, Any], name: str, low: float, high: float = np.inf) -> None:
    """Raise ValueError unless options[name] is a real number in [low, high]."""
    v = options[name]
    if not isinstance(v, (int, float, np.floating, np.integer)) or isinstance(v, bool) or not (low <= v <= high):
        raise ValueError(f"option {name!r} must be a number in [{low}, {high}], got {v!r}")


def _accepts(hint, value) -> bool:
    """Whether ``value`` has the type ``hint`` (a class, a tuple, or a union of them); bools are not numbers."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return any(_accepts(h, value) for h in typing.get_args(hint))
    if hint is type(None):
        return value is None
    origin = typing.get_origin(hint) or hint
    if origin is float:
        return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if origin is int:
        return isinstance(value, (int, np.integer)) and not isinstance(value, bool)
    if origin is tuple:
        return isinstance(value, (tuple, list))
    return isinstance(value, origin) if isinstance(origin, type) else True


def _type_name(hint) -> str:
    """A field type as a message says it: ``int``, ``dict or None``, ``str or float``."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return " or ".join(_type_name(h) for h in typing.get_args(hint))
    if hint is type(None):
        return "None"
    origin = typing.get_origin(hint) or hint
    return getattr(origin, "__name__", str(hint))


def _typed_options(options_type: type, values: dict[str, Any], tuner: str):
    """``options_type(**values)``, each value checked against its field's type first."""
    hints = typing.get_type_hints(options_type)
    for name, value in values.items():
        if not _accepts(hints[name], value):
            raise ValueError(f"option {name!r} of tuner {tuner!r} must be {_type_name(hints[name])}, got {value!r}")
    return options_type(**values)


@dataclass(frozen=True)
class PopulationOptions:
    """A population tuner's one option: the points it evaluates per iteration."""

    population: int = 20


class PopulationTuner(Tuner):
    """A tuner that evaluates a population of ``population`` points per iteration.

    Warm start: the rows of ``x0`` (at most ``population``) replace the first rows
    of the initial population; the random draws are the same as without x0.
    """

    Options = PopulationOptions

    def _x0_limit(self) -> int | None:
        return self.population

    def minimum_budget(self) -> int:
        """One whole population."""
        return self.population

    def _check_options(self, options: dict[str, Any]) -> None:
        check_int_option(options, "population", 1)

    @property
    def population(self) -> int:
        return int(self.options["population"])

    @staticmethod
    def iterations(budget: int, population: int) -> int:
        """Iterations a budget allows, the initial population being iteration 0 (last one cut)."""
        return max(1, -(-budget // population))


def uniform_population(
    rng: np.random.Generator, bounds: np.ndarray, n: int, x0: np.ndarray | None = None
) -> np.ndarray:
    """n points drawn uniformly in the box; the rows of ``x0`` (a warm start) replace the first ones.

    The draws do not depend on x0, so a warm start changes only the rows it gives.
    """
    lo, hi = bounds[:, 0], bounds[:, 1]
    x = lo + rng.random((n, bounds.shape[0])) * (hi - lo)
    if x0 is not None:
        k = min(len(x0), n)
        x[:k] = x0[:k]
    return x
