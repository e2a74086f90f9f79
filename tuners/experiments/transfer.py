"""Do tuned gains transfer to other plants? ``python -m tuners.transfer`` (docs/design.md#plants).

Every controller of the table is tuned on a plant (``--tuned-on``: the paper's eq. 22, the physical
no-slip robot, and that robot with motors limited to :data:`MOTOR_LIMIT`, which then goes with the
gains to every scoring plant) by each tuner and seed at one budget, and its best gains are then
scored, outside the budget, on every scoring plant (``--scored-on``):

* ``eq22``: the paper's model; ``physical``: the nonholonomic robot (compiled);
* ``mujoco``: the MuJoCo robot, nominal; ``mujoco_low_friction``: its floor friction 0.1 (the tyres
  slip); ``mujoco_payload``: 50 % more mass and yaw inertia (a payload spread like the body).

A cell is one tuning and its scores (stored in the row's ``extra["transfer"]``), so the grid
resumes like every grid of the project. The scoring plants are not part of a cell's identity: a
grid resumed with another ``--scored-on`` keeps its stored scores, and a plant they lack is left
out of the table (``--fresh`` scores again). It writes to ``--out`` (default ``runs/transfer``):
``transfer.sqlite``, ``transfer.csv`` (one line per controller, task, tuning and scoring plant),
``report.md`` (per task: median cost / diverged runs / median peak torque) and ``paths_<task>.png``
(the best run of the first controller on eq. 22 and on MuJoCo, for gains tuned on each plant).
``--quick`` checks the pipeline in a minute; its numbers mean nothing.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tuners.analysis.transfer import TransferRecord, summarise_transfer
from tuners.contract.registry import available_tuners
from tuners.harness import experiment as driver
from tuners.harness.cells import CellSpec, run_cell
from tuners.harness.cli import names, parse_seeds, unique
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.rows import LeaderboardRow
from tuners.reporting.transfer import plot_paths, transfer_markdown, write_transfer_csv
from wmr_gym import available_controllers, available_tasks
from wmr_gym.atomic import atomic_write

__all__ = [
    "SCORING_PLANTS",
    "TUNING_PLANTS",
    "TUNING_OPTIONS",
    "MOTOR_LIMIT",
    "scoring_plant",
    "TransferConfig",
    "TransferCell",
    "LQR_MODEL_CHOICES",
    "design_for",
    "transfer_cells",
    "score_on_plants",
    "run_transfer_cell",
    "main",
]

#: The scoring plants: label -> the ``PlantOptions`` (as make_problem's ``plant=``) of each.
SCORING_PLANTS: dict[str, dict[str, Any]] = {
    "eq22": {},
    "physical": {"model": "physical"},
    "mujoco": {"model": "mujoco"},
    "mujoco_low_friction": {"model": "mujoco", "model_params": {"floor_friction": 0.1}},
    "mujoco_payload": {"model": "mujoco", "mass_factor": 1.5, "inertia_factor": 1.5},
}
#: The motor limit of the limited tuning plant, N m: half the tyres' traction limit on the nominal floor
#: (mu m g r / 2 = 1.0 x 4 kg x 9.81 x 0.05 / 2 = 0.98 N m a wheel), so that the motors cannot spin the wheels.
MOTOR_LIMIT = 0.5
#: The plants gains are tuned on (compiled, so that a tuning costs what it costs on eq. 22): label -> plant.
#: A tuning plant's motor limit goes with the gains to every scoring plant (the motors are the robot's).
TUNING_OPTIONS: dict[str, dict[str, Any]] = {
    "eq22": {},
    "physical": {"model": "physical"},
    "physical_limited": {"model": "physical", "torque_limit": MOTOR_LIMIT},
}
TUNING_PLANTS: tuple[str, ...] = tuple(TUNING_OPTIONS)
#: Every tunable controller with a compiled form (the NMPC, seconds an episode, is not tuned here).
DEFAULT_CONTROLLERS = ("lqr_fopid", "kanayama_lqr", "integral_backstepping", "bsc_fopid", "pid_lqr", "pid_lqr_integer")
#: The default comparison's two best tuners at 1,000 episodes (README, "Tuners at equal budget").
DEFAULT_TUNERS = ("pso", "gwo")
DEFAULT_TASKS = ("s_shape",)
REPORT_FILES = ("transfer.csv", "report.md")


@dataclass(frozen=True)
class TransferConfig:
    """The grid: controllers x tasks x tuning plants x tuners x seeds at one budget, scored on ``scored_on``."""

    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    tasks: tuple[str, ...] = DEFAULT_TASKS
    tuners: tuple[str, ...] = DEFAULT_TUNERS
    seeds: tuple[int, ...] = tuple(range(10))
    budget: int = 1000
    tuned_on: tuple[str, ...] = TUNING_PLANTS
    scored_on: tuple[str, ...] = tuple(SCORING_PLANTS)
    lqr_model: str = "eq22"


#: ``--lqr-model``: ``eq22``, the paper's design on every plant (the committed table); ``auto``, the design each
#: plant calls for (:func:`wmr_gym.controllers.lqr_tracking.lqr_config_for_plant`).
LQR_MODEL_CHOICES = ("eq22", "auto")


def design_for(plant: dict[str, Any], lqr_model: str) -> dict[str, Any] | None:
    """The ``controller_config`` of a plant under ``lqr_model`` (None: the default, eq. 22)."""
    if lqr_model == "eq22":
        return None
    from dataclasses import asdict

    from wmr_gym import PlantOptions, SimConfig
    from wmr_gym.controllers.lqr_tracking import lqr_config_for_plant

    config = lqr_config_for_plant(PlantOptions(**plant), SimConfig().dt)
    return None if config.lqr_model == "eq22" else asdict(config)


def _of_spec(name: str) -> property:
    """A read-only attribute of the cell's :class:`CellSpec` (what the runner and the store ask a cell)."""
    return property(lambda cell: getattr(cell.spec, name), doc=f"The spec's ``{name}``.")


@dataclass(frozen=True)
class TransferCell:
    """One tuning of the grid and the plants its best gains are scored on; its identity is its spec's."""

    controller: str
    tuned_on: str
    scored_on: tuple[str, ...]
    spec: CellSpec
    lqr_model: str = "eq22"

    key = _of_spec("key")
    tuner = _of_spec("tuner")
    task = _of_spec("task")
    seed = _of_spec("seed")
    budget = _of_spec("budget")


def transfer_cells(config: TransferConfig) -> list[TransferCell]:
    cells = []
    for task in config.tasks:
        for controller in config.controllers:
            for tuned_on in config.tuned_on:
                problem: dict[str, Any] = {"controller": controller}
                if TUNING_OPTIONS[tuned_on]:
                    problem["plant"] = TUNING_OPTIONS[tuned_on]
                design = design_for(TUNING_OPTIONS[tuned_on], config.lqr_model)
                if design is not None:
                    problem["controller_config"] = design
                for tuner in config.tuners:
                    for seed in config.seeds:
                        spec = CellSpec(tuner, task, seed, config.budget, {}, problem)
                        cells.append(TransferCell(controller, tuned_on, config.scored_on, spec, config.lqr_model))
    return cells


def scoring_plant(scored_on: str, tuned_on: str = "eq22") -> dict[str, Any]:
    """The ``PlantOptions`` fields of a scoring plant for gains tuned on ``tuned_on`` (its motor limit kept)."""
    limit = TUNING_OPTIONS[tuned_on].get("torque_limit")
    return {**SCORING_PLANTS[scored_on], **({} if limit is None else {"torque_limit": limit})}


def _problem(task: str, controller: str, plant: str, tuned_on: str, lqr_model: str = "eq22"):
    from wmr_gym import make_problem

    options = scoring_plant(plant, tuned_on)
    return make_problem(
        task, controller=controller, plant=options or None, controller_config=design_for(options, lqr_model)
    )


def score_on_plants(
    task: str, controller: str, gains, plants, tuned_on: str = "eq22", lqr_model: str = "eq22"
) -> dict[str, dict[str, Any]]:
    """The gains' cost, divergence, peak torque and MSE triple on each scoring plant (one episode each), the LQR
    laws designed as ``lqr_model`` says for each plant."""
    out = {}
    for plant in plants:
        problem = _problem(task, controller, plant, tuned_on, lqr_model)
        r = problem.run(problem.build(np.asarray(gains, dtype=float)[None]))
        diverged = bool(r.diverged[0])
        out[plant] = {
            "cost": float(r.cost[0]),
            "diverged": diverged,
            "diverge_time": float(r.diverge_time[0]),
            "peak_torque": float(r.peak_torque[0]),
            "mse": None if diverged else [float(v) for v in r.mse[0]],
        }
    return out


def run_transfer_cell(cell: TransferCell, progress=None) -> LeaderboardRow:
    """Tune on the cell's plant, then score the best gains on every scoring plant (outside the budget)."""
    row = run_cell(cell.spec, progress)
    scores = score_on_plants(cell.task, cell.controller, row.best_x, cell.scored_on, cell.tuned_on, cell.lqr_model)
    return replace(row, extra={**row.extra, "transfer": {"tuned_on": cell.tuned_on, "scores": scores}})


def _records(cells: list[TransferCell], rows: dict[str, LeaderboardRow]) -> list[TransferRecord]:
    out = []
    for c in cells:
        row = rows.get(c.key)
        if row is not None and "transfer" in row.extra:
            out.append(
                TransferRecord(c.controller, c.task, c.tuner, c.seed, c.tuned_on, row.extra["transfer"]["scores"])
            )
    return out


def _paths(cells: list[TransferCell], rows: dict[str, LeaderboardRow], task: str, controller: str):
    """(reference (T, 2), {label: path (T, 2)}): the best run tuned on each plant, on eq. 22 and on MuJoCo."""
    paths, reference = {}, None
    for tuned_on in dict.fromkeys(c.tuned_on for c in cells):
        mine = [
            rows[c.key]
            for c in cells
            if c.key in rows and (c.task, c.controller, c.tuned_on) == (task, controller, tuned_on)
        ]
        if not mine:
            continue
        best = min(mine, key=lambda r: r.best_cost)
        for plant in ("eq22", "mujoco"):
            if plant == "mujoco" and "mujoco" not in cells[0].scored_on:
                continue
            problem = _problem(task, controller, plant, tuned_on)
            traces = problem.run(problem.build(np.asarray(best.best_x)[None]), record=True).traces
            reference = traces.reference[:, :2]
            paths[f"tuned on {tuned_on}, run on {plant}"] = traces.pose[0, :, :2]
    return reference, paths


class Transfer(Experiment):
    """The transfer table (module docstring)."""

    prog = "python -m tuners.transfer"
    description = __doc__.splitlines()[0]
    store_name = "transfer.sqlite"
    default_out = "runs/transfer"
    runner = staticmethod(run_transfer_cell)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        p.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS), help="comma-separated controllers")
        p.add_argument("--tasks", default=",".join(DEFAULT_TASKS), help="comma-separated tasks")
        p.add_argument("--tuners", default=",".join(DEFAULT_TUNERS), help="comma-separated tuners")
        p.add_argument("--seeds", default="0-9", help="seeds, e.g. 0-9 or 1,3")
        p.add_argument("--budget", type=int, default=1000, help="episodes per tuning")
        p.add_argument("--tuned-on", default=",".join(TUNING_PLANTS), help=f"of {', '.join(TUNING_PLANTS)}")
        p.add_argument("--scored-on", default=",".join(SCORING_PLANTS), help=f"of {', '.join(SCORING_PLANTS)}")
        p.add_argument(
            "--lqr-model",
            choices=LQR_MODEL_CHOICES,
            default="eq22",
            help="the LQR laws' design: eq22 on every plant, or auto (the two-motor robot on plants of wheel torques)",
        )
        p.add_argument("--quick", action="store_true", help="1 controller, 1 tuner, 1 seed, 30 episodes")

    def configure(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> TransferConfig:
        """The grid the flags ask for; a MuJoCo scoring plant without mujoco installed is refused here."""
        try:
            seeds = tuple(parse_seeds(args.seeds))
        except ValueError as exc:
            parser.error(str(exc))
        chosen = {}
        for flag, text, valid in (
            ("--controllers", args.controllers, [c for c in available_controllers() if c != "nmpc"]),
            ("--tasks", args.tasks, available_tasks()),
            ("--tuners", args.tuners, available_tuners()),
            ("--tuned-on", args.tuned_on, TUNING_PLANTS),
            ("--scored-on", args.scored_on, tuple(SCORING_PLANTS)),
        ):
            items = unique(names(text), flag)
            bad = [x for x in items if x not in valid]
            if bad or not items:
                parser.error(f"{flag}: unknown {bad or 'none given'}; valid: {', '.join(valid)}")
            chosen[flag] = tuple(items)
        if args.budget < 1:
            parser.error(f"--budget must be >= 1, got {args.budget}")
        if any(SCORING_PLANTS[p].get("model") == "mujoco" for p in chosen["--scored-on"]):
            try:
                from wmr_gym.plants.mujoco_robot import require_mujoco

                require_mujoco()
            except ImportError as exc:
                parser.error(f"{exc}; or leave the mujoco plants out of --scored-on")
        config = TransferConfig(chosen["--controllers"], chosen["--tasks"], chosen["--tuners"], seeds, args.budget,
                                chosen["--tuned-on"], chosen["--scored-on"], args.lqr_model)  # fmt: skip
        if args.quick:
            config = replace(config, controllers=config.controllers[:1], tuners=config.tuners[:1],
                             seeds=config.seeds[:1], budget=30)  # fmt: skip
        return config

    def cells(self, args: argparse.Namespace, plan: TransferConfig) -> list[TransferCell]:
        return transfer_cells(plan)

    def report(self, args: argparse.Namespace, plan: TransferConfig, cells, finished: Finished) -> None:
        """transfer.csv, report.md and the paths figure of each task."""
        entries = summarise_transfer(_records(cells, finished.rows), plan.scored_on)
        write_transfer_csv(entries, finished.out / "transfer.csv")
        header = (
            f"# Do tuned gains transfer?\n\n{', '.join(plan.tuners)}, {plan.budget} episodes per tuning, seeds "
            f"{list(plan.seeds)}. Each entry: the median cost of the tuned runs' best gains on the scoring plant "
            "(a diverged run counts with its penalty) / the runs that diverged / the median peak wheel torque "
            "(N m) of the runs that did not."
        )
        text = transfer_markdown(entries, scored_on=plan.scored_on, header=header)
        atomic_write(finished.out / "report.md", text)
        for task in plan.tasks:
            reference, paths = _paths(cells, finished.rows, task, plan.controllers[0])
            if paths:
                plot_paths(reference, paths, finished.out / f"paths_{task}.png",
                           title=f"{plan.controllers[0]} on {task}: best tuned gains")  # fmt: skip
        print(text)
        print(f"{len(cells)} cells in {finished.wall_time:.1f} s; table in {finished.out / 'transfer.csv'}",
              file=sys.stderr)  # fmt: skip


EXPERIMENT = Transfer()
STORE_NAME = Transfer.store_name


def parse_args(argv=None) -> tuple[argparse.Namespace, TransferConfig]:
    """The flags and the grid they ask for; bad input exits 2 with a message, before any work."""
    return driver.parse(EXPERIMENT, argv)


def main(argv=None) -> int:
    return driver.main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
