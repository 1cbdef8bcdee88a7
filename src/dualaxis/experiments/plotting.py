"""Figures without pyplot: a ``matplotlib.figure.Figure`` renders through the Agg canvas
when saved, so no GUI backend and no global figure state are involved."""

from __future__ import annotations

from matplotlib.figure import Figure

__all__ = ["new_figure"]


def new_figure(rows: int = 1, cols: int = 1, *, size: tuple[float, float] = (8.0, 4.5)):
    """A figure with a ``rows x cols`` grid; returns ``(figure, axes)`` with ``axes[r][c]``."""
    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes
