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
import math
import os
import platform
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tuners.contract.serial import jsonable

__all__ = [
    "CPU_SECONDS",
    "fingerprint",
    "LeaderboardRow",
    "LeaderboardStore",
    "cell_key",
    "jsonable",
    "make_row",
    "SCHEMA",
]

SCHEMA = 2  # 2: the robot's fields (mse, best_gains, diverged) moved into metrics and best_x
#: The key of ``extra`` that holds a row's CPU seconds (:attr:`LeaderboardRow.core_seconds`).
CPU_SECONDS = "cpu_seconds"


def cell_key(
    tuner: str,
    task: str,
    seed: int,
    budget: int,
    options: dict | None = None,
    problem_version: int | None = None,
    tuner_version: int | None = None,
) -> str:
    """Identity of a cell: tuner label, task, seed, budget, options (tuner options, population, the problem's
    settings such as ``dt``), the problem's version (:data:`wmr_gym.PROBLEM_VERSION`, the current one by
    default) and the method's version (:attr:`tuners.contract.base.Tuner.version`, the registered tuner's by
    default; named in the key only above 1, so that the keys of rows stored before methods had versions stand).
    A resumed run skips the cells whose key is stored; the store refuses a second row for a key; a row of an
    older method version has another key, so it is stale: not a cell of the grid, and run again."""
    from wmr_gym import PROBLEM_VERSION

    opts = json.dumps(jsonable(options or {}), sort_keys=True)
    version = PROBLEM_VERSION if problem_version is None else problem_version
    method = tuner_version_of(tuner) if tuner_version is None else int(tuner_version)
    return f"{tuner}|{task}|{seed}|{budget}|{opts}|v{version}" + (f"|m{method}" if method != 1 else "")


def tuner_version_of(name: str) -> int:
    """The current method version of the tuner registered under ``name`` (1 if none is)."""
    from tuners.contract.registry import tuner_version

    return tuner_version(name)


def _problem_version() -> int:
    from wmr_gym import PROBLEM_VERSION

    return PROBLEM_VERSION


@dataclass
class LeaderboardRow:
    """One finished cell: its identity, what the tuner found, and the domain's metrics of the best point.

    Identity: ``tuner``, ``task``, ``seed``, ``budget``, ``options`` and ``problem_version`` (:attr:`key`).
    Result: ``best_cost``, ``evaluations``, ``wall_time``, ``best_x`` (the best point, in the problem's
    own coordinates: physical gains for the robot) and ``history``, the best cost so far against
    evaluations, [[evals, cost], ...]. ``metrics`` is whatever the domain measures of the best point
    (the robot's: ``mse``, the MSE triple [e_x, e_y, e_theta] in m^2, m^2, rad^2, and ``diverged``; a
    BBOB function's: none), ``extra`` what the tuner or the experiment adds, ``provenance`` the code and
    machine that produced it (:mod:`tuners.harness.provenance`). Build one with :func:`make_row`.

    Rows of schema 1 (``mse``, ``best_gains`` and ``diverged`` as fields) are read as they were written;
    :attr:`mse`, :attr:`best_gains` and :attr:`diverged` read the robot's metrics of any row.
    """

    tuner: str
    task: str
    seed: int
    budget: int
    best_cost: float
    evaluations: int
    wall_time: float
    best_x: list[float]
    history: list[list[float]]
    options: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)  # see tuners.harness.provenance; empty in old stores
    problem_version: int = field(default_factory=lambda: _problem_version())  # 1 in stores that predate it
    tuner_version: int = 1  # the method's version (Tuner.version) that produced it; 1 in stores that predate it
    host: str = field(default_factory=platform.node)
    finished_at: float = field(default_factory=time.time)
    schema: int = SCHEMA

    @property
    def key(self) -> str:
        return cell_key(
            self.tuner, self.task, self.seed, self.budget, self.options, self.problem_version, self.tuner_version
        )

    @property
    def cell(self) -> str:
        """The cell this row is a result of, whatever the method version that ran it (:attr:`key` at version 1)."""
        return cell_key(self.tuner, self.task, self.seed, self.budget, self.options, self.problem_version, 1)

    @property
    def core_seconds(self) -> float:
        """The core-seconds the tuning used: its process's CPU seconds (``extra["cpu_seconds"]``, recorded by
        :func:`make_row` since rows carry them), else its wall time (older rows). Wall seconds overstate a run
        on a contended machine (three processes on two cores take about 1.5x as long each)."""
        cpu = self.extra.get(CPU_SECONDS)
        return float(cpu) if cpu is not None else self.wall_time

    @property
    def mse(self) -> list[float]:
        """The robot's MSE triple of the best point ([0, 0, 0] for a row of another domain)."""
        return list(self.metrics.get("mse", [0.0, 0.0, 0.0]))

    @property
    def best_gains(self) -> list[float]:
        """The best point (the robot's gains): :attr:`best_x`."""
        return self.best_x

    @property
    def diverged(self) -> bool:
        """Whether the best point's run diverged (False for a row of another domain)."""
        return bool(self.metrics.get("diverged", False))

    def to_json(self) -> str:
        return json.dumps(jsonable(asdict(self)), sort_keys=True)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LeaderboardRow:
        d = dict(d)
        if int(d.get("schema", 1)) < 2:  # schema 1: the robot's fields at the top
            d["best_x"] = d.pop("best_gains")
            d["metrics"] = {"mse": d.pop("mse"), "diverged": bool(d.pop("diverged", False))}
        d["schema"] = SCHEMA  # the object is in the current layout, and is written so
        d["best_cost"] = float(d["best_cost"])
        d["history"] = [[float(a), float(b)] for a, b in d["history"]]
        d.setdefault("problem_version", 1)
        known = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in d.items() if k in known})


def make_row(
    result,
    *,
    tuner: str,
    task: str,
    seed: int,
    options: dict[str, Any],
    metrics: dict[str, Any] | None = None,
    extra: dict[str, Any] | None = None,
    provenance: dict[str, Any] | None = None,
    algorithm: str | None = None,
    problem_version: int | None = None,
) -> LeaderboardRow:
    """The one constructor of a row: from a tuning result (``best_x``, ``best_cost``, ``evaluations``,
    ``wall_time``, ``budget``, ``history`` as a :class:`~tuners.contract.base.TunerResult` has them),
    the cell's identity, the domain's ``metrics`` and the ``extra`` outcomes (to which the result's CPU
    seconds are added, when it measured them). The row records the method version of ``algorithm``, the
    registered tuner (``tuner`` when it is not a variant's label), and ``problem_version`` (the current
    :data:`wmr_gym.PROBLEM_VERSION` unless the problem says it computes an older one)."""
    cpu = float(getattr(result, "cpu_time", math.nan))
    extra = {**(extra or {}), **({CPU_SECONDS: cpu} if math.isfinite(cpu) else {})}
    history = result.history.tolist() if hasattr(result.history, "tolist") else list(result.history)
    return LeaderboardRow(
        tuner=tuner,
        task=task,
        seed=int(seed),
        budget=int(result.budget),
        best_cost=float(result.best_cost),
        evaluations=int(result.evaluations),
        wall_time=float(result.wall_time),
        best_x=[float(v) for v in result.best_x],
        history=[[float(a), float(b)] for a, b in history],
        options=options,
        metrics=jsonable(metrics or {}),
        extra=extra,
        provenance=provenance or {},
        tuner_version=tuner_version_of(algorithm or tuner),
        problem_version=_problem_version() if problem_version is None else int(problem_version),
    )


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
