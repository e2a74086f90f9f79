"""Per-step time of the exported C controller (``wmrtrack export c``), in nanoseconds.

    python tools/bench_c_export.py [--rounds 200]

For lqr_fopid, pid_lqr and bsc_fopid with their default gains on the example robot and path (12 kg, 8 cm wheels,
5 N m), the C is exported, compiled with ``gcc -std=c99 -O2`` beside a small driver, and stepped along the
sampled reference (the measured pose 1 cm off it, the speeds the reference's), ``--rounds`` times over the
path, reset between rounds; the driver times the whole loop with ``clock_gettime`` and prints ns per step.
Double and single precision side by side in one run. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import yaml

from wmr_gym import PathTask, make_problem
from wmr_gym.runtime.c_export import export_c
from wmr_gym.runtime.gains_file import gains_document
from wmr_gym.tasks.paths import read_path_csv

ROOT = Path(__file__).resolve().parents[1]
ROBOT = {"wheel_radius": 0.08, "track_width": 0.4, "mass": 12.0, "inertia": 0.4, "friction": 0.05}

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "wmr_controller.h"
#include "wmr_reference.h"

int main(int argc, char **argv) {
    int rounds = atoi(argv[1]);
    void *c = malloc(wmr_controller_size());
    double pose[3], vel[2], wheels[2], tau[2], acc = 0.0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int r = 0; r < rounds; r++) {
        pose[0] = WMR_REFERENCE[0][0]; pose[1] = WMR_REFERENCE[0][1]; pose[2] = WMR_REFERENCE[0][2];
        wmr_controller_reset(c, pose);
        for (int k = 0; k < WMR_REFERENCE_ROWS; k++) {
            const double *ref = WMR_REFERENCE[k];
            pose[0] = ref[0] + 0.01; pose[1] = ref[1] - 0.01; pose[2] = ref[2] + 0.02;
            vel[0] = ref[3]; vel[1] = ref[4];
            wheels[0] = (ref[3] - 0.2 * ref[4]) / 0.08; wheels[1] = (ref[3] + 0.2 * ref[4]) / 0.08;
            wmr_controller_step(c, k * WMR_DT, pose, vel, wheels, ref, tau);
            acc += tau[0] + tau[1];
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double ns = (t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec);
    printf("%.1f %d %g\n", ns / ((double)rounds * WMR_REFERENCE_ROWS), rounds * WMR_REFERENCE_ROWS, acc);
    free(c);
    return 0;
}
"""


def per_step_ns(controller: str, precision: str, rounds: int, folder: Path) -> tuple[float, int]:
    task = PathTask(read_path_csv(ROOT / "examples" / "path.csv"), speed=0.4)
    plant = {"model": "physical", "model_params": {"wheel_inertia": 0.002}, "torque_limit": 5.0}
    problem = make_problem(task, controller=controller, robot=ROBOT, plant=plant)
    gains = folder / f"{controller}.yaml"
    gains.write_text(yaml.safe_dump(gains_document(problem, problem.controller.default, wheel_inertia=0.002)))
    out = folder / f"{controller}-{precision}"
    export_c(gains, out, precision=precision)
    (out / "main.c").write_text(DRIVER)
    exe = out / "bench"
    cmd = ["gcc", "-std=c99", "-O2", "-Wall", "-o", str(exe), str(out / "main.c"), str(out / "wmr_controller.c")]
    subprocess.run([*cmd, "-lm"], check=True)
    ns, steps, _ = subprocess.run([str(exe), str(rounds)], capture_output=True, text=True, check=True).stdout.split()
    return float(ns), int(steps)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=200)
    args = p.parse_args(argv)
    print("| controller | double (ns/step) | float (ns/step) | steps timed |\n|---|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for controller in ("lqr_fopid", "pid_lqr", "bsc_fopid"):
            d, steps = per_step_ns(controller, "double", args.rounds, Path(tmp))
            f, _ = per_step_ns(controller, "float", args.rounds, Path(tmp))
            print(f"| {controller} | {d:.0f} | {f:.0f} | {steps} |")


if __name__ == "__main__":
    main()
