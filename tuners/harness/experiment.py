"""The one experiment driver: an experiment says its flags, its cells, its cell runner and its report.

Every experiment of :mod:`tuners.experiments` (``compare``, ``study``, ``limits``, ``pareto``,
``robust``, ``contextual``, ``bbob``, ``transfer``) is an :class:`Experiment` and runs through
:func:`run_experiment`, which does the rest the same way for all of them:

1. the parser: the experiment's own flags, ``--out``, and the run flags
   (:func:`tuners.harness.cli.add_run_arguments`: ``--jobs``, ``--resume``,
   ``--fresh``, ``--lease``, ...);
2. the checks, the experiment's own (:meth:`Experiment.configure`, which returns
   the experiment's plan) and the run flags', all before any work (bad input: a
   message and exit 2);
3. the cells (:meth:`Experiment.cells`), a hook before the run
   (:meth:`Experiment.before_run`: import committed cells, or answer without a run),
   the kernels compiled once here when the numba cache is cold;
4. the grid in ``OUT/<store_name>`` (:func:`tuners.harness.cli.run_grid`): only
   the cells not stored yet run, each stored as it finishes, so every experiment
   resumes (``--resume``) and can be joined by a second process;
5. the report (:meth:`Experiment.report`) from every stored row of the store, and beside it
   ``provenance.md`` (:mod:`tuners.harness.provenance_page`): the revisions, machines and software of those
   rows, when they finished, and the command.

Exit codes are :func:`~tuners.harness.cli.run_grid`'s: 0 done, 1 some cells
failed (the rest stored and reported), 2 bad input or an unusable store, 3 a full
disk, 130 interrupted.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from tuners.harness.cli import HelpFormatter, add_run_arguments, check_run_arguments, run_grid, warm_up_kernels
from tuners.harness.provenance_page import write_provenance_page
from tuners.harness.rows import LeaderboardRow
from tuners.harness.runner import RunReport

__all__ = ["Experiment", "Finished", "build_parser", "parse", "run_experiment", "main"]


@dataclass(frozen=True)
class Finished:
    """What the report of a run is given: every stored row by key, the run's report, its wall time so far."""

    rows: dict[str, LeaderboardRow]
    run: RunReport
    wall_time: float
    out: Path


class Experiment(ABC):
    """One experiment on the store (module docstring). Subclasses set the class attributes and the methods."""

    prog: ClassVar[str]  # e.g. "python -m tuners.compare"
    description: ClassVar[str]
    store_name: ClassVar[str]  # the store's file name under --out
    default_out: ClassVar[str]
    dask: ClassVar[bool] = True  # whether --scheduler is offered
    out_help: ClassVar[str] = "output folder"
    compiles: ClassVar[bool] = True  # whether its cells simulate the robot (compile its kernels once, up front)

    #: the cell runner, ``runner(cell, progress=None) -> LeaderboardRow``; a module-level function (workers pickle it)
    runner: ClassVar[Callable[..., LeaderboardRow]]

    @abstractmethod
    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """The experiment's own flags (``--out`` and the run flags are added by the driver)."""

    def configure(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> Any:
        """Check the experiment's own flags (``parser.error`` on bad input) and return its plan (default: None)."""
        return None

    @abstractmethod
    def cells(self, args: argparse.Namespace, plan: Any) -> Sequence:
        """The cells the flags ask for; each has a ``key`` and is what :attr:`runner` takes."""

    def before_run(self, args: argparse.Namespace, plan: Any, cells: Sequence) -> int | None:
        """A step before the grid runs; an exit code ends the experiment there (default: go on)."""
        return None

    @abstractmethod
    def report(self, args: argparse.Namespace, plan: Any, cells: Sequence, finished: Finished) -> None:
        """Write and print the report of the stored rows."""


def build_parser(experiment: Experiment) -> argparse.ArgumentParser:
    """The experiment's flags, ``--out`` and the run flags."""
    parser = argparse.ArgumentParser(
        prog=experiment.prog, description=experiment.description, formatter_class=HelpFormatter
    )
    experiment.add_arguments(parser)
    parser.add_argument("--out", default=experiment.default_out, help=experiment.out_help)
    add_run_arguments(parser, dask=experiment.dask)
    return parser


def parse(experiment: Experiment, argv: Sequence[str] | None = None) -> tuple[argparse.Namespace, Any]:
    """The flags and the experiment's plan; bad input exits 2 with a message, before any work."""
    parser = build_parser(experiment)
    args = parser.parse_args(argv)
    plan = experiment.configure(parser, args)
    check_run_arguments(parser, args)
    return args, plan


def run_experiment(
    experiment: Experiment, args: argparse.Namespace, plan: Any = None, command: str | None = None
) -> int:
    """Run the cells the flags ask for that are not stored yet, then report every stored row and write where they
    came from (``OUT/provenance.md``, naming ``command``); the exit code."""
    t0 = time.perf_counter()
    out = Path(args.out)
    cells = list(experiment.cells(args, plan))
    code = experiment.before_run(args, plan, cells)
    if code is not None:
        return code
    if cells and experiment.compiles:
        warm_up_kernels()
    outcome = run_grid(cells, out, experiment.store_name, args, runner=experiment.runner)
    if outcome.store is None:
        return outcome.code
    try:
        if outcome.report is None:  # the scheduler went away: the store is kept, nothing is reported
            return outcome.code
        rows = {r.key: r for r in outcome.store.rows()}
    finally:
        outcome.store.close()
    experiment.report(args, plan, cells, Finished(rows, outcome.report, time.perf_counter() - t0, out))
    write_provenance_page(rows.values(), out, command)
    return outcome.code


def main(experiment: Experiment, argv: Sequence[str] | None = None) -> int:
    """``python -m`` of an experiment: parse the flags, run, report.

    Parameters
    ----------
    experiment : Experiment
        The experiment (its flags, cells, cell runner and report).
    argv : sequence of str, optional
        The command line after the program's name (``sys.argv[1:]`` if None).

    Returns
    -------
    int
        The exit code: 0 done, 1 some cells failed, 2 bad input or an unusable store, 3 a full disk, 130
        interrupted. Bad flags exit 2 before any work (argparse's ``SystemExit``).
    """
    args, plan = parse(experiment, argv)
    command = shlex.join([*experiment.prog.split(), *(sys.argv[1:] if argv is None else argv)])
    return run_experiment(experiment, args, plan, command)
