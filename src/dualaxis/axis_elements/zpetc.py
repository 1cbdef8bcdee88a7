"""ZPETC: Tomizuka's zero-phase-error tracking controller (J. Dyn. Sys., Meas., Control 109,
1987) as a set-point prefilter per axis, from each candidate's discrete closed loop.

Each axis's loop from set-point to position (the ZOH plant with the drive's delay and the
backward-Euler 2-DOF PID of :mod:`dualaxis.elements.controllers`) is
``T(z) = N(z) / D(z)``, ``N = N_p N_f`` (plant numerator times the PID's set-point path),
``D = D_p D_c z^delay + N_p N_c``. Its zeros are split into the *acceptable* ones ``N_a``
(inside the unit circle, and not on the negative real side beyond ``negative_radius``:
the ZOH zero near ``-1`` is not) and the rest ``N_u``, ``N = c N_a N_u``. The prefilter

    ``F(z) = D(z) N_u(1/z) / (c N_a(z) N_u(1)^2)``

gives ``F T = N_u(z) N_u(1/z) / N_u(1)^2``: real on the unit circle (zero phase) and 1 at
DC. It is improper by ``p = deg D - deg N + deg N_u`` samples, the preview it reads of
the reference, which is known in advance. Per candidate (the PID gains are tuned) the
recurrence ``r[k] = sum_i g_i y_d[k + p - i] - sum_i h_i r[k - i]`` is run with the
coefficients of ``G = D N_u~ / (c N_u(1)^2)`` and of the monic ``H = N_a z^deg N_u``
(:meth:`ZPETC.rows`); the reference is held before its start and after its end.

The prefilter is outside the loop: the loop the certificate checks is unchanged. The
tracking it buys rests on the nominal *linear* model: friction, the DAC and the drive
limit are not in ``T``.

Design file::

    [[axis_element]]
    kind = "zpetc"
    negative_radius = 0.5
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from dualaxis.axis_elements.base import (
    AxisElement,
    CompiledElement,
    ElementCCode,
    ElementContext,
    check_nonneg,
)
from dualaxis.axis_elements.c_export import c_array
from dualaxis.axis_elements.registry import register_element
from dualaxis.axis_elements.signals import X, Y
from dualaxis.core.errors import DesignError
from dualaxis.elements.controllers import pid_polynomials

__all__ = ["ZPETC", "closed_loop_z"]

_inline = njit(cache=True, inline="always", fastmath=False, error_model="numpy")


def _conv(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise product of polynomials (descending): ``(B, la)`` (or ``(1, la)``) by ``(B, lb)``."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    out = np.zeros((max(a.shape[0], b.shape[0]), a.shape[1] + b.shape[1] - 1), np.result_type(a, b))
    for i in range(a.shape[1]):
        out[:, i : i + b.shape[1]] += a[:, i : i + 1] * b
    return out


def closed_loop_z(
    discrete: Any, structure: Any, gains: np.ndarray, h: float, delay: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(N (B, m+1), D (B, n+1))``: ``T = N / D`` from set-point to position of one axis in
    descending powers of ``z`` (see the module docstring), of fixed degrees ``m = deg N_p + 2``
    and ``n = deg D_p + delay + 2``."""
    g = np.asarray(gains, float).reshape(-1, 3)
    nc, dc = pid_polynomials(g, structure, h)
    nf, _ = pid_polynomials(g, structure, h, setpoint=True)
    num_z = np.asarray(discrete.num_z, float)
    npl = num_z[np.flatnonzero(num_z != 0.0)[0] :][None, :]
    dpl = np.concatenate([np.asarray(discrete.den_z, float), np.zeros(int(delay))])[None, :]
    den = _conv(dpl, dc)
    fb = _conv(npl, nc)
    den[:, den.shape[1] - fb.shape[1] :] += fb
    return _conv(npl, nf), den


def design(num: np.ndarray, den: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """``(g (B, n+m+1), h (B, m))`` of each candidate's axis: ``r[k] = sum_i g_i y_d[k + n - i]
    - sum_i h_i r[k - i]`` with the fixed preview ``n = deg D`` (``g`` then starts with
    ``deg N_u`` zeros: the same filter as preview ``n - m + deg N_u``). The zeros come from
    the companion matrix of ``N`` (as :func:`numpy.roots`); an unacceptable zero
    contributes ``z`` to ``H`` and ``1 - z_0 z`` to ``N_u~``."""
    c = num[:, 0]
    if not np.all(np.abs(c) > 1e-14 * np.max(np.abs(num), axis=1)):
        raise DesignError(
            "zpetc: the closed loop's numerator loses its degree (all PID gains zero?)"
        )
    nb, m = num.shape[0], num.shape[1] - 1
    comp = np.zeros((nb, m, m))
    comp[:, 1:, :-1] = np.eye(m - 1)
    comp[:, 0, :] = -num[:, 1:] / c[:, None]
    zeros = np.linalg.eigvals(comp)
    ok = (np.abs(zeros) < 1.0) & ((zeros.real >= 0.0) | (np.abs(zeros) < radius))
    rho = np.where(ok, zeros, 0.0)
    rho_u = np.where(ok, 0.0, zeros)
    hh = np.ones((nb, 1), complex)
    nu = np.ones((nb, 1), complex)
    for i in range(m):
        hh = _conv(hh, np.stack([np.ones(nb), -rho[:, i]], axis=1))
        nu = _conv(nu, np.stack([-rho_u[:, i], np.ones(nb)], axis=1))
    nu1 = np.real(np.prod(1.0 - rho_u, axis=1))
    if not np.all(np.abs(nu1) > 0.0):
        raise DesignError("zpetc: the closed loop has a zero at z = 1 (a PID without integral?)")
    g = np.real(_conv(den, nu)) / (c * nu1 * nu1)[:, None]
    return g, np.real(hh[:, 1:])


@_inline
def _axis(ep, o, ng, nh, gi, hi, yd, k, preview, hist, acc, out, n):
    """One axis's ZPETC outputs ``out`` (m) at sample ``k``, from the taps ``gi`` of ``g``
    and ``hi`` of ``h`` that are not zero for every candidate of the block (:func:`_live`).

    Taps outside, candidates inside: unit-stride passes that LLVM vectorises, up to four
    taps a pass (each candidate's sum in :meth:`ZPETC.reference_step`'s order), so the
    sum is loaded and stored once per four taps, and the outputs' taps, the output and
    its copy in one pass. ``hist`` is a ring: the output of sample ``k - 1 - i`` is in
    row ``(k - 1 - i) mod nh`` (the values of a shifted history, without the shift). A
    zero tap left out changes no bit: the sum starts at ``+0`` and never becomes ``-0``
    (a sum is ``-0`` only if both terms are), and adding ``+-0`` (a zero times a finite
    reference or output) leaves any other value as it is."""
    last = yd.size - 1
    base = k + preview
    for j in range(n):
        acc[j] = 0.0
    ng_live = gi.size
    i = 0
    while i < ng_live:
        cnt = min(4, ng_live - i)
        t0 = gi[i]
        t1 = gi[i + 1] if cnt > 1 else t0
        t2 = gi[i + 2] if cnt > 2 else t0
        t3 = gi[i + 3] if cnt > 3 else t0
        y0 = yd[min(max(base - t0, 0), last)]
        y1 = yd[min(max(base - t1, 0), last)]
        y2 = yd[min(max(base - t2, 0), last)]
        y3 = yd[min(max(base - t3, 0), last)]
        r0, r1, r2, r3 = o + t0, o + t1, o + t2, o + t3
        if cnt == 4:
            for j in range(n):
                a = acc[j] + ep[r0, j] * y0
                a = a + ep[r1, j] * y1
                a = a + ep[r2, j] * y2
                acc[j] = a + ep[r3, j] * y3
        elif cnt == 3:
            for j in range(n):
                a = acc[j] + ep[r0, j] * y0
                a = a + ep[r1, j] * y1
                acc[j] = a + ep[r2, j] * y2
        elif cnt == 2:
            for j in range(n):
                a = acc[j] + ep[r0, j] * y0
                acc[j] = a + ep[r1, j] * y1
        else:
            for j in range(n):
                acc[j] = acc[j] + ep[r0, j] * y0
        i += cnt
    nh_live = hi.size
    if nh_live > 0 and nh_live <= 2:
        # the common case (paper-xy: 2 of 3): the outputs' taps and the output in one pass
        s0 = hi[0]
        s1 = hi[1] if nh_live > 1 else s0
        q0, q1 = o + ng + s0, o + ng + s1
        w0, w1 = (k - 1 - s0) % nh, (k - 1 - s1) % nh
        if nh_live == 2:
            for j in range(n):
                a = acc[j] - ep[q0, j] * hist[w0, j]
                out[j] = a - ep[q1, j] * hist[w1, j]
        else:
            for j in range(n):
                out[j] = acc[j] - ep[q0, j] * hist[w0, j]
    else:
        for i in hi:
            row = (k - 1 - i) % nh
            r0 = o + ng + i
            for j in range(n):
                acc[j] = acc[j] - ep[r0, j] * hist[row, j]
        for j in range(n):
            out[j] = acc[j]
    if nh > 0:
        row = k % nh
        for j in range(n):
            hist[row, j] = out[j]


@_inline
def _live(ep, o, count, n):
    """The taps ``0 .. count-1`` of rows ``o ..`` that are not zero for every candidate of
    the block (``g`` starts with ``m - deg N_u`` exact zeros, ``h`` ends with
    ``deg N_u``: the acceptable zeros' place holders of :func:`design`)."""
    out = np.empty(count, np.int64)
    m = 0
    for i in range(count):
        for j in range(n):
            if ep[o + i, j] != 0.0:
                out[m] = i
                m += 1
                break
    return out[:m].copy()


@_inline
def _init(ep, es, sig, n):
    nx, mx, ny, my = int(es[1]), int(es[2]), int(es[3]), int(es[4])
    hx = np.empty((mx, n))
    hy = np.empty((my, n))
    hx[:] = sig[X, 0]
    hy[:] = sig[Y, 0]
    ngx, ngy = nx + mx + 1, ny + my + 1
    oy = ngx + mx
    live = (
        _live(ep, 0, ngx, n), _live(ep, ngx, mx, n), _live(ep, oy, ngy, n),
        _live(ep, oy + ngy, my, n),
    )  # fmt: skip
    return hx, hy, np.zeros(n), live


@_inline
def _update(ws, ep, es, k, sig, mx, my, ux, uy, add_x, add_y, rp_x, rp_y, n, h):
    hx, hy, acc, live = ws
    gx, hix, gy, hiy = live
    nx, mmx, ny, mmy = int(es[1]), int(es[2]), int(es[3]), int(es[4])
    ngx = nx + mmx + 1
    _axis(ep, 0, ngx, mmx, gx, hix, sig[X], k, nx, hx, acc, rp_x, n)
    _axis(ep, ngx + mmx, ny + mmy + 1, mmy, gy, hiy, sig[Y], k, ny, hy, acc, rp_y, n)


@register_element
@dataclass(frozen=True)
class ZPETC(AxisElement):
    """Zero-phase-error tracking prefilter per axis (no tuned parameters: it follows the
    candidate's PID gains)."""

    negative_radius: float = 0.5
    kind = "zpetc"
    placement = "prefilter"

    def __post_init__(self) -> None:
        r = check_nonneg(self.negative_radius, "zpetc negative_radius")
        if r > 1.0:
            raise DesignError(f"zpetc negative_radius must be at most 1, got {r!r}")

    @classmethod
    def from_table(cls, table: Any) -> tuple[AxisElement, list[float]]:
        el = cls(negative_radius=table.number("negative_radius", 0.5))
        table.finish()
        return el, []

    def as_dict(self, params: np.ndarray | None = None) -> dict:
        return {"kind": self.kind, "negative_radius": self.negative_radius}

    def _degrees(self, context: ElementContext) -> list[int]:
        """``[n_x, m_x, n_y, m_y]``: the degrees of ``D`` and ``N`` per axis."""
        out = []
        for d, delay in zip(context.discrete, context.delays, strict=True):
            num = np.asarray(d.num_z, float)
            out += [len(d.den_z) - 1 + int(delay) + 2, num.size - np.flatnonzero(num != 0.0)[0] + 1]
        return out

    def settings(self, context: ElementContext) -> np.ndarray:
        return np.array([self.negative_radius, *map(float, self._degrees(context))])

    def rows(self, params: np.ndarray, gains: np.ndarray, context: ElementContext) -> np.ndarray:
        blocks = []
        for a in range(2):
            num, den = closed_loop_z(
                context.discrete[a], context.controllers[a], gains[:, 3 * a : 3 * a + 3],
                context.sample_time, context.delays[a],
            )  # fmt: skip
            g, hh = design(num, den, self.negative_radius)
            blocks += [g, hh]
        return np.hstack(blocks)

    def reference_init(self, rows: np.ndarray, settings: np.ndarray, sig: np.ndarray) -> Any:
        nb = rows.shape[0]
        mx, my = int(settings[2]), int(settings[4])
        return np.full((mx, nb), sig[X, 0]), np.full((my, nb), sig[Y, 0])

    def reference_step(
        self, state, rows, settings, k, sig, mx, my, ux, uy, add_x, add_y, rp_x, rp_y
    ):
        hx, hy = state
        nx, mmx, ny, mmy = (int(v) for v in settings[1:5])
        ngx = nx + mmx + 1
        for o, ng, nh, yd, preview, hist, out in (
            (0, ngx, mmx, sig[X], nx, hx, rp_x),
            (ngx + mmx, ny + mmy + 1, mmy, sig[Y], ny, hy, rp_y),
        ):
            last = yd.size - 1
            acc = np.zeros(rows.shape[0])
            for i in range(ng):
                acc += rows[:, o + i] * yd[min(max(k + preview - i, 0), last)]
            for i in range(nh):
                acc -= rows[:, o + ng + i] * hist[i]
            hist[1:] = hist[:-1].copy()
            hist[0] = acc
            out[:] = acc

    def compiled(self) -> CompiledElement:
        return CompiledElement(_init, _update)

    def c_code(self, rows: np.ndarray, settings: np.ndarray, name: str) -> ElementCCode:
        """The prefilter per axis with this design's coefficients, in
        :meth:`reference_step`'s order: the reference ``n`` samples ahead (the fixed
        preview ``n = deg D``) and ``m`` behind, its own ``m`` past outputs in the state
        (the reference's start at the first sample, as the simulators hold it)."""
        nx, mmx, ny, mmy = (int(v) for v in settings[1:5])
        ngx = nx + mmx + 1
        consts, lines, state = "", [], []
        preview = history = 0
        for axis, o, ng, nh, p in (("x", 0, ngx, mmx, nx), ("y", ngx + mmx, ny + mmy + 1, mmy, ny)):
            up = name.upper() + "_" + axis.upper()
            consts += c_array(f"{up}_G", rows[o : o + ng])
            consts += c_array(f"{up}_H", rows[o + ng : o + ng + nh])
            state.append(f"dax_real hist_{axis}[{max(nh, 1)}];")
            preview, history = max(preview, p), max(history, ng - 1 - p)
            r, hist = f"REF_{axis.upper()}", f"e->hist_{axis}"
            lines.append(
                f"{{\n    dax_real acc = 0.0;\n    int i;\n"
                f"    if (first) {{\n        for (i = 0; i < {max(nh, 1)}; ++i) "
                f"{hist}[i] = {r}(0);\n    }}\n"
                f"    for (i = 0; i < {ng}; ++i) acc += {up}_G[i] * {r}({p} - i);\n"
                + (
                    f"    for (i = 0; i < {nh}; ++i) acc -= {up}_H[i] * {hist}[i];\n"
                    f"    for (i = {nh - 1}; i > 0; --i) {hist}[i] = {hist}[i - 1];\n"
                    f"    {hist}[0] = acc;\n"
                    if nh > 0
                    else ""
                )
                + f"    rp_{axis} = acc;\n}}\n"
            )
        return ElementCCode(tuple(state), "".join(lines), consts, preview, max(history, 0))
