"""The golden-results tripwire: the committed results still come out of this code, to the bit.

Every other equivalence test is relative (numpy against compiled, batch against single), so a change
that moves both backends together passes them and leaves 8,780 committed cells stale without a word.
This one holds the code to numbers recorded once (``tests/data/golden.json``, written by
``python tools/golden.py --write``): the paper's gains' cost on every task, and 21 committed study cells'
best points re-simulated to the nominal cost their rows stored. Last bits are held on a machine whose CPU
has the recording machine's floating-point flags; elsewhere to 1e-12 relative (a 1e-9 change fails both). Where
numpy runs its own AVX-512 sin and pow (:mod:`libm_numpy`), the two checks run in a child process with those off,
since the values were recorded where numpy's arithmetic was libm's.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from libm_numpy import own_simd_targets, run_with_libm

import wmr_gym
from tuners.experiments.study_replay import replay
from tuners.harness.committed_cells import read_cells
from tuners.harness.provenance import cpu_identity

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = json.loads((ROOT / "tests" / "data" / "golden.json").read_text())
SAME_CPU = cpu_identity().get("cpu_flags") == GOLDEN["machine"].get("cpu_flags")
RTOL = 0.0 if SAME_CPU else 1e-12
MOVED = (
    "a change moved what an episode computes. If it was meant to, bump wmr_gym.PROBLEM_VERSION, regenerate "
    "(python tools/golden.py --write) and re-run the results keyed by the old version; if not, revert it."
)


OWN_SIMD = bool(own_simd_targets())
in_libm_numpy = pytest.mark.skipif(
    OWN_SIMD, reason="numpy runs its own AVX-512 sin and pow here: checked in a child process with them off"
)


def _held(now: float, stored: float) -> bool:
    return now == stored if RTOL == 0.0 else bool(np.isclose(now, stored, rtol=RTOL, atol=0.0))


@in_libm_numpy
@pytest.mark.parametrize("task", sorted(GOLDEN["paper_gains"]))
def test_the_paper_gains_cost_what_they_cost(task):
    stored = GOLDEN["paper_gains"][task]
    now = float(wmr_gym.make_objective(task)(np.asarray(wmr_gym.PAPER_GAINS)[None])[0])
    assert _held(now, stored), f"the paper's gains on {task} cost {now!r}, recorded {stored!r}: {MOVED}"


@in_libm_numpy
def test_committed_cells_re_simulate_to_their_stored_costs():
    rows = {r.key: r for r in read_cells(ROOT / "docs" / "results" / "study" / "cells").rows}
    missing = [k for k in GOLDEN["cells"] if k not in rows]
    assert not missing, f"golden cells no longer committed (regenerate tests/data/golden.json): {missing[:3]}"
    moved = []
    for key in GOLDEN["cells"]:
        again = replay(rows[key])
        if not (_held(again.nominal_cost, rows[key].extra["nominal_cost"]) and again.diverged == rows[key].diverged):
            moved.append(f"{key.split('|{')[0]}: {again.nominal_cost!r} against {rows[key].extra['nominal_cost']!r}")
    assert not moved, f"{len(moved)} of {len(GOLDEN['cells'])} committed cells moved ({'; '.join(moved[:3])}): {MOVED}"


@pytest.mark.skipif(not OWN_SIMD, reason="numpy's sin and pow are libm's here: the checks ran in this process")
def test_the_golden_values_hold_where_numpy_computes_as_libm():
    run = run_with_libm(
        [
            "tests/test_golden.py::test_the_paper_gains_cost_what_they_cost",
            "tests/test_golden.py::test_committed_cells_re_simulate_to_their_stored_costs",
        ]
    )
    assert run.returncode == 0 and " passed" in run.stdout and "skipped" not in run.stdout, (
        run.stdout[-3000:] + run.stderr[-2000:]
    )


def test_the_golden_values_are_of_this_problem_version():
    assert GOLDEN["problem_version"] == wmr_gym.PROBLEM_VERSION, (
        f"tests/data/golden.json was recorded at problem version {GOLDEN['problem_version']}, the code is at "
        f"{wmr_gym.PROBLEM_VERSION}: regenerate it (python tools/golden.py --write)"
    )


@pytest.mark.slow
def test_the_runaway_rule_relabels_no_committed_best_point():
    """The study's problems run without the runaway rule (problem version 1); replayed under it, a sample of their
    tuned best points keeps its divergence flag (all 8,780: four already diverged runs diverge earlier)."""
    rows = read_cells(ROOT / "docs" / "results" / "study" / "cells").rows[::20]
    relabelled = [r.key for r in rows if replay(r, sim={"runaway": True}).relabelled]
    assert len(rows) > 400 and not relabelled, relabelled[:3]
