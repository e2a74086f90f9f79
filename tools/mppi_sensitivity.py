"""How much a last-bit difference moves a closed loop under MPPI, and whether the tuners' choice survives it.

    python tools/mppi_sensitivity.py [--perturbations 4]

MPPI's compiled step and its numpy law are the same bits (``tests/test_mppi.py``); the closed loops can still
part, since the velocity loop's fractional memory differs between the two backends in the last bits (1e-14 N m)
and the loop amplifies a difference. Two measurements, on the "which controller" problem (the example robot,
5 N m, the physical plant; ``tuners.experiments.which``):

1. Six random points of MPPI's box on the circle: the cost on the compiled and on the numpy backend.
2. The five tuned S-shape MPPI cells (``docs/results/which/rows.jsonl.gz``): each one's best gains, simulated with
   the start pose moved by one ulp in x (``--perturbations`` times, k ulp for k = 1..N) on the compiled backend:
   the spread of each seed's cost, and whether the seeds' order by cost (the median, which the table reports,
   and the best) stays the same under every perturbation.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tuners.experiments.which import problem_options
from tuners.harness.committed_cells import read_cells_file
from wmr_gym import make_problem

ROOT = Path(__file__).resolve().parents[1]


def backends_at_random_points(n: int = 6) -> list[str]:
    problem = make_problem("circle", **problem_options("mppi"))
    box = np.asarray(problem.bounds)
    points = np.random.default_rng(0).uniform(box[:, 0], box[:, 1], (n, box.shape[0]))
    costs = {b: make_problem("circle", **problem_options("mppi"), backend=b).evaluate(points).cost for b in
             ("compiled", "numpy")}  # fmt: skip
    lines = ["| point | compiled | numpy | relative difference |", "|---:|---:|---:|---:|"]
    for i in range(n):
        c, m = costs["compiled"][i], costs["numpy"][i]
        lines.append(f"| {i} | {c:.6g} | {m:.6g} | {abs(c - m) / max(abs(c), 1e-300):.2g} |")
    return lines


def tuned_seeds(perturbations: int) -> list[str]:
    rows = [r for r in read_cells_file(ROOT / "docs" / "results" / "which" / "rows.jsonl.gz").rows if "mppi" in r.key]
    rows = sorted((r for r in rows if r.task == "s_shape"), key=lambda r: r.seed)
    x = np.array([r.best_gains for r in rows], dtype=float)
    problem = make_problem("s_shape", **problem_options("mppi"))
    start = np.asarray(problem.task.start_pose, dtype=float)
    costs = [problem.evaluate(x).cost]
    for k in range(1, perturbations + 1):
        moved = start.copy()
        moved[0] = start[0] + k * np.spacing(start[0] if start[0] != 0 else 1.0)
        off = tuple(float(v) for v in moved - start)
        costs.append(make_problem("s_shape", **problem_options("mppi"), initial_offset=off).evaluate(x).cost)
    c = np.array(costs)  # (1 + perturbations, seeds)
    lines = ["| seed | cost | spread over the perturbations (max/min) |", "|---:|---:|---:|"]
    for j, r in enumerate(rows):
        lines.append(f"| {r.seed} | {c[0, j]:.6g} | {c[:, j].max() / c[:, j].min():.3g} |")
    orders = {tuple(np.argsort(row)) for row in c}
    median = {int(np.argsort(row)[len(rows) // 2]) for row in c}
    best = {int(np.argmin(row)) for row in c}
    lines.append("")
    lines.append(
        f"seeds' order by cost: {len(orders)} distinct over {len(c)} runs; the median seed is "
        f"{'the same' if len(median) == 1 else 'not the same'} ({sorted(rows[i].seed for i in median)}), the best "
        f"{'the same' if len(best) == 1 else 'not the same'} ({sorted(rows[i].seed for i in best)})"
    )
    return lines


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--perturbations", type=int, default=4)
    args = p.parse_args(argv)
    print("\n".join(backends_at_random_points()))
    print()
    print("\n".join(tuned_seeds(args.perturbations)))


if __name__ == "__main__":
    main()
