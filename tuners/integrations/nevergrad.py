"""IGWO, GWO and PSO as Nevergrad optimizers, registered in ``nevergrad.optimizers.registry``.

>>> import nevergrad as ng
>>> import tuners.integrations.nevergrad  # registers WMRTrackIGWO, WMRTrackGWO, WMRTrackPSO
>>> param = ng.p.Array(shape=(11,), lower=lo, upper=hi)
>>> opt = ng.optimizers.registry["WMRTrackIGWO"](parametrization=param, budget=600)
>>> opt.minimize(cost)

Each optimizer drives the tuner by ask/tell: a Nevergrad ask hands out the next
row of the tuner's pending batch, and when every row of the batch has been told,
the batch is told to the tuner. The parametrization must be one bounded
``ng.p.Array``, and the budget must be given (IGWO's schedule runs over it). The
tuner's seed is drawn from the parametrization's random state (seed it for a
reproducible run). Asks beyond the budget, or while every row of the batch is
out (``num_workers`` above the population), get a random point that takes no
part in the pack. Losses that Nevergrad did not ask for are ignored.
"""

from __future__ import annotations

import numpy as np

try:
    import nevergrad as ng
    from nevergrad.optimization import base
except ImportError as exc:  # pragma: no cover - the extra is missing
    raise ImportError("tuners.integrations.nevergrad needs Nevergrad: pip install nevergrad") from exc

from tuners.contract.registry import make_tuner

__all__ = ["TunerOptimizer", "WMRTrackIGWO", "WMRTrackGWO", "WMRTrackPSO"]


class TunerOptimizer(base.Optimizer):
    """A registered tuner (:attr:`tuner`) as a Nevergrad optimizer."""

    tuner = "igwo"

    def __init__(self, parametrization, budget: int | None = None, num_workers: int = 1) -> None:
        super().__init__(parametrization, budget=budget, num_workers=num_workers)
        p = self.parametrization
        if not isinstance(p, ng.p.Array) or p.bounds[0] is None or p.bounds[1] is None:
            raise ValueError(f"{type(self).__name__} needs one bounded ng.p.Array parametrization")
        if budget is None:
            raise ValueError(f"{type(self).__name__} needs a budget (its schedule runs over it)")
        self._shape = p.value.shape
        lower, upper = (np.broadcast_to(b, self._shape).ravel() for b in p.bounds)
        seed = int(p.random_state.randint(2**31 - 1))
        self._tuner = make_tuner(self.tuner, seed=seed)
        self._tuner.start(np.c_[lower, upper], int(budget))
        self._batch: np.ndarray | None = None
        self._handed = 0
        self._rows: dict[str, int] = {}
        self._costs: dict[int, float] = {}

    def _internal_ask_candidate(self):
        if self._tuner.done:
            return self.parametrization.sample()
        if self._batch is None:
            self._batch, self._handed, self._costs = self._tuner.ask(), 0, {}
        if self._handed >= len(self._batch):
            return self.parametrization.sample()  # every row is out
        row = self._handed
        self._handed += 1
        candidate = self.parametrization.spawn_child(new_value=self._batch[row].reshape(self._shape))
        self._rows[candidate.uid] = row
        return candidate

    def _internal_tell_candidate(self, candidate, loss: float) -> None:
        row = self._rows.pop(candidate.uid, None)
        if row is None:
            return
        self._costs[row] = float(loss)
        if len(self._costs) == len(self._batch):
            self._tuner.tell(self._batch, np.array([self._costs[i] for i in range(len(self._batch))]))
            self._batch = None

    def _internal_tell_not_asked(self, candidate, loss: float) -> None:
        return None

    def tuner_result(self):
        """The tuner's own result, once its budget is spent."""
        return self._tuner.result()


@ng.optimizers.registry.register
class WMRTrackIGWO(TunerOptimizer):
    """The paper's IGWO (WMRTrack) as a Nevergrad optimizer."""

    tuner = "igwo"


@ng.optimizers.registry.register
class WMRTrackGWO(TunerOptimizer):
    """Classic GWO (WMRTrack) as a Nevergrad optimizer."""

    tuner = "gwo"


@ng.optimizers.registry.register
class WMRTrackPSO(TunerOptimizer):
    """PSO (WMRTrack) as a Nevergrad optimizer."""

    tuner = "pso"
