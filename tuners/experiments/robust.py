"""Robust against nominal gains under a scenario preset: ``python -m tuners.robust [--quick]``.

For each seed, a tuner (IGWO by default) tunes the 11 gains twice with the same number of tuner
evaluations: on the nominal objective (one episode per evaluation) and on the
robust objective (mean cost over K training scenarios: K episodes per
evaluation). Both gain sets, and the paper's published gains, are then scored on
the nominal robot and on a fresh set of test scenarios never seen in tuning
(mean, CVaR at 20 % and worst cost). Each (gains, seed) tuning is one cell of the
shared store (``robust.sqlite``: ``--resume``, ``--fresh``, ``--jobs``), so an
interrupted run goes on where it stopped. Writes ``robust.csv`` and ``robust.md``
to ``--out`` (default ``runs/robust``).
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass

import numpy as np

from tuners.contract.registry import make_tuner, resolve_tuner
from tuners.harness import experiment as driver
from tuners.harness.cli import parse_seeds
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.provenance import provenance
from tuners.harness.rows import LeaderboardRow, cell_key, make_row
from wmr_gym.atomic import atomic_open, atomic_write
from wmr_gym.objective import cvar
from wmr_gym.tasks.scenarios import UNSEEN_SCENARIO_SEED

LABELS = {"nominal": "tuned on nominal", "robust": "tuned robust"}


@dataclass(frozen=True)
class RobustCell:
    """One tuning of the experiment: the gains tuned on the nominal objective or on the robust one, one seed."""

    kind: str  # "nominal" or "robust"
    tuner: str
    task: str
    scenarios: str
    k: int
    test_k: int
    budget: int
    seed: int
    dt: float

    @property
    def key(self) -> str:
        options = {"kind": self.kind, "scenarios": self.scenarios, "k": self.k, "test_k": self.test_k, "dt": self.dt}
        return cell_key(self.tuner, self.task, self.seed, self.budget, options)


def _objectives(cell: RobustCell):
    """(nominal, training scenarios of the cell's seed, unseen test scenarios)."""
    from wmr_gym import make_objective
    from wmr_gym.objective import make_robust_objective

    sim = {"dt": cell.dt}
    nominal = make_objective(cell.task, sim=sim)
    train = make_robust_objective(cell.task, scenarios=cell.scenarios, k=cell.k, seed=cell.seed, sim=sim)
    test = make_robust_objective(cell.task, scenarios=cell.scenarios, k=cell.test_k, seed=UNSEEN_SCENARIO_SEED, sim=sim)
    return nominal, train, test


def scores(gains: np.ndarray, nominal, train, test) -> dict[str, float]:
    """The gains on the nominal robot, the training scenarios and the unseen test scenarios."""
    c = test.scenario_costs(gains[None])[0]
    return {
        "nominal_cost": float(nominal(gains[None])[0]),
        "train_mean": float(train(gains[None])[0]),
        "test_mean": float(c.mean()),
        "test_cvar20": float(cvar(c, 0.2)),
        "test_worst": float(c.max()),
        "test_diverged": int((c > test.problem.sim.worst_tracking_cost).sum()),
    }


def run_robust_cell(cell: RobustCell, progress=None) -> LeaderboardRow:
    """Tune on the cell's objective, then score the gains (outside the budget)."""
    nominal, train, test = _objectives(cell)
    objective = nominal if cell.kind == "nominal" else train
    result = make_tuner(cell.tuner, seed=cell.seed).minimize(
        objective, objective.bounds, cell.budget, progress=progress
    )
    extra = {
        **scores(result.best_x, nominal, train, test),
        "episodes": cell.budget * (cell.k if cell.kind == "robust" else 1),
    }
    options = {"kind": cell.kind, "scenarios": cell.scenarios, "k": cell.k, "test_k": cell.test_k, "dt": cell.dt}
    return make_row(result, tuner=cell.tuner, task=cell.task, seed=cell.seed, options=options, extra=extra,
                    provenance=provenance())  # fmt: skip


HEADER = ["gains", "seed", "episodes", "nominal_cost", "train_mean", "test_mean", "test_cvar20", "test_worst",
          "test_diverged"]  # fmt: skip


def table(rows: list[LeaderboardRow], paper: dict[str, float]) -> list[list]:
    """robust.csv's rows: each tuned gain set, then the paper's gains."""
    out = [[LABELS[r.options["kind"]], r.seed, r.extra["episodes"], *(r.extra[h] for h in HEADER[3:])] for r in rows]
    return [*out, ["paper's gains", "-", 0, *(paper[h] for h in HEADER[3:])]]


def report(csv_rows: list[list], args: argparse.Namespace) -> str:
    md = [
        f"Task {args.task}, preset `{args.scenarios}`, {args.tuner} {args.budget} evaluations, K = {args.k} training "
        f"scenarios, {args.test_k} unseen test scenarios, control period {args.dt} s; mean over seeds "
        f"{', '.join(map(str, args.seeds))}.\n",
        "| gains | episodes | nominal cost | training scenarios, mean | test mean | test CVaR 20 % | test worst "
        "| diverged |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label in (*LABELS.values(), "paper's gains"):
        rs = [r for r in csv_rows if r[0] == label]
        m = np.array([r[3:] for r in rs], dtype=float).mean(axis=0)
        md.append(f"| {label} | {rs[0][2]} | {' | '.join(f'{v:.3e}' for v in m[:5])} | {m[5]:.1f} |")
    return "\n".join(md) + "\n"


class Robust(Experiment):
    """Nominal against robust tuning (module docstring): one cell per (kind, seed)."""

    prog = "python -m tuners.robust"
    description = __doc__.splitlines()[0]
    store_name = "robust.sqlite"
    default_out = "runs/robust"
    dask = False
    runner = staticmethod(run_robust_cell)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        p.add_argument("--quick", action="store_true", help="tiny budgets: a pipeline check")
        p.add_argument("--task", default="s_shape", help="the task")
        p.add_argument("--scenarios", default="robust", help="scenario preset")
        p.add_argument("--k", type=int, default=8, help="training scenarios per evaluation")
        p.add_argument("--test-k", type=int, default=32, help="test scenarios")
        p.add_argument("--budget", type=int, default=None, help="tuner evaluations (None: 600; --quick 24)")
        p.add_argument("--seeds", default=None, help="None: 0-2; --quick 0")
        p.add_argument("--dt", type=float, default=None, help="control period, s (None: 0.02; --quick 0.1)")
        p.add_argument("--tuner", default="igwo", help="the tuner for both")

    def configure(self, p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
        """Fill in the defaults (an explicit value wins, 0 included) and check the flags."""
        from wmr_gym import available_tasks
        from wmr_gym.tasks.scenarios import SCENARIO_PRESETS

        def given(value, quick, full):
            return value if value is not None else (quick if args.quick else full)

        args.budget, args.dt = given(args.budget, 24, 600), given(args.dt, 0.1, 0.02)
        try:
            args.seeds = parse_seeds(given(args.seeds, "0", "0-2"))
        except ValueError as exc:
            p.error(f"--seeds: {exc}")
        if args.budget < 1 or args.k < 1 or args.test_k < 1:
            p.error(f"--budget, --k and --test-k must be >= 1, got {args.budget}, {args.k}, {args.test_k}")
        if not 0 < args.dt <= 0.5:
            p.error(f"--dt must be in (0, 0.5] s, got {args.dt}")
        if args.task not in available_tasks():
            p.error(f"unknown task {args.task!r}; available: {', '.join(available_tasks())}")
        if args.scenarios not in SCENARIO_PRESETS:
            p.error(f"unknown scenario preset {args.scenarios!r}; presets: {', '.join(SCENARIO_PRESETS)}")
        try:
            args.tuner = resolve_tuner(args.tuner)
        except ValueError as exc:
            p.error(str(exc))

    def cells(self, args: argparse.Namespace, plan) -> list[RobustCell]:
        return [
            RobustCell(kind, args.tuner, args.task, args.scenarios, args.k, args.test_k, args.budget, seed, args.dt)
            for seed in args.seeds
            for kind in LABELS
        ]

    def report(self, args: argparse.Namespace, plan, cells, finished: Finished) -> None:
        """robust.csv and robust.md."""
        from wmr_gym import PAPER_GAINS
        from wmr_gym.objective import make_robust_objective

        rows = [finished.rows[c.key] for c in cells if c.key in finished.rows]
        nominal, _, test = _objectives(cells[0])
        paper_train = make_robust_objective(args.task, scenarios=args.scenarios, k=args.k, sim={"dt": args.dt})
        csv_rows = table(rows, scores(np.asarray(PAPER_GAINS), nominal, paper_train, test))
        with atomic_open(finished.out / "robust.csv") as fh:
            csv.writer(fh).writerows([HEADER, *csv_rows])
        text = report(csv_rows, args)
        atomic_write(finished.out / "robust.md", text)
        print(text)
        print(f"done in {finished.wall_time:.1f} s")


EXPERIMENT = Robust()
STORE_NAME = Robust.store_name


def parse_args(argv=None) -> argparse.Namespace:
    """The flags, defaults filled in (an explicit value wins, 0 included); bad input exits 2 before any work."""
    return driver.parse(EXPERIMENT, argv)[0]


def main(argv=None) -> int:
    return driver.main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
