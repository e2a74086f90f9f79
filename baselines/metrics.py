"""What the reproduction report measures on a recorded run, and the CSV tables it writes."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from baselines.paper import SETTLE_TOL
from wmr_gym.atomic import atomic_open

__all__ = ["trace_metrics", "write_csv"]


def trace_metrics(result, task) -> dict:
    """Peak errors, start-up settle time, peaks of the inputs, from a recorded run (``record=True``)."""
    tr = result.traces
    t, err = tr.t, tr.errors[0]
    pos = np.hypot(err[:, 0], err[:, 1])
    segments = getattr(task, "segment_starts", None)
    window_end = float(segments[1]) if segments is not None and len(segments) > 1 else float(task.duration)
    inside = t < window_end
    over = np.flatnonzero(inside & (pos > SETTLE_TOL))
    settle = (
        float(t[over[-1] + 1]) if over.size and over[-1] + 1 < inside.sum() else (0.0 if not over.size else math.inf)
    )
    startup = t < min(window_end, 3.0)
    return {
        "max_abs_ex": float(np.abs(err[:, 0]).max()),
        "max_abs_ey": float(np.abs(err[:, 1]).max()),
        "max_abs_etheta": float(np.abs(err[:, 2]).max()),
        "startup_max_ex": float(np.abs(err[startup, 0]).max()),
        "startup_max_ey": float(np.abs(err[startup, 1]).max()),
        "startup_max_etheta": float(np.abs(err[startup, 2]).max()),
        "settle_time": settle,
        "peak_torque": float(result.peak_torque[0]),
        "median_torque": float(np.median(np.abs(tr.torques[0]))),
        "ex_range_after_2s": (float(err[t > 2, 0].min()), float(err[t > 2, 0].max())),
        "ey_range_after_2s": (float(err[t > 2, 1].min()), float(err[t > 2, 1].max())),
    }


def write_csv(path: Path, header: list[str], rows: list[list]) -> None:
    """A CSV file of a header and rows."""
    with atomic_open(path) as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
