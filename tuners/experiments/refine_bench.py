"""Refinement on stand-in robots: ``python -m tuners.refine_bench [--quick]`` (also ``wmrtrack refine_bench``).

There is no robot here, so each method of :mod:`tuners.experiments.refine_methods` refines the example's
simulation-tuned gains (``examples/output/lqr_fopid/gains.yaml``, tuned on ``examples/robot.yaml``'s physical
plant) on MuJoCo robots that differ from the file (:func:`stand_ins`, from a stated seed):

* the mass x U(0.7, 1.3), the friction x U(0.5, 4), the wheels' inertia x U(0.5, 3);
* sensor noise on the measured pose (sd U(0, 3) mm) and speeds (sd U(0, 0.01));
* a one-period actuation delay on every other robot (:class:`wmr_gym.controllers.delay.ActuationDelay`).

A trial is one MuJoCo episode of the proposed gains, with its own sensor noise; it is unsafe when it diverges or
holds a wheel at the torque limit longer than the verdict's bar. After 5, 10 and 20 trials a method's
recommendation (its best safe trial measured) is scored on the robot with one fixed noise draw, the same for
every method. The reference is CMA-ES with 1,000 episodes straight on that robot (from the simulation's gains,
the same scoring); the gap closed is (sim's gains - refined) / (sim's gains - reference); checkpoints past
``--trials`` are left out. Each (robot, method, seed) is a cell of the store under ``--out``, so the grid
resumes (``--resume``); the report is ``report.md``, ``refine.csv`` and ``refine.png`` there.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from tuners.experiments.refine import context_of, job_of
from tuners.experiments.refine_methods import METHODS, Trial, propose
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.experiment import main as driver_main
from tuners.harness.provenance import provenance
from tuners.harness.rows import LeaderboardRow, cell_key

__all__ = ["EXPERIMENT", "REFERENCE", "STORE_NAME", "StandIn", "RefineCell", "stand_ins", "run_refine_cell", "main"]

ROOT = Path(__file__).resolve().parents[2]
PROBLEM_FILE = ROOT / "examples" / "robot.yaml"
GAINS_FILE = ROOT / "examples" / "output" / "lqr_fopid" / "gains.yaml"
#: The reference's label in the store.
REFERENCE = "cma_1000"
CHECKPOINTS = (5, 10, 20)
EVAL_NOISE_SEED = 999_983


@dataclass(frozen=True)
class StandIn:
    """A stand-in robot: the factors on the file's robot, its sensor noise and its actuation delay."""

    index: int
    mass: float
    friction: float
    wheel_inertia: float
    pose_noise: float
    velocity_noise: float
    delay: int


def stand_ins(n: int = 10, seed: int = 2026) -> list[StandIn]:
    """``n`` robots drawn from the module docstring's ranges with ``seed``."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        m, f, w = rng.uniform(0.7, 1.3), rng.uniform(0.5, 4.0), rng.uniform(0.5, 3.0)
        out.append(
            StandIn(i, float(m), float(f), float(w), float(rng.uniform(0, 3e-3)), float(rng.uniform(0, 0.01)), i % 2)
        )
    return out


@dataclass(frozen=True)
class RefineCell:
    """One method on one robot with one seed, for ``trials`` trials (the reference: ``trials`` episodes)."""

    method: str
    robot: StandIn
    seed: int
    trials: int

    @property
    def tuner(self) -> str:
        return self.method

    @property
    def task(self) -> str:
        return f"robot{self.robot.index}"

    @property
    def budget(self) -> int:
        return self.trials

    @property
    def options(self) -> dict:
        return {"robot": asdict(self.robot), "gains": GAINS_FILE.name}

    @property
    def key(self) -> str:
        return cell_key(self.method, self.task, self.seed, self.trials, self.options, tuner_version=1)


def _robot(job, robot: StandIn):
    """gains (n, k), noise seeds (n,) -> the recorded MuJoCo runs of ``robot``."""
    from wmr_gym.controllers.delay import ActuationDelay

    problem = job.problem
    base = float(getattr(problem.plant.model_params, "wheel_inertia", 2.5e-4) or 2.5e-4)
    plant = replace(problem.plant, model="mujoco", mass_factor=robot.mass, friction_factor=robot.friction,
                    pose_noise_sd=robot.pose_noise, velocity_noise_sd=robot.velocity_noise,
                    model_params={"wheel_inertia": base * robot.wheel_inertia})  # fmt: skip

    def run(x, seeds):
        ctrl = ActuationDelay(problem.build(np.atleast_2d(x)), robot.delay)
        return problem.run(ctrl, plant=plant, seeds=[int(s) for s in seeds], record=True)

    return run


def _noise_seed(*key: int) -> int:
    """A trial's sensor-noise seed, from integers only (Python's hash of a string changes between processes)."""
    return int(np.random.SeedSequence([int(k) for k in key]).generate_state(1)[0] % 2**31)


def _unsafe(job, result) -> np.ndarray:
    from wmr_gym.runtime.verdict import saturation

    return result.diverged | (saturation(result, job.max_torque) > job.verdict.max_saturation)


def _score(job, run, x) -> float:
    return float(run(np.atleast_2d(x), [EVAL_NOISE_SEED]).cost[0])


def _refine(cell: RefineCell, job, run) -> dict:
    ctx = context_of(job, _x_sim())
    trials, compute = [], []
    for k in range(cell.trials):
        t0 = time.perf_counter()
        x = propose(cell.method, ctx, trials, cell.seed)
        compute.append(time.perf_counter() - t0)
        r = run(x[None], [_noise_seed(cell.robot.index, cell.seed, k)])
        trials.append(Trial(x, float(r.cost[0]), bool(_unsafe(job, r)[0]), r.traces.pose[0]))
    at = {}
    for n in (c for c in CHECKPOINTS if c <= cell.trials):
        ok = [t for t in trials[:n] if not t.unsafe]
        at[str(n)] = _score(job, run, min(ok, key=lambda t: t.cost).x) if ok else float("nan")
    best = min((t for t in trials if not t.unsafe), key=lambda t: t.cost, default=trials[0])
    return {"cost_at": at, "unsafe": int(sum(t.unsafe for t in trials)), "trial_costs": [t.cost for t in trials],
            "compute_s": float(np.mean(compute)), "best_x": best.x.tolist(),
            "sim_cost": _score(job, run, _x_sim())}  # fmt: skip


def _reference(cell: RefineCell, job, run) -> dict:
    import cma

    ctx = context_of(job, _x_sim())
    lo, hi = ctx.bounds[:, 0], ctx.bounds[:, 1]
    es = cma.CMAEvolutionStrategy(ctx.to_unit(_x_sim()), 0.1,
                                  {"seed": cell.seed + 1, "popsize": 10, "bounds": [0, 1], "verbose": -9})  # fmt: skip
    best, done, gen = (np.inf, _x_sim()), 0, 0
    while done < cell.trials:
        u = np.asarray(es.ask())
        x = lo + u * (hi - lo)
        r = run(x, [_noise_seed(cell.robot.index, 10_000 + gen, i) for i in range(len(x))])
        cost = np.where(_unsafe(job, r), np.inf, r.cost)
        es.tell(list(u), np.log(np.maximum(r.cost, 1e-300)).tolist())
        i = int(np.argmin(cost))
        best = min(best, (float(cost[i]), x[i]), key=lambda b: b[0])
        done, gen = done + len(x), gen + 1
    return {"cost_at": {str(cell.trials): _score(job, run, best[1])}, "unsafe": 0, "best_x": best[1].tolist(),
            "sim_cost": _score(job, run, _x_sim()), "compute_s": 0.0}  # fmt: skip


def _x_sim() -> np.ndarray:
    from wmr_gym.runtime.gains_file import read_gains

    return read_gains(GAINS_FILE).params


def run_refine_cell(cell: RefineCell, progress=None) -> LeaderboardRow:
    """The cell's trials on its stand-in robot (module docstring), as a store row."""
    t0 = time.perf_counter()
    job = job_of(GAINS_FILE, PROBLEM_FILE)
    run = _robot(job, cell.robot)
    out = _reference(cell, job, run) if cell.method == REFERENCE else _refine(cell, job, run)
    last = out["cost_at"][max(out["cost_at"], key=int)]
    return LeaderboardRow(tuner=cell.method, task=cell.task, seed=cell.seed, budget=cell.trials, best_cost=last,
                          evaluations=cell.trials, wall_time=time.perf_counter() - t0, best_x=out["best_x"],
                          history=[[int(k), v] for k, v in out["cost_at"].items()], options=cell.options,
                          extra={"refine": out}, tuner_version=1, provenance=provenance())  # fmt: skip


class RefineBench(Experiment):
    prog = "python -m tuners.refine_bench"
    description = __doc__.split("\n\n")[0]
    store_name = "refine.sqlite"
    default_out = "runs/refine"
    dask = False
    runner = staticmethod(run_refine_cell)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        p.add_argument("--robots", type=int, default=10, help="stand-in robots")
        p.add_argument("--seeds", type=int, default=3, help="seeds per method and robot")
        p.add_argument("--trials", type=int, default=20, help="trials per refinement")
        p.add_argument("--reference", type=int, default=1000, help="episodes of the CMA-ES reference")
        p.add_argument("--methods", default=",".join(METHODS), help="comma-separated methods")
        p.add_argument("--quick", action="store_true", help="2 robots, 1 seed, 5 trials, a 60-episode reference")

    def configure(self, parser, args):
        if args.quick:
            args.robots, args.seeds, args.trials, args.reference = 2, 1, 5, 60
        args.method_list = [m.strip() for m in args.methods.split(",")]
        bad = [m for m in args.method_list if m not in METHODS]
        if bad or args.robots < 1 or args.seeds < 1 or args.trials < 1 or args.reference < 1:
            parser.error(f"--methods among {', '.join(METHODS)}; --robots, --seeds, --trials, --reference >= 1")
        return None

    def cells(self, args, plan):
        robots = stand_ins(args.robots)
        cells = [RefineCell(REFERENCE, r, 0, args.reference) for r in robots]
        cells += [RefineCell(m, r, s, args.trials) for r in robots for m in args.method_list
                  for s in range(1 if m == "sim" else args.seeds)]  # fmt: skip
        return cells

    def report(self, args, plan, cells, finished: Finished) -> None:
        from tuners.analysis.refine import summarise
        from tuners.reporting.refine import write_report

        rows = [finished.rows[c.key] for c in cells if c.key in finished.rows]
        table = summarise([{"method": r.tuner, "robot": r.task, "seed": r.seed, **r.extra["refine"]} for r in rows],
                          REFERENCE, tuple(n for n in CHECKPOINTS if n <= args.trials))  # fmt: skip
        print(write_report(table, Path(args.out), robots=args.robots, trials=args.trials, reference=args.reference))


EXPERIMENT = RefineBench()
STORE_NAME = RefineBench.store_name


def main(argv=None) -> int:
    return driver_main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
