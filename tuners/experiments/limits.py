"""The practitioner's table: the best tracking within a torque limit, per controller: ``python -m tuners.limits``.

For every registered controller of the comparison, task, torque limit and seed it
tunes the controller's parameters at an equal budget (IGWO by default) in three
settings (docs/design.md#constraints-and-pareto-fronts):

* ``feasibility``: the unsaturated plant, the peak wheel torque constrained to the
  limit, Deb's feasibility rules;
* ``penalty``: the same constraint as a static multiplicative penalty;
* ``saturating``: the actuators clip each wheel torque at the limit
  (``PlantOptions.torque_limit``) and the tuner sees the tracking cost on that plant.

It writes to ``--out`` (default ``runs/limits``): ``limits.sqlite`` (one row per
cell, resumable like every grid of the project), ``limits.csv`` (one line per
controller, task, limit and setting) and ``report.md`` (the table, the winners,
and the two ways of handling the constraint side by side). ``--quick`` checks the
pipeline in seconds; its numbers mean nothing.
"""

from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from tuners.contract.registry import resolve_tuner
from tuners.harness import experiment as driver
from tuners.harness.cells import CellSpec, run_cell
from tuners.harness.cli import names, parse_limits, parse_seeds, unique
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.rows import LeaderboardRow
from wmr_gym import available_controllers, available_tasks
from wmr_gym.atomic import atomic_open, atomic_write
from wmr_gym.constraints import HANDLINGS
from wmr_gym.tasks.trajectories import PAPER_TASKS

__all__ = [
    "SETTINGS",
    "LimitsConfig",
    "LimitEntry",
    "limit_problem",
    "limit_cells",
    "summarise_limits",
    "main",
]

#: The ways a torque limit is imposed (module docstring): Deb's rules, a penalty, a saturating actuator.
SETTINGS: tuple[str, ...] = (*HANDLINGS, "saturating")
DEFAULT_CONTROLLERS = ("lqr_fopid", "kanayama_lqr", "integral_backstepping", "bsc_fopid")
DEFAULT_TASKS = PAPER_TASKS
DEFAULT_LIMITS = (5.0, 10.0, 20.0, 50.0)
REPORT_FILES = ("limits.csv", "report.md")


@dataclass(frozen=True)
class LimitsConfig:
    """The grid of the table: every controller x task x limit (N m) x setting x seed, at one budget."""

    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    tasks: tuple[str, ...] = DEFAULT_TASKS
    limits: tuple[float, ...] = DEFAULT_LIMITS
    settings: tuple[str, ...] = SETTINGS
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    budget: int = 1000
    tuner: str = "igwo"
    metric: str = "peak_torque"  # or "peak_force" (limits in N)

    @property
    def unit(self) -> str:
        return UNITS[self.metric]


#: The limited quantity -> the PlantOptions field that saturates it.
SATURATES = {"peak_torque": "torque_limit", "peak_force": "force_limit"}
UNITS = {"peak_torque": "N m", "peak_force": "N"}


def limit_problem(controller: str, limit: float, setting: str, metric: str = "peak_torque") -> dict:
    """The ``wmr_gym.make_objective`` options of one setting (module docstring)."""
    if metric not in SATURATES:
        raise ValueError(f"unknown limited metric {metric!r}; valid: {list(SATURATES)}")
    if setting == "saturating":
        return {"controller": controller, "plant": {SATURATES[metric]: float(limit)}}
    if setting not in HANDLINGS:
        raise ValueError(f"unknown setting {setting!r}; valid: {list(SETTINGS)}")
    return {"controller": controller, "constraints": {"limits": {metric: float(limit)}, "handling": setting}}


@dataclass(frozen=True)
class LimitCell:
    """Where a cell sits in the table, beside what it runs."""

    controller: str
    task: str
    limit: float
    setting: str
    spec: CellSpec


def limit_cells(config: LimitsConfig) -> list[LimitCell]:
    return [
        LimitCell(c, task, limit, setting, CellSpec(config.tuner, task, seed, config.budget, {}, problem))
        for task in config.tasks
        for c in config.controllers
        for limit in config.limits
        for setting in config.settings
        for problem in [limit_problem(c, limit, setting, config.metric)]
        for seed in config.seeds
    ]


@dataclass(frozen=True)
class LimitEntry:
    """One line of the table: the runs of one controller, task, limit and setting.

    ``best_cost``/``median_cost`` are over the feasible runs (None if none is);
    ``mse`` is the best feasible run's triple; ``least_peak`` the smallest peak
    (of the limited metric) any run that did not diverge reached (the least-violating run when none is feasible).
    """

    controller: str
    task: str
    limit: float
    setting: str
    runs: int
    feasible: int
    best_cost: float | None
    median_cost: float | None
    mse: tuple[float, float, float] | None
    least_peak: float


def _judged(row: LeaderboardRow, metric: str) -> tuple[float, bool, float]:
    """(tracking cost, feasible, peak of ``metric``) of a row's best run.

    Feasible means within the limit *and* tracking: a diverged run's peaks are
    measured only up to its divergence, and it cannot be deployed.
    """
    peak = float(row.extra["peaks"][metric])
    constraints = row.extra.get("constraints")
    if constraints is None:  # the saturating plant: within the limit by construction
        return float(row.best_cost), not row.diverged, peak
    return float(constraints["tracking_cost"]), bool(constraints["feasible"]) and not row.diverged, peak


def summarise_limits(
    cells: list[LimitCell], rows: dict[str, LeaderboardRow], metric: str = "peak_torque"
) -> list[LimitEntry]:
    """The table's lines from the stored rows (cells without a row are left out)."""
    groups: dict[tuple, list[tuple[float, bool, float, LeaderboardRow]]] = {}
    for cell in cells:
        row = rows.get(cell.spec.key)
        if row is not None:
            where = (cell.controller, cell.task, cell.limit, cell.setting)
            groups.setdefault(where, []).append((*_judged(row, metric), row))
    out = []
    for (controller, task, limit, setting), runs in groups.items():
        ok = sorted((r for r in runs if r[1]), key=lambda r: r[0])
        tracked = [r for r in runs if not r[3].diverged]  # a diverged run's peak stops at its divergence
        out.append(
            LimitEntry(
                controller,
                task,
                limit,
                setting,
                runs=len(runs),
                feasible=len(ok),
                best_cost=ok[0][0] if ok else None,
                median_cost=float(np.median([r[0] for r in ok])) if ok else None,
                mse=tuple(ok[0][3].mse) if ok else None,
                least_peak=min(r[2] for r in (tracked or runs)),
            )
        )
    return out


NMPC_LABEL = "nmpc (default weights, hard bound)"


def nmpc_entries(tasks, limits, metric: str = "peak_torque") -> list[LimitEntry]:
    """The NMPC at its default weights with the limit as a hard bound of every solve (and a saturating
    actuator at it): one episode per task and limit, no tuning (its episodes cost seconds). Needs casadi."""
    from wmr_gym import make_problem
    from wmr_gym.controllers.nmpc import NMPC_DEFAULT, NMPCController, NMPCSettings

    field = SATURATES[metric]  # the PlantOptions field, which NMPCSettings names the same
    out = []
    for task in tasks:
        for limit in limits:
            problem = make_problem(task, controller="nmpc", plant={field: float(limit)})
            settings = NMPCSettings(**{field: float(limit)})
            controller = NMPCController(np.array(NMPC_DEFAULT)[None], problem.robot, settings=settings)
            r = problem.run(controller)
            peak = float(getattr(r, metric)[0])
            ok = not bool(r.diverged[0]) and peak <= limit * (1 + 1e-9)
            cost = float(r.cost[0])
            out.append(LimitEntry(NMPC_LABEL, task, float(limit), "saturating", runs=1, feasible=int(ok),
                                  best_cost=cost if ok else None, median_cost=cost if ok else None,
                                  mse=tuple(float(v) for v in r.mse[0]) if ok else None,
                                  least_peak=peak))  # fmt: skip
    return out


def winners(entries: list[LimitEntry]) -> dict[tuple[str, float, str], str | None]:
    """(task, limit, setting) -> the controller with the lowest median feasible cost (None: none feasible)."""
    best: dict[tuple[str, float, str], tuple[float, str] | None] = {}
    for e in entries:
        key = (e.task, e.limit, e.setting)
        best.setdefault(key, None)
        if e.median_cost is not None and (best[key] is None or e.median_cost < best[key][0]):
            best[key] = (e.median_cost, e.controller)
    return {k: (None if v is None else v[1]) for k, v in best.items()}


CSV_HEADER = (
    "controller",
    "task",
    "limit",
    "setting",
    "runs",
    "feasible",
    "best_cost",
    "median_cost",
    "mse_x",
    "mse_y",
    "mse_theta",
    "least_peak",
)


def write_csv(entries: list[LimitEntry], path: Path) -> None:
    with atomic_open(path) as fh:
        w = csv.writer(fh)
        w.writerow(CSV_HEADER)
        for e in entries:
            mse = e.mse or (None, None, None)
            w.writerow([e.controller, e.task, e.limit, e.setting, e.runs, e.feasible, e.best_cost, e.median_cost, *mse,
                        e.least_peak])  # fmt: skip


def _cell_text(e: LimitEntry | None, unit: str) -> str:
    if e is None:
        return "-"
    if e.feasible == 0:
        return f"infeasible (least peak {e.least_peak:.1f} {unit})"
    return f"{e.median_cost:.3g} ({e.feasible}/{e.runs})"


def report_markdown(entries: list[LimitEntry], config: LimitsConfig, compute: list[dict] = ()) -> str:
    """The report: per task and setting a controller x limit table of median feasible costs, and the winners;
    then each controller's per-step compute (``compute``: :func:`wmr_gym.bench.compute_rows`)."""
    index = {(e.controller, e.task, e.limit, e.setting): e for e in entries}
    lines = [
        f"# Tracking within limits of {config.metric}",
        "",
        f"{config.tuner}, {config.budget} episodes per run, seeds {list(config.seeds)}. Each entry: the median "
        f"tracking cost of the feasible runs (within the limit and not diverged; feasible/runs); 'infeasible' gives "
        f"the least {config.metric} any run reached.",
        "",
    ]
    win = winners(entries)
    for task in config.tasks:
        for setting in config.settings:
            heads = " | ".join(f"{x:g} {config.unit}" for x in config.limits)
            lines += [f"## {task}, {setting}", "", f"| controller | {heads} |"]
            lines.append("|---|" + "---:|" * len(config.limits))
            extra = [NMPC_LABEL] if setting == "saturating" and any(e.controller == NMPC_LABEL for e in entries) else []
            for c in (*config.controllers, *extra):
                cells = [_cell_text(index.get((c, task, x, setting)), config.unit) for x in config.limits]
                lines.append(f"| {c} | " + " | ".join(cells) + " |")
            named = [f"{x:g} {config.unit}: {win.get((task, x, setting)) or 'none feasible'}" for x in config.limits]
            lines += ["", "Winner: " + "; ".join(named) + ".", ""]
    if compute:
        from tuners.reporting.compute import compute_lines

        lines += compute_lines(list(compute), config.tasks[0])
    return "\n".join(lines) + "\n"


class Limits(Experiment):
    """The torque-limits table (module docstring)."""

    prog = "python -m tuners.limits"
    description = __doc__.splitlines()[0]
    store_name = "limits.sqlite"
    default_out = "runs/limits"
    runner = staticmethod(run_cell)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        p.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS), help="comma-separated controllers")
        p.add_argument("--tasks", default=",".join(DEFAULT_TASKS), help="comma-separated tasks")
        p.add_argument("--limits", default=",".join(f"{x:g}" for x in DEFAULT_LIMITS), help="limits (N m, or N)")
        p.add_argument("--metric", default="peak_torque", choices=list(SATURATES), help="the limited quantity")
        p.add_argument("--settings", default=",".join(SETTINGS), help=f"comma-separated, of {', '.join(SETTINGS)}")
        p.add_argument("--seeds", default="0-4", help="seeds, e.g. 0-4 or 1,3")
        p.add_argument("--budget", type=int, default=1000, help="episodes per run")
        p.add_argument("--tuner", default="igwo", help="the tuner of every run")
        p.add_argument("--quick", action="store_true", help="2 controllers, 1 task, 2 limits, 1 seed, 60 episodes")
        p.add_argument("--nmpc", action=argparse.BooleanOptionalAction, default=None,
                       help="add the NMPC at its default weights, the limit a hard bound (default: when casadi is "
                            "installed and the saturating setting is run; seconds an episode)")  # fmt: skip

    def configure(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> LimitsConfig:
        """The grid the flags ask for."""
        try:
            limits = parse_limits(args.limits)
            seeds = tuple(parse_seeds(args.seeds))
        except ValueError as exc:
            parser.error(str(exc))
        chosen = {}
        for flag, text, valid in (
            ("--controllers", args.controllers, available_controllers()),
            ("--tasks", args.tasks, available_tasks()),
            ("--settings", args.settings, SETTINGS),
        ):
            items = unique(names(text), flag)
            bad = [x for x in items if x not in valid]
            if bad or not items:
                parser.error(f"{flag}: unknown {bad or 'none given'}; valid: {', '.join(valid)}")
            chosen[flag] = tuple(items)
        try:
            args.tuner = resolve_tuner(args.tuner)
        except ValueError as exc:
            parser.error(str(exc))
        if args.budget < 1:
            parser.error(f"--budget must be >= 1, got {args.budget}")
        config = LimitsConfig(chosen["--controllers"], chosen["--tasks"], limits, chosen["--settings"], seeds,
                              args.budget, args.tuner, args.metric)  # fmt: skip
        if args.quick:
            config = replace(config, controllers=config.controllers[:2], tasks=config.tasks[:1],
                             limits=config.limits[-2:], seeds=config.seeds[:1], budget=60)  # fmt: skip
        return config

    def cells(self, args: argparse.Namespace, plan: LimitsConfig) -> list[CellSpec]:
        return [c.spec for c in limit_cells(plan)]

    def report(self, args: argparse.Namespace, plan: LimitsConfig, cells, finished: Finished) -> None:
        """limits.csv and report.md."""
        entries = summarise_limits(limit_cells(plan), finished.rows, plan.metric)
        with_nmpc = _wants_nmpc(args, plan)
        if with_nmpc:
            entries += nmpc_entries(plan.tasks, plan.limits, plan.metric)
        write_csv(entries, finished.out / "limits.csv")
        from wmr_gym.bench import compute_rows

        compute = compute_rows((*plan.controllers, *("nmpc",) * with_nmpc), plan.tasks[0])
        text = report_markdown(entries, plan, compute)
        atomic_write(finished.out / "report.md", text)
        print(text)
        print(f"{len(cells)} cells in {finished.wall_time:.1f} s; table in {finished.out / 'limits.csv'}",
              file=sys.stderr)  # fmt: skip


def _wants_nmpc(args: argparse.Namespace, plan: LimitsConfig) -> bool:
    """--nmpc, or by default when casadi is installed and the saturating setting is in the table."""
    if args.nmpc is not None:
        return bool(args.nmpc)
    if "saturating" not in plan.settings:
        return False
    try:
        import casadi  # noqa: F401
    except ImportError:
        return False
    return True


EXPERIMENT = Limits()
STORE_NAME = Limits.store_name


def parse_args(argv=None) -> tuple[argparse.Namespace, LimitsConfig]:
    """The flags and the grid they ask for; bad input exits 2 with a message, before any work."""
    return driver.parse(EXPERIMENT, argv)


def run(args: argparse.Namespace, config: LimitsConfig) -> int:
    return driver.run_experiment(EXPERIMENT, args, config)


def main(argv=None) -> int:
    return driver.main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
