"""Pictures of a simulated episode (matplotlib, off-screen)."""

from __future__ import annotations

import numpy as np

from wmr_gym.simulator import Traces

__all__ = ["render_path"]


def render_path(traces: Traces, run: int = 0, *, title: str | None = None, size=(480, 480)) -> np.ndarray:
    """RGB array (H, W, 3) uint8: the robot's path (red) against the reference (blue)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 96
    fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ref = traces.reference if traces.reference.ndim == 2 else traces.reference[run]
    pose = traces.pose[run]
    ax.plot(ref[:, 0], ref[:, 1], color="tab:blue", lw=2, label="reference")
    ax.plot(pose[:, 0], pose[:, 1], color="tab:red", lw=1.2, ls="--", label="robot")
    ax.plot(pose[0, 0], pose[0, 1], "ko", ms=4)
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
