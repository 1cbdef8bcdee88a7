"""Compensator-specific terms of the certificate: the only place that asks which kind
of compensator it is dealing with.

:func:`dualaxis.stability.certify` is written against the functions below; each one
switches on the compensator class (``none``, ``pid``, ``neural``) and is meant to become
a method of the compensator classes of :mod:`dualaxis.compensators`:

* :func:`static_gain_bound` -- ``gamma_c``, the static bound ``|d| <= gamma_c ||v||``;
* :func:`linear_compensator` -- ``(Ncc, Dcc)`` of ``eps -> d`` as (or linearised to) an
  LTI map in the working variable (``w`` or ``s``);
* :func:`error_gain_bound` -- ``gamma_eps``, the L2 gain bound of ``eps -> d`` (V/m);
* :func:`screens_with_lower_bounds` -- whether the ``paper_only`` screening may use
  coarse lower bounds of the axis norms;
* :func:`is_uncoupled` -- ``d = 0``: no loop gain, coupled stability = nominal stability;
* :func:`constant_angle_loop_gain` -- the direct small-gain loop gain at a fixed angle.
"""

from __future__ import annotations

import math

import numpy as np

from ..compensators import Compensator, NeuralCompensator, NoCompensator, PIDCompensator
from ..system import DualAxisSystem
from .hinf import hinf_in_variable
from .loops import AxisLoop, controller_polynomials, coupled_polynomials
from .polynomials import polyadd, polynomial_roots, polyval, roots_to_s
from .small_gain import safe_mul
from .sweep import frequency_variable, sup_over_frequency

__all__ = [
    "constant_angle_loop_gain",
    "error_gain_bound",
    "is_uncoupled",
    "linear_compensator",
    "neural_linearisation",
    "screens_with_lower_bounds",
    "static_gain_bound",
]


# --------------------------------------------------------------------------------------
# The switches used by certify
# --------------------------------------------------------------------------------------


def static_gain_bound(comp: Compensator, pc: np.ndarray) -> np.ndarray:
    """``gamma_c (B,)`` of the compensator parameters ``pc (B, P_c)``; 0 without parameters."""
    return comp.gain_bound(pc) if comp.n_params else np.zeros(pc.shape[0])


def linear_compensator(system: DualAxisSystem, pc: np.ndarray, domain: str):
    """``(Ncc, Dcc)`` of the compensator as (or linearised to) an LTI map ``eps -> d``."""
    comp, h = system.compensator, system.sample_time
    nb = pc.shape[0]
    if isinstance(comp, PIDCompensator):
        return controller_polynomials(pc, comp.derivative_filter, domain, h)
    if isinstance(comp, NeuralCompensator):
        k = neural_linearisation(comp, pc)
        dn, dd = _derivative(comp.filter_time, domain, h)
        num = polyadd(k[:, 0:1] * dd, k[:, 1:2] * dn)
        return num, np.broadcast_to(dd, (nb, dd.shape[1])).copy()
    return np.zeros((nb, 1)), np.ones((nb, 1))


def error_gain_bound(
    comp: Compensator,
    pc: np.ndarray,
    ncc: np.ndarray,
    dcc: np.ndarray,
    variable: str,
    domain: str,
    h: float,
    min_decay: float,
) -> np.ndarray:
    """``gamma_eps (B,)``: L2 gain bound of ``eps -> d`` (V/m).

    ``neural``: ``gamma_c`` through the input ``(eps, D eps)``, minimised over an input
    scaling (:func:`_neural_gamma_eps`); ``pid``: ``||C_c||_inf = ||Ncc/Dcc||_inf``
    (infinite with integral action); ``none``: 0."""
    if isinstance(comp, NeuralCompensator):
        return _neural_gamma_eps(comp, pc, _derivative_peak(comp.filter_time, domain, h))
    if isinstance(comp, PIDCompensator):
        return hinf_in_variable(ncc, dcc, variable, h, min_decay)[0]
    return np.zeros(pc.shape[0])


def screens_with_lower_bounds(comp: Compensator) -> bool:
    """Whether ``certify(..., paper_only=True)`` screens with coarse lower bounds of the
    axis norms and refines only the candidates they cannot reject (``neural`` only)."""
    return isinstance(comp, NeuralCompensator)


def is_uncoupled(comp: Compensator) -> bool:
    """``d = 0`` (``none``): the loop gain is 0 and the coupled loop is the nominal one."""
    return isinstance(comp, NoCompensator)


def constant_angle_loop_gain(
    comp: Compensator,
    lx: AxisLoop,
    ly: AxisLoop,
    nominal: np.ndarray,
    poles_x: np.ndarray,
    poles_y: np.ndarray,
    ncc: np.ndarray,
    dcc: np.ndarray,
    gamma_c: np.ndarray,
    gamma_eps: np.ndarray,
    hx: np.ndarray,
    hy: np.ndarray,
    sx2: float,
    sy2: float,
    domain: str,
    min_decay: float,
) -> np.ndarray:
    """The direct small-gain loop gain ``(B,)`` at one contour angle, for a compensator
    that is not ``none``; ``M = sx2 H_x + sy2 H_y``.

    ``pid``: ``||C_c M||_inf`` (exact, the compensator is linear); otherwise (``neural``)
    the smaller of ``gamma_c sup_w |M| sqrt(1 + |D|^2)`` and
    ``gamma_eps (sx2 ||H_x|| + sy2 ||H_y||)``.
    ``poles_x``, ``poles_y`` are the s-equivalent closed-loop roots of the axis loops."""
    if isinstance(comp, PIDCompensator):
        cnum, cden = coupled_polynomials(lx, ly, ncc, dcc, sx2, sy2, domain)
        loop_gain, _ = hinf_in_variable(cnum, cden, lx.variable, lx.sample_time, min_decay)
        return loop_gain
    # Every kind other than pid (certify never calls this for none) gets the neural bounds.
    peak = _neural_loop_peak(lx, ly, nominal, poles_x, poles_y, comp, sx2, sy2, domain)
    # Two valid bounds; take the smaller: the frequency-wise one through [1; D] M at
    # the plain input scaling, and ||M|| <= sx2 ||H_x|| + sy2 ||H_y|| through the
    # scaling-optimised gamma_eps.
    return np.minimum(
        safe_mul(gamma_c, peak),
        safe_mul(gamma_eps, sx2, hx) + safe_mul(gamma_eps, sy2, hy),
    )


# --------------------------------------------------------------------------------------
# Their building blocks
# --------------------------------------------------------------------------------------


def neural_linearisation(comp: NeuralCompensator, params: np.ndarray) -> np.ndarray:
    """``(B, 2)`` slopes ``(k1, k2)`` of the network at the origin: ``d ~ k1 eps + k2 D eps``.

    ``(k1, k2) = W2 diag(psi'(b)) W1`` with ``psi'(b) = (lam beta/2)(1 - tanh^2(beta b/2))``."""
    w1, w2, b = comp.unpack(params)
    slope = comp.slope * (1.0 - np.tanh(0.5 * comp.beta * b) ** 2)
    return np.einsum("bh,bhi->bi", w2 * slope[:, None], w1)


def _derivative(filter_time: float, domain: str, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The filtered derivative ``D`` of the compensator input: ``w/(a1 w + h)`` (discrete)
    or ``s/(Tf s + 1)`` (continuous), as ``(num, den)`` of shape ``(1, 2)``."""
    if domain == "discrete":
        return np.array([[1.0, 0.0]]), np.array([[filter_time + h, h]])
    return np.array([[1.0, 0.0]]), np.array([[filter_time, 1.0]])


def _derivative_peak(filter_time: float, domain: str, h: float) -> float:
    """``sup_w |D|``: ``2/(2 Tf + h)`` at Nyquist (discrete), ``N = 1/Tf`` (continuous)."""
    if domain == "discrete":
        return 2.0 / (2.0 * filter_time + h)
    return math.inf if filter_time == 0 else 1.0 / filter_time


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
        x = frequency_variable(omega, var, h)
        with np.errstate(divide="ignore", invalid="ignore"):
            m = sx2 * polyval(hxn, x) / polyval(hxd, x) + sy2 * polyval(hyn, x) / polyval(hyd, x)
            d = polyval(np.broadcast_to(dn, (x.shape[0], 2)), x) / polyval(
                np.broadcast_to(dd, (x.shape[0], 2)), x
            )
        return np.abs(m) * np.sqrt(1.0 + np.abs(d) ** 2)

    zx, _ = polynomial_roots(hxn)
    zy, _ = polynomial_roots(hyn)
    dpole = roots_to_s(polynomial_roots(dd)[0], var, h)
    feats = np.concatenate(
        [
            poles_x[ok],
            poles_y[ok],
            roots_to_s(zx, var, h),
            roots_to_s(zy, var, h),
            np.broadcast_to(dpole, (hxn.shape[0], dpole.shape[1])),
        ],
        axis=1,
    )
    v, _ = sup_over_frequency(mag, feats, domain, h)
    out[ok] = v
    return out
