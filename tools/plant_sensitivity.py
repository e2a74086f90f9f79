"""Which plant error hurts tracking most: d cost / d (mass, inertia, friction factor) at tuned gains.

    python tools/plant_sensitivity.py [--budget 200] [--out docs/results/gradients/plant_sensitivity.md]

For each of the paper's tasks, the gains are the paper's published ones and the gains the
``gradient`` tuner finds in ``--budget`` episodes (seed 0). The controller keeps its nominal
model while the simulated plant's factor moves (a model error); the derivative is exact
(:func:`wmr_gym.gradients.rollout.plant_sensitivity`). The elasticity, factor / cost x d cost /
d factor, is the relative cost change per relative parameter error: the table's answer.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import wmr_gym
from tuners import make_tuner
from wmr_gym.gradients.rollout import PLANT_FACTORS, plant_sensitivity
from wmr_gym.tasks.trajectories import PAPER_TASKS


def rows(budget: int) -> list[tuple[str, str, float, np.ndarray]]:
    out = []
    for task in PAPER_TASKS:
        obj = wmr_gym.make_objective(task)
        tuned = make_tuner("gradient", seed=0).minimize(obj, obj.bounds, budget).best_x
        for label, gains in (("paper's gains", np.asarray(wmr_gym.PAPER_GAINS)), (f"gradient, {budget} ep", tuned)):
            cost = float(obj(gains[None])[0])
            out.append((task, label, cost, plant_sensitivity(obj.problem, gains[None])[0]))
    return out


def markdown(table) -> str:
    head = " | ".join(f"d cost / d {f.split('_')[0]} (elasticity)" for f in PLANT_FACTORS)
    lines = [f"| task | gains | cost | {head} | hurts most |", "|---|---|---:|" + "---:|" * len(PLANT_FACTORS) + "---|"]
    for task, label, cost, slope in table:
        elastic = slope / cost
        cells = " | ".join(f"{s:+.3e} ({e:+.2f})" for s, e in zip(slope, elastic, strict=True))
        worst = PLANT_FACTORS[int(np.argmax(np.abs(elastic)))].split("_")[0]
        lines.append(f"| {task} | {label} | {cost:.4e} | {cells} | {worst} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=200)
    parser.add_argument("--out", default="docs/results/gradients/plant_sensitivity.md")
    args = parser.parse_args(argv)
    if args.budget < 1:
        parser.error("--budget must be >= 1")
    text = markdown(rows(args.budget))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
