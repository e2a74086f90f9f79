"""Episodes (and seconds) to come within 1 %, 5 % and 20 % of the best known cost, per task and tuner.

    python tools/gradient_targets.py runs/gradients/leaderboard.sqlite [--out FILE.md]

Reads a comparison's store (``python -m tuners.compare ...``) and prints, per task and
tuner at its largest budget, how many runs got within each gap of the best cost any run
of the store found on that task, their median episodes and seconds to get there
(:func:`tuners.analysis.study.time_to_targets`), and the median wall time per episode.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from tuners.analysis.study import TARGET_GAPS, time_to_targets
from tuners.harness.store import read_rows


def markdown(rows) -> str:
    reach = time_to_targets(rows)
    per_episode = defaultdict(list)
    best = defaultdict(list)
    for r in rows:
        per_episode[(r.task, r.tuner)].append(r.wall_time / max(r.evaluations, 1) * 1e3)
        best[(r.task, r.tuner)].append(r.best_cost)
    head = " | ".join(f"within {g:.0%}: runs, median episodes" for g in TARGET_GAPS)
    lines = [f"| task | tuner | budget | median final cost | {head} | ms per episode |",
             "|---|---|---:|---:|" + "---:|" * len(TARGET_GAPS) + "---:|"]  # fmt: skip
    for (task, tuner), entry in sorted(reach.items()):
        cells = []
        for gap in TARGET_GAPS:
            hits, episodes, _ = entry[gap]
            cells.append(f"{hits}/{entry['runs']}, {episodes:,.0f}" if hits else f"0/{entry['runs']}, -")
        ms = np.median(per_episode[(task, tuner)])
        final = np.median(best[(task, tuner)])
        lines.append(f"| {task} | {tuner} | {entry['budget']:,} | {final:.4e} | {' | '.join(cells)} | {ms:.2f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    if not Path(args.store).is_file():
        parser.error(f"{args.store}: no such store")
    text = markdown(read_rows(args.store))
    if args.out:
        Path(args.out).write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
