"""Koren's cross-coupling controller: a PID on the contour error.

``d = kp eps + ki I(eps) + kd D(eps)`` with the backward-Euler integral ``I`` and the
filtered derivative ``D`` of :mod:`dualaxis.controllers` (its own ``N``). Parameters
``(kp, ki, kd)`` in V/m, V/(m s), V s/m. Linear, so the certificate uses the exact
H-infinity norm of the coupled loop (infinite with integral action: ``ki > 0`` never
passes the small-gain test — see ``docs/stability.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from ..controllers import filtered_derivative
from .base import Compensator, CompiledStage, DerivativeState, check_filter
from .registry import register

__all__ = ["PIDCompensator"]

#: Default tuning box (log scale), containing the paper's Case 4 values.
BOUNDS = {"kp": (1e-6, 1e2), "ki": (1e-7, 1e2), "kd": (1e-7, 1e1)}


@njit(cache=True, inline="always")
def _init(cp, cs, n):
    # Rows: integral of eps (m s), filtered derivative (m/s), previous eps (m).
    return np.zeros((3, n))


@njit(cache=True, inline="always")
def _update(ws, cp, cs, eps, d, n, h):
    tf = cs[0]
    for j in range(n):
        e = eps[j]
        ic = ws[0, j] + h * e
        dc = filtered_derivative(ws[1, j], e, ws[2, j], tf, h)
        ws[0, j] = ic
        ws[1, j] = dc
        ws[2, j] = e
        d[j] = cp[0, j] * e + cp[1, j] * ic + cp[2, j] * dc


class _State(DerivativeState):
    def __init__(self, nb: int, filter_time: float, h: float):
        super().__init__(nb, filter_time, h)
        self.integral = np.zeros(nb)


@register
@dataclass(frozen=True)
class PIDCompensator(Compensator):
    """Koren's cross-coupling PID on the contour error.

    Parameters
    ----------
    derivative_filter
        ``N`` (rad/s) of its derivative term; ``inf`` (default) is the ideal derivative
        as in the paper's Case 4, realised as a backward difference.
    """

    derivative_filter: float = math.inf
    kind = "pid"

    def __post_init__(self) -> None:
        check_filter(self.derivative_filter)

    @property
    def param_names(self) -> tuple[str, ...]:
        return ("kp", "ki", "kd")

    def parameter_bounds(self) -> list[tuple[float, float, str]]:
        return [(*BOUNDS[g], "log") for g in self.param_names]

    @classmethod
    def from_table(cls, table: Any) -> tuple[Compensator, list[float]]:
        gains = [table.number(k) for k in ("kp", "ki", "kd")]
        n = table.number("N", math.inf, positive=True, allow_inf=True)
        table.finish()
        return cls(derivative_filter=n), gains

    def as_dict(self, params: np.ndarray | None = None) -> dict:
        out: dict = {"kind": self.kind}
        if not math.isinf(self.derivative_filter):
            out["N"] = self.derivative_filter
        if params is not None:
            out.update(dict(zip(self.param_names, map(float, np.ravel(params)), strict=True)))
        return out

    # ------------------------------------------------------------------ simulation
    def reference_init(self, params: np.ndarray, sample_time: float) -> _State:
        return _State(params.shape[0], self.filter_time, sample_time)

    def reference_step(self, state: Any, params: np.ndarray, eps: np.ndarray) -> np.ndarray:
        state.integral = state.integral + state.h * eps
        deriv = state.derivative(eps)
        return params[:, 0] * eps + params[:, 1] * state.integral + params[:, 2] * deriv

    def compiled(self) -> CompiledStage:
        return CompiledStage(_init, _update, np.array([self.filter_time]))

    # ------------------------------------------------------------------ certificate
    def gain_bound(self, params: np.ndarray) -> np.ndarray:
        """Static bound from ``v = (eps, I eps, D eps)``: ``|d| <= ||(kp, ki, kd)||_2 ||v||``.

        The compensator is linear, so the certificate also uses its exact H-infinity norm
        from ``eps`` (:meth:`eps_gain`; infinite with integral action)."""
        return np.linalg.norm(self.check_params(params), axis=1)

    def linear_map(
        self, params: np.ndarray, domain: str, sample_time: float
    ) -> tuple[np.ndarray, np.ndarray]:
        from ..stability.loops import controller_polynomials

        return controller_polynomials(
            self.check_params(params), self.derivative_filter, domain, sample_time
        )

    def eps_gain(
        self,
        params: np.ndarray,
        linear_map: tuple[np.ndarray, np.ndarray],
        domain: str,
        sample_time: float,
        min_decay: float,
    ) -> np.ndarray:
        """``||C_c||_inf`` of ``eps -> d`` (V/m): infinite with integral action."""
        from ..stability.hinf import hinf_in_variable

        num, den = linear_map
        variable = "w" if domain == "discrete" else "s"
        return hinf_in_variable(num, den, variable, sample_time, min_decay)[0]
