"""Write the which report again from its committed data, running nothing (a new report layout, the same rows).

    python tools/which_report_from_committed.py docs/results/which

It reads the folder's ``scores.jsonl`` (every scored row), ``rows.jsonl.gz`` (the tuning cells: each seed's
tuned cost, for the seed spread) and its ``report.md`` (which rows the table holds, in its order, and MPPI's
thread timings), and writes ``report.md`` and ``which.csv`` through :mod:`tuners.reporting.which`.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

from tuners.harness.committed_cells import read_cells_file
from tuners.reporting.which import to_csv, to_markdown
from wmr_gym.atomic import atomic_write


def _table(text: str, header: str) -> list[list[str]]:
    lines = text.split(header, 1)[1].splitlines()[2:] if header in text else []
    out = []
    for line in lines:
        if not line.startswith("|"):
            break
        out.append([c.strip() for c in line.strip("|").split("|")])
    return out


def main(folder: str) -> int:
    folder = Path(folder)
    old = (folder / "report.md").read_text(encoding="utf-8")
    scores = [json.loads(line)["row"] for line in (folder / "scores.jsonl").read_text().splitlines()]
    costs = defaultdict(list)
    for r in read_cells_file(folder / "rows.jsonl.gz").rows:
        costs[(r.options["problem"]["controller"], r.task)].append(r.best_cost)
    rows = []
    for controller, gains, task, cost, *_ in _table(old, "| controller | gains | task | cost |"):
        match = [
            s for s in scores if s["controller"] == controller and s["task"] == task and f"{s['cost']:.3g}" == cost
        ]
        c = costs.get((controller, task), [])
        spread = f"{max(c) / min(c):.3g}x" if gains.startswith("tuned") and c and min(c) > 0 else ""
        rows.append({**match[0], "gains": gains, "seed_spread": spread})
    keys = ("task", "threads", "p50", "p95", "p99", "max", "steps")
    threads = [dict(zip(keys, (t[0], int(t[1]), *map(float, t[2:6]), int(t[6])), strict=True))
               for t in _table(old, "| task | threads | p50 | p95 | p99 | max | steps |")]  # fmt: skip
    text = to_markdown(rows, budget=300, seeds=[0, 1, 2, 3, 4], threads=threads)
    atomic_write(folder / "report.md", text)
    atomic_write(folder / "which.csv", to_csv(rows))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1]))
