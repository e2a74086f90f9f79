"""env.step against the kernel alone, in two checkouts side by side (the bar: env.step at 2x the kernel or less).

    python tools/bench_step_ratio.py OLD_TREE NEW_TREE [--rounds 5]

Each round times, in a fresh interpreter of each tree in turn, one ``env.step`` of ``WMRTrack-v0`` (N = 1,
the S-shape, the paper's box) beside the compiled loop alone on the same episode
(``wmr_gym.bench.single_episode_parts``: alternating blocks, so that the machine's noise hits both alike),
and prints each round's ratio and the medians. The ratio is taken within one process, so a busier
machine moves both times and less the ratio; it still moves it (the Python around the kernel suffers more
from a shared cache than the kernel does), so run it on an otherwise idle machine.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_revisions import parse_trees, run  # noqa: E402  (a script beside this one)

SNIPPET = r"""
import json
import numpy as np
from wmr_gym.bench import single_episode_parts
from wmr_gym.config import SimConfig
r = single_episode_parts("s_shape", SimConfig(), np.zeros((1, 11)), 15)
print(json.dumps({"step": r["env.step"], "kernel": r["kernel alone"]}))
"""


def main(argv=None) -> int:
    args = parse_trees(argv, __doc__.splitlines()[0])
    run(args.old, SNIPPET), run(args.new, SNIPPET)  # warm both numba caches
    ratios: dict[str, list[float]] = {"old": [], "new": []}
    print(f"{'round':>5} {'tree':>4} {'env.step us':>12} {'kernel us':>10} {'ratio':>6}")
    for i in range(args.rounds):
        for label, tree in (("old", args.old), ("new", args.new)):
            r = run(tree, SNIPPET)
            ratios[label].append(r["step"] / r["kernel"])
            print(f"{i + 1:>5} {label:>4} {r['step'] * 1e3:12.0f} {r['kernel'] * 1e3:10.0f} {ratios[label][-1]:6.2f}")
    for label, values in ratios.items():
        print(f"{label}: median ratio {statistics.median(values):.2f} (min {min(values):.2f}, max {max(values):.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
