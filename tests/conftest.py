"""Shared fixtures: short tasks keep the property tests fast."""

from __future__ import annotations

import numpy as np
import pytest

from wmr_gym.tasks.trajectories import Segment, SegmentTask


@pytest.fixture
def short_task() -> SegmentTask:
    """A 3 s line then arc: enough for the loop to act, cheap to simulate."""
    return SegmentTask("short", (0.0, 0.0, 0.0), [Segment(0.15, 0.0, 1.5), Segment(0.15, 0.6, 1.5)])


@pytest.fixture
def global_rng_guard():
    """Fail if the test touched numpy's global RNG."""
    state = np.random.get_state()  # noqa: NPY002  (reading the legacy global RNG is the point)
    yield
    after = np.random.get_state()  # noqa: NPY002
    assert state[0] == after[0] and np.array_equal(state[1], after[1]) and state[2:] == after[2:], (
        "the global numpy RNG was used"
    )


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """A skipped backend-equivalence run is named in the summary, with its count, not left to the skip list."""
    skipped = [
        r for r in terminalreporter.stats.get("skipped", []) if "backend equivalence not checked" in str(r.longrepr)
    ]
    if skipped:
        terminalreporter.write_sep(
            "!",
            f"{len(skipped)} backend-equivalence tests did not run: the compiled backend "
            "is unavailable, so the kernel was not checked against the numpy loop",
            red=True,
        )
