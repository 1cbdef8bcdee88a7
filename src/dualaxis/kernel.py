"""Compiled batched simulation of the dual-axis loop (numba), and step metrics in one pass.

This is the fast path behind the tuner. It runs *exactly* the update order of the numpy
reference :func:`dualaxis.simulation.simulate` — at each sample ``k``: measure
``y = C s``, tracking errors, Eq. 1 contour error with ``theta[k]``, compensator, the two
2-DOF PIDs with their feed-forward ``+C_x d`` / ``-C_y d``, conditional-integration
anti-windup and saturation, then the ZOH plant update — with the same floating-point
expressions, so the two agree to rounding (the tests ask for 1e-9 relative). The one
deliberate difference is the hidden layer's ``tanh``, computed by :func:`_tanh` (within
3 ulp of numpy's) so that it vectorises. Design, profile and measured figures:
``docs/performance.md``.

Entry points
------------
:func:`simulate_kernel`
    Full time series, a :class:`~dualaxis.simulation.SimulationResult` like the reference.
:func:`simulate_metrics`
    A metrics-only pass that stores no time series and returns the same
    :class:`~dualaxis.metrics.Metrics` as ``metrics.evaluate(simulate(...), targets)``:
    crossing times, last exit from the settling band, peaks, and the trapezoid integrals
    of ``C_xy`` and of the contour error are accumulated while the loop runs.
:func:`run` / :func:`run_metrics`
    Dispatch on ``engine="auto" | "kernel" | "numpy"``.

Coverage and fallback
---------------------
Every configuration the reference simulates is compiled: any strictly proper plant order
per axis (second-order axes — the paper's — take a scalar fast path, others a generic
state-vector path), the three PID forms or any setpoint weights ``(b, c)``, finite or
infinite derivative filter, with or without output limit, and the ``none``, ``pid`` and
``neural`` (any hidden size) compensators, on steps or trajectories with time-varying
``theta``, with or without per-sample gain schedules (``scheduled_gains``). Compensator *subclasses* (which could change the law, for example the
activation) are not assumed to behave like their base: ``engine="auto"`` then falls back to
the reference, and ``engine="kernel"`` refuses with a :class:`~dualaxis.errors.DesignError`.
If numba cannot be imported, ``auto`` uses the reference too.

Compilation
-----------
One compiled function (:func:`_kernel`) serves every configuration: the compensator kind
is an integer code, plants are 2-D/1-D float arrays, settings are float arrays, and the
mode (time series or metrics) is an integer, so there is one signature to compile. It is
compiled on the first call (several seconds) and cached next to this module
(``cache=True``), so later processes only load it. Blocks of candidates run in
parallel (``prange``); ``fastmath`` is off so that results match the reference to
rounding.
"""

from __future__ import annotations

import math

import numpy as np

from .compensators import NeuralCompensator, NoCompensator, PIDCompensator
from .errors import DesignError
from .metrics import AxisMetrics, Metrics, evaluate
from .scenarios import Reference, StepScenario
from .simulation import SimulationResult, simulate
from .system import DualAxisSystem

try:  # numba is a hard dependency, but keep the reference usable without it
    from numba import get_num_threads, njit, prange, set_num_threads

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    HAVE_NUMBA = False

__all__ = [
    "ENGINES",
    "HAVE_NUMBA",
    "kernel_supports",
    "run",
    "run_metrics",
    "simulate_kernel",
    "simulate_metrics",
]

ENGINES = ("auto", "kernel", "numpy")

# Integer codes of the compensator kinds inside the kernel.
_NONE, _PID, _NEURAL = 0, 1, 2
_KIND_CODE = {NoCompensator: _NONE, PIDCompensator: _PID, NeuralCompensator: _NEURAL}

# Kernel modes.
_SERIES, _METRICS = 0, 1

# Layout of one candidate's row of raw metrics (``_kernel`` in metrics mode): per axis
# (offset 0 for x, _AXIS_N for y) the fields below, then the integrals.
_T_LO, _T_HI, _SETTLE, _RMAX, _PEAK, _PEAK_T, _FINAL = range(7)
_AXIS_N = 7
_INT_X, _INT_Y, _INT_XY, _EMAX, _INT_E2, _IAE = range(2 * _AXIS_N, 2 * _AXIS_N + 6)
_N_RAW = 2 * _AXIS_N + 6

# Settings of the metrics pass, as in dualaxis.metrics.step_info's defaults.
_RISE_LO, _RISE_HI, _BAND = 0.1, 0.9, 0.02

#: Candidates advanced together by one thread (see _block).
_BLOCK = 16

# Rows of a block's state array ``st`` (one column per candidate).
(
    _SX0,
    _SX1,
    _SY0,
    _SY1,
    _IX,
    _DX,
    _VX,
    _IY,
    _DY,
    _VY,
    _IC,
    _DC,
    _EC,
    _XP,
    _YP,
    _SINT_X,
    _SINT_Y,
    _SINT_XY,
    _SEMAX,
    _SINT_E2,
    _SIAE,
    _PKX,
    _PKX_T,
    _PKY,
    _PKY_T,
    _A0,
) = range(26)
_N_ST = 26
# Rows of the per-step work array ``wk``.
_YX, _YY, _EXK, _EYK, _EPS, _D, _UX, _UY = range(8)
_N_WK = 8
# Rows of the per-axis step-metric state ``ma[axis]``.
_M_RPREV, _M_LO, _M_HI, _M_LAST, _M_DLAST, _M_DNEXT, _M_TLO, _M_THI, _M_RMAX = range(9)

# Constants of _tanh: fdlibm's split of ln 2, Taylor coefficients 1/(m+2)! of expm1, 2^n.
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00
_C = np.array([1.0 / math.factorial(m + 2) for m in range(12)])
_POW2 = np.array([2.0**m for m in range(65)])


def kernel_supports(system: DualAxisSystem) -> bool:
    """Whether the compiled kernel implements ``system`` exactly (else use the reference)."""
    return HAVE_NUMBA and type(system.compensator) in _KIND_CODE


# --------------------------------------------------------------------------------------
# The compiled kernel
# --------------------------------------------------------------------------------------
# Helpers take and return scalars only: passing arrays to a function inside the time loop
# costs reference-count updates, which two threads then fight over.
if HAVE_NUMBA:
    _jit = njit(cache=True, fastmath=False, error_model="numpy")

    @_jit
    def _tanh(z):
        """``tanh(z)`` to within 3 ulp, branch-free so that a loop of it vectorises.

        ``tanh|z| = E / (E + 2)`` with ``E = expm1(2|z|)``; ``expm1`` by Cody-Waite range
        reduction ``2|z| = n ln2 + r``, ``|r| <= ln2/2``, a degree-13 Taylor polynomial
        (truncation below 1e-17 relative) and an exact table power ``2^n``. Beyond
        ``2|z| = 44`` the result rounds to 1. NaN propagates.
        """
        u = 2.0 * abs(z)
        uc = u if u <= 44.0 else 44.0  # also maps NaN to 44 (restored at the end)
        nf = math.floor(uc * _INV_LN2 + 0.5)
        r = (uc - nf * _LN2_HI) - nf * _LN2_LO
        # Estrin-style evaluation of expm1(r) = r + r^2 (1/2! + r/3! + ... + r^11/13!).
        r2 = r * r
        r4 = r2 * r2
        r8 = r4 * r4
        p01 = _C[0] + r * _C[1]
        p23 = _C[2] + r * _C[3]
        p45 = _C[4] + r * _C[5]
        p67 = _C[6] + r * _C[7]
        p89 = _C[8] + r * _C[9]
        pab = _C[10] + r * _C[11]
        p03 = p01 + r2 * p23
        p47 = p45 + r2 * p67
        p8b = p89 + r2 * pab
        p = (p03 + r4 * p47) + r8 * p8b
        em = r + r2 * p
        s = _POW2[int(nf)]
        e = s * em + (s - 1.0)
        th = math.copysign(e / (e + 2.0), z)
        return th if z == z else z

    @_jit
    def _crossing(k, level, r0, r1, t0, t1):
        """Time at which ``r`` reaches ``level`` between samples ``k-1`` and ``k``, linearly
        interpolated as ``metrics._crossing`` (``t1`` itself at ``k = 0``)."""
        if k == 0:
            return t1
        return t0 + (level - r0) / (r1 - r0) * (t1 - t0)

    @_jit
    def _settling(t0, t_last, t_next, last, final, d0, d1):
        """Settling time from the last exit from the band (``metrics.step_info``)."""
        if last < 0:
            return t0
        if last == final:
            return np.inf
        frac = (d0 - np.sign(d0) * _BAND) / (d0 - d1)
        return t_last + frac * (t_next - t_last)

    @_jit
    def _block(
        i0,
        i1,
        ax,
        bx,
        cx,
        ay,
        by,
        cy,
        gains,
        ctrl,
        kind,
        pc,
        comp,
        h,
        t,
        rx,
        ry,
        sn,
        cs,
        tw,
        gain_sched,
        mode,
        targets,
        out,
        raw,
    ):
        """Simulate candidates ``i0 .. i1-1`` together: time outside, candidates inside.

        A single candidate's sample is one long dependency chain (measure, errors,
        compensator, PID, plant) that leaves the CPU mostly idle. Advancing a block of
        independent candidates per sample lets their chains overlap, and short passes
        over unit-stride rows of block-local arrays let LLVM vectorise several of them
        (the measurement, errors, network layers and its ``tanh``, the plant update and
        the integrals). Each sample: (A) measure, errors, Eq. 1; (B) compensator;
        (C) PIDs; (D) time series or metrics; (E) plant update.

        Writes the series (mode 0) into ``out[:, i, :]`` or the raw metrics (mode 1)
        into ``raw[i, :]``.
        """
        n = i1 - i0
        nk = t.size
        nx, ny = ax.shape[0], ay.shape[0]
        bwx, cwx, tfx, limx = ctrl[0, 0], ctrl[0, 1], ctrl[0, 2], ctrl[0, 3]
        bwy, cwy, tfy, limy = ctrl[1, 0], ctrl[1, 1], ctrl[1, 2], ctrl[1, 3]
        denx, deny = tfx + h, tfy + h
        tfc = comp[0]
        denc = tfc + h
        nh = int(comp[1])
        lam, hb = comp[2], 0.5 * comp[3]
        tx, ty = targets[0], targets[1]
        metrics = mode == _METRICS
        do_x = metrics and tx != 0.0 and math.isfinite(tx)
        do_y = metrics and ty != 0.0 and math.isfinite(ty)
        # Per-sample gains shared by all candidates (gain scheduling), else per candidate.
        scheduled = gain_sched.shape[0] > 0

        # Block-local copies, one row per quantity and one column per candidate, so that
        # every pass below reads and writes unit-stride rows of a few arrays (what LLVM
        # vectorises): gains, compensator parameters, states, per-sample work values.
        gk = np.empty((6, n))
        for j in range(n):
            for c in range(6):
                gk[c, j] = gains[i0 + j, c]
        npc = pc.shape[1]
        cp = np.empty((npc, n))
        for j in range(n):
            for c in range(npc):
                cp[c, j] = pc[i0 + j, c]
        st = np.zeros((_N_ST, n))
        wk = np.zeros((_N_WK, n))
        # Hidden-layer inputs and outputs, [q * n + j]; two flat arrays (not one array
        # updated in place, nor a reshaped view) are what LLVM vectorises.
        zin = np.zeros(max(nh, 1) * n)
        zout = np.zeros(max(nh, 1) * n)
        ma = np.zeros((2, 9, n))
        for a in range(2):
            for j in range(n):
                ma[a, _M_LAST, j] = -1.0
                ma[a, _M_TLO, j] = np.inf
                ma[a, _M_THI, j] = np.inf
                ma[a, _M_RMAX, j] = -np.inf
        for j in range(n):
            for row in (_PKX, _PKY, _SEMAX):
                st[row, j] = -np.inf
        if kind == _NEURAL:
            for j in range(n):
                st[_A0, j] = lam * _tanh(hb * cp[3 * nh, j])
        # Plant states: scalars in ``st`` for two second-order axes (the paper's), else
        # state vectors of any length.
        fast = nx == 2 and ny == 2
        sxv = np.zeros((n, nx))
        syv = np.zeros((n, ny))
        tmp = np.zeros(max(nx, ny))
        ax00 = ax01 = ax10 = ax11 = ay00 = ay01 = ay10 = ay11 = 0.0
        bx0 = bx1 = by0 = by1 = cx0 = cx1 = cy0 = cy1 = 0.0
        if fast:
            ax00, ax01, ax10, ax11 = ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1]
            ay00, ay01, ay10, ay11 = ay[0, 0], ay[0, 1], ay[1, 0], ay[1, 1]
            bx0, bx1, by0, by1 = bx[0], bx[1], by[0], by[1]
            cx0, cx1, cy0, cy1 = cx[0], cx[1], cy[0], cy[1]

        for k in range(nk):
            rxk, ryk, snk, csk, tk = rx[k], ry[k], sn[k], cs[k], t[k]
            tkm1 = t[k - 1] if k > 0 else tk
            wt = tw[k]
            if scheduled:
                for c in range(6):
                    for j in range(n):
                        gk[c, j] = gain_sched[k, c]
            # (A) Measure y = C s, tracking errors, Eq. 1.
            if fast:
                for j in range(n):
                    wk[_YX, j] = 0.0 + st[_SX0, j] * cx0 + st[_SX1, j] * cx1
                    wk[_YY, j] = 0.0 + st[_SY0, j] * cy0 + st[_SY1, j] * cy1
            else:
                for j in range(n):
                    yx = 0.0
                    for q in range(nx):
                        yx += sxv[j, q] * cx[q]
                    yy = 0.0
                    for q in range(ny):
                        yy += syv[j, q] * cy[q]
                    wk[_YX, j] = yx
                    wk[_YY, j] = yy
            for j in range(n):
                ex = rxk - wk[_YX, j]
                ey = ryk - wk[_YY, j]
                wk[_EXK, j] = ex
                wk[_EYK, j] = ey
                wk[_EPS, j] = snk * ex - csk * ey
            # (B) Compensator.
            if kind == _PID:
                for j in range(n):
                    eps = wk[_EPS, j]
                    ic = st[_IC, j] + h * eps
                    dc = (tfc * st[_DC, j] + (eps - st[_EC, j])) / denc
                    st[_IC, j] = ic
                    st[_DC, j] = dc
                    st[_EC, j] = eps
                    wk[_D, j] = cp[0, j] * eps + cp[1, j] * ic + cp[2, j] * dc
            elif kind == _NEURAL:
                for j in range(n):
                    eps = wk[_EPS, j]
                    st[_DC, j] = (tfc * st[_DC, j] + (eps - st[_EC, j])) / denc
                    st[_EC, j] = eps
                    wk[_D, j] = 0.0
                for q in range(nh):
                    o = q * n
                    for j in range(n):
                        pre = cp[2 * q, j] * wk[_EPS, j] + cp[2 * q + 1, j] * st[_DC, j]
                        zin[o + j] = hb * (pre + cp[3 * nh, j])
                # Hidden layer: one contiguous, vectorisable loop.
                for m in range(nh * n):
                    zout[m] = _tanh(zin[m])
                # d = sum_q w2_q (psi_q - psi(b)), summed in q order as the reference.
                for q in range(nh):
                    o = q * n
                    for j in range(n):
                        wk[_D, j] += cp[2 * nh + q, j] * (lam * zout[o + j] - st[_A0, j])
            else:
                for j in range(n):
                    wk[_D, j] = 0.0
            # (C) The two 2-DOF PIDs (simulation._PIDState.step, same expressions) with
            # the Eq. 3 feed-forward. Conditional integration holds the integrator while
            # saturated and the error would push further into the limit; the command is
            # recomputed either way (to the same value when not holding), and the clip
            # is written as comparisons so NaN passes as through np.clip: selects, not
            # branches, so the loops vectorise. No limit is lim = inf: both no-ops.
            for j in range(n):
                d = wk[_D, j]
                yx = wk[_YX, j]
                e = rxk - yx
                v = cwx * rxk - yx
                dv = (tfx * st[_DX, j] + (v - st[_VX, j])) / denx
                io = st[_IX, j]
                inew = io + h * e
                p = gk[0, j] * (bwx * rxk - yx)
                ff = snk * d
                u = p + gk[1, j] * inew + gk[2, j] * dv + ff
                hold = (abs(u) > limx) & (e * u > 0.0)
                inew = io if hold else inew
                u = p + gk[1, j] * inew + gk[2, j] * dv + ff
                u = limx if u > limx else (-limx if u < -limx else u)
                st[_DX, j] = dv
                st[_VX, j] = v
                st[_IX, j] = inew
                wk[_UX, j] = u
            for j in range(n):
                d = wk[_D, j]
                yy = wk[_YY, j]
                e = ryk - yy
                v = cwy * ryk - yy
                dv = (tfy * st[_DY, j] + (v - st[_VY, j])) / deny
                io = st[_IY, j]
                inew = io + h * e
                p = gk[3, j] * (bwy * ryk - yy)
                ff = -csk * d
                u = p + gk[4, j] * inew + gk[5, j] * dv + ff
                hold = (abs(u) > limy) & (e * u > 0.0)
                inew = io if hold else inew
                u = p + gk[4, j] * inew + gk[5, j] * dv + ff
                u = limy if u > limy else (-limy if u < -limy else u)
                st[_DY, j] = dv
                st[_VY, j] = v
                st[_IY, j] = inew
                wk[_UY, j] = u
            # (D) Output: the time series, or the metrics accumulated in the pass.
            if metrics:
                for a in range(2):
                    if not (do_x if a == 0 else do_y):
                        continue
                    tg = tx if a == 0 else ty
                    for j in range(n):
                        # Step metrics on r = y / yfinal as metrics.step_info; state
                        # is stored only when it changes (the branches are rarely taken).
                        r = wk[_YX + a, j] / tg
                        rprev = ma[a, _M_RPREV, j]
                        ma[a, _M_RPREV, j] = r
                        rm = ma[a, _M_RMAX, j]
                        if rm == rm and not (r <= rm):  # from -inf; sticky NaN as np.max
                            ma[a, _M_RMAX, j] = r
                        # First reaching of 10 % / 90 %, interpolated as metrics._crossing.
                        if ma[a, _M_LO, j] == 0.0 and r >= _RISE_LO:
                            ma[a, _M_LO, j] = 1.0
                            ma[a, _M_TLO, j] = _crossing(k, _RISE_LO, rprev, r, tkm1, tk)
                        if ma[a, _M_HI, j] == 0.0 and r >= _RISE_HI:
                            ma[a, _M_HI, j] = 1.0
                            ma[a, _M_THI, j] = _crossing(k, _RISE_HI, rprev, r, tkm1, tk)
                        # Last exit from the band |r - 1| < 2 % (NaN counts as outside).
                        dev = r - 1.0
                        if not (abs(dev) < _BAND):
                            ma[a, _M_LAST, j] = k
                            ma[a, _M_DLAST, j] = dev
                        elif ma[a, _M_LAST, j] == k - 1:
                            ma[a, _M_DNEXT, j] = dev
                for j in range(n):
                    yx, yy, eps = wk[_YX, j], wk[_YY, j], wk[_EPS, j]
                    # Peaks with a sticky NaN, as np.max / np.argmax (the first NaN
                    # wins); they start at -inf.
                    ae = abs(eps)
                    pk = st[_PKX, j]
                    if pk == pk and not (abs(yx) <= pk):
                        st[_PKX, j] = abs(yx)
                        st[_PKX_T, j] = tk
                    pk = st[_PKY, j]
                    if pk == pk and not (abs(yy) <= pk):
                        st[_PKY, j] = abs(yy)
                        st[_PKY_T, j] = tk
                    em = st[_SEMAX, j]
                    if em == em and not (ae <= em):
                        st[_SEMAX, j] = ae
                for j in range(n):
                    yx, yy, eps = wk[_YX, j], wk[_YY, j], wk[_EPS, j]
                    # Trapezoid rule as a weighted sum, sum_k w_k f_k (vectorises).
                    st[_SINT_X, j] += wt * yx
                    st[_SINT_Y, j] += wt * yy
                    st[_SINT_XY, j] += wt * (yx * yy)
                    st[_SINT_E2, j] += wt * (eps * eps)
                    st[_SIAE, j] += wt * abs(eps)
                if k == nk - 1:
                    for j in range(n):
                        st[_XP, j] = wk[_YX, j]
                        st[_YP, j] = wk[_YY, j]
            else:
                for j in range(n):
                    i = i0 + j
                    out[0, i, k] = wk[_YX, j]
                    out[1, i, k] = wk[_YY, j]
                    out[2, i, k] = wk[_EXK, j]
                    out[3, i, k] = wk[_EYK, j]
                    out[4, i, k] = wk[_EPS, j]
                    out[5, i, k] = wk[_UX, j]
                    out[6, i, k] = wk[_UY, j]
                    out[7, i, k] = wk[_D, j]
            # (E) Hold u over [t_k, t_k+1) through the ZOH plant: s' = s A^T + u B.
            if fast:
                for j in range(n):
                    sx0, sx1 = st[_SX0, j], st[_SX1, j]
                    ux = wk[_UX, j]
                    st[_SX0, j] = 0.0 + sx0 * ax00 + sx1 * ax01 + ux * bx0
                    st[_SX1, j] = 0.0 + sx0 * ax10 + sx1 * ax11 + ux * bx1
                    sy0, sy1 = st[_SY0, j], st[_SY1, j]
                    uy = wk[_UY, j]
                    st[_SY0, j] = 0.0 + sy0 * ay00 + sy1 * ay01 + uy * by0
                    st[_SY1, j] = 0.0 + sy0 * ay10 + sy1 * ay11 + uy * by1
            else:
                for j in range(n):
                    for r in range(nx):
                        acc = 0.0
                        for q in range(nx):
                            acc += sxv[j, q] * ax[r, q]
                        tmp[r] = acc + wk[_UX, j] * bx[r]
                    for r in range(nx):
                        sxv[j, r] = tmp[r]
                    for r in range(ny):
                        acc = 0.0
                        for q in range(ny):
                            acc += syv[j, q] * ay[r, q]
                        tmp[r] = acc + wk[_UY, j] * by[r]
                    for r in range(ny):
                        syv[j, r] = tmp[r]

        if metrics:
            for j in range(n):
                i = i0 + j
                for a in range(2):
                    o = a * _AXIS_N
                    raw[i, o + _T_LO] = ma[a, _M_TLO, j]
                    raw[i, o + _T_HI] = ma[a, _M_THI, j]
                    raw[i, o + _RMAX] = ma[a, _M_RMAX, j]
                    last = int(ma[a, _M_LAST, j])
                    nxt = min(last + 1, nk - 1)
                    raw[i, o + _SETTLE] = _settling(
                        t[0],
                        t[max(last, 0)],
                        t[nxt],
                        last,
                        nk - 1,
                        ma[a, _M_DLAST, j],
                        ma[a, _M_DNEXT, j],
                    )
                raw[i, _PEAK] = st[_PKX, j]
                raw[i, _PEAK_T] = st[_PKX_T, j]
                raw[i, _AXIS_N + _PEAK] = st[_PKY, j]
                raw[i, _AXIS_N + _PEAK_T] = st[_PKY_T, j]
                raw[i, _FINAL] = st[_XP, j]
                raw[i, _AXIS_N + _FINAL] = st[_YP, j]
                raw[i, _INT_X] = st[_SINT_X, j]
                raw[i, _INT_Y] = st[_SINT_Y, j]
                raw[i, _INT_XY] = st[_SINT_XY, j]
                raw[i, _EMAX] = st[_SEMAX, j]
                raw[i, _INT_E2] = st[_SINT_E2, j]
                raw[i, _IAE] = st[_SIAE, j]

    @njit(parallel=True, cache=True, fastmath=False, error_model="numpy")
    def _kernel(
        ax,
        bx,
        cx,
        ay,
        by,
        cy,
        gains,
        ctrl,
        kind,
        pc,
        comp,
        h,
        t,
        rx,
        ry,
        sn,
        cs,
        tw,
        gain_sched,
        mode,
        targets,
        out,
        raw,
    ):
        """All candidates, in parallel blocks of ``_BLOCK``; see :func:`_block`."""
        nb = gains.shape[0]
        for blk in prange((nb + _BLOCK - 1) // _BLOCK):
            _block(
                blk * _BLOCK,
                min(nb, (blk + 1) * _BLOCK),
                ax,
                bx,
                cx,
                ay,
                by,
                cy,
                gains,
                ctrl,
                kind,
                pc,
                comp,
                h,
                t,
                rx,
                ry,
                sn,
                cs,
                tw,
                gain_sched,
                mode,
                targets,
                out,
                raw,
            )


# --------------------------------------------------------------------------------------
# Python side: packing, dispatch, results
# --------------------------------------------------------------------------------------
def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _trapezoid_weights(t: np.ndarray) -> np.ndarray:
    """Weights ``w`` with ``sum_k w_k f_k`` = the trapezoid rule on the grid ``t`` (s)."""
    dt = np.diff(t)
    w = np.zeros(t.size)
    w[:-1] += dt / 2.0
    w[1:] += dt / 2.0
    return w


def _schedule(scheduled_gains, nk: int) -> np.ndarray:
    """Validate per-sample gains as the reference does; ``(0, 6)`` means none."""
    if scheduled_gains is None:
        return np.zeros((0, 6))
    sched = np.asarray(scheduled_gains, dtype=float)
    if sched.shape != (nk, 6) or not np.all(np.isfinite(sched)) or np.any(sched < 0):
        raise DesignError(
            f"scheduled_gains must be finite, non-negative and of shape ({nk}, 6), "
            f"got {sched.shape}"
        )
    return _f64(sched)


def _pack(
    system: DualAxisSystem, params, scenario, scheduled_gains=None
) -> tuple[Reference, tuple]:
    """Validate and lay out the kernel arguments (float64 C arrays, one signature)."""
    if not HAVE_NUMBA:
        raise DesignError("the compiled kernel needs numba, which is not installed")
    comp = system.compensator
    kind = _KIND_CODE.get(type(comp))
    if kind is None:
        raise DesignError(
            f"the compiled kernel does not implement compensator type "
            f"{type(comp).__name__!r}; use engine='numpy' (or 'auto')"
        )
    h = float(system.sample_time)
    gx, gy, pc = system.split(params)
    ref = scenario if isinstance(scenario, Reference) else scenario.sample(h)
    sched = _schedule(scheduled_gains, ref.t.size)
    px, py = system.discrete_x, system.discrete_y
    ctrl = np.empty((2, 4))
    for row, st in enumerate((system.controller_x, system.controller_y)):
        b, c = st.weights
        lim = math.inf if st.output_limit is None else float(st.output_limit)
        ctrl[row] = (b, c, st.filter_time, lim)
    if kind == _NEURAL:
        csettings = (comp.filter_time, comp.hidden, comp.lam, comp.beta)
    elif kind == _PID:
        csettings = (comp.filter_time, 0.0, 1.0, 2.0)
    else:
        csettings = (0.0, 0.0, 1.0, 2.0)
    theta = np.asarray(ref.theta, dtype=float)
    args = (
        _f64(px.A),
        _f64(px.B),
        _f64(px.C),
        _f64(py.A),
        _f64(py.B),
        _f64(py.C),
        _f64(np.hstack([gx, gy])),
        ctrl,
        np.int64(kind),
        _f64(pc if pc.shape[1] else np.zeros((pc.shape[0], 1))),
        _f64(csettings),
        np.float64(h),
        _f64(ref.t),
        _f64(ref.x),
        _f64(ref.y),
        _f64(np.sin(theta)),
        _f64(np.cos(theta)),
        _f64(_trapezoid_weights(ref.t)),
        sched,
    )
    return ref, args


def _launch(args: tuple, mode: int, targets, out, raw) -> None:
    """Run the kernel with no more threads than there are blocks of candidates.

    A parallel region waits for all of its threads; on a busy machine a thread with
    nothing to do can take milliseconds to be scheduled (measured: a one-candidate call
    0.08 ms on one thread, 2-4 ms median on two). Small batches run on fewer threads.
    """
    n_blocks = -(-args[6].shape[0] // _BLOCK)
    threads = get_num_threads()
    if 0 < n_blocks < threads:
        set_num_threads(n_blocks)
        try:
            _kernel(*args, np.int64(mode), targets, out, raw)
        finally:
            set_num_threads(threads)
    else:
        _kernel(*args, np.int64(mode), targets, out, raw)


def simulate_kernel(
    system: DualAxisSystem, params, scenario, *, scheduled_gains=None
) -> SimulationResult:
    """Compiled equivalent of :func:`dualaxis.simulation.simulate`.

    Same arguments (including the optional ``(K+1, 6)`` ``scheduled_gains``) and the same
    :class:`~dualaxis.simulation.SimulationResult` with ``(B, K+1)`` series; agrees with
    the reference to rounding.
    """
    ref, args = _pack(system, params, scenario, scheduled_gains)
    nb, nk = args[6].shape[0], ref.t.size
    out = np.empty((8, nb, nk))
    _launch(args, _SERIES, np.zeros(2), out, np.empty((1, _N_RAW)))
    return SimulationResult(
        t=ref.t,
        reference=ref,
        x=out[0],
        y=out[1],
        e_x=out[2],
        e_y=out[3],
        contour_error=out[4],
        u_x=out[5],
        u_y=out[6],
        d=out[7],
    )


def _targets(scenario, targets) -> tuple[float, float]:
    if targets is None:
        if isinstance(scenario, StepScenario):
            return scenario.targets
        raise DesignError(
            "metrics need the commanded final positions: pass targets=(x, y) in m "
            "for a scenario that is not a StepScenario"
        )
    try:
        tx, ty = (float(v) for v in targets)
    except (TypeError, ValueError):
        raise DesignError(f"targets must be two numbers (x, y) in m, got {targets!r}") from None
    if not (math.isfinite(tx) and math.isfinite(ty)):
        raise DesignError(f"targets must be finite, got {targets!r}")
    return tx, ty


def simulate_metrics(
    system: DualAxisSystem,
    params,
    scenario,
    targets: tuple[float, float] | None = None,
    *,
    scheduled_gains=None,
) -> Metrics:
    """Step and contour metrics of ``B`` candidates without storing the time series.

    Equivalent to ``metrics.evaluate(simulate(system, params, scenario), targets)`` — the
    same :class:`~dualaxis.metrics.Metrics` with the same definitions (10 %/90 % and
    2 %-band exit times interpolated between samples, relative to the *commanded* target;
    NaN rise/settling/overshoot for an uncommanded axis; trapezoid integrals) — computed
    in the same pass as the simulation, with memory independent of the duration.

    Parameters
    ----------
    system, params, scenario, scheduled_gains
        As for :func:`simulate_kernel`.
    targets
        Commanded final positions ``(x, y)`` in m; defaults to ``scenario.targets`` for a
        :class:`~dualaxis.scenarios.StepScenario` (required otherwise). An exact 0 marks an
        axis the move does not command.
    """
    tgt = _targets(scenario, targets)
    ref, args = _pack(system, params, scenario, scheduled_gains)
    nb = args[6].shape[0]
    raw = np.full((nb, _N_RAW), np.nan)
    _launch(args, _METRICS, _f64(tgt), np.empty((8, 1, 1)), raw)
    return _metrics_from_raw(raw, ref.t, tgt)


def _metrics_from_raw(raw: np.ndarray, t: np.ndarray, targets) -> Metrics:
    """Assemble :class:`~dualaxis.metrics.Metrics` from the kernel's raw accumulators."""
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


def _engine(system: DualAxisSystem, engine: str) -> str:
    if engine not in ENGINES:
        raise DesignError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if engine == "auto":
        return "kernel" if kernel_supports(system) else "numpy"
    return engine


def run(
    system: DualAxisSystem,
    params,
    scenario,
    *,
    engine: str = "auto",
    scheduled_gains=None,
) -> SimulationResult:
    """Simulate with the chosen engine.

    ``"kernel"`` is the compiled :func:`simulate_kernel`, ``"numpy"`` the reference
    :func:`~dualaxis.simulation.simulate`, and ``"auto"`` (default) the kernel wherever it
    implements the system (see :func:`kernel_supports`), else the reference. Both give
    the same :class:`~dualaxis.simulation.SimulationResult` to rounding.
    """
    if _engine(system, engine) == "kernel":
        return simulate_kernel(system, params, scenario, scheduled_gains=scheduled_gains)
    return simulate(system, params, scenario, scheduled_gains=scheduled_gains)


def run_metrics(
    system: DualAxisSystem,
    params,
    scenario,
    targets: tuple[float, float] | None = None,
    *,
    engine: str = "auto",
    scheduled_gains=None,
) -> Metrics:
    """Metrics with the chosen engine: the one-pass :func:`simulate_metrics`, or
    ``metrics.evaluate`` of the reference simulation (``engine="numpy"``, or ``"auto"``
    where the kernel does not apply)."""
    if _engine(system, engine) == "kernel":
        return simulate_metrics(system, params, scenario, targets, scheduled_gains=scheduled_gains)
    result = simulate(system, params, scenario, scheduled_gains=scheduled_gains)
    return evaluate(result, _targets(scenario, targets))
