"""The mirror test: each tuner on a problem and on its mirror image (tuners.experiments.study_mirror).

python tools/mirror_test.py [--budget 1000] [--seeds 10] [--methods igwo,gwo,...]
    [--problems sphere,s_shape,wide_s_shape] [--out docs/results/study/mirror.md]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tuners.experiments.study_mirror import METHODS, PROBLEMS, final_costs, markdown


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--problems", default=",".join(PROBLEMS))
    parser.add_argument("--out", default="docs/results/study/mirror.md")
    args = parser.parse_args(argv)
    methods, problems = args.methods.split(","), args.problems.split(",")
    bad = [p for p in problems if p not in PROBLEMS]
    if bad or args.budget < 100 or args.seeds < 2:
        parser.error(f"need problems of {PROBLEMS} (got {bad or problems}), --budget >= 100, --seeds >= 2")
    table, t0 = [], time.perf_counter()
    for problem in problems:
        for method in methods:
            orig, mirror = final_costs(method, problem, args.budget, args.seeds)
            table.append((problem, method, orig, mirror))
            took = time.perf_counter() - t0
            print(f"{problem} {method}: {np.median(orig):.4g} / {np.median(mirror):.4g} ({took:.0f} s)", flush=True)
    text = markdown(table, args.budget, args.seeds)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(f"# The mirror test\n\n{text}\nWall time: {time.perf_counter() - t0:.0f} s.\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
