"""Time two checkouts of the project side by side, alternating, in one run (these machines are noisy).

    python tools/bench_revisions.py OLD_TREE NEW_TREE [--rounds 5]

Each round runs the same timing snippet in a fresh interpreter of each tree (its own
``wmr_gym``, its numba cache warmed first): ``env.step`` at N = 1, the batched
objective at N = 1, 20 and 300, the robust objective (8 scenarios a point) at N = 1 and 10,
and one value and gradient (all partials) at N = 1 and 20 (and at N = 1 on the robust objective),
in ms per episode; the medians over the rounds are printed side by side. Make a tree of an older
revision with ``git worktree add``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

SNIPPET = r"""
import json, time
import numpy as np, gymnasium as gym, wmr_gym
from wmr_gym.objective import make_robust_objective

def per_episode(fn, n, reps):
    fn()
    t = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t) / reps / n * 1e3

env = gym.make("WMRTrack-v0").unwrapped
env.reset(seed=0)
a = np.zeros(11, dtype=np.float32)
obj = wmr_gym.make_objective("s_shape")
rng = np.random.default_rng(0)
X = obj.bounds[:, 0] + rng.random((300, 11)) * (obj.bounds[:, 1] - obj.bounds[:, 0])
out = {"env.step N=1": per_episode(lambda: env.step(a), 1, 400)}
for n, reps in ((1, 400), (20, 40), (300, 4)):
    out[f"objective N={n}"] = per_episode(lambda: obj(X[:n]), n, reps)
robust = make_robust_objective("s_shape", k=8)  # the study's robust problem: 8 noisy scenarios a point
for n, reps in ((1, 40), (10, 8)):
    out[f"robust N={n}"] = per_episode(lambda: robust(X[:n]), 8 * n, reps)
if hasattr(obj, "value_and_grad"):  # a value and all 11 partials, per run
    for n, reps in ((1, 40), (20, 4)):
        out[f"value+grad N={n}"] = per_episode(lambda: obj.value_and_grad(X[:n]), n, reps)
if hasattr(robust, "value_and_grad"):  # the same over the 8 scenarios (e(0) != 0: Caputo's correction)
    out["robust value+grad N=1"] = per_episode(lambda: robust.value_and_grad(X[:1]), 8, 8)
print(json.dumps(out))
"""


def run(tree: Path, snippet: str = SNIPPET) -> dict[str, float]:
    """The JSON that ``snippet`` prints last, run in a fresh interpreter of ``tree`` on one numba thread."""
    done = subprocess.run([sys.executable, "-c", snippet], cwd=tree, capture_output=True, text=True, check=True,
                          env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin", "NUMBA_NUM_THREADS": "1"})  # fmt: skip
    return json.loads(done.stdout.strip().splitlines()[-1])


def parse_trees(argv, description: str) -> argparse.Namespace:
    """The flags of a two-tree bench: OLD_TREE NEW_TREE [--rounds N]."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("old", type=Path)
    p.add_argument("new", type=Path)
    p.add_argument("--rounds", type=int, default=5)
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_trees(argv, __doc__.splitlines()[0])
    run(args.old), run(args.new)  # warm both numba caches
    samples: dict[str, dict[str, list[float]]] = {"old": {}, "new": {}}
    for _ in range(args.rounds):
        for label, tree in (("old", args.old), ("new", args.new)):
            for key, v in run(tree).items():
                samples[label].setdefault(key, []).append(v)
    print(f"ms per episode, median of {args.rounds} alternating rounds (1 numba thread)")
    print(f"{'':<22} {'old':>9} {'new':>9} {'new/old':>8}")
    for key in samples["old"]:
        o, n = statistics.median(samples["old"][key]), statistics.median(samples["new"][key])
        print(f"{key:<22} {o:9.4f} {n:9.4f} {n / o:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
