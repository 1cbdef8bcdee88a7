"""Batched sampled-data simulation of the dual-axis loop (the numpy reference path).

One call simulates ``B`` candidates (rows of a parameter population) on the same
plants and scenario. At each sample ``k``: measure ``y[k] = C x[k]``, form the tracking
errors and the contour error (Eq. 1 with ``theta[k]``), run the compensator and the two
2-DOF PIDs, add ``+C_x d`` / ``-C_y d`` (Eq. 3), saturate, and hold ``u[k]`` over
``[t_k, t_{k+1})`` through the exact ZOH plant. There is no computation delay.

:func:`simulate` is written for clarity and is the reference that the compiled kernel
(:mod:`dualaxis.kernel`) is tested against; both follow exactly this update order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .compensators import NeuralCompensator, NoCompensator, PIDCompensator
from .controllers import PIDStructure
from .errors import DesignError
from .scenarios import Reference
from .system import DualAxisSystem

__all__ = ["SimulationResult", "simulate"]


@dataclass(frozen=True)
class SimulationResult:
    """Time series of a batched run; arrays are ``(B, K+1)`` unless noted.

    Attributes
    ----------
    t : (K+1,) sample instants, s
    reference : the sampled reference (``x``, ``y`` in m, ``theta`` in rad), each (K+1,)
    x, y : axis positions, m
    e_x, e_y : tracking errors ``P_d - P``, m
    contour_error : Eq. 1 contour error ``eps``, m
    u_x, u_y : drive commands after saturation, V
    d : compensator output, V
    """

    t: np.ndarray
    reference: Reference
    x: np.ndarray
    y: np.ndarray
    e_x: np.ndarray
    e_y: np.ndarray
    contour_error: np.ndarray
    u_x: np.ndarray
    u_y: np.ndarray
    d: np.ndarray

    @property
    def batch_size(self) -> int:
        return self.x.shape[0]

    def __getitem__(self, i) -> SimulationResult:
        """Select candidates (keeps the leading batch dimension)."""
        i = np.atleast_1d(np.arange(self.batch_size)[i])
        return SimulationResult(
            self.t,
            self.reference,
            *(
                getattr(self, n)[i]
                for n in ("x", "y", "e_x", "e_y", "contour_error", "u_x", "u_y", "d")
            ),
        )


class _PIDState:
    """Batched state of one discrete 2-DOF PID (see :mod:`dualaxis.controllers`)."""

    def __init__(self, gains: np.ndarray, structure: PIDStructure, h: float):
        self.kp, self.ki, self.kd = (gains[:, i].copy() for i in range(3))
        self.b, self.c = structure.weights
        self.tf = structure.filter_time
        self.h = h
        self.limit = structure.output_limit
        b = gains.shape[0]
        self.integral = np.zeros(b)  # h * sum(e): the integral of e, s*m
        self.deriv = np.zeros(b)  # filtered derivative of v = c r - y, m/s
        self.v_prev = np.zeros(b)

    def step(self, r: float, y: np.ndarray, feedforward: np.ndarray) -> np.ndarray:
        e = r - y
        v = self.c * r - y
        self.deriv = (self.tf * self.deriv + (v - self.v_prev)) / (self.tf + self.h)
        self.v_prev = v
        integral = self.integral + self.h * e
        u = self.kp * (self.b * r - y) + self.ki * integral + self.kd * self.deriv + feedforward
        if self.limit is not None:
            # Conditional integration: hold the integrator while saturated and the
            # error would push the output further into the limit.
            hold = (np.abs(u) > self.limit) & (e * u > 0)
            integral = np.where(hold, self.integral, integral)
            u = self.kp * (self.b * r - y) + self.ki * integral + self.kd * self.deriv + feedforward
            u = np.clip(u, -self.limit, self.limit)
        self.integral = integral
        return u


class _FilteredDerivative:
    def __init__(self, tf: float, h: float, b: int):
        self.tf, self.h = tf, h
        self.value = np.zeros(b)
        self.prev = np.zeros(b)

    def step(self, v: np.ndarray) -> np.ndarray:
        self.value = (self.tf * self.value + (v - self.prev)) / (self.tf + self.h)
        self.prev = v
        return self.value


def simulate(
    system: DualAxisSystem,
    params: np.ndarray,
    scenario,
    *,
    scheduled_gains: np.ndarray | None = None,
) -> SimulationResult:
    """Simulate ``B`` candidates of ``system`` on ``scenario``.

    Parameters
    ----------
    system
        Plants, sample time, PID structures and compensator structure.
    params
        ``(P,)`` or ``(B, P)`` parameter vectors (see :mod:`dualaxis.system`).
    scenario
        A :class:`~dualaxis.scenarios.StepScenario`, a
        :class:`~dualaxis.scenarios.TrajectoryScenario`, or an already sampled
        :class:`~dualaxis.scenarios.Reference` on the system's sample grid.
    scheduled_gains
        Optional ``(K+1, 6)`` PID gains ``[kp_x, ki_x, kd_x, kp_y, ki_y, kd_y]`` per sample
        (gain scheduling by the tangent angle, see :class:`dualaxis.tuning.GainSchedule`). They replace
        the first six columns of ``params`` at every step, for every candidate. The
        integral term stays in position form ``ki[k] I[k]``, so a gain change moves the
        command at once; schedules interpolate smoothly in angle, which keeps that small.

    Returns
    -------
    SimulationResult
        Full time series with a leading candidate dimension.
    """
    h = system.sample_time
    gx, gy, pc = system.split(params)
    ref = scenario if isinstance(scenario, Reference) else scenario.sample(h)
    nb, nk = gx.shape[0], ref.t.size
    if scheduled_gains is not None:
        sched = np.asarray(scheduled_gains, dtype=float)
        if sched.shape != (nk, 6) or not np.all(np.isfinite(sched)) or np.any(sched < 0):
            raise DesignError(
                f"scheduled_gains must be finite, non-negative and of shape ({nk}, 6), "
                f"got {sched.shape}"
            )
    px, py = system.discrete_x, system.discrete_y
    pid_x = _PIDState(gx, system.controller_x, h)
    pid_y = _PIDState(gy, system.controller_y, h)
    comp = system.compensator
    if isinstance(comp, (PIDCompensator, NeuralCompensator)):
        deriv_c = _FilteredDerivative(comp.filter_time, h, nb)
    int_c = np.zeros(nb)
    if isinstance(comp, NeuralCompensator):
        w1, w2, bias = comp.unpack(pc)
        act0 = comp.activation(bias)

    sx = np.zeros((nb, px.order))
    sy = np.zeros((nb, py.order))
    out = {n: np.empty((nb, nk)) for n in ("x", "y", "e_x", "e_y", "eps", "u_x", "u_y", "d")}
    sin_t, cos_t = np.sin(ref.theta), np.cos(ref.theta)
    for k in range(nk):
        if scheduled_gains is not None:
            pid_x.kp, pid_x.ki, pid_x.kd = sched[k, 0], sched[k, 1], sched[k, 2]
            pid_y.kp, pid_y.ki, pid_y.kd = sched[k, 3], sched[k, 4], sched[k, 5]
        yx = sx @ px.C
        yy = sy @ py.C
        ex = ref.x[k] - yx
        ey = ref.y[k] - yy
        eps = sin_t[k] * ex - cos_t[k] * ey
        if isinstance(comp, NoCompensator):
            d = np.zeros(nb)
        elif isinstance(comp, PIDCompensator):
            int_c = int_c + h * eps
            d = pc[:, 0] * eps + pc[:, 1] * int_c + pc[:, 2] * deriv_c.step(eps)
        else:  # neural
            deps = deriv_c.step(eps)
            pre = w1[:, :, 0] * eps[:, None] + w1[:, :, 1] * deps[:, None] + bias[:, None]
            d = np.sum(w2 * (comp.activation(pre) - act0[:, None]), axis=1)
        ux = pid_x.step(ref.x[k], yx, sin_t[k] * d)
        uy = pid_y.step(ref.y[k], yy, -cos_t[k] * d)
        for name, val in (
            ("x", yx),
            ("y", yy),
            ("e_x", ex),
            ("e_y", ey),
            ("eps", eps),
            ("u_x", ux),
            ("u_y", uy),
            ("d", d),
        ):
            out[name][:, k] = val
        sx = sx @ px.A.T + ux[:, None] * px.B
        sy = sy @ py.A.T + uy[:, None] * py.B
    return SimulationResult(
        t=ref.t,
        reference=ref,
        x=out["x"],
        y=out["y"],
        e_x=out["e_x"],
        e_y=out["e_y"],
        contour_error=out["eps"],
        u_x=out["u_x"],
        u_y=out["u_y"],
        d=out["d"],
    )
