"""Two processes writing one results store at once; is the file whole afterwards?

    python tools/store_stress.py --journal wal --seconds 120      # SQLite < 3.51.3: corrupt here in 5 of 6 runs
    python tools/store_stress.py --journal delete --seconds 120   # the rollback journal: whole

A thin layer over :func:`tuners.harness.store_stress.stress` (its docstring says what the two processes
do). Exit 0 when the store is whole, 1 when SQLite finds it corrupt.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tuners.harness.store import JOURNAL_MODES  # noqa: E402
from tuners.harness.store_stress import stress  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--journal", choices=JOURNAL_MODES, default="auto")
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--rows", type=int, default=3000, help="synthetic rows in the store before the two start")
    p.add_argument("--dir", type=Path, help="where the store goes (default: a new temporary directory)")
    args = p.parse_args(argv)
    directory = args.dir or Path(tempfile.mkdtemp(prefix="store-stress-"))
    directory.mkdir(parents=True, exist_ok=True)
    got = stress(directory, journal=args.journal, seconds=args.seconds, rows=args.rows)
    print(f"SQLite {got.sqlite_version}, journal {got.journal}, {args.seconds:g} s, store {directory}")
    for role in got.writes:
        print(f"  {role}: {got.writes[role]:,} writes, {got.errors[role]:,} errors")
    print(f"  integrity_check: {got.integrity}")
    return 0 if got.whole else 1


if __name__ == "__main__":
    raise SystemExit(main())
