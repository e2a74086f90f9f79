"""Write ``provenance.md`` for a committed result from its committed rows, without running anything.

An experiment's command writes ``provenance.md`` beside its report (:mod:`tuners.harness.provenance_page`). For a
result committed before the command did, this writes the same page from the rows under ``docs/results/``:
every row records the code and machine that made it. ``--command`` names the command that made the rows.

    python tools/provenance_from_committed.py docs/results/which --command "python -m tuners.which ..."
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tuners.harness.committed_cells import read_cells_file
from tuners.harness.provenance_page import PAGE, provenance_page
from wmr_gym.atomic import atomic_write


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path, help="a result's folder: its *.jsonl.gz rows are read, recursively")
    parser.add_argument("--command", required=True, help="the command that made the rows")
    args = parser.parse_args(argv)
    files = sorted(args.folder.rglob("*.jsonl.gz"))
    if not files:
        parser.error(f"no *.jsonl.gz rows under {args.folder}")
    rows, problems = [], []
    for path in files:
        read = read_cells_file(path)
        rows += read.rows
        problems += read.problems
    if problems:
        parser.error(f"{len(problems)} bad line(s), first {problems[0]}")
    note = f"Rebuilt from the committed rows ({', '.join(str(p.relative_to(args.folder)) for p in files)}) by\n" \
           "`python tools/provenance_from_committed.py`."  # fmt: skip
    atomic_write(args.folder / PAGE, provenance_page(rows, args.command, note=note, made_by="The rows were made by"))
    print(f"{args.folder / PAGE}: {len(rows)} rows")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
