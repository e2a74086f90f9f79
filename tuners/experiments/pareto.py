"""Tracking cost against peak torque and control effort: Pareto fronts, ``python -m tuners.pareto``.

For each task (S-shape by default) and seed it finds two fronts of the chosen
controller (the paper's hybrid by default), docs/design.md#constraints-and-pareto-fronts:

* **NSGA-II** (pymoo, the ``moo`` extra) on (log10 tracking cost, peak wheel
  torque) and on (log10 tracking cost, control effort), one batched simulation per
  generation, a diverged run infeasible (its peaks stop at its divergence); the
  front is the non-dominated set of every run it simulated that did not diverge.
* **A sweep of constrained runs** of one of our tuners (IGWO by default): one run
  per torque limit (Deb's feasibility rules); the front is the non-dominated set
  of the feasible best points, on both pairs of objectives.

Beside them: the paper's gains and the unconstrained optimum (the same tuner and
budget, no limit). The hypervolume of every front is taken in (log10 cost,
peak torque) and (log10 cost, effort) against a stated reference point
(``--ref-cost``, ``--ref-torque``, ``--ref-effort``); a point beyond it adds
nothing. Every run is a cell of ``pareto.sqlite`` (resumable, ``--jobs``,
``--scheduler``). Writes to ``--out``: ``fronts.csv``, ``hypervolume.csv``,
``pareto_<task>.png`` and ``report.md``. ``--quick`` checks the pipeline in
seconds; its numbers mean nothing.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from tuners.contract.registry import resolve_tuner
from tuners.harness import experiment as driver
from tuners.harness.cells import CellSpec, run_cell
from tuners.harness.cli import names, parse_limits, parse_seeds, unique
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.provenance import provenance
from tuners.harness.rows import LeaderboardRow, cell_key, make_row
from wmr_gym import PAPER_GAINS, available_controllers, available_tasks, make_objective
from wmr_gym.atomic import atomic_open, atomic_write

__all__ = ["FRONTS", "ParetoConfig", "ParetoCell", "Front", "run_nsga2", "fronts_of", "hypervolume", "main"]

#: The second objective of each front (the first is the tracking cost); SimResult fields.
FRONTS: tuple[str, ...] = ("peak_torque", "effort")
DEFAULT_SWEEP = (5.0, 10.0, 20.0, 50.0, 75.0, 100.0, 150.0, 200.0, 300.0, 400.0)


@dataclass(frozen=True)
class ParetoConfig:
    """What to run; the reference point is (ref_cost, ref_torque) or (ref_cost, ref_effort)."""

    tasks: tuple[str, ...] = ("s_shape",)
    controller: str = "lqr_fopid"
    seeds: tuple[int, ...] = (0, 1, 2)
    nsga_evaluations: int = 10_000
    nsga_population: int = 100
    sweep_limits: tuple[float, ...] = DEFAULT_SWEEP
    sweep_budget: int = 1000
    tuner: str = "igwo"
    ref_cost: float = 1e-2
    ref_torque: float = 500.0
    ref_effort: float = 500.0

    def reference(self, front: str) -> np.ndarray:
        """The reference point in (log10 cost, metric) of ``front``."""
        second = {"peak_torque": self.ref_torque, "effort": self.ref_effort}[front]
        return np.array([np.log10(self.ref_cost), second])


@dataclass(frozen=True)
class ParetoCell:
    """One NSGA-II run: ``front`` names its second objective."""

    task: str
    controller: str
    front: str
    seed: int
    evaluations: int
    population: int

    tuner = "nsga2"

    @property
    def budget(self) -> int:
        return self.evaluations

    @property
    def key(self) -> str:
        options = {"controller": self.controller, "front": self.front, "population": self.population}
        return cell_key("nsga2", self.task, self.seed, self.evaluations, options)


def run_nsga2(cell: ParetoCell, progress=None) -> LeaderboardRow:
    """NSGA-II on (log10 cost, ``cell.front``); the row's ``extra["points"]`` holds the non-dominated runs."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    objective = make_objective(cell.task, controller=cell.controller)
    archive: list[tuple[np.ndarray, np.ndarray]] = []

    class Bi(Problem):
        def __init__(self) -> None:
            b = objective.bounds
            super().__init__(n_var=b.shape[0], n_obj=2, n_ieq_constr=1, xl=b[:, 0], xu=b[:, 1])

        def _evaluate(self, x, out, *args, **kwargs):
            r = objective.evaluate(x)
            tracked = ~r.diverged  # a diverged run's peaks stop at its divergence: not a point of the front
            archive.append((x[tracked].copy(), _points(r.take(np.flatnonzero(tracked)))))
            out["F"] = np.stack([np.log10(r.cost), getattr(r, cell.front)], axis=1)
            out["G"] = np.where(tracked, -1.0, 1.0)[:, None]  # pymoo's constraint: diverged runs are infeasible
            if progress is not None:
                progress(x.shape[0])

    t0 = time.perf_counter()
    minimize(Bi(), NSGA2(pop_size=cell.population), ("n_eval", cell.evaluations), seed=cell.seed, verbose=False)
    xs = np.concatenate([a[0] for a in archive])
    pts = np.concatenate([a[1] for a in archive])
    keep = _non_dominated(pts[:, [0, 1 + FRONTS.index(cell.front)]])
    best = int(np.argmin(pts[:, 0]))
    found = SimpleNamespace(
        best_x=xs[best], best_cost=float(pts[best, 0]), evaluations=int(xs.shape[0]),
        wall_time=time.perf_counter() - t0, budget=cell.evaluations, history=[],
    )  # fmt: skip
    return make_row(
        found,
        tuner="nsga2",
        task=cell.task,
        seed=cell.seed,
        options={"controller": cell.controller, "front": cell.front, "population": cell.population},
        metrics={"mse": [float(v) for v in pts[best, 3:6]], "diverged": False},
        extra={"points": [[*map(float, pts[i]), *map(float, xs[i])] for i in keep]},
        provenance=provenance(),
    )


POINT_FIELDS = ("cost", "peak_torque", "effort", "mse_x", "mse_y", "mse_theta")


def _points(result) -> np.ndarray:
    """(n, 6): POINT_FIELDS of each run."""
    return np.column_stack([result.cost, result.peak_torque, result.effort, result.mse])


def _non_dominated(f: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of f (minimisation), in order of the first objective."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    if f.shape[0] == 0:
        return np.zeros(0, dtype=int)
    _, first = np.unique(f, axis=0, return_index=True)  # a point found twice is one point of the front
    first = np.sort(first)
    idx = first[np.asarray(NonDominatedSorting().do(f[first], only_non_dominated_front=True), dtype=int)]
    return idx[np.argsort(f[idx, 0], kind="stable")]


def hypervolume(cost: np.ndarray, second: np.ndarray, reference: np.ndarray) -> float:
    """Hypervolume of the points (log10 cost, second) against ``reference`` (pymoo's exact HV)."""
    from pymoo.indicators.hv import HV

    f = np.column_stack([np.log10(cost), second])
    f = f[np.all(f < reference, axis=1)]
    return float(HV(ref_point=reference)(f)) if f.shape[0] else 0.0


@dataclass(frozen=True)
class Front:
    """Non-dominated points of one source (``nsga2`` or ``sweep``), task, seed and second objective."""

    task: str
    seed: int
    front: str
    source: str
    points: np.ndarray  # (m, 6 + k): POINT_FIELDS, then the gains
    hypervolume: float


def sweep_cells(config: ParetoConfig) -> list[tuple[float | None, CellSpec]]:
    """(limit, cell) of every sweep run; limit None is the unconstrained optimum."""
    out = []
    for task in config.tasks:
        for seed in config.seeds:
            for limit in (None, *config.sweep_limits):
                problem: dict = {"controller": config.controller}
                if limit is not None:
                    problem["constraints"] = {"peak_torque": float(limit)}
                out.append((limit, CellSpec(config.tuner, task, seed, config.sweep_budget, {}, problem)))
    return out


def nsga_cells(config: ParetoConfig) -> list[ParetoCell]:
    return [
        ParetoCell(task, config.controller, front, seed, config.nsga_evaluations, config.nsga_population)
        for task in config.tasks
        for front in FRONTS
        for seed in config.seeds
    ]


def _sweep_point(row: LeaderboardRow) -> tuple[np.ndarray, bool]:
    """(POINT_FIELDS + gains, feasible) of a sweep row's best run."""
    c = row.extra.get("constraints")
    cost = row.best_cost if c is None else c["tracking_cost"]
    peaks = row.extra["peaks"]
    point = np.array([cost, peaks["peak_torque"], peaks["effort"], *row.mse, *row.best_gains])
    return point, (c is None or bool(c["feasible"])) and not row.diverged  # a diverged run met no limit


def fronts_of(config: ParetoConfig, rows: dict[str, LeaderboardRow]) -> tuple[list[Front], list[str]]:
    """Every front of the stored rows, and the notes on empty ones (with their least-violating run)."""
    fronts, notes = [], []
    for cell in nsga_cells(config):
        row = rows.get(cell.key)
        if row is not None:
            pts = np.array(row.extra["points"], dtype=float)
            k = 1 + FRONTS.index(cell.front)
            hv = hypervolume(pts[:, 0], pts[:, k], config.reference(cell.front))
            fronts.append(Front(cell.task, cell.seed, cell.front, "nsga2", pts, hv))
    runs: dict[tuple[str, int], list[tuple[float, np.ndarray, bool]]] = {}
    for limit, spec in sweep_cells(config):
        row = rows.get(spec.key)
        if row is not None and limit is not None:
            runs.setdefault((spec.task, spec.seed), []).append((limit, *_sweep_point(row)))
    for (task, seed), found in runs.items():
        ok = np.array([p for _, p, feasible in found if feasible])
        if ok.size == 0:
            limit, point, _ = min(found, key=lambda r: r[1][1])
            notes.append(
                f"{task}, seed {seed}: the sweep front is empty: no run met its torque limit; the least-violating "
                f"run (limit {limit:g} N m) peaked at {point[1]:.1f} N m with tracking cost {point[0]:.3g}"
            )
            continue
        for front in FRONTS:
            k = 1 + FRONTS.index(front)
            pts = ok[_non_dominated(np.column_stack([np.log10(ok[:, 0]), ok[:, k]]))]
            hv = hypervolume(pts[:, 0], pts[:, k], config.reference(front))
            fronts.append(Front(task, seed, front, "sweep", pts, hv))
    return fronts, notes


def write_fronts(fronts: list[Front], path: Path, param_names: tuple[str, ...]) -> None:
    with atomic_open(path) as fh:
        w = csv.writer(fh)
        w.writerow(["task", "seed", "front", "source", *POINT_FIELDS, *param_names])
        for f in fronts:
            for p in f.points:
                w.writerow([f.task, f.seed, f.front, f.source, *(float(v) for v in p)])


def write_hypervolumes(fronts: list[Front], config: ParetoConfig, path: Path) -> None:
    with atomic_open(path) as fh:
        w = csv.writer(fh)
        w.writerow(["task", "seed", "front", "source", "points", "hypervolume", "ref_log10_cost", "ref_second"])
        for f in fronts:
            ref = config.reference(f.front)
            w.writerow([f.task, f.seed, f.front, f.source, len(f.points), f.hypervolume, ref[0], ref[1]])


def markers(task: str, config: ParetoConfig, rows: dict[str, LeaderboardRow]) -> dict[str, list[np.ndarray]]:
    """The paper's gains (hybrid only) and the unconstrained optimum of each seed, as POINT_FIELDS."""
    out: dict[str, list[np.ndarray]] = {"unconstrained optimum": []}
    if config.controller == "lqr_fopid":
        r = make_objective(task).evaluate(np.asarray(PAPER_GAINS)[None])
        out["paper gains"] = [_points(r)[0]]
    for limit, spec in sweep_cells(config):
        row = rows.get(spec.key)
        if limit is None and spec.task == task and row is not None:
            out["unconstrained optimum"].append(_sweep_point(row)[0][:6])
    return out


def plot_task(task: str, fronts: list[Front], marks: dict[str, list[np.ndarray]], path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2))  # off-screen, no pyplot state (as tuners.reporting.plotting)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(FRONTS))
    styles = {"nsga2": ("tab:blue", "NSGA-II"), "sweep": ("tab:orange", "constrained sweep")}
    for ax, front in zip(axes, FRONTS, strict=True):
        k = 1 + FRONTS.index(front)
        for source, (color, label) in styles.items():
            mine = [f for f in fronts if f.task == task and f.front == front and f.source == source]
            for i, f in enumerate(mine):  # the staircase that bounds what the front dominates
                p = f.points[np.argsort(f.points[:, k], kind="stable")]
                ax.step(p[:, k], p[:, 0], where="post", color=color, alpha=0.8, marker=".",
                        label=label if i == 0 else None)  # fmt: skip
        for (name, pts), marker in zip(marks.items(), ("*", "X"), strict=False):
            if pts:
                arr = np.array(pts)
                ax.scatter(arr[:, k], arr[:, 0], marker=marker, s=120, color="k" if marker == "*" else "tab:red",
                           zorder=5, label=name)  # fmt: skip
        ax.set_yscale("log")
        if front == "effort":  # efforts span decades; peak torques do not
            ax.set_xscale("log")
        ax.set_xlabel({"peak_torque": "peak wheel torque (N m)", "effort": "control effort mean |u|^2/4"}[front])
        ax.set_ylabel("tracking cost")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{task}: tracking cost against what it demands of the actuators")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def report_markdown(fronts: list[Front], notes: list[str], config: ParetoConfig) -> str:
    lines = [
        "# Pareto fronts: tracking cost against peak torque and control effort",
        "",
        f"Controller {config.controller}; NSGA-II {config.nsga_evaluations} evaluations (population "
        f"{config.nsga_population}); sweep: {config.tuner}, {config.sweep_budget} episodes per limit, limits "
        f"{', '.join(f'{x:g}' for x in config.sweep_limits)} N m; seeds {list(config.seeds)}.",
        f"Hypervolume in (log10 cost, peak torque N m) against ({np.log10(config.ref_cost):g}, {config.ref_torque:g}) "
        f"and in (log10 cost, effort) against ({np.log10(config.ref_cost):g}, {config.ref_effort:g}).",
        "",
        "| task | front | source | seeds | points (median) | hypervolume median [min, max] |",
        "|---|---|---|---:|---:|---:|",
    ]
    groups: dict[tuple[str, str, str], list[Front]] = {}
    for f in fronts:
        groups.setdefault((f.task, f.front, f.source), []).append(f)
    for (task, front, source), fs in sorted(groups.items()):
        hv = np.array([f.hypervolume for f in fs])
        n = int(np.median([len(f.points) for f in fs]))
        lines.append(f"| {task} | {front} | {source} | {len(fs)} | {n} | {np.median(hv):.4g} [{hv.min():.4g}, "
                     f"{hv.max():.4g}] |")  # fmt: skip
    lines += [""] + [f"- {n}" for n in notes]
    return "\n".join(lines) + "\n"


def _runner(cell, progress=None) -> LeaderboardRow:
    """Both kinds of cell on one grid."""
    return run_nsga2(cell, progress) if isinstance(cell, ParetoCell) else run_cell(cell, progress)


class Pareto(Experiment):
    """The tracking-against-torque fronts (module docstring): NSGA-II runs and a constrained sweep on one grid."""

    prog = "python -m tuners.pareto"
    description = __doc__.splitlines()[0]
    store_name = "pareto.sqlite"
    default_out = "runs/pareto"
    runner = staticmethod(_runner)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        d = ParetoConfig()
        p.add_argument("--tasks", default="s_shape", help="comma-separated tasks")
        p.add_argument("--controller", default=d.controller, help="the controller whose parameters are tuned")
        p.add_argument("--seeds", default="0-2", help="seeds of every run")
        p.add_argument("--nsga-evaluations", type=int, default=d.nsga_evaluations, help="episodes per NSGA-II run")
        p.add_argument("--nsga-population", type=int, default=d.nsga_population, help="NSGA-II population")
        p.add_argument("--sweep", default=",".join(f"{x:g}" for x in DEFAULT_SWEEP), help="torque limits, N m")
        p.add_argument("--sweep-budget", type=int, default=d.sweep_budget, help="episodes per constrained run")
        p.add_argument("--tuner", default=d.tuner, help="the tuner of the sweep")
        p.add_argument("--ref-cost", type=float, default=d.ref_cost, help="reference point: tracking cost")
        p.add_argument("--ref-torque", type=float, default=d.ref_torque, help="reference point: peak torque, N m")
        p.add_argument("--ref-effort", type=float, default=d.ref_effort, help="reference point: effort")
        p.add_argument("--quick", action="store_true", help="1 seed, 200 NSGA-II episodes, 2 limits of 60 episodes")

    def configure(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> ParetoConfig:
        """The runs the flags ask for."""
        try:
            import pymoo  # noqa: F401
        except ImportError:
            parser.error("NSGA-II needs pymoo: pip install 'wmrtrack[moo]'")
        tasks = unique(names(args.tasks), "--tasks")
        bad = [t for t in tasks if t not in available_tasks()]
        if bad or not tasks:
            parser.error(f"--tasks: unknown {bad or 'none given'}; valid: {', '.join(available_tasks())}")
        if args.controller not in available_controllers():
            parser.error(f"unknown controller {args.controller!r}; valid: {', '.join(available_controllers())}")
        try:
            args.tuner = resolve_tuner(args.tuner)
        except ValueError as exc:
            parser.error(str(exc))
        try:
            seeds = tuple(parse_seeds(args.seeds))
            sweep = parse_limits(args.sweep)
        except ValueError as exc:
            parser.error(str(exc))
        if args.nsga_population < 2 or args.nsga_evaluations < args.nsga_population or args.sweep_budget < 1:
            parser.error("need --nsga-population >= 2, --nsga-evaluations >= --nsga-population, --sweep-budget >= 1")
        for flag in ("ref_cost", "ref_torque", "ref_effort"):
            value = getattr(args, flag)
            if not (np.isfinite(value) and value > 0):
                parser.error(f"--{flag.replace('_', '-')} must be finite and > 0, got {value}")
        config = ParetoConfig(tuple(tasks), args.controller, seeds, args.nsga_evaluations, args.nsga_population,
                              sweep, args.sweep_budget, args.tuner, args.ref_cost, args.ref_torque,
                              args.ref_effort)  # fmt: skip
        if args.quick:
            config = ParetoConfig(config.tasks, config.controller, seeds[:1], 200, 20, sweep[-2:], 60, config.tuner,
                                  config.ref_cost, config.ref_torque, config.ref_effort)  # fmt: skip
        return config

    def cells(self, args: argparse.Namespace, plan: ParetoConfig) -> list:
        return [*nsga_cells(plan), *(spec for _, spec in sweep_cells(plan))]

    def report(self, args: argparse.Namespace, plan: ParetoConfig, cells, finished: Finished) -> None:
        """fronts.csv, hypervolume.csv, a figure per task and report.md."""
        out, rows = finished.out, finished.rows
        fronts, notes = fronts_of(plan, rows)
        param_names = make_objective(plan.tasks[0], controller=plan.controller).param_names
        write_fronts(fronts, out / "fronts.csv", param_names)
        write_hypervolumes(fronts, plan, out / "hypervolume.csv")
        for task in plan.tasks:
            plot_task(task, fronts, markers(task, plan, rows), out / f"pareto_{task}.png")
        text = report_markdown(fronts, notes, plan)
        atomic_write(out / "report.md", text)
        print(text)
        print(f"{len(cells)} runs in {finished.wall_time:.1f} s; fronts in {out / 'fronts.csv'}", file=sys.stderr)


EXPERIMENT = Pareto()
STORE_NAME = Pareto.store_name


def parse_args(argv=None) -> tuple[argparse.Namespace, ParetoConfig]:
    """The flags and the runs they ask for; bad input exits 2 with a message, before any work."""
    return driver.parse(EXPERIMENT, argv)


def run(args: argparse.Namespace, config: ParetoConfig) -> int:
    return driver.run_experiment(EXPERIMENT, args, config)


def main(argv=None) -> int:
    return driver.main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
