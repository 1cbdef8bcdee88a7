"""Figures of a tuning run (PNG, matplotlib's Agg backend): axis step responses, contour
error over time, fitness history, and a gain schedule over angle.

Every figure has labelled axes with units and a legend; functions return the
``matplotlib.figure.Figure`` so callers decide where it goes (:func:`save_png`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from .atomic import atomic_file

__all__ = [
    "contour_error_figure",
    "fitness_history_figure",
    "save_png",
    "schedule_figure",
    "step_response_figure",
]


def save_png(fig, path: str | Path, dpi: int = 120) -> None:
    """Write ``fig`` as PNG atomically and close it."""
    try:
        with atomic_file(path, ".tmp.png") as tmp:
            fig.savefig(tmp, dpi=dpi, format="png")
    finally:
        plt.close(fig)


def step_response_figure(runs: dict, axis: str, spec=None, label: str | None = None):
    """Position of one axis for each named run (``{name: SimulationResult}``, first
    candidate of each), with the reference and, if given, the spec's bands.

    Parameters
    ----------
    runs
        Named simulation results.
    axis
        ``"x"`` or ``"y"``.
    spec
        A :class:`~dualaxis.fitness.Specification` to draw the 2 % band and the overshoot limit.
    label
        Axis label for the title (e.g. ``"X"``).
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    ref = None
    for name, res in runs.items():
        y = getattr(res, axis)[0]
        ax.plot(res.t, y, label=name)
        ref = getattr(res.reference, axis)
        t = res.t
    if ref is not None:
        ax.plot(t, ref, "k--", lw=1, label="reference")
        target = float(ref[-1])
        if spec is not None and target != 0:
            ax.axhspan(target * 0.98, target * 1.02, color="0.85", zorder=0, label="±2 % band")
            ax.axhline(
                target * (1 + spec.overshoot / 100),
                color="r",
                ls=":",
                lw=1,
                label=f"{spec.overshoot:g} % overshoot limit",
            )
    # Tuned drives rise in milliseconds on multi-second runs: a symmetric-log time axis
    # shows the transient and the settled tail in one view.
    ax.set_xscale("symlog", linthresh=0.05)
    ax.set_xlim(left=0.0)
    ax.set_xlabel("time (s, linear to 0.05 s, then logarithmic)")
    ax.set_ylabel(f"{label or axis.upper()} position (m)")
    ax.set_title(f"{label or axis.upper()}-axis step response")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right")
    return fig


def contour_error_figure(runs: dict, title: str = "Contour error (Eq. 1)"):
    """Contour error over time in µm for each named run."""
    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    for name, res in runs.items():
        ax.plot(res.t, 1e6 * res.contour_error[0], label=name)
    ax.set_xlabel("time (s, linear to 0.05 s, then logarithmic)")
    ax.set_ylabel("contour error ε (µm)")
    ax.set_title(title)
    ax.set_xscale("symlog", linthresh=0.05)
    ax.set_xlim(left=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def fitness_history_figure(histories: dict):
    """Best and mean parent fitness per generation for each named run (``{name: dict}``
    with ``generation``, ``best``, ``mean`` lists, as in ``result.json``)."""
    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    for name, h in histories.items():
        g = np.asarray(h["generation"], float)
        best = np.array([np.nan if v is None else v for v in h["best"]], float)
        mean = np.array([np.nan if v is None else v for v in h["mean"]], float)
        (line,) = ax.plot(g, best, marker="o", ms=3, label=f"{name}: best")
        ax.plot(g, mean, ls="--", color=line.get_color(), label=f"{name}: mean of parents")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness Ō (Eq. 23, dimensionless)")
    ax.set_title("Fitness history")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def schedule_figure(schedule):
    """The six PID gains of a :class:`~dualaxis.tuning.GainSchedule` against angle."""
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8), constrained_layout=True)
    names = (("kp", "V/m"), ("ki", "V/(m·s)"), ("kd", "V·s/m"))
    a = np.asarray(schedule.angles_deg)
    for j, (ax, (n, unit)) in enumerate(zip(axes, names, strict=True)):
        ax.semilogy(a, schedule.gains[:, j], "o-", label=f"{n}_x")
        ax.semilogy(a, schedule.gains[:, 3 + j], "s-", label=f"{n}_y")
        ax.set_xlabel("contour angle θ (deg)")
        ax.set_ylabel(f"{n} ({unit})")
        ax.grid(True, alpha=0.3, which="both")
        ax.legend()
    fig.suptitle("Gain schedule")
    return fig
