"""The NMPC against the 20 ms control period, and against the tuned hybrid, on this machine.

    python tools/nmpc_timing.py [--out docs/results/nmpc/timing.md]

1. Solve time per control step (mean, p95, max) and iterations, for each solver of
   :data:`wmr_gym.controllers.nmpc.SOLVERS` and horizons of 10 and 20 samples, over a
   whole closed-loop S-shape (the robot starts on the reference; no input limits).
2. Per task, the NMPC's cost at its default weights beside the paper's published gains
   and the best hybrid gains any tuner found here (the landscape cards' best ends,
   docs/results/study/cards.json), as the hybrid's cost over the NMPC's, and the
   controllers' cost per control step.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import wmr_gym
from wmr_gym.controllers import HybridController
from wmr_gym.controllers.nmpc import NMPC_DEFAULT, SOLVERS, NMPCController, NMPCSettings
from wmr_gym.simulator import simulate
from wmr_gym.tasks.trajectories import PAPER_TASKS, make_task

#: The best tuned costs of the paper's box (the landscape cards' best end of 32 descents; gradient tuners agree).
BEST_HYBRID = {"s_shape": 2.5167e-4, "circle": 4.6677e-6, "figure8": 3.1054e-6}


def timing_rows(task: str) -> list[str]:
    rows = []
    for horizon in (10, 20):
        for solver in SOLVERS:
            ctrl = NMPCController(np.array(NMPC_DEFAULT)[None], settings=NMPCSettings(horizon=horizon, solver=solver))
            result = simulate(ctrl, make_task(task), backend="numpy")
            s = ctrl.stats[0].summary()
            fits = "yes" if s["ms_max"] < 20.0 else ("p95 only" if s["ms_p95"] < 20.0 else "no")
            rows.append(f"| {solver} | {horizon} | {s['ms_mean']:.2f} | {s['ms_p95']:.2f} | {s['ms_max']:.2f} | "
                        f"{s['iterations_mean']:.1f} | {s['failures']} | {fits} | {result.cost[0]:.3e} |")  # fmt: skip
    return rows


def ratio_rows() -> list[str]:
    rows = []
    for task in PAPER_TASKS:
        ctrl = NMPCController(np.array(NMPC_DEFAULT)[None])
        t0 = time.perf_counter()
        nmpc = simulate(ctrl, make_task(task), backend="numpy").cost[0]
        ms_nmpc = (time.perf_counter() - t0) / len(ctrl.stats[0].seconds) * 1e3
        obj = wmr_gym.make_objective(task)
        paper = obj(np.asarray(wmr_gym.PAPER_GAINS)[None])[0]
        hybrid = HybridController.from_gains(np.asarray(wmr_gym.PAPER_GAINS)[None])
        steps = make_task(task).duration / 0.02
        t0 = time.perf_counter()
        for _ in range(20):
            simulate(hybrid, make_task(task))
        us_hybrid = (time.perf_counter() - t0) / 20 / steps * 1e6
        best = BEST_HYBRID[task]
        rows.append(f"| {task} | {nmpc:.3e} | {paper:.3e} ({paper / nmpc:,.0f}x) | {best:.3e} ({best / nmpc:,.0f}x) | "
                    f"{us_hybrid:.2f} us | {ms_nmpc:.2f} ms |")  # fmt: skip
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/results/nmpc/timing.md")
    args = parser.parse_args(argv)
    lines = ["Solve time per control step on the S-shape (1,207 steps), default weights, no limits; 20 ms period.", "",
             "| solver | horizon | mean ms | p95 ms | max ms | iterations | failed solves | fits 20 ms | cost |",
             "|---|---:|---:|---:|---:|---:|---:|---|---:|", *timing_rows("s_shape"), "",
             "The tuned hybrid against the NMPC (horizon 10, sqp_qrqp), cost and cost per control step:", "",
             "| task | NMPC | paper's gains (x NMPC) | best tuned hybrid (x NMPC) | hybrid per step | NMPC per step |",
             "|---|---:|---:|---:|---:|---:|", *ratio_rows()]  # fmt: skip
    text = "\n".join(lines) + "\n"
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
