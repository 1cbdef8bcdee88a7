"""Step-response and contour metrics, batched over candidates.

Every function reduces along the last (time) axis and keeps the leading dimensions, so a
``(B, K)`` response gives ``(B,)`` metrics and a ``(K,)`` response gives 0-d arrays. The
time grid ``t`` is shared, shape ``(K,)``, in s.

Step metrics: :func:`step_info` (:mod:`.step_info`).

Axis metrics for a move along a line (:func:`axis_step_metrics`)
    A step at angle theta commands ``A cos(theta)`` on X and ``A sin(theta)`` on Y. At
    theta = 0 deg the Y axis, and at theta = +-90 deg the X axis, is *not commanded*
    (target exactly 0): its rise time, settling time and overshoot are undefined and
    reported as NaN with ``commanded = False``; its ``steady_state_error`` is ``|y[-1]|``
    and its ``peak`` is ``max |y|`` (the largest excursion the coupling caused). For a
    commanded axis ``steady_state_error = |target - y[-1]|`` and ``peak = max |y|``.

Contour and coupling metrics
    :func:`cross_covariance` is the paper's ``C_xy`` (Eq. 21) and :func:`contour_stats`
    gives the maximum, RMS and integral of the absolute contour error. Integrals use the
    trapezoid rule over the sample grid and ``t_f = t[-1] - t[0]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.core.jsonio import finite_or_none
from dualaxis.simulation.step_info import STEP_INFO_KEYS, batched_signals, step_info


def _trapezoid(y: Any, x: Any, axis: int = -1) -> Any:
    """``scipy.integrate.trapezoid(y, x, axis=axis)`` for float arrays and a 1-D grid
    ``x``: the same operations, so the same values (importing scipy.integrate costs
    ~0.5 s of every command's start)."""
    y = np.asarray(y, dtype=float)
    x = np.asarray(x, dtype=float)
    nd = y.ndim
    slice1 = [slice(None)] * nd
    slice2 = [slice(None)] * nd
    slice1[axis] = slice(1, None)
    slice2[axis] = slice(None, -1)
    d = x[1:] - x[:-1]
    slice3: list[Any] = [None] * nd
    slice3[axis] = slice(None)
    d = d[tuple(slice3)]
    return np.sum(d * (y[tuple(slice1)] + y[tuple(slice2)]) / 2.0, axis=axis, dtype=float)


__all__ = [
    "SETTLING_FRACTION",
    "STEP_INFO_KEYS",
    "AxisMetrics",
    "Metrics",
    "PathContour",
    "axis_step_metrics",
    "band_fraction",
    "contour_stats",
    "cross_covariance",
    "drive_effort",
    "path_contour_stats",
    "response_metrics",
    "split_band",
    "step_info",
]


@dataclass(frozen=True)
class AxisMetrics:
    """Step metrics of one axis for ``B`` candidates; every field is a ``(B,)`` array.

    Attributes
    ----------
    rise_time : 10-90 % rise time, s (NaN if not commanded, inf if 90 % never reached)
    settling_time : 2 % settling time, s (NaN if not commanded, inf if not settled)
    overshoot : overshoot, % of the target (NaN if not commanded)
    steady_state_error : ``|target - y[-1]|``, unit of the axis (m)
    peak : ``max |y|``, unit of the axis (for an uncommanded axis, its peak deviation)
    peak_time : time of ``peak``, s
    commanded : whether the move commands this axis (target != 0)
    """

    rise_time: np.ndarray
    settling_time: np.ndarray
    overshoot: np.ndarray
    steady_state_error: np.ndarray
    peak: np.ndarray
    peak_time: np.ndarray
    commanded: np.ndarray

    def to_dict(self, i: int = 0) -> dict:
        """Plain-python values of candidate ``i``; non-finite floats become ``None``."""
        out: dict = {
            name: finite_or_none(getattr(self, name)[i])
            for name in (
                "rise_time",
                "settling_time",
                "overshoot",
                "steady_state_error",
                "peak",
                "peak_time",
            )
        }
        out["commanded"] = bool(self.commanded[i])
        return out


#: The default settling band: 2 % of the target (the paper's, python-control's).
SETTLING_FRACTION = 0.02


def split_band(band: Any) -> tuple[float | None, float | None]:
    """``(x, y)`` settling half-widths (m, or ``None``: 2 %) from one number, a pair or
    ``None``."""
    if band is None:
        return None, None
    if isinstance(band, tuple | list):
        if len(band) != 2:
            raise DesignError(f"settling band must be one number or (x, y) in m, got {band!r}")
        return (
            None if band[0] is None else float(band[0]),
            None if band[1] is None else float(band[1]),
        )
    return float(band), float(band)


def band_fraction(target: float, band: float | None) -> float:
    """The settling band's half-width as a fraction of ``target``: ``band / |target|``
    (``band`` in m), or 2 % where ``band`` is ``None`` or the axis is uncommanded
    (``target`` 0, no settling time)."""
    if band is None or target == 0.0:
        return SETTLING_FRACTION
    b = float(band)
    if not (math.isfinite(b) and b > 0.0):
        raise DesignError(f"settling band must be a positive length in m, got {band!r}")
    # A band wider than the step is a fraction above 1: settled wherever it stays within.
    return b / abs(float(target))


def axis_step_metrics(t, y, target, band: float | None = None) -> AxisMetrics:
    """Step metrics of one axis toward ``target``.

    Parameters
    ----------
    t
        ``(K,)`` sample times, s.
    y
        ``(B, K)`` (or ``(K,)``, treated as ``B = 1``) axis positions, m.
    target
        Commanded final position, m: a scalar or ``(B,)``. Exactly 0 marks an axis the
        move does not command (see the module docstring).
    band
        Half-width of the settling band, m; ``None``: 2 % of the target
        (:func:`band_fraction`).
    """
    y2 = np.asarray(y, dtype=float)
    if y2.ndim == 1:
        y2 = y2[None, :]
    if y2.ndim != 2:
        raise DesignError(f"axis response must have shape (B, K), got {y2.shape}")
    tgt = np.broadcast_to(np.asarray(target, dtype=float), y2.shape[:1])
    if not np.all(np.isfinite(tgt)):
        raise DesignError("axis target must be finite")
    thr = SETTLING_FRACTION
    if band is not None:
        fracs = {band_fraction(float(v), band) for v in np.unique(tgt)}
        if len(fracs) > 1:
            raise DesignError("a settling band in m needs one target per axis")
        thr = fracs.pop()
    # NaN rise/settling/overshoot where tgt == 0
    info = step_info(t, y2, tgt, settling_threshold=thr)
    return AxisMetrics(
        rise_time=info["RiseTime"],
        settling_time=info["SettlingTime"],
        overshoot=info["Overshoot"],
        steady_state_error=np.abs(tgt - y2[:, -1]),
        peak=info["Peak"],
        peak_time=info["PeakTime"],
        commanded=tgt != 0.0,
    )


def cross_covariance(t, x, y) -> np.ndarray:
    """The paper's cross-covariance of the two axes (Eq. 21),
    ``C_xy = (1/t_f) int x y dt - (1/t_f^2) int x dt int y dt``.

    Parameters
    ----------
    t
        ``(K,)`` sample times, s; ``t_f = t[-1] - t[0]``.
    x, y
        ``(B, K)`` or ``(K,)`` signals (m).

    Returns
    -------
    Array of the leading shape, in the product of the signals' units (m^2).
    """
    t, lead, (xs, ys) = batched_signals(t, x, y)
    tf = t[-1] - t[0]
    ixy = _trapezoid(xs * ys, t, axis=1)
    ix = _trapezoid(xs, t, axis=1)
    iy = _trapezoid(ys, t, axis=1)
    return (ixy / tf - ix * iy / tf**2).reshape(lead)


def contour_stats(t, eps) -> dict[str, np.ndarray]:
    """Size of a contour error signal.

    Parameters
    ----------
    t
        ``(K,)`` sample times, s.
    eps
        ``(B, K)`` or ``(K,)`` contour error, m.

    Returns
    -------
    dict
        ``max``: ``max |eps|`` (m); ``rms``: ``sqrt((1/t_f) int eps^2 dt)`` (m);
        ``iae``: ``int |eps| dt`` (m s); trapezoid rule, arrays of the leading shape.
    """
    t, lead, (e,) = batched_signals(t, eps)
    tf = t[-1] - t[0]
    return {
        "max": np.abs(e).max(axis=1).reshape(lead),
        "rms": np.sqrt(_trapezoid(e**2, t, axis=1) / tf).reshape(lead),
        "iae": _trapezoid(np.abs(e), t, axis=1).reshape(lead),
    }


@dataclass(frozen=True)
class PathContour:
    """The nearest-point contour error to a path over an evaluation window; ``(B,)`` arrays.

    ``d`` is the signed distance (m) of the true position from the path, positive left
    of the direction of travel (Eq. 1's sign; on a counter-clockwise circle ``d = R - r``,
    clockwise ``d = r - R``); ``w`` the window's weight of each sample (1 inside the
    evaluated part, 0 outside). See :func:`path_contour_stats` for the definitions.

    Attributes
    ----------
    max_abs : ``max |d|`` over the samples with ``w > 0``, m
    t_max_abs : the (first) time of that maximum, s
    min, max : ``min d`` and ``max d`` over the same samples, m
    rms : ``sqrt(int w d^2 dt / int w dt)``, m (trapezoid rule)
    iae : ``int w |d| dt``, m s
    lost : the compiled search lost the nearest point (a diverging run): its figures
        are NaN (:mod:`dualaxis.simulation.kernel.path_stage`)
    """

    max_abs: np.ndarray
    t_max_abs: np.ndarray
    min: np.ndarray
    max: np.ndarray
    rms: np.ndarray
    iae: np.ndarray
    lost: np.ndarray

    @property
    def range(self) -> np.ndarray:
        """``max d - min d`` (m): on a circle, the radial range about the nominal centre."""
        return self.max - self.min

    def figure(self, name: str) -> np.ndarray:
        """One figure by name: ``max_abs``, ``range``, ``rms``, ``iae``, ``min``, ``max``."""
        if name == "range":
            return self.range
        if name in ("max_abs", "rms", "iae", "min", "max"):
            return getattr(self, name)
        raise DesignError(
            f"unknown path figure {name!r}; choose max_abs, range, rms, iae, min or max"
        )

    def to_dict(self, i: int = 0) -> dict:
        """Candidate ``i``, JSON-ready (m, s, m s; non-finite -> ``None``)."""
        return {
            "max_abs_m": finite_or_none(self.max_abs[i]),
            "time_of_max_abs_s": finite_or_none(self.t_max_abs[i]),
            "min_m": finite_or_none(self.min[i]),
            "max_m": finite_or_none(self.max[i]),
            "range_m": finite_or_none(self.range[i]),
            "rms_m": finite_or_none(self.rms[i]),
            "iae_m_s": finite_or_none(self.iae[i]),
            "lost": bool(self.lost[i]),
        }


def path_contour_stats(t, signed, window=None) -> PathContour:
    """:class:`PathContour` of signed contour errors ``(B, K)`` (m) on the grid ``t``
    (s), with ``(K,)`` window weights (default all 1): the numpy definition of the
    compiled path stage's figures."""
    t, lead, (d,) = batched_signals(t, signed)
    w = np.ones(t.size) if window is None else np.asarray(window, float)
    inside = w > 0
    nb = d.shape[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        if np.any(inside):
            a = np.abs(d[:, inside])
            maxabs = a.max(axis=1)
            t_max = t[inside][np.argmax(a, axis=1)]
            lo, hi = d[:, inside].min(axis=1), d[:, inside].max(axis=1)
        else:
            maxabs = t_max = lo = hi = np.full(nb, np.nan)
        total = _trapezoid(w, t)
        rms = np.sqrt(_trapezoid(w * d * d, t, axis=1) / total)
        iae = _trapezoid(w * np.abs(d), t, axis=1)
    nan = ~np.isfinite(maxabs)
    t_max = np.where(nan, np.nan, t_max)
    return PathContour(
        max_abs=maxabs.reshape(lead),
        t_max_abs=t_max.reshape(lead),
        min=lo.reshape(lead),
        max=hi.reshape(lead),
        rms=rms.reshape(lead),
        iae=iae.reshape(lead),
        lost=np.zeros(nb, bool).reshape(lead),
    )


@dataclass(frozen=True)
class Metrics:
    """All metrics of a batched step run; arrays are ``(B,)``.

    Attributes
    ----------
    x, y : per-axis step metrics
    cross_covariance : ``C_xy`` of the axis positions, m^2
    contour : :func:`contour_stats` of the Eq. 1 contour error (``max``, ``rms`` in m,
        ``iae`` in m s)
    path : the nearest-point contour error to a path (:class:`PathContour`), when the
        metrics were asked for one (``simulate_metrics(..., path=)``), else ``None``
    """

    x: AxisMetrics
    y: AxisMetrics
    cross_covariance: np.ndarray
    contour: dict[str, np.ndarray]
    path: PathContour | None = None

    def with_path(self, path: PathContour) -> Metrics:
        """The same metrics with ``path`` figures."""
        return replace(self, path=path)

    @property
    def batch_size(self) -> int:
        return int(self.cross_covariance.shape[0])

    def to_dict(self, i: int = 0) -> dict:
        """JSON-ready plain-python metrics of candidate ``i``; non-finite values are ``None``."""
        if not -self.batch_size <= i < self.batch_size:
            raise DesignError(f"candidate index {i} out of range for a batch of {self.batch_size}")
        return {
            "axes": {"x": self.x.to_dict(i), "y": self.y.to_dict(i)},
            "cross_covariance": finite_or_none(self.cross_covariance[i]),
            "contour_error": {k: finite_or_none(self.contour[k][i]) for k in ("max", "rms", "iae")},
            **({} if self.path is None else {"path_contour_error": self.path.to_dict(i)}),
        }


def response_metrics(result, targets: tuple[float, float], band: Any = None) -> Metrics:
    """Metrics of a :class:`~dualaxis.simulation.SimulationResult` of a step move.

    Parameters
    ----------
    result
        A batched simulation (arrays ``(B, K+1)``).
    targets
        Commanded final positions ``(x, y)`` in m, as :attr:`StepScenario.targets`;
        an exact 0 marks an uncommanded axis.
    band
        Half-width of the settling band, m: one number or ``(x, y)``; ``None``: 2 % of
        each target.
    """
    tx, ty = targets
    bx, by = split_band(band)
    return Metrics(
        x=axis_step_metrics(result.t, result.x, tx, bx),
        y=axis_step_metrics(result.t, result.y, ty, by),
        cross_covariance=np.atleast_1d(cross_covariance(result.t, result.x, result.y)),
        contour={
            k: np.atleast_1d(v) for k, v in contour_stats(result.t, result.contour_error).items()
        },
    )


def drive_effort(result: Any, limits: tuple[float, float]) -> dict[str, dict[str, np.ndarray]]:
    """What a run asks of each drive, per axis (arrays of ``(B,)``).

    Parameters
    ----------
    result
        A :class:`~dualaxis.simulation.SimulationResult` (its ``u_x``/``u_y`` are the
        applied commands, its ``x``/``y`` the true positions).
    limits
        Largest command each drive can give, V (``inf``: unlimited); a sample whose
        command reaches it (to 1e-9 relative) counts as saturated.

    Returns
    -------
    dict
        ``{"x": {...}, "y": {...}}`` with ``u_peak`` (V), ``u_rms`` (V, trapezoid rule),
        ``saturated_time`` (s: samples at the limit times the sample time),
        ``v_peak`` (m/s) and ``a_peak`` (m/s^2) of the true position by first and second
        differences.
    """
    t = np.asarray(result.t, dtype=float)
    h = float(t[1] - t[0])
    tf = t[-1] - t[0]
    out = {}
    for axis, u, pos, lim in (
        ("x", result.u_x, result.x, limits[0]),
        ("y", result.u_y, result.y, limits[1]),
    ):
        u = np.atleast_2d(u)
        pos = np.atleast_2d(pos)
        v = np.diff(pos, axis=1) / h
        a = np.diff(v, axis=1) / h
        at_limit = np.abs(u) >= lim * (1.0 - 1e-9) if np.isfinite(lim) else np.zeros(u.shape, bool)
        out[axis] = {
            "u_peak": np.abs(u).max(axis=1),
            "u_rms": np.sqrt(_trapezoid(u**2, t, axis=1) / tf),
            "saturated_time": at_limit.sum(axis=1) * h,
            "v_peak": np.abs(v).max(axis=1) if v.shape[1] else np.zeros(u.shape[0]),
            "a_peak": np.abs(a).max(axis=1) if a.shape[1] else np.zeros(u.shape[0]),
        }
    return out
