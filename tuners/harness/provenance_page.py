"""``provenance.md``: where the rows of a result came from, written beside its report by every experiment.

The driver (:func:`tuners.harness.experiment.run_experiment`) writes it after the report, from the stored rows
(every row records its code and machine: :mod:`tuners.harness.provenance`), so a result's page says which
revisions, which machines and which package versions made it, when its cells finished, and the command that
wrote it last. A row stored before rows recorded provenance counts as "unknown".
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Iterable
from pathlib import Path

from tuners.harness.rows import LeaderboardRow
from wmr_gym.atomic import atomic_write

__all__ = ["PAGE", "provenance_page", "write_provenance_page"]

#: The page's name in an experiment's ``--out`` folder.
PAGE = "provenance.md"
UNKNOWN = "unknown"


def _revision(row: LeaderboardRow) -> str:
    prov = row.provenance or {}
    rev = prov.get("git_revision")
    if not rev:
        version = (prov.get("packages") or {}).get("wmrtrack")
        return f"package {version}" if version else UNKNOWN
    return rev[:10] + ("+dirty" if prov.get("git_dirty") else "")


def _machine(row: LeaderboardRow) -> str:
    machine = (row.provenance or {}).get("machine") or {}
    if not machine:
        return UNKNOWN
    flags = ",".join(machine.get("cpu_flags") or []) or "-"
    return f"{machine.get('cpu_model') or machine.get('processor')}, {machine.get('cpus')} CPUs (numeric flags {flags})"


def _software(row: LeaderboardRow) -> str:
    prov = row.provenance or {}
    if not prov:
        return UNKNOWN
    packages = prov.get("packages") or {}
    named = ", ".join(f"{k} {v}" for k, v in sorted(packages.items()) if v)
    return f"Python {prov.get('python')}, {named}, backend {prov.get('backend')}"


def _day(stamp: float) -> str:
    return time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(stamp))


def _table(title: str, counts: Counter) -> list[str]:
    lines = [f"| {title} | rows |", "|---|---:|"]
    lines += [f"| {name} | {n} |" for name, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))]
    return [*lines, ""]


def provenance_page(
    rows: Iterable[LeaderboardRow], command: str | None = None, *, note: str | None = None, made_by: str = "Written by"
) -> str:
    """The page's text: rows per revision, per machine and per software stack, when they finished, the command
    (introduced by ``made_by``), after an optional ``note``."""
    rows = list(rows)
    lines = ["# Provenance", ""] + ([note, ""] if note else [])
    if command:
        lines += [made_by, "", "```bash", command, "```", ""]
    if not rows:
        return "\n".join([*lines, "No rows are stored yet.", ""])
    finished = sorted(r.finished_at for r in rows)
    lines += [f"{len(rows)} rows, finished from {_day(finished[0])} to {_day(finished[-1])}.", ""]
    lines += _table("code revision", Counter(map(_revision, rows)))
    lines += _table("machine", Counter(map(_machine, rows)))
    lines += _table("software", Counter(map(_software, rows)))
    return "\n".join(lines)


def write_provenance_page(rows: Iterable[LeaderboardRow], out: str | Path, command: str | None = None) -> Path:
    """Write :func:`provenance_page` to ``out/provenance.md`` (atomically); its path."""
    path = Path(out) / PAGE
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, provenance_page(rows, command))
    return path
