"""The gradient against its oracle: median and worst relative error per controller and task.

    python tools/gradient_oracle.py [--points 50]

On ``--points`` interior points of each task and differentiable controller, the exact
gradient (``Objective.value_and_grad``) against fourth-order central differences of the
plain cost (:mod:`wmr_gym.gradients.oracle`); diverged points are left out and counted.
"""

from __future__ import annotations

import argparse

import numpy as np

import wmr_gym
from wmr_gym.gradients.oracle import interior_points, relative_errors
from wmr_gym.tasks.trajectories import PAPER_TASKS

CONTROLLERS = ("lqr_fopid", "kanayama_lqr", "integral_backstepping", "bsc_fopid", "pid_lqr")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=50)
    args = parser.parse_args(argv)
    print("| controller | task | points (diverged) | median rel. error | worst rel. error |")
    print("|---|---|---:|---:|---:|")
    for controller in CONTROLLERS:
        for task in PAPER_TASKS:
            obj = wmr_gym.make_objective(task, controller=controller)
            x = interior_points(obj.bounds, args.points, seed=1)
            info = obj.grad_info(x)
            ok = ~info.diverged
            errs = relative_errors(obj, x[ok], info.grad[ok])
            print(f"| {controller} | {task} | {ok.sum()} ({(~ok).sum()}) | {np.median(errs):.1e} | {errs.max():.1e} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
