"""Per-step time of the runtime tracker (``wmr_gym.load_tracker``), for each controller a robot can run.

    python tools/bench_tracker.py [--rounds 3] [--controllers lqr_fopid,bsc_fopid,...]

Each controller's default gains, on the example robot (12 kg, 8 cm wheels, 5 N m motors) and the example's
path, are written to a gains file, loaded, and driven against the physical plant for the whole path, one
``Tracker.step`` call a period. Every call is timed with ``time.perf_counter_ns``; the rounds alternate the
controllers (these machines are noisy), and the table gives the p50 and p99 over all calls of all rounds, in
microseconds. The plant's own step is outside the timed call. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from wmr_gym import PathTask, load_tracker, make_problem
from wmr_gym.runtime.gains_file import gains_document
from wmr_gym.simulator import plant_step
from wmr_gym.tasks.paths import read_path_csv

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("lqr_fopid", "bsc_fopid", "pid_lqr", "kanayama_lqr", "integral_backstepping", "stanley", "rpp", "mppi")
ROBOT = {"wheel_radius": 0.08, "track_width": 0.4, "mass": 12.0, "inertia": 0.4, "friction": 0.05}


def tracker_of(controller: str, folder: Path):
    task = PathTask(read_path_csv(ROOT / "examples" / "path.csv"), speed=0.4)
    plant = {"model": "physical", "model_params": {"wheel_inertia": 0.002}, "torque_limit": 5.0}
    problem = make_problem(task, controller=controller, robot=ROBOT, plant=plant)
    doc = gains_document(problem, problem.controller.default, wheel_inertia=0.002)
    f = folder / f"{controller}.yaml"
    f.write_text(yaml.safe_dump(doc, sort_keys=False))
    return load_tracker(f), problem


def step_times(trk, problem) -> np.ndarray:
    """Nanoseconds of every ``step`` call of one run over the path."""
    pose, x = trk.reference(0.0)[:3][None].copy(), np.zeros((1, 4))
    advance = plant_step(problem.robot, problem.plant, trk.dt).start(pose, x)
    trk.reset(pose=pose[0])
    n = int(trk.duration / trk.dt)
    out = np.empty(n)
    for k in range(n):
        t0 = time.perf_counter_ns()
        tau = trk.step(k * trk.dt, pose=pose[0], velocity=x[0, :2], wheel_speeds=x[0, 2:])
        out[k] = time.perf_counter_ns() - t0
        pose, x = advance(pose, x, np.concatenate([[0.0, 0.0], tau])[None])
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--controllers", default=",".join(CONTROLLERS))
    args = p.parse_args(argv)
    names = args.controllers.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        pairs = {c: tracker_of(c, Path(tmp)) for c in names}
        times: dict[str, list[np.ndarray]] = {c: [] for c in names}
        for _ in range(args.rounds):
            for c in names:
                times[c].append(step_times(*pairs[c]))
    print("| controller | steps timed | p50 (us) | p99 (us) |\n|---|---:|---:|---:|")
    for c in names:
        t = np.concatenate(times[c]) / 1e3
        print(f"| {c} | {t.size} | {np.percentile(t, 50):.0f} | {np.percentile(t, 99):.0f} |")


if __name__ == "__main__":
    main()
