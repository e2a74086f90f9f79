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
* ``tuning.sqlite``: one row per tuned (baseline, task, seed), stored as each
  finishes (:mod:`tuners.harness.store`); an interrupted run keeps them, and ``--resume``
  skips them.

With casadi installed (the ``mpc`` extra), two rows of the nonlinear MPC stand beside
them: at its default weights, and with its six weights tuned by CMA-ES at
``--nmpc-budget`` episodes (default 30, population 6, seed 0, started at the default
weights, on their log scales; an NMPC episode costs 1-3 s, so it has a budget of its own).
``--no-nmpc`` leaves them out.

``--quick`` (1 seed, 40 evaluations, 50 ms control period, 6 NMPC episodes) checks the
pipeline in seconds; its numbers mean nothing.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baselines.paper import TASKS
from baselines.registry import NMPC_ROWS, NMPC_TUNER, available_baselines, make_baseline
from baselines.report import write_report
from tuners.contract.registry import available_tuners, make_tuner
from tuners.harness import experiment as driver
from tuners.harness.cells import in_physical, result_row
from tuners.harness.cli import parse_seeds
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.rows import LeaderboardRow, cell_key
from wmr_gym import controller_spec, make_objective
from wmr_gym.atomic import atomic_write
from wmr_gym.search_space import search_view

STORE_NAME = "tuning.sqlite"


@dataclass(frozen=True)
class TuneCell:
    baseline: str
    task: str
    seed: int
    budget: int
    tuner: str
    population: int
    problem: dict
    x0: tuple[float, ...] | None = None  # a warm start (the NMPC's default weights), part of the identity

    @property
    def key(self) -> str:
        return cell_key(self.tuner, self.task, self.seed, self.budget, self.options)

    @property
    def options(self) -> dict:
        out = {"baseline": self.baseline, "population": self.population, "problem": self.problem}
        if self.x0 is not None:
            out["x0"] = list(self.x0)
        return out


def run_tune_cell(cell: TuneCell, progress=None) -> LeaderboardRow:
    """Tune one baseline on one task with one seed, in its search space (log-scaled weights on their unit box)."""
    objective = make_objective(cell.task, controller=cell.baseline, **cell.problem)
    view = search_view(objective)
    tuner = make_tuner(cell.tuner, seed=cell.seed, population=cell.population)
    x0 = None if cell.x0 is None else view.to_search(np.array(cell.x0, dtype=float))
    res = in_physical(tuner.minimize(view.target, view.bounds, cell.budget, x0=x0, progress=progress), view)
    return result_row(res, objective, tuner=cell.tuner, task=cell.task, seed=cell.seed, options=cell.options)


class Reproduce(Experiment):
    """The reproduction (module docstring) as an experiment of the one driver: a failed cell is named, its
    baseline left out of the report, and the rest reported."""

    prog = "python -m baselines.reproduce"
    description = __doc__.splitlines()[0]
    store_name = STORE_NAME
    default_out = "runs/reproduce"
    dask = False
    runner = staticmethod(run_tune_cell)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        p.add_argument("--quick", action="store_true", help="tiny budgets: check the pipeline in seconds")
        p.add_argument("--seeds", default=None, help="tuning seeds (None: 0-2; --quick: 0)")
        p.add_argument("--budget", type=int, default=None, help="evaluations per tuning (None: 600; --quick: 40)")
        p.add_argument("--population", type=int, default=None, help="tuner population (None: 20; --quick: 10)")
        p.add_argument("--tuner", default="igwo", help="the tuner used for every baseline")
        p.add_argument("--dt", type=float, default=None, help="control period, s (None: 0.02; --quick: 0.05)")
        p.add_argument("--baselines", default=None, help="comma-separated subset of the baselines")
        p.add_argument("--nmpc", action=argparse.BooleanOptionalAction, default=None,
                       help="the NMPC's rows (default: when casadi is installed)")  # fmt: skip
        p.add_argument(
            "--nmpc-budget", type=int, default=None, help="CMA-ES episodes for the NMPC (None: 30; --quick: 6)"
        )

    def configure(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[TuneCell]:
        return _cells(parser, args)

    def cells(self, args: argparse.Namespace, plan: list[TuneCell]) -> list[TuneCell]:
        return plan

    def report(self, args: argparse.Namespace, plan, cells, finished: Finished) -> None:
        out = Path(args.out)
        missing = {c.baseline for c in cells if c.key not in finished.rows}
        if missing:
            print(f"left out of the report (a cell failed): {', '.join(sorted(missing))}")
        names = [n for n in args.names if n not in missing and not (n in NMPC_ROWS and "nmpc" in missing)]
        tuned = {(c.baseline, c.task, c.seed): finished.rows[c.key] for c in cells if c.key in finished.rows}
        settings = {"budget": args.budget, "tuner": args.tuner, "quick": args.quick}
        write_report(out, names, args.seeds, tuned, args.problem, **settings)
        write_compute(out, names, args.problem)
        print(f"tuned in {finished.wall_time:.1f} s; report in {out / 'report.md'}, compute in {out / 'compute.md'}")


def write_compute(out: Path, names, problem: dict) -> None:
    """``compute.md``: each controller's per-step compute on the S-shape at its default parameters, beside the
    report (a timing of this machine, so apart from the report, which reruns byte for byte)."""
    from tuners.reporting.compute import compute_lines
    from wmr_gym.bench import compute_rows

    controllers = list(dict.fromkeys("nmpc" if n in NMPC_ROWS else n for n in names))
    sim = {"sim": problem["sim"]} if "sim" in problem else {}
    rows = compute_rows(controllers, "s_shape", **sim)
    text = ["# Per-step compute of the reproduction's controllers", "", *compute_lines(rows, "s_shape")]
    atomic_write(out / "compute.md", "\n".join(text))


EXPERIMENT = Reproduce()


def parse_args(argv=None) -> tuple[argparse.Namespace, list[TuneCell]]:
    """The flags (with ``seeds``, ``budget``, ``population``, ``problem`` and ``names`` filled in) and the
    cells they ask for; bad input exits 2 with a message, before any work."""
    return driver.parse(EXPERIMENT, argv)


def _cells(parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[TuneCell]:
    """The cells the flags ask for; fills in ``args.seeds``, ``budget``, ``population``, ``problem``, ``names``."""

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
    if args.tuner not in available_tuners():
        parser.error(f"unknown tuner {args.tuner!r}; available: {', '.join(available_tuners())}")
    names = list(dict.fromkeys(b.strip() for b in args.baselines.split(",") if b.strip())) if args.baselines else []
    names = names or list(available_baselines())
    bad = [b for b in names if b not in available_baselines()]
    if bad:
        parser.error(f"unknown baseline(s) {bad}; available: {', '.join(available_baselines())}")
    try:  # the tuner built once with its options: a bad population exits 2 here, not in a worker
        make_tuner(args.tuner, seed=0, population=population)
    except (TypeError, ValueError) as exc:
        parser.error(f"--tuner {args.tuner} with --population {population}: {exc}")
    problem = {"sim": {"dt": dt}} if dt is not None else {}
    cells = [
        TuneCell(b, task, s, budget, args.tuner, population, problem)
        for task in TASKS
        for b in names
        if make_baseline(b).tunable
        for s in seeds
    ]
    nmpc_budget = given(args.nmpc_budget, 6, 30)
    if nmpc_budget < 1:
        parser.error(f"--nmpc-budget must be >= 1, got {nmpc_budget}")
    if _wants_nmpc(parser, args):
        default = tuple(float(v) for v in controller_spec("nmpc").default)  # CMA-ES starts at the defaults
        cells += [TuneCell("nmpc", task, 0, nmpc_budget, NMPC_TUNER, 6, problem, default) for task in TASKS]
        names = [*names, *NMPC_ROWS]
    args.seeds, args.budget, args.population, args.problem, args.names = seeds, budget, population, problem, names
    return cells


def _wants_nmpc(parser: argparse.ArgumentParser, args: argparse.Namespace) -> bool:
    """--nmpc, --no-nmpc, or by default when casadi is installed (asking for it without casadi exits 2)."""
    try:
        import casadi  # noqa: F401

        have = True
    except ImportError:
        have = False
    if args.nmpc and not have:
        parser.error("--nmpc needs casadi: pip install 'wmrtrack[mpc]'")
    return have if args.nmpc is None else bool(args.nmpc)


def main(argv=None) -> int:
    """``python -m baselines.reproduce``: parse the flags, tune the cells not stored yet, report."""
    return driver.main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
