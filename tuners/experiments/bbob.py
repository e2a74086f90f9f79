"""Validation on a suite no one here wrote: ``python -m tuners.bbob [--quick]``.

Runs our IGWO, GWO, PSO, CMA-ES, DE and random search on the 24 noiseless BBOB
functions of the ``ioh`` package (box [-5, 5]^d), and two peer implementations
with the same settings: mealpy's ``OriginalGWO`` (population 20) and pyswarms'
``GlobalBestPSO`` (20 particles, w = 0.7298, c1 = c2 = 1.49618, velocity clamp
half the box, positions clipped at the walls with the velocity zeroed there: our
PSO's settings). A tuner that stalls on the WMR objective can then be told from
an implementation fault: on the same functions and budgets, is our GWO (PSO)
statistically distinguishable from the peer's?

Per function and dimension: the final precision (best f minus the optimum) of
every run; the per-function verdict compares ours against the peer by the
two-sided Mann-Whitney U test at 5 % after Holm over the 24 functions of a
dimension. Writes to ``--out`` (default ``runs/bbob``): ``results.csv`` (one row
per run), ``report.md`` (the cross-check table and the medians of all six
tuners), and IOHprofiler files of every run under ``ioh/`` (via
:mod:`tuners.harness.export`), which IOHanalyzer reads.

Defaults: d = 5 and 20, instances 1-5, 15 runs each, budget 100 d evaluations
(the issue asks 10,000 d "or what the runtime allows": mealpy evaluates one
point at a time at ~65 us each, so 10,000 d would take days here). ``--quick``:
4 functions, d = 2, 1 instance, 3 runs, budget 50 d: seconds. Needs the
``bench`` extra (ioh, iohinspector, mealpy, pyswarms).
"""

from __future__ import annotations

import argparse
import csv
import time
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from tuners.analysis.statistics import holm, mann_whitney
from tuners.contract.registry import make_tuner
from tuners.harness import experiment as driver
from tuners.harness.cli import parse_seeds
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.provenance import provenance
from tuners.harness.rows import LeaderboardRow, cell_key, make_row
from wmr_gym.atomic import atomic_open, atomic_write

__all__ = ["OURS", "PEERS", "BBOBCell", "run_bbob_cell", "parse_args", "main"]

OURS = ("igwo", "gwo", "pso", "cma", "de", "random")
PEERS = {"mealpy_gwo": "gwo", "pyswarms_pso": "pso"}  # peer -> our counterpart
LOWER, UPPER = -5.0, 5.0
POPULATION = 20


@dataclass(frozen=True)
class BBOBCell:
    algorithm: str
    fid: int
    dim: int
    instance: int
    run: int
    budget: int

    @property
    def seed(self) -> int:
        return 1000 * self.instance + self.run

    @property
    def tuner(self) -> str:  # the label the runner's progress bars show
        return self.algorithm

    @property
    def task(self) -> str:
        return f"f{self.fid}_d{self.dim}_i{self.instance}"

    @property
    def options(self) -> dict:
        return {"fid": self.fid, "dim": self.dim, "instance": self.instance, "run": self.run}

    @property
    def key(self) -> str:  # the key of the row run_bbob_cell returns
        return cell_key(self.algorithm, f"f{self.fid}_d{self.dim}", self.seed, self.budget, self.options)


def _problem(cell: BBOBCell):
    import ioh

    return ioh.get_problem(cell.fid, cell.instance, cell.dim, ioh.ProblemClass.BBOB)


class _Recorder:
    """Counts evaluations and keeps the best-so-far history at evaluation resolution."""

    def __init__(self, f) -> None:
        self.f, self.used, self.best, self.history = f, 0, np.inf, []
        self.best_x: np.ndarray | None = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        y = np.asarray(self.f(x), dtype=float).reshape(-1)
        for xi, v in zip(x, y, strict=True):
            self.used += 1
            if v < self.best or not self.history:
                if v < self.best or self.best_x is None:
                    self.best_x = xi.copy()
                self.best = min(self.best, float(v))
                self.history.append([float(self.used), self.best])
        return y


def _run_peer(cell: BBOBCell, rec: _Recorder) -> None:
    d = cell.dim
    if cell.algorithm == "mealpy_gwo":
        from mealpy import GWO, FloatVar

        problem = {
            "obj_func": lambda x: float(rec(x)[0]),
            "bounds": FloatVar(lb=[LOWER] * d, ub=[UPPER] * d),
            "minmax": "min",
            "log_to": None,
        }
        GWO.OriginalGWO(epoch=max(1, cell.budget // POPULATION - 1), pop_size=POPULATION).solve(problem, seed=cell.seed)
        return
    from pyswarms.single import GlobalBestPSO

    vmax = 0.5 * (UPPER - LOWER)
    state = np.random.get_state()  # noqa: NPY002  (pyswarms draws from the global RNG: seed it, then restore it)
    try:
        np.random.seed(cell.seed)  # noqa: NPY002
        opt = GlobalBestPSO(
            n_particles=POPULATION,
            dimensions=d,
            options={"w": 0.7298, "c1": 1.49618, "c2": 1.49618},
            bounds=(np.full(d, LOWER), np.full(d, UPPER)),
            bh_strategy="nearest",
            velocity_clamp=(-vmax, vmax),
            vh_strategy="zero",
        )
        opt.optimize(rec, iters=max(1, cell.budget // POPULATION), verbose=False)
    finally:
        np.random.set_state(state)  # noqa: NPY002


def run_bbob_cell(cell: BBOBCell, progress=None) -> LeaderboardRow:
    """One optimisation run; the row's cost is the final precision (best f - optimum)."""
    problem = _problem(cell)
    rec = _Recorder(problem)
    t0 = time.perf_counter()
    if cell.algorithm in PEERS:
        _run_peer(cell, rec)
    else:
        bounds = np.tile([LOWER, UPPER], (cell.dim, 1))
        make_tuner(cell.algorithm, seed=cell.seed, population=POPULATION).minimize(rec, bounds, cell.budget)
    optimum = float(problem.optimum.y)
    history = [[e, max(b - optimum, 0.0)] for e, b in rec.history]
    found = SimpleNamespace(
        best_x=rec.best_x, best_cost=history[-1][1], evaluations=rec.used, wall_time=time.perf_counter() - t0,
        budget=cell.budget, history=history,
    )  # fmt: skip
    return make_row(
        found,
        tuner=cell.algorithm,
        task=f"f{cell.fid}_d{cell.dim}",
        seed=cell.seed,
        options=cell.options,
        provenance=provenance(),
    )


#: The most runs (and instances) a grid may ask for: its cells are listed before any runs.
MAX_RUNS = 1000


def _cells(args, parser) -> list[BBOBCell]:
    try:
        import ioh  # noqa: F401
        import mealpy  # noqa: F401
        import pyswarms  # noqa: F401
    except ImportError as exc:
        parser.error(f"{exc.name} is missing: pip install -e '.[bench]'")
    if args.quick:
        fids, dims, instances, runs, factor = [1, 8, 15, 21], [2], [1], 3, 50
    else:
        try:
            fids, dims, instances = (parse_seeds(s) for s in (args.functions, args.dims, args.instances))
        except ValueError as exc:
            parser.error(str(exc))
        runs, factor = args.runs, args.budget_factor
    if not set(fids) <= set(range(1, 25)):
        parser.error(f"BBOB function ids are 1-24, got {fids}")
    if min(dims) < 2 or max(dims) > 100 or min(instances) < 1 or runs < 2 or factor < 2 * POPULATION // min(dims):
        parser.error("need dims in [2, 100], instances >= 1, --runs >= 2 and a budget of at least two populations")
    if runs > MAX_RUNS or len(instances) > MAX_RUNS:  # the cells are listed up front: a huge count would fill memory
        parser.error(f"need --runs and the number of --instances at most {MAX_RUNS}, got {runs} and {len(instances)}")
    algorithms = OURS + tuple(PEERS)
    return [
        BBOBCell(a, f, d, i, r, factor * d)
        for d in dims
        for f in fids
        for i in instances
        for r in range(runs)
        for a in algorithms
    ]


#: What differs between the implementations, from their sources (mealpy 3.0 swarm_based/GWO.py
#: OriginalGWO.evolve; pyswarms 1.3 backend/handlers.py VelocityHandler.zero): where a table says "differ".
DIFFERENCES = (
    "- mealpy's OriginalGWO accepts a wolf's new position only if it is better (greedy per-wolf selection, "
    "`get_better_agent`); Mirjalili et al. (2014) and ours always move the pack, with the best three positions "
    "found so far as leaders. The greedy pack keeps its good points: it wins where a differ verdict appears "
    "(ill-conditioned f12 bent cigar; f5, f6 at d = 20).",
    "- pyswarms' `vh_strategy='zero'` zeroes the whole velocity of any particle that has one coordinate outside "
    "the box; ours zeroes only the components that hit a wall. In 20 dimensions a particle touches some wall "
    "often, so pyswarms' swarm keeps losing its momentum: it trails ours on most functions, by orders of "
    "magnitude at d = 20. pyswarms has no per-component absorbing wall, so it is a peer for the update rule "
    "(w, c1, c2, clamp), not for the wall handling.",
)


def _report(rows: list[LeaderboardRow], wall: float) -> str:
    by: dict[tuple[str, str], list[float]] = {}
    for r in rows:
        by.setdefault((r.task, r.tuner), []).append(r.best_cost)
    tasks = sorted({r.task for r in rows}, key=lambda t: (int(t.split("_d")[1]), int(t[1:].split("_")[0])))
    lines = ["# BBOB cross-check", ""]
    budget = {r.task: r.budget for r in rows}
    lines.append(
        f"{len(rows)} runs in {wall:.0f} s; final precision (best f - optimum) per run; ours against the peer by the "
        "two-sided Mann-Whitney U test, Holm over the functions of a dimension, at 5 %."
    )
    for peer, ours in PEERS.items():
        lines += [
            "",
            f"## {ours} (ours) against {peer}",
            "",
            "| function | budget | median ours | median peer | p (Holm) |",
        ]
        lines.append("|---|---:|---:|---:|---:|")
        for dim in sorted({t.split("_d")[1] for t in tasks}, key=int):
            ts = [t for t in tasks if t.endswith(f"_d{dim}")]
            p = holm([mann_whitney(by.get((t, ours), []), by.get((t, peer), [])) for t in ts])
            for t, pv in zip(ts, p, strict=True):
                a, b = np.median(by.get((t, ours), [np.nan])), np.median(by.get((t, peer), [np.nan]))
                verdict = "-" if np.isnan(pv) else (f"{pv:.2g} (differ)" if pv < 0.05 else f"{pv:.2g}")
                lines.append(f"| {t} | {budget[t]} | {a:.3g} | {b:.3g} | {verdict} |")
    lines += ["", "## Where the implementations differ", "", *DIFFERENCES]
    lines += ["", "## Median final precision, all algorithms", ""]
    algos = OURS + tuple(PEERS)
    lines += ["| function | " + " | ".join(algos) + " |", "|---|" + "---:|" * len(algos)]
    for t in tasks:
        cells = [f"{np.median(by[(t, a)]):.3g}" if (t, a) in by else "-" for a in algos]
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_results(rows: list[LeaderboardRow], path: Path) -> None:
    """results.csv: one line per run."""
    with atomic_open(path) as fh:
        w = csv.writer(fh)
        w.writerow(["algorithm", "fid", "dim", "instance", "run", "budget", "evaluations", "precision", "seconds"])
        for r in rows:
            o = r.options
            w.writerow([r.tuner, o["fid"], o["dim"], o["instance"], o["run"], r.budget, r.evaluations, r.best_cost,
                        r.wall_time])  # fmt: skip


class BBOB(Experiment):
    """Our GWO and PSO against mealpy's and pyswarms' on the BBOB suite (module docstring)."""

    prog = "python -m tuners.bbob"
    description = __doc__.splitlines()[0]
    store_name = "bbob.sqlite"
    default_out = "runs/bbob"
    dask = False
    compiles = False
    runner = staticmethod(run_bbob_cell)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        p.add_argument("--quick", action="store_true", help="4 functions, d = 2, 1 instance, 3 runs, budget 50 d")
        p.add_argument("--functions", default="1-24", help="BBOB function ids")
        p.add_argument("--dims", default="5,20", help="dimensions")
        p.add_argument("--instances", default="1-5", help="instances")
        p.add_argument("--runs", type=int, default=15, help="runs per function, dimension and instance")
        p.add_argument("--budget-factor", type=int, default=100, help="evaluations per run = factor x d")

    def configure(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[BBOBCell]:
        """The cells the flags ask for."""
        return _cells(args, parser)

    def cells(self, args: argparse.Namespace, plan: list[BBOBCell]) -> list[BBOBCell]:
        return plan

    def report(self, args: argparse.Namespace, plan, cells, finished: Finished) -> None:
        """results.csv, ioh/ and report.md."""
        from tuners.harness.export import export_ioh

        out = finished.out
        rows = [finished.rows[c.key] for c in cells if c.key in finished.rows]
        write_results(rows, out / "results.csv")
        export_ioh(rows, out / "ioh", problem_of=lambda r: (f"bbob_f{r.options['fid']}", r.options["instance"]))
        report = _report(rows, finished.wall_time)
        atomic_write(out / "report.md", report)
        print(report)
        print(f"done in {finished.wall_time:.1f} s; {out}/report.md, results.csv, ioh/")


EXPERIMENT = BBOB()
STORE_NAME = BBOB.store_name


def parse_args(argv=None) -> tuple[argparse.Namespace, list[BBOBCell]]:
    """The flags and the cells they ask for; bad input exits 2 with a message, before any work."""
    return driver.parse(EXPERIMENT, argv)


def main(argv=None) -> int:
    return driver.main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
