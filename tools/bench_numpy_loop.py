"""One S-shape episode of the default controller on the numpy loop (``backend="numpy"``), of two checkouts.

    python tools/bench_numpy_loop.py OLD NEW [--runs 1 16] [--rounds 5]

Each checkout runs in its own child (its folder first on ``sys.path``), one warm-up episode, then the best of
``--rounds``; the children alternate, so the machine's load falls on both.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

CHILD = """
import sys, time, numpy as np
sys.path.insert(0, sys.argv[1])
import wmr_gym
obj = wmr_gym.make_objective("s_shape", backend="numpy")
x = np.tile(np.asarray(obj.problem.controller.default), (int(sys.argv[2]), 1))
obj(x)
ts = []
for _ in range(int(sys.argv[3])):
    t = time.perf_counter(); obj(x); ts.append(time.perf_counter() - t)
print(min(ts))
"""


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("old")
    p.add_argument("new")
    p.add_argument("--runs", type=int, nargs="+", default=[1, 16])
    p.add_argument("--rounds", type=int, default=5)
    args = p.parse_args(argv)
    for n in args.runs:
        for label, path in (("old", args.old), ("new", args.new)):
            out = subprocess.run([sys.executable, "-c", CHILD, path, str(n), str(args.rounds)], capture_output=True,
                                 text=True, check=True)  # fmt: skip
            print(f"{label}: {n:3d} runs, best episode {float(out.stdout.split()[-1]):.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
