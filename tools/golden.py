"""Write the golden-results file the tripwire test holds the code to (``tests/test_golden.py``).

    python tools/golden.py            # print what it would write
    python tools/golden.py --write    # write tests/data/golden.json

It records, with the machine it ran on (a CPU's flags select other floating-point kernels, so the
last bits are held only on a machine like it):

* the paper's published gains' cost on every built-in task at the default control period, and
* the committed study cells the test re-simulates: from each problem's file, a row of each of three
  tuners (other tuners in every file) whose best point re-simulates alone to its stored
  ``nominal_cost`` bit for bit on this machine (a row run on another machine may differ in its last
  bit: it is passed over).

Regenerate it after a change that is meant to move what an episode computes, together with a bump
of :data:`wmr_gym.PROBLEM_VERSION` (and a new study, whose cells are keyed by the new version).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from tuners.experiments.study_replay import replay
from tuners.harness.committed_cells import SUFFIX, read_cells_file
from tuners.harness.provenance import cpu_identity
from tuners.harness.rows import tuner_version_of
from wmr_gym import PAPER_GAINS, PROBLEM_VERSION, available_tasks, make_objective

ROOT = Path(__file__).resolve().parents[1]
CELLS = ROOT / "docs" / "results" / "study" / "cells"
GOLDEN = ROOT / "tests" / "data" / "golden.json"


def paper_gains_costs() -> dict[str, float]:
    """{task: the paper's gains' cost} at the default settings."""
    gains = np.asarray(PAPER_GAINS, dtype=float)[None, :]
    return {task: float(make_objective(task)(gains)[0]) for task in available_tasks()}


def golden_cells(per_file: int) -> list[str]:
    """Keys of ``per_file`` rows a problem (module docstring), of other tuners in every file, so that the sample
    spans the methods; within a tuner, its rows in key order from the k-th on, the first that replays exactly."""
    keys = []
    for k, path in enumerate(sorted(CELLS.glob(f"*{SUFFIX}"))):
        rows = sorted(read_cells_file(path).rows, key=lambda r: r.key)
        rows = [r for r in rows if r.tuner_version == tuner_version_of(r.tuner)]  # no stale row
        tuners = sorted({r.tuner for r in rows})
        for j in range(per_file):
            name = tuners[(k * per_file + j) % len(tuners)]
            mine = [r for r in rows if r.tuner == name]
            start = (7 * k + j) % len(mine)
            keys += [r.key for r in (mine[start:] + mine[:start]) if replay(r).equal][:1]
    return keys


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help=f"write {GOLDEN.relative_to(ROOT)}")
    p.add_argument("--per-file", type=int, default=3)
    a = p.parse_args(argv)
    golden = {
        "problem_version": PROBLEM_VERSION,
        "machine": cpu_identity(),
        "paper_gains": paper_gains_costs(),
        "cells": golden_cells(a.per_file),
    }
    text = json.dumps(golden, indent=1, sort_keys=True) + "\n"
    if a.write:
        GOLDEN.write_text(text)
        print(f"wrote {GOLDEN} ({len(golden['cells'])} cells)")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
