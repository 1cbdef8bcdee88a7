"""Step-response metrics of python-control's ``step_info``, batched over candidates.

Step metrics (:func:`step_info`)
    The definitions of python-control's ``control.timeresp.step_info``, with ``yfinal``
    the *commanded* final value (not the last sample or the DC gain):

    * ``RiseTime``: time from the first reaching of 10 % to the first reaching of 90 %
      of ``yfinal``; ``inf`` if 90 % is never reached.
    * ``SettlingTime``: time (from ``t[0]``) of the last exit from the band
      ``|y/yfinal - 1| < 2 %``; ``inf`` if the last sample is still outside the band.
    * ``Overshoot``: ``100 max(0, max(y/yfinal) - 1)`` in %; ``Undershoot``:
      ``100 max(0, -min(y/yfinal))`` in %.
    * ``Peak``: ``max |y|``; ``PeakTime``: the (first) sample time of that peak.
    * ``SettlingMin``/``SettlingMax``: extremes of ``y`` from the first sample at or above
      90 % on, each widened to include ``yfinal`` (NaN if 90 % is never reached).
    * ``SteadyStateValue``: ``yfinal``.

    One deliberate difference: python-control reports the grid sample at or after each
    crossing; here the crossing times (10 %, 90 %, and the last exit from the band) are
    **linearly interpolated** between the two samples that bracket them. The metrics are
    then continuous functions of the controller gains (grid-sampled times jump by a
    whole sample), which an optimiser needs. On a grid of step ``dt`` the two definitions
    differ by less than ``dt`` per crossing.

    Where ``yfinal`` is zero or not finite every metric relative to it is NaN; ``Peak`` and
    ``PeakTime`` are still reported. NaN samples count as outside the settling band.
"""

from __future__ import annotations

import math

import numpy as np

from dualaxis.core.errors import DesignError

__all__ = ["STEP_INFO_KEYS", "batched_signals", "step_info"]


STEP_INFO_KEYS = (
    "RiseTime",
    "SettlingTime",
    "SettlingMin",
    "SettlingMax",
    "Overshoot",
    "Undershoot",
    "Peak",
    "PeakTime",
    "SteadyStateValue",
)


def batched_signals(t, *signals) -> tuple[np.ndarray, tuple[int, ...], list[np.ndarray]]:
    """Validate a time grid and signals on it; returns ``t``, the leading shape, and
    each signal reshaped to ``(N, K)``."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise DesignError(
            f"time grid must be a 1-D array of at least 2 samples, got shape {t.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise DesignError("time grid must be finite and strictly increasing")
    arrays = [np.asarray(s, dtype=float) for s in signals]
    for a in arrays:
        if a.ndim == 0 or a.shape[-1] != t.size:
            raise DesignError(
                f"signal of shape {a.shape} does not match the time grid of {t.size} samples"
            )
    try:
        lead = np.broadcast_shapes(*(a.shape[:-1] for a in arrays))
    except ValueError:
        raise DesignError(
            f"signals of shapes {[a.shape for a in arrays]} do not share a batch shape"
        ) from None
    out = [np.broadcast_to(a, (*lead, t.size)).reshape(-1, t.size) for a in arrays]
    return t, lead, out


def _crossing(t: np.ndarray, r: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """First time each row of ``r`` (N, K) reaches ``level`` (``r >= level``), linearly
    interpolated between the bracketing samples; ``inf`` where it never does. Also returns
    the first sample index at or above the level (0 where never)."""
    mask = r >= level
    reached = mask.any(axis=1)
    i = np.argmax(mask, axis=1)
    prev = np.maximum(i - 1, 0)
    rows = np.arange(r.shape[0])
    r0, r1 = r[rows, prev], r[rows, i]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(i > 0, (level - r0) / (r1 - r0), 0.0)
    tc = t[prev] + frac * (t[i] - t[prev])
    return np.where(reached, tc, np.inf), i


def step_info(
    t,
    y,
    yfinal,
    *,
    settling_threshold: float = 0.02,
    rise_limits: tuple[float, float] = (0.1, 0.9),
) -> dict[str, np.ndarray]:
    """Step-response characteristics with python-control's keys and definitions.

    Parameters
    ----------
    t
        ``(K,)`` sample times, s, strictly increasing.
    y
        ``(B, K)`` or ``(K,)`` responses (any unit; m for an axis).
    yfinal
        Commanded final value, a scalar or ``(B,)``, same unit as ``y``.
    settling_threshold
        Half-width of the settling band as a fraction of ``yfinal`` (0.02 = 2 %; above 1
        for a band wider than the step).
    rise_limits
        Fractions of ``yfinal`` between which the rise time is measured.

    Returns
    -------
    dict
        ``RiseTime``, ``SettlingTime``, ``PeakTime`` (s); ``Overshoot``, ``Undershoot`` (%);
        ``Peak``, ``SettlingMin``, ``SettlingMax``, ``SteadyStateValue`` (unit of ``y``);
        each an array of the leading shape of ``y``. Crossing times are linearly
        interpolated between samples (see the module docstring).
    """
    lo, hi = (float(v) for v in rise_limits)
    if not (0.0 <= lo < hi <= 1.0):
        raise DesignError(f"rise_limits must satisfy 0 <= low < high <= 1, got {rise_limits!r}")
    thr = float(settling_threshold)
    if not (0.0 < thr < math.inf):
        raise DesignError(
            f"settling_threshold must be a positive fraction, got {settling_threshold!r}"
        )
    yf_arr = np.asarray(yfinal, dtype=float)
    y_arr = np.asarray(y, dtype=float)
    t, lead, (Y,) = batched_signals(t, y_arr)
    try:
        yf = np.broadcast_to(yf_arr, lead).reshape(-1)
    except ValueError:
        raise DesignError(
            f"yfinal of shape {yf_arr.shape} does not match responses of shape {y_arr.shape}"
        ) from None
    n, k = Y.shape
    rows = np.arange(n)
    valid = np.isfinite(yf) & (yf != 0.0)
    safe = np.where(valid, yf, 1.0)
    r = Y / safe[:, None]  # response normalised by the command

    t_lo, _ = _crossing(t, r, lo)
    t_hi, i_hi = _crossing(t, r, hi)
    reached = np.isfinite(t_hi)
    with np.errstate(invalid="ignore"):  # inf - inf where neither level is reached
        rise = np.where(reached, t_hi - t_lo, np.inf)

    dev = r - 1.0
    outside = ~(np.abs(dev) < thr)  # NaN counts as outside
    any_out = outside.any(axis=1)
    last = k - 1 - np.argmax(outside[:, ::-1], axis=1)
    nxt = np.minimum(last + 1, k - 1)
    d0, d1 = dev[rows, last], dev[rows, nxt]
    with np.errstate(invalid="ignore", divide="ignore"):  # rows with last == k - 1 are inf
        frac = (d0 - np.sign(d0) * thr) / (d0 - d1)
        t_exit = t[last] + frac * (t[nxt] - t[last])
    settling = np.where(~any_out, t[0], np.where(last == k - 1, np.inf, t_exit))

    # SettlingMin/Max over y[i_hi:], without a Python loop: mask the samples before i_hi.
    after = np.arange(k)[None, :] >= i_hi[:, None]
    s_min = np.minimum(np.where(after, Y, np.inf).min(axis=1), yf)
    s_max = np.maximum(np.where(after, Y, -np.inf).max(axis=1), yf)

    # "+ 0.0" turns a -0.0 into 0.0 for clean reports.
    overshoot = 100.0 * np.maximum(0.0, r.max(axis=1) - 1.0) + 0.0
    undershoot = 100.0 * np.maximum(0.0, -r.min(axis=1)) + 0.0
    ip = np.argmax(np.abs(Y), axis=1)
    peak = np.abs(Y[rows, ip])

    nan = np.nan
    out = {
        "RiseTime": np.where(valid, rise, nan),
        "SettlingTime": np.where(valid, settling, nan),
        "SettlingMin": np.where(valid & reached, s_min, nan),
        "SettlingMax": np.where(valid & reached, s_max, nan),
        "Overshoot": np.where(valid, overshoot, nan),
        "Undershoot": np.where(valid, undershoot, nan),
        "Peak": peak,
        "PeakTime": t[ip],
        "SteadyStateValue": np.where(valid, yf, nan),
    }
    return {key: out[key].reshape(lead) for key in STEP_INFO_KEYS}
