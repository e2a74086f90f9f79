"""The runner: each cell stored once, failures reported per cell, a wrong row refused."""

from __future__ import annotations

from dataclasses import dataclass, replace

import pytest

from tuners.harness.rows import LeaderboardRow, cell_key
from tuners.harness.runner import RunConfig, run_cells
from tuners.harness.store import ResultStore


@dataclass(frozen=True)
class Cell:
    seed: int
    budget: int = 10
    tuner: str = "toy"
    task: str = "t"

    @property
    def key(self) -> str:
        return cell_key(self.tuner, self.task, self.seed, self.budget)


def toy_row(cell: Cell, progress=None) -> LeaderboardRow:
    if cell.seed == 3:
        raise RuntimeError("seed 3 is cursed")
    return LeaderboardRow(cell.tuner, cell.task, cell.seed, cell.budget, 1.0, 10, 0.0, [0.0], [[10, 1.0]])


def test_each_cell_is_stored_once_and_a_failing_cell_is_reported_not_fatal(tmp_path):
    store = ResultStore(tmp_path / "s.sqlite")
    cells = [Cell(s) for s in range(6)]
    report = run_cells(cells, store, runner=toy_row, config=RunConfig(progress=False))
    assert report.ran == 5 and list(report.failed) == [Cell(3).key] and "cursed" in report.failed[Cell(3).key]
    assert sorted(r.seed for r in store.rows()) == [0, 1, 2, 4, 5]
    again = run_cells(cells, store, runner=toy_row, config=RunConfig(progress=False))
    assert again.skipped == 5 and again.ran == 0 and list(again.failed) == [Cell(3).key]


def wrong_key_row(cell: Cell, progress=None) -> LeaderboardRow:
    return replace(toy_row(cell), seed=cell.seed + 100)


def test_a_row_that_is_not_its_cells_is_refused_instead_of_waited_for(tmp_path):
    store = ResultStore(tmp_path / "s.sqlite")
    report = run_cells([Cell(0)], store, runner=wrong_key_row, config=RunConfig(progress=False))
    assert "not the cell's" in report.failed[Cell(0).key] and len(store) == 0


def test_bad_run_settings_are_refused():
    with pytest.raises(ValueError, match="jobs"):
        RunConfig(jobs=0)
    with pytest.raises(ValueError):
        RunConfig(poll_seconds=0)


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:population=3", "v=gwo:population=3", "tcp://h:99999", "tcp://:1"])
def test_a_malformed_scheduler_address_is_refused_with_a_message(address):
    from tuners.harness.runner import SchedulerUnreachable, check_dask_scheduler

    with pytest.raises(SchedulerUnreachable, match="is not an address of the form tcp://host:port"):
        check_dask_scheduler(address)


def test_a_finished_run_leaves_no_connection_behind_so_the_store_can_be_discarded_at_once(tmp_path):
    """Its lease heartbeat is joined before run_cells returns: a heartbeat that opened its connection after the
    run (a short one) met a store that --fresh had just deleted ("disk I/O error", the rollback journal)."""
    import threading

    from tuners.harness.store import open_store

    for attempt in range(20):
        store, _ = open_store(tmp_path / "s.sqlite", resume=False, fresh=True)
        report = run_cells([Cell(100 + attempt)], store, runner=toy_row, config=RunConfig(progress=False))
        assert report.ran == 1
        assert not [t for t in threading.enumerate() if t.name == "wmrtrack-lease-heartbeat"]
        store.close()
