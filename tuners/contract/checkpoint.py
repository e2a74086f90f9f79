"""Checkpoints of a tuner's run as JSON data: what was told, replayed on restore (see :mod:`tuners.contract.session`).

A state dict holds the tuner's name and options (seed included), the bounds,
the budget, the warm start, and every told batch (rows and costs). Restoring
starts the same run and replays the batches: the algorithm's asks must equal the
recorded rows bit for bit, so a checkpoint restored in another process (or on
another machine with the same code) ends exactly where an uninterrupted run
would. A checkpoint of another tuner, other options, another format version or
code that asks differently is refused with a message.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from tuners.contract.serial import jsonable

__all__ = ["FORMAT", "VERSION", "state_dict", "load_state_dict", "save", "load"]

FORMAT = "wmrtrack-tuner-checkpoint"
VERSION = 1


def _floats(rows) -> np.ndarray:
    return np.array([[float(v) for v in r] for r in rows], dtype=float) if len(rows) else np.zeros((0, 0))


def state_dict(tuner, session) -> dict[str, Any]:
    """The run of ``tuner`` so far (its :class:`~tuners.contract.session.Session`) as JSON-serialisable data."""
    return jsonable(
        {
            "format": FORMAT,
            "version": VERSION,
            "tuner": tuner.name,
            "options": tuner.get_options(),
            "bounds": session.bounds,
            "budget": session.counter.budget,
            "x0": session.f.x0,
            "told": [{"x": x, "cost": c} for x, c in zip(session.log_x, session.log_cost, strict=True)],
            "evaluations": int(sum(len(c) for c in session.log_cost)),  # told so far (not the pending ask)
            "done": session.finished,
        }
    )


def load_state_dict(tuner, state: dict[str, Any], *, objective=None, progress=None) -> None:
    """Restore ``state`` into ``tuner`` (made with the same name and options) by replaying its tells."""
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise ValueError(f"not a tuner checkpoint (no 'format': {FORMAT!r})")
    if state.get("version") != VERSION:
        raise ValueError(f"checkpoint format version {state.get('version')!r}; this version reads {VERSION}")
    if state.get("tuner") != tuner.name:
        raise ValueError(f"a checkpoint of tuner {state.get('tuner')!r} cannot be loaded into tuner {tuner.name!r}")
    ours = json.loads(json.dumps(jsonable(tuner.get_options())))
    if state.get("options") != ours:
        diff = sorted(k for k in set(ours) | set(state.get("options", {})) if ours.get(k) != state["options"].get(k))
        raise ValueError(f"the checkpoint's options differ from this tuner's in {diff}; make the tuner with them")
    x0 = None if state.get("x0") is None else _floats(state["x0"])
    tuner.start(_floats(state["bounds"]), int(state["budget"]), x0=x0, objective=objective, progress=progress)
    for i, batch in enumerate(state.get("told", [])):
        x, cost = _floats(batch["x"]), np.array([float(c) for c in batch["cost"]], dtype=float)
        if tuner.done:
            raise ValueError(f"the checkpoint does not replay: the run ended before told batch {i}")
        asked = tuner.ask()
        if asked.shape != x.shape or not np.array_equal(asked, x):
            tuner.close()
            raise ValueError(
                f"the checkpoint does not replay: batch {i} asked other points than recorded "
                "(saved by another version of the tuner's code?)"
            )
        tuner.tell(asked, cost)


def save(tuner, path: str | os.PathLike) -> Path:
    """Write a tuner's state to a JSON file, whole or not at all.

    Parameters
    ----------
    tuner : Tuner
        A started tuner (:meth:`~tuners.Tuner.start`): its told batches are the state.
    path : str or path-like
        The file; its folder is made. A temporary file beside it is written, synced and renamed over it, and
        removed if the write fails.

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(json.dumps(tuner.state_dict()))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def load(tuner, path: str | os.PathLike, **kwargs) -> None:
    """Restore a tuner from a checkpoint file, by replaying its told batches from the tuner's seed.

    Parameters
    ----------
    tuner : Tuner
        A new tuner made with the checkpoint's name, seed and options.
    path : str or path-like
        A file :func:`save` wrote.
    **kwargs
        ``objective`` (a known objective, for the RL tuners' native path) and ``progress``.

    Raises
    ------
    ValueError
        For a file that is not a checkpoint, of another format version, tuner or options, or whose replayed asks
        differ from the recorded ones (a checkpoint of other code).
    """
    tuner.load_state_dict(json.loads(Path(path).read_text(encoding="utf-8")), **kwargs)
