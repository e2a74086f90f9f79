"""Fault injection with real processes, signals, files and servers (loopback only).

Each test states the fault, then checks the store: every cell of the grid stored
once (none lost, none duplicated), and the exit codes and messages.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from tuners.harness.store import read_rows

pytestmark = pytest.mark.slow

GRID = ["--tuners", "igwo,gwo,random", "--tasks", "circle", "--budget", "300", "--population", "10", "--dt", "0.05"]
QUIET = ["--no-progress", "--export", ""]


def compare(*args: str, **kwargs) -> subprocess.Popen:
    """``python -m tuners.compare`` in a new process (its own process group, so signals reach it alone)."""
    return subprocess.Popen(
        [sys.executable, "-m", "tuners.compare", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        **kwargs,
    )


def finish(proc: subprocess.Popen, timeout: float = 240) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def stored(out: Path) -> list:
    try:
        return read_rows(out / "leaderboard.sqlite")
    except Exception:  # not created yet, or created but empty of tables
        return []


def wait_for_rows(out: Path, n: int, proc: subprocess.Popen | None = None, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while len(stored(out)) < n:
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the process ended before {n} rows: {proc.communicate()}")
        if time.monotonic() > deadline:
            raise AssertionError(f"fewer than {n} rows after {timeout} s")
        time.sleep(0.02)


def ran(printed: str) -> int:
    """The number of cells a compare process says it ran and stored."""
    return int(re.search(r"^(\d+) cells run in", printed, re.M).group(1))


def assert_complete(out: Path, cells: int, fault: str = "") -> list:
    """Every cell stored once; prints a line of the fault table (``pytest -s`` shows them)."""
    rows = stored(out)
    counts = Counter(r.key for r in rows)
    duplicated = [k for k, c in counts.items() if c > 1]
    if fault:
        lost = cells - len(counts)
        print(f"\nFAULT | {fault} | {cells} | {len(rows)} | {len(rows) - len(counts)} | {lost} |")
    assert not duplicated, f"duplicated: {duplicated}"
    assert len(counts) == cells, f"{cells} cells expected, {len(counts)} stored"
    return rows


def test_sigkill_mid_run_then_resume_runs_only_the_missing_cells(tmp_path):
    out = tmp_path / "run"
    args = [*GRID, "--seeds", "0-9", "--jobs", "1", *QUIET, "--out", str(out)]
    proc = compare(*args)
    wait_for_rows(out, 3, proc)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {r.key for r in stored(out)}
    assert 3 <= len(before) < 30
    t0 = time.monotonic()
    code, printed, err = finish(compare(*args, "--resume"))
    assert code == 0, err
    assert f"({len(before)} already stored)" in printed
    assert time.monotonic() - t0 < 60  # the dead process's claim was not waited out (a lease is 60 s)
    rows = assert_complete(out, 30, "SIGKILL of the run after 3 rows, then --resume")
    assert before <= {r.key for r in rows}


def test_ctrl_c_of_a_parallel_run_keeps_its_rows_and_resume_finishes(tmp_path):
    out = tmp_path / "run"
    args = [*GRID, "--seeds", "0-19", "--jobs", "2", *QUIET, "--out", str(out)]
    proc = compare(*args)
    wait_for_rows(out, 3, proc)
    proc.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    code, _, err = finish(proc)
    assert code == 130 and "rows kept" in err and "--resume" in err
    assert time.monotonic() - t0 < 30  # the workers are not waited for cell by cell
    kept = len(stored(out))
    code, printed, err = finish(compare(*args, "--resume"))
    assert code == 0, err
    assert f"({kept} already stored)" in printed
    assert_complete(out, 60, "Ctrl-C (SIGINT) of a --jobs 2 run, then --resume")


def test_a_torn_tail_of_an_old_json_lines_store_is_skipped_and_that_cell_rerun(tmp_path):
    out = tmp_path / "run"
    args = [*GRID, "--seeds", "0-2", "--jobs", "1", "--no-progress", "--out", str(out)]
    code, _, err = finish(compare(*args, "--export", "jsonl"))
    assert code == 0, err
    (out / "leaderboard.sqlite").unlink()  # what remains is a store of the earlier format
    lines = (out / "leaderboard.jsonl").read_text().splitlines()
    assert len(lines) == 9
    (out / "leaderboard.jsonl").write_text("\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 2])
    code, printed, err = finish(compare(*args, "--resume"))
    assert code == 0, err
    assert "imported 8 rows" in printed and "1 torn line(s) skipped" in printed and "1 cells run" in printed
    assert_complete(out, 9, "old JSON-lines store with its last line cut in half, then --resume")


@pytest.mark.parametrize("flags", [["--resume"], []], ids=["both-resume", "as-in-the-issue"])
def test_two_concurrent_writers_store_each_cell_once(tmp_path, flags):
    out = tmp_path / "run"
    args = [*GRID, "--seeds", "0-7", "--jobs", "1", *QUIET, "--out", str(out), *flags]
    a, b = compare(*args), compare(*args)
    (ca, oa, ea), (cb, ob, eb) = finish(a), finish(b)
    if flags:  # both join one run, and each cell is computed by one of them
        assert (ca, cb) == (0, 0), (ea, eb)
        assert ran(oa) + ran(ob) == 24, (oa, ob)
    else:  # the later one may find rows stored and refuse to mix without --resume; never a crash
        assert {ca, cb} <= {0, 2} and 0 in (ca, cb), (ea, eb)
        assert all("--resume" in e for c, e in ((ca, ea), (cb, eb)) if c == 2)
    assert_complete(out, 24, f"two concurrent writers on one --out ({' '.join(flags) or 'no flag'})")


def test_an_expired_lease_is_taken_over_and_the_late_row_refused(tmp_path):
    out = tmp_path / "run"
    args = [*GRID, "--seeds", "0-5", "--jobs", "1", *QUIET, "--out", str(out), "--lease", "1"]
    a = compare(*args)
    wait_for_rows(out, 2, a)
    os.killpg(a.pid, signal.SIGSTOP)  # alive but silent: its leases expire, nobody may assume it dead
    try:
        code, printed, err = finish(compare(*args, "--resume"))
        assert code == 0, err
        assert_complete(out, 18, "claimant stopped (SIGSTOP) mid-cell, lease 1 s: taken over")
    finally:
        os.killpg(a.pid, signal.SIGCONT)
    code, printed, err = finish(a)
    assert code == 0, err
    assert "duplicate(s) refused" in printed or "run by another process" in printed
    assert_complete(out, 18, "... then the claimant resumed (SIGCONT) and finished its cell")


def test_a_cell_whose_worker_process_dies_is_run_again(tmp_path):
    marker = tmp_path / "died-once"
    plugin = tmp_path / "dies_once.py"
    plugin.write_text(
        "import os, signal\n"
        "from pathlib import Path\n"
        "from tuners import register_tuner\n"
        "from tuners.algorithms.reference import RandomSearch\n"
        "class DiesOnce(RandomSearch):\n"
        "    name = 'dies_once'\n"
        "    def _minimize(self, f, bounds):\n"
        f"        marker = Path({str(marker)!r})\n"
        "        if not marker.exists():\n"
        "            marker.write_text('x')\n"
        "            os.kill(os.getpid(), signal.SIGKILL)\n"
        "        return super()._minimize(f, bounds)\n"
        "register_tuner('dies_once', DiesOnce, overwrite=True)\n"
    )
    out = tmp_path / "run"
    args = ["--plugin", str(plugin), "--tuners", "dies_once,random", "--tasks", "circle", "--seeds", "0-3"]
    code, printed, err = finish(
        compare(*args, "--budget", "30", "--dt", "0.1", "--jobs", "2", *QUIET, "--out", str(out))
    )
    assert code == 0, err
    assert marker.exists() and "a worker died" in err
    assert_complete(out, 8, "a worker process SIGKILLs itself mid-cell (--jobs 2)")


def test_a_read_only_out_is_refused_before_any_work(tmp_path):
    if shutil.which("unshare") is None:
        pytest.skip("no unshare(1) to mount a read-only filesystem")
    ro = tmp_path / "ro"
    ro.mkdir()
    probe = subprocess.run(["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o ro tmpfs {ro}"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot mount a read-only filesystem here: {probe.stderr.decode().strip()}")
    command = f"mount -t tmpfs -o ro tmpfs {ro} && exec {sys.executable} -m tuners.experiments.compare --out {ro}/run"
    res = subprocess.run(["unshare", "-rm", "sh", "-c", command], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "not writable (Read-only file system)" in res.stderr
    assert "cells" not in res.stdout  # refused before the grid started


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serve(code: str, port: int) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(port)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return proc
        time.sleep(0.05)
    proc.kill()
    raise AssertionError("the server did not start")


HTTP_SERVER = "import sys, http.server; http.server.test(port=int(sys.argv[1]), bind='127.0.0.1')"
ANSWERS_426 = """
import socket, sys
srv = socket.create_server(("127.0.0.1", int(sys.argv[1])))
while True:
    conn, _ = srv.accept()
    conn.recv(65536)
    conn.sendall(b"HTTP/1.1 426 Upgrade Required\\r\\nContent-Length: 0\\r\\n\\r\\n")
    conn.close()
"""
SILENT_THEN_426 = """
import socket, sys, threading
srv = socket.create_server(("127.0.0.1", int(sys.argv[1])))
def answer(conn):
    conn.sendall(b"HTTP/1.1 426 Upgrade Required\\r\\nContent-Length: 0\\r\\n\\r\\n")
while True:
    conn, _ = srv.accept()
    threading.Thread(target=answer, args=(conn,)).start()
"""


@pytest.mark.parametrize(
    "server, message",
    [
        (None, "cannot reach the Dask scheduler"),
        (HTTP_SERVER, "sent no Dask handshake within 5 s"),
        (ANSWERS_426, "sent no Dask handshake within 5 s"),
        (SILENT_THEN_426, "not as a Dask scheduler"),
    ],
    ids=["closed-port", "http-server", "answers-426", "greets-with-426"],
)
def test_a_scheduler_that_is_not_a_dask_scheduler_exits_2_within_seconds(tmp_path, server, message):
    pytest.importorskip("distributed")
    port = _free_port()
    proc = _serve(server, port) if server else None
    try:
        t0 = time.monotonic()
        args = [*GRID, "--seeds", "0", *QUIET, "--out", str(tmp_path / "run"), "--scheduler", f"tcp://127.0.0.1:{port}"]
        code, printed, err = finish(compare(*args), timeout=120)
        elapsed = time.monotonic() - t0
    finally:
        if proc is not None:
            proc.kill()
            proc.wait()
    assert code == 2 and message in err, err
    assert "Traceback" not in err and elapsed < 30
    assert stored(tmp_path / "run") == []


def test_a_dask_worker_killed_mid_cell_has_its_cell_rerun_elsewhere(tmp_path):
    pytest.importorskip("distributed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).with_name("dask"))
    scheduler = subprocess.Popen(
        [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker_cmd = [dask, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--death-timeout", "60"]
    workers = [subprocess.Popen(worker_cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
    out = tmp_path / "run"
    try:
        from distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        grid = ["--tuners", "igwo,random", "--tasks", "circle", "--seeds", "0-5", "--budget", "800", "--dt", "0.05"]
        proc = compare(*grid, *QUIET, "--out", str(out), "--scheduler", address)
        wait_for_rows(out, 1, proc, timeout=180)
        workers[0].kill()  # SIGKILL, mid-cell: each worker has a cell queued or running
        code, printed, err = finish(proc)
        assert code == 0, err
        rows = assert_complete(out, 12, "a Dask worker SIGKILLed mid-run (2 workers, no nanny)")
        assert json.dumps(sorted(r.seed for r in rows)) == json.dumps(sorted(list(range(6)) * 2))
    finally:
        for p in (*workers, scheduler):
            p.kill()
            p.wait()


def test_a_cell_killed_mid_run_resumes_from_its_checkpoint_and_ends_as_if_uninterrupted(tmp_path):
    cell = ["--tuners", "pso", "--tasks", "circle", "--seeds", "0", "--budget", "4000", "--dt", "0.05", *QUIET]
    code, _, err = finish(compare(*cell, "--jobs", "1", "--out", str(tmp_path / "whole")))
    assert code == 0, err
    out = tmp_path / "cut"
    proc = compare(*cell, "--jobs", "1", "--out", str(out), "--checkpoint-every", "20")
    deadline = time.monotonic() + 120
    while not list((out / "checkpoints").glob("*.json")):
        assert proc.poll() is None and time.monotonic() < deadline, "no checkpoint was written"
        time.sleep(0.02)
    time.sleep(0.3)  # a few more checkpoints
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert stored(out) == []  # the cell had not finished
    saved = json.loads(next((out / "checkpoints").glob("*.json")).read_text())
    assert 0 < saved["evaluations"] < 4000
    code, printed, err = finish(
        compare(*cell, "--jobs", "1", "--out", str(out), "--checkpoint-every", "20", "--resume")
    )
    assert code == 0, err
    (whole,), (resumed,) = stored(tmp_path / "whole"), stored(out)
    assert (resumed.best_cost, resumed.history, resumed.best_gains) == (
        whole.best_cost,
        whole.history,
        whole.best_gains,
    )
    assert not list((out / "checkpoints").glob("*.json"))  # removed once the cell is stored
    assert_complete(
        out, 1, f"SIGKILL mid-cell after {saved['evaluations']} of 4000 evaluations, resumed from its checkpoint"
    )


@pytest.mark.parametrize("damage", ["not sqlite", "truncated"])
def test_a_store_that_is_not_sqlite_or_is_truncated_gets_a_message_and_is_left_alone(tmp_path, damage):
    out = tmp_path / "run"
    if damage == "not sqlite":
        out.mkdir()
        (out / "leaderboard.sqlite").write_text("these are my notes, not a database\n" * 50)
    else:  # a real store, cut in half
        assert finish(compare(*GRID, "--seeds", "0-2", "--out", str(out), "--jobs", "1", *QUIET))[0] == 0
        for side in ("-wal", "-shm"):
            (out / f"leaderboard.sqlite{side}").unlink(missing_ok=True)
        data = (out / "leaderboard.sqlite").read_bytes()
        (out / "leaderboard.sqlite").write_bytes(data[: len(data) // 2])
    before = (out / "leaderboard.sqlite").read_bytes()
    code, _, err = finish(compare(*GRID, "--seeds", "0-2", "--out", str(out), "--resume", *QUIET))
    assert code == 2, err
    assert "is not a readable results store" in err and "Traceback" not in err
    assert (out / "leaderboard.sqlite").read_bytes() == before  # nothing overwritten
    print(f"\nFAULT | a store that is {damage} | exit {code} | file unchanged |")


def test_a_store_written_by_a_newer_schema_is_refused_and_left_alone(tmp_path):
    import sqlite3

    out = tmp_path / "run"
    assert finish(compare(*GRID, "--seeds", "0-1", "--out", str(out), "--jobs", "1", *QUIET))[0] == 0
    db = sqlite3.connect(out / "leaderboard.sqlite")
    db.execute("update meta set v = '99' where k = 'schema'")
    db.commit()
    db.close()
    rows_before = len(read_rows(out / "leaderboard.sqlite"))
    code, _, err = finish(compare(*GRID, "--seeds", "0-3", "--out", str(out), "--resume", *QUIET))
    assert code == 2 and "has store schema 99; this version reads up to 1" in err and "Traceback" not in err
    assert len(read_rows(out / "leaderboard.sqlite")) == rows_before  # no row written by the older version
    print(f"\nFAULT | a store of a newer schema | exit {code} | {rows_before} rows unchanged |")


SCRIPT_FULL_DISK = """
set -u
count() {{ {python} -c "import sys; from tuners.harness.store import read_rows; print(len(read_rows(sys.argv[1])))" \\
  {mnt}/run/leaderboard.sqlite; }}
mount -t tmpfs -o size={small}k tmpfs {mnt}
{python} -m tuners.compare {grid} --out {mnt}/run {quiet} > {log}.first.out 2> {log}.first.err
echo "first=$?" > {log}.codes
count > {log}.kept
mount -o remount,size=64m {mnt}
{python} -m tuners.compare {grid} --out {mnt}/run --resume {quiet} > {log}.second.out 2> {log}.second.err
echo "second=$?" >> {log}.codes
count > {log}.final
"""


@pytest.mark.skipif(shutil.which("unshare") is None or os.geteuid() != 0, reason="needs root and unshare")
def test_a_full_disk_keeps_the_rows_before_it_and_resume_finishes_with_space(tmp_path):
    """A small tmpfs, mounted in a mount namespace of the test's own, fills during the run."""
    mnt, log = tmp_path / "mnt", tmp_path / "log"
    mnt.mkdir()
    grid = "--tuners random --tasks circle --budget 40 --population 20 --dt 0.1 --seeds 0-199 --jobs 1"
    script = SCRIPT_FULL_DISK.format(
        small=192, mnt=mnt, python=sys.executable, grid=grid, quiet="--no-progress --export ''", log=log
    )
    done = subprocess.run(
        ["unshare", "--mount", "--propagation", "private", "bash", "-c", script],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=Path(__file__).resolve().parents[1],
    )
    assert done.returncode == 0, done.stderr
    codes = dict(line.split("=") for line in Path(f"{log}.codes").read_text().split())
    first_err = Path(f"{log}.first.err").read_text()
    kept, final = int(Path(f"{log}.kept").read_text()), int(Path(f"{log}.final").read_text())
    assert codes["first"] == "3", first_err
    assert "no space left to write" in first_err and "rerun with --resume" in first_err
    assert "Traceback" not in first_err
    assert 0 < kept < 200  # the rows committed before the disk filled are readable
    assert codes["second"] == "0", Path(f"{log}.second.err").read_text()
    assert final == 200
    print(f"\nFAULT | a full disk (tmpfs) | exit 3, {kept} rows kept | resume with space: exit 0, 200 rows |")


def test_a_grid_and_an_import_writing_one_store_at_once_leave_it_whole(tmp_path):
    """The crash of 2026-12-18: a second process wrote a running grid's WAL store (SQLite 3.40.1) and the file
    was corrupt. Two real processes, a writer with its lease heartbeat and an importer, hammer one store in the
    default journal; SQLite's integrity_check must pass and both must have written."""
    from tuners.harness.store_stress import stress

    got = stress(tmp_path, seconds=60, rows=3000)  # WAL on SQLite 3.40.1: corrupt in 2 of 3 runs of 30 s
    assert got.integrity == "ok", got
    assert got.whole and got.writes["writer"] > 0 and got.writes["importer"] > 0, got
    print(f"\nFAULT | two writers on one store, {got.journal} (SQLite {got.sqlite_version}) | {got.writes} | whole |")


def _children(pid: int) -> list[int]:
    """The pids whose parent is ``pid`` (read from /proc)."""
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
def test_worker_processes_end_when_compare_is_killed(tmp_path):
    out = tmp_path / "run"
    proc = compare(*GRID, "--seeds", "0-19", "--jobs", "2", *QUIET, "--out", str(out))
    wait_for_rows(out, 1, proc)
    workers = [k for k in _children(proc.pid) if "loky" in Path(f"/proc/{k}/cmdline").read_text()]
    assert workers, "no worker process found"
    os.kill(proc.pid, signal.SIGKILL)  # the parent alone: its workers are not signalled
    proc.wait()
    deadline = time.monotonic() + 20
    while any(map(_alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(map(_alive, workers)), "worker processes outlived their parent"
