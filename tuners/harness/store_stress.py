"""Two processes writing one results store at once, as a running grid and an import of committed cells do.

The study exports its finished cells while its grids run, so a store can have three writers: the grid's
own connection, its lease heartbeat, and a second process. :func:`stress` reproduces that load on a store
of synthetic rows, a few thousand write transactions a second for as long as asked, and then asks SQLite
whether the file is whole (``pragma integrity_check``). On SQLite 3.40.1 in WAL mode the file was corrupt
in 5 of 6 runs of 30-120 s; in the rollback journal it stayed whole (docs/design.md, "The store under
damage"): hence :class:`~tuners.harness.store.StoreConfig`'s "auto" journal.

The roles run as real processes (``python -m tuners.harness.store_stress ROLE ...``):

* ``writer``: claims a new cell, stores its row, lists the stored keys, over and over, while a heartbeat
  thread renews four leases on its own connection every 50 ms (the runner's pattern, faster);
* ``importer``: reopens the store and puts every row it held at the start one by one (each refused as a
  duplicate: two write transactions per row), the import of committed cells before it became one
  transaction.
"""

from __future__ import annotations

import dataclasses
import sqlite3
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from tuners.harness.rows import LeaderboardRow
from tuners.harness.store import ResultStore, StoreConfig

ROLES = ("writer", "importer")


@dataclass(frozen=True)
class StressOutcome:
    """What :func:`stress` saw: the journal used, writes per role, errors per role, SQLite's verdict."""

    journal: str
    sqlite_version: str
    writes: dict[str, int]
    errors: dict[str, int]
    integrity: str  # "ok", or SQLite's first complaint

    @property
    def whole(self) -> bool:
        return self.integrity == "ok" and not any(self.errors.values())


def synthetic_row(seed: int, history: int = 300) -> LeaderboardRow:
    """A row the size of a study cell's (a history of ``history`` points: a few kB of JSON)."""
    curve = [[float(10 * (i + 1)), 1.0 / (i + 1)] for i in range(history)]
    return LeaderboardRow("stress", "circle", seed, 10 * history, 1.0, 10 * history, 1.0, [0.5] * 11, curve)


def _config(journal: str) -> StoreConfig:
    return StoreConfig(journal_mode=journal)


def _writer(path: Path, journal: str, seconds: float) -> tuple[int, int]:
    store = ResultStore(path, _config(journal))
    template, stop, errors = store.rows()[0], threading.Event(), [0]

    def heartbeat() -> None:
        beat = store.connection_copy()
        while not stop.is_set():
            try:
                beat.renew([f"lease-{i}" for i in range(4)])
            except Exception:  # counted, and the loop goes on (a corrupt file raises on every write)
                errors[0] += 1
            time.sleep(0.05)
        beat.close()

    thread = threading.Thread(target=heartbeat, daemon=True)
    thread.start()
    end, seed, writes = time.monotonic() + seconds, 10**6, 0
    while time.monotonic() < end:
        seed += 1
        row = dataclasses.replace(template, seed=seed)
        try:
            store.claim([row.key])
            writes += store.put(row)
            store.keys()
        except Exception:
            errors[0] += 1
    stop.set()
    thread.join()
    store.close()
    return writes, errors[0]


def _importer(path: Path, journal: str, seconds: float) -> tuple[int, int]:
    first = ResultStore(path, _config(journal))
    rows = first.rows()
    first.close()
    end, writes, errors = time.monotonic() + seconds, 0, 0
    while time.monotonic() < end:
        try:
            store = ResultStore(path, _config(journal))
            for r in rows:
                store.put(r)
                writes += 1
                if time.monotonic() >= end:
                    break
            store.close()
        except Exception:
            errors += 1
    return writes, errors


def integrity(path: Path) -> str:
    """SQLite's ``integrity_check`` of ``path``: "ok" or its first complaint (or the error opening it)."""
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            return str(db.execute("pragma integrity_check").fetchone()[0]).splitlines()[-1]
        finally:
            db.close()
    except sqlite3.Error as exc:
        return f"{type(exc).__name__}: {exc}"


def stress(directory: str | Path, *, journal: str = "auto", seconds: float = 60.0, rows: int = 3000) -> StressOutcome:
    """Fill a store in ``directory`` with ``rows`` synthetic rows, run both roles on it for ``seconds``."""
    if seconds <= 0 or rows <= 0:
        raise ValueError(f"seconds and rows must be > 0, got {seconds} and {rows}")
    path = Path(directory) / "stress.sqlite"
    if path.exists():
        raise FileExistsError(f"{path} exists: stress a new directory")
    store = ResultStore(path, _config(journal))
    store.extend(synthetic_row(seed) for seed in range(rows))
    store.close()
    procs = {
        role: subprocess.Popen(
            [sys.executable, "-m", __name__, role, str(path), journal, str(seconds)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for role in ROLES
    }
    writes, errors = {}, {}
    for role, proc in procs.items():
        out, err = proc.communicate(timeout=seconds + 600)
        if proc.returncode != 0:
            raise RuntimeError(f"the {role} process failed (exit {proc.returncode}): {err.strip()[-2000:]}")
        writes[role], errors[role] = (int(v) for v in out.split())
    return StressOutcome(_config(journal).journal(), sqlite3.sqlite_version, writes, errors, integrity(path))


def main(argv: list[str] | None = None) -> int:
    """A role's process: ``python -m tuners.harness.store_stress ROLE PATH JOURNAL SECONDS``; prints writes, errors."""
    role, path, journal, seconds = argv if argv is not None else sys.argv[1:]
    run = {"writer": _writer, "importer": _importer}[role]
    writes, errors = run(Path(path), journal, float(seconds))
    print(writes, errors)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
