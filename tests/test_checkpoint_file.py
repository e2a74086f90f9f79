"""A tuner's checkpoint file is written whole or not at all, and a failed write leaves no file behind.

The fault is real: a child process writes under a file-size limit (``RLIMIT_FSIZE``, as ``ulimit -f`` sets it), so
the write fails with EFBIG part-way through, as it would on a full disk.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import signal, sys
import numpy as np
from tuners import make_tuner, save_checkpoint
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG as an error, not the signal's default kill
tuner = make_tuner("random", seed=0, population=8)
tuner.start(np.tile([-1.0, 1.0], (11, 1)), int(sys.argv[2]))
while not tuner.done:
    x = tuner.ask()
    tuner.tell(x, (x ** 2).sum(axis=1))
try:
    save_checkpoint(tuner, sys.argv[1])
except OSError as exc:
    print(f"refused: {exc.errno}")
    sys.exit(3)
"""


def _save(path: Path, budget: int, limit: int | None = None) -> subprocess.CompletedProcess:
    def small_disk():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run([sys.executable, "-c", CHILD, str(path), str(budget)], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, preexec_fn=small_disk if limit else None)  # fmt: skip


def test_a_failed_checkpoint_write_keeps_the_old_file_and_leaves_no_temporary_one(tmp_path):
    path = tmp_path / "tuner.json"
    assert _save(path, 16).returncode == 0
    before = path.read_bytes()
    assert json.loads(before)["told"]  # a checkpoint with told batches
    done = _save(path, 4000, limit=16 * 1024)  # 4,000 points of 11 dimensions: far past 16 KB
    assert done.returncode == 3 and "refused" in done.stdout, done.stderr[-2000:]
    assert path.read_bytes() == before  # the earlier checkpoint, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tuner.json"]  # no temporary file left
