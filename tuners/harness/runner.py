"""Run a grid of cells into a results store: the one execution path of every CLI.

:func:`run_cells` claims each cell in the store (:mod:`tuners.harness.store`) before it
runs it, keeps the leases of the cells in flight alive from a heartbeat thread,
stores each row in one transaction as it arrives, and waits for cells that
another process holds, so that any number of processes on one store run each
cell once and together store every row:

* in-process (``jobs=1``, with a progress bar per cell);
* worker processes (``jobs > 1``, loky's reusable process pool, one thread per
  worker); a cell whose worker dies is rerun (``RunConfig.retries``);
* a Dask cluster (``scheduler``: an address, checked to be a Dask scheduler
  within ``scheduler_timeout`` seconds, or ``"local"``); Dask reruns the cell of
  a lost worker elsewhere.

Every backend runs the same ``runner(cell, progress=None) -> LeaderboardRow``
(default :func:`tuners.harness.cells.run_cell`, a pure function of the cell), so they
give the same rows. A cell that raises is reported in :attr:`RunReport.failed`
and the others go on.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import socket
import sqlite3
import struct
import sys
import threading
import time
import warnings
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from urllib.parse import urlparse

from tuners.harness.cells import run_cell
from tuners.harness.store import ResultStore, StoreError

__all__ = ["RunConfig", "RunReport", "SchedulerUnreachable", "check_dask_scheduler", "resolve_jobs", "run_cells"]

#: Environment of the worker processes: one thread per worker (the parallelism is across cells).
_MAX_HANDSHAKE = 1 << 16  # bytes; a Dask handshake is well under 1 KiB

WORKER_ENV = {v: "1" for v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")}


@dataclass(frozen=True)
class RunConfig:
    """How cells run: ``jobs`` (1 in-process, N processes, -1 all cores), a Dask ``scheduler``, progress bars,
    how often to poll for others' cells (s), how many times a cell whose worker died is retried, and how long
    a scheduler has to answer as a Dask scheduler (s)."""

    jobs: int = 1
    scheduler: str | None = None
    progress: bool = True
    poll_seconds: float = 0.5
    retries: int = 2
    scheduler_timeout: float = 5.0

    def __post_init__(self) -> None:
        if self.jobs == 0 or self.jobs < -1:
            raise ValueError(f"jobs must be >= 1, or -1 for all cores, got {self.jobs}")
        if not self.poll_seconds > 0 or not self.scheduler_timeout > 0 or self.retries < 0:
            raise ValueError("poll_seconds and scheduler_timeout must be > 0 and retries >= 0")


@dataclass
class RunReport:
    """What a run did: cells in the grid, already stored, run and stored here, stored by another process,
    refused as duplicates, and the cells that failed (key -> error)."""

    cells: int
    skipped: int = 0
    ran: int = 0
    by_others: int = 0
    duplicates: int = 0
    failed: dict[str, str] = field(default_factory=dict)
    wall_time: float = 0.0


class SchedulerUnreachable(RuntimeError):
    """The Dask scheduler could not be reached, or the address is not a Dask scheduler (nothing was run)."""


def resolve_jobs(jobs: int) -> int:
    """The number of worker processes ``jobs`` means (-1: all cores)."""
    return jobs if jobs > 0 else max(1, os.cpu_count() or 1)


def check_dask_scheduler(address: str, timeout: float = 5.0) -> None:
    """Raise :class:`SchedulerUnreachable` unless ``address`` (tcp://host:port) greets like a Dask scheduler
    within ``timeout`` seconds, handshake included.

    A Dask scheduler sends its handshake on accept: an 8-byte little-endian length,
    then msgpack frames naming its ``pickle-protocol``. Anything else (an HTTP
    server waiting for a request, a server answering garbage, a closed port) is
    refused here, before ``distributed`` reads a length out of it.
    """
    url = urlparse(address if "://" in address else f"tcp://{address}")
    if url.scheme != "tcp":
        return  # tls://, ws://, inproc://: left to distributed's own connect timeout
    try:
        port = url.port  # raises ValueError for a port that is not a number in 0-65535
    except ValueError:
        port = None
    if not url.hostname or not port:
        raise SchedulerUnreachable(f"{address!r} is not an address of the form tcp://host:port")
    deadline, data = time.monotonic() + timeout, b""
    try:
        with socket.create_connection((url.hostname, port), timeout=timeout) as sock:
            while len(data) < 8 or b"pickle-protocol" not in data:
                if len(data) >= 8 and (struct.unpack("<Q", data[:8])[0] > _MAX_HANDSHAKE or len(data) > 8 + 4096):
                    break  # a length no handshake has, or more bytes than one: not a Dask scheduler
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError
                sock.settimeout(left)
                chunk = sock.recv(4096)
                if not chunk:
                    break
                data += chunk
    except TimeoutError:
        raise SchedulerUnreachable(
            f"{address} accepted a connection but sent no Dask handshake within {timeout:g} s; is it a Dask scheduler?"
        ) from None
    except OSError as exc:
        raise SchedulerUnreachable(f"cannot reach the Dask scheduler {address}: {exc.strerror or exc}") from None
    if b"pickle-protocol" not in data:
        raise SchedulerUnreachable(f"{address} answered, but not as a Dask scheduler (first bytes {data[:16]!r})")


class _InlineExecutor:
    """Runs each cell at submission, in this process, with a progress bar of its episodes."""

    def __init__(self, progress: bool) -> None:
        self.progress = progress

    def submit(self, fn: Callable, cell) -> cf.Future:
        from tqdm.auto import tqdm

        future: cf.Future = cf.Future()
        desc = f"{getattr(cell, 'tuner', '')}/{getattr(cell, 'task', '')}/seed {getattr(cell, 'seed', '')}"
        inner = tqdm(total=cell.budget, desc=desc, unit="ep", leave=False, disable=not self.progress, file=sys.stderr)
        try:
            future.set_result(fn(cell, progress=inner.update))
        except Exception as exc:  # reported per cell; KeyboardInterrupt goes through
            future.set_exception(exc)
        finally:
            inner.close()
        return future

    def shutdown(self) -> None:
        pass


#: Seconds between a worker's looks at its parent (:func:`watch_parent`).
PARENT_POLL_SECONDS = 0.5


def watch_parent() -> None:
    """In a worker process: end it when the process that started it dies (a SIGKILL of ``compare`` included),
    instead of idling until loky's timeout. A daemon thread polls the parent's pid: when the parent dies the
    worker is handed to another process (init, or a subreaper), and its parent pid changes."""
    import os
    import threading
    import time

    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="watch-parent", daemon=True).start()


class _Executor:
    """The backend: inline, loky processes or Dask; ``capacity`` cells are kept in flight."""

    def __init__(self, config: RunConfig) -> None:
        self.config = config
        self.client = self.cluster = self.pool = None
        if config.scheduler is not None:
            self._start_dask()
        elif resolve_jobs(config.jobs) == 1:
            self.inline = _InlineExecutor(config.progress)
            self.capacity = 1
        else:
            self.capacity = resolve_jobs(config.jobs)
            # loky retires a worker whose memory grew by 300 MB since it started (its leak check, run between
            # two tasks, so no cell in flight is lost) and starts another, with a UserWarning that reads like a
            # fault; a worker that imports torch and loads compiled kernels grows that much, so it is expected
            warnings.filterwarnings("ignore", message="A worker stopped while some jobs", category=UserWarning)

    def _start_dask(self) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - the dist extra is missing
            raise SchedulerUnreachable("--scheduler needs dask.distributed: pip install -e '.[dist]'") from exc
        if self.config.scheduler == "local":
            n = resolve_jobs(self.config.jobs)
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
        else:
            check_dask_scheduler(self.config.scheduler, self.config.scheduler_timeout)
            try:
                self.client = Client(self.config.scheduler, timeout=f"{self.config.scheduler_timeout}s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise SchedulerUnreachable(f"cannot reach the Dask scheduler {self.config.scheduler}: {exc}") from exc
        self.dask = self.client.get_executor(pure=False)
        self.capacity = max(1, 2 * sum(self.client.nthreads().values()))

    def submit(self, fn: Callable, cell) -> cf.Future:
        if self.client is not None:
            return self.dask.submit(fn, cell)
        if self.capacity == 1:
            return self.inline.submit(fn, cell)
        from joblib.externals.loky import get_reusable_executor

        # a pool broken by a dead worker is replaced here, at the next submission
        # idle workers live 10 min (loky's default, 10 s, retires a worker between two long cells of another)
        self.pool = get_reusable_executor(
            max_workers=self.capacity, env=WORKER_ENV, timeout=600, initializer=watch_parent
        )
        return self.pool.submit(fn, cell)

    def refresh_capacity(self) -> None:
        if self.client is not None:  # workers may join or leave a cluster
            self.capacity = max(1, 2 * sum(self.client.nthreads().values()))

    def shutdown(self, interrupted: bool = False) -> None:
        """Close a Dask client; on an interrupt, also end the worker processes at once (their cells are lost,
        their claims released), so that the process exits without waiting for them."""
        if self.client is not None:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        if interrupted and self.pool is not None:
            self.pool.shutdown(wait=False, kill_workers=True)


def _worker_died(exc: BaseException) -> bool:
    from concurrent.futures.process import BrokenProcessPool

    return isinstance(exc, BrokenProcessPool) or type(exc).__name__ in ("TerminatedWorkerError", "KilledWorker")


class _Heartbeat(threading.Thread):
    """Renews the leases of the cells in flight every third of a lease, on its own connection."""

    def __init__(self, store: ResultStore) -> None:
        super().__init__(daemon=True, name="wmrtrack-lease-heartbeat")
        self.store, self.held, self.lock, self.stop = store, set(), threading.Lock(), threading.Event()

    def run(self) -> None:
        try:
            db = self.store.connection_copy()
        except (
            StoreError,
            sqlite3.Error,
        ) as exc:  # the leases lapse; the parent meets the same error on its next write
            _say(f"lease heartbeat could not open the store: {exc}")
            return
        try:
            while not self.stop.wait(self.store.config.lease_seconds / 3):
                with self.lock:
                    keys = list(self.held)
                if keys:
                    try:
                        db.renew(keys)
                    except StoreError as exc:  # the leases lapse; the parent meets the same error on its next write
                        _say(f"lease heartbeat stopped: {exc}")
                        return
        finally:
            db.close()


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def run_cells(
    cells: Sequence,
    store: ResultStore,
    *,
    runner: Callable | None = None,
    config: RunConfig | None = None,
) -> RunReport:
    """Run every cell of ``cells`` not yet in ``store`` and store its row; returns what happened.

    Cells need a unique ``key`` and a ``budget``. Returns when every cell is
    stored (by this process or another) or has failed. ``KeyboardInterrupt``
    releases the claims of the cells in flight and propagates.
    """
    runner, config = runner or run_cell, config or RunConfig()
    from tqdm.auto import tqdm

    t0 = time.perf_counter()
    grid = {c.key: c for c in cells}
    stored = store.keys()
    todo = [c for c in grid.values() if c.key not in stored]
    report = RunReport(cells=len(grid), skipped=len(grid) - len(todo))
    if not todo:
        return report
    executor = _Executor(config)
    heartbeat = _Heartbeat(store)
    heartbeat.start()
    bar = tqdm(total=len(todo), desc="cells", unit="cell", disable=not config.progress, file=sys.stderr)
    in_flight: dict[cf.Future, object] = {}
    interrupted = False
    try:
        _until_done(executor, store, heartbeat, todo, grid, in_flight, report, runner, config, bar)
    except BaseException:  # the claims taken, a cell interrupted inside an inline submit included
        with heartbeat.lock:
            store.release(list(heartbeat.held))
        interrupted = True
        raise
    finally:
        heartbeat.stop.set()
        bar.close()
        executor.shutdown(interrupted)
        heartbeat.join(store.config.busy_timeout + 5)  # its connection closed before the caller moves on
    stored = store.keys()
    report.by_others = sum(c.key in stored for c in todo) - report.ran
    report.wall_time = time.perf_counter() - t0
    return report


def _until_done(executor, store, heartbeat, todo, grid, in_flight, report, runner, config, bar) -> None:
    """Keep cells in flight, collect the finished ones, wait for another process's: until nothing is left."""
    attempts: Counter[str] = Counter()
    waiting_said = False
    while True:
        _fill(executor, store, heartbeat, todo, grid, in_flight, report, runner)
        stored = store.keys()
        bar.n = sum(c.key in stored for c in todo) + len(report.failed)
        bar.refresh()
        if not in_flight:
            left = [c for c in todo if c.key not in stored and c.key not in report.failed]
            if not left:
                return
            if not waiting_said:
                _say(f"waiting for {len(left)} cell(s) that another process is running")
                waiting_said = True
            time.sleep(config.poll_seconds)
            continue
        done, _ = cf.wait(list(in_flight), timeout=config.poll_seconds, return_when=cf.FIRST_COMPLETED)
        for future in done:
            cell = in_flight.pop(future)
            with heartbeat.lock:
                heartbeat.held.discard(cell.key)
            _collect(future, cell, store, report, attempts, config.retries)


def _fill(executor, store, heartbeat, todo, grid, in_flight, report, runner) -> None:
    """Claim and submit cells until ``executor.capacity`` are in flight (an inline executor runs them now)."""
    executor.refresh_capacity()
    free = executor.capacity - len(in_flight)
    busy = {c.key for c in in_flight.values()} | set(report.failed)
    candidates = [c.key for c in todo if c.key not in busy] if free > 0 else []
    for key in store.claim(candidates, limit=free) if candidates else []:
        with heartbeat.lock:
            heartbeat.held.add(key)
        in_flight[executor.submit(runner, grid[key])] = grid[key]


def _collect(future: cf.Future, cell, store: ResultStore, report: RunReport, attempts: Counter, retries: int) -> None:
    """Store a finished cell's row, or release it for a retry, or record its failure."""
    try:
        row = future.result()
    except Exception as exc:
        store.release([cell.key])
        attempts[cell.key] += 1
        if _worker_died(exc) and attempts[cell.key] <= retries:
            _say(f"a worker died running {cell.key}; running it again")
            return
        report.failed[cell.key] = f"{type(exc).__name__}: {exc}"
        _say(f"cell {cell.key} failed: {report.failed[cell.key]}")
        return
    if row.key != cell.key:  # a runner bug: its row would never count as this cell's, and the run would wait
        store.release([cell.key])
        report.failed[cell.key] = f"the runner returned a row with key {row.key!r}, not the cell's"
        _say(f"cell {cell.key} failed: {report.failed[cell.key]}")
        return
    if store.put(row):
        report.ran += 1
    else:  # our lease had expired and another process stored the cell first: the database refused ours
        report.duplicates += 1
