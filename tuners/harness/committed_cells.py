"""Finished cells as text the repository can carry: one gzip-compressed JSON-lines file per problem.

A long grid lands in pieces: a run on one machine exports its finished cells
(:func:`write_cells`), they are committed (``docs/results/study/cells/``), and a
run on a fresh clone imports them into its store before it starts
(:func:`read_cells`), so that it runs only the missing cells. Each line is one
:class:`~tuners.harness.rows.LeaderboardRow` as JSON; a file holds one problem's
rows sorted by cell key, and is written deterministically (gzip without a time
stamp) and atomically (a temporary file renamed over the old one).

Reading is strict but loses nothing: a line that is torn (not JSON, or not a
row), names a method the caller does not know, or is not a cell of the caller's
grid (another preset, an older grid) is reported with its file and line number
and left out; the good rows are kept. Writing merges: the rows already in a file
stay, new ones are added, and a file with a bad line is not rewritten at all
(the caller is told), so a committed file is never overwritten with less. The one
row a merge drops is a stale one: a row of an older method version
(:attr:`tuners.contract.base.Tuner.version`) whose cell a row of the newer version
now holds (:func:`newest_versions`). The one
thing a committed file holds to less precision is the wall-clock time of each
evaluation (:func:`committed_form`, four significant digits): measured seconds.
"""

from __future__ import annotations

import gzip
import json
import os
import tempfile
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

from tuners.harness.rows import LeaderboardRow, tuner_version_of

__all__ = [
    "CellsRead",
    "read_cells",
    "read_cells_file",
    "write_cells",
    "newest_versions",
    "committed_form",
    "SUFFIX",
    "SECONDS_DIGITS",
]

SUFFIX = ".jsonl.gz"


@dataclass
class CellsRead:
    """What :func:`read_cells` found: the good rows, and a message per bad line (``file:line: why``)."""

    rows: list[LeaderboardRow] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    bad_files: set[Path] = field(default_factory=set)
    #: rows of a cell of the grid run by an older method version (stale: the grid runs them again, and the merge
    #: of their re-runs replaces them); not problems
    stale: list[LeaderboardRow] = field(default_factory=list)


def _open_lines(path: Path) -> list[str]:
    opener = gzip.open if path.name.endswith(".gz") else open
    try:
        with opener(path, "rt", encoding="utf-8") as fh:
            return fh.read().splitlines()
    except (OSError, EOFError, UnicodeDecodeError) as exc:  # a torn gzip stream, say
        lines = []
        try:  # keep what decodes before the tear
            with opener(path, "rt", encoding="utf-8", errors="replace") as fh:
                for line in fh:
                    lines.append(line.rstrip("\n"))
        except (OSError, EOFError):
            pass
        lines.append(f"\x00torn: {exc}")
        return lines


def read_cells_file(
    path: Path, known_methods: Iterable[str] | None = None, valid_keys: set[str] | None = None
) -> CellsRead:
    """The rows of one file (module docstring); ``valid_keys`` None accepts any cell."""
    out = CellsRead()
    methods = None if known_methods is None else set(known_methods)
    for number, line in enumerate(_open_lines(path), start=1):
        if not line.strip():
            continue
        where = f"{path}:{number}"
        if line.startswith("\x00torn: "):
            out.problems.append(f"{where}: the file is torn ({line[7:]}); the lines before it are kept")
            out.bad_files.add(path)
            continue
        try:
            row = LeaderboardRow.from_dict(json.loads(line))
        except (ValueError, TypeError, KeyError) as exc:
            out.problems.append(f"{where}: not a result row ({type(exc).__name__}: {str(exc)[:80]})")
            out.bad_files.add(path)
            continue
        if methods is not None and row.tuner not in methods:
            out.problems.append(f"{where}: unknown method {row.tuner!r} (known: {', '.join(sorted(methods))})")
            out.bad_files.add(path)
            continue
        if valid_keys is not None and row.key not in valid_keys:
            if replace(row, tuner_version=tuner_version_of(row.tuner)).key in valid_keys:
                out.stale.append(row)
                continue
            out.problems.append(
                f"{where}: {row.tuner} on {row.task}, seed {row.seed}, {row.budget:,} episodes is not a cell of "
                "this grid (another preset, other settings or an older problem version)"
            )
            out.bad_files.add(path)
            continue
        out.rows.append(row)
    return out


def read_cells(
    folder: str | os.PathLike, known_methods: Iterable[str] | None = None, valid_keys: set[str] | None = None
) -> CellsRead:
    """The rows of every ``*.jsonl.gz`` file of a folder of committed cells (``docs/results/study/cells``, say).

    Parameters
    ----------
    folder : str or path-like
        The folder; one that does not exist holds no rows.
    known_methods : iterable of str, optional
        Keep only rows of these tuners (the others are named as problems).
    valid_keys : set of str, optional
        Keep only rows of these cell keys (a grid's); rows of an older method version of a valid cell are
        ``stale``, not problems.

    Returns
    -------
    CellsRead
        ``rows`` (each cell once), ``problems`` (``file:line: why``, one a bad line), ``bad_files`` and ``stale``.

    Raises
    ------
    NotADirectoryError
        When ``folder`` is a file.
    """
    out = CellsRead()
    folder = Path(folder)
    if not folder.exists():
        return out
    if not folder.is_dir():
        raise NotADirectoryError(f"{folder} is not a folder of cells files")
    seen: set[str] = set()
    for path in sorted(folder.glob(f"*{SUFFIX}")):
        got = read_cells_file(path, known_methods, valid_keys)
        out.rows += [r for r in got.rows if not (r.key in seen or seen.add(r.key))]
        out.problems += got.problems
        out.bad_files |= got.bad_files
        out.stale += got.stale
    return out


#: Significant digits kept of the per-evaluation wall-clock times (``extra.history_seconds``) in a committed
#: file: about 60 % of its compressed size at full precision, and seconds measured on a shared machine carry no
#: more than two or three digits (each value moves by at most 5e-5 relative).
SECONDS_DIGITS = 4


def committed_form(row: LeaderboardRow) -> LeaderboardRow:
    """The row as a committed file holds it: everything as it is, the evaluation times to
    :data:`SECONDS_DIGITS` significant digits."""
    seconds = row.extra.get("history_seconds")
    if not seconds:
        return row
    rounded = [float(f"{v:.{SECONDS_DIGITS}g}") for v in seconds]
    return replace(row, extra={**row.extra, "history_seconds": rounded})


def _write_atomic(path: Path, rows: list[LeaderboardRow]) -> None:
    ordered = sorted(rows, key=lambda r: r.key)
    data = "".join(committed_form(r).to_json() + "\n" for r in ordered).encode()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as raw, gzip.GzipFile(filename="", fileobj=raw, mode="wb", mtime=0) as gz:
            gz.write(data)
        os.chmod(tmp, 0o644)  # mkstemp's 0600 is not what a file of the repository should have
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_cells(
    rows: Iterable[LeaderboardRow], folder: str | os.PathLike, group: Callable[[LeaderboardRow], str] = lambda r: r.task
) -> tuple[dict[str, int], list[str]]:
    """Merge ``rows`` into ``folder/<group>.jsonl.gz``: ({file name: rows now in it}, messages of files left alone)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    by: dict[str, list[LeaderboardRow]] = defaultdict(list)
    for r in rows:
        by[group(r)].append(r)
    written, left = {}, []
    for name, new in sorted(by.items()):
        path = folder / f"{name}{SUFFIX}"
        old = read_cells_file(path) if path.exists() else CellsRead()
        if old.problems:
            left.append(f"{path} not rewritten: it has {len(old.problems)} bad line(s), first {old.problems[0]}")
            continue
        merged = {r.key: r for r in old.rows}
        for r in new:
            merged.setdefault(r.key, r)  # a committed row is never replaced by a row of the same key
        kept = newest_versions(merged.values())
        if {r.key for r in kept} == {r.key for r in old.rows} and path.exists():
            written[path.name] = len(kept)
            continue
        _write_atomic(path, kept)
        written[path.name] = len(kept)
    return written, left


def newest_versions(rows: Iterable[LeaderboardRow]) -> list[LeaderboardRow]:
    """The rows less those a row of a newer method version of the same cell supersedes
    (:attr:`~tuners.harness.rows.LeaderboardRow.cell`): a stale row is replaced once its re-run is stored, not
    before, so nothing is lost in between (and git keeps every version)."""
    rows = list(rows)
    newest: dict[str, int] = {}
    for r in rows:
        newest[r.cell] = max(newest.get(r.cell, r.tuner_version), r.tuner_version)
    return [r for r in rows if r.tuner_version == newest[r.cell]]
