"""Robust against nominal gains under a scenario preset: ``python -m tuners.robust [--quick]``.

For each seed, a tuner (IGWO by default) tunes the 11 gains twice with the same number of tuner
evaluations: on the nominal objective (one episode per evaluation) and on the
robust objective (mean cost over K training scenarios: K episodes per
evaluation). Both gain sets, and the paper's published gains, are then scored on
the nominal robot and on a fresh set of test scenarios never seen in tuning
(mean, CVaR at 20 % and worst cost). Writes ``robust.csv`` and ``robust.md`` to
``--out`` (default ``runs/robust``).
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from tuners.contract.registry import available_tuners, make_tuner
from tuners.harness.cli import HelpFormatter, out_problem, parse_seeds
from wmr_gym.objective import cvar
from wmr_gym.tasks.scenarios import UNSEEN_SCENARIO_SEED


def parse_args(argv=None) -> argparse.Namespace:
    """The flags, defaults filled in (an explicit value wins, 0 included); bad input exits 2 before any work."""
    p = argparse.ArgumentParser(
        prog="python -m tuners.robust", description=__doc__.splitlines()[0], formatter_class=HelpFormatter
    )
    p.add_argument("--quick", action="store_true", help="tiny budgets: a pipeline check")
    p.add_argument("--task", default="s_shape", help="the task")
    p.add_argument("--scenarios", default="robust", help="scenario preset")
    p.add_argument("--k", type=int, default=8, help="training scenarios per evaluation")
    p.add_argument("--test-k", type=int, default=32, help="test scenarios")
    p.add_argument("--budget", type=int, default=None, help="tuner evaluations (None: 600; --quick 24)")
    p.add_argument("--seeds", default=None, help="None: 0-2; --quick 0")
    p.add_argument("--dt", type=float, default=None, help="control period, s (None: 0.02; --quick 0.1)")
    p.add_argument("--tuner", default="igwo", help="the tuner for both")
    p.add_argument("--out", default="runs/robust", help="output folder")
    args = p.parse_args(argv)
    from wmr_gym import available_tasks
    from wmr_gym.tasks.scenarios import SCENARIO_PRESETS

    def given(value, quick, full):
        return value if value is not None else (quick if args.quick else full)

    args.budget, args.dt = given(args.budget, 24, 600), given(args.dt, 0.1, 0.02)
    try:
        args.seeds = parse_seeds(given(args.seeds, "0", "0-2"))
    except ValueError as exc:
        p.error(f"--seeds: {exc}")
    if args.budget < 1 or args.k < 1 or args.test_k < 1:
        p.error(f"--budget, --k and --test-k must be >= 1, got {args.budget}, {args.k}, {args.test_k}")
    if not 0 < args.dt <= 0.5:
        p.error(f"--dt must be in (0, 0.5] s, got {args.dt}")
    if args.task not in available_tasks():
        p.error(f"unknown task {args.task!r}; available: {', '.join(available_tasks())}")
    if args.scenarios not in SCENARIO_PRESETS:
        p.error(f"unknown scenario preset {args.scenarios!r}; presets: {', '.join(SCENARIO_PRESETS)}")
    if args.tuner not in available_tuners():
        p.error(f"unknown tuner {args.tuner!r}; available: {', '.join(available_tuners())}")
    problem = out_problem(Path(args.out))
    if problem:
        p.error(f"--out {args.out}: {problem}")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    from wmr_gym import PAPER_GAINS, make_objective
    from wmr_gym.objective import make_robust_objective

    budget, seeds, dt = args.budget, args.seeds, args.dt
    sim = {"dt": dt}
    nominal = make_objective(args.task, sim=sim)
    test = make_robust_objective(args.task, scenarios=args.scenarios, k=args.test_k, seed=UNSEEN_SCENARIO_SEED, sim=sim)
    paper = PAPER_GAINS
    rows = []
    t0 = time.perf_counter()

    def score(label, seed, gains, episodes, train):
        c = test.scenario_costs(gains[None])[0]
        diverged = int((c > test.problem.sim.worst_tracking_cost).sum())
        row = [nominal(gains[None])[0], train(gains[None])[0], c.mean(), float(cvar(c, 0.2)), c.max(), diverged]
        rows.append([label, seed, episodes, *row])
        print(f"  {label:<18} seed {seed}: nominal {row[0]:.3e}, train {row[1]:.3e}, test mean {c.mean():.3e}")

    for seed in seeds:
        train = make_robust_objective(args.task, scenarios=args.scenarios, k=args.k, seed=seed, sim=sim)
        g_nom = make_tuner(args.tuner, seed=seed).minimize(nominal, nominal.bounds, budget).best_x
        g_rob = make_tuner(args.tuner, seed=seed).minimize(train, train.bounds, budget).best_x
        score("tuned on nominal", seed, g_nom, budget, train)
        score("tuned robust", seed, g_rob, budget * args.k, train)
    score("paper's gains", "-", paper, 0, make_robust_objective(args.task, scenarios=args.scenarios, k=args.k, sim=sim))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    header = ["gains", "seed", "episodes", "nominal_cost", "train_mean", "test_mean", "test_cvar20", "test_worst"]
    header.append("test_diverged")
    with open(out / "robust.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([header, *rows])
    md = [
        f"Task {args.task}, preset `{args.scenarios}`, {args.tuner} {budget} evaluations, K = {args.k} training "
        f"scenarios, {args.test_k} unseen test scenarios, control period {dt} s; mean over seeds "
        f"{', '.join(map(str, seeds))}.\n",
        "| gains | episodes | nominal cost | training scenarios, mean | test mean | test CVaR 20 % | test worst "
        "| diverged |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label in ("tuned on nominal", "tuned robust", "paper's gains"):
        rs = [r for r in rows if r[0] == label]
        m = np.array([r[3:] for r in rs], dtype=float).mean(axis=0)
        cells = " | ".join(f"{v:.3e}" for v in m[:5])
        md.append(f"| {label} | {rs[0][2]} | {cells} | {m[5]:.1f} |")
    (out / "robust.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
