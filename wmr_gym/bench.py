"""Benchmark of the simulator: ``python -m wmr_gym.bench [--repeat R] [--dt DT]``.

Prints, on the S-shape with random gains inside the bounds, milliseconds per
episode of

* the solve_ivp reference implementation (:mod:`wmr_gym.reference`),
* one ``WMRTrack-v0`` step (one episode),
* the batched simulator at N = 1, 30 and 300 (LQR solves included),

with their speed-up over the reference, and the accuracy of the simulator
against the reference (same control period), plus the cost of the paper's gains
at several control periods (the controller is digital: its period is part of the
closed loop, and dt -> 0 approaches the paper's continuous-time controller).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from wmr_gym.config import SimConfig
from wmr_gym.controllers.hybrid import HybridController
from wmr_gym.envs.wmr_track import WMRTrackEnv
from wmr_gym.gains import PAPER_HYBRID_PARAMS
from wmr_gym.objective import make_objective
from wmr_gym.reference import simulate_reference
from wmr_gym.simulator import simulate
from wmr_gym.trajectories import make_task


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m wmr_gym.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="best of R timings (default 3)")
    parser.add_argument("--dt", type=float, default=SimConfig().dt, help="control period, s")
    parser.add_argument("--task", default="s_shape")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")
    sim = SimConfig(dt=args.dt)
    task = make_task(args.task)
    obj = make_objective(args.task, sim=sim)
    rng = np.random.default_rng(0)
    lo, hi = obj.bounds[:, 0], obj.bounds[:, 1]
    gains = lo + rng.random((300, 11)) * (hi - lo)

    rows = []
    ref_s = _best(lambda: simulate_reference(HybridController.from_gains(gains[:1]), task, sim=sim), 1)
    rows.append(("solve_ivp reference (N=1)", ref_s * 1e3))
    env = WMRTrackEnv(args.task, sim=sim)
    env.reset(seed=0)
    action = env.action_space.sample()
    rows.append(("WMRTrack-v0 env.step", _best(lambda: env.step(action), args.repeat) * 1e3))
    for n in (1, 30, 300):
        s = _best(lambda n=n: obj(gains[:n]), args.repeat)
        rows.append((f"batched simulator N={n}", s * 1e3 / n))

    print(f"task {args.task}, control period dt = {args.dt} s, {int(task.duration / args.dt)} samples per episode")
    print(f"{'implementation':<30} {'ms / episode':>14} {'speed-up vs ref':>16}")
    ref_ms = rows[0][1]
    for name, ms in rows:
        print(f"{name:<30} {ms:>14.3f} {ref_ms / ms:>15.1f}x")

    paper = HybridController(PAPER_HYBRID_PARAMS[None])
    fast = simulate(paper, task, sim=sim).cost[0]
    ref = simulate_reference(HybridController(PAPER_HYBRID_PARAMS[None]), task, sim=sim).cost[0]
    print(f"\naccuracy (paper gains): simulator cost {fast:.6e}, reference {ref:.6e}, rel. diff {fast / ref - 1:+.2e}")
    print("\ncost of the paper's gains against the control period (digital controller):")
    for dt in (0.001, 0.005, 0.01, 0.02):
        c = simulate(HybridController(PAPER_HYBRID_PARAMS[None]), task, sim=SimConfig(dt=dt)).cost[0]
        print(f"  dt = {dt * 1e3:4.0f} ms: cost {c:.4e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
