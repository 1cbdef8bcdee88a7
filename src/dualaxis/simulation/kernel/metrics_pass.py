"""The metrics stage of the compiled loop: step and contour metrics accumulated in the pass.

Instead of storing time series, the metrics pass keeps, per candidate, what
:func:`dualaxis.simulation.metrics.response_metrics` would compute from them: the first 10 % / 90 %
crossings and the last exit from the settling band (2 % of the target unless a
half-width in m is given: :func:`kernel_targets`; interpolated as
:func:`dualaxis.simulation.metrics.step_info`), the peaks with NaN as sticky as ``np.max``, and the
trapezoid integrals of the outputs, of ``x y`` and of the contour error. Memory is
independent of the duration. :func:`metrics_from_raw` assembles the
:class:`~dualaxis.simulation.metrics.Metrics`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from dualaxis.simulation.metrics import AxisMetrics, Metrics, band_fraction, split_band

__all__ = [
    "N_RAW",
    "band_fractions",
    "kernel_targets",
    "metrics_finish",
    "metrics_from_raw",
    "metrics_init",
    "metrics_step",
]

# Layout of one candidate's row of raw metrics: per axis (offset 0 for x, _AXIS_N for
# y) the fields below, then the integrals.
_T_LO, _T_HI, _SETTLE, _RMAX, _PEAK, _PEAK_T, _FINAL = range(7)
_AXIS_N = 7
_INT_X, _INT_Y, _INT_XY, _EMAX, _INT_E2, _IAE = range(2 * _AXIS_N, 2 * _AXIS_N + 6)
N_RAW = 2 * _AXIS_N + 6

# Settings of the metrics pass, as in dualaxis.simulation.metrics.step_info's defaults.
# The settling band is not among them: its half-width per axis, as a fraction of the
# target, comes in at run time (``targets[2:4]``, :func:`band_fractions`).
_RISE_LO, _RISE_HI = 0.1, 0.9

# Rows of the per-axis step-metric state ``ma[axis]``: ``r`` of the current and the
# previous sample alternate between ``_M_R0`` and ``_M_R0 + 1``; ``_M_PENDING`` (column
# 0) counts the candidates that have not reached 90 % yet.
_M_LO, _M_HI, _M_LAST, _M_DLAST, _M_DNEXT, _M_TLO, _M_THI, _M_RMAX = range(8)
_M_R0 = 8  # and 9
_M_PENDING = 10
_M_ROWS = 11
# Rows of the accumulator array ``acc``.
(_SINT_X, _SINT_Y, _SINT_XY, _SEMAX, _SINT_E2, _SIAE, _PKX, _PKX_T, _PKY, _PKY_T, _XP, _YP) = range(
    12
)
_N_ACC = 12

_jit = njit(cache=True, fastmath=False, error_model="numpy")
_inline = njit(cache=True, inline="always", fastmath=False, error_model="numpy")


@_jit
def _crossing(k, level, r0, r1, t0, t1):
    """Time at which ``r`` reaches ``level`` between samples ``k-1`` and ``k``, linearly
    interpolated as ``metrics._crossing`` (``t1`` itself at ``k = 0``)."""
    if k == 0:
        return t1
    return t0 + (level - r0) / (r1 - r0) * (t1 - t0)


@_jit
def _settling(t0, t_last, t_next, last, final, d0, d1, band):
    """Settling time from the last exit from the band of half-width ``band`` (a fraction
    of the target; ``metrics.step_info``)."""
    if last < 0:
        return t0
    if last == final:
        return np.inf
    frac = (d0 - np.sign(d0) * band) / (d0 - d1)
    return t_last + frac * (t_next - t_last)


@_inline
def metrics_init(n):
    """The block's metric state: ``(ma (2, 11, n), acc (12, n))``."""
    ma = np.zeros((2, _M_ROWS, n))
    acc = np.zeros((_N_ACC, n))
    for a in range(2):
        for j in range(n):
            ma[a, _M_LAST, j] = -1.0
            ma[a, _M_TLO, j] = np.inf
            ma[a, _M_THI, j] = np.inf
            ma[a, _M_RMAX, j] = -np.inf
        ma[a, _M_PENDING, 0] = n
    for j in range(n):
        for row in (_PKX, _PKY, _SEMAX):
            acc[row, j] = -np.inf
    return ma, acc


@_inline
def metrics_step(ma, acc, k, nk, tk, tkm1, wt, yx, yy, eps, tx, ty, do_x, do_y, n, bx, by):
    """Accumulate sample ``k`` (time ``tk``, trapezoid weight ``wt``) of the block;
    ``bx``, ``by``: the settling bands' half-widths as fractions of the targets."""
    kf = float(k)
    for a in range(2):
        if not (do_x if a == 0 else do_y):
            continue
        tg = tx if a == 0 else ty
        ya = yx if a == 0 else yy
        band = bx if a == 0 else by
        # r of this sample and of the previous one alternate between two rows.
        rcur = ma[a, _M_R0 + (k & 1)]
        rold = ma[a, _M_R0 + 1 - (k & 1)]
        rmax, last = ma[a, _M_RMAX], ma[a, _M_LAST]
        dlast, dnext = ma[a, _M_DLAST], ma[a, _M_DNEXT]
        for j in range(n):
            # r = y / yfinal as metrics.step_info; its running maximum (from -inf, with
            # a sticky NaN as np.max); the last exit from the band |r - 1| < band (NaN
            # counts as outside). Selects, not branches: this pass vectorises.
            r = ya[j] / tg
            rcur[j] = r
            rm = rmax[j]
            rmax[j] = r if (rm == rm) & (not (r <= rm)) else rm
            dev = r - 1.0
            outside = not (abs(dev) < band)
            lj = last[j]
            last[j] = kf if outside else lj
            dlast[j] = dev if outside else dlast[j]
            dnext[j] = dev if (not outside) & (lj == kf - 1.0) else dnext[j]
        if ma[a, _M_PENDING, 0] > 0.0:
            # First reaching of 10 % / 90 %, interpolated as metrics._crossing; skipped
            # once every candidate of the block has reached 90 %.
            for j in range(n):
                r = rcur[j]
                if ma[a, _M_LO, j] == 0.0 and r >= _RISE_LO:
                    ma[a, _M_LO, j] = 1.0
                    ma[a, _M_TLO, j] = _crossing(k, _RISE_LO, rold[j], r, tkm1, tk)
                if ma[a, _M_HI, j] == 0.0 and r >= _RISE_HI:
                    ma[a, _M_HI, j] = 1.0
                    ma[a, _M_THI, j] = _crossing(k, _RISE_HI, rold[j], r, tkm1, tk)
                    ma[a, _M_PENDING, 0] -= 1.0
    for j in range(n):
        # Peaks with a sticky NaN, as np.max / np.argmax (the first NaN wins); they
        # start at -inf.
        ax, ay, ae = abs(yx[j]), abs(yy[j]), abs(eps[j])
        pk = acc[_PKX, j]
        if pk == pk and not (ax <= pk):
            acc[_PKX, j] = ax
            acc[_PKX_T, j] = tk
        pk = acc[_PKY, j]
        if pk == pk and not (ay <= pk):
            acc[_PKY, j] = ay
            acc[_PKY_T, j] = tk
        em = acc[_SEMAX, j]
        if em == em and not (ae <= em):
            acc[_SEMAX, j] = ae
    for j in range(n):
        x, y, e = yx[j], yy[j], eps[j]
        # Trapezoid rule as a weighted sum, sum_k w_k f_k (vectorises).
        acc[_SINT_X, j] += wt * x
        acc[_SINT_Y, j] += wt * y
        acc[_SINT_XY, j] += wt * (x * y)
        acc[_SINT_E2, j] += wt * (e * e)
        acc[_SIAE, j] += wt * abs(e)
    if k == nk - 1:
        for j in range(n):
            acc[_XP, j] = yx[j]
            acc[_YP, j] = yy[j]


@_inline
def metrics_finish(ma, acc, t, i0, n, raw, bx, by):
    """Write the block's raw metrics into ``raw[i0 : i0 + n]`` (``bx``, ``by`` as for
    :func:`metrics_step`)."""
    nk = t.size
    for j in range(n):
        i = i0 + j
        for a in range(2):
            o = a * _AXIS_N
            raw[i, o + _T_LO] = ma[a, _M_TLO, j]
            raw[i, o + _T_HI] = ma[a, _M_THI, j]
            raw[i, o + _RMAX] = ma[a, _M_RMAX, j]
            last = int(ma[a, _M_LAST, j])
            nxt = min(last + 1, nk - 1)
            d0, d1 = ma[a, _M_DLAST, j], ma[a, _M_DNEXT, j]
            band = bx if a == 0 else by
            raw[i, o + _SETTLE] = _settling(
                t[0], t[max(last, 0)], t[nxt], last, nk - 1, d0, d1, band
            )
        raw[i, _PEAK] = acc[_PKX, j]
        raw[i, _PEAK_T] = acc[_PKX_T, j]
        raw[i, _AXIS_N + _PEAK] = acc[_PKY, j]
        raw[i, _AXIS_N + _PEAK_T] = acc[_PKY_T, j]
        raw[i, _FINAL] = acc[_XP, j]
        raw[i, _AXIS_N + _FINAL] = acc[_YP, j]
        raw[i, _INT_X] = acc[_SINT_X, j]
        raw[i, _INT_Y] = acc[_SINT_Y, j]
        raw[i, _INT_XY] = acc[_SINT_XY, j]
        raw[i, _EMAX] = acc[_SEMAX, j]
        raw[i, _INT_E2] = acc[_SINT_E2, j]
        raw[i, _IAE] = acc[_SIAE, j]


def metrics_from_raw(raw: np.ndarray, t: np.ndarray, targets: tuple[float, float]) -> Metrics:
    """Assemble :class:`~dualaxis.simulation.metrics.Metrics` from the kernel's raw accumulators."""
    tf = t[-1] - t[0]
    nb = raw.shape[0]
    axes = []
    for o, tgt in ((0, targets[0]), (_AXIS_N, targets[1])):
        commanded = tgt != 0.0
        if commanded:
            t_hi = raw[:, o + _T_HI]
            reached = np.isfinite(t_hi)
            rise = np.full(nb, np.inf)
            rise[reached] = t_hi[reached] - raw[reached, o + _T_LO]
            settle = raw[:, o + _SETTLE].copy()
            overshoot = 100.0 * np.maximum(0.0, raw[:, o + _RMAX] - 1.0)
        else:
            rise, settle, overshoot = (np.full(nb, np.nan) for _ in range(3))
        axes.append(
            AxisMetrics(
                rise_time=rise,
                settling_time=settle,
                overshoot=overshoot,
                steady_state_error=np.abs(tgt - raw[:, o + _FINAL]),
                peak=raw[:, o + _PEAK].copy(),
                peak_time=raw[:, o + _PEAK_T].copy(),
                commanded=np.full(nb, commanded),
            )
        )
    return Metrics(
        x=axes[0],
        y=axes[1],
        cross_covariance=raw[:, _INT_XY] / tf - raw[:, _INT_X] * raw[:, _INT_Y] / tf**2,
        contour={
            "max": raw[:, _EMAX].copy(),
            "rms": np.sqrt(raw[:, _INT_E2] / tf),
            "iae": raw[:, _IAE].copy(),
        },
    )


def band_fractions(targets: tuple[float, float], band: Any = None) -> tuple[float, float]:
    """The settling bands' half-widths as fractions of the targets, as the kernel takes
    them: ``band`` (m, one number or ``(x, y)``) divided by ``|target|``; ``None``: the
    paper's 2 % (:data:`~dualaxis.simulation.metrics.SETTLING_FRACTION`). An uncommanded axis (target 0) gets 2 % (unused).
    """
    return tuple(  # type: ignore[return-value]
        band_fraction(tg, b) for tg, b in zip(targets, split_band(band), strict=True)
    )


def kernel_targets(targets: tuple[float, float], band: Any = None) -> np.ndarray:
    """The kernel's ``targets`` argument: ``[tx, ty, band_x, band_y]`` (m, m, fractions)."""
    return np.array([*targets, *band_fractions(targets, band)], dtype=float)


def axis_commanded(target: float) -> bool:
    """Whether an axis with commanded final position ``target`` (m) gets step metrics."""
    return target != 0.0 and math.isfinite(target)
