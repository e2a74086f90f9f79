"""Which controller for my robot? ``python -m tuners.which`` (also ``wmrtrack which``).

Every tracker of the registry that a robot's owner would weigh, tuned the same way on the same robot and
scored on what decides a deployment. The robot is the example's (``examples/robot.yaml``: 12 kg,
0.4 kg m^2, 8 cm wheels, a 0.4 m track). It runs on the physical plant with motors that saturate at
5 N m. Each tunable controller is tuned by CMA-ES (``--budget`` episodes, ``--seeds``). Its median-seed
gains are then scored:

* the tracking cost, the RMS position error and the peak torque on the nominal robot;
* divergences, and the worst RMS error, over ``--robust-k`` robust scenarios (32 by default; the committed
  table ran 16): the robust preset's mass, inertia, friction, sensor noise, disturbance and start offsets, at
  the same 5 N m motors;
* the compute per control step of one robot's controller, p50, p95 and p99, against the 20 ms control
  period: its numpy law in Python, the NMPC's CasADi solve, MPPI's compiled kernel on one thread (and, in
  a section of its own, on one and two threads).

MPPI (the MPPI sampler, own cost: Nav2's sampler settings, our tracking cost) runs at its default weights (1,000
samples x 56 steps: an episode costs seconds, so it is not tuned here). The NMPC (the ``mpc`` extra, on by
default when CasADi is installed) runs at its default weights and predicts with the plant's own model, the
no-slip rows of the physical plant, with the 5 N m as hard bounds
(:func:`wmr_gym.controllers.nmpc.settings_for_plant`). Its robust count is the first ``--nmpc-robust-k``
(default: all ``--robust-k``) of the same scenarios, on the tasks of ``--nmpc-tasks`` (default: all). The report
goes to ``--out`` (``report.md``, ``which.csv``; ``scores.jsonl`` keeps each scored row, so a rerun with
``--resume`` scores only what is new; an NMPC row's key names its model, so a row scored with another model is
not read back).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from tuners.harness import experiment as driver
from tuners.harness.cells import CellSpec, run_cell
from tuners.harness.cli import parse_seeds
from tuners.harness.experiment import Experiment, Finished
from wmr_gym import make_objective, make_scenarios
from wmr_gym.atomic import atomic_write
from wmr_gym.bench import kernel_step_seconds, per_step_compute
from wmr_gym.tasks.scenarios import ScenarioDistribution

__all__ = ["ROBOT", "CONTROLLERS", "EXPERIMENT", "STORE_NAME", "main", "score", "row_key", "mppi_threads"]

STORE_NAME = "which.sqlite"
SCORES_NAME = "scores.jsonl"
#: The example robot (examples/robot.yaml) as RobotParams fields, and its motors.
ROBOT = {"mass": 12.0, "inertia": 0.4, "wheel_radius": 0.08, "track_width": 0.4}
PLANT = {"model": "physical", "model_params": {"wheel_inertia": 0.002}, "torque_limit": 5.0}
#: The tuned trackers; MPPI joins at its defaults, and the NMPC at its default weights when casadi is installed.
CONTROLLERS = ("lqr_fopid", "bsc_fopid", "rpp", "rpp_nav2", "stanley")
TASKS = ("s_shape", "figure8")
ROBUST_K = 32


def problem_options(controller: str) -> dict:
    return {"controller": controller, "robot": dict(ROBOT), "plant": dict(PLANT)}


def _scenarios() -> ScenarioDistribution:
    """The robust preset, at the 5 N m motors of the table."""
    return replace(make_scenarios("robust"), torque_limit=(PLANT["torque_limit"],) * 2)


def score(controller: str, task: str, params: np.ndarray, seed: int = 0, robust_k: int = ROBUST_K) -> dict:
    """One row of the table: nominal cost, RMS, peak torque; robust divergences over ``robust_k`` scenarios;
    per-step compute (µs)."""
    objective = make_objective(task, **problem_options(controller))
    run = objective.evaluate(params[None, :], record=True)
    rng = np.random.default_rng([seed, 7])
    drawn = [_scenarios().sample(rng) for _ in range(robust_k)]
    problem = objective.problem
    plants = [replace(sc.plant, model=PLANT["model"], model_params=problem.plant.model_params) for sc in drawn]
    offsets = np.array([sc.initial_offset for sc in drawn])
    seeds = [sc.noise_seed for sc in drawn]
    robust = problem.run(problem.build(np.repeat(params[None, :], robust_k, axis=0)), plant=plants,
                         initial_offset=offsets, seeds=seeds)  # fmt: skip
    rms = robust.rms_position_error
    return {
        "controller": controller,
        "task": task,
        "cost": float(run.cost[0]),
        "rms_cm": float(100 * run.rms_position_error[0]),
        "peak_torque": float(run.peak_torque[0]),
        "robust_k": robust_k,
        "robust_diverged": int(robust.diverged.sum()),
        "robust_worst_rms_cm": float(100 * rms[~robust.diverged].max()) if (~robust.diverged).any() else np.inf,
        **per_step_compute(problem, params, run.traces),
        **_prediction_model(controller),
    }


def _prediction_model(controller: str) -> dict:
    """{"predicts": its model} for a controller that predicts with a model of the plant (the NMPC), else {}."""
    if controller != "nmpc":
        return {}
    from wmr_gym.config import PlantOptions
    from wmr_gym.controllers.nmpc import settings_for_plant

    return {"predicts": settings_for_plant(PlantOptions(**PLANT)).model}


def row_key(controller: str, task: str, params: np.ndarray, robust_k: int) -> str:
    """The key of a scored row in ``scores.jsonl``: what it was scored on (and the NMPC's prediction model)."""
    import json

    return json.dumps([controller, task, [float(v) for v in params], robust_k, *_prediction_model(controller).values()])


class Which(Experiment):
    """The "which controller for my robot" table (module docstring)."""

    prog = "python -m tuners.which"
    description = __doc__.splitlines()[0]
    store_name = STORE_NAME
    default_out = "runs/which"
    runner = staticmethod(run_cell)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        p.add_argument("--controllers", default=",".join(CONTROLLERS), help="comma-separated tuned controllers")
        p.add_argument("--tasks", default=",".join(TASKS), help="comma-separated tasks")
        p.add_argument("--seeds", default="0-4", help="tuning seeds")
        p.add_argument("--budget", type=int, default=300, help="CMA-ES episodes per tuning")
        p.add_argument("--nmpc", action=argparse.BooleanOptionalAction, default=None,
                       help="the NMPC at its default weights (default: on with CasADi, off with --quick)")  # fmt: skip
        p.add_argument("--mppi", action=argparse.BooleanOptionalAction, default=None,
                       help="MPPI's row (default: on, off with --quick)")  # fmt: skip
        p.add_argument("--robust-k", type=int, default=ROBUST_K, help="robust scenarios each row is scored on")
        p.add_argument("--nmpc-tasks", default=None, help="comma-separated tasks of the NMPC's rows (default: --tasks)")
        p.add_argument("--nmpc-robust-k", type=int, default=None,
                       help="robust scenarios of the NMPC's rows (default and at most: --robust-k)")  # fmt: skip
        p.add_argument("--quick", action="store_true", help="one seed, 40 episodes, 4 scenarios: a pipeline check")

    def configure(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[CellSpec]:
        from wmr_gym import available_controllers, available_tasks

        args.controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
        args.tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
        bad = [c for c in args.controllers if c not in available_controllers()] + [
            t for t in args.tasks if t not in available_tasks()
        ]
        if bad or not args.controllers or not args.tasks:
            parser.error(f"unknown or missing controllers or tasks: {bad}")
        try:
            args.seed_list = [0] if args.quick else parse_seeds(args.seeds)
        except ValueError as exc:
            parser.error(f"--seeds: {exc}")
        budget = 40 if args.quick else args.budget
        if budget < 1:
            parser.error(f"--budget must be >= 1, got {budget}")
        args.with_nmpc = _wants_nmpc(parser, False if args.quick and args.nmpc is None else args.nmpc)
        args.with_mppi = (not args.quick) if args.mppi is None else args.mppi
        args.robust_k = 4 if args.quick else args.robust_k
        if args.robust_k < 1:
            parser.error(f"--robust-k must be >= 1, got {args.robust_k}")
        if args.nmpc_robust_k is None:
            args.nmpc_robust_k = args.robust_k
        if args.nmpc_robust_k < 1:
            parser.error(f"--nmpc-robust-k must be >= 1, got {args.nmpc_robust_k}")
        args.nmpc_robust_k = min(args.nmpc_robust_k, args.robust_k)
        args.nmpc_tasks = args.tasks if args.nmpc_tasks is None else [t.strip() for t in args.nmpc_tasks.split(",")]
        if not set(args.nmpc_tasks) <= set(args.tasks) or "" in args.nmpc_tasks:
            parser.error(f"--nmpc-tasks must be among --tasks ({', '.join(args.tasks)}), got {args.nmpc_tasks}")
        return [
            CellSpec("cma", task, seed, budget, {}, problem_options(c))
            for c in args.controllers
            for task in args.tasks
            for seed in args.seed_list
        ]

    def cells(self, args: argparse.Namespace, plan: list[CellSpec]) -> list[CellSpec]:
        return plan

    def report(self, args: argparse.Namespace, plan, cells, finished: Finished) -> None:
        from wmr_gym import controller_spec

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        wanted = []  # (controller, task, gains, robust scenarios) of every row, in the table's order
        for c in args.controllers:
            for task in args.tasks:
                mine = [finished.rows[x.key] for x in cells if x.key in finished.rows and x.problem["controller"] == c
                        and x.task == task]  # fmt: skip
                if not mine:
                    print(f"left out {c} on {task}: no finished cell")
                    continue
                median = sorted(mine, key=lambda r: r.best_cost)[len(mine) // 2]
                tuned = f"tuned (median of {len(mine)} seed{'s' * (len(mine) > 1)})"
                costs = [r.best_cost for r in mine]
                spread = f"{max(costs) / min(costs):.3g}x" if min(costs) > 0 else "inf"
                wanted.append((c, task, np.asarray(median.best_gains, dtype=float), args.robust_k, tuned, spread))
        defaults = (("mppi", args.robust_k, args.tasks),) * args.with_mppi
        defaults += (("nmpc", args.nmpc_robust_k, args.nmpc_tasks),) * args.with_nmpc
        for name, k, tasks in defaults:
            wanted += [(name, task, np.asarray(controller_spec(name).default, dtype=float), k, "default", "")
                       for task in tasks]  # fmt: skip
        got = scored(out / SCORES_NAME, [w[:4] for w in wanted])
        rows = [{**row, "gains": w[4], "seed_spread": w[5]} for row, w in zip(got, wanted, strict=True)]
        threads = mppi_threads(args.tasks[0]) if args.with_mppi else []
        from tuners.reporting.which import to_csv, to_markdown

        atomic_write(out / "which.csv", to_csv(rows))
        text = to_markdown(rows, budget=cells[0].budget, seeds=args.seed_list, threads=threads)
        atomic_write(out / "report.md", text)
        print(text)


def scored(path: Path, wanted: list[tuple[str, str, np.ndarray, int]]) -> list[dict]:
    """The table's rows, (controller, task, parameters, robust scenarios) each scored once: a row is appended
    to ``path`` (JSON lines) as it is scored, and a rerun (``--resume``) reads it back instead of scoring it
    again (MPPI's rows cost minutes)."""
    import json

    done = {}
    if path.exists():
        for line in path.read_text().splitlines():
            entry = json.loads(line)
            done[entry["key"]] = entry["row"]
    rows = []
    for i, (controller, task, params, robust_k) in enumerate(wanted, start=1):
        key = row_key(controller, task, params, robust_k)
        if key not in done:
            print(f"scoring {controller} on {task} ({i}/{len(wanted)}) ...", flush=True)
            done[key] = score(controller, task, params, robust_k=robust_k)
            with path.open("a") as fh:
                fh.write(json.dumps({"key": key, "row": done[key]}) + "\n")
        rows.append(done[key])
    return rows


def mppi_threads(task: str, threads=(1, 2)) -> list[dict]:
    """MPPI's compiled per-step compute at its defaults on ``task`` (nominal run), on 1 and 2 threads (µs)."""
    import numba

    objective = make_objective(task, **problem_options("mppi"))
    params = np.asarray(objective.problem.controller.default, dtype=float)
    trace = objective.evaluate(params[None, :], record=True).traces
    rows = []
    for n in threads:
        if n > numba.config.NUMBA_NUM_THREADS:
            continue
        micro = 1e6 * kernel_step_seconds(objective.problem, params, trace, threads=n)
        rows.append({"task": task, "threads": n, **{f"p{q}": float(np.percentile(micro, q)) for q in (50, 95, 99)},
                     "max": float(micro.max()), "steps": int(micro.size)})  # fmt: skip
    return rows


def _wants_nmpc(parser: argparse.ArgumentParser, asked: bool | None) -> bool:
    """--nmpc: None is on when CasADi is installed; True without it exits 2 naming the extra."""
    if asked is False:
        return False
    try:
        import casadi  # noqa: F401
    except ImportError:
        if asked:
            parser.error("--nmpc needs the 'mpc' extra (CasADi): pip install -e '.[mpc]'")
        return False
    return True


EXPERIMENT = Which()


def main(argv=None) -> int:
    return driver.main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
