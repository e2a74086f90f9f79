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

from tuners.cli import parse_seeds
from tuners.registry import make_tuner


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m tuners.robust", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--task", default="s_shape")
    p.add_argument("--scenarios", default="robust", help="scenario preset (default robust)")
    p.add_argument("--k", type=int, default=8, help="training scenarios per evaluation (default 8)")
    p.add_argument("--test-k", type=int, default=32, help="test scenarios (default 32)")
    p.add_argument("--budget", type=int, default=None, help="tuner evaluations (default 600; --quick 24)")
    p.add_argument("--seeds", default=None, help="default 0-2; --quick 0")
    p.add_argument("--dt", type=float, default=None, help="control period (default 0.02; --quick 0.1)")
    p.add_argument("--tuner", default="igwo", help="the tuner for both (default igwo)")
    p.add_argument("--out", default="runs/robust")
    args = p.parse_args(argv)
    from wmr_gym import PAPER_HYBRID_PARAMS, make_objective
    from wmr_gym.objective import make_robust_objective

    budget = args.budget or (24 if args.quick else 600)
    seeds = parse_seeds(args.seeds or ("0" if args.quick else "0-2"))
    dt = args.dt or (0.1 if args.quick else 0.02)
    if budget < 1 or args.k < 1 or args.test_k < 1:
        p.error("--budget, --k and --test-k must be >= 1")
    sim = {"dt": dt}
    nominal = make_objective(args.task, sim=sim)
    test = make_robust_objective(args.task, scenarios=args.scenarios, k=args.test_k, seed=10_000, sim=sim)
    pp = PAPER_HYBRID_PARAMS
    paper = np.r_[pp[:9], (pp[9] + pp[10]) / 2, (pp[11] + pp[12]) / 2]
    rows = []
    t0 = time.perf_counter()

    def score(label, seed, gains, episodes, train):
        c = test.scenario_costs(gains[None])[0]
        worst = np.sort(c)[-max(1, int(np.ceil(0.2 * c.size))) :]
        diverged = int((c > test.problem.sim.worst_tracking_cost).sum())
        row = [nominal(gains[None])[0], train(gains[None])[0], c.mean(), worst.mean(), c.max(), diverged]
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
