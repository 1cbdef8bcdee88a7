"""The network's loop as a Lur'e system: the linear loop and its tanh units apart.

With the references at rest, one sample of the loop as simulated with the neural
compensator (:mod:`dualaxis.compensators.neural`) is

    x[k+1] = A(theta) x[k] + B(theta) w[k],   z[k] = C(theta) x[k],   w_j = phi_j(z_j),

where ``x`` are the states of :class:`~dualaxis.lti.closed_loop.LoopModel` with the
network's filtered derivative ``D`` as the compensator's states, ``z = W1 (eps, D eps)``
the hidden units' inputs, ``phi_j(z) = psi(z + b) - psi(b)`` their outputs
(``psi = lam tanh(beta t / 2)``) and ``d = W2 w`` the network's output, entering the X
drive as ``sin d`` and the Y drive as ``-cos d``. Every ``phi_j`` has ``phi_j(0) = 0`` and
slope in ``[0, L]`` with ``L = lam beta / 2``: it lies in the sector ``[0, L]`` and is
slope-restricted, whatever the bias. There is no direct feedthrough from ``w`` to ``z``
(``eps[k]`` is read from the plant's state before ``d[k]`` acts).

``A`` is affine in ``(1, sin, cos, cos 2theta, sin 2theta)``, ``B`` and ``C`` in
``(1, sin, cos)``: stored as five terms each, like :class:`LoopModel`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dualaxis.lti.axis_loop import controller_polynomials
from dualaxis.lti.closed_loop import loop_model
from dualaxis.lti.coupling import derivative_polynomials
from dualaxis.machine.system import DualAxisSystem
from dualaxis.stability.frozen import element_loop_parts

__all__ = ["LureModel", "lure_model"]


@dataclass(frozen=True)
class LureModel:
    """The Lur'e form of ``B`` network loops (see the module docstring).

    Attributes
    ----------
    a_terms : ``(5, B, n, n)`` ``A`` in ``(1, sin, cos, cos2, sin2)``
    b_terms : ``(5, B, n, H)`` ``B``, same basis
    c_terms : ``(5, B, H, n)`` ``C``, same basis
    slope : ``L``, the units' largest slope
    bias_slopes : ``(B, H)`` each unit's slope at the origin, ``psi'(b)``
    compensator_order : the derivative filter's states, the last ones
    sample_time : h, s
    feedback_rows : ``(B, 2, n)`` each PID's feedback command over the state
    output_rows : ``(B, 2, n)`` the positions ``y_x``, ``y_y`` over the state
    w2 : ``(B, H)`` the output weights, ``d = W2 w`` (V)
    input_columns : ``(B, n, 2)`` where the X and Y drive commands enter the state

    The commands before the drive limit are ``u_x = u_fb,x + sin d``,
    ``u_y = u_fb,y - cos d`` (:func:`~dualaxis.stability.saturation.network_saturation_region`).
    """

    a_terms: np.ndarray
    b_terms: np.ndarray
    c_terms: np.ndarray
    slope: float
    bias_slopes: np.ndarray
    compensator_order: int
    sample_time: float
    feedback_rows: np.ndarray | None = None
    output_rows: np.ndarray | None = None
    w2: np.ndarray | None = None
    input_columns: np.ndarray | None = None

    @property
    def batch_size(self) -> int:
        return int(self.a_terms.shape[1])

    def closed(self, theta, gains: np.ndarray) -> np.ndarray:
        """``A + B diag(gains) C`` at ``theta`` (rad, shape ``(...)``), ``gains (B, H)`` the
        units' linear slopes: ``(..., B, n, n)``."""
        th = np.asarray(theta, dtype=float)
        w = np.stack([np.ones_like(th), np.sin(th), np.cos(th), np.cos(2 * th), np.sin(2 * th)])
        a = np.einsum("i...,ibjk->...bjk", w, self.a_terms)
        b = np.einsum("i...,ibjk->...bjk", w, self.b_terms)
        c = np.einsum("i...,ibjk->...bjk", w, self.c_terms)
        return a + np.einsum("...bjh,bh,...bhk->...bjk", b, np.asarray(gains, float), c)

    def spectral_radius(self, theta, gains: np.ndarray) -> np.ndarray:
        """``max |eig|`` of :meth:`closed`, ``(..., B)`` (inf where not finite)."""
        m = self.closed(theta, gains)
        with np.errstate(all="ignore"):
            bad = ~np.all(np.isfinite(m), axis=(-2, -1))
            m = np.where(bad[..., None, None], 0.0, m)
            rho = np.abs(np.linalg.eigvals(m)).max(axis=-1)
        return np.where(bad, np.inf, rho)


def lure_model(system: DualAxisSystem, params: np.ndarray) -> LureModel:
    """:class:`LureModel` of a population of neural designs ``params (B, P)``."""
    comp = system.compensator
    if comp.kind != "neural":
        raise ValueError("lure_model: the compensator is not the network")
    p = system.check_params(params)
    gx, gy, pc = system.split(p)
    nb = p.shape[0]
    h = system.sample_time
    pid = (
        controller_polynomials(gx, system.controller_x.derivative_filter, "discrete", h),
        controller_polynomials(gy, system.controller_y.derivative_filter, "discrete", h),
    )
    dn, dd = derivative_polynomials(comp.filter_time, "discrete", h)  # type: ignore[attr-defined]
    probe = (np.repeat(dn, nb, axis=0), np.repeat(dd, nb, axis=0))
    delays = (int(system.drive_x.delay), int(system.drive_y.delay))
    parts = element_loop_parts(system, p)
    m = loop_model((system.discrete_x, system.discrete_y), pid, probe, delays, h, parts)
    assert m.input_columns is not None and m.output_rows is not None
    assert m.compensator_rows is not None and m.compensator_feedthrough is not None
    a_terms = m.terms - m.gain_terms  # the filter still reads eps; d is the input now
    w1, w2, bias = comp.unpack(pc)  # type: ignore[attr-defined]
    n = m.order
    hdim = w2.shape[1]
    ex, ey = m.input_columns[..., 0], m.input_columns[..., 1]
    yx, yy = m.output_rows[:, 0], m.output_rows[:, 1]
    ck, dk = m.compensator_rows, m.compensator_feedthrough
    b_terms = np.zeros((5, nb, n, hdim))
    b_terms[1] = ex[:, :, None] * w2[:, None, :]  # sin: d to the X drive
    b_terms[2] = -ey[:, :, None] * w2[:, None, :]  # cos: -d to the Y drive
    # z = w1_e eps + w1_d D eps, eps = -sin y_x + cos y_y, D eps = Ck xk + Dk eps.
    c_terms = np.zeros((5, nb, hdim, n))
    ge = w1[:, :, 0] + dk[:, None] * w1[:, :, 1]  # (B, H) weight on eps
    c_terms[0] = w1[:, :, 1][:, :, None] * ck[:, None, :]
    c_terms[1] = -ge[:, :, None] * yx[:, None, :]
    c_terms[2] = ge[:, :, None] * yy[:, None, :]
    slope = float(comp.slope)  # type: ignore[attr-defined]
    tb = np.tanh(0.5 * comp.beta * bias)  # type: ignore[attr-defined]
    bias_slopes = np.repeat((slope * (1.0 - tb**2))[:, None], hdim, axis=1)
    return LureModel(
        a_terms, b_terms, c_terms, slope, bias_slopes, m.compensator_order, h,
        m.feedback_rows, m.output_rows, np.asarray(w2, dtype=float), m.input_columns,
    )  # fmt: skip
