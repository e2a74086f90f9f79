"""Reproduce the paper's results and comparisons: ``python -m baselines.reproduce [--quick]``.

Tunes every tunable baseline (ours included) on every task with the same tuner
(IGWO by default), budget and seeds, then simulates the best parameters and
writes to ``--out`` (default ``runs/reproduce``):

* ``report.md``: the tables below beside the paper's numbers, and which of the
  paper's claims hold here;
* ``all_tasks.csv`` (every baseline on every task, mean and sd over seeds),
  ``s_shape_vs_paper.csv``, ``circle_vs_11.csv``, ``figure8_table3.csv``;
* ``fig4_path.png``, ``fig5_errors.png``, ``fig6_velocities.png``,
  ``fig7_torques.png`` (S-shape), ``fig8_circle_paths.png``,
  ``fig9_circle_errors.png``, ``fig10_figure8_paths.png``;
* ``tuning.jsonl``: one row per tuned (baseline, task, seed), written as each
  finishes; an interrupted run keeps them, and ``--resume`` skips them.

``--quick`` (1 seed, 40 evaluations, 50 ms control period) checks the pipeline in
seconds; its numbers mean nothing.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baselines.registry import available_baselines, make_baseline
from tuners.cells import result_row
from tuners.compare import execute, parse_seeds
from tuners.leaderboard import LeaderboardRow, StoreNotEmpty, cell_key, open_store
from tuners.registry import available_tuners, make_tuner
from wmr_gym import make_objective

TASKS = ("s_shape", "circle", "figure8")
PAPER = {
    "s_shape_mse": (6.589e-4, 8.421e-5, 4.01e-3),
    "s_shape_max_err": (0.008, 7e-4, 0.025),
    "s_shape_settle": 3.0,
    "s_shape_peak_torque": 0.2,
    "circle_settle_ours": 1.0,
    "circle_band_11": (-0.01, 0.0),
    "figure8_bsc_fopid": (1.642e-3, 5.087e-3, 4.051e-3),
    "figure8_ours": (6.225e-4, 8.157e-4, 6.041e-4),
}
SETTLE_TOL = 2e-3  # m


@dataclass(frozen=True)
class TuneCell:
    baseline: str
    task: str
    seed: int
    budget: int
    tuner: str
    population: int
    problem: dict

    @property
    def key(self) -> str:
        return cell_key(self.tuner, self.task, self.seed, self.budget, self.options)

    @property
    def options(self) -> dict:
        return {"baseline": self.baseline, "population": self.population, "problem": self.problem}


def run_tune_cell(cell: TuneCell, progress=None) -> LeaderboardRow:
    """Tune one baseline on one task with one seed (same harness as tuners.compare)."""
    objective = make_objective(cell.task, controller=cell.baseline, **cell.problem)
    tuner = make_tuner(cell.tuner, seed=cell.seed, population=cell.population)
    res = tuner.minimize(objective, objective.bounds, cell.budget, progress=progress)
    return result_row(res, objective, tuner=cell.tuner, task=cell.task, seed=cell.seed, options=cell.options)


def trace_metrics(result, task) -> dict:
    """Peak errors, start-up settle time, peaks of the inputs, from a recorded run."""
    tr = result.traces
    t, err = tr.t, tr.errors[0]
    pos = np.hypot(err[:, 0], err[:, 1])
    segments = getattr(task, "_t0", None)
    window_end = float(segments[1]) if segments is not None and len(segments) > 1 else float(task.duration)
    inside = t < window_end
    over = np.flatnonzero(inside & (pos > SETTLE_TOL))
    settle = (
        float(t[over[-1] + 1]) if over.size and over[-1] + 1 < inside.sum() else (0.0 if not over.size else math.inf)
    )
    startup = t < min(window_end, 3.0)
    return {
        "max_abs_ex": float(np.abs(err[:, 0]).max()),
        "max_abs_ey": float(np.abs(err[:, 1]).max()),
        "max_abs_etheta": float(np.abs(err[:, 2]).max()),
        "startup_max_ex": float(np.abs(err[startup, 0]).max()),
        "startup_max_ey": float(np.abs(err[startup, 1]).max()),
        "startup_max_etheta": float(np.abs(err[startup, 2]).max()),
        "settle_time": settle,
        "peak_torque": float(result.peak_torque[0]),
        "median_torque": float(np.median(np.abs(tr.torques[0]))),
        "ex_range_after_2s": (float(err[t > 2, 0].min()), float(err[t > 2, 0].max())),
        "ey_range_after_2s": (float(err[t > 2, 1].min()), float(err[t > 2, 1].max())),
    }


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m baselines.reproduce", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="tiny budgets: check the pipeline in seconds")
    p.add_argument("--out", default="runs/reproduce")
    p.add_argument("--seeds", default=None, help="tuning seeds (default 0-2; --quick: 0)")
    p.add_argument("--budget", type=int, default=None, help="evaluations per tuning (default 600; --quick: 40)")
    p.add_argument("--population", type=int, default=None, help="tuner population (default 20; --quick: 10)")
    p.add_argument("--tuner", default="igwo", help="the tuner used for every baseline (default igwo)")
    p.add_argument("--dt", type=float, default=None, help="control period, s (default 0.02; --quick: 0.05)")
    p.add_argument("--baselines", default=None, help="comma-separated subset of the baselines")
    p.add_argument("--jobs", type=int, default=-1, help="worker processes (default -1: all cores)")
    p.add_argument("--resume", action="store_true")
    p.add_argument("--fresh", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    return p


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)

    def given(value, quick, full):  # an explicit flag wins, 0 included: never "value or default"
        return value if value is not None else (quick if args.quick else full)

    try:
        seeds = parse_seeds(given(args.seeds, "0", "0-2"))
    except ValueError as exc:
        parser.error(f"--seeds: {exc}")
    budget, population = given(args.budget, 40, 600), given(args.population, 10, 20)
    dt = given(args.dt, 0.05, None)
    if budget < 1 or population < 1:
        parser.error(f"--budget and --population must be >= 1, got {budget} and {population}")
    if dt is not None and not (0 < dt <= 0.5):
        parser.error(f"--dt must be in (0, 0.5] s, got {dt}")
    if args.jobs == 0 or args.jobs < -1:
        parser.error("--jobs must be >= 1, or -1 for all cores")
    if args.tuner not in available_tuners():
        parser.error(f"unknown tuner {args.tuner!r}; available: {', '.join(available_tuners())}")
    names = list(dict.fromkeys(b.strip() for b in args.baselines.split(",") if b.strip())) if args.baselines else []
    names = names or list(available_baselines())
    bad = [b for b in names if b not in available_baselines()]
    if bad:
        parser.error(f"unknown baseline(s) {bad}; available: {', '.join(available_baselines())}")
    if args.resume and args.fresh:
        parser.error("--resume and --fresh exclude each other")
    problem = {"sim": {"dt": dt}} if dt is not None else {}
    out = Path(args.out)
    try:
        store, done = open_store(out / "tuning.jsonl", resume=args.resume, fresh=args.fresh)
    except StoreNotEmpty as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    cells = [
        TuneCell(b, task, s, budget, args.tuner, population, problem)
        for task in TASKS
        for b in names
        if make_baseline(b).tunable
        for s in seeds
    ]
    todo = [c for c in cells if c.key not in done]
    print(f"tuning {len(cells)} cells ({len(cells) - len(todo)} already done) with {args.tuner}, budget {budget}")
    t0 = time.perf_counter()
    try:
        for row in execute(todo, jobs=args.jobs, progress=not args.no_progress, runner=run_tune_cell):
            store.append(row)
    except KeyboardInterrupt:
        print(f"\ninterrupted: {len(store)} rows kept in {store.path}; rerun with --resume", file=sys.stderr)
        return 130
    rows = {r.key: r for r in store.rows()}
    tuned = {(c.baseline, c.task, c.seed): rows[c.key] for c in cells}
    from baselines.report import write_report

    write_report(out, names, seeds, tuned, problem, budget=budget, tuner=args.tuner, quick=args.quick)
    print(f"tuned in {time.perf_counter() - t0:.1f} s; report in {out / 'report.md'}")
    return 0


def write_csv(path: Path, header: list[str], rows: list[list]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


if __name__ == "__main__":
    raise SystemExit(main())
