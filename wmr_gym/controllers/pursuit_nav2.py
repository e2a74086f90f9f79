"""Nav2's Regulated Pure Pursuit as Nav2 runs it: on the path, not on the clock.

This law follows ``nav2_regulated_pure_pursuit_controller`` (ros-navigation/navigation2, branch ``jazzy`` at
f4108e5b1c: ``src/regulated_pure_pursuit_controller.cpp``, ``src/path_handler.cpp``,
``include/.../regulation_functions.hpp``), step for step, with no costmap (so no cost regulation and no
collision check) and with the planner's path taken as the reference's positions (the samples of
``/reference_path``). At every control period it

1. **prunes and windows the plan** (``PathHandler::transformGlobalPlan``): the closest pose to the robot among
   the poses within ``max_robot_pose_search_dist`` of path length from the last closest one (never the last of
   that window: then the one before), the plan from there to the first pose farther than the costmap's extent;
2. **takes the lookahead** ``L = clamp(|v| lookahead_time, min_lookahead_dist, max_lookahead_dist)`` with ``v``
   the measured speed (``use_velocity_scaled_lookahead_dist: true``);
3. **finds the carrot** (``getLookAheadPoint``): the first pose at least ``L`` away; between it and the one
   before, the point exactly ``L`` away (``circleSegmentIntersection``); the last pose if none is that far;
4. **the curvature** ``kappa = 2 y / (x^2 + y^2)`` of the carrot in the robot's frame, 0 when
   ``x^2 + y^2 <= 0.001`` (Nav2's guard);
5. **rotates to heading** when the carrot's bearing exceeds ``rotate_to_heading_min_angle``: ``v = 0`` and
   ``omega = sign * rotate_to_heading_angular_vel``, within ``max_angular_accel`` of the measured turn rate
   and under ``sqrt(2 max_angular_accel |angle|)``; at the goal (the carrot within the goal checker's
   ``xy_goal_tolerance``, latched: ``stateful``) it rotates to the goal's heading the same way;
6. otherwise **regulates the speed** (``applyConstraints``): ``desired_linear_vel`` scaled by ``r / r_min`` on
   arcs tighter than ``regulated_linear_scaling_min_radius``, floored at ``regulated_linear_scaling_min_speed``,
   slowed on approach (within ``approach_velocity_scaling_dist`` of path left, by the distance to the last pose
   over that distance, floored at ``min_approach_linear_velocity``), clamped to ``[0, desired_linear_vel]``
   (no reversing), and ``omega = v kappa``.

Its ``cmd_vel`` goes to the base's velocity loop (BSC-FOPID's, as for ``rpp``). The law never reads the clock:
scored on a timed reference, its error against each timed sample counts falling behind or running ahead of the
clock as well as leaving the path (``docs/ros2.md``, "rpp_nav2: the law Nav2 runs, on the path").

The law is numpy only (no compiled kernel), vectorised over the runs; a plan of T samples costs O(n T) a step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wmr_gym.controllers.base import CascadeController, DynamicLaw
from wmr_gym.controllers.registry import Param
from wmr_gym.tracking_errors import wrap_angle

__all__ = [
    "NAV2_RPP_PARAMETERS",
    "NAV2_RPP_PARAMS",
    "NAV2_RPP_DEFAULT",
    "NAV2_RPP_BOUNDS",
    "Nav2RPPSettings",
    "Nav2RPPController",
    "carrot",
    "circle_segment_intersection",
    "curvature",
]

_POSITIVE, _NONNEGATIVE = "(0, inf)", "[0, inf)"
#: The tuned parameters, under Nav2's names, with Nav2's defaults and the search box.
NAV2_RPP_PARAMETERS = (
    Param("desired_linear_vel", 0.05, 3.0, 0.5, _POSITIVE, doc="m/s: the speed Nav2 drives at"),
    Param("lookahead_time", 0.1, 5.0, 1.5, _POSITIVE, doc="s: the lookahead is |v| times this"),
    Param("min_lookahead_dist", 0.05, 1.0, 0.3, _POSITIVE, doc="m: the lookahead's lower clamp"),
    Param("max_lookahead_dist", 0.2, 3.0, 0.9, _POSITIVE, doc="m: the lookahead's upper clamp"),
    Param("regulated_linear_scaling_min_radius", 0.1, 3.0, 0.9, _POSITIVE, doc="m: slower on tighter arcs"),
    Param("regulated_linear_scaling_min_speed", 0.0, 1.0, 0.25, _NONNEGATIVE, doc="m/s: the regulation's floor"),
)
NAV2_RPP_PARAMS = tuple(p.name for p in NAV2_RPP_PARAMETERS)
NAV2_RPP_DEFAULT = tuple(p.default for p in NAV2_RPP_PARAMETERS)
NAV2_RPP_BOUNDS = tuple((p.low, p.high) for p in NAV2_RPP_PARAMETERS)


@dataclass(frozen=True)
class Nav2RPPSettings:
    """What is fixed for the law, under Nav2's names and at Nav2's defaults.

    ``costmap_extent`` (m) stands for half the local costmap's size (Nav2's default costmap is 3 m wide) and is
    also ``max_robot_pose_search_dist``'s default; ``xy_goal_tolerance`` is the goal checker's (0.25 m).
    """

    rotate_to_heading_angular_vel: float = 1.8
    rotate_to_heading_min_angle: float = 0.785
    max_angular_accel: float = 3.2
    use_rotate_to_heading: bool = True
    use_regulated_linear_velocity_scaling: bool = True
    approach_velocity_scaling_dist: float = 0.6
    min_approach_linear_velocity: float = 0.05
    max_robot_pose_search_dist: float = 1.5
    costmap_extent: float = 1.5
    xy_goal_tolerance: float = 0.25

    def __post_init__(self) -> None:
        for name in ("rotate_to_heading_angular_vel", "max_angular_accel", "max_robot_pose_search_dist",
                     "costmap_extent"):  # fmt: skip
            if not getattr(self, name) > 0:
                raise ValueError(f"Nav2RPPSettings.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("rotate_to_heading_min_angle", "approach_velocity_scaling_dist",
                     "min_approach_linear_velocity", "xy_goal_tolerance"):  # fmt: skip
            if not getattr(self, name) >= 0:
                raise ValueError(f"Nav2RPPSettings.{name} must be >= 0, got {getattr(self, name)!r}")


def curvature(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Coulter's curvature 2 y / (x^2 + y^2) of the arc through the origin (heading +x) and (x, y); 0 under
    Nav2's guard (x^2 + y^2 <= 0.001)."""
    d2 = x * x + y * y
    return np.where(d2 > 0.001, 2.0 * y / np.where(d2 > 0.001, d2, 1.0), 0.0)


def circle_segment_intersection(p1: np.ndarray, p2: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The point of the segment p1 -> p2 (..., 2) at distance ``r`` from the origin, p1 inside the circle and p2
    outside (Nav2's ``circleSegmentIntersection``, after mathworld's circle-line intersection)."""
    x1, y1, x2, y2 = p1[..., 0], p1[..., 1], p2[..., 0], p2[..., 1]
    dx, dy = x2 - x1, y2 - y1
    dr2 = dx * dx + dy * dy
    d = x1 * y2 - x2 * y1
    sign = np.copysign(1.0, (x2 * x2 + y2 * y2) - (x1 * x1 + y1 * y1))
    root = np.sqrt(np.maximum(r * r * dr2 - d * d, 0.0))
    return np.stack([(d * dy + sign * dx * root) / dr2, (-d * dx + sign * dy * root) / dr2], axis=-1)


def carrot(local: np.ndarray, valid: np.ndarray, dist: np.ndarray, lookahead: np.ndarray) -> np.ndarray:
    """The carrot (n, 2) of plans in the robot's frame (``getLookAheadPoint``).

    ``local`` (n, T, 2) the plan's poses in the robot's frame, ``valid`` (n, T) the window each run's plan
    occupies (contiguous), ``dist`` (n, T) their distances, ``lookahead`` (n,) the distance L.
    """
    n, t = valid.shape
    rows = np.arange(n)
    first = np.argmax(valid, axis=1)
    last = t - 1 - np.argmax(valid[:, ::-1], axis=1)
    far = valid & (dist >= lookahead[:, None])
    found = far.any(axis=1)
    k = np.where(found, np.argmax(far, axis=1), last)
    out = local[rows, k].copy()
    between = found & (k > first)
    if between.any():
        i = rows[between]
        out[i] = circle_segment_intersection(local[i, k[i] - 1], local[i, k[i]], lookahead[i])
    return out


class Nav2RPPController(CascadeController):
    """Nav2's RPP on the reference's path (module docstring), its ``cmd_vel`` on a velocity loop.

    Parameters
    ----------
    params : ndarray (n, 6)
        :data:`NAV2_RPP_PARAMS` per run.
    dynamic : DynamicLaw
        The base's velocity loop.
    settings : Nav2RPPSettings, optional
    """

    def __init__(self, params: np.ndarray, dynamic: DynamicLaw, settings: Nav2RPPSettings | None = None) -> None:
        p = np.atleast_2d(np.asarray(params, dtype=float))
        if p.shape[1] != len(NAV2_RPP_PARAMS):
            raise ValueError(f"Nav2 RPP params must have shape (n, {len(NAV2_RPP_PARAMS)}), got {p.shape}")
        if not np.all(np.isfinite(p)) or np.any(p[:, :5] <= 0) or np.any(p[:, 5] < 0):
            raise ValueError(
                f"Nav2 RPP parameters must be finite, {NAV2_RPP_PARAMS[:5]} > 0 and the minimum speed >= 0"
            )
        super().__init__(kinematic=None, dynamic=dynamic, n_runs=p.shape[0])  # type: ignore[arg-type]
        self.p, self.settings = p, settings or Nav2RPPSettings()
        self._path: np.ndarray | None = None

    def preview(self, refs: np.ndarray) -> None:
        """The plan: the reference's positions (T, 5) or (T, n, 5), its arc length and its last heading."""
        r = np.asarray(refs, dtype=float)
        r = np.repeat(r[None], self.n_runs, axis=0) if r.ndim == 2 else np.transpose(r, (1, 0, 2))
        self._path = r[:, :, :2].copy()
        seg = np.hypot(*np.diff(self._path, axis=1).transpose(2, 0, 1))
        self._arc = np.concatenate([np.zeros((self.n_runs, 1)), np.cumsum(seg, axis=1)], axis=1)
        self._goal_heading = r[:, -1, 2].copy()

    def reset(self, *, dt: float, horizon: float, pose: np.ndarray, x: np.ndarray) -> None:
        self.dynamic.reset(dt=dt, horizon=horizon, x=x)
        self.command, self._dt = None, dt
        self._begin = np.zeros(self.n_runs, dtype=np.int64)
        self._at_goal = np.zeros(self.n_runs, dtype=bool)

    def kernels(self, *, dt: float, horizon: float, x: np.ndarray) -> None:
        """None: the law runs in numpy (module docstring)."""
        return None

    def step(self, ref: np.ndarray, pose: np.ndarray, x: np.ndarray) -> np.ndarray:
        if self._path is None:
            raise RuntimeError("Nav2 RPP follows a plan: the loop calls preview(refs) before the first step")
        self.command = self.cmd_vel(pose, x[:, :2])
        return self.dynamic(self.command, x)

    def _window(self, pose: np.ndarray):
        """Steps 1 (prune and window): the plan in the robot's frame, its window, distances and start."""
        st, n, t = self.settings, self.n_runs, self._path.shape[1]
        rows, idx = np.arange(n), np.arange(t)
        delta = self._path - pose[:, None, :2]
        dist = np.hypot(delta[..., 0], delta[..., 1])
        b = self._begin
        upper = np.array([np.searchsorted(self._arc[i], self._arc[i, b[i]] + st.max_robot_pose_search_dist,
                                          side="right") for i in rows])  # fmt: skip
        upper = np.minimum(upper, t)
        search = (idx[None] >= b[:, None]) & (idx[None] < upper[:, None])
        closest = np.argmin(np.where(search, dist, np.inf), axis=1)
        shift = (b != upper) & (t - b > 1) & (closest == upper - 1)
        closest = np.where(shift, np.maximum(upper - 2, b), closest)
        beyond = (idx[None] >= closest[:, None]) & (dist > st.costmap_extent)
        end = np.where(beyond.any(axis=1), np.argmax(beyond, axis=1), t)
        end = np.maximum(end, closest + 1)
        valid = (idx[None] >= closest[:, None]) & (idx[None] < end[:, None])
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        local = np.stack([c[:, None] * delta[..., 0] + s[:, None] * delta[..., 1],
                          -s[:, None] * delta[..., 0] + c[:, None] * delta[..., 1]], axis=-1)  # fmt: skip
        self._begin = closest
        return local, valid, dist, closest, end

    def cmd_vel(self, pose: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """(v, omega) (n, 2) for the measured poses (n, 3) and body speeds [v, omega] (n, 2): steps 1-6."""
        st, p = self.settings, self.p
        rows = np.arange(self.n_runs)
        local, valid, dist, closest, end = self._window(pose)
        lookahead = np.minimum(np.maximum(np.abs(speed[:, 0]) * p[:, 1], p[:, 2]), p[:, 3])
        goal = carrot(local, valid, dist, lookahead)
        kappa = curvature(goal[:, 0], goal[:, 1])
        self._at_goal |= st.use_rotate_to_heading & (np.hypot(goal[:, 0], goal[:, 1]) < st.xy_goal_tolerance)
        to_path = np.arctan2(goal[:, 1], goal[:, 0])
        to_goal = wrap_angle(self._goal_heading - pose[:, 2])
        rotate_path = st.use_rotate_to_heading & (np.abs(to_path) > st.rotate_to_heading_min_angle)
        angle = np.where(self._at_goal, to_goal, to_path)
        sign = np.where(angle > 0.0, 1.0, -1.0)
        a = st.max_angular_accel * self._dt
        w_rot = np.clip(sign * st.rotate_to_heading_angular_vel, speed[:, 1] - a, speed[:, 1] + a)
        stop = np.sqrt(2.0 * st.max_angular_accel * np.abs(angle))
        w_rot = np.where(np.abs(w_rot) > stop, sign * stop, w_rot)
        v = self._regulated(kappa, dist[rows, end - 1], self._arc[rows, end - 1] - self._arc[rows, closest])
        rotating = self._at_goal | rotate_path
        return np.stack([np.where(rotating, 0.0, v), np.where(rotating, w_rot, v * kappa)], axis=1)

    def _regulated(self, kappa: np.ndarray, to_last: np.ndarray, remaining: np.ndarray) -> np.ndarray:
        """Step 6 (``applyConstraints``, no costmap): the regulated forward speed."""
        st, p = self.settings, self.p
        desired, r_min, v_min = p[:, 0], p[:, 4], p[:, 5]
        v = desired
        if st.use_regulated_linear_velocity_scaling:
            with np.errstate(divide="ignore"):
                radius = np.abs(1.0 / kappa)
            v = np.where(radius < r_min, desired * (1.0 - np.abs(radius - r_min) / r_min), desired)
        v = np.maximum(v, v_min)
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(
                remaining < st.approach_velocity_scaling_dist, to_last / st.approach_velocity_scaling_dist, 1.0
            )
        v = np.minimum(v, np.maximum(v * scale, st.min_approach_linear_velocity))
        return np.clip(np.abs(v), 0.0, desired)
