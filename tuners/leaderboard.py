"""The common leaderboard: one JSON line per (tuner, task, seed, budget) cell.

The store is append-only JSON lines: each row is serialised first and written with
one ``write`` of a whole line, then flushed and fsync'ed, so an interrupted run
keeps every finished row and never a partial one (a torn last line, from a
crash mid-write, is skipped on reading), and stores from several machines can be
concatenated (``cat a.jsonl b.jsonl > all.jsonl``).
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["LeaderboardRow", "LeaderboardStore", "StoreNotEmpty", "cell_key", "open_store"]

SCHEMA = 1


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def cell_key(tuner: str, task: str, seed: int, budget: int, options: dict | None = None) -> str:
    """Identity of a cell: a resumed run skips the cells whose key is stored."""
    opts = json.dumps(_jsonable(options or {}), sort_keys=True)
    return f"{tuner}|{task}|{seed}|{budget}|{opts}"


@dataclass
class LeaderboardRow:
    """One finished cell.

    ``mse`` is the MSE triple [e_x, e_y, e_theta] (m^2, m^2, rad^2) of ``best_gains``;
    ``history`` the best cost so far against evaluations, [[evals, cost], ...];
    ``provenance`` the code and machine that produced it (:mod:`tuners.provenance`).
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
    provenance: dict[str, Any] = field(default_factory=dict)  # see tuners.provenance; empty in old stores
    host: str = field(default_factory=platform.node)
    finished_at: float = field(default_factory=time.time)
    schema: int = SCHEMA

    @property
    def key(self) -> str:
        return cell_key(self.tuner, self.task, self.seed, self.budget, self.options)

    def to_json(self) -> str:
        return json.dumps(_jsonable(asdict(self)), sort_keys=True)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LeaderboardRow:
        d = dict(d)
        d["best_cost"] = float(d["best_cost"])
        d["mse"] = [float(v) for v in d["mse"]]
        d["history"] = [[float(a), float(b)] for a, b in d["history"]]
        known = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in d.items() if k in known})


class LeaderboardStore:
    """Append-only JSON-lines file of :class:`LeaderboardRow`."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    def append(self, row: LeaderboardRow) -> None:
        line = row.to_json() + "\n"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())

    def rows(self) -> list[LeaderboardRow]:
        if not self.path.exists():
            return []
        out = []
        with open(self.path, encoding="utf-8") as fh:
            for line in fh:
                line = line.strip()
                if not line:
                    continue
                try:
                    out.append(LeaderboardRow.from_dict(json.loads(line)))
                except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                    continue  # a torn line from a crash mid-write
        return out

    def keys(self) -> set[str]:
        return {r.key for r in self.rows()}

    def extend(self, rows: Iterable[LeaderboardRow]) -> None:
        for r in rows:
            self.append(r)

    def __len__(self) -> int:
        return len(self.rows())


class StoreNotEmpty(RuntimeError):
    """A store already holds rows and the caller asked neither to resume nor to start fresh."""


def open_store(path: str | os.PathLike, *, resume: bool, fresh: bool) -> tuple[LeaderboardStore, set[str]]:
    """Open the store of a run: (store, keys of the finished cells).

    ``fresh`` discards an existing store; ``resume`` continues it; with neither, a
    store that already holds rows raises :class:`StoreNotEmpty` (so that two
    experiments never mix in one file by accident).
    """
    if resume and fresh:
        raise ValueError("resume and fresh exclude each other")
    store = LeaderboardStore(path)
    store.path.parent.mkdir(parents=True, exist_ok=True)
    if fresh and store.path.exists():
        store.path.unlink()
    done = store.keys()
    if done and not resume:
        raise StoreNotEmpty(
            f"{store.path} already holds {len(done)} rows; pass --resume to continue it or --fresh to start over"
        )
    return store, done
