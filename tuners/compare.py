"""Equal-budget comparison of tuners across seeds and tasks: ``python -m tuners.compare``.

With no flags it runs the default experiment (IGWO, GWO, PSO, PPO and the
reference optimisers CMA-ES, DE and random search on the S-shape, 30 seeds, 1,000
episodes each, on all cores) in under two minutes and prints the leaderboard.
Results go to ``--out`` (default ``runs/compare``):

* ``leaderboard.jsonl``: one row per finished cell, appended as cells finish;
* ``summary.md``, ``summary.csv``: the per-task statistics;
* ``convergence_<task>_<budget>.png``: best cost against episodes, per tuner.

Interrupting keeps every finished row; ``--resume`` then skips the finished
cells and never duplicates a row. Bad flags print a message and exit with 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from tuners.aggregate import aggregate_markdown, plot_profiles
from tuners.anytime import anytime_markdown, plot_anytime
from tuners.cells import CellSpec, run_cell
from tuners.export import EXPORT_FORMATS, export
from tuners.leaderboard import LeaderboardRow, StoreNotEmpty, open_store
from tuners.registry import available_tuners, load_plugin, make_tuner, tuner_class
from tuners.summary import plot_convergence, summarise, to_csv, to_markdown, to_text

DEFAULT_TUNERS = ("igwo", "gwo", "pso", "ppo", "cma", "de", "random")
DEFAULT_TASKS = ("s_shape",)
DEFAULT_SEEDS = "0-29"
DEFAULT_BUDGET = 1000


def parse_seeds(text: str) -> list[int]:
    """'0-4' -> [0, 1, 2, 3, 4]; '1,3,9' -> [1, 3, 9]; '5' -> [5]."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part[1:]:
            lo, hi = part.split("-", 1) if not part.startswith("-") else (part, part)
            a, b = int(lo), int(hi)
            if b < a:
                raise ValueError(f"empty seed range {part!r}")
            seeds.extend(range(a, b + 1))
        else:
            seeds.append(int(part))
    if not seeds:
        raise ValueError("no seeds given")
    if any(s < 0 for s in seeds):
        raise ValueError("seeds must be >= 0")
    return sorted(set(seeds))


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


def _names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _out_problem(out: Path) -> str | None:
    """Why results could not be written under ``out`` (None if they can): checked before any work."""
    if out.exists() and not out.is_dir():
        return "exists and is not a folder"
    parent = out
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        return f"{parent} is a file, so no folder can be made under it"
    try:  # a real write, not a permission check: a read-only filesystem refuses root too
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".wmrtrack-write-check-"):
            pass
    except OSError as exc:
        return f"{parent} is not writable ({exc.strerror or exc})"
    return None


def _unique(names: list[str], flag: str) -> list[str]:
    """The names in order without repeats; a repeat is dropped with a note (it would run its cells twice)."""
    out = list(dict.fromkeys(names))
    if len(out) < len(names):
        repeated = sorted({n for n in names if names.count(n) > 1})
        print(f"note: {flag} lists {', '.join(repeated)} more than once; each runs once", file=sys.stderr)
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m tuners.compare",
        description="Equal-budget comparison of tuners of the WMR hybrid controller's gains.",
    )
    p.add_argument("--tuners", default=",".join(DEFAULT_TUNERS), help="comma-separated tuner names (or variants)")
    p.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="LABEL=TUNER[:KEY=VALUE,...]",
        help="a named variant of a tuner for --tuners, e.g. igwo2=igwo:shared_draw=false",
    )
    p.add_argument("--tasks", default=",".join(DEFAULT_TASKS), help="comma-separated task names")
    p.add_argument("--seeds", default=DEFAULT_SEEDS, help=f"e.g. 0-4 or 0,1,7 (default {DEFAULT_SEEDS})")
    p.add_argument("--budget", default=str(DEFAULT_BUDGET), help="evaluations per cell; several: 300,600")
    p.add_argument("--population", type=int, default=None, help="population of the population-based tuners")
    p.add_argument("--dt", type=float, default=None, help="control period of the simulation, s (default 0.02)")
    p.add_argument("--out", default="runs/compare", help="output folder (default runs/compare)")
    p.add_argument("--jobs", type=int, default=-1, help="parallel worker processes (joblib); -1: all cores")
    p.add_argument(
        "--scheduler",
        default=None,
        help="run the cells on a Dask cluster: a scheduler address (tcp://host:8786) or 'local' for a "
        "LocalCluster of --jobs workers (needs the 'dist' extra)",
    )
    p.add_argument("--resume", action="store_true", help="continue the store in --out, skipping finished cells")
    p.add_argument("--fresh", action="store_true", help="discard an existing store in --out first")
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
        help="also write the whole store as: ioh (IOHprofiler files under OUT/ioh/, needs the 'bench' extra), "
        "csv (OUT/best_so_far.csv, best so far per evaluation); comma-separated",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def parse_args(argv=None) -> tuple[argparse.Namespace, list[CellSpec]]:
    parser = build_parser()
    args = parser.parse_args(argv)
    plugins = []
    for plugin in args.plugin:
        try:
            plugins.append(load_plugin(plugin))
        except (Exception, SystemExit) as exc:  # a plugin that fails in any way (even sys.exit) names itself
            parser.error(f"--plugin {plugin}: {type(exc).__name__}: {exc}")
    from wmr_gym import available_tasks

    variants = {}
    for text in args.variant:
        try:
            label, algorithm, options = parse_variant(text)
        except ValueError as exc:
            parser.error(f"--variant {text!r}: {exc}")
        if algorithm not in available_tuners():
            parser.error(f"--variant {text!r}: unknown tuner {algorithm!r}; available: {', '.join(available_tuners())}")
        if label in available_tuners():
            parser.error(f"--variant {text!r}: the label {label!r} is a registered tuner; name the variant otherwise")
        if label in variants:
            parser.error(f"--variant {text!r}: the label {label!r} is given twice")
        try:
            make_tuner(algorithm, **options)
        except ValueError as exc:
            parser.error(f"--variant {text!r}: {exc}")
        variants[label] = (algorithm, options)
    tuners, tasks = _unique(_names(args.tuners), "--tuners"), _unique(_names(args.tasks), "--tasks")
    bad = [t for t in tuners if t not in available_tuners() and t not in variants]
    if bad or not tuners:
        parser.error(f"unknown tuner(s) {bad}; available: {', '.join(available_tuners())} (and --variant labels)")
    bad = [t for t in tasks if t not in available_tasks()]
    if bad or not tasks:
        parser.error(f"unknown task(s) {bad}; available: {', '.join(available_tasks())}")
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
    if args.jobs == 0 or args.jobs < -1:
        parser.error("--jobs must be >= 1, or -1 for all cores")
    if args.resume and args.fresh:
        parser.error("--resume and --fresh exclude each other")
    problem_with_out = _out_problem(Path(args.out))
    if problem_with_out:
        parser.error(f"--out {args.out}: {problem_with_out}")
    args.export = _names(args.export)
    bad = [f for f in args.export if f not in EXPORT_FORMATS]
    if bad:
        parser.error(f"unknown --export format(s) {bad}; valid: {', '.join(EXPORT_FORMATS)}")
    if "ioh" in args.export:
        try:
            import ioh  # noqa: F401
        except ImportError:
            parser.error("--export ioh needs the 'ioh' package: pip install -e '.[bench]'")
    problem = {"sim": {"dt": args.dt}} if args.dt is not None else {}
    settings = {}
    for tuner in tuners:  # every tuner built once here, with its options: bad options exit 2 before any work
        algorithm, opts = variants.get(tuner, (tuner, {}))
        opts = dict(opts)
        if args.population is not None and "population" in tuner_class(algorithm)(seed=0).options:
            opts.setdefault("population", args.population)
        try:
            make_tuner(algorithm, seed=0, **opts)
        except ValueError as exc:
            parser.error(f"--tuners {tuner}: {exc}")
        settings[tuner] = (algorithm, opts)
    cells = []
    for task in tasks:
        for budget in budgets:
            for tuner in tuners:
                algorithm, opts = settings[tuner]
                for seed in seeds:
                    cells.append(CellSpec(tuner, task, seed, budget, opts, problem, tuple(plugins), algorithm))
    return args, cells


def _report(rows: list[LeaderboardRow], out: Path) -> str:
    """summary.md (per task, anytime, across tasks), summary.csv and the figures; returns the terminal table."""
    summaries = summarise(rows)
    md = ["# Leaderboard\n", to_markdown(summaries), "## Anytime performance\n", anytime_markdown(rows)]
    md += ["## Across tasks\n", aggregate_markdown(rows)]
    (out / "summary.md").write_text("\n".join(md), encoding="utf-8")
    (out / "summary.csv").write_text(to_csv(summaries), encoding="utf-8")
    for task, budget in sorted({(r.task, r.budget) for r in rows}):
        plot_convergence(rows, task, budget, out / f"convergence_{task}_{budget}.png")
        plot_anytime(rows, task, budget, out)
    for budget in sorted({r.budget for r in rows}):
        plot_profiles(rows, budget, out / f"profiles_{budget}.png")
    return to_text(summaries)


def run(args: argparse.Namespace, cells: list[CellSpec]) -> int:
    out = Path(args.out)
    try:
        store, existing = open_store(out / "leaderboard.jsonl", resume=args.resume, fresh=args.fresh)
    except StoreNotEmpty as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    todo = [c for c in cells if c.key not in existing]
    skipped = len(cells) - len(todo)
    jobs = args.jobs if args.jobs > 0 else max(1, (os.cpu_count() or 1) + 1 + args.jobs)  # joblib's -1 = all cores
    where = f"Dask scheduler {args.scheduler}" if args.scheduler else f"{jobs} joblib job(s)"
    print(f"{len(cells)} cells ({skipped} already done) on {where}, writing to {store.path}", flush=True)
    t0 = time.perf_counter()
    try:
        rows = execute(todo, jobs=args.jobs, progress=not args.no_progress, runner=run_cell, scheduler=args.scheduler)
        for row in rows:
            store.append(row)
    except SchedulerUnreachable as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted: {len(store)} rows kept in {store.path}; rerun with --resume", file=sys.stderr)
        return 130
    wall = time.perf_counter() - t0
    rows = [r for r in store.rows() if r.key in {c.key for c in cells}]
    print()
    print(_report(rows, out))
    print(f"{len(todo)} cells run in {wall:.1f} s; results in {out}/ (summary.md, summary.csv, convergence_*.png)")
    for path in export(rows, args.export, out) if args.export else []:
        print(f"exported {path}")
    return 0


class SchedulerUnreachable(RuntimeError):
    """The Dask scheduler could not be reached (nothing was run)."""


def _dask_client(scheduler: str, jobs: int, timeout: float = 5.0):
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - the dist extra is missing
        raise SchedulerUnreachable("--scheduler needs dask.distributed: pip install -e '.[dist]'") from exc
    if scheduler == "local":
        import os

        n = (os.cpu_count() or 1) if jobs == -1 else jobs
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout=f"{timeout}s"), None
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerUnreachable(f"cannot reach the Dask scheduler {scheduler!r}: {exc}") from exc


def execute(cells: list, *, jobs: int = 1, progress: bool = True, runner=None, scheduler: str | None = None):
    """Run cells, yielding rows as they finish.

    In-process for ``jobs=1``, joblib processes otherwise, or the tasks of a Dask
    cluster with ``scheduler`` (an address, or ``"local"``). Every backend runs the
    same ``runner(cell, progress=None) -> LeaderboardRow`` (default
    :func:`tuners.cells.run_cell`, a pure function of the cell), and the caller
    stores each row as it arrives, so the backends give the same rows and a lost
    worker loses only the cell it was running (Dask reruns it elsewhere).
    """
    from tqdm.auto import tqdm

    runner = runner or run_cell
    if not cells:
        return
    if scheduler is not None:
        client, cluster = _dask_client(scheduler, jobs)
        bar = tqdm(total=len(cells), desc="cells", unit="cell", disable=not progress, file=sys.stderr)
        try:
            from distributed import as_completed

            futures = client.map(runner, cells, pure=False)
            for future in as_completed(futures):
                row = future.result()
                bar.update(1)
                yield row
        finally:
            bar.close()
            client.close()
            if cluster is not None:
                cluster.close()
        return
    bar = tqdm(total=len(cells), desc="cells", unit="cell", disable=not progress, file=sys.stderr)
    try:
        if jobs == 1:
            for cell in cells:
                inner = tqdm(
                    total=cell.budget,
                    desc=f"{cell.tuner}/{cell.task}/seed {cell.seed}",
                    unit="ep",
                    leave=False,
                    disable=not progress,
                    file=sys.stderr,
                )
                try:
                    row = runner(cell, progress=inner.update)
                finally:
                    inner.close()
                bar.update(1)
                yield row
        else:
            from joblib import Parallel, delayed, parallel_config

            with parallel_config(backend="loky", n_jobs=jobs, inner_max_num_threads=1):
                results = Parallel(return_as="generator_unordered")(delayed(runner)(c) for c in cells)
                for row in results:
                    bar.update(1)
                    yield row
    finally:
        bar.close()


def main(argv=None) -> int:
    args, cells = parse_args(argv)
    return run(args, cells)


if __name__ == "__main__":
    raise SystemExit(main())
