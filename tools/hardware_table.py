"""The hardware-budget page's headline: median cost per tuner and budget, per task and twin, from the two
comparisons' ``summary.csv`` (``python tools/hardware_table.py DETERMINISTIC_DIR [NOISY_DIR] > table.md``).

Each entry is the median over seeds of the final gains' cost on the deterministic twin, with its ratio to
the best median of its column; the leader of each column is in bold.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path


def read(folder: Path) -> dict[tuple[str, int, str], float]:
    with open(folder / "summary.csv", newline="") as f:
        return {(r["task"], int(r["budget"]), r["tuner"]): float(r["median"]) for r in csv.DictReader(f)}


def table(rows: dict, task: str, title: str) -> list[str]:
    budgets = sorted({b for t, b, _ in rows if t == task})
    tuners = sorted({n for t, _, n in rows if t == task}, key=lambda n: rows.get((task, budgets[-1], n), 1e9))
    best = {b: min(rows[(task, b, n)] for n in tuners if (task, b, n) in rows) for b in budgets}
    out = [f"**{title}**", "", "| tuner | " + " | ".join(f"{b} episodes" for b in budgets) + " |",
           "|---|" + "---:|" * len(budgets)]  # fmt: skip
    for n in tuners:
        cells = []
        for b in budgets:
            v = rows.get((task, b, n))
            text = "-" if v is None else f"{v:.3e} ({v / best[b]:.2f}x)"
            cells.append(f"**{text}**" if v is not None and v == best[b] else text)
        out.append(f"| {n} | " + " | ".join(cells) + " |")
    return out + [""]


def main(argv: list[str]) -> int:
    lines = []
    for folder, twin in zip(map(Path, argv[1:3]), ("deterministic twin", "noisy twin"), strict=False):
        rows = read(folder)
        for task in sorted({t for t, _, _ in rows}, reverse=True):
            lines += table(rows, task, f"{task}, {twin}")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
