"""Reference trajectories from a user's path: points (x, y[, t]) smoothed into a task the controllers can track.

A robot's owner gives a path as waypoints or a CSV file, not as a curve with its
derivatives. :class:`PathTask` turns points into the reference every controller
reads ([X_d, Y_d, theta_d, v_d, omega_d], see :mod:`wmr_gym.tasks.trajectories`):

* **The shape.** A parametric cubic spline through the points (``scipy.interpolate.splprep``,
  chord-length knots; ``smoothing`` > 0 lets it pass within about that many metres of each
  point, for a recorded, noisy path). A cubic spline is C2, so the heading and the
  curvature are continuous along the path.
* **The timing.** Without times, the robot starts and ends at rest and cruises at
  ``speed`` in between; it speeds up and slows down along a quintic smoothstep whose peak
  acceleration is ``accel`` (so speed and acceleration are continuous, and the feed-forward
  has no step at t = 0). With a ``t`` column, the arc length is a cubic spline of the given
  times, clamped to rest at both ends.
* **Heading and turn rate** come from the shape, not from the velocity:
  theta_d = atan2(y'(s), x'(s)) and omega_d = kappa(s) v_d. Both are defined where v_d = 0,
  so a path from rest does not divide by zero.

Past its end the task holds the last pose at rest. Every input error raises ValueError
with a one-line message naming the point (or CSV line) at fault.

:func:`random_path` draws smooth random paths within a curvature and speed limit from a
seed, and :func:`path_split` gives the fixed train, validation and test paths for tuning
that must generalise beyond one path (docs/design.md, "Tune your own robot").
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from wmr_gym.input_files import read_text, snippet
from wmr_gym.tasks.trajectories import Task

__all__ = [
    "DEFAULT_ACCEL",
    "MAX_POINTS",
    "MAX_GRID",
    "PathTask",
    "read_path_csv",
    "round_corners",
    "distance_to_polyline",
    "stray",
    "random_path",
    "path_split",
    "SPLITS",
]

#: The default peak acceleration along the path, m/s^2: gentle for a small robot (a 0.4 m/s cruise is
#: reached in 1.9 s over 0.4 m).
DEFAULT_ACCEL = 0.4
#: Peak of the quintic smoothstep's derivative, 15/8: the ramp of duration T to speed v peaks at 15 v / (8 T).
_SMOOTHSTEP_PEAK = 15.0 / 8.0
#: Samples per metre of path for the arc-length table (the spline is evaluated on it once).
_SAMPLES_PER_METRE = 400
#: The most points a path may have (a CSV's lines or waypoints).
MAX_POINTS = 100_000
#: The most samples of the arc-length table (memory: about 60 bytes a sample while it is built).
MAX_GRID = 5_000_000


def _smoothstep(u):
    """The quintic smoothstep 6u^5 - 15u^4 + 10u^3 and its derivative, u clipped to [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u * u), 30 * u * u * (1 - u) ** 2


def _check_points(points, where) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"{where}: expected points as rows of (x, y) or (x, y, t), got shape {p.shape}")
    if len(p) > MAX_POINTS:
        raise ValueError(f"{where}: {len(p):,} points, more than the {MAX_POINTS:,} a path may have")
    bad = np.flatnonzero(~np.isfinite(p).all(axis=1))
    if bad.size:
        raise ValueError(f"{where}: point {bad[0] + 1} is not finite: {p[bad[0]].tolist()}")
    return p


def _distinct(p: np.ndarray, where: str) -> np.ndarray:
    """The rows of p with their consecutive duplicates (same x, y) dropped; at least two must remain."""
    step = np.hypot(*np.diff(p[:, :2], axis=0).T)
    keep = np.concatenate([[True], step > 1e-9])
    if keep.sum() < 2:
        raise ValueError(f"{where}: a path needs at least two distinct points, got {int(keep.sum())}")
    return p[keep]


class PathTask(Task):
    """A reference trajectory through points (module docstring).

    Parameters
    ----------
    points : array (n, 2) or (n, 3)
        x, y in metres, and optionally t in seconds (then ``speed`` and ``accel`` are not used).
    speed : float
        Cruise speed along the path, m/s, when there are no times.
    accel : float
        Peak acceleration of the start and the stop, m/s^2 (:data:`DEFAULT_ACCEL`).
    smoothing : float
        0: the spline passes through every point; > 0: within about this many metres of them.
    hold : float
        Seconds at rest at the end pose after the path ends, part of the episode (the settling is scored).
    name : str
    where : str
        Names the source in error messages (a file name, ``"waypoints"``).
    """

    def __init__(
        self,
        points,
        *,
        speed: float | None = None,
        accel: float = DEFAULT_ACCEL,
        smoothing: float = 0.0,
        hold: float = 0.0,
        name: str = "path",
        where: str = "path",
    ) -> None:
        p = _distinct(_check_points(points, where), where)
        timed = p.shape[1] == 3
        checks = (("accel", accel), ("smoothing", smoothing), ("hold", hold)) + (
            (("speed", speed),) if not timed else ()
        )
        for label, value in checks:
            at_least_zero = label in ("smoothing", "hold")
            if value is None or not (math.isfinite(value) and (value >= 0 if at_least_zero else value > 0)):
                raise ValueError(
                    f"{where}: {label} must be a finite number {'>=' if at_least_zero else '>'} 0, got {value!r}"
                )
        self.hold = float(hold)
        self.name = name
        self.points = p
        self.smoothing = float(smoothing)
        self._shape(p[:, :2], smoothing, where)
        if timed:
            self._timed(p[:, 2], where)
        else:
            self.speed, self.accel = float(speed), float(accel)
            self._ramped(self.length, self.speed, self.accel)

    # --- the shape: s -> (x, y, theta, kappa) -------------------------------------------------------------

    def _shape(self, xy: np.ndarray, smoothing: float, where: str) -> None:
        from scipy.interpolate import splev, splprep  # scipy.interpolate takes 0.3 s to import: only paths need it

        chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        k = min(3, len(xy) - 1)
        s_factor = len(xy) * smoothing**2
        tck, _ = splprep([xy[:, 0], xy[:, 1]], u=chord / chord[-1], k=k, s=s_factor, quiet=2)
        m = max(int(chord[-1] * _SAMPLES_PER_METRE), 200) * max(1, len(xy) // 50 + 1)
        if m > MAX_GRID:
            raise ValueError(
                f"{where}: a path of {chord[-1]:.4g} m through {len(xy):,} points is too long to sample (a table of "
                f"{m:,} samples, more than {MAX_GRID:,}); are the units metres? Thin the points or split the path"
            )
        u = np.linspace(0.0, 1.0, m + 1)
        dx, dy = splev(u, tck, der=1)
        speed_u = np.hypot(dx, dy)
        if speed_u.min() <= 1e-12 * speed_u.max():
            raise ValueError(f"{where}: the smoothed path has a cusp (it stops and turns back); space the points out")
        # arc length by the trapezoid rule on a fine grid of u, then u(s) by linear interpolation
        s = np.concatenate([[0.0], np.cumsum(0.5 * (speed_u[1:] + speed_u[:-1]) * np.diff(u))])
        self._tck, self._u_of_s_grid, self._s_grid = tck, u, s
        self.length = float(s[-1])

    def _geometry(self, s: np.ndarray):
        """x, y, theta, kappa at arc lengths s (clipped to the path)."""
        from scipy.interpolate import splev  # scipy.interpolate takes 0.3 s to import: only paths need it

        u = np.interp(np.clip(s, 0.0, self.length), self._s_grid, self._u_of_s_grid)
        x, y = splev(u, self._tck)
        dx, dy = splev(u, self._tck, der=1)
        ddx, ddy = splev(u, self._tck, der=2)
        n2 = dx * dx + dy * dy
        kappa = (dx * ddy - dy * ddx) / n2**1.5
        return np.asarray(x), np.asarray(y), np.arctan2(dy, dx), kappa

    # --- the timing: t -> (s, v) ------------------------------------------------------------------------------

    def _ramped(self, length: float, v: float, a: float) -> None:
        ramp = _SMOOTHSTEP_PEAK * v / a  # the smoothstep ramp whose peak acceleration is a
        ramp_length = 0.5 * v * ramp  # distance covered while speeding up (the smoothstep's mean is 1/2)
        if 2 * ramp_length > length:  # too short to reach the cruise: a lower peak speed, same peak accel
            v = math.sqrt(length * a / _SMOOTHSTEP_PEAK)
            ramp, ramp_length = _SMOOTHSTEP_PEAK * v / a, 0.5 * length
        self.peak_speed = v
        self._ramp, self._cruise = ramp, (length - 2 * ramp_length) / v
        self._duration = 2 * ramp + self._cruise
        self._s_of_t = None

    def _timed(self, t: np.ndarray, where: str) -> None:
        from scipy.interpolate import CubicSpline  # scipy.interpolate takes 0.3 s to import: only paths need it

        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            raise ValueError(f"{where}: times must increase; point {bad[0] + 2} has t = {float(t[bad[0] + 1])!r}")
        if t[-1] - t[0] <= 0:
            raise ValueError(f"{where}: the path's duration must be > 0, got {t[-1] - t[0]!r}")
        # the arc length at each given point, on the smoothed shape: the nearest grid sample of its u
        xy = self.points[:, :2]
        chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        s_pts = np.interp(chord / chord[-1], self._u_of_s_grid, self._s_grid)
        spline = CubicSpline(t - t[0], s_pts, bc_type="clamped")
        grid = np.linspace(0.0, t[-1] - t[0], 2001)
        if spline(grid, 1).min() < -1e-9:
            i = int(np.argmin(spline(grid, 1)))
            raise ValueError(f"{where}: the times make the path back up near t = {grid[i] + t[0]:.3g} s; space them")
        self._s_of_t, self._duration = spline, float(t[-1] - t[0])
        self.speed, self.accel = None, None
        self.peak_speed = float(spline(grid, 1).max())

    def _arc(self, t: np.ndarray):
        """s(t) and v(t) = sdot(t)."""
        t = np.clip(t, 0.0, self._duration)
        if self._s_of_t is not None:
            return self._s_of_t(t), np.maximum(self._s_of_t(t, 1), 0.0)
        r, c, v = self._ramp, self._cruise, self.peak_speed
        up = _smoothstep(t / r)[0]
        down = _smoothstep((t - r - c) / r)[0]
        # v (up - down) integrated in closed form (t is within the duration 2 r + c)
        s = v * (_ramp_distance(t, r) + np.maximum(t - r, 0.0) - _ramp_distance(t - r - c, r))
        return s, v * (up - down)

    @property
    def duration(self) -> float:
        """The path's time plus the hold at its end, s."""
        return self._duration + self.hold

    def reference(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        s, v = self._arc(t.ravel())
        x, y, theta, kappa = self._geometry(s)
        v = np.where(t.ravel() > self._duration, 0.0, v)
        out = np.stack([x, y, theta, v, kappa * v], axis=-1)
        return out.reshape(t.shape + (5,))

    def motor_demand(self, robot, wheel_inertia: float = 0.0, samples: int = 4001):
        """(peak |tau| of one wheel, N m, and the time it peaks) that following the reference exactly asks of a
        no-slip robot (the physical plant's inverse dynamics, :mod:`wmr_gym.plants.physical`): what no gains
        remove."""
        t = np.linspace(0.0, self._duration, samples)
        ref = self.reference(t)
        v, w = ref[:, 3], ref[:, 4]
        vdot, wdot = np.gradient(v, t), np.gradient(w, t)
        r, b, f = robot.wheel_radius, 0.5 * robot.track_width, robot.friction
        m_v = robot.mass + 2 * wheel_inertia / r**2
        m_w = robot.inertia + 2 * wheel_inertia * b * b / r**2
        total = r * (m_v * vdot + 2 * f * v / r**2)  # tau_L + tau_R
        diff = (r / b) * (m_w * wdot + 2 * f * b * b * w / r**2)  # tau_R - tau_L
        tau = np.maximum(np.abs(total + diff), np.abs(total - diff)) / 2
        i = int(np.argmax(tau))
        return float(tau[i]), float(t[i])


def _ramp_distance(t, r):
    """int_0^min(t, r) smoothstep(tau / r) dtau = r (u^6 - 3 u^5 + 2.5 u^4), u = clip(t / r, 0, 1)."""
    u = np.clip(np.asarray(t, dtype=float) / r, 0.0, 1.0)
    return r * (u**6 - 3 * u**5 + 2.5 * u**4)


def read_path_csv(path: str | Path, *, quote: bool = True) -> np.ndarray:
    """Points (n, 2) or (n, 3) of a CSV with a header ``x,y`` or ``x,y,t`` (m, s); errors name the line.

    The file is read by :func:`wmr_gym.input_files.read_text` (a regular file within the size limit, UTF-8 with
    or without a byte-order mark). A message quotes a short snippet of a bad line, or nothing when ``quote`` is
    false (a file from outside the problem's folder). At most :data:`MAX_POINTS` points.
    """
    path = Path(path)
    text = read_text(path, "path file")
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise ValueError(f"{path}: the path file is empty")

    def shown(row) -> str:
        return f": {snippet(','.join(row))}" if quote else ""

    header = [h.strip().lower() for h in rows[0]]
    if header[:2] != ["x", "y"] or header[2:] not in ([], ["t"]):
        raise ValueError(f"{path}:1: expected a header 'x,y' or 'x,y,t', got another first line{shown(rows[0])}")
    if len(rows) - 1 > MAX_POINTS:
        raise ValueError(f"{path}: {len(rows) - 1:,} lines of points, more than the {MAX_POINTS:,} a path may have")
    points, lines = [], []
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ValueError(f"{path}:{line}: expected {len(header)} columns, got {len(row)}")
        try:
            values = [float(c) for c in row]
        except ValueError:
            raise ValueError(f"{path}:{line}: not a number{shown(row)}") from None
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"{path}:{line}: not finite{shown(row)}")
        points.append(values)
        lines.append(line)
    if not points:
        raise ValueError(f"{path}: the path file has no points")
    p = np.array(points)
    if p.shape[1] == 3:
        bad = np.flatnonzero(np.diff(p[:, 2]) <= 0)
        if bad.size:
            raise ValueError(f"{path}:{lines[bad[0] + 1]}: times must increase, got t = {float(p[bad[0] + 1, 2])!r}")
    return p


# --- procedural paths ------------------------------------------------------------------------------------------

#: The fixed splits of procedural paths: each a disjoint range of seeds of :func:`random_path`.
SPLITS: dict[str, range] = {"train": range(0, 1000), "validation": range(1000, 1100), "test": range(1100, 1200)}


def random_path(
    seed: int,
    *,
    length: float = 4.0,
    max_curvature: float = 2.0,
    speed: float = 0.2,
    accel: float = DEFAULT_ACCEL,
    segments: int = 8,
) -> PathTask:
    """A smooth random path from ``seed``, driven from rest: the unseen paths of the contextual experiments.

    ``segments`` pieces of ``length / segments`` metres, each turning by a random angle, so that the curvature
    stays within ``max_curvature``. The same seed gives the same path on every machine
    (``numpy.random.default_rng``).

    Parameters
    ----------
    seed : int
        Draws the turns.
    length : float
        The path's length (m), > 0.
    max_curvature : float
        The largest curvature (1/m), > 0.
    speed : float
        The cruising speed (m/s), > 0.
    accel : float
        The ramp's acceleration (m/s^2) from rest and to rest.
    segments : int
        The pieces, >= 2.

    Returns
    -------
    PathTask
        A task named ``random_path_<seed>``.

    Raises
    ------
    ValueError
        For a length, curvature or speed <= 0, or fewer than 2 segments.

    Examples
    --------
    >>> path = random_path(3)
    >>> path.name, path.duration > 4.0 / 0.2
    ('random_path_3', True)
    """
    if not (length > 0 and max_curvature > 0 and speed > 0 and segments >= 2):
        raise ValueError("random_path needs length, max_curvature, speed > 0 and segments >= 2")
    rng = np.random.default_rng(seed)
    piece = length / segments
    # a turn of at most (max_curvature * piece / 2) rad per piece keeps the spline's curvature within the limit
    turns = rng.uniform(-1.0, 1.0, segments) * 0.5 * max_curvature * piece
    heading = np.concatenate([[0.0], np.cumsum(turns)])
    sub = 4  # points per piece: a circular arc sampled finely enough for the spline to follow it
    pts = [np.zeros(2)]
    for k in range(segments):
        for j in range(1, sub + 1):
            h = heading[k] + turns[k] * (j - 0.5) / sub
            pts.append(pts[-1] + piece / sub * np.array([math.cos(h), math.sin(h)]))
    return PathTask(np.array(pts), speed=speed, accel=accel, name=f"random_path_{seed}", where=f"random_path({seed})")


def path_split(split: str, count: int | None = None, **options) -> list[PathTask]:
    """The first ``count`` paths of one of :data:`SPLITS`, built by :func:`random_path`.

    Parameters
    ----------
    split : {"train", "validation", "test"}
        Seeds 0-999, 1000-1099 or 1100-1199: the splits never share a path.
    count : int, optional
        How many (all of the split if None).
    **options
        :func:`random_path`'s keyword arguments.

    Returns
    -------
    list of PathTask

    Raises
    ------
    ValueError
        For an unknown split.
    """
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; valid: {list(SPLITS)}")
    seeds = SPLITS[split] if count is None else SPLITS[split][:count]
    return [random_path(s, **options) for s in seeds]


# --- corners and how far a reference strays from its points -----------------------------------------------------


def round_corners(points, radius: float, spacing: float = 0.01) -> np.ndarray:
    """The polyline through ``points`` (n, 2) with each interior corner replaced by a circular arc of ``radius``
    (m), tangent to both legs, sampled every ``spacing`` m: what a robot's owner means by corner waypoints (a
    lawn-mower's rows). The arc's radius is cut where a leg is too short for it (to half the shorter leg's
    tangent length), so two corners never overlap; a straight "corner" is passed through. The path never leaves
    the polyline's convex hull."""
    p = np.asarray(points, dtype=float)[:, :2]
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"corner_radius must be a finite number > 0, got {radius!r}")
    legs = np.diff(p, axis=0)
    length = np.hypot(*legs.T)
    unit = legs / length[:, None]
    pieces = [p[:1]]
    start = p[0]
    for i in range(1, len(p) - 1):
        u, w = unit[i - 1], unit[i]
        turn = math.atan2(u[0] * w[1] - u[1] * w[0], float(u @ w))
        if abs(turn) < 1e-9:
            continue
        half = abs(turn) / 2
        r = min(radius, 0.5 * min(length[i - 1], length[i]) / math.tan(half)) if half < math.pi / 2 else 0.0
        tangent = r * math.tan(half)
        a, b = p[i] - u * tangent, p[i] + w * tangent
        pieces.append(_segment(start, a, spacing))
        normal = np.array([-u[1], u[0]]) * math.copysign(1.0, turn)
        centre = a + normal * r
        phi0 = math.atan2(*(a - centre)[::-1])
        n = max(2, int(math.ceil(r * abs(turn) / spacing)) + 1)
        phi = phi0 + np.linspace(0.0, turn, n)
        pieces.append(centre + r * np.stack([np.cos(phi), np.sin(phi)], axis=1))
        start = b
    pieces.append(_segment(start, p[-1], spacing))
    out = np.concatenate(pieces)
    keep = np.concatenate([[True], np.hypot(*np.diff(out, axis=0).T) > 1e-6])
    return out[keep]


def _segment(a: np.ndarray, b: np.ndarray, spacing: float) -> np.ndarray:
    n = max(2, int(math.ceil(np.hypot(*(b - a)) / spacing)) + 1)
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)


def distance_to_polyline(xy: np.ndarray, points: np.ndarray) -> np.ndarray:
    """For each point of ``xy`` (m, 2), its distance (m) to the polyline through ``points`` (n, 2)."""
    p = np.asarray(points, dtype=float)[:, :2]
    a, ab = p[:-1], np.diff(p, axis=0)
    ab2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    xy = np.asarray(xy, dtype=float)
    out = np.empty(len(xy))
    rows = max(1, 2_000_000 // max(len(a), 1))  # a chunk of samples against every segment: bounded memory
    for i in range(0, len(xy), rows):
        q = xy[i : i + rows, None, :]
        t = np.clip(((q - a) * ab).sum(axis=2) / ab2, 0.0, 1.0)
        out[i : i + rows] = np.hypot(*(a + t[..., None] * ab - q).transpose(2, 0, 1)).min(axis=1)
    return out


def stray(task: PathTask, points, samples: int = 4001) -> float:
    """The largest distance (m) between the task's reference and the polyline through the given ``points``."""
    t = np.linspace(0.0, task.duration, samples)
    return float(distance_to_polyline(task.reference(t)[:, :2], points).max())
