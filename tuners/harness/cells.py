"""One cell of a comparison: a tuner on a task with a seed and a budget.

:func:`run_cell` is what every execution backend (in-process, joblib processes,
a Dask cluster) runs: a pure function of its :class:`CellSpec`, so the same seeds
give the same rows on any backend.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from tuners.contract.base import TunerResult
from tuners.contract.registry import load_plugin, make_tuner
from tuners.harness.provenance import provenance
from tuners.harness.rows import LeaderboardRow, cell_key, make_row, tuner_version_of
from wmr_gym.constraints import CONSTRAINT_METRICS

__all__ = ["CellSpec", "PEAK_FIELDS", "check_resimulation", "in_physical", "robot_metrics", "run_cell", "result_row"]

#: What a row's ``extra["peaks"]`` holds of the best run (wmr_gym.constraints.CONSTRAINT_METRICS).
PEAK_FIELDS = CONSTRAINT_METRICS


@dataclass(frozen=True)
class CellSpec:
    """What to run. ``problem`` holds ``wmr_gym.make_objective`` options (e.g. ``sim``), and ``"task"`` when the
    simulated task is not the cell's own name (a study problem's, ``wide_figure8`` runs ``figure8``)."""

    tuner: str
    task: str
    seed: int
    budget: int
    tuner_options: dict[str, Any] = field(default_factory=dict)
    problem: dict[str, Any] = field(default_factory=dict)
    plugins: tuple[str, ...] = ()  # modules to import first (they may register tuners), in any worker
    algorithm: str | None = None  # the registered tuner when ``tuner`` is a variant's label
    x0: tuple[tuple[float, ...], ...] | None = None  # a warm start (part of the cell's identity)
    checkpoint: str | None = None  # where the run's checkpoint is written (not part of the identity)
    checkpoint_every: int = 0  # tells between checkpoints; 0: none
    resume_checkpoint: bool = False  # continue from the checkpoint file if it exists

    @property
    def key(self) -> str:
        return cell_key(self.tuner, self.task, self.seed, self.budget, self.recorded_options,
                        tuner_version=tuner_version_of(self.algorithm or self.tuner))  # fmt: skip

    @property
    def recorded_options(self) -> dict[str, Any]:
        out = dict(self.tuner_options)
        if self.algorithm and self.algorithm != self.tuner:
            out["algorithm"] = self.algorithm
        if self.problem:
            out["problem"] = self.problem
        if self.x0 is not None:
            out["x0"] = [list(r) for r in self.x0]
        return out


def run_cell(spec: CellSpec, progress=None) -> LeaderboardRow:
    """Run one cell of a comparison: tune, then re-simulate the best gains for their MSE triple (outside the
    budget).

    Parameters
    ----------
    spec : CellSpec
        The tuner (or a variant's label and its ``algorithm``), task, seed, budget, options and problem.
    progress : callable, optional
        Called with the evaluations done, for a progress bar.

    Returns
    -------
    LeaderboardRow
        The cell's row, with its provenance; its key is ``spec.key``.

    Raises
    ------
    RuntimeError
        When the best point's re-simulation alone differs from the cost the tuner saw (a result that depends on
        its batch is refused).
    """
    from wmr_gym import make_objective

    for plugin in spec.plugins:
        load_plugin(plugin)
    from wmr_gym.search_space import search_view

    options = dict(spec.problem)
    objective = make_objective(options.pop("task", spec.task), **options)  # a study problem names its task
    view = search_view(objective)
    tuner = make_tuner(spec.algorithm or spec.tuner, seed=spec.seed, **spec.tuner_options)
    x0 = None if spec.x0 is None else view.to_search(np.array(spec.x0, dtype=float))
    if spec.checkpoint_every > 0 and spec.checkpoint:
        result = _run_with_checkpoints(spec, tuner, view, x0, progress)
    else:
        result = tuner.minimize(view.target, view.bounds, spec.budget, x0=x0, progress=progress)
    result = in_physical(result, view)
    return result_row(
        result,
        objective,
        tuner=spec.tuner,
        task=spec.task,
        seed=spec.seed,
        options=spec.recorded_options,
        algorithm=spec.algorithm,
    )


def in_physical(result: TunerResult, view) -> TunerResult:
    """``result`` with its best point in physical parameters (a :class:`wmr_gym.search_space.SearchView`'s)."""
    if not view.unit:
        return result
    return replace(result, best_x=view.to_physical(result.best_x))


def _run_with_checkpoints(spec: CellSpec, tuner, view, x0, progress) -> TunerResult:
    """The ask/tell loop of :meth:`Tuner.minimize`, saving a checkpoint every ``checkpoint_every`` tells.

    With ``resume_checkpoint`` and a checkpoint on disk, the run continues from it
    (replayed, :mod:`tuners.contract.checkpoint`); the file is removed when the cell is done.
    """
    from pathlib import Path

    from tuners.contract.checkpoint import load, save

    path = Path(spec.checkpoint)
    objective = view.target
    if spec.resume_checkpoint and path.exists():
        try:
            load(tuner, path, objective=objective, progress=progress)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(
                f"the cell's checkpoint {path} is torn ({type(exc).__name__} at byte {getattr(exc, 'pos', '?')}): "
                "delete it to run this cell from its start"
            ) from None
    else:
        tuner.start(view.bounds, spec.budget, x0=x0, progress=progress, objective=objective)
    tells = 0
    try:
        while not tuner.done:
            x = tuner.ask()
            tuner.tell(x, objective(x))
            tells += 1
            if tells % spec.checkpoint_every == 0 and not tuner.done:
                save(tuner, path)
    finally:
        tuner.close()
    path.unlink(missing_ok=True)
    return tuner.result()


def check_resimulation(seen: float, saw: float) -> None:
    """The best point, simulated again outside the budget, must give the cost the tuner saw."""
    if not np.isclose(seen, saw, rtol=1e-9, atol=0):
        raise RuntimeError(f"re-simulation of the best point gave {seen}, the tuner saw {saw}")


def result_row(
    result: TunerResult,
    objective,
    *,
    tuner: str,
    task: str,
    seed: int,
    options: dict[str, Any],
    algorithm: str | None = None,
) -> LeaderboardRow:
    """The leaderboard row of a tuning result; re-simulates the best point for its MSE triple.

    ``objective`` must have ``evaluate(points) -> SimResult`` (a wmr_gym or a
    baseline objective); the re-simulation is outside the budget and must give
    the cost the tuner saw.
    """
    best = result.best_x[None, :]
    twin = getattr(objective, "deterministic_twin", None)
    noisy_best = None
    if twin is not None:  # a noisy run is scored by its final gains on the deterministic twin
        objective, noisy_best = twin(), result.best_cost
    judged = objective.assess(best) if getattr(objective, "constraints", None) is not None else None
    check = judged.result if judged is not None else objective.evaluate(best)
    seen = judged.fitness[0] if judged is not None else check.cost[0]
    if noisy_best is None:
        check_resimulation(seen, result.best_cost)
    else:
        result = replace(result, best_cost=float(seen))
    extra = dict(result.extra)
    if noisy_best is not None:
        extra["noisy_best_cost"] = float(noisy_best)  # what the tuner saw of its best gains, in one draw
    extra["evaluations_per_second"] = result.evaluations_per_second
    extra["peaks"] = {name: float(getattr(check, name)[0]) for name in PEAK_FIELDS}
    if judged is not None:  # best_cost is the fitness; the tracking cost and the violations beside it
        extra["constraints"] = {
            **objective.constraints.as_dict(),
            "tracking_cost": float(judged.cost[0]),
            "feasible": bool(judged.feasible[0]),
            "violations": judged.violation_dict(0),
        }
    return make_row(
        result,
        tuner=tuner,
        task=task,
        seed=seed,
        options=options,
        metrics=robot_metrics(check, 0),
        extra=extra,
        provenance=provenance(),
        algorithm=algorithm,
    )


def robot_metrics(sim_result, i: int) -> dict[str, Any]:
    """The robot's metrics of run ``i`` of a :class:`wmr_gym.SimResult`: its MSE triple and divergence."""
    return {"mse": [float(v) for v in sim_result.mse[i]], "diverged": bool(sim_result.diverged[i])}
