"""Record the method version of committed study cells from the repository's history (run once per version bump).

A tuner's :attr:`~tuners.contract.base.Tuner.version` is part of its cells' keys from version 2 on. The rows a
grid committed before a version existed say nothing of the code that ran them; this tool tells them apart by
git history: a row of ``--tuners`` that was already committed at ``--before`` (the commit before the change
that moved the method's results) keeps version 1, which makes it stale (a resumed grid runs it again); every
later row gets ``--version``: merged into the files by :func:`~tuners.harness.committed_cells.write_cells`, the
marked row supersedes its unmarked copy (the files stay in their committed form)::

    python tools/mark_method_versions.py --tuners gradient,difftune --version 2 --before fb4c85d^

It prints, per file, how many rows it marked and how many it left stale.
"""

from __future__ import annotations

import argparse
import gzip
import io
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

from tuners.harness.committed_cells import SUFFIX, read_cells_file, write_cells
from tuners.harness.rows import LeaderboardRow

CELLS = Path("docs/results/study/cells")


def _identity(row: LeaderboardRow) -> tuple:
    return (row.tuner, row.task, row.seed, row.budget, json.dumps(row.options, sort_keys=True))


def committed_at(revision: str, path: Path) -> set[tuple]:
    """The identities (without versions) of the rows in ``path`` as committed at ``revision`` (none if absent)."""
    out = subprocess.run(["git", "show", f"{revision}:{path.as_posix()}"], capture_output=True)
    if out.returncode != 0:
        return set()
    with gzip.open(io.BytesIO(out.stdout), "rt", encoding="utf-8") as fh:
        return {_identity(LeaderboardRow.from_dict(json.loads(line))) for line in fh if line.strip()}


def mark(folder: Path, tuners: set[str], version: int, before: str) -> dict[str, tuple[int, int]]:
    """{file: (rows marked, rows left stale)} after rewriting ``folder``'s files."""
    report = {}
    for path in sorted(folder.glob(f"*{SUFFIX}")):
        got = read_cells_file(path)
        if got.problems:
            raise SystemExit(f"{path}: {got.problems[0]}")
        old = committed_at(before, path)
        todo = [r for r in got.rows if r.tuner in tuners and r.tuner_version < version]
        marked = [replace(r, tuner_version=version) for r in todo if _identity(r) not in old]
        if marked:
            _, left = write_cells(marked, folder, group=lambda r, name=path.name: name[: -len(SUFFIX)])
            if left:
                raise SystemExit(left[0])
        report[path.name] = (len(marked), len(todo) - len(marked))
    return report


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tuners", required=True, help="comma-separated tuner names")
    p.add_argument("--version", type=int, required=True)
    p.add_argument("--before", required=True, help="the last commit of the old method (e.g. fb4c85d^)")
    p.add_argument("--cells", default=str(CELLS))
    a = p.parse_args(argv)
    for name, (marked, stale) in mark(Path(a.cells), set(a.tuners.split(",")), a.version, a.before).items():
        print(f"{name}: {marked} row(s) marked version {a.version}, {stale} left stale")
    return 0


if __name__ == "__main__":
    sys.exit(main())
