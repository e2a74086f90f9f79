"""The results store: one SQLite row per finished cell, safe under crashes and concurrent writers.

A cell (a tuner on a task with a seed and a budget, under its options and the
problem's version: :func:`tuners.harness.rows.cell_key`) is stored at most once:

* each row is written in one transaction, so a crash (even ``SIGKILL`` mid-write)
  leaves the whole row or nothing;
* the cell key is the table's primary key, so a second row for a cell is refused
  by the database itself (:meth:`ResultStore.put` returns ``False``);
* before running a cell, a process *claims* it with a lease
  (:meth:`ResultStore.claim`); the lease is renewed while the cell runs and
  expires if the process dies, so a crashed claimant's cells are taken over and
  several ``tuners.experiments.compare`` processes on one store run each cell once.

The file is ``<out>/leaderboard.sqlite`` (``tuning.sqlite`` for
``baselines.reproduce``) in WAL mode, which suits several processes on one host.
On a filesystem shared between hosts, use ``StoreConfig(journal_mode="delete")``
(``--store-journal delete``): WAL needs shared memory, the rollback journal only
the filesystem's POSIX locks (which NFSv4 and Lustre provide; hosts' clocks must
agree to within a small part of the lease). A JSON-lines store of earlier versions
beside it (``leaderboard.jsonl``) is imported when the SQLite file is created,
a torn last line skipped and counted.

Reading it in pandas::

    pd.read_sql("select * from cells", sqlite3.connect("runs/compare/leaderboard.sqlite"))

gives one row per cell with the flat columns (tuner, task, seed, budget,
best_cost, ...) and ``row``, the whole :class:`~tuners.harness.rows.LeaderboardRow`
as JSON; :meth:`ResultStore.rows` gives the rows as objects.
"""

from __future__ import annotations

import json
import os
import platform
import sqlite3
import sys
import time
import uuid
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from tuners.harness.rows import LeaderboardRow, LeaderboardStore

__all__ = [
    "ResultStore",
    "StoreConfig",
    "StoreError",
    "StoreFull",
    "StoreNotEmpty",
    "StoreTooNew",
    "StoreUnavailable",
    "StoreUnreadable",
    "open_store",
    "read_rows",
    "STORE_SCHEMA",
]

STORE_SCHEMA = 1
JOURNAL_MODES = ("auto", "wal", "delete")


def wal_is_safe(version: str = sqlite3.sqlite_version) -> bool:
    """Whether SQLite ``version`` (the linked library's by default) is free of the WAL-reset bug.

    https://sqlite.org/wal.html#walresetbug: from 3.7.0 until 3.51.3 (and the backports 3.50.7 and
    3.44.6), a WAL database that two connections write at once can be corrupted. A grid (its rows and
    its lease heartbeat) and an import of committed cells on one store did it here in 5 of 6 runs of
    30-120 s on SQLite 3.40.1 (:mod:`tuners.harness.store_stress`; docs/design.md, "The store under damage").
    """
    v = tuple(int(part) for part in version.split(".")[:3])
    return v >= (3, 51, 3) or (3, 50, 7) <= v < (3, 51) or (3, 44, 6) <= v < (3, 45)


_TABLES = """
create table if not exists meta (k text primary key, v text not null);
create table if not exists cells (
    key text primary key,
    tuner text not null, task text not null, seed integer not null, budget integer not null,
    best_cost real, evaluations integer, wall_time real, diverged integer,
    host text, finished_at real,
    row text not null
);
create table if not exists claims (key text primary key, owner text not null, expires real not null);
"""


@dataclass(frozen=True)
class StoreConfig:
    """How a store is opened: lease length (s), SQLite journal mode, lock wait (s).

    ``journal_mode`` "auto" is WAL where the linked SQLite is free of the WAL-reset bug
    (:func:`wal_is_safe`) and the rollback journal ("delete") elsewhere; "wal" or "delete" forces one.
    """

    lease_seconds: float = 60.0
    journal_mode: str = "auto"
    busy_timeout: float = 60.0

    def __post_init__(self) -> None:
        if not (self.lease_seconds > 0):
            raise ValueError(f"lease_seconds must be > 0, got {self.lease_seconds}")
        if self.journal_mode not in JOURNAL_MODES:
            raise ValueError(f"journal_mode must be one of {JOURNAL_MODES}, got {self.journal_mode!r}")
        if not (self.busy_timeout > 0):
            raise ValueError(f"busy_timeout must be > 0, got {self.busy_timeout}")

    def journal(self) -> str:
        """The journal mode a store is opened in: "auto" resolved against the linked SQLite."""
        if self.journal_mode == "auto":
            return "wal" if wal_is_safe() else "delete"
        return self.journal_mode


class StoreNotEmpty(RuntimeError):
    """A store already holds rows and the caller asked neither to resume nor to start fresh."""


class StoreError(RuntimeError):
    """A store that cannot be used as it is; the message says why and what to do. Nothing was overwritten."""


class StoreUnreadable(StoreError):
    """The file is not a SQLite database (another file, a truncated or corrupt one)."""


class StoreTooNew(StoreError):
    """The file was written by a newer store schema than this version reads."""


class StoreUnavailable(StoreError):
    """The store's file cannot be opened, read or written (read-only, locked by another program)."""


class StoreFull(StoreError):
    """A write failed for want of space (the disk or the filesystem's quota is full)."""


def _is_full(exc: sqlite3.Error) -> bool:
    code = getattr(exc, "sqlite_errorcode", None)
    return code == getattr(sqlite3, "SQLITE_FULL", 13) or "disk is full" in str(exc)


class _Guard:
    """Turns sqlite3's errors on ``path`` into :class:`StoreError` with a message a user can act on."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc is None or not isinstance(exc, sqlite3.Error) or isinstance(exc, sqlite3.IntegrityError):
            return False
        if isinstance(exc, sqlite3.OperationalError) and _is_full(exc):
            raise StoreFull(
                f"{self.path}: no space left to write ({exc}); every row stored before is kept: "
                "free some space, then rerun with --resume"
            ) from exc
        if isinstance(exc, sqlite3.DatabaseError) and not isinstance(exc, sqlite3.OperationalError):
            raise StoreUnreadable(
                f"{self.path} is not a readable results store ({exc}): not SQLite, truncated or corrupt; "
                "it was left as it is (move it away, or use --fresh to start over)"
            ) from exc
        raise StoreUnavailable(
            f"{self.path}: the results store cannot be used ({exc}): a read-only file or folder, or one that "
            "another program holds; it was left as it is"
        ) from exc


def _check_whole(path: Path) -> None:
    """StoreUnreadable if ``path`` is a SQLite file shorter than its header says (truncated).

    SQLite reads a truncated file without complaint as long as the pages it needs are there (a copy cut at a
    page boundary can look like an empty store), so the header's page count (bytes 28-31, valid when bytes
    92-95 equal the change counter at 24-27) times its page size (bytes 16-17, 1 meaning 65,536) is checked
    against the file's size. Only without a -wal file beside it: a checkpoint that a full disk stopped can
    leave the header counting pages that are still in the WAL, from which SQLite reads them.
    """
    wal = path.with_name(path.name + "-wal")
    if wal.exists() and wal.stat().st_size > 0:
        return
    try:
        size = path.stat().st_size
        with open(path, "rb") as fh:
            head = fh.read(100)
    except OSError:
        return
    if len(head) < 100 or not head.startswith(b"SQLite format 3\x00"):
        return  # not SQLite at all: sqlite3 itself says so
    page = int.from_bytes(head[16:18], "big")
    page = 65536 if page == 1 else page
    pages = int.from_bytes(head[28:32], "big")
    if head[92:96] == head[24:28] and pages and page * pages > size:
        raise StoreUnreadable(
            f"{path} is not a readable results store (truncated: its header counts {pages} pages of {page} bytes, "
            f"the file has {size:,} bytes); it was left as it is (move it away, or use --fresh to start over)"
        )


def _owner() -> str:
    return f"{platform.node()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


def _owner_gone(owner: str) -> bool:
    """Whether ``owner`` was a process of this host that no longer runs (its leases need not be waited out)."""
    host, _, rest = owner.partition(":")
    pid = rest.partition(":")[0]
    if host != platform.node() or not pid.isdigit():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


_INSERT = "insert into cells values (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"


def _values(row: LeaderboardRow) -> tuple:
    """The ``cells`` table's columns of ``row`` (the order of ``_TABLES``)."""
    head = (row.key, row.tuner, row.task, int(row.seed), int(row.budget), float(row.best_cost))
    return (
        *head,
        int(row.evaluations),
        float(row.wall_time),
        int(bool(row.diverged)),
        row.host,
        row.finished_at,
        row.to_json(),
    )


def _rollback(db: sqlite3.Connection) -> None:
    try:
        db.execute("rollback")
    except sqlite3.Error:  # SQLite may have rolled back already (after SQLITE_FULL, say)
        pass


class ResultStore:
    """A SQLite file of :class:`LeaderboardRow`, one per cell key, with leases on cells being run.

    Each thread that uses the store needs its own :class:`ResultStore` (SQLite
    connections are per thread); :meth:`connection_copy` gives one with the same owner.
    """

    def __init__(self, path: str | os.PathLike, config: StoreConfig | None = None, *, owner: str | None = None):
        self.path = Path(path)
        self.config = config or StoreConfig()
        self.owner = owner or _owner()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        created = not self.path.exists()
        if not created:
            _check_whole(self.path)
        with _Guard(self.path):
            self._db = sqlite3.connect(self.path, timeout=self.config.busy_timeout, isolation_level=None)
        try:
            with _Guard(self.path):
                self._open(created)
        except BaseException:
            self._db.close()
            raise

    def _open(self, created: bool) -> None:
        """Check the schema first (a newer or foreign file is never written to), then make the tables."""
        self._set_journal(self.config.journal())
        self._db.execute("pragma synchronous=full")
        tables = {t for (t,) in self._db.execute("select name from sqlite_master where type = 'table'")}
        if "meta" in tables:
            row = self._db.execute("select v from meta where k = 'schema'").fetchone()
            schema = int(row[0]) if row and str(row[0]).isdigit() else None
            if schema is None or schema > STORE_SCHEMA:
                raise StoreTooNew(
                    f"{self.path} has store schema {row[0] if row else 'none'}; this version reads up to "
                    f"{STORE_SCHEMA}: read it with the newer version that wrote it (it was left as it is)"
                )
        elif tables and not created:
            raise StoreUnreadable(f"{self.path} is a SQLite file but not a results store (tables {sorted(tables)})")
        with self._write():
            for statement in filter(str.strip, _TABLES.split(";")):
                self._db.execute(statement)
            self._db.execute("insert or ignore into meta values ('schema', ?)", (str(STORE_SCHEMA),))
        self.imported = self._import_legacy() if created else (0, 0)

    def _set_journal(self, mode: str) -> None:
        """Put the file in ``mode``; a file that another process holds open keeps its mode, and says so."""
        try:
            self._db.execute(f"pragma journal_mode={mode}")
        except sqlite3.OperationalError as exc:  # changing the journal needs the file to itself
            if "locked" not in str(exc):
                raise
            kept = self._db.execute("pragma journal_mode").fetchone()[0]
            why = (
                f" (SQLite {sqlite3.sqlite_version} has the WAL-reset bug: docs/design.md)"
                if kept == "wal" and not wal_is_safe()
                else ""
            )
            print(
                f"warning: {self.path} stays in {kept} mode, not {mode}: another process holds it open{why}",
                file=sys.stderr,
            )

    # --- plumbing ---------------------------------------------------------------------------------------------

    def _write(self):
        """A write transaction taken at once (``begin immediate``): writers queue instead of deadlocking."""
        db = self._db

        class _Tx:
            def __enter__(self):
                db.execute("begin immediate")

            def __exit__(self, exc_type, exc, tb):
                if exc_type is None:
                    try:
                        db.execute("commit")
                        return
                    except sqlite3.Error:  # a commit that failed (a full disk) is rolled back, then raised
                        _rollback(db)
                        raise
                _rollback(db)

        return _Tx()

    def connection_copy(self) -> ResultStore:
        """The same store and owner on a new connection (for another thread)."""
        return ResultStore(self.path, self.config, owner=self.owner)

    def close(self) -> None:
        self._db.close()

    def _import_legacy(self) -> tuple[int, int]:
        """Rows of a JSON-lines store beside this file (same stem): (imported, torn lines skipped)."""
        legacy = self.path.with_suffix(".jsonl")
        if not legacy.exists():
            return 0, 0
        old = LeaderboardStore(legacy)
        rows, torn = old.rows(), old.unreadable_lines()
        added = sum(self.put(r) for r in rows)
        return added, torn

    # --- rows -------------------------------------------------------------------------------------------------

    def put(self, row: LeaderboardRow) -> bool:
        """Store a finished cell in one transaction and drop its claim; False if the cell is already stored."""
        try:
            with _Guard(self.path), self._write():
                self._db.execute(_INSERT, _values(row))
                self._db.execute("delete from claims where key = ?", (row.key,))
        except sqlite3.IntegrityError:
            self.release([row.key])
            return False
        return True

    def rows(self) -> list[LeaderboardRow]:
        """Every stored row, in the order they were stored."""
        with _Guard(self.path):
            stored = self._db.execute("select row from cells order by rowid").fetchall()
        return [LeaderboardRow.from_dict(json.loads(r)) for (r,) in stored]

    def keys(self) -> set[str]:
        with _Guard(self.path):
            return {k for (k,) in self._db.execute("select key from cells")}

    def __len__(self) -> int:
        with _Guard(self.path):
            return int(self._db.execute("select count(*) from cells").fetchone()[0])

    def extend(self, rows: Iterable[LeaderboardRow]) -> int:
        """Store the rows whose cells are not stored yet, in one transaction; how many were new.

        An import of committed cells into a store is mostly rows it holds already: one transaction
        instead of two per row keeps a grid that writes the same store from queueing behind thousands.
        """
        rows = list(rows)
        with _Guard(self.path), self._write():
            stored = self.keys()
            new: dict[str, LeaderboardRow] = {}
            for r in rows:
                if r.key not in stored:
                    new.setdefault(r.key, r)  # the first of a repeated key, in the given order
            self._db.executemany(_INSERT, [_values(r) for r in new.values()])
            self._db.executemany("delete from claims where key = ?", [(k,) for k in new])
        return len(new)

    # --- leases -----------------------------------------------------------------------------------------------

    def claim(self, keys: Iterable[str], limit: int | None = None) -> list[str]:
        """Claim up to ``limit`` of ``keys`` that are neither stored nor under another owner's live lease.

        One transaction: two processes never claim the same cell. A claim of this
        owner is renewed; an expired claim of anyone is taken over.
        """
        now = time.time()
        expires = now + self.config.lease_seconds
        got: list[str] = []
        with _Guard(self.path), self._write():
            done = self.keys()
            live = dict(self._db.execute("select key, owner from claims where expires > ?", (now,)).fetchall())
            gone = {o for o in set(live.values()) if o != self.owner and _owner_gone(o)}
            live = {k: o for k, o in live.items() if o not in gone}
            for key in keys:
                if limit is not None and len(got) >= limit:
                    break
                if key in done or live.get(key, self.owner) != self.owner:
                    continue
                self._db.execute("insert or replace into claims values (?, ?, ?)", (key, self.owner, expires))
                got.append(key)
        return got

    def renew(self, keys: Iterable[str]) -> None:
        """Extend this owner's leases on ``keys``."""
        expires = time.time() + self.config.lease_seconds
        with _Guard(self.path), self._write():
            self._db.executemany(
                "update claims set expires = ? where key = ? and owner = ?", [(expires, k, self.owner) for k in keys]
            )

    def release(self, keys: Iterable[str]) -> None:
        """Give up this owner's claims on ``keys`` (a failed or interrupted cell)."""
        with _Guard(self.path), self._write():
            self._db.executemany("delete from claims where key = ? and owner = ?", [(k, self.owner) for k in keys])

    def claimed_elsewhere(self, keys: Iterable[str]) -> set[str]:
        """Which of ``keys`` another owner holds under a live lease."""
        now = time.time()
        live = {
            k for (k,) in self._db.execute("select key from claims where expires > ? and owner != ?", (now, self.owner))
        }
        return live & set(keys)


def open_store(
    path: str | os.PathLike, *, resume: bool, fresh: bool, config: StoreConfig | None = None
) -> tuple[ResultStore, set[str]]:
    """Open the store of a run: (store, keys of the finished cells).

    ``fresh`` discards an existing store, its -wal, -shm or -journal (a rollback journal left beside a new
    file of the same name would be played back into it), and a JSON-lines one of the same stem;
    ``resume`` continues it; with neither, a store that already holds rows raises
    :class:`StoreNotEmpty` (two experiments never mix in one file by accident; a
    second process joins a running experiment with ``resume``).
    """
    if resume and fresh:
        raise ValueError("resume and fresh exclude each other")
    path = Path(path)
    if fresh:
        for stale in (path, *(path.with_name(path.name + side) for side in ("-wal", "-shm", "-journal"))):
            stale.unlink(missing_ok=True)
        path.with_suffix(".jsonl").unlink(missing_ok=True)
    store = ResultStore(path, config)
    done = store.keys()
    if done and not resume:
        store.close()
        raise StoreNotEmpty(
            f"{path} already holds {len(done)} rows; pass --resume to continue it (or to join a run in progress) "
            "or --fresh to start over"
        )
    return store, done


def read_rows(path: str | os.PathLike) -> list[LeaderboardRow]:
    """The rows of a results store, read only.

    Parameters
    ----------
    path : str or path-like
        A SQLite store (what every experiment writes under its ``--out``) or a JSON-lines file (``.jsonl``).

    Returns
    -------
    list of LeaderboardRow
        In the order they were stored.

    Raises
    ------
    FileNotFoundError
        For a missing file.
    StoreUnreadable
        For a file that is not a results store (not SQLite, truncated, other tables).
    """
    path = Path(path)
    if path.suffix == ".jsonl":
        return LeaderboardStore(path).rows()
    if not path.exists():
        raise FileNotFoundError(path)
    with _Guard(path):
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        with _Guard(path):
            return [
                LeaderboardRow.from_dict(json.loads(r)) for (r,) in db.execute("select row from cells order by rowid")
            ]
    finally:
        db.close()
