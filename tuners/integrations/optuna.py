"""IGWO, GWO, PSO (any registered tuner) as an Optuna sampler, through the tuner's ask/tell.

>>> sampler = IGWOSampler({"kp": FloatDistribution(0, 1.5), ...}, budget=100, seed=0)
>>> study = optuna.create_study(sampler=sampler)
>>> study.optimize(objective, n_trials=100)

or, as Optuna's own relative samplers are used, with the space inferred from the study::

    study = optuna.create_study(sampler=IGWOSampler(seed=0))

Then the first trial is sampled at random (Optuna's RandomSampler); once it has
completed, the tuner starts over the float parameters it suggested (without log
or step; any others stay with the random sampler), with a schedule of
:data:`DEFAULT_BUDGET` trials unless ``budget`` is given.

The tuner asks a batch (a pack, a swarm); each new trial takes the next row of
it, and when every trial of the batch has completed, the batch is told and the
pack advances. A failed or pruned trial counts as the worst cost; a maximising
study is negated. The tuner needs the search space (float distributions, no log
scale or step) and the number of trials it plans its schedule for (``budget``:
IGWO's convergence factor runs over it) up front. Once its budget is spent, or
while every row of the pending batch is out with trials that have not completed
(``study.optimize(n_jobs > 1)``), trials are sampled by Optuna's RandomSampler
and take no part in the pack.
"""

from __future__ import annotations

import threading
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
    return {n: d for n, d in space.items() if isinstance(d, FloatDistribution) and not d.log and not d.step}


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
            bad = [n for n in search_space if n not in _tunable(search_space)]
            if bad or not search_space:
                raise ValueError(f"the search space must be float distributions without log or step; not so: {bad}")
            self._begin(dict(search_space))
        self._fallback = RandomSampler(seed=seed)
        self._lock = threading.Lock()
        self._batch: np.ndarray | None = None
        self._handed = 0
        self._rows: dict[int, int] = {}  # trial number -> row of the batch
        self._costs: dict[int, float] = {}  # row -> cost

    def _begin(self, space: dict[str, BaseDistribution]) -> None:
        self._names = list(space)
        self._space = space
        bounds = np.array([[space[n].low, space[n].high] for n in self._names], dtype=float)
        self._tuner.start(bounds, self._budget)

    def infer_relative_search_space(self, study, trial) -> dict[str, BaseDistribution]:
        if self._space is None:  # as Optuna's relative samplers do: the space of the completed trials
            completed = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
            space = _tunable(intersection_search_space(completed)) if completed else {}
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
            return {n: float(v) for n, v in zip(self._names, self._batch[row], strict=True)}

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
    """The box of a ``wmr_gym`` objective as Optuna distributions, named by its parameters."""
    return {
        n: FloatDistribution(float(lo), float(hi))
        for n, (lo, hi) in zip(objective.param_names, objective.bounds, strict=True)
    }


__all__ += ["search_space_of"]
del optuna
