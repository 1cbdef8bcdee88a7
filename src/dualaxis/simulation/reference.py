"""The numpy reference simulator of the dual-axis loop: clear, batched, the specification.

One call simulates ``B`` candidates (rows of a parameter population) on the same
plants and scenario. At each sample ``k``: measure ``y[k] = C x[k]``, form the tracking
errors and the contour error (Eq. 1 with ``theta[k]``), run the compensator and the two
2-DOF PIDs, add its corrections (``+C_x d`` / ``-C_y d``, Eq. 3; the compensator's own
gains where it couples otherwise: :meth:`~dualaxis.compensators.Compensator.reference_couple`), saturate, pass the command through
each axis's drive (:class:`~dualaxis.elements.drive.Drive`: DAC, slew limit, optional one-sample
delay) and hold it, less the scenario's load, over ``[t_k, t_{k+1})`` through the exact
ZOH plant -- or, with friction, through sub-steps of the plant with the friction force
(:mod:`dualaxis.elements.mechanics`, :mod:`dualaxis.elements.friction.law`). The controller
sees the encoder's reading (quantised, with noise); the recorded positions, errors and
contour error are the true ones. With ideal drives (the default) both coincide.

:func:`simulate_reference` is written for clarity and is what the compiled kernel
(:mod:`dualaxis.simulation.kernel`) is tested against; both follow exactly this update
order and share the laws' sources (:func:`dualaxis.elements.controllers.pid_law`,
:func:`dualaxis.elements.contour.line_contour_error`, each compensator's own update).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dualaxis.axis_elements import element_rows, reference_signals
from dualaxis.core.errors import DesignError
from dualaxis.elements.contour import line_contour_error
from dualaxis.elements.controllers import PIDStructure, pid_law
from dualaxis.elements.drive import Drive, applied, measured
from dualaxis.elements.friction import friction_substep
from dualaxis.machine.system import DualAxisSystem
from dualaxis.references.scenarios import Reference
from dualaxis.simulation.result import SimulationResult

__all__ = ["check_schedule", "simulate_reference"]


class _PID:
    """Batched state of one discrete 2-DOF PID (see :func:`dualaxis.elements.controllers.pid_law`)."""

    def __init__(self, gains: np.ndarray, structure: PIDStructure, h: float):
        self.kp, self.ki, self.kd = (gains[:, i].copy() for i in range(3))
        self.b, self.c = structure.weights
        self.tf = structure.filter_time
        self.h = h
        self.limit = math.inf if structure.output_limit is None else structure.output_limit
        nb = gains.shape[0]
        self.integral = np.zeros(nb)  # h * sum(e): the integral of e, s*m
        self.deriv = np.zeros(nb)  # filtered derivative of v = c r - y, m/s
        self.v_prev = np.zeros(nb)

    def step(self, r: float, y: np.ndarray, feedforward: np.ndarray) -> np.ndarray:
        u, self.integral, self.deriv, self.v_prev = pid_law(
            self.kp, self.ki, self.kd, self.b, self.c, self.tf, self.h, self.limit,
            r, y, feedforward, self.integral, self.deriv, self.v_prev,
        )  # fmt: skip
        return u


class _Actuator:
    """Batched state of one drive's output chain (DAC, slew limit, delay)."""

    def __init__(self, drive: Drive, nb: int, h: float):
        self.step, self.high = drive.dac_step, drive.dac_limits()[1]
        self.low = drive.dac_limits()[0]
        self.max_step = drive.max_step(h)
        self.delay = drive.delay
        self.previous = np.zeros(nb)  # the last applied command, V
        self.held = np.zeros(nb)  # with a delay: the command waiting for the next sample
        self.held2 = np.zeros(nb)  # with two: the one waiting for the sample after

    def step_command(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(applied, plant input)``: the amplifier output now, and what the plant gets
        over this sample (the previous sample's with a one-sample delay, the one before
        with two)."""
        u = applied(command, self.previous, self.step, self.low, self.high, self.max_step)
        self.previous = u
        if self.delay > 1:
            plant_input, self.held2, self.held = self.held2, self.held, u
            return u, plant_input
        if self.delay:
            plant_input, self.held = self.held, u
            return u, plant_input
        return u, u


class _Axis:
    """Batched plant state of one axis and its update over a sample (exact ZOH, or friction
    sub-steps: :mod:`dualaxis.elements.mechanics`)."""

    def __init__(self, mech: Any, C: np.ndarray, nb: int):
        self.m = mech
        self.C = C
        self.s = np.zeros((nb, mech.A.shape[0]))
        self.z = np.zeros(nb)  # LuGre bristle deflection, m
        self.force = np.zeros(nb)  # friction force of the last sub-step, V

    def position(self) -> np.ndarray:
        return self.s @ self.C

    def advance(self, u: np.ndarray, load: float) -> None:
        """Hold ``u - load`` (V) over one sample; friction is subtracted per sub-step."""
        m = self.m
        if not m.active:
            self.s = self.s @ m.A.T + (u - load)[:, None] * m.B
            return
        fc, fs, vs, s2, ve, s0, s1 = m.coefficients
        f_in = u - load
        for _ in range(m.nsub):
            # The velocity in the middle of the sub-step, predicted with the previous
            # sub-step's force; the force held over the sub-step is taken there
            # (dualaxis.elements.friction.law: second order).
            v_mid = self.s @ m.half_row + m.half_gain * (f_in - self.force)
            self.force, self.z = friction_substep(
                v_mid, self.z, fc, fs, vs, s2, ve, s0, s1, m.substep
            )
            self.s = self.s @ m.A.T + (f_in - self.force)[:, None] * m.B


class _Elements:
    """The axis elements' reference updates, chained in order (the kernel's order)."""

    def __init__(self, system: DualAxisSystem, params: Any, ref: Reference):
        gx, gy, _ = system.split(params)
        ctx = system.element_context()
        self.sig = reference_signals(ref.t, ref.x, ref.y, system.sample_time)
        rows, sets, cols, srng = element_rows(
            system.elements, system.split_elements(params), np.hstack([gx, gy]), ctx
        )
        self.parts = []
        for el, (c0, c1), (s0, s1) in zip(system.elements, cols, srng, strict=True):
            r, st = np.ascontiguousarray(rows[:, c0:c1]), sets[s0:s1]
            self.parts.append((el, el.reference_init(r, st, self.sig), r, st))
        self.nb = gx.shape[0]

    def step(self, k, rx, ry, mx, my, ux, uy):
        """``(add_x, add_y, rp_x, rp_y)`` of sample ``k``: the elements' commands (V) and
        the PIDs' set-points (m)."""
        nb = self.nb
        add_x, add_y = np.zeros(nb), np.zeros(nb)
        rp_x, rp_y = np.full(nb, rx), np.full(nb, ry)
        for el, state, r, st in self.parts:
            el.reference_step(state, r, st, k, self.sig, mx, my, ux, uy, add_x, add_y, rp_x, rp_y)
        return add_x, add_y, rp_x, rp_y


def check_schedule(scheduled_gains: Any, nk: int) -> np.ndarray | None:
    """Validate per-sample gains: ``(nk, 6)``, finite, non-negative; ``None`` passes."""
    if scheduled_gains is None:
        return None
    sched = np.asarray(scheduled_gains, dtype=float)
    if sched.shape != (nk, 6) or not np.all(np.isfinite(sched)) or np.any(sched < 0):
        raise DesignError(
            f"scheduled_gains must be finite, non-negative and of shape ({nk}, 6), "
            f"got {sched.shape}"
        )
    return sched


def simulate_reference(
    system: DualAxisSystem,
    params: Any,
    scenario: Any,
    *,
    scheduled_gains: np.ndarray | None = None,
) -> SimulationResult:
    """Simulate ``B`` candidates of ``system`` on ``scenario`` with numpy.

    Parameters
    ----------
    system
        Plants, sample time, PID structures and compensator structure.
    params
        ``(P,)`` or ``(B, P)`` parameter vectors (see :mod:`dualaxis.machine.system`).
    scenario
        A :class:`~dualaxis.references.scenarios.StepScenario`, a
        :class:`~dualaxis.references.scenarios.TrajectoryScenario`, or an already sampled
        :class:`~dualaxis.references.scenarios.Reference` on the system's sample grid.
    scheduled_gains
        Optional ``(K+1, 6)`` PID gains ``[kp_x, ki_x, kd_x, kp_y, ki_y, kd_y]`` per sample
        (gain scheduling by the tangent angle, see :class:`dualaxis.tuning.GainSchedule`).
        They replace the first six columns of ``params`` at every step, for every
        candidate. The integral term stays in position form ``ki[k] I[k]``, so a gain
        change moves the command at once; schedules interpolate smoothly in angle, which
        keeps that small.

    Returns
    -------
    SimulationResult
        Full time series with a leading candidate dimension.
    """
    h = system.sample_time
    gx, gy, pc = system.split(params)
    ref = scenario if isinstance(scenario, Reference) else scenario.sample(h)
    nb, nk = gx.shape[0], ref.t.size
    sched = check_schedule(scheduled_gains, nk)
    px, py = system.discrete_x, system.discrete_y
    pid_x = _PID(gx, system.controller_x, h)
    pid_y = _PID(gy, system.controller_y, h)
    comp = system.compensator
    comp_state = comp.reference_init(pc, h)
    drives = (system.drive_x, system.drive_y)
    act_x, act_y = (_Actuator(dr, nb, h) for dr in drives)
    noise_x, noise_y = (dr.noise(nk) for dr in drives)
    res_x, res_y = (dr.encoder_resolution or 0.0 for dr in drives)

    ax_x = _Axis(system.mechanics_x, px.C, nb)
    ax_y = _Axis(system.mechanics_y, py.C, nb)
    loads = ref.loads()
    # Keyed by the SimulationResult fields, in their order.
    series = ("x", "y", "e_x", "e_y", "contour_error", "u_x", "u_y", "d")
    out = {n: np.empty((nb, nk)) for n in series}
    sin_t, cos_t = np.sin(ref.theta), np.cos(ref.theta)
    kappa = ref.curvature()
    elements = _Elements(system, params, ref) if system.elements else None
    ux = uy = np.zeros(nb)  # the commands applied at the previous sample, V
    for k in range(nk):
        if sched is not None:
            pid_x.kp, pid_x.ki, pid_x.kd = sched[k, 0], sched[k, 1], sched[k, 2]
            pid_y.kp, pid_y.ki, pid_y.kd = sched[k, 3], sched[k, 4], sched[k, 5]
        yx = ax_x.position()  # the true positions
        yy = ax_y.position()
        # What the controller sees: the encoder's reading (exact for an ideal drive).
        mx = measured(yx, noise_x[k], res_x)
        my = measured(yy, noise_y[k], res_y)
        ex = ref.x[k] - mx
        ey = ref.y[k] - my
        eps_seen = line_contour_error(ex, ey, sin_t[k], cos_t[k])
        # The compensator's output and its corrections of the two commands (Eq. 3).
        d, dx, dy = comp.reference_couple(
            comp_state, pc, eps_seen, ex, ey, sin_t[k], cos_t[k], kappa[k]
        )
        if elements is None:
            ux, in_x = act_x.step_command(pid_x.step(ref.x[k], mx, dx))
            uy, in_y = act_y.step_command(pid_y.step(ref.y[k], my, dy))
        else:
            add_x, add_y, rp_x, rp_y = elements.step(k, ref.x[k], ref.y[k], mx, my, ux, uy)
            ux, in_x = act_x.step_command(pid_x.step(rp_x, mx, dx + add_x))
            uy, in_y = act_y.step_command(pid_y.step(rp_y, my, dy + add_y))
        # The reported errors are the tool's: from the true positions.
        tex, tey = ref.x[k] - yx, ref.y[k] - yy
        eps = line_contour_error(tex, tey, sin_t[k], cos_t[k])
        for name, val in zip(series, (yx, yy, tex, tey, eps, ux, uy, d), strict=True):
            out[name][:, k] = val
        ax_x.advance(in_x, loads[0, k])
        ax_y.advance(in_y, loads[1, k])
    return SimulationResult(t=ref.t, reference=ref, **out)
