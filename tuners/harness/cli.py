"""What the command lines share: argument parsing helpers, the run flags, and running a grid into a store.

Every CLI that runs cells (``tuners.experiments.compare``, ``baselines.reproduce``,
``tuners.experiments.bbob``) adds :func:`add_run_arguments` to its parser, checks its flags
with :func:`check_run_arguments` before any work (bad input: a message and exit
2), and calls :func:`run_grid`, which opens the store (resume or fresh), runs
the cells (:func:`tuners.harness.runner.run_cells`) and says what happened.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from tuners.harness.runner import (
    RunConfig,
    RunReport,
    SchedulerUnreachable,
    check_dask_scheduler,
    resolve_jobs,
    run_cells,
)
from tuners.harness.store import (
    JOURNAL_MODES,
    ResultStore,
    StoreConfig,
    StoreError,
    StoreFull,
    StoreNotEmpty,
    open_store,
)

__all__ = [
    "GridOutcome",
    "HelpFormatter",
    "add_run_arguments",
    "check_run_arguments",
    "names",
    "out_problem",
    "parse_limits",
    "parse_seeds",
    "run_grid",
    "unique",
    "warm_up_kernels",
]


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """``--help`` shows each flag's default and keeps the description's line breaks."""


def parse_seeds(text: str) -> list[int]:
    """'0-4' -> [0, 1, 2, 3, 4]; '1,3,9' -> [1, 3, 9]; '5' -> [5]. Sorted, without repeats; ValueError if bad."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part[1:]:
                lo, hi = part.split("-", 1) if not part.startswith("-") else (part, part)
                a, b = int(lo), int(hi)
                if b < a:
                    raise ValueError(f"empty range {part!r}")
                if b - a > 1_000_000:
                    raise ValueError(f"range {part!r} is longer than a million")
                seeds.extend(range(a, b + 1))
            else:
                seeds.append(int(part))
        except ValueError as exc:
            raise ValueError(
                str(exc) if "range" in str(exc) else f"{part!r} is not an integer or a range a-b"
            ) from None
    if not seeds:
        raise ValueError("none given")
    if any(s < 0 for s in seeds):
        raise ValueError("must be >= 0")
    return sorted(set(seeds))


def names(text: str) -> list[str]:
    """'a, b,,c' -> ['a', 'b', 'c']."""
    return [t.strip() for t in text.split(",") if t.strip()]


def unique(items: list[str], flag: str) -> list[str]:
    """The items in order without repeats; a repeat is dropped with a note (it would run its cells twice)."""
    out = list(dict.fromkeys(items))
    if len(out) < len(items):
        repeated = sorted({n for n in items if items.count(n) > 1})
        print(f"note: {flag} lists {', '.join(repeated)} more than once; each runs once", file=sys.stderr)
    return out


def out_problem(out: str | Path) -> str | None:
    """Why results could not be written under ``out`` (None if they can), found by a real write. An empty
    string is refused: ``Path("")`` is the current folder, which nobody means by leaving the flag empty."""
    if not str(out).strip():
        return "is empty: give a folder (e.g. runs/compare), or '.' for the current one"
    out = Path(out)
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


def add_run_arguments(p: argparse.ArgumentParser, *, dask: bool = True) -> None:
    """--jobs, --scheduler, --resume, --fresh, --lease, --store-journal, --no-progress."""
    p.add_argument("--jobs", type=int, default=-1, help="worker processes; -1: all cores")
    if dask:
        p.add_argument(
            "--scheduler",
            default=None,
            help="run the cells on a Dask cluster: a scheduler address (tcp://host:8786) or 'local' for a "
            "LocalCluster of --jobs workers (needs the 'dist' extra)",
        )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the store in --out, skipping stored cells; also how a second process joins a running one",
    )
    p.add_argument("--fresh", action="store_true", help="discard an existing store in --out first")
    p.add_argument(
        "--lease",
        type=float,
        default=StoreConfig.lease_seconds,
        metavar="SECONDS",
        help="how long a claim on a cell outlives its process's last heartbeat",
    )
    p.add_argument(
        "--store-journal",
        choices=JOURNAL_MODES,
        default=StoreConfig.journal_mode,
        help="SQLite journal: auto (wal where the linked SQLite has the WAL-reset fix, 3.51.3 on, else delete), "
        "wal (processes on one host) or delete (a filesystem shared between hosts)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


@dataclass(frozen=True)
class GridOutcome:
    """A finished :func:`run_grid`: the store (open), what ran, and the exit code so far."""

    store: ResultStore | None
    report: RunReport | None
    code: int


def check_run_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """The run flags' checks (exit 2 with a message), before any work."""
    if args.jobs == 0 or args.jobs < -1:
        parser.error(f"--jobs must be >= 1, or -1 for all cores, got {args.jobs}")
    if args.resume and args.fresh:
        parser.error("--resume and --fresh exclude each other")
    if not (args.lease > 0) or args.lease == float("inf"):
        parser.error(f"--lease must be a positive number of seconds, got {args.lease}")
    problem = out_problem(args.out)
    if problem:
        parser.error(f"--out {args.out!r}: {problem}")
    scheduler = getattr(args, "scheduler", None)
    if scheduler is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            parser.error("--scheduler needs dask.distributed: pip install -e '.[dist]'")
        if scheduler != "local":
            try:  # a Dask scheduler within 5 s, handshake included, or exit 2 now
                check_dask_scheduler(scheduler)
            except SchedulerUnreachable as exc:
                parser.error(f"--scheduler: {exc}")


def run_grid(cells: list, out: Path, store_name: str, args: argparse.Namespace, runner=None) -> GridOutcome:
    """Open ``out/store_name`` as the flags say, run the cells not stored yet, say what happened.

    Exit codes: 0 done; 1 some cells failed (the rest are stored); 2 the store
    holds rows and neither --resume nor --fresh was given, the store is not a
    readable results store or was written by a newer version, or the scheduler
    is not a Dask scheduler; 3 the store could not be written (a full disk: the
    rows stored before are kept, and ``--resume`` goes on once there is space);
    130 interrupted (every stored row kept).
    """
    try:
        store, done = open_store(
            out / store_name,
            resume=args.resume,
            fresh=args.fresh,
            config=StoreConfig(lease_seconds=args.lease, journal_mode=args.store_journal),
        )
    except (StoreNotEmpty, StoreError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return GridOutcome(None, None, 3 if isinstance(exc, StoreFull) else 2)
    if store.imported != (0, 0):
        added, torn = store.imported
        print(f"imported {added} rows of {store.path.with_suffix('.jsonl')} ({torn} torn line(s) skipped)")
    scheduler = getattr(args, "scheduler", None)
    where = f"Dask scheduler {scheduler}" if scheduler else f"{resolve_jobs(args.jobs)} worker process(es)"
    stored = sum(c.key in done for c in cells)
    print(f"{len(cells)} cells ({stored} already stored) on {where}, writing to {store.path}", flush=True)
    config = RunConfig(jobs=args.jobs, scheduler=scheduler, progress=not args.no_progress)
    try:
        report = run_cells(cells, store, runner=runner, config=config)
    except SchedulerUnreachable as exc:
        print(f"error: {exc}", file=sys.stderr)
        return GridOutcome(store, None, 2)
    except KeyboardInterrupt:
        print(f"\ninterrupted: {len(store)} rows kept in {store.path}; rerun with --resume", file=sys.stderr)
        return GridOutcome(store, None, 130)
    except StoreError as exc:
        print(f"error: {exc} ({len(store)} rows stored)", file=sys.stderr)
        return GridOutcome(None, None, 3 if isinstance(exc, StoreFull) else 2)
    if report.by_others or report.duplicates:
        print(f"{report.by_others} cell(s) were run by another process; {report.duplicates} duplicate(s) refused")
    for key, error in report.failed.items():
        print(f"failed: {key}: {error}", file=sys.stderr)
    return GridOutcome(store, report, 1 if report.failed else 0)


def warm_up_kernels() -> None:
    """If numba's cache is cold, say so, then compile the default controller's kernels here (the workers load them)."""
    from wmr_gym.jit import announce_compile

    if not announce_compile():
        return
    import time

    import numpy as np

    from wmr_gym import make_objective

    t0 = time.perf_counter()
    objective = make_objective("s_shape")
    objective(np.asarray(objective.bounds, dtype=float).mean(axis=1)[None, :])
    print(f"compiled in {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)


def grid_rows(
    cells: list, out: Path, store_name: str, args: argparse.Namespace, runner=None
) -> tuple[dict | None, int]:
    """:func:`run_grid`, then every stored row by key (None if the run stopped before a report: exit 2 or 130)."""
    outcome = run_grid(cells, out, store_name, args, runner=runner)
    if outcome.store is None or outcome.code == 130:
        return None, outcome.code
    rows = {r.key: r for r in outcome.store.rows()}
    outcome.store.close()
    return rows, outcome.code


def parse_limits(text: str) -> tuple[float, ...]:
    """'5, 10,10' -> (5.0, 10.0): positive finite limits, in order, without repeats; ValueError if bad."""
    values = []
    for item in names(text):
        try:
            value = float(item)
        except ValueError:
            raise ValueError(f"not a number: {item!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"a limit must be finite and > 0, got {item}")
        values.append(value)
    if not values:
        raise ValueError("give at least one limit")
    return tuple(dict.fromkeys(values))
