"""Cost of an episode on each plant model, side by side in one run (these machines are noisy).

    python tools/bench_plants.py [--rounds 5] [--mujoco-runs 1,8] [--threads 1,2]

The compiled plants (the paper's eq. 22 and the physical no-slip robot) are timed in alternating
rounds, the batched objective at N = 1, 20 and 300 on the S-shape, in ms per episode (medians over
the rounds), at random gains of the box with the inputs saturated (10 N, 0.5 N m) and the divergence
checks off, so that every run lasts the whole task on both plants (a diverged run would end early).

The MuJoCo plant (numpy loop, one ``mujoco.rollout`` call a control period) is timed at
the given batch sizes and rollout threads, in s per episode, with the paper's gains and the motors
limited to 0.5 N m (the divergence checks off, so that every run lasts the whole task). Prints a markdown table.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from wmr_gym import PAPER_GAINS, make_objective, make_problem


def per_episode(fn, n: int, reps: int) -> float:
    fn()
    t = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t) / reps / n


def compiled_rows(rounds: int) -> list[str]:
    rng = np.random.default_rng(0)
    sim = {"max_control": 1e12, "max_position_error": 1e9}
    limits = {"torque_limit": 0.5, "force_limit": 10.0}
    objectives = {
        name: make_objective("s_shape", plant={"model": name, **limits}, sim=sim) for name in ("paper", "physical")
    }
    lo, hi = objectives["paper"].bounds.T
    x = lo + rng.random((300, lo.size)) * (hi - lo)
    for name, obj in objectives.items():
        diverged = int(obj.evaluate(x).diverged.sum())
        if diverged:
            raise RuntimeError(f"{diverged} of 300 runs diverged on {name}: the timing would not be of whole episodes")
    times: dict[tuple[str, int], list[float]] = {}
    for _ in range(rounds):
        for n, reps in ((1, 200), (20, 20), (300, 3)):
            for name, obj in objectives.items():
                times.setdefault((name, n), []).append(per_episode(lambda o=obj, k=n: o(x[:k]), n, reps) * 1e3)
    lines = ["| N | paper (eq. 22), ms | physical, ms | physical / paper |", "|---:|---:|---:|---:|"]
    for n in (1, 20, 300):
        a, b = statistics.median(times[("paper", n)]), statistics.median(times[("physical", n)])
        lines.append(f"| {n} | {a:.3f} | {b:.3f} | {b / a:.2f} |")
    return lines


def mujoco_rows(runs: list[int], threads: list[int]) -> list[str]:
    lines = ["| runs in the batch | rollout threads | s per episode |", "|---:|---:|---:|"]
    sim = {"max_control": 1e12, "max_position_error": 1e9}
    for n in runs:
        for k in threads:
            p = make_problem(
                "s_shape", plant={"model": "mujoco", "torque_limit": 0.5, "model_params": {"nthread": k}}, sim=sim
            )
            gains = np.tile(np.array(PAPER_GAINS), (n, 1))
            t = time.perf_counter()
            p.run(p.build(gains))
            lines.append(f"| {n} | {k} | {(time.perf_counter() - t) / n:.3f} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--mujoco-runs", default="1,8")
    ap.add_argument("--threads", default="1,2")
    args = ap.parse_args()
    print("\n".join(compiled_rows(args.rounds)))
    print()
    runs = [int(v) for v in args.mujoco_runs.split(",")]
    threads = [int(v) for v in args.threads.split(",")]
    print("\n".join(mujoco_rows(runs, threads)))


if __name__ == "__main__":
    main()
