"""The page docs/results/auto.md: ``auto`` against the winner of every cell of the hardware preset (its own
runs) and of the study (its delegates' committed runs), and the check that its runs are its delegates'.

    python tools/auto_table.py AUTO_DIR > docs/results/auto.md

``AUTO_DIR`` holds ``deterministic/`` and ``noisy/``, the comparisons of ``auto`` on the hardware preset (their
``leaderboard.sqlite``, or the committed ``rows.jsonl.gz`` of ``docs/results/auto/``).
The other tuners' rows are the committed ones of ``docs/results/hardware/`` and ``docs/results/study/cells``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from tuners.algorithms.auto import choose
from tuners.analysis.portfolio import TOLERANCE, score_portfolio
from tuners.harness.committed_cells import read_cells_file
from tuners.harness.store import read_rows
from tuners.reporting.portfolio import cells_table, misses_summary

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
HEAD = f"""# auto against the winner of every cell

`auto` (`tuners/algorithms/auto.py`) hands each run to one tuner by the budget and whether the objective
offers exact gradients. Each cell's methods are normalised on the log scale (0: the best cost any run found
there, 1: random search's median) and summarised by their IQM; a cell is a miss when auto's IQM is more
than {TOLERANCE} above the winner's.

- **The hardware preset** (20, 50 and 110 episodes, the S-shape and the figure-8, 10 seeds, both twins):
  auto's own runs, against the committed rows of `docs/results/hardware/`.
- **The hardware preset's study problems** (the wide figure-8 and BSC-FOPID on the figure-8, the same
  budgets, both twins): auto's score in a cell is that of its delegate's committed runs there
  (`docs/results/hardware/problems`), as for the study.
- **The study** (7 problems, 300 to 30,000 episodes): auto's score in a cell is that of its delegate's
  committed runs there (`docs/results/study/cells`), which are auto's own bit for bit (checked below on the
  hardware cells, and on every branch by `tests/test_auto_tuner.py`). Its rules were read off these same
  tables, so the study's score is in-sample.

Commands, from a worktree of the commit that added `auto`:

```bash
python -m tuners.compare --tuners auto --tasks s_shape,figure8 --budget 20,50,110 --seeds 0-9 --out AUTO/deterministic
python -m tuners.compare --tuners auto --tasks s_shape,figure8 --budget 20,50,110 --seeds 0-9 --noisy --out AUTO/noisy
python tools/auto_table.py AUTO > docs/results/auto.md   # or: python tools/auto_table.py docs/results/auto
```
"""


def identical(own, stored, delegate) -> tuple[int, int]:
    """(equal, compared): auto's runs whose final cost equals its delegate's committed run of the same cell."""
    theirs = {(r.task, r.budget, r.seed): r.best_cost for r in stored if r.tuner == delegate(r.budget)}
    pairs = [(r.best_cost, theirs.get((r.task, r.budget, r.seed))) for r in own]
    return sum(a == b for a, b in pairs if b is not None), sum(b is not None for _, b in pairs)


def hardware(auto_dir: Path) -> tuple[list, list[str]]:
    """The hardware preset's cells on both twins, and the identity check's lines."""
    cells, lines = [], []
    for twin, gradient in (("deterministic", True), ("noisy", False)):

        def delegate(budget, gradient=gradient):
            return choose(budget, exact_gradient=gradient, bo_installed=True)[0]

        stored = read_cells_file(RESULTS / "hardware" / twin / "rows.jsonl.gz").rows
        committed, store = auto_dir / twin / "rows.jsonl.gz", auto_dir / twin / "leaderboard.sqlite"
        own = read_cells_file(committed).rows if committed.exists() else read_rows(store)
        cells += score_portfolio(stored + own, delegate, grid=f"hardware, {twin}")
        equal, compared = identical(own, stored, delegate)
        lines.append(f"- hardware, {twin} twin: {equal} of {compared} of auto's runs end at exactly the cost of its "
                     "delegate's committed run of the same cell and seed.")  # fmt: skip
    return cells, lines


def problems() -> list:
    """The hardware preset's study problems (the wide figure-8, BSC-FOPID on the figure-8) on both twins: auto's
    score in a cell is its delegate's committed runs there (``docs/results/hardware/problems``), as in the study."""
    cells = []
    for twin, gradient in (("deterministic", True), ("noisy", False)):
        path = RESULTS / "hardware" / "problems" / twin / "rows.jsonl.gz"
        if path.exists():
            rows = read_cells_file(path).rows
            delegate = lambda b, g=gradient: choose(b, exact_gradient=g, bo_installed=True)[0]  # noqa: E731
            cells += score_portfolio(rows, delegate, grid=f"hardware problems, {twin}")
    return cells


def study(gradient: bool) -> list:
    """The study's cells, auto's delegate chosen as on an objective with (or without) exact gradients."""
    cells = []
    for path in sorted((RESULTS / "study" / "cells").glob("*.jsonl.gz")):
        rows = read_cells_file(path).rows
        cells += score_portfolio(rows, lambda b: choose(b, exact_gradient=gradient)[0], grid="study")
    return cells


def main(argv: list[str]) -> int:
    cells, lines = hardware(Path(argv[1]))
    cells += problems()
    cells += study(gradient=True)
    blind = study(gradient=False)  # as auto would run the study on an objective with no gradient (a robot's)
    blind_head = ("The same cells, auto's delegate chosen as on an objective that offers no exact gradient (pso "
                  "below 1,000 episodes, de to 3,000, cma past it):")  # fmt: skip
    page = [HEAD, "## Misses", "", *misses_summary(cells), "", "## Same runs as the delegates", "", *lines, "",
            "## Every cell", "", *cells_table(cells), "", "## The study without gradients", "", blind_head, "",
            *misses_summary(blind), "", *cells_table(blind)]  # fmt: skip
    print("\n".join(page))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
