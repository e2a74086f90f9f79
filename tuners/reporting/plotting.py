"""The figure boilerplate the summaries share: an off-screen Agg figure, and its finishing and saving."""

from __future__ import annotations

from pathlib import Path

__all__ = ["new_axes", "save"]


def new_axes(figsize=(7, 4.5), dpi: int = 110):
    """(figure, axes) on an off-screen Agg canvas (no display, no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot(1, 1, 1)


def save(fig, ax, path: str | Path, *, xlabel: str, ylabel: str, title: str) -> Path:
    """Label, grid, legend (when a series has a label), tight layout; write the PNG (creating its folder);
    return its path."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[1]:  # a figure of one unlabelled series (a partial grid) has no legend
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
