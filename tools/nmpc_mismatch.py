"""The NMPC under plant mismatch, beside the hybrid tuned on the nominal robot and tuned robust.

    python tools/nmpc_mismatch.py [--k 8] [--test-k 16] [--budget 1000] [--out docs/results/nmpc/mismatch.md]

Per task: the hybrid (``lqr_fopid``) tuned by PSO at ``--budget`` episodes (seed 0) on the nominal
robot and on the robust objective (the "robust" scenarios: mass x 0.8-1.5, inertia x 0.8-1.3,
friction x 0.5-2, a 60 N m torque limit, sensor noise, a disturbance torque, initial offsets; K = ``--k``),
and the NMPC at its default weights (its model the nominal robot, so every scenario is a model
error to it), all scored on the same ``--test-k`` unseen scenarios (seed 10,000, common random
numbers) and on the nominal robot. Reports the mean, the CVaR of the worst 20 % and the worst cost,
and the divergences; the NMPC's loss is its mean on the scenarios over its nominal cost.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tuners import make_tuner
from wmr_gym import make_objective
from wmr_gym.controllers.nmpc import NMPC_DEFAULT
from wmr_gym.objective import cvar, make_robust_objective
from wmr_gym.tasks.scenarios import UNSEEN_SCENARIO_SEED
from wmr_gym.tasks.trajectories import PAPER_TASKS


def _row(label: str, nominal: float, costs: np.ndarray, worst_ok: float) -> str:
    diverged = int((costs > worst_ok).sum())
    return (f"| {label} | {nominal:.3e} | {costs.mean():.3e} | {cvar(costs, 0.2):.3e} | {costs.max():.3e} | "
            f"{diverged}/{costs.size} |")  # fmt: skip


def task_rows(task: str, k: int, test_k: int, budget: int) -> list[str]:
    nominal = make_objective(task)
    train = make_robust_objective(task, k=k, seed=0)
    test = make_robust_objective(task, k=test_k, seed=UNSEEN_SCENARIO_SEED)
    worst_ok = test.problem.sim.worst_tracking_cost
    gains = {}
    for label, objective in (("hybrid tuned nominal", nominal), ("hybrid tuned robust", train)):
        gains[label] = make_tuner("pso", seed=0).minimize(objective, objective.bounds, budget).best_x
    lines = []
    for label, g in gains.items():
        lines.append(_row(label, float(nominal(g[None])[0]), test.scenario_costs(g[None])[0], worst_ok))
    t0 = time.perf_counter()
    w = np.array(NMPC_DEFAULT)[None]
    nmpc_nominal = float(make_objective(task, controller="nmpc")(w)[0])
    nmpc_test = make_robust_objective(task, controller="nmpc", k=test_k, seed=UNSEEN_SCENARIO_SEED)
    costs = nmpc_test.scenario_costs(w)[0]
    lines.append(_row("NMPC, default weights", nmpc_nominal, costs, worst_ok))
    lines.append(f"\nThe NMPC's mean on the scenarios is {costs.mean() / nmpc_nominal:.0f}x its nominal cost "
                 f"({time.perf_counter() - t0:.0f} s for its {test_k + 1} episodes).\n")  # fmt: skip
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k", type=int, default=8)
    ap.add_argument("--test-k", type=int, default=16)
    ap.add_argument("--budget", type=int, default=1000)
    ap.add_argument("--tasks", default=",".join(PAPER_TASKS))
    ap.add_argument("--out", default="docs/results/nmpc/mismatch.md")
    args = ap.parse_args()
    md = ["# The NMPC under plant mismatch", "",
          f"`python tools/nmpc_mismatch.py --k {args.k} --test-k {args.test_k} --budget {args.budget}`: "
          f"{args.test_k} unseen robust scenarios (seed {UNSEEN_SCENARIO_SEED}); PSO, seed 0.", ""]  # fmt: skip
    for task in args.tasks.split(","):
        md += [f"## {task}", "", "| controller | nominal | mean | CVaR 20 % | worst | diverged |",
               "|---|---:|---:|---:|---:|---:|", *task_rows(task, args.k, args.test_k, args.budget)]  # fmt: skip
    text = "\n".join(md) + "\n"
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
