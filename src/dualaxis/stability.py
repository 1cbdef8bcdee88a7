"""Nominal stability, reliable H-infinity norms and the small-gain certificate (Eqs. 14-19).

Everything here is batched over candidates (leading dimension ``B``) and vectorised
with numpy, so that a tuner can certify a whole generation at once.

Loops
-----
Per axis, with plant ``G = Np/Dp`` and feedback PID ``C = Nc/Dc``, the characteristic
polynomial is ``Delta = Dp Dc + Np Nc`` and ``H = G/(1 + G C) = Np Dc / Delta`` is the map
from a signal added to the axis drive command (V) to the axis position (m). ``H`` does
not depend on the setpoint weights ``(b, c)`` of a 2-DOF PID.

Two domains:

``"discrete"`` (default)
    The sampled-data loop that :func:`dualaxis.simulation.simulate` runs: ZOH plant
    (:func:`dualaxis.plants.discretize`) and the backward-Euler PID of
    :mod:`dualaxis.controllers`. Polynomials are kept in the *delta* variable
    ``w = z - 1`` rather than in ``z``: at 1 kHz the slow closed-loop poles sit within
    ``1e-6`` of ``z = 1``, where the ``z`` coefficients lose the information in
    cancellation (``Delta(1)`` is a difference of numbers ``1e12`` times larger). In ``w``
    these small quantities are coefficients in their own right, so roots near ``z = 1``
    and the frequency response at low frequencies keep full relative accuracy.
    The frequency response is evaluated at ``w = exp(j w h) - 1`` (computed without
    cancellation), up to the Nyquist frequency ``pi/h``.
``"continuous"``
    The paper's analysis: plant ``num/den`` in ``s`` and the continuous PID of
    :func:`dualaxis.controllers.pid_polynomials` (``sample_time=None``). An ideal derivative
    makes ``C`` improper, but ``H`` stays proper.

A PID without integral action (``ki = 0``) has a common factor ``z - 1`` (``s``) in its
numerator and denominator; it is cancelled (in discrete, replaced by ``z``, which keeps
the polynomial length and adds a harmless root at ``z = 0``), so a PD loop is not
mistaken for a marginally stable one. The simulator's unused integrator state is the
cancelled, unobservable mode.

Stability margin
----------------
A loop is called stable when every closed-loop root decays at least at rate
``min_decay`` (1/s; default ``1e-6``): ``|z| < exp(-min_decay h)`` or
``Re s < -min_decay``. A root this slow (a time constant over ten days) is
indistinguishable from a marginal one in floating point; the paper's Table 1 loops have
their slowest poles near ``-8e-4`` rad/s, far inside the margin.

Certificate
-----------
See :func:`certify` and ``docs/stability.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .compensators import NeuralCompensator, NoCompensator, PIDCompensator
from .controllers import PIDStructure, pid_polynomials
from .errors import DesignError
from .io.jsonio import finite_or_none
from .plants import DiscretePlant, Plant, discretize
from .system import DualAxisSystem

__all__ = [
    "DOMAINS",
    "AxisLoop",
    "Certificate",
    "RootSummary",
    "axis_loop",
    "axis_loops",
    "certify",
    "hinf_norm",
    "loop_stability",
    "neural_linearisation",
    "nominal_stability",
    "nominal_stable",
    "polynomial_roots",
]

DOMAINS = ("discrete", "continuous")

#: Default minimum decay rate (1/s) a root must have to count as stable.
MIN_DECAY = 1e-6

#: Grid density of the frequency sweep (points per decade) and its bounds.
_PER_DECADE = 40
_MIN_GRID, _MAX_GRID = 200, 1600
#: Local maxima of the sweep that are refined, points per zoom step, zoom steps.
_N_REFINE, _ZOOM_POINTS, _ZOOM_STEPS = 3, 17, 9


def _check_domain(domain: str) -> str:
    if domain not in DOMAINS:
        raise DesignError(
            f"unknown stability domain {domain!r}; choose one of {', '.join(DOMAINS)}"
        )
    return domain


# --------------------------------------------------------------------------------------
# Batched polynomial arithmetic (descending powers, last axis = coefficients)
# --------------------------------------------------------------------------------------


def _polymul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of batched polynomials ``a (..., m)`` and ``b (..., n)`` -> ``(..., m+n-1)``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape[-1] > b.shape[-1]:
        a, b = b, a
    m, n = a.shape[-1], b.shape[-1]
    shape = (*np.broadcast_shapes(a.shape[:-1], b.shape[:-1]), m + n - 1)
    out = np.zeros(shape)
    for i in range(m):
        out[..., i : i + n] += a[..., i : i + 1] * b
    return out


def _polyadd(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum of batched polynomials of possibly different lengths (right-aligned)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n = max(a.shape[-1], b.shape[-1])
    return _pad(a, n) + _pad(b, n)


def _pad(p: np.ndarray, n: int) -> np.ndarray:
    """Left-pad coefficients with zeros to length ``n``."""
    p = np.asarray(p, dtype=float)
    k = n - p.shape[-1]
    if k <= 0:
        return p
    return np.concatenate([np.zeros((*p.shape[:-1], k)), p], axis=-1)


def _polyval(p: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Horner evaluation of ``p (B, m)`` at points ``x (B, K)``."""
    out = np.zeros(x.shape, dtype=complex) + p[:, :1]
    for i in range(1, p.shape[1]):
        out = out * x + p[:, i : i + 1]
    return out


def _taylor_shift(p: np.ndarray, c: float) -> np.ndarray:
    """Coefficients of ``q(x) = p(x + c)`` (batched)."""
    p = np.asarray(p, dtype=float)
    out = p[..., :1].copy()
    for i in range(1, p.shape[-1]):
        # out * (x + c) + p_i
        out = np.concatenate([out, np.zeros((*out.shape[:-1], 1))], axis=-1)
        out[..., 1:] += c * out[..., :-1]
        out[..., -1] += p[..., i]
    return out


def _degree(p: np.ndarray) -> np.ndarray:
    """Actual degree per row (exact leading zeros removed); ``-1`` for the zero polynomial."""
    nz = p != 0
    lead = np.argmax(nz, axis=-1)
    return np.where(nz.any(axis=-1), p.shape[-1] - 1 - lead, -1)


def _divide_by_origin(p: np.ndarray, rows: np.ndarray, domain: str) -> np.ndarray:
    """Divide rows of ``p`` that vanish exactly at the origin of the working variable.

    ``w = 0`` (``z = 1``) in discrete: ``p/w`` is multiplied by ``1 + w = z`` to keep
    the length; ``s = 0`` in continuous: ``p/s`` is left-padded with a zero.
    """
    q = p.copy()
    if not np.any(rows):
        return q
    r = p[rows, :-1]
    if domain == "discrete":
        q[rows] = _polyadd(np.concatenate([r, np.zeros((r.shape[0], 1))], axis=1), r)
    else:
        q[rows] = _pad(r, p.shape[1])
    return q


def _cancel_origin(num: np.ndarray, den: np.ndarray, domain: str) -> tuple[np.ndarray, np.ndarray]:
    """Cancel common *exact* roots at ``z = 1`` (``w = 0``) or ``s = 0`` of a rational function.

    Exact zeros arise only structurally (an integrator in a denominator, a missing
    integral gain, a differentiating zero), so an exact test is the right one.
    """
    num, den = num.copy(), den.copy()
    for _ in range(min(num.shape[1], den.shape[1])):
        rows = (num[:, -1] == 0) & (den[:, -1] == 0) & np.any(den != 0, axis=1)
        if not np.any(rows):
            break
        num = _divide_by_origin(num, rows, domain)
        den = _divide_by_origin(den, rows, domain)
    return num, den


def polynomial_roots(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roots of batched polynomials by companion-matrix eigenvalues.

    Parameters
    ----------
    p
        ``(B, m)`` real coefficients, descending powers. Exact leading zeros lower the
        degree of a row (rows are grouped by degree, one ``eigvals`` call per group).

    Returns
    -------
    roots
        ``(B, m-1)`` complex, padded with NaN beyond each row's degree (and all NaN for
        a row with a non-finite coefficient).
    degree
        ``(B,)`` actual degree per row (``-1``: zero polynomial or non-finite).
    """
    p = np.atleast_2d(np.asarray(p, dtype=float))
    nb, m = p.shape
    roots = np.full((nb, max(m - 1, 0)), np.nan + 0j)
    finite = np.all(np.isfinite(p), axis=1)
    deg = np.where(finite, _degree(np.where(finite[:, None], p, 0.0)), -1)
    for d in np.unique(deg):
        if d <= 0:
            continue
        rows = np.flatnonzero(deg == d)
        q = p[rows, m - 1 - d :]
        comp = np.zeros((rows.size, d, d))
        comp[:, 0, :] = -q[:, 1:] / q[:, :1]
        comp[:, np.arange(1, d), np.arange(d - 1)] = 1.0
        roots[rows, :d] = np.linalg.eigvals(comp)
    return roots, deg


# --------------------------------------------------------------------------------------
# Axis loops
# --------------------------------------------------------------------------------------


def _pid_delta(gains: np.ndarray, filter_time: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The backward-Euler PID of :mod:`dualaxis.controllers` in ``w = z - 1``.

    ``I = h z/(z-1) = h (1+w)/w``, ``D = (z-1)/((Tf+h) z - Tf) = w/(a1 w + h)`` with
    ``a1 = Tf + h``; over the common denominator ``w (a1 w + h)`` the numerator is
    ``kp w (a1 w + h) + ki h (1+w)(a1 w + h) + kd w^2``. Written out here (rather than
    shifted from :func:`pid_polynomials`) so that the structural zeros are exact.
    """
    kp, ki, kd = gains[:, 0:1], gains[:, 1:2], gains[:, 2:3]
    a1 = filter_time + h
    one = np.ones_like(kp)
    num = np.hstack([kp * a1 + ki * h * a1 + kd, kp * h + ki * h * (a1 + h), ki * h * h])
    den = np.hstack([a1 * one, h * one, 0.0 * one])
    return _cancel_origin(num, den, "discrete")


def _controller(
    gains: np.ndarray, derivative_filter: float, domain: str, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """Feedback-path PID ``(num, den)`` ``(B, 3)`` in ``w`` (discrete) or ``s`` (continuous),
    with the factor ``z - 1`` (``s``) of a PID without integral action cancelled."""
    g = np.asarray(gains, dtype=float).reshape(-1, 3)
    if domain == "discrete":
        tf = 0.0 if math.isinf(derivative_filter) else 1.0 / derivative_filter
        return _pid_delta(g, tf, h)
    num, den = pid_polynomials(g, PIDStructure(derivative_filter=derivative_filter), None)
    return _cancel_origin(num, den, "continuous")


@dataclass(frozen=True)
class AxisLoop:
    """Batched polynomials of one PID axis loop.

    Attributes
    ----------
    domain : ``"discrete"`` or ``"continuous"``
    sample_time : h in s (used by the discrete domain)
    variable : ``"w"`` (``w = z - 1``, discrete) or ``"s"`` (continuous)
    plant_num, plant_den : ``(1, n)`` plant polynomials in ``variable``
    ctrl_num, ctrl_den : ``(B, 3)`` feedback-path PID polynomials in ``variable``
    char : ``(B, L)`` characteristic polynomial ``Delta = Dp Dc + Np Nc``
    h_num : ``(B, L)`` numerator ``Np Dc`` of ``H = G/(1+GC)`` (V -> m)
    """

    domain: str
    sample_time: float
    variable: str
    plant_num: np.ndarray
    plant_den: np.ndarray
    ctrl_num: np.ndarray
    ctrl_den: np.ndarray
    char: np.ndarray
    h_num: np.ndarray

    @property
    def batch_size(self) -> int:
        return self.char.shape[0]

    def in_z(self) -> tuple[np.ndarray, np.ndarray]:
        """``(h_num, char)`` in descending powers of ``z`` (discrete) or ``s`` (unchanged)."""
        if self.variable == "s":
            return self.h_num, self.char
        return _taylor_shift(self.h_num, -1.0), _taylor_shift(self.char, -1.0)

    def well_posed(self) -> np.ndarray:
        """``(B,)`` bool: ``1 + G C`` does not vanish at infinity (``deg Delta = deg Dp Dc``).

        Always true for the discrete loop (the ZOH plant is strictly proper); in
        continuous time an improper PID on a relative-degree-1 plant can violate it."""
        return _degree(self.char) == _degree(_polymul(self.plant_den, self.ctrl_den))


def axis_loop(
    plant: Plant,
    gains: np.ndarray,
    structure: PIDStructure,
    *,
    domain: str = "discrete",
    sample_time: float = 1e-3,
    discrete: DiscretePlant | None = None,
) -> AxisLoop:
    """Polynomials of the axis loop ``plant`` + PID ``gains (B, 3)`` in ``domain``.

    ``sample_time`` (s) is the controller's ``h``; it is ignored in continuous time.
    ``discrete`` may pass the plant's ZOH discretisation at ``h`` if already computed.
    """
    _check_domain(domain)
    h = float(sample_time)
    if domain == "discrete":
        dp = discrete if discrete is not None else discretize(plant, h)
        pn = _taylor_shift(np.asarray(dp.num_z, dtype=float)[None, :], 1.0)
        pd = _taylor_shift(np.asarray(dp.den_z, dtype=float)[None, :], 1.0)
        var = "w"
    else:
        pn = np.asarray(plant.num, dtype=float)[None, :]
        pd = np.asarray(plant.den, dtype=float)[None, :]
        var = "s"
    cn, cd = _controller(gains, structure.derivative_filter, domain, h)
    char = _polyadd(_polymul(pd, cd), _polymul(pn, cn))
    hnum = _pad(_polymul(pn, cd), char.shape[1])
    hnum = np.broadcast_to(hnum, char.shape).copy()
    return AxisLoop(domain, h, var, pn, pd, cn, cd, char, hnum)


def axis_loops(
    system: DualAxisSystem, params: np.ndarray, domain: str = "discrete"
) -> tuple[AxisLoop, AxisLoop]:
    """The X and Y axis loops of a population ``params (B, P)``."""
    gx, gy, _ = system.split(params)
    h = system.sample_time
    dx = system.discrete_x if domain == "discrete" else None
    dy = system.discrete_y if domain == "discrete" else None
    return (
        axis_loop(
            system.plant_x, gx, system.controller_x, domain=domain, sample_time=h, discrete=dx
        ),
        axis_loop(
            system.plant_y, gy, system.controller_y, domain=domain, sample_time=h, discrete=dy
        ),
    )


# --------------------------------------------------------------------------------------
# Roots and nominal stability
# --------------------------------------------------------------------------------------


def _to_s(roots: np.ndarray, variable: str, h: float) -> np.ndarray:
    """Continuous-equivalent roots ``log(z)/h`` of roots in ``w`` (identity for ``s``).

    ``log|1+w|`` is formed as ``log1p(2 Re w + |w|^2)/2`` so that roots near ``z = 1``
    keep their (tiny) decay rate; ``z = 0`` maps to ``-inf``."""
    if variable == "s":
        return roots
    with np.errstate(divide="ignore", invalid="ignore"):
        mag = 0.5 * np.log1p(2.0 * roots.real + np.abs(roots) ** 2)
        ang = np.angle(1.0 + roots)
    out = np.empty(roots.shape, dtype=complex)
    out.real, out.imag = mag / h, ang / h
    return out


@dataclass(frozen=True)
class RootSummary:
    """Closed-loop roots of a batch of characteristic polynomials.

    Attributes
    ----------
    stable : (B,) bool, every root decays faster than ``min_decay``
    spectral : (B,) spectral radius ``max |z|`` (discrete) or abscissa ``max Re s`` (continuous)
    growth_rate : (B,) ``max Re log(z)/h`` or ``max Re s``, 1/s (negative when stable)
    roots : (B, n) roots in ``z`` or ``s`` (NaN-padded)
    """

    stable: np.ndarray
    spectral: np.ndarray
    growth_rate: np.ndarray
    roots: np.ndarray


def _summarise(
    char: np.ndarray,
    variable: str,
    h: float,
    min_decay: float,
    well_posed: np.ndarray | None = None,
) -> tuple[RootSummary, np.ndarray]:
    """Roots of ``char`` in its variable; returns the summary and the s-equivalent roots."""
    r, deg = polynomial_roots(char)
    rs = _to_s(r, variable, h)
    with np.errstate(invalid="ignore"):
        growth = np.max(np.where(np.isnan(rs.real), -np.inf, rs.real), axis=1, initial=-np.inf)
    growth = np.where(deg < 0, np.inf, growth)
    if well_posed is not None:
        growth = np.where(well_posed, growth, np.inf)
    if variable == "w":
        z = 1.0 + r
        spectral = np.max(np.where(np.isnan(z), 0.0, np.abs(z)), axis=1, initial=0.0)
        spectral = np.where(np.isfinite(growth), spectral, np.inf)
    else:
        z = r
        spectral = growth
    return RootSummary(growth < -min_decay, spectral, growth, z), rs


def _loop_summary(loop: AxisLoop, min_decay: float) -> tuple[RootSummary, np.ndarray]:
    return _summarise(loop.char, loop.variable, loop.sample_time, min_decay, loop.well_posed())


def loop_stability(loop: AxisLoop, *, min_decay: float = MIN_DECAY) -> RootSummary:
    """Closed-loop roots of one axis loop (an ill-posed continuous loop is unstable)."""
    return _loop_summary(loop, min_decay)[0]


def nominal_stability(
    system: DualAxisSystem,
    params: np.ndarray,
    domain: str = "discrete",
    *,
    min_decay: float = MIN_DECAY,
) -> tuple[RootSummary, RootSummary]:
    """Closed-loop roots of the two PID axis loops without compensator (X, Y)."""
    lx, ly = axis_loops(system, params, _check_domain(domain))
    return _loop_summary(lx, min_decay)[0], _loop_summary(ly, min_decay)[0]


def nominal_stable(
    system: DualAxisSystem,
    params: np.ndarray,
    domain: str = "discrete",
    *,
    min_decay: float = MIN_DECAY,
) -> np.ndarray:
    """``(B, 2)`` bool: whether each candidate's X and Y PID loops are stable.

    Cheap (two batched eigenvalue calls); meant for a tuner's offspring filter."""
    sx, sy = nominal_stability(system, params, domain, min_decay=min_decay)
    return np.column_stack([sx.stable, sy.stable])


# --------------------------------------------------------------------------------------
# Supremum of |F(j w)| over frequency
# --------------------------------------------------------------------------------------


def _frequency_variable(omega: np.ndarray, variable: str, h: float) -> np.ndarray:
    """``s = j w``, or ``w = exp(j w h) - 1`` formed without cancellation."""
    if variable == "s":
        return 1j * omega
    half = 0.5 * omega * h
    sn = np.sin(half)
    return -2.0 * sn * sn + 1j * np.sin(omega * h)


def _grid(
    features: np.ndarray, domain: str, h: float, n_grid: int | None
) -> tuple[np.ndarray, np.ndarray]:
    """Sweep frequencies ``(B, N)`` (sorted, rad/s) and the upper end ``(B,)``.

    ``features`` are s-equivalent poles and zeros ``(B, R)``: their magnitudes set the
    range of the log grid, and their imaginary parts (and those +- the real part) are
    added, so a resonance is sampled at its peak whatever its damping."""
    mag = np.abs(features)
    ok = np.isfinite(mag) & (mag > 0)
    big = np.max(np.where(ok, mag, 0.0), axis=1, initial=0.0)
    small = np.min(np.where(ok, mag, np.inf), axis=1, initial=np.inf)
    if domain == "discrete":
        hi = np.full(features.shape[0], math.pi / h)
    else:
        hi = np.maximum(1e3 * big, 1e3)
    small = np.where(np.isfinite(small), small, 1.0)
    lo = np.clip(small / 1e3, hi * 1e-15, hi * 1e-3)
    decades = float(np.max(np.log10(hi / lo)))
    n = n_grid or int(np.clip(math.ceil(_PER_DECADE * decades), _MIN_GRID, _MAX_GRID))
    base = lo[:, None] * (hi / lo)[:, None] ** np.linspace(0.0, 1.0, n)[None, :]
    im, re = np.abs(features.imag), np.abs(features.real)
    extra = np.concatenate([im, im + re, np.abs(im - re), mag], axis=1)
    extra = np.where(np.isfinite(extra), np.minimum(extra, hi[:, None]), hi[:, None])
    parts = [np.zeros((features.shape[0], 1)), base, extra]
    if domain == "continuous":
        # The limit as w -> inf, for functions that are proper but not strictly proper.
        parts.append(1e6 * hi[:, None])
    grid = np.concatenate(parts, axis=1)
    return np.sort(grid, axis=1), hi


def _zoom(mag, a: np.ndarray, b: np.ndarray, best_f: np.ndarray, best_w: np.ndarray):
    """Refine maxima in brackets ``[a, b]`` (each ``(B, k)``) by repeated fine sampling.

    Each step samples ``_ZOOM_POINTS`` points (log-spaced; linear when ``a = 0``), keeps
    the neighbours of the best as the new bracket, and so shrinks it ~8x. Vectorised
    over candidates and brackets; returns the best value and frequency ``(B,)``."""
    nb, k = a.shape
    u = np.linspace(0.0, 1.0, _ZOOM_POINTS)
    for _ in range(_ZOOM_STEPS):
        pos = a > 0
        ratio = np.where(pos, b / np.where(pos, a, 1.0), 1.0)
        w = np.where(
            pos[..., None],
            a[..., None] * ratio[..., None] ** u,
            b[..., None] * u,
        )
        f = mag(w.reshape(nb, -1)).reshape(nb, k, -1)
        f = np.where(np.isnan(f), np.inf, f)
        j = np.argmax(f, axis=2)
        fj = np.take_along_axis(f, j[..., None], axis=2)[..., 0]
        wj = np.take_along_axis(w, j[..., None], axis=2)[..., 0]
        i = np.argmax(fj, axis=1)
        cand_f = fj[np.arange(nb), i]
        better = cand_f > best_f
        best_f = np.where(better, cand_f, best_f)
        best_w = np.where(better, wj[np.arange(nb), i], best_w)
        jl = np.clip(j - 1, 0, _ZOOM_POINTS - 1)
        jr = np.clip(j + 1, 0, _ZOOM_POINTS - 1)
        a = np.take_along_axis(w, jl[..., None], axis=2)[..., 0]
        b = np.take_along_axis(w, jr[..., None], axis=2)[..., 0]
    return best_f, best_w


def _sup(
    mag, features: np.ndarray, domain: str, h: float, n_grid: int | None = None, refine: bool = True
):
    """``sup_w mag(w)`` per candidate for a magnitude function ``mag((B, K)) -> (B, K)``.

    A dense log sweep plus the feature frequencies, then the best ``_N_REFINE`` local
    maxima of the sweep are refined by :func:`_zoom`. Returns ``(value, frequency)``."""
    grid, _ = _grid(features, domain, h, n_grid)
    nb, n = grid.shape
    f = mag(grid)
    f = np.where(np.isnan(f), np.inf, f)
    rows = np.arange(nb)
    i0 = np.argmax(f, axis=1)
    best_f, best_w = f[rows, i0], grid[rows, i0]
    # Local maxima of the sweep (duplicated frequencies count once).
    left = np.concatenate([np.full((nb, 1), -np.inf), f[:, :-1]], axis=1)
    right = np.concatenate([f[:, 1:], np.full((nb, 1), -np.inf)], axis=1)
    dup = np.concatenate([np.zeros((nb, 1), bool), grid[:, 1:] == grid[:, :-1]], axis=1)
    peak = (f >= left) & (f >= right) & ~dup & np.isfinite(f)
    score = np.where(peak, f, -np.inf)
    k = min(_N_REFINE, n)
    idx = np.argsort(-score, axis=1)[:, :k]
    # Bracket each maximum by its nearest *distinct* neighbours.
    cols = np.broadcast_to(np.arange(n), (nb, n))
    first = np.maximum.accumulate(np.where(~dup, cols, 0), axis=1)
    new_r = np.concatenate([grid[:, :-1] != grid[:, 1:], np.ones((nb, 1), bool)], axis=1)
    last = np.flip(np.minimum.accumulate(np.flip(np.where(new_r, cols, n - 1), 1), axis=1), 1)
    lo_i = np.clip(np.take_along_axis(first, idx, axis=1) - 1, 0, n - 1)
    hi_i = np.clip(np.take_along_axis(last, idx, axis=1) + 1, 0, n - 1)
    a = np.take_along_axis(grid, lo_i, axis=1)
    b = np.take_along_axis(grid, hi_i, axis=1)
    finite = np.isfinite(best_f)
    if refine and np.any(finite):
        rf, rw = _zoom(mag, a[finite], b[finite], best_f[finite], best_w[finite])
        best_f, best_w = best_f.copy(), best_w.copy()
        best_f[finite], best_w[finite] = rf, rw
    return best_f, best_w


def _rational_mag_numpy(num, den, omega, variable: str, h: float) -> np.ndarray:
    x = _frequency_variable(omega, variable, h)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(_polyval(num, x)) / np.abs(_polyval(den, x))


try:  # The tuner screens thousands of candidates a generation: one fused compiled pass.
    import numba as _nb

    @_nb.njit(cache=True, nogil=True, parallel=True)
    def _rational_mag_compiled(num, den, omega, discrete, h):  # pragma: no cover - compiled
        nb, nk = omega.shape
        out = np.empty((nb, nk))
        for b in _nb.prange(nb):
            for k in range(nk):
                w = omega[b, k]
                if discrete:
                    sn = np.sin(0.5 * w * h)
                    x = complex(-2.0 * sn * sn, np.sin(w * h))
                else:
                    x = complex(0.0, w)
                pn = complex(num[b, 0], 0.0)
                for i in range(1, num.shape[1]):
                    pn = pn * x + num[b, i]
                pd = complex(den[b, 0], 0.0)
                for i in range(1, den.shape[1]):
                    pd = pd * x + den[b, i]
                an, ad = abs(pn), abs(pd)
                if ad == 0.0:
                    out[b, k] = np.inf if an > 0.0 else np.nan
                else:
                    out[b, k] = an / ad
        return out

except ImportError:  # pragma: no cover - numba is a dependency; keep numpy working anyway
    _rational_mag_compiled = None


def _rational_mag(num: np.ndarray, den: np.ndarray, variable: str, h: float):
    """``|num(x)/den(x)|`` at ``x = s = jw`` or ``x = w = exp(jwh) - 1`` (batched)."""
    num = np.ascontiguousarray(num, dtype=float)
    den = np.ascontiguousarray(den, dtype=float)

    def mag(omega: np.ndarray) -> np.ndarray:
        if _rational_mag_compiled is None:
            return _rational_mag_numpy(num, den, omega, variable, h)
        om = np.ascontiguousarray(np.broadcast_to(omega, (num.shape[0], np.shape(omega)[-1])))
        return _rational_mag_compiled(num, den, om, variable == "w", float(h))

    return mag


def _hinf(
    num: np.ndarray,
    den: np.ndarray,
    variable: str,
    h: float,
    min_decay: float,
    *,
    den_summary: tuple[RootSummary, np.ndarray] | None = None,
    n_grid: int | None = None,
    refine: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """H-infinity norm of ``num/den`` in ``variable`` (``"s"`` or ``"w"``); see :func:`hinf_norm`.

    With ``refine=False`` (and a small ``n_grid``) it returns the largest sampled
    magnitude: a cheap *lower* bound of the norm, used to screen candidates."""
    domain = "continuous" if variable == "s" else "discrete"
    num = np.atleast_2d(np.asarray(num, dtype=float))
    den = np.atleast_2d(np.asarray(den, dtype=float))
    nb = max(num.shape[0], den.shape[0])
    num = np.broadcast_to(num, (nb, num.shape[1])).copy()
    den = np.broadcast_to(den, (nb, den.shape[1])).copy()
    num, cden = _cancel_origin(num, den, domain)
    if den_summary is None or not np.array_equal(cden, den):
        den_summary = _summarise(cden, variable, h, min_decay)
    den = cden
    summary, poles = den_summary
    zr, _ = polynomial_roots(num)
    features = np.concatenate([poles, _to_s(zr, variable, h)], axis=1)
    dn, dd = _degree(num), _degree(den)
    ok = summary.stable & (dd >= 0)
    if domain == "continuous":
        ok &= dn <= dd
    norm = np.full(nb, np.inf)
    freq = np.full(nb, np.nan)
    zero = ok & (dn < 0)
    norm[zero], freq[zero] = 0.0, 0.0
    live = ok & ~zero
    if np.any(live):
        v, w = _sup(
            _rational_mag(num[live], den[live], variable, h),
            features[live],
            domain,
            h,
            n_grid,
            refine,
        )
        if domain == "continuous":
            # A proper, not strictly proper, function approaches |lead ratio| as w -> inf.
            n_l, d_l = num[live], den[live]
            lead_n = n_l[np.arange(n_l.shape[0]), n_l.shape[1] - 1 - dn[live]]
            lead_d = d_l[np.arange(d_l.shape[0]), d_l.shape[1] - 1 - dd[live]]
            lim = np.where(dn[live] == dd[live], np.abs(lead_n / lead_d), 0.0)
            w = np.where(lim >= v, np.inf, w)
            v = np.maximum(v, lim)
        norm[live], freq[live] = v, w
    return norm, freq


def hinf_norm(
    num: np.ndarray,
    den: np.ndarray,
    domain: str = "discrete",
    sample_time: float | None = None,
    *,
    delta: bool = False,
    min_decay: float = MIN_DECAY,
    n_grid: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """H-infinity norm of batched SISO rational functions ``num/den``.

    Reliable for any coefficients, including improper controllers inside proper loops
    (an ideal derivative, where python-control refuses): the magnitude is swept on a
    log-spaced grid (discrete: up to the Nyquist frequency ``pi/h``; continuous: three
    decades beyond the extreme pole/zero magnitudes, plus the limit at infinity), plus
    ``w = 0`` and the frequencies of the poles and zeros (``|angle z|/h`` or ``|Im s|``,
    and those +- the decay rate), so that narrow resonant peaks cannot be missed; the
    best local maxima are then refined by a vectorised zoom search in log frequency.

    Parameters
    ----------
    num, den
        ``(B, m)``/``(B, n)`` (or 1-D, broadcast) coefficients in descending powers of
        ``z`` (discrete), ``w = z - 1`` (discrete, ``delta=True``) or ``s`` (continuous).
    domain
        ``"discrete"`` or ``"continuous"``.
    sample_time
        ``h`` in s; required for the discrete domain.
    delta
        The discrete coefficients are in ``w = z - 1`` (more accurate near ``z = 1``).
    min_decay
        Stability margin (1/s): a pole decaying slower counts as unstable.
    n_grid
        Number of log-spaced sweep points (default: 40 per decade, 200-1600).

    Returns
    -------
    norm
        ``(B,)`` ``sup_w |num/den|``; ``inf`` for an unstable (or marginal) denominator
        or an improper continuous function.
    frequency
        ``(B,)`` frequency of the peak in rad/s (NaN where the norm is infinite,
        ``inf`` where the supremum is the limit as ``w -> inf``).
    """
    _check_domain(domain)
    num = np.atleast_2d(np.asarray(num, dtype=float))
    den = np.atleast_2d(np.asarray(den, dtype=float))
    if domain == "discrete":
        if sample_time is None or not (math.isfinite(sample_time) and sample_time > 0):
            raise DesignError(
                f"hinf_norm: the discrete domain needs a positive sample_time, got {sample_time!r}"
            )
        h = float(sample_time)
        if not delta:
            num, den = _taylor_shift(num, 1.0), _taylor_shift(den, 1.0)
        return _hinf(num, den, "w", h, min_decay, n_grid=n_grid)
    return _hinf(num, den, "s", 1.0, min_decay, n_grid=n_grid)


# --------------------------------------------------------------------------------------
# Compensators as linear systems
# --------------------------------------------------------------------------------------


def _derivative(filter_time: float, domain: str, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The filtered derivative ``D`` of the compensator input: ``w/(a1 w + h)`` or ``s/(Tf s + 1)``."""
    if domain == "discrete":
        return np.array([[1.0, 0.0]]), np.array([[filter_time + h, h]])
    return np.array([[1.0, 0.0]]), np.array([[filter_time, 1.0]])


def _derivative_peak(filter_time: float, domain: str, h: float) -> float:
    """``sup_w |D|``: ``2/(2 Tf + h)`` at Nyquist (discrete), ``N = 1/Tf`` (continuous)."""
    if domain == "discrete":
        return 2.0 / (2.0 * filter_time + h)
    return math.inf if filter_time == 0 else 1.0 / filter_time


def neural_linearisation(comp: NeuralCompensator, params: np.ndarray) -> np.ndarray:
    """``(B, 2)`` slopes ``(k1, k2)`` of the network at the origin: ``d ~ k1 eps + k2 D eps``.

    ``(k1, k2) = W2 diag(psi'(b)) W1`` with ``psi'(b) = (lam beta/2)(1 - tanh^2(beta b/2))``."""
    w1, w2, b = comp.unpack(params)
    slope = comp.slope * (1.0 - np.tanh(0.5 * comp.beta * b) ** 2)
    return np.einsum("bh,bhi->bi", w2 * slope[:, None], w1)


def _linear_compensator(system: DualAxisSystem, pc: np.ndarray, domain: str):
    """``(Ncc, Dcc)`` of the compensator as (or linearised to) an LTI map ``eps -> d``."""
    comp, h = system.compensator, system.sample_time
    nb = pc.shape[0]
    if isinstance(comp, PIDCompensator):
        return _controller(pc, comp.derivative_filter, domain, h)
    if isinstance(comp, NeuralCompensator):
        k = neural_linearisation(comp, pc)
        dn, dd = _derivative(comp.filter_time, domain, h)
        num = _polyadd(k[:, 0:1] * dd, k[:, 1:2] * dn)
        return num, np.broadcast_to(dd, (nb, dd.shape[1])).copy()
    return np.zeros((nb, 1)), np.ones((nb, 1))


# --------------------------------------------------------------------------------------
# The certificate
# --------------------------------------------------------------------------------------


def _safe_mul(*xs) -> np.ndarray:
    """Product with ``0 * inf = 0``: a channel with an exactly zero weight carries nothing."""
    out = np.ones(np.broadcast_shapes(*(np.shape(x) for x in xs)))
    zero = np.zeros(out.shape, bool)
    for x in xs:
        x = np.asarray(x, dtype=float)
        zero |= x == 0
        with np.errstate(invalid="ignore"):
            out = out * x
    return np.where(zero, 0.0, out)


def _angle_weights(theta) -> tuple[float, float, float, bool]:
    """``(max sin^2, max cos^2, max|sin| max|cos|, constant)`` over the angle(s) (rad)."""
    try:
        th = np.atleast_1d(np.asarray(theta, dtype=float)).ravel()
    except (TypeError, ValueError):
        raise DesignError(
            f"certify: theta must be an angle or array of angles in rad, got {theta!r}"
        ) from None
    if th.size == 0 or not np.all(np.isfinite(th)):
        raise DesignError("certify: theta must be a non-empty set of finite angles (rad)")
    cx, cy = np.sin(th), np.cos(th)
    # Snap the rounding of sin(pi) / cos(pi/2) so that an axis the move does not use
    # is recognised as carrying no compensation.
    cx = np.where(np.abs(cx) < 1e-15, 0.0, cx)
    cy = np.where(np.abs(cy) < 1e-15, 0.0, cy)
    sx2, sy2 = float(np.max(cx * cx)), float(np.max(cy * cy))
    constant = bool(np.all(th == th[0]))
    cross = float(np.max(np.abs(cx * cy))) if constant else math.sqrt(sx2 * sy2)
    return sx2, sy2, cross, constant


@dataclass(frozen=True)
class Certificate:
    """Stability certificate of a population; every array field is ``(B,)``.

    Attributes
    ----------
    domain : ``"discrete"`` or ``"continuous"``
    nominal_stable_x, nominal_stable_y, nominal_stable : PID loops without compensator
    spectral_x, spectral_y : ``max |z|`` (discrete) or ``max Re s`` (rad/s, continuous)
    hinf_x, hinf_y : ``||H_x||_inf``, ``||H_y||_inf`` (m/V); inf when unstable
    peak_freq_x, peak_freq_y : frequency of those peaks, rad/s
    gamma_c : the compensator's static gain bound (``compensator.gain_bound``)
    gamma_eps : L2 gain bound of the operator ``eps -> d`` (V/m)
    g1, g2, g3 : the paper's Eqs. 15, 17, 19
    loop_gain : the direct small-gain loop gain (METHOD.md section 5)
    paper_certified : nominal and ``g1, g2, g3 < 1``
    loop_certified : nominal and ``loop_gain < 1``
    coupled_stable : stability of the coupled linear(ised) loop (see :func:`certify`)
    """

    domain: str
    nominal_stable_x: np.ndarray
    nominal_stable_y: np.ndarray
    nominal_stable: np.ndarray
    spectral_x: np.ndarray
    spectral_y: np.ndarray
    hinf_x: np.ndarray
    hinf_y: np.ndarray
    peak_freq_x: np.ndarray
    peak_freq_y: np.ndarray
    gamma_c: np.ndarray
    gamma_eps: np.ndarray
    g1: np.ndarray
    g2: np.ndarray
    g3: np.ndarray
    loop_gain: np.ndarray
    paper_certified: np.ndarray
    loop_certified: np.ndarray
    coupled_stable: np.ndarray

    @property
    def certified(self) -> np.ndarray:
        """``(B,)`` bool: either certificate holds."""
        return self.paper_certified | self.loop_certified

    def __len__(self) -> int:
        return int(self.nominal_stable.shape[0])

    def to_dict(self, i: int = 0) -> dict:
        """Candidate ``i`` as JSON-ready values (bools, floats; non-finite -> ``None``)."""
        out: dict = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, str):
                out[f.name] = v
                continue
            x = np.asarray(v)[i]
            if x.dtype == bool:
                out[f.name] = bool(x)
            else:
                out[f.name] = finite_or_none(x)
        return out


def _coupled_polynomials(lx: AxisLoop, ly: AxisLoop, ncc, dcc, sx2: float, sy2: float, domain):
    """``(num, den)`` of ``C_c M`` with ``M = sx2 H_x + sy2 H_y``, common factors at the origin
    cancelled; the coupled characteristic polynomial is ``num + den``."""
    mnum = _polyadd(sx2 * _polymul(lx.h_num, ly.char), sy2 * _polymul(ly.h_num, lx.char))
    num = _polymul(ncc, mnum)
    den = _polymul(dcc, _polymul(lx.char, ly.char))
    n = max(num.shape[1], den.shape[1])
    return _cancel_origin(_pad(num, n), _pad(den, n), domain)


def _frozen_angles(theta, sx2_max: float) -> np.ndarray:
    """Values of ``sin^2`` at which the coupled loop is checked for a varying angle."""
    th = np.atleast_1d(np.asarray(theta, dtype=float)).ravel()
    s2 = np.sin(th) ** 2
    s2 = np.where(s2 < 1e-30, 0.0, s2)
    uniq = np.unique(np.round(s2, 12))
    if uniq.size <= 17:
        return uniq
    return np.unique(np.r_[np.linspace(uniq[0], uniq[-1], 17), sx2_max])


def certify(
    system: DualAxisSystem,
    params: np.ndarray,
    theta,
    *,
    domain: str = "discrete",
    min_decay: float = MIN_DECAY,
    paper_only: bool = False,
) -> Certificate:
    """Small-gain stability certificate of each candidate (Section 3.1, METHOD.md section 5).

    Parameters
    ----------
    system
        Plants, sample time, PID structures and compensator structure.
    params
        ``(P,)`` or ``(B, P)`` parameter vectors.
    theta
        Contour angle in rad, or an array of angles (a trajectory's tangent angles).
    domain
        ``"discrete"`` (the sampled-data loop that is simulated) or ``"continuous"``
        (the paper's analysis).
    min_decay
        Stability margin (1/s) of the nominal roots.
    paper_only
        Compute only what the paper's conditions need (nominal stability, the H-infinity
        norms, ``gamma_c``, ``gamma_eps``, ``g1..g3``) — the tuner's fast screening path.
        ``loop_gain`` is then NaN (``loop_certified`` false) and ``coupled_stable`` is
        the nominal stability.

    Returns
    -------
    Certificate
        With ``C_x = sin theta``, ``C_y = cos theta``, ``gamma_eps`` the gain of
        ``eps -> d`` (``gamma_c sqrt(1 + max|D|^2)`` for ``neural``, ``||C_c||_inf`` for
        ``pid`` — infinite with integral action — and 0 for ``none``):

        * ``g1 = gamma_eps C_x^2 ||H_x||``, ``g2 = gamma_eps C_y^2 ||H_y||``,
          ``g3 = a2x a2y`` with ``a2x = gamma_eps |C_x C_y| ||H_x|| / (1 - g1)``,
          ``a2y = gamma_eps |C_x C_y| ||H_y|| / (1 - g2)`` (``inf`` if ``g1`` or ``g2 >= 1``);
        * ``loop_gain``: with ``M = C_x^2 H_x + C_y^2 H_y``, ``gamma_c ||[1; D] M||`` for
          ``neural``, ``||C_c M||`` for ``pid``, 0 for ``none``;
        * ``coupled_stable``: roots of ``Dcc Dx Dy + Ncc (C_x^2 Nx Dy + C_y^2 Ny Dx)``
          (``H_x = Nx/Dx``, ``C_c = Ncc/Dcc``). Exact for ``pid`` — except that the mode at
          ``z = 1`` (``s = 0``) where the compensator's integrator cancels against the zero
          of ``M`` (both axes integrating) is removed: it is a neutral mode of the integrator
          states, invisible from the references to the errors. For ``neural`` it is the loop
          linearised at the origin (:func:`neural_linearisation`), a local statement only;
          for ``none`` it equals ``nominal_stable``.

        For an *array* of angles the bounds are the sound ones for a time-varying angle:
        ``C_x^2 -> max sin^2``, ``C_y^2 -> max cos^2``, ``|C_x C_y| -> max|sin| max|cos|``, and
        ``loop_gain = gamma_eps (max sin^2 ||H_x|| + max cos^2 ||H_y||)`` (the operator
        ``d -> eps`` has gain at most that whatever the angle does). ``coupled_stable`` is
        then checked at frozen angles (up to 17 values of ``sin^2`` across the range), which
        is not a proof for a varying angle. An array of equal angles is treated as one angle.

        Nominally unstable candidates get infinite norms and fail both certificates.
        The certificate assumes no actuator saturation (``output_limit`` is ignored).
    """
    _check_domain(domain)
    p = system.check_params(params)
    nb = p.shape[0]
    comp = system.compensator
    h = system.sample_time
    sx2, sy2, cross, constant = _angle_weights(theta)
    lx, ly = axis_loops(system, p, domain)
    sumx, sumy = _loop_summary(lx, min_decay), _loop_summary(ly, min_decay)
    stx, sty = sumx[0].stable, sumy[0].stable
    nominal = stx & sty
    var = lx.variable

    pc = p[:, 6:]
    gamma_c = comp.gain_bound(pc) if comp.n_params else np.zeros(nb)
    ncc, dcc = _linear_compensator(system, pc, domain)
    if isinstance(comp, NeuralCompensator):
        gamma_eps = _neural_gamma_eps(comp, pc, _derivative_peak(comp.filter_time, domain, h))
    elif isinstance(comp, PIDCompensator):
        gamma_eps, _ = _hinf(ncc, dcc, var, h, min_decay)
    else:
        gamma_eps = np.zeros(nb)

    if paper_only and isinstance(comp, NeuralCompensator):
        # Screening: a coarse sweep gives lower bounds of the norms, hence of g1-g3 (each
        # increases with ||H_x||, ||H_y||); refine only the candidates they cannot reject.
        # A rejected candidate reports these lower bounds (all >= 1 where it matters).
        hx, fx = _hinf(
            lx.h_num, lx.char, var, h, min_decay, den_summary=sumx, n_grid=24, refine=False
        )
        hy, fy = _hinf(
            ly.h_num, ly.char, var, h, min_decay, den_summary=sumy, n_grid=24, refine=False
        )
        lb1, lb2, lb3 = _paper_conditions(gamma_eps, sx2, sy2, cross, hx, hy)
        live = nominal & (lb1 < 1) & (lb2 < 1) & (lb3 < 1)
        if np.any(live):
            hx[live], fx[live] = _hinf(lx.h_num[live], lx.char[live], var, h, min_decay)
            hy[live], fy[live] = _hinf(ly.h_num[live], ly.char[live], var, h, min_decay)
    else:
        hx, fx = _hinf(lx.h_num, lx.char, var, h, min_decay, den_summary=sumx)
        hy, fy = _hinf(ly.h_num, ly.char, var, h, min_decay, den_summary=sumy)

    g1, g2, g3 = _paper_conditions(gamma_eps, sx2, sy2, cross, hx, hy)

    if isinstance(comp, NoCompensator):
        loop_gain = np.zeros(nb)
    elif paper_only:
        loop_gain = np.full(nb, np.nan)
    elif not constant:
        loop_gain = _safe_mul(gamma_eps, sx2, hx) + _safe_mul(gamma_eps, sy2, hy)
    elif isinstance(comp, PIDCompensator):
        cnum, cden = _coupled_polynomials(lx, ly, ncc, dcc, sx2, sy2, domain)
        loop_gain, _ = _hinf(cnum, cden, var, h, min_decay)
    else:
        peak = _neural_loop_peak(lx, ly, nominal, sumx[1], sumy[1], comp, sx2, sy2, domain)
        # Two valid bounds; take the smaller: the frequency-wise one through [1; D] M at
        # the plain input scaling, and ||M|| <= sx2 ||H_x|| + sy2 ||H_y|| through the
        # scaling-optimised gamma_eps.
        loop_gain = np.minimum(
            _safe_mul(gamma_c, peak),
            _safe_mul(gamma_eps, sx2, hx) + _safe_mul(gamma_eps, sy2, hy),
        )

    coupled = nominal.copy()
    if not isinstance(comp, NoCompensator) and not paper_only:
        # The coupled loop can be stable even when an axis alone is not.
        coupled[:] = True
        angles = [sx2] if constant else _frozen_angles(theta, sx2)
        for s2 in angles:
            s2 = float(s2)
            c2 = sy2 if constant else 1.0 - s2
            cnum, cden = _coupled_polynomials(lx, ly, ncc, dcc, s2, c2, domain)
            char = _polyadd(cnum, cden)
            well = _degree(char) == _degree(cden)
            coupled &= _summarise(char, var, h, min_decay, well)[0].stable

    inf = np.inf
    bad = ~nominal
    hx = np.where(stx, hx, inf)
    hy = np.where(sty, hy, inf)
    g1, g2, g3 = (np.where(bad, inf, g) for g in (g1, g2, g3))
    loop_gain = np.where(bad, inf, loop_gain)
    return Certificate(
        domain=domain,
        nominal_stable_x=stx,
        nominal_stable_y=sty,
        nominal_stable=nominal,
        spectral_x=sumx[0].spectral,
        spectral_y=sumy[0].spectral,
        hinf_x=hx,
        hinf_y=hy,
        peak_freq_x=np.where(stx, fx, np.nan),
        peak_freq_y=np.where(sty, fy, np.nan),
        gamma_c=np.asarray(gamma_c, dtype=float),
        gamma_eps=np.asarray(gamma_eps, dtype=float),
        g1=g1,
        g2=g2,
        g3=g3,
        loop_gain=loop_gain,
        paper_certified=nominal & (g1 < 1) & (g2 < 1) & (g3 < 1),
        loop_certified=nominal & (loop_gain < 1),
        coupled_stable=coupled,
    )


def _paper_conditions(gamma_eps, sx2, sy2, cross, hx, hy):
    """Eqs. 15, 17, 19: ``g1, g2, g3`` from the gain bound and the two norms."""
    g1 = _safe_mul(gamma_eps, sx2, hx)
    g2 = _safe_mul(gamma_eps, sy2, hy)
    with np.errstate(divide="ignore", invalid="ignore"):
        a2x = _safe_mul(gamma_eps, cross, hx) / (1.0 - g1)
        a2y = _safe_mul(gamma_eps, cross, hy) / (1.0 - g2)
    g3 = np.where((g1 < 1) & (g2 < 1), _safe_mul(a2x, a2y), np.inf)
    return g1, g2, g3


def _neural_gamma_eps(comp: NeuralCompensator, pc: np.ndarray, d_peak: float) -> np.ndarray:
    """Gain bound of ``eps -> d`` through the input ``(eps, D eps)``, minimised over an
    input scaling: for every ``alpha > 0``, ``|d| <= gamma_c(alpha) ||(eps, alpha D eps)||``
    with ``gamma_c(alpha) = slope ||W2|| ||W1 diag(1, 1/alpha)||`` and
    ``||[1; alpha D]||_inf = sqrt(1 + alpha^2 max|D|^2)``, so the smallest product over
    ``alpha`` is a valid bound. ``alpha = 1`` is the plain ``gamma_c sqrt(1 + max|D|^2)``;
    scaling the rate input by about ``1/max|D|`` (both inputs then in metres) is typically
    tens of times less conservative for a derivative filter of 100 rad/s."""
    if not math.isfinite(d_peak) or d_peak <= 0:
        alphas = np.array([1.0])
    else:
        alphas = np.unique(np.r_[1.0, np.logspace(-3, 3, 61) / d_peak])
    gam = comp.gain_bound(pc, alphas)  # (B, A)
    prod = gam * np.sqrt(1.0 + (alphas * d_peak) ** 2)[None, :]
    return prod.min(axis=1)


def _neural_loop_peak(lx, ly, ok, poles_x, poles_y, comp, sx2, sy2, domain) -> np.ndarray:
    """``sup_w |M| sqrt(1 + |D|^2)`` with ``M = sx2 H_x + sy2 H_y`` (inf if a loop is unstable)."""
    h, var = lx.sample_time, lx.variable
    dn, dd = _derivative(comp.filter_time, domain, h)
    nb = lx.batch_size
    out = np.full(nb, np.inf)
    if not np.any(ok):
        return out
    hxn, hxd, hyn, hyd = (a[ok] for a in (lx.h_num, lx.char, ly.h_num, ly.char))

    def mag(omega):
        x = _frequency_variable(omega, var, h)
        with np.errstate(divide="ignore", invalid="ignore"):
            m = sx2 * _polyval(hxn, x) / _polyval(hxd, x) + sy2 * _polyval(hyn, x) / _polyval(
                hyd, x
            )
            d = _polyval(np.broadcast_to(dn, (x.shape[0], 2)), x) / _polyval(
                np.broadcast_to(dd, (x.shape[0], 2)), x
            )
        return np.abs(m) * np.sqrt(1.0 + np.abs(d) ** 2)

    zx, _ = polynomial_roots(hxn)
    zy, _ = polynomial_roots(hyn)
    dpole = _to_s(polynomial_roots(dd)[0], var, h)
    feats = np.concatenate(
        [
            poles_x[ok],
            poles_y[ok],
            _to_s(zx, var, h),
            _to_s(zy, var, h),
            np.broadcast_to(dpole, (hxn.shape[0], dpole.shape[1])),
        ],
        axis=1,
    )
    v, _ = _sup(mag, feats, domain, h)
    out[ok] = v
    return out
