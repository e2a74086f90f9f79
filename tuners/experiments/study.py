"""The RL-versus-metaheuristics study across orders of budget: ``python -m tuners.study --preset quick|full``.

Every method of :mod:`tuners.experiments.study_settings` (IGWO, GWO, PSO, CMA-ES, DE,
NGOpt, TPE, random search, PPO, SAC, TD3) runs with its frozen settings on every
problem of :mod:`tuners.harness.problems` (the paper's box on the
S-shape, the circle, the figure-8 and the robust objective; a wide log-scaled box
under a force limit on the S-shape and the figure-8; BSC-FOPID on the figure-8) at
every budget of the preset, from the same seeds, on the shared runner
(``study.sqlite``: resumable, ``--jobs``, ``--scheduler``). Each cell also records
the tuner's own compute beside the simulator's, the wall time of every
improvement, and its best gains scored on 32 unseen robust scenarios.

A budget below a method's minimum (a population, SAC's learning starts) or above
its cap (TPE's own compute) is not run: the report lists such cells. Writes to
``--out`` (default ``runs/study``): ``report.md``, ``study.csv`` and the figures
(:mod:`tuners.reporting.study`). ``--cells DIR`` imports committed cells first and
merges the finished ones back (a study that lands in pieces); ``--cards`` computes
the problems' landscape cards; ``--search`` runs the settings search of
:mod:`tuners.experiments.study_settings` and prints the winners to freeze.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from tuners.analysis.study import StudyContext
from tuners.contract.registry import make_tuner
from tuners.experiments.study_settings import (
    CANDIDATES,
    FROZEN,
    FROZEN_PAPER,
    GRADIENT_METHODS,
    METHODS,
    RL_METHODS,
    SEARCH,
    SEARCH_PAPER,
    UNAVAILABLE,
    settings_of,
)
from tuners.harness import experiment as driver
from tuners.harness.cells import PEAK_FIELDS, check_resimulation, in_physical, robot_metrics
from tuners.harness.cli import names, parse_seeds, unique
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.problems import PROBLEMS, REPORTED, StudyProblem
from tuners.harness.problems import problem as problem_named
from tuners.harness.provenance import provenance
from tuners.harness.rows import LeaderboardRow, cell_key, jsonable, make_row
from wmr_gym.atomic import atomic_write

__all__ = ["Preset", "PRESETS", "TASKS", "StudyCell", "study_cells", "run_study_cell", "search_cells", "main"]

#: The study's problems (tuners.harness.problems); "robust" is the S-shape's robust objective.
TASKS: tuple[str, ...] = REPORTED


@dataclass(frozen=True)
class Preset:
    """A study grid. ``seeds`` gives the number of seeds per budget; ``caps`` a method's largest budget."""

    name: str
    budgets: tuple[int, ...]
    seeds: dict[int, int]
    methods: tuple[str, ...] = METHODS
    tasks: tuple[str, ...] = TASKS
    caps: dict[str, int] = field(default_factory=dict)
    robust_k: int = 8
    test_k: int = 32
    only: dict[int, tuple[str, ...]] = field(default_factory=dict)  # a budget run on these problems only
    chosen_seeds: tuple[int, ...] | None = None  # --seeds: only these of each budget's seeds (None: all)

    def seeds_at(self, budget: int) -> int:
        return self.seeds[budget]

    def seed_list(self, budget: int) -> list[int]:
        """The seeds run at ``budget``: 0 .. seeds_at - 1, narrowed by :attr:`chosen_seeds`."""
        return [s for s in range(self.seeds_at(budget)) if self.chosen_seeds is None or s in self.chosen_seeds]

    def runs_at(self, task: str, budget: int) -> bool:
        return task in self.only.get(budget, (task,))


#: Why a method has a cap on its budget (a cell above it is listed as not run, with this reason).
CAP_REASONS: dict[str, str] = {
    "tpe": "its own compute",
    "gradient": "a value and gradient costs 8-20 plain episodes of compute",
    "difftune": "a value and gradient costs 8-20 plain episodes of compute",
}

PRESETS: dict[str, Preset] = {
    # a pipeline check in under 3 minutes: without the gradient tuners, whose robust cells take 12 s each
    "quick": Preset(
        "quick",
        (100, 300),
        {100: 3, 300: 3},
        methods=tuple(m for m in METHODS if m not in GRADIENT_METHODS),
        tasks=("s_shape", "robust"),
        robust_k=4,
        test_k=8,
    ),
    "full": Preset(
        "full",
        (300, 1000, 3000, 10000, 30000),
        {300: 30, 1000: 30, 3000: 30, 10000: 10, 30000: 5},
        # TPE's own compute: ~28 s per 1,000 trials in 11-D, growing with the trials; the gradient tuners' episodes
        # cost 8-20 plain ones of compute (a value and gradient,
        # docs/decisions/0020-exact-gradients-by-the-complex-step.md) and converge within hundreds
        caps={"tpe": 1000, "gradient": 3000, "difftune": 3000},
        only={30000: ("s_shape", "wide_s_shape")},
    ),
}


@dataclass(frozen=True)
class StudyCell:
    """One run of the study: a method with its options on a task, a seed and a budget."""

    method: str
    task: str
    seed: int
    budget: int
    options: dict[str, Any]
    robust_k: int = 8
    test_k: int = 32
    task_kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def tuner(self) -> str:  # the runner's progress bar names it
        return self.method

    @property
    def problem(self) -> StudyProblem:
        return problem_named(self.task)

    @property
    def recorded_options(self) -> dict[str, Any]:
        out: dict[str, Any] = {"options": self.options, "test_k": self.test_k}
        if self.problem.robust:
            out["robust_k"] = self.robust_k
        if self.task_kwargs:
            out["task_kwargs"] = self.task_kwargs
        if self.problem.definition:
            out["problem"] = self.problem.definition
        return out

    @property
    def key(self) -> str:
        return cell_key(self.method, self.task, self.seed, self.budget, self.recorded_options,
                        self.problem.problem_version)  # fmt: skip


@dataclass(frozen=True)
class Skipped:
    """A cell of the grid that is not run, and why."""

    method: str
    task: str
    budget: int
    reason: str


def study_cells(preset: Preset, *, frozen: bool = True) -> tuple[list[StudyCell], list[Skipped]]:
    """The cells of ``preset`` and the ones left out (below a method's minimum budget, above its cap)."""
    cells, skipped = [], []
    for task in preset.tasks:
        for budget in preset.budgets:
            for method in preset.methods:
                options = settings_of(method, frozen)
                minimum = make_tuner(method, seed=0, **options).minimum_budget()
                cap = preset.caps.get(method)
                if not preset.runs_at(task, budget):
                    continue
                if budget < minimum:
                    skipped.append(Skipped(method, task, budget, f"below its minimum budget of {minimum}"))
                elif cap is not None and budget > cap:
                    skipped.append(Skipped(method, task, budget, f"above its cap of {cap} ({CAP_REASONS[method]})"))
                else:
                    cells += [
                        StudyCell(method, task, s, budget, options, preset.robust_k, preset.test_k)
                        for s in preset.seed_list(budget)
                    ]
    return cells, skipped


def study_objective(cell: StudyCell, clock=None, sim: dict[str, Any] | None = None):
    """The tuning objective of a cell (its problem's), its simulations timed on ``clock``; ``sim`` overrides
    SimConfig fields of the problem's (to replay a cell under another rule)."""
    from wmr_gym import make_problem
    from wmr_gym.objective import Objective, RobustObjective
    from wmr_gym.tasks.scenarios import make_scenarios

    prob = cell.problem
    options = prob.options()
    options["sim"] = {**options.get("sim", {}), **(sim or {})}
    if cell.task_kwargs:
        options["task_kwargs"] = cell.task_kwargs
    problem = replace(make_problem(prob.task, **options), clock=clock)
    if prob.robust:
        return RobustObjective(problem, make_scenarios("robust"), cell.robust_k, seed=0)
    return Objective(problem, constraints=prob.constraints)


def run_study_cell(cell: StudyCell, progress=None) -> LeaderboardRow:
    """Tune; then score the best gains on the nominal task and on ``test_k`` unseen robust scenarios."""
    from wmr_gym.objective import Objective, cvar, make_robust_objective
    from wmr_gym.problem import SimClock
    from wmr_gym.search_space import search_view
    from wmr_gym.tasks.scenarios import UNSEEN_SCENARIO_SEED

    clock = SimClock()
    objective = study_objective(cell, clock)
    view = search_view(objective)
    tuner = make_tuner(cell.method, seed=cell.seed, **cell.options)
    res = in_physical(tuner.minimize(view.target, view.bounds, cell.budget, progress=progress), view)
    best = res.best_x[None, :]
    nominal_objective = study_objective(replace(cell, task="s_shape") if cell.problem.robust else cell)
    judged = nominal_objective.assess(best)
    if not cell.problem.robust:  # the robust task's cost is a mean over scenarios, not the nominal cost
        check_resimulation(judged.fitness[0], res.best_cost)
    prob = cell.problem
    unseen_objective = make_robust_objective(prob.task, k=cell.test_k, seed=UNSEEN_SCENARIO_SEED, **prob.options())
    unseen = unseen_objective.scenario_costs(best)[0]
    extra = {
        **jsonable(res.extra),
        "sim_seconds": clock.seconds,
        "sim_episodes": clock.episodes,
        "tuner_seconds": max(0.0, res.wall_time - clock.seconds),
        "history_seconds": [float(v) for v in res.history_seconds],
        "nominal_cost": float(judged.cost[0]),
        "unseen_mean": float(unseen.mean()),
        "unseen_cvar": float(cvar(unseen, 0.2)),
        "peaks": {name: float(getattr(judged.result, name)[0]) for name in PEAK_FIELDS},
    }
    if isinstance(nominal_objective, Objective) and nominal_objective.constraints is not None:
        extra["constraints"] = {
            **nominal_objective.constraints.as_dict(),
            "tracking_cost": float(judged.cost[0]),
            "feasible": bool(judged.feasible[0]),
            "violations": judged.violation_dict(0),
        }
    return make_row(
        res,
        tuner=cell.method,
        task=cell.task,
        seed=cell.seed,
        options=cell.recorded_options,
        metrics=robot_metrics(judged.result, 0),
        extra=extra,
        provenance=provenance(),
        problem_version=prob.problem_version,
    )


def problem_evaluator(name: str, robust_k: int = 8):
    """(evaluate, dim) of a study problem on the unit box, as :func:`tuners.analysis.landscape.landscape_card` takes it.

    ``evaluate(U)`` gives the tuning objective's values (the fitness under limits, the scenario mean of the
    robust task) and whether each run diverged (for the robust task: its nominal S-shape run).
    """
    cell = StudyCell("landscape", name, 0, 1, {}, robust_k=robust_k)
    objective = study_objective(cell)
    nominal = study_objective(replace(cell, task="s_shape")) if cell.problem.robust else objective
    space = objective.space

    def evaluate(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = space.from_unit(np.clip(u, 0.0, 1.0))
        if cell.problem.robust:
            return objective(x), nominal.evaluate(x).diverged
        judged = objective.assess(x)
        return judged.fitness, judged.result.diverged

    return evaluate, space.dim


CARDS_FILE = "cards.json"


def load_cards(out: Path) -> list:
    """The landscape cards stored in ``out/cards.json`` (none if absent)."""
    import json

    from tuners.analysis.landscape import LandscapeCard

    path = Path(out) / CARDS_FILE
    if not path.exists():
        return []
    stored = json.loads(path.read_text())
    return [LandscapeCard.from_dict(d["card"]) for d in stored.values()]


def compute_cards(tasks, out: Path, starts: int) -> list:
    """The cards of ``tasks``: reused from ``out/cards.json`` when its problem definition and starts match."""
    import json

    from tuners.analysis.landscape import landscape_card

    path = Path(out) / CARDS_FILE
    stored = json.loads(path.read_text()) if path.exists() else {}
    for name in tasks:
        ident = {"definition": problem_named(name).definition, "starts": starts}
        if name in stored and stored[name]["ident"] == ident:
            continue
        evaluate, dim = problem_evaluator(name)
        print(f"landscape card of {name}: {starts} descents ...", file=sys.stderr, flush=True)
        card = landscape_card(name, evaluate, dim, starts=starts)
        stored[name] = {"ident": ident, "card": card.to_dict()}
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, json.dumps(stored, indent=1, sort_keys=True) + "\n")
    return load_cards(out)


def print_cards(tasks, out: Path, starts: int) -> int:
    from tuners.reporting.study import card_lines

    cards = [c for c in compute_cards(tasks, out, starts) if c.problem in tasks]
    print("\n".join(card_lines(cards, lambda n: problem_named(n).describe())))
    return 0


def report_context() -> StudyContext:
    """What the report's tables need to know of the study (tuners.analysis.study.StudyContext)."""
    return StudyContext(
        methods=METHODS,
        rl_methods=RL_METHODS,
        families={name: p.family for name, p in PROBLEMS.items()},
        descriptions={name: p.describe() for name, p in PROBLEMS.items()},
        settings={
            "frozen": FROZEN,
            "frozen_paper": FROZEN_PAPER,
            "candidates": CANDIDATES,
            "search": SEARCH,
            "search_paper": SEARCH_PAPER,
            "unavailable": UNAVAILABLE,
        },
    )


def search_cells() -> list[StudyCell]:
    """The settings search: every candidate of every method, the same seeds and budget, on the search task."""
    return [
        StudyCell(method, SEARCH["task"], seed, SEARCH["budget"], options, task_kwargs=SEARCH["task_kwargs"])
        for method in METHODS
        for options in CANDIDATES[method]
        for seed in SEARCH["seeds"]
    ]


def search_winners(rows: dict[str, LeaderboardRow]) -> dict[str, tuple[dict, list[tuple[dict, float]]]]:
    """{method: (winning options, [(candidate, median final cost), ...])}; ties go to the earlier candidate."""
    cells = search_cells()
    out = {}
    for method in METHODS:
        scored = []
        for options in CANDIDATES[method]:
            costs = [
                rows[c.key].best_cost for c in cells if (c.method, c.options) == (method, options) and c.key in rows
            ]
            scored.append((options, float(np.median(costs)) if costs else float("inf")))
        out[method] = (min(scored, key=lambda s: s[1])[0], scored)
    return out


def _subset(parser, flag: str, text: str | None, valid: tuple, cast=str) -> tuple:
    if text is None:
        return valid
    try:
        items = [cast(x) for x in unique(names(text), flag)]
    except ValueError:
        parser.error(f"{flag}: not a list of numbers: {text!r}")
    bad = [x for x in items if x not in valid]
    if bad or not items:
        shown = ", ".join(map(str, valid))
        extra = [m for m in bad if m in UNAVAILABLE]
        why = "".join(f"; {m}: {UNAVAILABLE[m]}" for m in extra)
        parser.error(f"{flag}: {bad or 'none given'} not in the preset (valid: {shown}){why}")
    return tuple(items)


def import_cells(args: argparse.Namespace, named: Preset, out: Path) -> int | None:
    """Put the committed cells of ``--cells`` into the store before the run; an exit code if it cannot."""
    from tuners.harness.committed_cells import read_cells
    from tuners.harness.store import ResultStore, StoreError, StoreFull, open_store

    path = out / STORE_NAME
    try:
        if args.fresh:
            open_store(path, resume=False, fresh=True)[0].close()
        store = ResultStore(path)
    except StoreError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3 if isinstance(exc, StoreFull) else 2
    try:
        if len(store) and not args.resume and not args.fresh:
            print(f"error: {path} already holds {len(store)} rows; pass --resume or --fresh", file=sys.stderr)
            return 2
        valid = {c.key for c in study_cells(named, frozen=not args.defaults)[0]}
        got = read_cells(args.cells, METHODS, valid)
        for message in got.problems:
            print(f"warning: {message}", file=sys.stderr)
        if got.stale:
            which = Counter(f"{r.tuner} v{r.tuner_version}" for r in got.stale)
            print(f"{len(got.stale)} committed cells are stale, run by an older method version "
                  f"({', '.join(f'{k}: {n}' for k, n in sorted(which.items()))}): they run again, and their re-runs "
                  "replace them in --cells")  # fmt: skip
        added = store.extend(got.rows)
        print(f"imported {added} committed cells of {args.cells} ({len(got.rows) - added} already stored)")
    finally:
        store.close()
    args.resume, args.fresh = True, False
    return None


def export_cells(rows: dict[str, LeaderboardRow], args: argparse.Namespace, named: Preset) -> None:
    """Merge the store's rows of the named preset into ``--cells`` (never dropping a committed row)."""
    from tuners.harness.committed_cells import write_cells

    valid = {c.key for c in study_cells(named, frozen=not args.defaults)[0]}
    written, left = write_cells([r for k, r in rows.items() if k in valid], args.cells)
    for message in left:
        print(f"warning: {message}", file=sys.stderr)
    total = sum(written.values())
    print(f"{total} cells in {args.cells} ({', '.join(f'{n}: {k}' for n, k in written.items()) or 'none'})")


def _grid(args: argparse.Namespace, preset: Preset) -> tuple[list[StudyCell], list[Skipped]]:
    """The cells the flags ask for (the settings search's, or the preset's) and the ones left out."""
    return (search_cells(), []) if args.search else study_cells(preset, frozen=not args.defaults)


class Study(Experiment):
    """The RL-versus-metaheuristics study (module docstring): cells of method x problem x budget x seed."""

    prog = "python -m tuners.study"
    description = __doc__.splitlines()[0]
    store_name = "study.sqlite"
    default_out = "runs/study"
    runner = staticmethod(run_study_cell)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        p.add_argument("--preset", default="quick", help=f"one of {', '.join(PRESETS)}")
        p.add_argument("--methods", default=None, help="a subset of the preset's methods (comma-separated)")
        p.add_argument("--tasks", default=None, help=f"a subset of the preset's tasks, of {', '.join(TASKS)}")
        p.add_argument("--budgets", default=None, help="a subset of the preset's budgets (comma-separated)")
        p.add_argument(
            "--seeds",
            default=None,
            help="a subset of the preset's seeds, e.g. 0-4 or 3,7 (a budget runs those of its seeds it has)",
        )
        p.add_argument("--defaults", action="store_true", help="every method with its defaults, not the frozen ones")
        p.add_argument("--search", action="store_true", help="run the settings search instead (prints the winners)")
        p.add_argument(
            "--cells",
            default=None,
            metavar="DIR",
            help="committed cells (one .jsonl.gz per problem, e.g. docs/results/study/cells): imported into the "
            "store first, so that only the missing cells run; the finished cells are merged back into DIR afterwards",
        )
        p.add_argument("--no-run", action="store_true", help="run no cell: import and export --cells, write the report")
        p.add_argument(
            "--cards",
            action="store_true",
            help="compute the landscape cards of the chosen problems (cards.json in --out, reused when present)",
        )
        p.add_argument("--card-starts", type=int, default=32, help="Sobol starts per landscape card (>= 30 reported)")

    def configure(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> Preset:
        """The preset, narrowed by --methods, --tasks and --budgets."""
        if args.preset not in PRESETS:
            parser.error(f"unknown preset {args.preset!r}; valid: {', '.join(PRESETS)}")
        preset = PRESETS[args.preset]
        preset = replace(
            preset,
            methods=_subset(parser, "--methods", args.methods, preset.methods),
            tasks=_subset(parser, "--tasks", args.tasks, preset.tasks),
            budgets=_subset(parser, "--budgets", args.budgets, preset.budgets, int),
        )
        if args.seeds is not None:
            try:
                chosen = tuple(parse_seeds(args.seeds))
            except ValueError as exc:
                parser.error(f"--seeds {args.seeds!r}: {exc}")
            most = max(preset.seeds_at(b) for b in preset.budgets)
            if max(chosen) >= most:
                parser.error(f"--seeds {args.seeds!r}: the preset's budgets have seeds 0-{most - 1} at most")
            preset = replace(preset, chosen_seeds=chosen)
        if args.card_starts < 2:
            parser.error(f"--card-starts must be >= 2, got {args.card_starts}")
        if args.cells is not None and Path(args.cells).exists() and not Path(args.cells).is_dir():
            parser.error(f"--cells {args.cells}: not a folder")
        if "ngopt" in preset.methods and not args.search:
            try:
                import nevergrad  # noqa: F401
            except ImportError:
                parser.error("--methods ngopt needs Nevergrad: pip install -e '.[hpo]' (the hpo extra)")
        return preset

    def cells(self, args: argparse.Namespace, plan: Preset) -> list[StudyCell]:
        if args.cards:
            return []
        cells, skipped = _grid(args, plan)
        for s in skipped:
            print(f"not run: {s.method} on {s.task} at {s.budget} episodes: {s.reason}", file=sys.stderr)
        return [] if args.no_run else cells

    def before_run(self, args: argparse.Namespace, plan: Preset, cells) -> int | None:
        """--cards answers without a run; --cells imports the committed cells into the store."""
        if args.cards:
            return print_cards(plan.tasks, Path(args.out), args.card_starts)
        if args.cells is not None and not args.search:
            return import_cells(args, PRESETS[args.preset], Path(args.out))
        return None

    def report(self, args: argparse.Namespace, plan: Preset, cells, finished: Finished) -> None:
        """report.md, study.csv and the figures (or the search's winners); --cells gets the finished cells."""
        from tuners.reporting.study import write_search_report, write_study_report

        out, rows, named = finished.out, finished.rows, PRESETS[args.preset]
        every, skipped = _grid(args, plan)
        if args.search:
            text = write_search_report(search_winners(rows), out, report_context())
        else:
            if args.cells is not None:
                export_cells(rows, args, named)
            mine = [rows[c.key] for c in every if c.key in rows]
            planned = Counter((c.task, c.budget) for c in every)
            missing = [(c.task, c.method, c.budget) for c in every if c.key not in rows]
            text = write_study_report(mine, plan, skipped, out, report_context(), wall_time=finished.wall_time,
                                      frozen=not args.defaults, named=named, cards=load_cards(out),
                                      planned=planned, missing=missing)  # fmt: skip
        print(text)
        print(f"{len(every)} cells in {finished.wall_time:.1f} s; report in {out / 'report.md'}", file=sys.stderr)


EXPERIMENT = Study()
STORE_NAME = Study.store_name


def parse_args(argv=None) -> tuple[argparse.Namespace, Preset]:
    """The flags and the preset they ask for; bad input exits 2 with a message, before any work."""
    return driver.parse(EXPERIMENT, argv)


def run(args: argparse.Namespace, preset: Preset) -> int:
    return driver.run_experiment(EXPERIMENT, args, preset)


def main(argv=None) -> int:
    return driver.main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
