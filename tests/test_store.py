"""The SQLite results store: one row per cell key, claims with leases, legacy import, exports."""

from __future__ import annotations

import json
import platform
import subprocess
import sys
import time

import pytest

from tuners.harness.export import export
from tuners.harness.rows import LeaderboardRow, LeaderboardStore
from tuners.harness.store import ResultStore, StoreConfig, StoreNotEmpty, open_store, read_rows


def row(tuner="igwo", seed=0, cost=1.0) -> LeaderboardRow:
    return LeaderboardRow(
        tuner, "circle", seed, 10, cost, 10, 0.1, [0.5] * 11, [[10, cost]], metrics={"mse": [cost, 0.0, 0.0]}
    )


def test_a_second_row_for_a_cell_is_refused_by_the_database(tmp_path):
    store = ResultStore(tmp_path / "s.sqlite")
    assert store.put(row(cost=1.0)) is True
    assert store.put(row(cost=2.0)) is False  # same key
    assert store.put(row(seed=1)) is True
    assert [r.best_cost for r in store.rows()] == [1.0, 1.0] and len(store) == 2
    assert read_rows(tmp_path / "s.sqlite")[0].key == row().key


#: A lease no test outlives, and one that has run out by the time the next statement runs: the tests below depend on
#: no timing but "a sleep lasts at least as long as asked" (a loaded machine only makes the margins wider).
LONG, BRIEF = StoreConfig(lease_seconds=3600.0), StoreConfig(lease_seconds=0.001)


def test_claims_exclude_other_owners_until_their_lease_expires(tmp_path):
    a = ResultStore(tmp_path / "s.sqlite", LONG)
    b = ResultStore(tmp_path / "s.sqlite", LONG)
    keys = [row(seed=s).key for s in range(4)]
    assert a.claim(keys, limit=3) == keys[:3]
    assert b.claim(keys) == keys[3:]  # a's live claims are skipped
    assert b.claimed_elsewhere(keys) == set(keys[:3])
    a.put(row(seed=0))
    ResultStore(tmp_path / "s.sqlite", BRIEF, owner=a.owner).renew(keys)  # a's leases now end in a millisecond
    time.sleep(0.01)
    assert b.claim(keys) == keys[1:]  # a's remaining leases expired; a stored cell is never claimed again
    b.release(keys[1:3])
    assert a.claim(keys) == keys[1:3]


def test_a_renewed_lease_holds(tmp_path):
    a_brief = ResultStore(tmp_path / "s.sqlite", BRIEF)
    a = ResultStore(tmp_path / "s.sqlite", LONG, owner=a_brief.owner)
    b = ResultStore(tmp_path / "s.sqlite", LONG)
    renewed, lapsed = row(seed=0).key, row(seed=1).key
    assert a_brief.claim([renewed, lapsed]) == [renewed, lapsed]  # leases of a millisecond
    a.renew([renewed])  # renewed for an hour; the other lapses
    time.sleep(0.01)
    assert b.claim([renewed, lapsed]) == [lapsed]


def test_the_claim_of_an_exited_process_of_this_host_is_taken_over_at_once(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    gone = ResultStore(tmp_path / "s.sqlite", StoreConfig(lease_seconds=3600), owner=f"{platform.node()}:{pid}:x")
    alive = ResultStore(tmp_path / "s.sqlite", StoreConfig(lease_seconds=3600))
    other_host = ResultStore(tmp_path / "s.sqlite", StoreConfig(lease_seconds=3600), owner=f"elsewhere:{pid}:y")
    gone.claim([row(seed=0).key])
    other_host.claim([row(seed=1).key])
    assert alive.claim([row(seed=0).key, row(seed=1).key]) == [row(seed=0).key]  # the other host's is waited out


def test_open_store_refuses_to_mix_and_fresh_starts_over(tmp_path):
    path = tmp_path / "leaderboard.sqlite"
    store, done = open_store(path, resume=False, fresh=False)
    store.put(row())
    store.close()
    with pytest.raises(StoreNotEmpty, match="--resume"):
        open_store(path, resume=False, fresh=False)
    store, done = open_store(path, resume=True, fresh=False)
    assert done == {row().key}
    store.close()
    store, done = open_store(path, resume=False, fresh=True)
    assert done == set() and len(store) == 0


def test_an_old_json_lines_store_is_imported_once_with_its_torn_tail_counted(tmp_path):
    legacy = LeaderboardStore(tmp_path / "leaderboard.jsonl")
    legacy.append(row(seed=0))
    legacy.append(row(seed=1))
    with open(legacy.path, "a") as fh:
        fh.write(row(seed=2).to_json()[:40])
    store = ResultStore(tmp_path / "leaderboard.sqlite")
    assert store.imported == (2, 1) and len(store) == 2
    assert ResultStore(tmp_path / "leaderboard.sqlite").imported == (0, 0)  # only when the file is made


def test_a_row_of_a_store_that_predates_the_problem_version_is_version_1(tmp_path):
    d = json.loads(row().to_json())
    del d["problem_version"]
    old = LeaderboardRow.from_dict(d)
    assert old.problem_version == 1 and old.key.endswith("|v1")


def test_exports_round_trip(tmp_path):
    store = ResultStore(tmp_path / "s.sqlite")
    store.extend([row(seed=0), row(seed=1, cost=float("inf"))])
    paths = export(store.rows(), ["jsonl", "csv"], tmp_path)
    assert [p.name for p in paths] == ["leaderboard.jsonl", "leaderboard.csv", "best_so_far.csv"]
    back = LeaderboardStore(tmp_path / "leaderboard.jsonl").rows()
    assert [r.key for r in back] == [r.key for r in store.rows()] and back[1].best_cost == float("inf")
    header, *lines = (tmp_path / "leaderboard.csv").read_text().splitlines()
    assert header.startswith("tuner,task,seed,budget,best_cost") and len(lines) == 2
    (nested,) = export(store.rows(), ["jsonl"], tmp_path / "not" / "there")  # a folder made on the way
    assert LeaderboardStore(nested).rows()[0].key == store.rows()[0].key


def test_bad_store_settings_are_refused():
    for bad in ({"lease_seconds": 0}, {"journal_mode": "memory"}, {"busy_timeout": -1}):
        with pytest.raises(ValueError):
            StoreConfig(**bad)


def test_a_schema_1_row_is_read_as_written_and_keeps_its_key(tmp_path):
    """Rows of stores and committed files written before the row lost its robot shape."""
    import json

    new = row("igwo", 3, 0.25)
    old = {k: v for k, v in json.loads(new.to_json()).items() if k not in ("metrics", "best_x")}
    old.update(schema=1, mse=[0.25, 0.0, 0.0], best_gains=[0.5] * 11, diverged=True)
    back = LeaderboardRow.from_dict(old)
    assert back.key == new.key and back.best_x == [0.5] * 11 and back.mse == [0.25, 0.0, 0.0] and back.diverged
    path = tmp_path / "leaderboard.jsonl"
    path.write_text(json.dumps(old) + "\n")
    store = ResultStore(tmp_path / "leaderboard.sqlite")  # imports the JSON-lines store beside it
    assert [r.key for r in store.rows()] == [new.key] and store.rows()[0].diverged
    store.close()


def test_a_row_of_another_domain_has_no_robot_fields():
    from types import SimpleNamespace

    from tuners.harness.rows import make_row

    found = SimpleNamespace(
        best_x=[1.0, 2.0], best_cost=0.5, evaluations=7, wall_time=0.1, budget=10, history=[[7, 0.5]]
    )
    r = make_row(found, tuner="igwo", task="f1_d2", seed=0, options={})
    assert "mse" not in r.to_json() and "best_gains" not in r.to_json() and r.metrics == {}
    assert LeaderboardRow.from_dict(__import__("json").loads(r.to_json())) == r


def test_a_truncated_copy_of_a_store_whose_rows_are_still_in_its_wal_is_refused_not_read_as_empty(tmp_path):
    """The CI failure of 2026-12-18: a store's main file copied while its rows were still in the -wal (not yet
    checkpointed), then cut in half, opened as an empty store, and a resume ran every cell again. The header's
    page count gives the truncation away."""
    import shutil

    from tuners.harness.store import StoreUnreadable

    path = tmp_path / "s.sqlite"
    store = ResultStore(path, StoreConfig(journal_mode="wal"))  # the rows stay in s.sqlite-wal while it is open
    for seed in range(300):
        store.put(row(seed=seed))
    copy = tmp_path / "copy.sqlite"
    shutil.copy(path, copy)
    store.close()
    data = copy.read_bytes()
    copy.write_bytes(data[: len(data) // 2])
    with pytest.raises(StoreUnreadable, match="truncated: its header counts"):
        ResultStore(copy)
    assert copy.read_bytes() == data[: len(data) // 2]  # left as it was
    assert len(ResultStore(path)) == 300  # the store itself is whole


def test_extend_stores_the_new_rows_once_in_their_order_and_skips_the_stored(tmp_path):
    store = ResultStore(tmp_path / "s.sqlite")
    assert store.put(row(seed=1))
    added = store.extend([row(seed=3), row(seed=1, cost=9.0), row(seed=2), row(seed=3, cost=7.0)])
    assert added == 2  # seed 1 was stored; the second seed 3 repeats the first
    assert [(r.seed, r.best_cost) for r in store.rows()] == [(1, 1.0), (3, 1.0), (2, 1.0)]
    assert store.extend([]) == 0 and store.extend([row(seed=2)]) == 0 and len(store) == 3


def test_wal_is_safe_knows_the_releases_that_fixed_the_wal_reset_bug():
    from tuners.harness.store import wal_is_safe

    unsafe = ["3.7.0", "3.40.1", "3.44.5", "3.45.0", "3.46.1", "3.50.6", "3.51.0", "3.51.2"]
    safe = ["3.44.6", "3.44.7", "3.50.7", "3.51.3", "3.52.0", "3.55.0", "4.0.0"]
    assert not any(wal_is_safe(v) for v in unsafe) and all(wal_is_safe(v) for v in safe)


def journal_of(path) -> str:
    """The journal mode of the file at ``path``, read on a connection closed at once."""
    import sqlite3

    db = sqlite3.connect(path)
    try:
        return db.execute("pragma journal_mode").fetchone()[0]
    finally:
        db.close()


def test_a_new_store_is_in_the_journal_auto_resolves_to_and_a_forced_one_is_kept(tmp_path):
    from tuners.harness.store import wal_is_safe

    expected = "wal" if wal_is_safe() else "delete"
    assert StoreConfig().journal() == expected
    for mode, name in ((None, "auto"), ("wal", "wal"), ("delete", "delete")):
        path = tmp_path / f"{name}.sqlite"
        store = ResultStore(path, StoreConfig(journal_mode=mode) if mode else None)
        store.put(row())
        store.close()
        got = journal_of(path)
        assert got == (mode or expected), (name, got)
        assert len(ResultStore(path)) == 1


HOLD_WAL = """
import sqlite3, sys, time
db = sqlite3.connect(sys.argv[1], isolation_level=None)
db.execute("pragma journal_mode=wal")
db.execute("select count(*) from cells").fetchone()
print("open", flush=True)
sys.stdin.read()
"""


def test_a_wal_store_open_in_another_process_stays_wal_and_says_so(tmp_path, capsys):
    """Leaving WAL needs the file to itself: the store warns, keeps the file's mode, and works."""
    path = tmp_path / "s.sqlite"
    first = ResultStore(path, StoreConfig(journal_mode="wal"))
    first.put(row())
    first.close()
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_WAL, str(path)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "open"
        store = ResultStore(path, StoreConfig(journal_mode="delete"))
        assert store.put(row(seed=1)) and len(store) == 2
        assert "stays in wal mode, not delete: another process holds it open" in capsys.readouterr().err
        assert journal_of(path) == "wal"
        store.close()
    finally:
        holder.communicate("", timeout=30)
    alone = ResultStore(path, StoreConfig(journal_mode="delete"))  # now it has the file to itself
    alone.close()
    assert journal_of(path) == "delete"


def _filled(tmp_path, n=200):
    path = tmp_path / "s.sqlite"
    store = ResultStore(path)
    store.extend(row(seed=s) for s in range(n))
    store.close()
    return path


def test_a_page_damaged_store_gets_one_message_with_its_path_from_keys_and_rows(tmp_path):
    from tuners.harness.store import StoreError

    path = _filled(tmp_path)
    data = bytearray(path.read_bytes())
    page = int.from_bytes(data[16:18], "big") or 65536
    assert len(data) > 3 * page
    data[page:] = b"\xa5" * (len(data) - page)  # every page but the first overwritten, the size unchanged
    path.write_bytes(bytes(data))
    with pytest.raises(StoreError, match=str(path)) as err:
        store = ResultStore(path)
        store.keys()
        store.rows()
    assert "malformed" in str(err.value) or "not a database" in str(err.value)
    with pytest.raises(StoreError, match=str(path)):
        read_rows(path)


def test_a_store_that_cannot_be_written_gets_one_message_with_its_path(tmp_path):
    from tuners.harness.store import StoreError

    path = _filled(tmp_path, n=3)
    for side in ("-wal", "-shm"):
        (tmp_path / f"s.sqlite{side}").unlink(missing_ok=True)
    made = subprocess.run(["chattr", "+i", str(path)], capture_output=True)  # root ignores file modes; not this
    if made.returncode != 0:
        pytest.skip(f"chattr +i is refused here ({made.stderr.decode().strip()}): no read-only file for root")
    try:
        with pytest.raises(StoreError, match=str(path)):
            store = ResultStore(path)
            store.put(row(seed=99))
    finally:
        subprocess.run(["chattr", "-i", str(path)], check=True)
