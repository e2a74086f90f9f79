"""``import wmr_gym``'s wall time, of two checkouts side by side (alternating, so the machine's load hits both).

    python tools/bench_import.py OLD_CHECKOUT NEW_CHECKOUT [--rounds 15]

Each round starts a fresh interpreter per checkout (``python -c "import wmr_gym"`` with the checkout first on
``sys.path``) and times it from outside, after one untimed warm-up each (the files in the OS cache, the
bytecode written). It prints the median and the spread of each, and the modules of the heavy libraries each
import loaded.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

HEAVY = ("control", "matplotlib", "torch", "mujoco", "casadi", "pydantic", "scipy.interpolate", "numba", "gymnasium")
CODE = f"import sys, json, wmr_gym; print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"


def _once(path: str) -> tuple[float, list[str]]:
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {path!r}); {CODE}"],
                         capture_output=True, text=True, check=True, cwd=path)  # fmt: skip
    return time.perf_counter() - t0, json.loads(out.stdout)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("old")
    p.add_argument("new")
    p.add_argument("--rounds", type=int, default=15)
    args = p.parse_args(argv)
    times = {args.old: [], args.new: []}
    loaded = {}
    for path in times:
        _once(path)
    for _ in range(args.rounds):
        for path in times:
            t, loaded[path] = _once(path)
            times[path].append(t)
    for label, path in (("old", args.old), ("new", args.new)):
        ts = sorted(times[path])
        print(f"{label}: median {statistics.median(ts):.2f} s (min {ts[0]:.2f}, max {ts[-1]:.2f}) over {len(ts)} "
              f"runs; heavy modules loaded: {', '.join(loaded[path]) or 'none'}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
