"""What the ROS 2 node ``wmrtrack_controller`` does, with no rclpy: its parameters, its callbacks and its timer.

The package ``ros2/wmrtrack_controller`` is a thin rclpy shell around :class:`TrackerLoop`: it declares
:class:`NodeParameters` (one ROS 2 parameter a field), hands every received message to
:meth:`TrackerLoop.on_odometry`, :meth:`TrackerLoop.on_joint_states` or :meth:`TrackerLoop.on_path`, and at
every period of the gains file calls :meth:`TrackerLoop.tick` with the node's clock and publishes what it
returns. The tests drive this class with the real ROS 2 message types of the ``rosbags`` library; the rclpy
shell itself is not run by them (ROS 2 cannot be installed where they run).

The node stops the robot (a zero command) when the odometry is missing, older than
:attr:`NodeParameters.odom_timeout`, not finite, or stamped before the previous one, and until a joint state
names both wheels. Each reason is logged once, when it starts, and once more when it clears.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from wmr_gym.ros.messages import (
    effort_message,
    measurement_of_odometry,
    pose_stamped,
    seconds_of_stamp,
    twist_message,
    wheel_speeds_of_joint_states,
)

__all__ = ["OUTPUTS", "NodeParameters", "TrackerLoop", "points_of_path", "retarget"]

#: What the node publishes: wheel efforts (a JointGroupEffortController) or body speeds on cmd_vel.
OUTPUTS = ("effort", "twist")


@dataclass(frozen=True)
class NodeParameters:
    """The node's ROS 2 parameters (``config/tracker.yaml``; ``wmrtrack tune`` writes ``<node>.ros2.yaml``).

    Attributes
    ----------
    gains_file : str
        The ``gains.yaml`` (``wmrtrack-gains/2``) the node loads into :func:`wmr_gym.load_tracker`.
    output : str
        ``effort``: ``std_msgs/Float64MultiArray`` [tau_L, tau_R] on ``effort_topic``; ``twist``: the kinematic
        loop's (V_c, omega_c) as ``geometry_msgs/Twist`` on ``cmd_vel_topic`` (a cascade controller's only).
    odom_topic, joint_states_topic : str
    reference_topic : str
        A ``nav_msgs/Path`` topic to take the reference from; empty: the gains file's own reference.
    effort_topic, cmd_vel_topic : str
    reference_pose_topic : str
        Where the node publishes the reference it tracks (``geometry_msgs/PoseStamped``, from its first period):
        a recorded run's start for ``wmrtrack score``.
    reference_speed : float
        m/s along a ``nav_msgs/Path`` whose stamps do not rise; 0: the gains file's path speed.
    left_wheel_joint, right_wheel_joint : str
        The wheels' joint names in ``sensor_msgs/JointState`` (and the effort controller's order: left, right).
    odom_timeout : float
        Seconds after which odometry is stale and the node commands zero.
    """

    gains_file: str = "gains.yaml"
    output: str = "effort"
    odom_topic: str = "/odom"
    joint_states_topic: str = "/joint_states"
    reference_topic: str = ""
    effort_topic: str = "/effort_controller/commands"
    cmd_vel_topic: str = "/cmd_vel"
    reference_pose_topic: str = "/reference_pose"
    reference_speed: float = 0.0
    left_wheel_joint: str = "left_wheel_joint"
    right_wheel_joint: str = "right_wheel_joint"
    odom_timeout: float = 0.1

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            want = float if f.type in ("float", float) else str
            if want is float and isinstance(value, int) and not isinstance(value, bool):
                object.__setattr__(self, f.name, float(value))
            elif not isinstance(value, want) or isinstance(value, bool):
                raise ValueError(f"parameter {f.name} must be a {want.__name__}, got {value!r}")
        if self.output not in OUTPUTS:
            raise ValueError(f"parameter output must be one of {', '.join(OUTPUTS)}, got {self.output!r}")
        if not self.reference_speed >= 0:
            raise ValueError(f"parameter reference_speed must be >= 0 m/s, got {self.reference_speed!r}")
        if not self.odom_timeout > 0:
            raise ValueError(f"parameter odom_timeout must be > 0 s, got {self.odom_timeout!r}")
        if not self.gains_file:
            raise ValueError("parameter gains_file is empty: name the gains.yaml that wmrtrack tune wrote")
        if self.left_wheel_joint == self.right_wheel_joint:
            raise ValueError(f"the wheel joints must differ, both are {self.left_wheel_joint!r}")

    @classmethod
    def from_mapping(cls, values: dict) -> NodeParameters:
        """The parameters of a mapping (a parameter file's ``ros__parameters``); unknown names are refused."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown parameters {unknown}; the node reads {sorted(known)}")
        return cls(**values)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def points_of_path(msg) -> np.ndarray:
    """(n, 3) [x, y, t] of a ``nav_msgs/Path`` when its stamps rise, else (n, 2) [x, y] (timed by the speed)."""
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses], dtype=float).reshape(-1, 2)
    if len(xy) < 2 or not np.all(np.isfinite(xy)):
        raise ValueError(f"a reference path needs two finite poses or more, got {len(xy)}")
    t = np.array([seconds_of_stamp(p.header.stamp) for p in msg.poses])
    if np.all(np.diff(t) > 0):
        return np.column_stack([xy, t - t[0]])
    return xy


def retarget(gains_file: str, points: np.ndarray, speed: float = 0.0):
    """A tracker of ``gains_file`` on a new path: (n, 3) points with times, or (n, 2) at ``speed`` m/s (0: the gains
    file's own path speed; ValueError when it has none, a built-in task)."""
    from wmr_gym import PathTask
    from wmr_gym.runtime.gains_file import read_gains
    from wmr_gym.runtime.tracker import Tracker

    gains = read_gains(gains_file)
    if points.shape[1] == 3:
        return Tracker(gains, PathTask(points, where="reference path"))
    own = gains.doc["reference"].get("speed") if gains.doc["reference"].get("kind") == "path" else None
    v = speed or own
    if not v:
        raise ValueError("the path has no rising stamps and no speed: set the parameter reference_speed")
    return Tracker(gains, PathTask(points, speed=float(v), where="reference path"))


class TrackerLoop:
    """The node's logic (module docstring): callbacks in, one command a tick out.

    Parameters
    ----------
    params : NodeParameters
    tracker : wmr_gym.runtime.Tracker
    types : mapping
        The message classes by name (rosbags' ``typestore().types``, or rclpy's in the node).
    log : callable(str), optional
        Where warnings go (the node's logger); default: dropped.
    retarget : callable(points) -> Tracker, optional
        A tracker for a new reference from a ``nav_msgs/Path`` (``reference_topic``).
    """

    def __init__(self, params: NodeParameters, tracker, types, log=None, retarget=None) -> None:
        if params.output == "twist" and not tracker.has_velocity_loop:
            raise ValueError("output: twist needs a cascade controller (a kinematic loop); this one is not")
        self.params, self.tracker, self.types = params, tracker, types
        self.log, self.retarget = log or (lambda text: None), retarget
        self.joints = (params.left_wheel_joint, params.right_wheel_joint)
        self._odom: tuple[float, np.ndarray, np.ndarray] | None = None
        self._wheels: np.ndarray | None = None
        self._start: float | None = None
        self._trouble: dict[str, bool] = {}

    def _say(self, reason: str, active: bool, text: str) -> None:
        """Log ``text`` once when ``reason`` starts, and once when it clears."""
        if active and not self._trouble.get(reason):
            self.log(text)
        elif not active and self._trouble.get(reason):
            self.log(f"{reason} cleared")
        self._trouble[reason] = active

    def on_odometry(self, msg) -> None:
        try:
            t, pose, velocity = measurement_of_odometry(msg)
        except ValueError as exc:
            self._odom = None
            self._say("bad odometry", True, f"bad odometry, commanding zero: {exc}")
            return
        if self._odom is not None and t < self._odom[0]:
            self._say("odometry out of order", True, f"odometry stamped {t:.6f} s after {self._odom[0]:.6f} s: dropped")
            return
        self._say("bad odometry", False, "")
        self._say("odometry out of order", False, "")
        self._odom = (t, pose, velocity)

    def on_joint_states(self, msg) -> None:
        try:
            self._wheels = wheel_speeds_of_joint_states(msg, self.joints)
        except ValueError as exc:
            self._say("bad joint states", True, f"bad joint states, commanding zero: {exc}")
            self._wheels = None
            return
        self._say("bad joint states", False, "")

    def on_path(self, msg) -> None:
        """A new reference: the tracker starts it from the next tick (t = 0 again)."""
        if self.retarget is None:
            return
        try:
            self.tracker = self.retarget(points_of_path(msg))
        except ValueError as exc:
            self._say("bad path", True, f"reference path refused, keeping the last one: {exc}")
            return
        self._say("bad path", False, "")
        self._start = None

    def _ready(self, now: float) -> bool:
        stale = self._odom is None or now - self._odom[0] > self.params.odom_timeout
        age = "none yet" if self._odom is None else f"{now - self._odom[0]:.3f} s old"
        self._say("stale odometry", stale, f"odometry stale ({age}), commanding zero")
        return not stale and self._wheels is not None

    def reference_message(self, now: float):
        """The ``geometry_msgs/PoseStamped`` of the reference tracked at ``now``, or None before the tracker runs."""
        if self._start is None:
            return None
        return pose_stamped(now, self.tracker.reference(now - self._start)[:3], "odom", self.types)

    def _message(self, u) -> object:
        if self.params.output == "twist":
            return twist_message(float(u[0]), float(u[1]), self.types)
        return effort_message(u, self.types)

    def zero(self):
        """The zero command's message (the node publishes it as it goes down)."""
        return self._message(np.zeros(2))

    def tick(self, now: float):
        """The message to publish at node time ``now`` (s): the tracker's command, or zero (module docstring)."""
        u = np.zeros(2)
        if self._ready(now):
            if self._start is None:
                self.tracker.reset(pose=self._odom[1])
                self._start = now
            _, pose, velocity = self._odom
            try:
                u = self.tracker.step(now - self._start, pose, velocity, self._wheels)
            except ValueError as exc:  # the node's clock went back (a simulation restarted, say): start again
                self._say("clock went back", True, f"{exc}; commanding zero and starting the reference again")
                self._start = None
                return self._message(np.zeros(2))
            self._say("clock went back", False, "")
            if self.params.output == "twist":
                u = np.asarray(self.tracker.velocity_command, dtype=float)
            self._say("controller fault", bool(self.tracker.fault), "the controller's output is not finite: zero")
        return self._message(u)
