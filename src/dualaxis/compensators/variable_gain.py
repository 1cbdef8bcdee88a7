"""Koren & Lo's variable-gain cross-coupling controller (CIRP Annals 40(1), 1991).

Koren's fixed-gain CCC (:mod:`.pid`) estimates the contour error by the distance from the
line through the reference point, ``eps = sin(theta) e_x - cos(theta) e_y`` (Eq. 1), and
corrects along that line's normal. On a curve the reference point lags the actual one by
the tracking error ``e = P_d - P_a``, and the line estimate is off by about
``kappa e_t^2 / 2`` (``e_t`` the tangential error): on the realistic table's R = 50 mm
circle at 2 m/min, ~0.5 mm of lag makes that ~2.5 um. Koren & Lo's gains follow the
path's curvature ``kappa`` (1/m, signed, positive turning left):

    C_x = sin(theta) - kappa e_x / 2,    C_y = cos(theta) + kappa e_y / 2,
    eps_hat = C_x e_x - C_y e_y,

(their ``C_x = sin theta - E_x/(2R)``, ``C_y = cos theta + E_y/(2R)``, in this package's
sign convention of Eq. 1: ``e`` is reference minus actual, ``eps`` positive left of the
direction of travel). A PID (PD by default) on ``eps_hat`` gives ``d``, distributed as
``+C_x d`` to X and ``-C_y d`` to Y (Eq. 3 with the variable gains).

On a circle traversed to the left (``kappa = 1/R``) the estimate is exact but for one
term: with ``eps`` the signed distance from the circle,
``(R - eps)^2 = |P_a - c|^2 = R^2 - 2 R eps_line + |e|^2`` holds exactly, so

    eps_hat = eps - eps^2 / (2 R)

-- the residual is second order in the *contour* error alone (Koren & Lo drop the
``eps^2`` term), whatever the tracking lag; the line estimate's residual is
``~ e_t^2 / (2R)``. On a line (``kappa = 0``) the gains are ``sin(theta)``, ``cos(theta)``
and the compensator is the fixed-gain one, bit for bit. On a free-form path ``kappa`` is
the path's local curvature at the reference point
(:meth:`dualaxis.references.scenarios.Reference.curvature`).

The estimate assumes ``|e| << R``. Where the path turns on a radius comparable to the
error (a corner's blend arc of a few um), it measures the distance to that small circle,
not to the path, and the gains would swing far from unit length; so ``kappa`` is scaled
down where ``|kappa| |e|`` exceeds ``max_correction`` (default 0.1): the gains then stay
within ``max_correction / 2`` of the fixed ones. ``max_correction = 0`` is the fixed-gain
compensator, ``inf`` Koren & Lo's law unguarded.

What the certificate sees (:attr:`VariableGainCompensator.certificate_scope`): the
compensator's linear part. The curvature terms are second order in the errors
(``kappa |e|^2 / 2`` in the estimate, ``kappa e d / 2`` in the distribution), so the
linearisation at zero error is Koren's fixed-gain CCC with the same PID, and every
certificate of this kind is that of the fixed-gain CCC; it leaves the curvature terms
out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from dualaxis.compensators.base import CCode, Compensator, CompiledStage, c_double
from dualaxis.compensators.pid import PIDCompensator
from dualaxis.compensators.registry import register
from dualaxis.core.errors import DesignError
from dualaxis.elements.controllers import filtered_derivative

__all__ = ["VariableGainCompensator", "contour_estimate", "variable_gains"]

#: What the certificate of this kind leaves out (``Certificate.scope``).
SCOPE = (
    "variable-gain CCC: the certificate is that of its linear part, Koren's fixed-gain CCC "
    "with the same PID; left out are the curvature terms, second order in the errors "
    "(kappa |e|^2 / 2 in the estimate, kappa e d / 2 in the gains; with |kappa e| <= "
    "max_correction the gains stay within max_correction / 2 of the fixed ones), so the "
    "proof holds for the loop only where kappa |e| is negligible"
)


def variable_gains(e_x, e_y, sin_theta, cos_theta, kappa, max_correction):
    """Koren & Lo's gains ``(C_x, C_y)`` (numpy, elementwise).

    ``e_x, e_y`` tracking errors (m), ``kappa`` the path curvature (1/m), scaled down to
    ``|kappa| |e| <= max_correction`` (dimensionless). The kernel's and the C's copies
    are the same floating-point expressions."""
    e_x, e_y = np.asarray(e_x, float), np.asarray(e_y, float)
    a = np.abs(kappa) * np.sqrt(e_x * e_x + e_y * e_y)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(a <= max_correction, 1.0, max_correction / a)
    half = 0.5 * (kappa * scale)
    return sin_theta - half * e_x, cos_theta + half * e_y


def contour_estimate(e_x, e_y, theta, kappa, max_correction: float = math.inf):
    """``eps_hat = C_x e_x - C_y e_y`` (m): the variable-gain estimate of the contour
    error from the tracking errors (m), the tangent angle (rad) and the curvature (1/m)."""
    gx, gy = variable_gains(e_x, e_y, np.sin(theta), np.cos(theta), kappa, max_correction)
    return gx * np.asarray(e_x, float) - gy * np.asarray(e_y, float)


@njit(cache=True, inline="always")
def _gains(e_x, e_y, sn, cs, kappa, rho):
    a = abs(kappa) * math.sqrt(e_x * e_x + e_y * e_y)
    scale = 1.0 if a <= rho else rho / a
    half = 0.5 * (kappa * scale)
    return sn - half * e_x, cs + half * e_y


@njit(cache=True, inline="always")
def _init_pd(cp, cs, n):
    # Rows: filtered derivative of eps_hat (m/s), previous eps_hat (m).
    return np.zeros((2, n))


@njit(cache=True, inline="always")
def _init_pid(cp, cs, n):
    # Rows: integral (m s), filtered derivative (m/s), previous eps_hat (m).
    return np.zeros((3, n))


@njit(cache=True, inline="always")
def _update_unused(ws, cp, cs, eps, d, n, h):
    # The loop calls couple (below); an update on eps alone has no meaning here.
    for j in range(n):
        d[j] = 0.0


@njit(cache=True, inline="always")
def _couple_pd(ws, cp, cs, ex, ey, eps, sn, csk, kappa, d, dx, dy, n, h):
    tf, rho = cs[0], cs[1]
    for j in range(n):
        gx, gy = _gains(ex[j], ey[j], sn, csk, kappa, rho)
        e = gx * ex[j] - gy * ey[j]
        dc = filtered_derivative(ws[0, j], e, ws[1, j], tf, h)
        ws[0, j] = dc
        ws[1, j] = e
        dj = cp[0, j] * e + cp[1, j] * dc
        d[j] = dj
        dx[j] = gx * dj
        dy[j] = -gy * dj


@njit(cache=True, inline="always")
def _couple_pid(ws, cp, cs, ex, ey, eps, sn, csk, kappa, d, dx, dy, n, h):
    tf, rho = cs[0], cs[1]
    for j in range(n):
        gx, gy = _gains(ex[j], ey[j], sn, csk, kappa, rho)
        e = gx * ex[j] - gy * ey[j]
        ic = ws[0, j] + h * e
        dc = filtered_derivative(ws[1, j], e, ws[2, j], tf, h)
        ws[0, j] = ic
        ws[1, j] = dc
        ws[2, j] = e
        dj = cp[0, j] * e + cp[1, j] * ic + cp[2, j] * dc
        d[j] = dj
        dx[j] = gx * dj
        dy[j] = -gy * dj


def _check_correction(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v) or v < 0:
        raise DesignError(
            f"variable-gain max_correction must be a non-negative number or inf, got {v!r}"
        )
    return float(v)


@register
@dataclass(frozen=True)
class VariableGainCompensator(PIDCompensator):
    """Koren & Lo's variable-gain CCC: the PID (PD by default) of :class:`PIDCompensator`
    on the curvature-corrected estimate, distributed by the variable gains.

    Parameters
    ----------
    derivative_filter, integral
        As :class:`PIDCompensator` (parameters ``kp, kd`` or ``kp, ki, kd``).
    max_correction
        Largest ``|kappa| |e|`` (dimensionless) the gains follow; beyond it ``kappa`` is
        scaled down (see the module docstring). 0: the fixed-gain CCC; ``inf``: unguarded.
    """

    max_correction: float = 0.1
    kind = "variable-gain"
    certificate_scope: ClassVar[str] = SCOPE

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_correction(self.max_correction)

    @classmethod
    def from_table(cls, table: Any) -> tuple[Compensator, list[float]]:
        """``kp``, ``kd``, optional non-zero ``ki``, ``N`` and ``max_correction``."""
        kp = table.number("kp")
        ki = table.number("ki", 0.0)
        kd = table.number("kd")
        n = table.quantity("N", "frequency", math.inf, positive=True, allow_inf=True)
        rho = table.number("max_correction", 0.1, nonneg=True, allow_inf=True)
        table.finish()
        if ki != 0.0:
            return cls(derivative_filter=n, integral=True, max_correction=rho), [kp, ki, kd]
        return cls(derivative_filter=n, max_correction=rho), [kp, kd]

    def as_dict(self, params: np.ndarray | None = None) -> dict:
        out = super().as_dict(params)
        out["max_correction"] = self.max_correction
        return out

    # ------------------------------------------------------------------ simulation
    def reference_couple(
        self,
        state: Any,
        params: np.ndarray,
        eps: np.ndarray,
        e_x: np.ndarray,
        e_y: np.ndarray,
        sin_t: float,
        cos_t: float,
        kappa: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The PID on ``eps_hat`` (not on Eq. 1's ``eps``), distributed by ``C_x, C_y``."""
        gx, gy = variable_gains(e_x, e_y, sin_t, cos_t, kappa, self.max_correction)
        d = self.reference_step(state, params, gx * e_x - gy * e_y)
        return d, gx * d, -gy * d

    def compiled(self) -> CompiledStage:
        settings = np.array([self.filter_time, self.max_correction])
        if not self.integral:
            return CompiledStage(_init_pd, _update_unused, settings, _couple_pd)
        return CompiledStage(_init_pid, _update_unused, settings, _couple_pid)

    def c_code(self, params: np.ndarray) -> CCode:
        base = super().c_code(params)
        rho = c_double(self.max_correction)
        coupling = (
            "{\n"
            "    const dax_real ex = in->ref_x - in->pos_x;\n"
            "    const dax_real ey = in->ref_y - in->pos_y;\n"
            "    const dax_real a = fabs(in->curvature) * sqrt(ex * ex + ey * ey);\n"
            f"    const dax_real scale = a <= {rho} ? 1.0 : {rho} / a;\n"
            "    const dax_real half = 0.5 * (in->curvature * scale);\n"
            "    gain_x = in->sin_theta - half * ex;\n"
            "    gain_y = in->cos_theta + half * ey;\n"
            "    eps_c = gain_x * ex - gain_y * ey;\n"
            "}\n"
        )
        inputs = ("dax_real curvature; /* path curvature at the reference, 1/m, + turning left */",)
        return CCode(base.state, base.step, base.constants, coupling, inputs)
