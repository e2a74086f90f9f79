"""A leaderboard row: one finished (tuner, task, seed, budget) cell, and its JSON-lines form.

The runs' store is SQLite (:mod:`tuners.harness.store`: crash- and concurrency-safe).
:class:`LeaderboardStore` reads and writes the JSON-lines form, the store format
of earlier versions and an export format (``--export jsonl``): one JSON object
per line, so files from several machines concatenate (``cat a.jsonl b.jsonl``);
a torn line (from a crash mid-write) is skipped on reading and counted by
:meth:`LeaderboardStore.unreadable_lines`.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tuners.contract.serial import jsonable

__all__ = ["fingerprint", "LeaderboardRow", "LeaderboardStore", "cell_key", "jsonable"]

SCHEMA = 1


def cell_key(
    tuner: str, task: str, seed: int, budget: int, options: dict | None = None, problem_version: int | None = None
) -> str:
    """Identity of a cell: tuner label, task, seed, budget, options (tuner options, population, the problem's
    settings such as ``dt``) and the problem's version (:data:`wmr_gym.PROBLEM_VERSION`, the current one by
    default). A resumed run skips the cells whose key is stored; the store refuses a second row for a key."""
    from wmr_gym import PROBLEM_VERSION

    opts = json.dumps(jsonable(options or {}), sort_keys=True)
    return f"{tuner}|{task}|{seed}|{budget}|{opts}|v{PROBLEM_VERSION if problem_version is None else problem_version}"


def _problem_version() -> int:
    from wmr_gym import PROBLEM_VERSION

    return PROBLEM_VERSION


@dataclass
class LeaderboardRow:
    """One finished cell.

    ``mse`` is the MSE triple [e_x, e_y, e_theta] (m^2, m^2, rad^2) of ``best_gains``;
    ``history`` the best cost so far against evaluations, [[evals, cost], ...];
    ``provenance`` the code and machine that produced it (:mod:`tuners.harness.provenance`).
    """

    tuner: str
    task: str
    seed: int
    budget: int
    best_cost: float
    mse: list[float]
    evaluations: int
    wall_time: float
    best_gains: list[float]
    history: list[list[float]]
    options: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    diverged: bool = False
    provenance: dict[str, Any] = field(default_factory=dict)  # see tuners.harness.provenance; empty in old stores
    problem_version: int = field(default_factory=lambda: _problem_version())  # 1 in stores that predate it
    host: str = field(default_factory=platform.node)
    finished_at: float = field(default_factory=time.time)
    schema: int = SCHEMA

    @property
    def key(self) -> str:
        return cell_key(self.tuner, self.task, self.seed, self.budget, self.options, self.problem_version)

    def to_json(self) -> str:
        return json.dumps(jsonable(asdict(self)), sort_keys=True)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LeaderboardRow:
        d = dict(d)
        d["best_cost"] = float(d["best_cost"])
        d["mse"] = [float(v) for v in d["mse"]]
        d["history"] = [[float(a), float(b)] for a, b in d["history"]]
        d.setdefault("problem_version", 1)
        known = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in d.items() if k in known})


class LeaderboardStore:
    """Append-only JSON-lines file of :class:`LeaderboardRow`."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    def append(self, row: LeaderboardRow) -> None:
        """One whole line per row, fsync'ed; a torn tail left by a crash is first ended, so no row is glued to it."""
        line = row.to_json() + "\n"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size:
            with open(self.path, "rb") as fh:
                fh.seek(-1, os.SEEK_END)
                if fh.read(1) != b"\n":
                    line = "\n" + line
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())

    def _read(self) -> tuple[list[LeaderboardRow], int]:
        if not self.path.exists():
            return [], 0
        out, torn = [], 0
        with open(self.path, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                line = line.strip()
                if not line:
                    continue
                try:
                    out.append(LeaderboardRow.from_dict(json.loads(line)))
                except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                    torn += 1  # a torn line from a crash mid-write
        return out, torn

    def rows(self) -> list[LeaderboardRow]:
        return self._read()[0]

    def unreadable_lines(self) -> int:
        """How many non-empty lines are not a row (torn by a crash mid-write, or edited by hand)."""
        return self._read()[1]

    def keys(self) -> set[str]:
        return {r.key for r in self.rows()}

    def extend(self, rows: Iterable[LeaderboardRow]) -> None:
        for r in rows:
            self.append(r)

    def __len__(self) -> int:
        return len(self.rows())


def fingerprint(prov: dict | None) -> str:
    """What identifies the code of a row: package versions, backend and git revision ("unknown" if absent)."""
    if not prov:
        return "unknown (a row without provenance)"
    pk = prov.get("packages", {})
    parts = [f"{k} {pk.get(k)}" for k in sorted(pk)] + [f"backend {prov.get('backend')}"]
    rev = prov.get("git_revision")
    parts.append(f"git {rev[:10]}{'+dirty' if prov.get('git_dirty') else ''}" if rev else "git -")
    return ", ".join(parts)
