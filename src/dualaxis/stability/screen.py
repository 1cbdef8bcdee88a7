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
from .loops import axis_loops
from .nominal import RootSummary, summarise_roots
from .polynomials import cancel_origin, degree, polynomial_roots, roots_to_s, taylor_shift
from .small_gain import angle_weights, paper_conditions
from .sweep import grid_size

__all__ = ["paper_screen"]

#: Points of the coarse screening grid (``certify``'s ``n_grid`` for its lower bounds).
COARSE_POINTS = 24
#: Relative margin kept between the proved bound ``U`` and the conditions' limit.
_MARGIN = 1e-7
#: Subdivision limits of the positivity proof (depth of bisection, intervals in all).
_MAX_DEPTH, _MAX_INTERVALS = 60, 4000
_EPS = float(np.finfo(float).eps)
#: Whether to try the upper-bound proofs (the tests switch them off to check the
#: full-sweep path on every candidate).
_PROVE = True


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


@njit(cache=True, nogil=True)
def _polymul_into(a, b, out):  # pragma: no cover - compiled
    """``polynomials.polymul`` of two rows, the same products summed in the same order."""
    if a.shape[0] > b.shape[0]:
        a, b = b, a
    for k in range(out.shape[0]):
        out[k] = 0.0
    for i in range(a.shape[0]):
        ai = a[i]
        for j in range(b.shape[0]):
            out[i + j] += ai * b[j]


@njit(cache=True, nogil=True)
def _degree(p):  # pragma: no cover - compiled
    """``polynomials.degree`` of one row (``-1`` for the zero polynomial)."""
    for i in range(p.shape[0]):
        if p[i] != 0.0:
            return p.shape[0] - 1 - i
    return -1


@njit(cache=True, nogil=True, error_model="numpy")
def _pid_loops(g, col, pn, pd, a1, h, length):  # pragma: no cover - compiled
    """Discrete axis loops of ``loops.axis_loop`` for the PID gains ``g[:, col:col+3]``:
    ``(char, h_num, well_posed, ok)``, the same values as the numpy construction.
    ``ok`` is false if a gain makes ``controller_polynomials`` cancel a factor (no
    integral action): the caller then takes the general path."""
    nb = g.shape[0]
    char = np.zeros((nb, length))
    hnum = np.zeros((nb, length))
    wp = np.zeros(nb, np.bool_)
    cn, cd = np.empty(3), np.empty(3)
    t1 = np.empty(pd.shape[0] + 2)
    t2 = np.empty(pn.shape[0] + 2)
    t3 = np.empty(pn.shape[0] + 2)
    for b in range(nb):
        kp, ki, kd = g[b, col], g[b, col + 1], g[b, col + 2]
        # loops._pid_delta, term by term.
        cn[0] = kp * a1 + ki * h * a1 + kd
        cn[1] = kp * h + ki * h * (a1 + h)
        cn[2] = ki * h * h
        cd[0], cd[1], cd[2] = a1 * 1.0, h * 1.0, 0.0 * 1.0
        if cn[2] == 0.0:
            return char, hnum, wp, False
        _polymul_into(pd, cd, t1)
        _polymul_into(pn, cn, t2)
        _polymul_into(pn, cd, t3)
        o1, o2, o3 = length - t1.shape[0], length - t2.shape[0], length - t3.shape[0]
        for k in range(length):
            u = t1[k - o1] if k >= o1 else 0.0
            v = t2[k - o2] if k >= o2 else 0.0
            char[b, k] = u + v  # polyadd: both padded, then added
            if k >= o3:
                hnum[b, k] = t3[k - o3]
        wp[b] = _degree(char[b]) == _degree(t1)  # AxisLoop.well_posed
        if not (char[b, length - 1] != 0.0 or hnum[b, length - 1] != 0.0):
            # cancel_origin of (h_num, char) would divide: the general path does it.
            return char, hnum, wp, False
    return char, hnum, wp, True


@njit(cache=True, nogil=True)
def _sweep_lo(fmag, hi):  # pragma: no cover - compiled
    """``sweep.grid_range``'s lower end (discrete) from the feature magnitudes."""
    nb = fmag.shape[0]
    lo = np.empty(nb)
    for b in range(nb):
        small = np.inf
        for r in range(fmag.shape[1]):
            m = fmag[b, r]
            if np.isfinite(m) and m > 0.0 and m < small:
                small = m
        if not np.isfinite(small):
            small = 1.0
        x = small / 1e3
        lo_b, hi_b = hi[b] * 1e-15, hi[b] * 1e-3
        x = x if x > lo_b else lo_b  # np.clip = minimum(maximum(x, lo), hi)
        lo[b] = x if x < hi_b else hi_b
    return lo


@njit(cache=True, inline="always", error_model="numpy")
def _smul3(a, b, c):  # pragma: no cover - compiled
    """``small_gain.safe_mul(a, b, c)`` of scalars."""
    if a == 0.0 or b == 0.0 or c == 0.0:
        return 0.0
    return a * b * c


@njit(cache=True, inline="always", error_model="numpy")
def _conditions(g, sx2, sy2, cross, hx, hy):  # pragma: no cover - compiled
    """``small_gain.paper_conditions`` of scalars (the same operations): ``g1, g2, g3``."""
    g1 = _smul3(g, sx2, hx)
    g2 = _smul3(g, sy2, hy)
    a2x = _smul3(g, cross, hx) / (1.0 - g1)
    a2y = _smul3(g, cross, hy) / (1.0 - g2)
    if g1 < 1.0 and g2 < 1.0:
        g3 = 0.0 if (a2x == 0.0 or a2y == 0.0) else a2x * a2y
    else:
        g3 = np.inf
    return g1, g2, g3


@njit(cache=True, nogil=True, error_model="numpy")
def _decide(
    gamma, lx, ly, zx, zy, sx2, sy2, cross, numx, denx, numy, deny, prove
):  # pragma: no cover
    """Per candidate: 0 rejected by the lower bounds ``lx, ly``; 1 accepted (proved
    upper bounds); 2 undecided (the full sweep decides)."""
    nb = gamma.shape[0]
    status = np.zeros(nb, np.int8)
    ux, uy = np.empty(nb), np.empty(nb)
    needx, needy = np.zeros(nb, np.bool_), np.zeros(nb, np.bool_)
    for b in range(nb):
        g = gamma[b]
        g1, g2, g3 = _conditions(g, sx2, sy2, cross, lx[b], ly[b])
        if not (g1 < 1.0 and g2 < 1.0 and g3 < 1.0):
            continue  # rejected: the full norms are at least these
        status[b] = 2
        # U = s L with the largest s at which the conditions hold (module docstring).
        a = _smul3(g, sx2, lx[b])
        bb = _smul3(g, sy2, ly[b])
        zero = g == 0.0 or cross == 0.0 or lx[b] == 0.0 or ly[b] == 0.0
        c = 0.0 if zero else g * g * cross * cross * lx[b] * ly[b]
        den = (a + bb) + np.sqrt((a - bb) * (a - bb) + 4.0 * c)
        s = np.inf if den == 0.0 else 2.0 / den / (1.0 + 10 * _MARGIN)
        if not s > 1.0:
            continue
        ux[b] = np.inf if np.isinf(s) else s * lx[b]
        uy[b] = np.inf if np.isinf(s) else s * ly[b]
        c1, c2, c3 = _conditions(g, sx2, sy2, cross, ux[b] * (1 + _MARGIN), uy[b] * (1 + _MARGIN))
        if not (c1 < 1.0 and c2 < 1.0 and c3 < 1.0):
            continue
        # An axis the conditions do not depend on needs no proof.
        needx[b] = g != 0.0 and (sx2 != 0.0 or cross != 0.0) and not zx[b]
        needy[b] = g != 0.0 and (sy2 != 0.0 or cross != 0.0) and not zy[b]
        status[b] = 3 if prove else 2  # to prove
    todo = np.flatnonzero(status == 3)
    if todo.size:
        px = _bounded_on_circle(numx[todo], denx[todo], ux[todo], needx[todo])
        py = _bounded_on_circle(numy[todo], deny[todo], uy[todo], needy[todo] & px)
        for i in range(todo.size):
            status[todo[i]] = 1 if (px[i] and py[i]) else 2
    return status


# --------------------------------------------------------------------------- numpy side


#: s-equivalent roots of recently seen axis numerators (the same few rows, generation
#: after generation).
_ZEROS: dict[bytes, np.ndarray] = {}
_LIN = np.linspace(0.0, 1.0, COARSE_POINTS)


def _zeros_s(num: np.ndarray, h: float) -> np.ndarray:
    """s-equivalent roots of the rows of ``num``. The axis numerator ``Np Dc`` does not
    depend on the gains, so usually every row is the same: its roots are computed (or
    looked up) once, which gives the same values as computing them row by row."""
    if num.shape[0] > 0 and np.array_equal(num, np.broadcast_to(num[:1], num.shape)):
        key = num[:1].tobytes() + np.float64(h).tobytes()
        r = _ZEROS.get(key)
        if r is None:
            if len(_ZEROS) > 64:
                _ZEROS.clear()
            r = _ZEROS[key] = roots_to_s(polynomial_roots(num[:1])[0], "w", h)
        return np.broadcast_to(r, (num.shape[0], r.shape[1]))
    return roots_to_s(polynomial_roots(num)[0], "w", h)


class _Axis:
    """One axis's loop on the rows being certified, and its coarse lower bound."""

    def __init__(
        self,
        h_num: np.ndarray,
        char: np.ndarray,
        summary: tuple[RootSummary, np.ndarray],
        h: float,
        md: float,
    ):
        self.raw = (h_num, char)  # as certify passes them to hinf_in_variable
        num, den = h_num, char
        if np.any((h_num[:, -1] == 0) & (char[:, -1] == 0)):
            num, den = cancel_origin(h_num, char, "discrete")
            if not np.array_equal(den, char):
                summary = summarise_roots(den, "w", h, md)
        stats, poles = summary
        features = np.concatenate([poles, _zeros_s(num, h)], axis=1)
        dn, dd = degree(num), degree(den)
        ok = stats.stable & (dd >= 0)
        self.num, self.den, self.h = num, den, h
        self.zero = ok & (dn < 0)  # exactly zero numerator: norm 0
        self.swept = ok & ~self.zero  # the rows hinf_in_variable sweeps
        self.lower = np.full(num.shape[0], np.inf)
        self.lower[self.zero] = 0.0
        self.lo = np.full(num.shape[0], np.nan)
        rows = np.flatnonzero(self.swept)
        if rows.size:
            every = rows.size == num.shape[0]
            f = features if every else features[rows]
            fmag = np.abs(f)
            hi = np.full(rows.size, math.pi / h)
            lo = _sweep_lo(fmag, hi)
            self.lo[rows] = lo
            # The coarse grid of sweep._grid (n_grid = 24): numpy's power, as there.
            base = lo[:, None] * (hi / lo)[:, None] ** _LIN[None, :]
            self.lower[rows] = _coarse_max(
                num if every else num[rows],
                den if every else den[rows],
                base,
                np.ascontiguousarray(f.real),
                np.ascontiguousarray(f.imag),
                fmag,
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


#: The plants of recently seen systems in ``w = z - 1`` (``loops.axis_loop``'s).
_PLANTS: dict[int, tuple[Any, tuple]] = {}


def _plants_w(system: DualAxisSystem) -> tuple:
    got = _PLANTS.get(id(system))
    if got is not None and got[0] is system:
        return got[1]
    out = []
    for dp, st in (
        (system.discrete_x, system.controller_x),
        (system.discrete_y, system.controller_y),
    ):
        pn = taylor_shift(np.asarray(dp.num_z, dtype=float)[None, :], 1.0)[0]
        pd = taylor_shift(np.asarray(dp.den_z, dtype=float)[None, :], 1.0)[0]
        n = st.derivative_filter
        a1 = (0.0 if math.isinf(n) else 1.0 / n) + system.sample_time
        out.append((np.ascontiguousarray(pn), np.ascontiguousarray(pd), a1))
    if len(_PLANTS) > 16:
        _PLANTS.clear()
    _PLANTS[id(system)] = (system, tuple(out))
    return tuple(out)


def _loops(
    system: DualAxisSystem, p: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``(h_num, char, well_posed)`` of the X and Y discrete axis loops: compiled, or
    ``loops.axis_loops`` where a gain makes the PID cancel a factor."""
    h = float(system.sample_time)
    out = []
    for col, (pn, pd, a1) in zip((0, 3), _plants_w(system), strict=True):
        length = max(pd.shape[0], pn.shape[0]) + 2
        char, hnum, wp, ok = _pid_loops(p, col, pn, pd, a1, h, length)
        if not ok:
            lx, ly = axis_loops(system, p, "discrete")
            return [(lp.h_num, lp.char, lp.well_posed()) for lp in (lx, ly)]
        out.append((hnum, char, wp))
    return out


def _summaries(loops: list, h: float, md: float) -> list[tuple[RootSummary, np.ndarray]]:
    """``nominal.loop_summary`` of both axes; in one call when the shapes agree (every
    value is computed per row, so stacking changes nothing)."""
    (_, cx, wx), (_, cy, wy) = loops
    if cx.shape != cy.shape:
        return [summarise_roots(c, "w", h, md, w) for _, c, w in loops]
    st, rs = summarise_roots(np.concatenate([cx, cy]), "w", h, md, np.concatenate([wx, wy]))
    nb = cx.shape[0]
    halves = []
    for sl in (slice(0, nb), slice(nb, 2 * nb)):
        halves.append(
            (RootSummary(st.stable[sl], st.spectral[sl], st.growth_rate[sl], st.roots[sl]), rs[sl])
        )
    return halves


def _subset_summary(
    s: tuple[RootSummary, np.ndarray], rows: np.ndarray
) -> tuple[RootSummary, np.ndarray]:
    r, poles = s
    sub = RootSummary(r.stable[rows], r.spectral[rows], r.growth_rate[rows], r.roots[rows])
    return sub, poles[rows]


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
    loops = _loops(system, p)
    sumx, sumy = _summaries(loops, h, min_decay)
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
    every = rows.size == nb
    pc = p[:, 6:] if every else p[rows, 6:]
    ncc, dcc = comp.linear_map(pc, "discrete", h)
    gamma = np.ascontiguousarray(comp.eps_gain(pc, (ncc, dcc), "discrete", h, min_decay), float)
    axes = []
    for (hnum, char, _), summ in zip(loops, (sumx, sumy), strict=True):
        if every:
            axes.append(_Axis(hnum, char, summ, h, min_decay))
        else:
            axes.append(_Axis(hnum[rows], char[rows], _subset_summary(summ, rows), h, min_decay))
    ax, ay = axes
    # 0: rejected by the lower bounds; 1: accepted by proved upper bounds; 2: undecided.
    status = _decide(
        gamma, ax.lower, ay.lower, ax.zero, ay.zero, float(sx2), float(sy2), float(cross),
        ax.num, ax.den, ay.num, ay.den, _PROVE,
    )  # fmt: skip
    ok = status == 1
    rest = np.flatnonzero(status == 2)
    if rest.size:
        # The certificate's own full sweep, on the grid it would build for all the rows
        # that passed the lower bounds.
        live = np.flatnonzero(status != 0)
        hx = ax.full_norm(rest, live, min_decay)
        hy = ay.full_norm(rest, live, min_decay)
        g1, g2, g3 = paper_conditions(gamma[rest], sx2, sy2, cross, hx, hy)
        ok[rest] = (g1 < 1) & (g2 < 1) & (g3 < 1)
    certified[rows] = ok
    return nominal, certified
