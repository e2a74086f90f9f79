"""IGWO, GWO, PSO (any registered tuner) as an Optuna sampler, through the tuner's ask/tell.

>>> sampler = IGWOSampler({"kp": FloatDistribution(0, 1.5), ...}, budget=100, seed=0)
>>> study = optuna.create_study(sampler=sampler)
>>> study.optimize(objective, n_trials=100)

or, as Optuna's own relative samplers are used, with the space inferred from the study::

    study = optuna.create_study(sampler=IGWOSampler(seed=0))

Then the first trial is sampled at random (Optuna's RandomSampler); once it has
completed, the tuner starts over the float parameters it suggested, with a schedule
of :data:`DEFAULT_BUDGET` trials unless ``budget`` is given. A parameter with
``log=True`` is searched on its log scale (the tuner moves log x within
[log low, log high]). A parameter the tuner cannot search (a ``step``, an integer, a
category) is refused by name when the space is given, and left to the random
sampler with a warning when it is inferred.

The tuner asks a batch (a pack, a swarm); each new trial takes the next row of
it, and when every trial of the batch has completed, the batch is told and the
pack advances. A failed or pruned trial counts as the worst cost; a maximising
study is negated. The tuner needs the search space (float distributions without a
step) and the number of trials it plans its schedule for (``budget``:
IGWO's convergence factor runs over it) up front. Once its budget is spent, or
while every row of the pending batch is out with trials that have not completed
(``study.optimize(n_jobs > 1)``), trials are sampled by Optuna's RandomSampler
and take no part in the pack.
"""

from __future__ import annotations

import threading
import warnings
from typing import Any

import numpy as np

try:
    import optuna
    from optuna.distributions import BaseDistribution, FloatDistribution
    from optuna.samplers import BaseSampler, RandomSampler
    from optuna.search_space import intersection_search_space
    from optuna.study import StudyDirection
    from optuna.trial import TrialState
except ImportError as exc:  # pragma: no cover - the extra is missing
    raise ImportError("tuners.integrations.optuna needs Optuna: pip install -e '.[hpo]'") from exc

from tuners.contract.base import TunerResult
from tuners.contract.registry import make_tuner

__all__ = ["TunerSampler", "IGWOSampler", "GWOSampler", "PSOSampler", "DEFAULT_BUDGET"]

#: Trials a sampler plans its schedule for when no ``budget`` is given (IGWO's convergence factor runs over it).
DEFAULT_BUDGET = 1000


def _tunable(space: dict[str, BaseDistribution]) -> dict[str, BaseDistribution]:
    """The parameters a tuner searches: float distributions without a step (on their log scale if ``log``)."""
    return {n: d for n, d in space.items() if isinstance(d, FloatDistribution) and not d.step}


def _why_not(d: BaseDistribution) -> str:
    if isinstance(d, FloatDistribution):
        return f"a step of {d.step}"
    return f"a {type(d).__name__}"


class TunerSampler(BaseSampler):
    """A registered tuner (``tuner``, with ``seed`` and its options) as an Optuna sampler over ``search_space``."""

    def __init__(
        self,
        search_space: dict[str, BaseDistribution] | None = None,
        budget: int | None = None,
        *,
        tuner: str = "igwo",
        seed: int = 0,
        **options,
    ) -> None:
        self._tuner = make_tuner(tuner, seed=seed, **options)
        self._budget = DEFAULT_BUDGET if budget is None else budget
        self._space: dict[str, BaseDistribution] | None = None
        if search_space is not None:
            bad = {n: _why_not(d) for n, d in search_space.items() if n not in _tunable(search_space)}
            if bad or not search_space:
                what = ", ".join(f"{n} ({why})" for n, why in bad.items()) or "it is empty"
                raise ValueError(f"{tuner} searches float distributions without a step (log=True is fine); not so: "
                                 f"{what}")  # fmt: skip
            self._begin(dict(search_space))
        self._fallback = RandomSampler(seed=seed)
        self._warned = False
        self._lock = threading.Lock()
        self._batch: np.ndarray | None = None
        self._handed = 0
        self._rows: dict[int, int] = {}  # trial number -> row of the batch
        self._costs: dict[int, float] = {}  # row -> cost

    def _begin(self, space: dict[str, BaseDistribution]) -> None:
        self._names = list(space)
        self._space = space
        self._log = np.array([space[n].log for n in self._names], dtype=bool)
        bounds = np.array([[space[n].low, space[n].high] for n in self._names], dtype=float)
        bounds[self._log] = np.log(bounds[self._log])  # the tuner moves log x of a log parameter
        self._tuner.start(bounds, self._budget)

    def _physical(self, row: np.ndarray) -> dict[str, float]:
        """A row of the tuner's batch as the trial's parameters (exp of the log ones, inside their range)."""
        out = {}
        for name, v, log in zip(self._names, row, self._log, strict=True):
            d = self._space[name]
            out[name] = float(np.clip(np.exp(v), d.low, d.high)) if log else float(v)
        return out

    def infer_relative_search_space(self, study, trial) -> dict[str, BaseDistribution]:
        if self._space is None:  # as Optuna's relative samplers do: the space of the completed trials
            completed = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
            inferred = intersection_search_space(completed) if completed else {}
            space = _tunable(inferred)
            left = {n: _why_not(d) for n, d in inferred.items() if n not in space}
            if left and not self._warned:
                self._warned = True
                warnings.warn(f"{type(self).__name__}: {', '.join(f'{n} ({w})' for n, w in left.items())} not "
                              "searched by the tuner: sampled at random", stacklevel=2)  # fmt: skip
            if not space:
                return {}
            with self._lock:
                if self._space is None:
                    self._begin(space)
        return dict(self._space)

    def sample_relative(self, study, trial, search_space: dict[str, BaseDistribution]) -> dict[str, Any]:
        if not search_space or self._space is None:
            return {}
        with self._lock:
            if self._tuner.done:
                return {}
            if self._batch is None:
                self._batch, self._handed, self._costs = self._tuner.ask(), 0, {}
            if self._handed >= len(self._batch):
                return {}  # every row is out: this trial is sampled at random
            row = self._handed
            self._handed += 1
            self._rows[trial.number] = row
            return self._physical(self._batch[row])

    def sample_independent(self, study, trial, param_name: str, param_distribution: BaseDistribution) -> Any:
        return self._fallback.sample_independent(study, trial, param_name, param_distribution)

    def after_trial(self, study, trial, state, values) -> None:
        with self._lock:
            row = self._rows.pop(trial.number, None)
            if row is None:
                return
            cost = float(values[0]) if state == TrialState.COMPLETE and values else float("inf")
            if study.direction == StudyDirection.MAXIMIZE:
                cost = -cost
            self._costs[row] = cost
            if len(self._costs) == len(self._batch):
                self._tuner.tell(self._batch, np.array([self._costs[i] for i in range(len(self._batch))]))
                self._batch = None

    @property
    def done(self) -> bool:
        """True once the tuner's budget is spent."""
        return self._space is not None and self._tuner.done

    def result(self) -> TunerResult:
        """The tuner's own result (once :attr:`done`)."""
        return self._tuner.result()


class IGWOSampler(TunerSampler):
    """The paper's IGWO as an Optuna sampler (options as for ``make_tuner("igwo")``)."""

    def __init__(self, search_space=None, budget: int | None = None, *, seed: int = 0, **options) -> None:
        super().__init__(search_space, budget, tuner="igwo", seed=seed, **options)


class GWOSampler(TunerSampler):
    """Classic GWO as an Optuna sampler."""

    def __init__(self, search_space=None, budget: int | None = None, *, seed: int = 0, **options) -> None:
        super().__init__(search_space, budget, tuner="gwo", seed=seed, **options)


class PSOSampler(TunerSampler):
    """PSO as an Optuna sampler."""

    def __init__(self, search_space=None, budget: int | None = None, *, seed: int = 0, **options) -> None:
        super().__init__(search_space, budget, tuner="pso", seed=seed, **options)


def search_space_of(objective) -> dict[str, FloatDistribution]:
    """The box of a ``wmr_gym`` objective as Optuna distributions, named by its parameters (``log=True`` where
    its search space is on a log scale)."""
    space = getattr(objective, "space", None)
    log = space.log if space is not None else np.zeros(len(objective.param_names), dtype=bool)
    return {
        n: FloatDistribution(float(lo), float(hi), log=bool(lg))
        for n, (lo, hi), lg in zip(objective.param_names, objective.bounds, log, strict=True)
    }


__all__ += ["search_space_of"]
del optuna
