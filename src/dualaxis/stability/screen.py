"""The tuner's certificate check: the paper's verdict per candidate, without most sweeps.

:func:`paper_screen` returns, for a population, whether both PID loops are nominally
stable and whether the paper's conditions ``g1, g2, g3 < 1`` hold: the same verdicts as
``nominal_stable`` and ``certify(..., paper_only=True).paper_certified``, bit for bit,
but computing a full H-infinity sweep only for the few candidates it cannot decide
otherwise. The tuner only needs the verdict (``TuningProblem.feasible``); ``certify`` is
still what reports the numbers.

How each candidate is decided
-----------------------------
1. *Nominal stability* from the closed-loop roots (computed once; the same roots set the
   sweep's feature frequencies).
2. *Reject* with lower bounds (for compensators that allow it,
   ``screens_with_lower_bounds``): the largest magnitude on a coarse grid (24 log-spaced
   points plus the pole and zero frequencies) is a lower bound ``L`` of each axis norm;
   where ``g1..g3`` computed from ``L`` already fail, the full norms fail too. This is the
   certificate's own screening step, in one compiled pass.
3. *Accept* with upper bounds: the conditions are monotone in the two norms, so they
   give the largest ``U = s L`` (``s > 1``) with which they still hold, with a margin
   of 1e-7. If ``|H| <= U`` is then *proved* on the whole unit circle, the certificate's
   sampled norm (which never exceeds the true one by more than rounding) passes too.
   The proof: on ``|z| = 1``, ``|P(z)|^2`` is a polynomial in ``t = 1 - cos(w h)``
   (:func:`_squared_magnitude`), so ``|H| <= U`` is the positivity of
   ``R(t) = U^2 |D|^2 - |N|^2`` on ``t`` in ``[0, 2]``, shown by the signs of its Bernstein
   coefficients under subdivision (:func:`_positive_on_unit_interval`); coefficient
   rounding is subtracted as an explicit error polynomial.
4. The rest (a proof that fails: the norm is close to ``U``, or larger) get the
   certificate's full sweep, on the same grid as ``certify`` would use (its size depends
   on the whole batch, so it is computed from the same rows).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ..system import DualAxisSystem
from .domains import MIN_DECAY
from .hinf import hinf_in_variable, magnitude_at
from .loops import AxisLoop, axis_loops
from .nominal import RootSummary, loop_summary, summarise_roots
from .polynomials import cancel_origin, degree, polynomial_roots, roots_to_s
from .small_gain import angle_weights, paper_conditions, safe_mul
from .sweep import grid_range, grid_size

__all__ = ["paper_screen"]

#: Points of the coarse screening grid (``certify``'s ``n_grid`` for its lower bounds).
COARSE_POINTS = 24
#: Relative margin kept between the proved bound ``U`` and the conditions' limit.
_MARGIN = 1e-7
#: Subdivision limits of the positivity proof (depth of bisection, intervals in all).
_MAX_DEPTH, _MAX_INTERVALS = 60, 4000
_EPS = float(np.finfo(float).eps)


# --------------------------------------------------------------------------- compiled


@njit(cache=True, nogil=True)
def _coarse_max(num, den, base, fre, fim, fmag, hi, h):  # pragma: no cover - compiled
    """Largest magnitude per row over ``w = 0``, the log points ``base`` and the feature
    frequencies (``|Im|``, ``|Im| + |Re|``, ``||Im| - |Re||``, ``|f|``, capped at ``hi``):
    the grid of ``sweep._grid`` in another order, with NaN counting as ``inf``."""
    nb = num.shape[0]
    out = np.empty(nb)
    for b in range(nb):
        best = -np.inf
        v = magnitude_at(num, den, b, 0.0, True, h)
        best = np.inf if v != v else max(best, v)
        for k in range(base.shape[1]):
            v = magnitude_at(num, den, b, base[b, k], True, h)
            best = np.inf if v != v else max(best, v)
        for r in range(fre.shape[1]):
            im, re = abs(fim[b, r]), abs(fre[b, r])
            for q in range(4):
                if q == 0:
                    w = im
                elif q == 1:
                    w = im + re
                elif q == 2:
                    w = abs(im - re)
                else:
                    w = fmag[b, r]
                w = min(w, hi[b]) if np.isfinite(w) else hi[b]
                v = magnitude_at(num, den, b, w, True, h)
                best = np.inf if v != v else max(best, v)
        out[b] = best
    return out


@njit(cache=True, inline="always")
def _squared_magnitude(p, n):  # pragma: no cover - compiled
    """``|P(w)|^2`` on the unit circle ``|1 + w| = 1`` as a polynomial in ``t = 1 - cos``,
    ``P`` with ascending coefficients ``p[0..n-1]``; returns the coefficients (ascending,
    length ``n``) and those of the same sum of absolute terms (for the rounding bound).

    On the circle ``w wbar = 2 t`` and ``w + wbar = -2 t``, so ``S_m = w^m + wbar^m``
    obeys ``S_0 = 2``, ``S_1 = -2 t``, ``S_m = -2 t (S_(m-1) + S_(m-2))``, and
    ``|P|^2 = sum_k p_k^2 (2t)^k + sum_(j>k) p_j p_k (2t)^k S_(j-k)``."""
    s = np.zeros((n, n))  # s[m, i]: coefficient of t^i in S_m (integers, exact)
    s[0, 0] = 2.0
    if n > 1:
        s[1, 1] = -2.0
    for m in range(2, n):
        for i in range(1, n):
            s[m, i] = -2.0 * (s[m - 1, i - 1] + s[m - 2, i - 1])
    q = np.zeros(n)
    qa = np.zeros(n)
    for k in range(n):
        ek = 2.0**k
        pk = p[k]
        q[k] += pk * pk * ek
        qa[k] += pk * pk * ek
        for j in range(k + 1, n):
            c = p[j] * pk * ek
            for i in range(0, n - k):
                sm = s[j - k, i]
                if sm != 0.0:
                    q[k + i] += c * sm
                    qa[k + i] += abs(c * sm)
    return q, qa


@njit(cache=True, inline="always")
def _split(b, ba, left, lefta, right, righta, tmp, tmpa, n):  # pragma: no cover - compiled
    """de Casteljau halving of Bernstein coefficients ``b`` (and ``ba``) of degree ``n-1``."""
    for i in range(n):
        tmp[i] = b[i]
        tmpa[i] = ba[i]
    left[0], lefta[0] = tmp[0], tmpa[0]
    right[n - 1], righta[n - 1] = tmp[n - 1], tmpa[n - 1]
    for r in range(1, n):
        for i in range(n - r):
            tmp[i] = 0.5 * (tmp[i] + tmp[i + 1])
            tmpa[i] = 0.5 * (tmpa[i] + tmpa[i + 1])
        left[r], lefta[r] = tmp[0], tmpa[0]
        right[n - 1 - r], righta[n - 1 - r] = tmp[n - 1 - r], tmpa[n - 1 - r]


@njit(cache=True)
def _positive_on_unit_interval(r, ra):  # pragma: no cover - compiled
    """Whether ``R(x) = sum r_i x^i > 0`` on ``[0, 1]`` is *proved*: every Bernstein
    coefficient of every piece of a bisection exceeds its rounding allowance
    (``ra``: coefficients of a polynomial bounding ``|R|``'s terms). ``False`` means
    "not proved" (a piece with a non-positive value, or the subdivision limits)."""
    n = r.shape[0]
    # Bernstein coefficients b_k = sum_(i<=k) C(k,i)/C(n-1,i) r_i (and the same for ra).
    binom = np.zeros((n, n))
    for k in range(n):
        binom[k, 0] = 1.0
        for i in range(1, k + 1):
            binom[k, i] = binom[k - 1, i - 1] + (binom[k - 1, i] if i < k else 0.0)
    stack = np.empty((_MAX_DEPTH + 2, n))
    stacka = np.empty((_MAX_DEPTH + 2, n))
    depth = np.empty(_MAX_DEPTH + 2, np.int64)
    for k in range(n):
        acc, acca = 0.0, 0.0
        for i in range(k + 1):
            f = binom[k, i] / binom[n - 1, i]
            acc += f * r[i]
            acca += f * ra[i]
        stack[0, k] = acc
        stacka[0, k] = acca
    depth[0] = 0
    top = 1
    count = 0
    tol = 8.0 * (n + 2) * _EPS
    left, lefta = np.empty(n), np.empty(n)
    right, righta = np.empty(n), np.empty(n)
    tmp, tmpa = np.empty(n), np.empty(n)
    while top > 0:
        top -= 1
        count += 1
        if count > _MAX_INTERVALS:
            return False
        b, ba, d = stack[top], stacka[top], depth[top]
        # The end values are values of R: non-positive there, nothing can be proved.
        if b[0] <= tol * ba[0] or b[n - 1] <= tol * ba[n - 1]:
            return False
        proved = True
        for k in range(1, n - 1):
            if b[k] <= tol * ba[k]:
                proved = False
                break
        if proved:
            continue
        if d >= _MAX_DEPTH:
            return False
        _split(b, ba, left, lefta, right, righta, tmp, tmpa, n)
        for i in range(n):
            stack[top, i] = right[i]
            stacka[top, i] = righta[i]
            stack[top + 1, i] = left[i]
            stacka[top + 1, i] = lefta[i]
        depth[top] = d + 1
        depth[top + 1] = d + 1
        top += 2
    return True


@njit(cache=True, nogil=True)
def _bounded_on_circle(num, den, bound, need):  # pragma: no cover - compiled
    """Per row: whether ``|num(w)/den(w)| <= bound`` is proved on the unit circle
    ``|1 + w| = 1`` (coefficients in ``w``, descending); rows with ``need`` false pass."""
    nb = num.shape[0]
    n = max(num.shape[1], den.shape[1])
    out = np.zeros(nb, np.bool_)
    pn, pd = np.zeros(n), np.zeros(n)
    for b in range(nb):
        if not need[b]:
            out[b] = True
            continue
        u = bound[b]
        if not (u > 0.0 and u < np.inf):
            continue
        for i in range(n):
            pn[i] = 0.0
            pd[i] = 0.0
        for i in range(num.shape[1]):
            pn[i] = num[b, num.shape[1] - 1 - i]
        for i in range(den.shape[1]):
            pd[i] = den[b, den.shape[1] - 1 - i]
        qn, qna = _squared_magnitude(pn, n)
        qd, qda = _squared_magnitude(pd, n)
        u2 = u * u
        # Rounding of the coefficients: at most n^2 products and sums of their terms.
        k = 2.0 * (n * n + 8) * _EPS
        r = np.empty(n)
        ra = np.empty(n)
        scale = 1.0
        finite = True
        for i in range(n):
            # R(t) = U^2 |D|^2 - |N|^2 minus the rounding of its coefficients; then
            # t = 2 x maps [0, 2] onto [0, 1] (exact powers of two).
            mag = u2 * qda[i] + qna[i]
            r[i] = (u2 * qd[i] - qn[i] - k * mag) * scale
            ra[i] = mag * scale
            scale *= 2.0
            if not (np.isfinite(r[i]) and np.isfinite(ra[i])):
                finite = False
        if finite:
            out[b] = _positive_on_unit_interval(r, ra)
    return out


# --------------------------------------------------------------------------- numpy side


#: Roots of recently seen axis numerators (the same few rows, generation after generation).
_ZEROS: dict[bytes, np.ndarray] = {}


def _zeros(num: np.ndarray) -> np.ndarray:
    """Roots of the rows of ``num``. The axis numerator ``Np Dc`` does not depend on the
    gains, so usually every row is the same: its roots are computed (or looked up) once,
    which gives the same values as computing them row by row."""
    if num.shape[0] > 0 and np.array_equal(num, np.broadcast_to(num[:1], num.shape)):
        key = num[:1].tobytes()
        r = _ZEROS.get(key)
        if r is None:
            if len(_ZEROS) > 64:
                _ZEROS.clear()
            r = _ZEROS[key] = polynomial_roots(num[:1])[0]
        return np.broadcast_to(r, (num.shape[0], r.shape[1]))
    return polynomial_roots(num)[0]


class _Axis:
    """One axis's loop on the rows being certified, and its coarse lower bound."""

    def __init__(
        self, loop: AxisLoop, summary: tuple[RootSummary, np.ndarray], h: float, md: float
    ):
        num, den = cancel_origin(loop.h_num, loop.char, "discrete")
        if not np.array_equal(den, loop.char):
            summary = summarise_roots(den, "w", h, md)
        stats, poles = summary
        features = np.concatenate([poles, roots_to_s(_zeros(num), "w", h)], axis=1)
        dn, dd = degree(num), degree(den)
        ok = stats.stable & (dd >= 0)
        self.num, self.den, self.h = num, den, h
        self.raw = (loop.h_num, loop.char)  # as certify passes them to hinf_in_variable
        self.zero = ok & (dn < 0)  # exactly zero numerator: norm 0
        self.swept = ok & ~self.zero  # the rows hinf_in_variable sweeps
        self.lower = np.full(num.shape[0], np.inf)
        self.lower[self.zero] = 0.0
        self.lo = np.full(num.shape[0], np.nan)
        rows = np.flatnonzero(self.swept)
        if rows.size:
            f = features[rows]
            lo, hi = grid_range(f, "discrete", h)
            self.lo[rows] = lo
            base = lo[:, None] * (hi / lo)[:, None] ** np.linspace(0.0, 1.0, COARSE_POINTS)[None, :]
            self.lower[rows] = _coarse_max(
                num[rows],
                den[rows],
                base,
                np.ascontiguousarray(f.real),
                np.ascontiguousarray(f.imag),
                np.ascontiguousarray(np.abs(f)),
                hi,
                float(h),
            )

    def full_norm(self, rows: np.ndarray, batch: np.ndarray, md: float) -> np.ndarray:
        """The certificate's norm of ``rows``, on the grid ``certify`` would use for the
        rows ``batch`` (a superset of ``rows``: the grid size depends on the batch)."""
        swept = batch[self.swept[batch]]
        n = None
        if swept.size:
            n = grid_size(self.lo[swept], np.full(swept.size, math.pi / self.h))
        num, den = self.raw
        return hinf_in_variable(num[rows], den[rows], "w", self.h, md, n_grid=n)[0]


def _subset(loop: AxisLoop, rows: np.ndarray) -> AxisLoop:
    return AxisLoop(
        loop.domain,
        loop.sample_time,
        loop.variable,
        loop.plant_num,
        loop.plant_den,
        loop.ctrl_num[rows],
        loop.ctrl_den[rows],
        loop.char[rows],
        loop.h_num[rows],
    )


def _subset_summary(
    s: tuple[RootSummary, np.ndarray], rows: np.ndarray
) -> tuple[RootSummary, np.ndarray]:
    r, poles = s
    return RootSummary(r.stable[rows], r.spectral[rows], r.growth_rate[rows], r.roots[rows]), poles[
        rows
    ]


def paper_screen(
    system: DualAxisSystem,
    params: Any,
    theta: Any,
    *,
    min_decay: float = MIN_DECAY,
) -> tuple[np.ndarray, np.ndarray]:
    """``(nominal, certified)``, both ``(B,)`` bool, of the discrete-time certificate.

    ``nominal`` is ``nominal_stable(system, params).all(axis=1)`` and ``certified`` is
    ``certify(system, params, theta, paper_only=True).paper_certified``, the same values
    bit for bit (see the module docstring for how most candidates skip the full
    H-infinity sweep)."""
    from .certificate import certify

    p = system.check_params(params)
    nb = p.shape[0]
    h = system.sample_time
    lx, ly = axis_loops(system, p, "discrete")
    sumx, sumy = loop_summary(lx, min_decay), loop_summary(ly, min_decay)
    nominal = sumx[0].stable & sumy[0].stable
    certified = np.zeros(nb, dtype=bool)
    rows = np.flatnonzero(nominal)
    if rows.size == 0:
        return nominal, certified
    comp = system.compensator
    if not comp.screens_with_lower_bounds:
        # Without lower-bound screening certify sweeps every candidate; so do we.
        cert = certify(system, p[rows], theta, paper_only=True, min_decay=min_decay)
        certified[rows] = cert.paper_certified
        return nominal, certified

    sx2, sy2, cross, _ = angle_weights(theta)
    pc = p[rows, 6:]
    ncc, dcc = comp.linear_map(pc, "discrete", h)
    gamma = comp.eps_gain(pc, (ncc, dcc), "discrete", h, min_decay)
    ax = _Axis(_subset(lx, rows), _subset_summary(sumx, rows), h, min_decay)
    ay = _Axis(_subset(ly, rows), _subset_summary(sumy, rows), h, min_decay)
    lb = paper_conditions(gamma, sx2, sy2, cross, ax.lower, ay.lower)
    live = np.flatnonzero((lb[0] < 1) & (lb[1] < 1) & (lb[2] < 1))
    if live.size == 0:
        return nominal, certified
    ok = np.zeros(rows.size, dtype=bool)

    # Upper bounds U = s L with the largest s at which the conditions hold:
    # a s < 1, b s < 1 and c s^2 < (1 - a s)(1 - b s), i.e. s < 2/(a + b + sqrt((a-b)^2 + 4c)).
    g, lxl, lyl = gamma[live], ax.lower[live], ay.lower[live]
    with np.errstate(all="ignore"):
        a = safe_mul(g, sx2, lxl)
        b = safe_mul(g, sy2, lyl)
        c = safe_mul(g, g, cross, cross, lxl, lyl)
        s = 2.0 / ((a + b) + np.sqrt((a - b) ** 2 + 4.0 * c)) / (1.0 + 10 * _MARGIN)
        ux = np.where(np.isinf(s), np.inf, s * lxl)
        uy = np.where(np.isinf(s), np.inf, s * lyl)
        chk = paper_conditions(g, sx2, sy2, cross, ux * (1 + _MARGIN), uy * (1 + _MARGIN))
    valid = (chk[0] < 1) & (chk[1] < 1) & (chk[2] < 1) & (s > 1)
    # An axis the conditions do not depend on (zero weight or gain, or a zero norm) needs
    # no proof.
    need_x = (g != 0) & ((sx2 != 0) | (cross != 0)) & ~ax.zero[live]
    need_y = (g != 0) & ((sy2 != 0) | (cross != 0)) & ~ay.zero[live]
    proved = valid.copy()
    t = np.flatnonzero(valid)
    if t.size:
        lr = live[t]
        px = _bounded_on_circle(ax.num[lr], ax.den[lr], ux[t], need_x[t])
        py = _bounded_on_circle(ay.num[lr], ay.den[lr], uy[t], need_y[t] & px)
        proved[t] = px & py
    ok[live[proved]] = True

    rest = live[~proved]
    if rest.size:
        # The certificate's own full sweep, on the grid it would build for all live rows.
        hx = ax.full_norm(rest, live, min_decay)
        hy = ay.full_norm(rest, live, min_decay)
        g1, g2, g3 = paper_conditions(gamma[rest], sx2, sy2, cross, hx, hy)
        ok[rest] = (g1 < 1) & (g2 < 1) & (g3 < 1)
    certified[rows] = ok
    return nominal, certified
