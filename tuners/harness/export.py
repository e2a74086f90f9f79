"""Results in the formats other tools read: JSON lines, CSV, IOHprofiler (IOHanalyzer, iohinspector).

* ``jsonl``: the rows as JSON lines (:class:`tuners.harness.rows.LeaderboardStore`
  reads them; so does ``pandas.read_json(path, lines=True)``);
* :func:`export_rows_csv`: one CSV row per cell, the flat columns of :data:`ROW_COLUMNS`;

* :func:`export_ioh` writes, per tuner, a folder of IOHprofiler files (a JSON
  header per problem, a ``.dat`` file of improvements per dimension) that
  IOHanalyzer and ``iohinspector`` load. It uses the ``ioh`` package's own
  ``Analyzer`` logger (the ``bench`` extra): each leaderboard row is replayed
  through an ``ioh`` problem, one call per evaluation, the improvements at the
  evaluations where the row's history records them (histories have evaluation
  resolution, :class:`tuners.contract.base.EvaluationBudget`), so the logged runs are exact.
  A (task, budget) is one IOH problem named ``<task>_b<budget>``; its dimension is
  the length of the tuned vector; the instance is 1; the algorithm is the tuner's
  label.
* :func:`export_tidy_csv` writes one row per run and evaluation: tuner, task,
  budget, seed, evaluation, best cost so far; for pandas
  (``pandas.read_csv(path)``) or polars.
"""

from __future__ import annotations

import csv
import json
import shutil
from collections import defaultdict
from pathlib import Path

import numpy as np

from tuners.harness.rows import LeaderboardRow, jsonable
from wmr_gym.atomic import atomic_open, atomic_write

__all__ = ["EXPORT_FORMATS", "ROW_COLUMNS", "export", "export_ioh", "export_rows_csv", "export_tidy_csv"]

EXPORT_FORMATS = ("jsonl", "csv", "ioh")

#: The flat columns of ``leaderboard.csv`` (one row per cell); lists are JSON.
ROW_COLUMNS = ("tuner", "task", "seed", "budget", "best_cost", "mse", "evaluations", "wall_time", "diverged")
ROW_COLUMNS += ("best_gains", "options", "problem_version", "host", "finished_at")


def _replay_values(row: LeaderboardRow) -> np.ndarray:
    """The value each evaluation returns in the replay: the recorded best at improvements, else no better."""
    h = np.asarray(row.history, dtype=float).reshape(-1, 2)
    n = int(row.evaluations)
    values = np.full(n, np.inf)
    best = np.inf
    marks = {int(e): c for e, c in h}
    for e in range(1, n + 1):
        best = min(best, marks.get(e, best))
        values[e - 1] = best
    return values


def _default_problem(row: LeaderboardRow) -> tuple[str, int]:
    return f"{row.task}_b{row.budget}", 1


def export_ioh(rows: list[LeaderboardRow], out: str | Path, problem_of=_default_problem) -> list[Path]:
    """IOHprofiler folders under ``out`` (one per tuner); returns them. Needs the ``ioh`` package.

    ``problem_of(row) -> (problem name, instance)`` names the IOH problem of a row
    (default ``<task>_b<budget>``, instance 1).
    """
    try:
        import ioh
    except ImportError as exc:  # pragma: no cover - exercised where the extra is missing
        raise ImportError("the IOHprofiler export needs the 'ioh' package: pip install -e '.[bench]'") from exc
    out = Path(out)
    feed: dict[str, list[float]] = {"values": []}

    def replay(_x) -> float:
        return feed["values"].pop()

    by_tuner: dict[str, list[LeaderboardRow]] = defaultdict(list)
    for r in rows:
        by_tuner[r.tuner].append(r)
    folders = []
    for tuner, trs in sorted(by_tuner.items()):
        logger = ioh.logger.Analyzer(
            triggers=[ioh.logger.trigger.ON_IMPROVEMENT],
            root=str(out),
            folder_name=tuner,
            algorithm_name=tuner,
            algorithm_info=f"WMRTrack tuner {tuner}",
        )
        groups: dict[tuple[str, int, int], list[LeaderboardRow]] = defaultdict(list)
        for r in trs:
            groups[(*problem_of(r), len(r.best_gains))].append(r)
        for (name, instance, dim), grs in sorted(groups.items()):
            problem = ioh.wrap_problem(replay, name=name, dimension=dim, instance=instance, lb=-1e300, ub=1e300)
            problem.attach_logger(logger)
            for r in sorted(grs, key=lambda r: r.seed):
                feed["values"] = list(_replay_values(r)[::-1])  # popped from the end: first evaluation first
                x = np.zeros(dim)
                for _ in range(int(r.evaluations)):
                    problem(x)
                problem.reset()
            problem.detach_logger()
        logger.close()
        folders.append(out / tuner)
    return folders


def export_tidy_csv(rows: list[LeaderboardRow], path: str | Path) -> Path:
    """One CSV row per run and evaluation: tuner, task, budget, seed, evaluation, best_so_far."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path) as fh:
        w = csv.writer(fh)
        w.writerow(["tuner", "task", "budget", "seed", "evaluation", "best_so_far"])
        for r in sorted(rows, key=lambda r: (r.task, r.budget, r.tuner, r.seed)):
            for e, v in enumerate(_replay_values(r), start=1):
                w.writerow([r.tuner, r.task, r.budget, r.seed, e, repr(float(v))])
    return path


def export_rows_csv(rows: list[LeaderboardRow], path: str | Path) -> Path:
    """One CSV row per cell (:data:`ROW_COLUMNS`; lists and options as JSON): ``pandas.read_csv(path)``."""
    path = Path(path)
    with atomic_open(path) as fh:
        w = csv.writer(fh)
        w.writerow(ROW_COLUMNS)
        for r in rows:
            w.writerow(
                [
                    json.dumps(jsonable(v)) if isinstance(v, (list, dict)) else v
                    for v in (getattr(r, c) for c in ROW_COLUMNS)
                ]
            )
    return path


def export(rows: list[LeaderboardRow], formats: list[str], out: str | Path) -> list[Path]:
    """Write each of ``formats``: "jsonl" -> ``out/leaderboard.jsonl`` (the rows as JSON lines), "csv" ->
    ``out/leaderboard.csv`` (a row per cell) and ``out/best_so_far.csv`` (a row per evaluation), "ioh" ->
    ``out/ioh/``."""
    bad = [f for f in formats if f not in EXPORT_FORMATS]
    if bad:
        raise ValueError(f"unknown export format(s) {bad}; valid: {list(EXPORT_FORMATS)}")
    Path(out).mkdir(parents=True, exist_ok=True)
    written = []
    if "ioh" in formats:
        target = Path(out) / "ioh"
        if target.exists():  # derived from the store: rewritten whole (ioh's logger would add "-1" folders)
            shutil.rmtree(target)
        written += export_ioh(rows, target)
    if "jsonl" in formats:
        target = Path(out) / "leaderboard.jsonl"
        written.append(atomic_write(target, "".join(r.to_json() + "\n" for r in rows)))
    if "csv" in formats:
        written.append(export_rows_csv(rows, Path(out) / "leaderboard.csv"))
        written.append(export_tidy_csv(rows, Path(out) / "best_so_far.csv"))
    return written
