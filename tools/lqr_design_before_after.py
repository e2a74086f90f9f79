"""The LQR laws designed on eq. 22 against designed on the robot's own two-motor model, tuned and judged.

    python tools/lqr_design_before_after.py [--budget 300]

For the example robot (``examples/robot.yaml``: 12 kg, 5 N m) and a small one (``examples/robot_small.yaml``:
1 kg, 1 N m), ``lqr_fopid`` is tuned by the file's tuner (CMA-ES, 16 robots an evaluation) with ``lqr_model:
eq22`` and with ``lqr_model: auto`` (the no-slip design on the physical plant), and the tuned gains are judged
(the verdict's nominal, MuJoCo and 20 perturbed robots). Prints a markdown table: the time a motor sits at its
limit, the RMS error and the peak wheel speed on the nominal robot, the same on MuJoCo, and the verdict.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from tuners.experiments.tune import tune
from wmr_gym import ControllerConfig, load_job
from wmr_gym.runtime.verdict import saturation, wheel_speed

ROOT = Path(__file__).resolve().parents[1]


def _row(job, label: str) -> str:
    outcome = tune(job, progress=False, remedy=False)
    run = outcome.best_run
    limit = job.max_torque
    mujoco = next((c for c in outcome.verdict.checks if c.name == "mujoco"), None)
    agree = "-" if mujoco is None else f"{100 * mujoco.worst_rms:.3g} cm"
    checks = ", ".join(f"{c.name} {c.passed}/{c.runs}" for c in outcome.verdict.checks)
    return (
        f"| {label} | {saturation(run, limit)[0]:.0%} | {100 * run.rms_position_error[0]:.3g} cm | "
        f"{wheel_speed(run)[0]:.3g} rad/s | {agree} | {'READY' if outcome.verdict.ok else 'NOT READY'} ({checks}) |"
    )


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--budget", type=int, default=300)
    args = p.parse_args(argv)
    print("| robot, design | at the limit | RMS error | peak wheel speed | MuJoCo RMS | verdict |")
    print("|---|---:|---:|---:|---:|---|")
    for name in ("robot.yaml", "robot_small.yaml"):
        job = replace(load_job(ROOT / "examples" / name), budget=args.budget)
        wheel_inertia, dt = job.problem.controller_config.wheel_inertia, job.problem.sim.dt
        for model, period in (("eq22", 0.0), ("no_slip", 0.0), ("no_slip", dt)):
            config = ControllerConfig(lqr_model=model, wheel_inertia=wheel_inertia, design_period=period)
            moved = replace(job, problem=replace(job.problem, controller_config=config))
            label = f"{name}, {model}" + (", sampled" if period else ", continuous" if model == "no_slip" else "")
            print(_row(moved, label), flush=True)


if __name__ == "__main__":
    main()
