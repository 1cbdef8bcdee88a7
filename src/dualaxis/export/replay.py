"""The design's discrete controller alone, replayed on recorded signals: the reference
that every exported controller is checked against.

The controller of one design, per sample: the contour error (Eq. 1) of the measured
positions, the compensator's reference update, the axis elements' own ``reference_step``
(their commands and set-points), and the two 2-DOF PIDs with the compensator's output
added as Eq. 3 says (``+sin(theta) d`` on X, ``-cos(theta) d`` on Y) and the elements'.
It runs the same laws as the simulators (:func:`dualaxis.elements.controllers.pid_law`,
:func:`dualaxis.elements.contour.line_contour_error`, the compensator's
``reference_step``); what follows the controller -- DAC, slew limit, the one-sample
delay, the plant -- belongs to the drive and the machine, not to the exported code.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from dualaxis.axis_elements import element_rows, reference_signals
from dualaxis.axis_elements.signals import NEXT_X, NEXT_Y, SNEXT_X, SNEXT_Y
from dualaxis.core.errors import DesignError
from dualaxis.elements.contour import line_contour_error
from dualaxis.elements.controllers import pid_law
from dualaxis.elements.drive import applied, measured
from dualaxis.export.elements_c import elements_c

__all__ = [
    "APPLIED_INPUTS",
    "COMPENSATOR_INPUTS",
    "SIGNAL_INPUTS",
    "ControllerSignals",
    "c_inputs",
    "compensator_inputs",
    "controller_signals",
    "replay_controller",
]


@dataclass(frozen=True)
class ControllerSignals:
    """What the controller reads at each of ``K`` samples (SI units).

    Attributes
    ----------
    ref_x, ref_y : (K,) references, m
    pos_x, pos_y : (K,) measured positions (the encoder's reading), m
    sin_theta, cos_theta : (K,) the path direction of Eq. 1
    theta : (K,) the path's tangent angle, rad (read by a gain schedule only)
    applied_x, applied_y : (K,) or None, the command each drive applied at each sample,
        V (after its DAC, range and slew limit: what a drive reads back), which a
        disturbance observer reads one sample later; ``None``: not recorded, the replay
        then runs the drives' DAC and slew limit on its own commands
    curvature : (K,) the path's curvature at the reference, 1/m (read by a compensator
        that declares it, :data:`COMPENSATOR_INPUTS`); ``None``: zeros
    """

    ref_x: np.ndarray
    ref_y: np.ndarray
    pos_x: np.ndarray
    pos_y: np.ndarray
    sin_theta: np.ndarray
    cos_theta: np.ndarray
    theta: np.ndarray
    applied_x: np.ndarray | None = None
    applied_y: np.ndarray | None = None
    curvature: np.ndarray | None = None

    def stacked(self) -> np.ndarray:
        """``(K, 7)`` columns ``ref_x, ref_y, pos_x, pos_y, sin_theta, cos_theta, theta``."""
        return np.column_stack(
            [
                self.ref_x,
                self.ref_y,
                self.pos_x,
                self.pos_y,
                self.sin_theta,
                self.cos_theta,
                self.theta,
            ]
        )


def controller_signals(design, result) -> ControllerSignals:
    """The inputs the controller read during a simulated run of ``design`` (one
    candidate): the sampled reference, the encoder's readings of the true positions,
    with the drive's own noise sequence, and the commands the drives applied."""
    system = design.system
    ref = result.reference
    nk = ref.t.size
    reads = []
    for axis, pos in (("x", result.x[0]), ("y", result.y[0])):
        drive = system.drive_x if axis == "x" else system.drive_y
        reads.append(measured(pos, drive.noise(nk), drive.encoder_resolution or 0.0))
    return ControllerSignals(
        ref_x=np.asarray(ref.x, float),
        ref_y=np.asarray(ref.y, float),
        pos_x=reads[0],
        pos_y=reads[1],
        sin_theta=np.sin(ref.theta),
        cos_theta=np.cos(ref.theta),
        theta=np.asarray(ref.theta, float),
        applied_x=np.asarray(result.u_x[0], float),
        applied_y=np.asarray(result.u_y[0], float),
        curvature=np.asarray(ref.curvature(), float),
    )


def replay_controller(design, signals: ControllerSignals, schedule=None) -> np.ndarray:
    """``(K, 4)``: the commands ``u_x, u_y`` (V, after the PID's own limit), the
    compensator output ``d`` (V) and the contour error ``eps`` (m) of ``design``'s
    controller on ``signals``, sample by sample from rest. With a ``schedule``
    (:class:`~dualaxis.tuning.GainSchedule`) the six PID gains follow it by tangent angle,
    as ``simulate(..., scheduled_gains=schedule.gains_at(theta))`` runs them."""
    system = design.system
    gx, gy, pc = system.split(design.params_2d)
    h = system.sample_time
    comp = system.compensator
    state = comp.reference_init(pc, h)
    pids = []
    for gains, structure in ((gx[0], system.controller_x), (gy[0], system.controller_y)):
        b, c = structure.weights
        limit = np.inf if structure.output_limit is None else structure.output_limit
        pids.append(((*gains, b, c, structure.filter_time, h, limit), np.zeros(3)))
    columns = signals.stacked()
    if not np.all(np.isfinite(columns)):
        raise DesignError("replay: the recorded signals contain a non-finite value")
    sched = None if schedule is None else schedule.gains_at(signals.theta)
    elements = _Elements(design, signals) if system.elements else None
    kappa = np.zeros(columns.shape[0]) if signals.curvature is None else signals.curvature
    out = np.empty((columns.shape[0], 4))
    for k, (rx, ry, mx, my, s, co, _) in enumerate(columns):
        eps = line_contour_error(rx - mx, ry - my, s, co)
        dd, ddx, ddy = comp.reference_couple(
            state, pc, np.array([eps]), np.array([rx - mx]), np.array([ry - my]), s, co,
            float(kappa[k]),
        )  # fmt: skip
        d, dx, dy = float(dd[0]), float(ddx[0]), float(ddy[0])
        u = []
        axes = [(0, rx, mx, dx), (1, ry, my, dy)]
        if elements is not None:  # set-points and added commands, as the simulators
            add_x, add_y, rp_x, rp_y = elements.step(k, rx, ry, mx, my)
            axes = [(0, rp_x, mx, dx + add_x), (1, rp_y, my, dy + add_y)]
        for axis, r, y, ff in axes:
            settings, st = pids[axis]
            kp, ki, kd, b, c, tf, step, limit = settings
            if sched is not None:  # the schedule's gains at this sample's angle
                kp, ki, kd = sched[k, 3 * axis], sched[k, 3 * axis + 1], sched[k, 3 * axis + 2]
            v, st[0], st[1], st[2] = pid_law(
                kp, ki, kd, b, c, tf, step, limit, r, y, ff, st[0], st[1], st[2]
            )
            u.append(v)
        out[k] = (u[0], u[1], d, eps)
        if elements is not None:
            elements.applied(u)
    return out


class _Elements:
    """The design's axis elements on recorded signals: their own ``reference_step``, on
    the reference signals the simulators compute (:func:`reference_signals` on the grid
    ``k h``), with the commands the drives applied (DAC, slew) at the previous sample:
    the recorded ones where the signals hold them, else the drives' laws on the
    replay's own commands."""

    def __init__(self, design, signals: ControllerSignals):
        system = design.system
        h = system.sample_time
        gx, gy, _ = system.split(design.params_2d)
        t = np.arange(signals.ref_x.size) * h
        self.sig = reference_signals(t, signals.ref_x, signals.ref_y, h)
        rows, sets, cols, srng = element_rows(
            system.elements, system.split_elements(design.params_2d), np.hstack([gx, gy]),
            system.element_context(),
        )  # fmt: skip
        self.parts = []
        for el, (c0, c1), (s0, s1) in zip(system.elements, cols, srng, strict=True):
            r, st = np.ascontiguousarray(rows[:, c0:c1]), sets[s0:s1]
            self.parts.append((el, el.reference_init(r, st, self.sig), r, st))
        self.drives = [
            (dr, dr.dac_limits(), dr.max_step(h)) for dr in (system.drive_x, system.drive_y)
        ]
        self.u = [np.zeros(1), np.zeros(1)]
        self.recorded = _applied_inputs(signals)

    def step(self, k, rx, ry, mx, my):
        if self.recorded is not None:
            self.u = [np.full(1, self.recorded[k, 0]), np.full(1, self.recorded[k, 1])]
        add_x, add_y = np.zeros(1), np.zeros(1)
        rp_x, rp_y = np.full(1, rx), np.full(1, ry)
        mx, my = np.full(1, mx), np.full(1, my)
        for el, state, r, st in self.parts:
            el.reference_step(
                state, r, st, k, self.sig, mx, my, self.u[0], self.u[1], add_x, add_y, rp_x, rp_y
            )
        return float(add_x[0]), float(add_y[0]), float(rp_x[0]), float(rp_y[0])

    def applied(self, u) -> None:
        for a, (dr, (low, high), step) in enumerate(self.drives):
            self.u[a] = np.full(1, applied(u[a], float(self.u[a][0]), dr.dac_step, low, high, step))


#: ``dax_inputs`` members a compensator may read (``CCode.inputs``): the attribute of
#: :class:`ControllerSignals` each carries, and its LinuxCNC pin's unit and factor to SI.
COMPENSATOR_INPUTS = {"curvature": ("1/mm, positive turning left", 1e3)}

#: ``dax_inputs`` members an element may read beyond the reference, and the row of the
#: reference signals (:mod:`dualaxis.axis_elements.signals`) each carries.
SIGNAL_INPUTS = {"rev_next_x": NEXT_X, "rev_next_y": NEXT_Y, "rev_sign_x": SNEXT_X,
                 "rev_sign_y": SNEXT_Y}  # fmt: skip

#: ``dax_inputs`` members that carry what the drives applied at the previous sample (V),
#: and their column of :func:`_applied_inputs`.
APPLIED_INPUTS = {"applied_x": 0, "applied_y": 1}


def _applied_inputs(signals: ControllerSignals) -> np.ndarray | None:
    """``(K, 2)``: the command each drive applied at the previous sample (0 at the
    first), from the recorded ``applied_*``; ``None`` if they are not recorded."""
    if signals.applied_x is None or signals.applied_y is None:
        return None
    cols = np.column_stack([signals.applied_x, signals.applied_y]).astype(float)
    if cols.shape[0] != signals.ref_x.size or not np.all(np.isfinite(cols)):
        raise DesignError("replay: the recorded applied commands must be finite, one per sample")
    return np.vstack([np.zeros((1, 2)), cols[:-1]])


def compensator_inputs(design) -> list[str]:
    """The ``dax_inputs`` members the design's compensator declares, in order; a name
    outside :data:`COMPENSATOR_INPUTS` is refused."""
    pc = design.system.split(design.params_2d)[2]
    code = design.system.compensator.exported_c(pc[0])
    names = re.findall(r"\b(\w+)\s*;", re.sub(r"/\*.*?\*/", "", " ".join(code.inputs)))
    for n in names:
        if n not in COMPENSATOR_INPUTS:
            raise DesignError(f"the compensator reads an input the export cannot give: {n!r}")
    return names


def c_inputs(design, signals: ControllerSignals) -> np.ndarray:
    """``(K, n)``: the exported C's ``dax_inputs`` of every sample, member by member in
    the header's order (``docs/export.md``): the seven signals, then ``ahead_x[P]``,
    ``ahead_y[P]`` (the next ``P = PREVIEW`` references, held at the end) where the
    elements read ahead, then the members the elements declare, in their order: the
    reference's (:data:`SIGNAL_INPUTS`, e.g. the next commanded reversal per axis) and
    the drives' applied commands of the previous sample (:data:`APPLIED_INPUTS`, read by
    the disturbance observer; they must be recorded in ``signals``), then the
    compensator's (:data:`COMPENSATOR_INPUTS`, e.g. the path's curvature)."""
    el = elements_c(design.system, design.params_2d)
    cols = [signals.stacked()]
    nk = signals.ref_x.size
    if el.preview:
        idx = np.arange(nk)[:, None] + np.arange(1, el.preview + 1)[None, :]
        idx = np.minimum(idx, nk - 1)
        cols += [signals.ref_x[idx], signals.ref_y[idx]]
    names = re.findall(r"\b(\w+)\s*[,;]", re.sub(r"/\*.*?\*/", "", el.inputs))
    h = design.system.sample_time
    sig = reference_signals(np.arange(nk) * h, signals.ref_x, signals.ref_y, h) if names else None
    applied_cols = _applied_inputs(signals)
    for n in names:
        if n in SIGNAL_INPUTS:
            cols.append(sig[SIGNAL_INPUTS[n]][:, None])  # type: ignore[index]
        elif n in APPLIED_INPUTS:
            if applied_cols is None:
                raise DesignError(
                    f"replay: the C reads {n} (the applied commands): the signals must "
                    "record applied_x and applied_y"
                )
            cols.append(applied_cols[:, APPLIED_INPUTS[n] : APPLIED_INPUTS[n] + 1])
        else:
            raise DesignError(f"replay: no recorded signal for the C input {n!r}")
    for name in compensator_inputs(design):
        value = getattr(signals, name)
        cols.append((np.zeros(nk) if value is None else np.asarray(value, float))[:, None])
    return np.ascontiguousarray(np.hstack(cols))
