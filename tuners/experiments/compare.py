"""Equal-budget comparison of tuners across seeds and tasks: ``python -m tuners.compare``.

With no flags it runs the default experiment (IGWO, GWO, PSO, PPO and the reference
optimisers CMA-ES, DE, NGOpt and random search, on the S-shape, 10 seeds, 1,000 episodes
each, on all cores) and prints the leaderboard. A default tuner whose extra is not installed
(PPO: ``rl``; NGOpt: ``hpo``) is left out with one line that names the extra.
Results go to ``--out`` (default ``runs/compare``):

* ``leaderboard.sqlite``: one row per finished cell, stored as cells finish
  (:mod:`tuners.harness.store`; ``--export jsonl,csv`` also writes it as JSON lines and CSV);
* ``summary.md``, ``summary.csv``: the statistics of the whole store;
* ``convergence_<task>_<budget>.png`` and the anytime figures, per grid.

Interrupting (even with ``SIGKILL``) keeps every finished row; ``--resume`` then
skips the stored cells (and, with ``--checkpoint-every N``, continues a cell that
was cut short from its checkpoint). ``--x0 paper`` (or ``FILE.json``) warm-starts
every tuner. Several processes started on one ``--out`` (the later
ones with ``--resume``) share the cells and store each once. Bad flags print a
message and exit with 2 before any work.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import shutil
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from tuners.analysis.summary import summarise
from tuners.contract.registry import available_tuners, load_plugin, make_tuner, resolve_tuner, tuner_class
from tuners.harness import experiment as driver
from tuners.harness.cells import CellSpec, run_cell
from tuners.harness.cli import names, parse_seeds, unique
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.export import EXPORT_FORMATS, export
from tuners.harness.problems import PROBLEMS, REPORTED
from tuners.harness.rows import LeaderboardRow
from tuners.reporting.anytime import anytime_markdown, plot_anytime
from tuners.reporting.scores import aggregate_markdown, plot_profiles
from tuners.reporting.summary import plot_convergence, to_csv, to_markdown, to_text
from wmr_gym.atomic import atomic_write

#: The default comparison: the paper's family, PPO, the reference optimisers. Not the gradient tuners, whose
#: complex twins compile for minutes on a first run (``--tuners gradient,difftune`` adds them). A default
#: tuner whose extra is missing is left out with one line naming the extra.
DEFAULT_TUNERS = ("igwo", "gwo", "pso", "ppo", "cma", "de", "ngopt", "random")
DEFAULT_TASKS = ("s_shape",)
DEFAULT_SEEDS = "0-9"
DEFAULT_BUDGET = 1000
#: The noise of ``--noisy``: the robust preset's sensor noise (1 mm, 0.005 m/s and rad/s) and a disturbance torque
#: redrawn in +-0.2 N m at every evaluation.
NOISY_PLANT = {"pose_noise_sd": 1e-3, "velocity_noise_sd": 5e-3, "disturbance_torque": 0.2}


#: The study's problems a comparison also takes as ``--tasks`` (:mod:`tuners.harness.problems`): those
#: that are not a plain task in the paper's box (whose names are the task names) and are not a mean over
#: scenarios.
STUDY_TASKS: tuple[str, ...] = tuple(n for n in REPORTED if PROBLEMS[n].family != "paper")


def task_problem(task: str, *, dt: float | None = None, noisy: bool = False) -> dict:
    """The ``CellSpec.problem`` of a ``--tasks`` entry: a task in the paper's box, or a study problem (its
    controller, box, scales and limits, and the task it runs, under ``"task"``); ``dt`` and the noisy twin on top.
    """
    problem: dict = {}
    if task in STUDY_TASKS:
        study = PROBLEMS[task]
        problem = {**study.options(), "task": study.task}
        if "log_scale" in problem:
            problem["log_scale"] = list(problem["log_scale"])  # as the row's JSON will read it back
        if study.constraints:
            problem["constraints"] = dict(study.constraints)
    if dt is not None:
        problem["sim"] = {**problem.get("sim", {}), "dt": dt}
    if noisy:
        problem = {**problem, "noisy": True, "plant": dict(NOISY_PLANT)}
    return problem


def parse_variant(text: str) -> tuple[str, str, dict]:
    """'igwo2=igwo:shared_draw=false,population=30' -> ('igwo2', 'igwo', {...}); values read as JSON."""
    import json

    label, sep, rest = text.partition("=")
    if not sep or not label.strip() or not rest.strip():
        raise ValueError("expected LABEL=TUNER[:KEY=VALUE,...]")
    algorithm, _, opts = rest.partition(":")
    options = {}
    for item in filter(None, (o.strip() for o in opts.split(","))):
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise ValueError(f"bad option {item!r}; expected KEY=VALUE")
        try:
            options[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            options[key.strip()] = value
    return label.strip(), algorithm.strip(), options


class Compare(Experiment):
    """The equal-budget comparison (module docstring): cells of tuner x task x budget x seed."""

    prog = "python -m tuners.compare"
    description = "Equal-budget comparison of tuners of the WMR hybrid controller's gains."
    store_name = "leaderboard.sqlite"
    default_out = "runs/compare"
    runner = staticmethod(run_cell)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--tuners",
            default=None,
            help=f"comma-separated tuner names (or variants); default {','.join(DEFAULT_TUNERS)}, less those "
            "whose extra is not installed",
        )
        p.add_argument(
            "--variant",
            action="append",
            default=[],
            metavar="LABEL=TUNER[:KEY=VALUE,...]",
            help="a named variant of a tuner for --tuners, e.g. igwo2=igwo:shared_draw=false",
        )
        p.add_argument(
            "--tasks",
            default=",".join(DEFAULT_TASKS),
            help=f"comma-separated task names, or the study's problems ({', '.join(STUDY_TASKS)}: their controller, "
            "box, scales and limit)",
        )
        p.add_argument("--seeds", default=DEFAULT_SEEDS, help="e.g. 0-4 or 0,1,7")
        p.add_argument("--budget", default=str(DEFAULT_BUDGET), help="evaluations per cell; several: 300,600")
        p.add_argument(
            "--population", type=int, default=None, help="population of the population-based tuners; None: each's own"
        )
        p.add_argument("--dt", type=float, default=None, help="control period of the simulation, s; None: 0.02")
        p.add_argument(
            "--noisy",
            action="store_true",
            help="tune on the noisy twin (wmr_gym.NoisyObjective: new sensor noise and disturbance at every "
            f"evaluation, {NOISY_PLANT}); each run is scored by its final gains on the deterministic twin",
        )
        p.add_argument(
            "--plugin",
            action="append",
            default=[],
            help="import a MODULE or a FILE.py first, here and in every worker (it may register tuners)",
        )
        p.add_argument(
            "--export",
            default="",
            metavar="FORMATS",
            help="also write the whole store as: jsonl (OUT/leaderboard.jsonl, a row per cell), csv "
            "(OUT/leaderboard.csv, a row per cell, and OUT/best_so_far.csv, best so far per evaluation), ioh "
            "(IOHprofiler files under OUT/ioh/, needs the 'bench' extra); comma-separated",
        )
        p.add_argument(
            "--x0",
            default=None,
            metavar="paper|FILE.json",
            help="warm-start every tuner: 'paper' (the published gains) or a JSON list of gain vectors",
        )
        p.add_argument(
            "--checkpoint-every",
            type=int,
            default=0,
            metavar="N",
            help="write each running cell's checkpoint every N tells (OUT/checkpoints/); --resume continues a "
            "cell from its checkpoint; 0: none",
        )

    def configure(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[CellSpec]:
        """The cells the flags ask for (the plan)."""
        plugins = _load_plugins(parser, args.plugin)
        variants = _variants(parser, args.variant)
        tuners, tasks, seeds, budgets = _grid_flags(parser, args, variants)
        args.export = _export_formats(parser, args.export)
        x0 = read_x0(parser, args.x0)
        if x0 is not None and any(t in STUDY_TASKS for t in tasks):
            parser.error("--x0 warm-starts the paper's 11 gains in the paper's box; not with a study problem")
        problems = {task: task_problem(task, dt=args.dt, noisy=args.noisy) for task in tasks}
        if args.checkpoint_every < 0:
            parser.error(f"--checkpoint-every must be >= 0 (0: no checkpoints), got {args.checkpoint_every}")
        settings = _tuner_settings(parser, tuners, variants, args.population, x0)
        cells = []
        for task in tasks:
            for budget in budgets:
                for tuner in tuners:
                    algorithm, opts = settings[tuner]
                    for seed in seeds:
                        cell = CellSpec(tuner, task, seed, budget, opts, problems[task], tuple(plugins), algorithm, x0)
                        cells.append(_with_checkpoints(cell, Path(args.out), args))
        return cells

    def cells(self, args: argparse.Namespace, plan: list[CellSpec]) -> list[CellSpec]:
        return plan

    def before_run(self, args: argparse.Namespace, plan, cells) -> None:
        out = Path(args.out)
        if args.fresh:
            for pattern in REPORT_FILES:
                for stale in out.glob(pattern):
                    stale.unlink()
            shutil.rmtree(out / CHECKPOINTS, ignore_errors=True)

    def report(self, args: argparse.Namespace, plan, cells, finished: Finished) -> None:
        """Summarise the whole store (every grid run into it)."""
        out, rows = finished.out, list(finished.rows.values())
        grids = {(r.task, r.budget) for r in rows} - {(c.task, c.budget) for c in cells}
        print()
        print(write_report(rows, out))
        if grids:
            print(f"the summary covers the whole store: also {len(grids)} (task, budget) grid(s) of earlier runs")
        ran = finished.run
        print(f"{ran.ran} cells run in {ran.wall_time:.1f} s; results in {out}/ (summary.md, summary.csv, *.png)")
        for path in export(rows, args.export, out) if args.export else []:
            print(f"exported {path}")


EXPERIMENT = Compare()


def build_parser() -> argparse.ArgumentParser:
    return driver.build_parser(EXPERIMENT)


def parse_args(argv=None) -> tuple[argparse.Namespace, list[CellSpec]]:
    """The flags and the cells they ask for; bad input exits 2 with a message, before any work."""
    return driver.parse(EXPERIMENT, argv)


def _load_plugins(parser: argparse.ArgumentParser, given: list[str]) -> list[str]:
    plugins = []
    for plugin in given:
        try:
            plugins.append(load_plugin(plugin))
        except (Exception, SystemExit) as exc:  # a plugin that fails in any way (even sys.exit) names itself
            parser.error(f"--plugin {plugin}: {type(exc).__name__}: {exc}")
    return plugins


def _variants(parser: argparse.ArgumentParser, given: list[str]) -> dict[str, tuple[str, dict]]:
    """--variant LABEL=TUNER:KEY=VALUE,...: {label: (algorithm, options)}, each checked by building it."""
    variants = {}
    for text in given:
        try:
            label, algorithm, options = parse_variant(text)
        except ValueError as exc:
            parser.error(f"--variant {text!r}: {exc}")
        try:
            algorithm = resolve_tuner(algorithm)
        except ValueError as exc:
            parser.error(f"--variant {text!r}: {exc}")
        if label in available_tuners():
            parser.error(f"--variant {text!r}: the label {label!r} is a registered tuner; name the variant otherwise")
        if label in variants:
            parser.error(f"--variant {text!r}: the label {label!r} is given twice")
        try:
            make_tuner(algorithm, **options)
        except ValueError as exc:
            parser.error(f"--variant {text!r}: {exc}")
        variants[label] = (algorithm, options)
    return variants


def _installed(tuners: tuple[str, ...]) -> list[str]:
    """The tuners that can be built here; one line on stderr for each left out (its message names the extra)."""
    kept = []
    for name in tuners:
        try:
            make_tuner(name, seed=0)
        except ImportError as exc:
            print(f"left out {name}: {str(exc).splitlines()[0]}", file=sys.stderr)
            continue
        kept.append(name)
    return kept


def _grid_flags(parser: argparse.ArgumentParser, args: argparse.Namespace, variants: dict):
    """(tuners, tasks, seeds, budgets) of the flags, checked; also --population and --dt."""
    from wmr_gym import available_tasks

    if args.tuners is None:
        args.tuners = ",".join(_installed(DEFAULT_TUNERS))
    tuners, tasks = unique(names(args.tuners), "--tuners"), unique(names(args.tasks), "--tasks")
    if not tuners:
        parser.error(f"--tuners: none given; available: {', '.join(available_tuners())} (and --variant labels)")
    try:
        tuners = unique([resolve_tuner(t, tuple(variants)) for t in tuners], "--tuners")
    except ValueError as exc:
        parser.error(f"--tuners: {exc}")
    bad = [t for t in tasks if t not in available_tasks() and t not in STUDY_TASKS]
    if bad or not tasks:
        parser.error(
            f"unknown task(s) {bad}; available: {', '.join(available_tasks())}, and the study's problems "
            f"{', '.join(STUDY_TASKS)}"
        )
    try:
        seeds = parse_seeds(args.seeds)
    except ValueError as exc:
        parser.error(f"--seeds: {exc}")
    try:
        budgets = sorted({int(b) for b in args.budget.split(",") if b.strip()})
    except ValueError:
        parser.error(f"--budget must be integers, got {args.budget!r}")
    if not budgets or min(budgets) < 1:
        parser.error("--budget must be >= 1")
    if args.population is not None and args.population < 1:
        parser.error("--population must be >= 1")
    if args.dt is not None and not (0 < args.dt <= 0.5):
        parser.error("--dt must be in (0, 0.5] s")
    return tuners, tasks, seeds, budgets


def _export_formats(parser: argparse.ArgumentParser, text: str) -> list[str]:
    formats = names(text)
    bad = [f for f in formats if f not in EXPORT_FORMATS]
    if bad:
        parser.error(f"unknown --export format(s) {bad}; valid: {', '.join(EXPORT_FORMATS)}")
    if "ioh" in formats:
        try:
            import ioh  # noqa: F401
        except ImportError:
            parser.error("--export ioh needs the 'ioh' package: pip install -e '.[bench]'")
    return formats


def read_x0(parser: argparse.ArgumentParser, text: str | None) -> tuple[tuple[float, ...], ...] | None:
    """--x0: "paper" (the published gains as 11, ``wmr_gym.PAPER_GAINS``) or a JSON file of (k, 11) rows."""
    from wmr_gym import GAIN_NAMES, PAPER_GAINS

    if not text:
        return None
    if text == "paper":
        rows = [PAPER_GAINS.tolist()]
    else:
        try:
            data = json.loads(Path(text).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            parser.error(f"--x0 {text}: cannot read it as JSON ({exc})")
        rows = data.get("x0") if isinstance(data, dict) else data
        rows = [rows] if isinstance(rows, list) and rows and not isinstance(rows[0], list) else rows
        good = isinstance(rows, list) and rows and all(isinstance(r, list) for r in rows)
        if not good or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for r in rows for v in r):
            parser.error(f'--x0 {text}: expected a list of gain vectors (or {{"x0": [...]}}), numbers only')
        widths = sorted({len(r) for r in rows})
        if widths != [len(GAIN_NAMES)]:
            parser.error(f"--x0 {text}: rows of width {widths}; the gain vector has width {len(GAIN_NAMES)}")
        if not all(math.isfinite(v) for r in rows for v in r):
            parser.error(f"--x0 {text}: non-finite entries")
    return tuple(tuple(float(v) for v in r) for r in rows)


def _tuner_settings(parser, tuners: list[str], variants: dict, population: int | None, x0) -> dict:
    """(algorithm, options) per label; each tuner built once here with its options and warm start."""
    from wmr_gym import DEFAULT_GAIN_BOUNDS

    settings = {}
    for tuner in tuners:
        algorithm, opts = variants.get(tuner, (tuner, {}))
        opts = dict(opts)
        try:
            if population is not None and "population" in tuner_class(algorithm)(seed=0).options:
                opts.setdefault("population", population)
            built = make_tuner(algorithm, seed=0, **opts)
            if x0 is not None:  # the row limit is each tuner's; the clipping note is said once, below
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    built.check_x0(np.array(x0), np.array(DEFAULT_GAIN_BOUNDS))
        except (ValueError, ImportError) as exc:
            parser.error(f"--tuners {tuner}: {exc}")
        settings[tuner] = (algorithm, opts)
    lo, hi = np.array(DEFAULT_GAIN_BOUNDS).T
    if x0 is not None and not np.all((np.array(x0) >= lo) & (np.array(x0) <= hi)):
        print("note: --x0: rows outside the bounds are clipped into them", file=sys.stderr)
    return settings


def _with_checkpoints(cell: CellSpec, out: Path, args) -> CellSpec:
    """The cell with its checkpoint file under ``out/checkpoints/`` when --checkpoint-every is set."""
    if not args.checkpoint_every:
        return cell
    name = hashlib.sha1(cell.key.encode()).hexdigest()[:16]
    path = str(out / CHECKPOINTS / f"{name}.json")
    return replace(cell, checkpoint=path, checkpoint_every=args.checkpoint_every, resume_checkpoint=args.resume)


#: What the report derives from the store; removed on --fresh, so no figure of an earlier grid outlives it.
REPORT_FILES = ("summary.md", "summary.csv", "convergence_*.png", "ecdf_*.png", "fixed_budget_*.png", "profiles_*.png")
STORE_NAME = Compare.store_name
CHECKPOINTS = "checkpoints"


def write_report(rows: list[LeaderboardRow], out: Path) -> str:
    """summary.md (per task, anytime, across tasks), summary.csv and the figures; returns the terminal table."""
    summaries = summarise(rows)
    md = ["# Leaderboard\n", to_markdown(summaries), "## Anytime performance\n", anytime_markdown(rows)]
    md += ["## Across tasks\n", aggregate_markdown(rows)]
    atomic_write(out / "summary.md", "\n".join(md))
    atomic_write(out / "summary.csv", to_csv(summaries))
    for task, budget in sorted({(r.task, r.budget) for r in rows}):
        plot_convergence(rows, task, budget, out / f"convergence_{task}_{budget}.png")
        plot_anytime(rows, task, budget, out)
    for budget in sorted({r.budget for r in rows}):
        plot_profiles(rows, budget, out / f"profiles_{budget}.png")
    return to_text(summaries)


def run(args: argparse.Namespace, cells: list[CellSpec]) -> int:
    """Run the grid into ``--out``'s store, then summarise the whole store (every grid run into it)."""
    return driver.run_experiment(EXPERIMENT, args, cells)


def main(argv=None) -> int:
    return driver.main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
