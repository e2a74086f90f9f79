"""Score a run recorded on a robot against its gains file's reference, with the simulator's cost.

``wmrtrack score RUN --gains GAINS [--odom-topic T] [--json]``. RUN is a rosbag2 folder (its ``nav_msgs/Odometry``
topic, and ``/wheel_efforts`` when it has one) or a CSV with the columns ``t,x,y,theta`` (s, m, m, rad).

The reference is the gains file's, sampled every ``dt`` from 0 as the simulator samples it. A robot's clock does
not start at the reference's 0, and a recording often starts before the tracker does, so the run is
**aligned** on the tracker's start: the first stamp of ``/reference_pose`` when the run records it (the node
publishes the reference it tracks from its first period, and ``tune``'s bags carry it), else the last of the
run's leading samples at rest (the pose within 1 mm and 1 mrad of the first, the recorded speeds within 1 mm/s
and 1 mrad/s) before the robot first moves; ``--start S`` sets it. A
best-fit alignment would absorb the tracker's lag into the score, so none is made. At each reference sample the
run's pose is interpolated (the heading unwrapped); a sample after the run's last stamp takes the last pose, so
a run cut short pays for it. Then, as in the simulator (:mod:`wmr_gym.cost`): the MSE of [e_x, e_y, e_theta]
over the samples, the RMS position error sqrt(MSE e_x + MSE e_y), and the cost, the MSE weighted by the gains
file's weights plus its effort weight times the mean |u|^2 / 4 of the model's input (``/control_input``,
[F_L, F_R, tau_L, tau_R], which ``tune``'s bags carry; else the wheel efforts alone). A run covering under 90 %
of the reference is refused, naming what it covers.

On a bag that ``wmrtrack tune`` wrote the start is 0 and every stamp a sample, so the figures are the
report's to 1e-9.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from wmr_gym.runtime.gains_file import problem_of, read_gains
from wmr_gym.simulator import reference_samples, sample_times
from wmr_gym.tracking_errors import world_errors

__all__ = [
    "MIN_COVERAGE",
    "REST_TOLERANCE",
    "Run",
    "RunScore",
    "read_run",
    "resample_poses",
    "run_start",
    "score_run",
    "score_trace",
    "main",
]

#: The least share of the reference's samples a run must cover.
MIN_COVERAGE = 0.9
#: A robot within this of its first pose (m, rad) and speed (m/s, rad/s) is at rest.
REST_TOLERANCE = 1e-3


@dataclass(frozen=True)
class RunScore:
    """A recorded run's figures: the simulator's cost and RMS position error, and how it was aligned."""

    rms_position_error_m: float
    cost: float
    mse: tuple[float, float, float]
    peak_wheel_effort_Nm: float | None
    start_s: float
    coverage: float
    samples: int


@dataclass(frozen=True)
class Run:
    """A recorded run: stamps (n,), poses (n, 3); body speeds (n, 2), wheel efforts (m, 2) and the model's whole
    input [F_L, F_R, tau_L, tau_R] (m, 4) when recorded."""

    stamps: np.ndarray
    poses: np.ndarray
    speeds: np.ndarray | None = None
    efforts: np.ndarray | None = None
    inputs: np.ndarray | None = None
    reference_start: float | None = None


def read_run(path: str | Path, odom_topic: str = "/odom") -> Run:
    """The :class:`Run` of a rosbag2 folder or a ``t,x,y,theta`` CSV (module docstring)."""
    path = Path(path)
    if path.is_dir():
        from wmr_gym.ros.bag import first_stamp, read_efforts, read_odometry

        stamps, poses, speeds = read_odometry(path, odom_topic, twist=True)
        efforts, inputs = read_efforts(path), read_efforts(path, "/control_input", 4)
        return Run(
            stamps,
            poses,
            speeds,
            None if efforts is None else efforts[1],
            None if inputs is None else inputs[1],
            first_stamp(path),
        )
    if not path.is_file():
        raise ValueError(f"{path}: no such run (a rosbag2 folder or a CSV t,x,y,theta)")
    return Run(*_read_csv(path))


def _read_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    from wmr_gym.input_files import read_text

    lines = [ln for ln in read_text(path, "run").splitlines() if ln.strip()]
    head = [c.strip() for c in lines[0].split(",")] if lines else []
    if head != ["t", "x", "y", "theta"]:
        raise ValueError(f"{path}: a run CSV needs the header t,x,y,theta, got {','.join(head) or 'an empty file'}")
    try:
        data = np.array([[float(c) for c in ln.split(",")] for ln in lines[1:]], dtype=float).reshape(-1, 4)
    except ValueError as exc:
        raise ValueError(f"{path}: a row is not 4 numbers ({exc})") from None
    if not np.all(np.isfinite(data)):
        raise ValueError(
            f"{path}: the run holds a value that is not finite (row {np.argmax(~np.isfinite(data).all(1)) + 2})"
        )
    return data[:, 0], data[:, 1:]


def resample_poses(stamps: np.ndarray, poses: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Poses (n, 3) at ``stamps`` interpolated at ``times`` (m,), the heading unwrapped; past either end, the pose
    at that end."""
    theta = np.unwrap(poses[:, 2])
    return np.stack([np.interp(times, stamps, poses[:, 0]), np.interp(times, stamps, poses[:, 1]),
                     np.interp(times, stamps, theta)], axis=1)  # fmt: skip


def run_start(run: Run) -> float:
    """The run's time of the reference's 0: when the tracker started (module docstring).

    With ``/reference_pose`` recorded (the node publishes the tracker's reference from its first period, as
    ``tune``'s bags carry it), its first stamp. Without it, the last of the leading samples at rest: the pose
    within :data:`REST_TOLERANCE` m or rad of the first and, when recorded, |V| and |omega| within it too (a
    robot starting from rest creeps under that for a few periods, so this start can be late by them).
    ValueError when the robot never moves.
    """
    if run.reference_start is not None:
        return float(run.reference_start)
    stamps, poses = run.stamps, run.poses
    d = poses - poses[0]
    turn = np.abs((d[:, 2] + np.pi) % (2.0 * np.pi) - np.pi)
    moved = (np.hypot(d[:, 0], d[:, 1]) > REST_TOLERANCE) | (turn > REST_TOLERANCE)
    if run.speeds is not None:
        moved |= np.abs(run.speeds).max(axis=1) > REST_TOLERANCE
    if not moved.any():
        raise ValueError("the robot never moves in this run: nothing to score")
    return float(stamps[max(int(np.argmax(moved)) - 1, 0)])


def score_trace(stamps, poses, refs: np.ndarray, dt: float, weights, *, start: float, effort=None, inputs=None,
                effort_weight: float = 0.0) -> RunScore:  # fmt: skip
    """The score of poses (n, 3) at ``stamps`` (n,) against reference samples ``refs`` (T, 5) every ``dt``, the
    reference's 0 at the run's time ``start`` (s); the effort term from ``inputs`` (m, 4), else ``effort``
    (m, 2, the torques alone)."""
    stamps, poses = np.asarray(stamps, dtype=float), np.asarray(poses, dtype=float).reshape(-1, 3)
    if stamps.size < 2 or np.any(np.diff(stamps) <= 0):
        raise ValueError("a run needs two poses or more with rising stamps")
    times = start + np.arange(refs.shape[0]) * dt
    coverage = float(np.mean((times >= stamps[0] - 1e-9) & (times <= stamps[-1] + 1e-9)))
    if coverage < MIN_COVERAGE:
        raise ValueError(
            f"the run covers {coverage:.0%} of the reference ({max(0.0, stamps[-1] - start):.2f} s of its "
            f"{refs.shape[0] * dt:.2f} s from the start at {start:.3f} s); a run must cover {MIN_COVERAGE:.0%} of it"
        )
    err = world_errors(refs, resample_poses(stamps, poses, times))
    mse = np.mean(err * err, axis=0)
    cost = float(mse @ np.asarray(weights, dtype=float))
    peak = None if effort is None or not len(effort) else float(np.abs(np.asarray(effort, dtype=float)).max())
    use = inputs if inputs is not None and len(inputs) else effort
    if use is not None and len(use):
        e = np.asarray(use, dtype=float)
        cost += float(effort_weight) * float(np.mean((e * e).sum(axis=1)) / 4.0)
    return RunScore(
        rms_position_error_m=float(np.sqrt(mse[0] + mse[1])),
        cost=cost,
        mse=tuple(map(float, mse)),
        peak_wheel_effort_Nm=peak,
        start_s=float(start),
        coverage=coverage,
        samples=int(refs.shape[0]),
    )


def score_run(run: str | Path, gains: str | Path, *, odom_topic: str = "/odom", start: float | None = None) -> RunScore:
    """The :class:`RunScore` of a recorded run (module docstring) against ``gains``'s reference.

    Parameters
    ----------
    run : str or Path
        A rosbag2 folder or a CSV ``t,x,y,theta``.
    gains : str or Path
        The gains file the run used.
    odom_topic : str
        The bag's ``nav_msgs/Odometry`` topic.
    start : float, optional
        The run's time (s) of the reference's 0 (None: :func:`run_start`).

    Returns
    -------
    RunScore

    Raises
    ------
    ValueError
        For a run that covers under 90 % of the reference, a bag without the topic or with another type on it,
        a CSV without the header ``t,x,y,theta``, or a robot that never moves.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> from wmr_gym.atomic import atomic_write
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> rows = ["t,x,y,theta"] + [f"{t},{0.1 * t},0,0" for t in np.arange(0, 30, 0.02)]
    >>> _ = atomic_write(folder / "run.csv", chr(10).join(rows))
    >>> s = score_run(folder / "run.csv", "examples/output/lqr_fopid/gains.yaml")
    >>> s.coverage, s.rms_position_error_m > 0
    (1.0, True)
    """
    problem = problem_of(read_gains(gains))
    dt = float(problem.sim.dt)
    n = sample_times(float(problem.task.duration), dt).size
    refs = reference_samples(problem.task, dt, n)
    rec = read_run(run, odom_topic)
    at = run_start(rec) if start is None else float(start)
    return score_trace(rec.stamps, rec.poses, refs, dt, problem.sim.mse_weights, start=at, effort=rec.efforts,
                       inputs=rec.inputs, effort_weight=problem.sim.effort_weight)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wmrtrack score", description=__doc__.split("\n\n")[0])
    p.add_argument("run", help="a rosbag2 folder or a CSV t,x,y,theta")
    p.add_argument("--gains", required=True, help="the gains.yaml the run used")
    p.add_argument("--odom-topic", default="/odom", help="the bag's nav_msgs/Odometry topic")
    p.add_argument(
        "--start",
        type=float,
        default=None,
        metavar="S",
        help="the run's time (s) of the reference's 0 (default: the last sample at rest before it moves)",
    )
    p.add_argument("--json", action="store_true", help="one JSON line instead of text")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        s = score_run(args.run, args.gains, odom_topic=args.odom_topic, start=args.start)
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(asdict(s)))
        return 0
    peak = "n/a (no efforts recorded)" if s.peak_wheel_effort_Nm is None else f"{s.peak_wheel_effort_Nm:.4g} N m"
    print(f"RMS position error {100 * s.rms_position_error_m:.3f} cm, cost {s.cost:.6g}, peak wheel effort {peak}")
    print(f"the reference's 0 at the run's {s.start_s:.3f} s, covering {s.coverage:.1%} of its {s.samples} samples")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
