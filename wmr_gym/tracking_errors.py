"""Tracking errors (paper eq. 25) and their robot-frame rotation (docs/design.md#the-hybrid-controller)."""

from __future__ import annotations

import numpy as np

__all__ = ["wrap_angle", "world_errors", "robot_frame_errors"]


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def world_errors(ref: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """[e_x, e_y, e_theta] = [X_d - X, Y_d - Y, wrap(theta_d - theta)] (eq. 25).

    ``ref`` holds at least [X_d, Y_d, theta_d] in its last axis; ``pose`` is
    [X, Y, theta]; shapes broadcast.
    """
    out = np.empty(np.broadcast_shapes(ref.shape[:-1], pose.shape[:-1]) + (3,))
    np.subtract(ref[..., 0], pose[..., 0], out=out[..., 0])
    np.subtract(ref[..., 1], pose[..., 1], out=out[..., 1])
    out[..., 2] = wrap_angle(ref[..., 2] - pose[..., 2])
    return out


def robot_frame_errors(err: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Rotate world errors into the robot frame: [e1, e2, e3].

    e1 = cos(theta) e_x + sin(theta) e_y (along track),
    e2 = -sin(theta) e_x + cos(theta) e_y (cross track, positive to the left),
    e3 = e_theta.
    """
    c, s = np.cos(theta), np.sin(theta)
    out = np.empty_like(err)
    out[..., 0] = c * err[..., 0] + s * err[..., 1]
    out[..., 1] = c * err[..., 1] - s * err[..., 0]
    out[..., 2] = err[..., 2]
    return out
