"""Named platforms: two axis plants in stated units, their drives and controller defaults.

A :class:`Platform` is what a design file's ``platform = "..."`` names. Two families:

``paper-xy`` (realistic, the default)
    The paper's X-Y table read physically: its plants in **m/V** are
    ``G_x = 0.1712 / (s (s + 13.82))`` and ``G_y = 0.26615 / (s (s + 12.571))`` -- the
    printed coefficients read as mm per volt (12.4 mm/s and 21.2 mm/s steady velocity per
    volt, 0.17 g initial acceleration at 10 V on X: an ordinary table; read as m/V they
    would give 124 m/s and 175 g). Its drive: a +-10 V command (the analogue standard of
    servo amplifiers: HIWIN D1-N, NI 7344, Trio MC206 manuals) with conditional-
    integration anti-windup, a 16-bit DAC over +-10 V (12 or 16 bit is usual: SynqNet DAC
    documentation), a one-sample computation delay (the drive measures, computes and
    writes within one period), LuGre friction on rolling guides (Coulomb ``mu g / K`` =
    0.172 V on X, 0.111 V on Y with THK's mu = 0.003; Canudas de Wit et al. 1995's
    Stribeck and bristle parameters), 1 um encoders (a 10 mm lead with 2500 lines x 4: 1 um per
    count), sampled at 1 kHz (the SERCOS position-loop rate is 0.25-2 ms: Beckhoff
    infosys), and a derivative filter ``N = 2 pi fs / 10`` (628 rad/s at 1 kHz: filter
    well below the Nyquist rate, at the usual "sample at 10x the bandwidth" rule). Each
    axis carries a first structural mode (:data:`PAPER_XY_MODE`: 160 Hz, the two-mass
    model of :mod:`dualaxis.elements.structural_mode`), its friction on the motor side:
    the mode, not a cap on the gains, bounds a tune. The paper's "unit step" is 1 mm.
    Sources are collected in ``docs/platforms.md``.
``paper-xy-rigid``
    ``paper-xy`` without the mode (rigid ``K / (s (s + a))`` axes, friction at the plant
    input): the realistic drives on the paper's rigid plants, for closed forms that
    hold only for a rigid axis.
``paper-xy-flex``
    The same table as ``paper-xy`` (the name it first shipped under).
``paper-xy-ideal``, ``watch-polisher-ideal``
    The paper's idealisation exactly as printed and as the reproduction uses it: the
    coefficients read in m/V (and rad/V), no command limit, ideal drives, ideal
    derivative, a 1 m step. ``watch-polisher`` is the same as ``watch-polisher-ideal``
    (the paper gives no physical data for the polisher).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from dualaxis.core.errors import DesignError
from dualaxis.elements.controllers import PIDStructure
from dualaxis.elements.drive import Drive
from dualaxis.elements.friction import FrictionModel, LuGreFriction
from dualaxis.elements.plants import Plant
from dualaxis.elements.structural_mode import StructuralMode
from dualaxis.machine.system import DualAxisSystem

__all__ = [
    "DEFAULT_TRAVEL",
    "FILTER_BELOW_SAMPLING",
    "PAPER_XY_MODE",
    "PLATFORMS",
    "PRESETS",
    "Platform",
    "get_platform",
    "platform_preset",
    "realistic_derivative_filter",
]

#: The realistic derivative filter sits this factor below the sampling rate (in rad/s:
#: ``N = 2 pi fs / 10``), the usual "sample at 10x the bandwidth" rule.
FILTER_BELOW_SAMPLING = 10.0


#: The realistic presets' steady-state tolerance, encoder counts: 0.1 % of their 1 mm
#: step is one count, which the quantised, friction-creeping axis can only meet by luck;
#: two counts is the smallest band above the quantisation (+-1 count of dither).
REALISTIC_STEADY_STATE_COUNTS = 2.0

#: The realistic presets' least settling half-width, encoder counts: the band is
#: ``max(2 % of the step, 5 counts)`` (docs/metrics.md). Below a few counts a quantised
#: axis that dithers +-1 count and creeps under friction never stays in the band, and
#: its settling time is the end of the run; 2 % of the 1 mm step (20 counts) stays.
REALISTIC_SETTLING_BAND_COUNTS = 5.0


#: The travel of each axis (m) of ``paper-xy`` and of a design file's own linear axes
#: unless given. The paper gives none: 0.5 m is an assumption, a small machining
#: centre's or a lab X-Y table's order of magnitude, so that a length typed without
#: its unit (``--radius 30``, 30 m) is caught before it is simulated.
DEFAULT_TRAVEL = 0.5


def realistic_derivative_filter(sample_time: float) -> float:
    """The derivative filter ``N = 2 pi fs / 10`` (rad/s) of a realistic loop sampled
    every ``sample_time`` s (628 rad/s at 1 kHz, 1257 rad/s at 2 kHz): ``paper-xy``'s,
    and the default of a design file's own plants. Why: an unfiltered derivative turns
    one encoder count ``q`` into a command step of ``kd q / h`` (1.5 V for kd = 750 V s/m,
    1 um, 2 kHz), which a real drive would pass to the motor as noise."""
    return 2.0 * math.pi * (1.0 / sample_time) / FILTER_BELOW_SAMPLING


@dataclass(frozen=True)
class Platform:
    """A named machine: plants, drives and the controller defaults that go with them.

    Attributes
    ----------
    name : preset name
    plant_x, plant_y : axis plants (drive V -> position, in their ``unit``)
    drive_x, drive_y : DAC, slew limit, delay, encoder, noise of each axis
    friction_x, friction_y : friction at each plant's input (V; none by default)
    command_limit : PID output limit, V (``None``: unlimited)
    derivative_filter : default PID derivative filter ``N``, rad/s (``inf``: ideal)
    sample_time : nominal controller sample time, s
    step : the nominal step size of a tuning test, m
    ideal : whether this is the paper's idealisation (no physical limits)
    travel : how far each axis can move, ``(X, Y)`` in the axis unit (``inf``: unlimited)
    steady_state_counts : the specification's steady-state tolerance in encoder counts
        (``None``: the paper's 0.1 % of the step)
    settling_band_counts : the least half-width of the specification's settling band in
        encoder counts (the band is ``max(2 % of the step, this)``; ``None``: 2 %)
    """

    name: str
    plant_x: Plant
    plant_y: Plant
    drive_x: Drive = field(default_factory=Drive)
    drive_y: Drive = field(default_factory=Drive)
    friction_x: FrictionModel = field(default_factory=FrictionModel)
    friction_y: FrictionModel = field(default_factory=FrictionModel)
    command_limit: float | None = None
    derivative_filter: float = math.inf
    sample_time: float = 1e-3
    step: float = 1.0
    ideal: bool = True
    travel: tuple[float, float] = (math.inf, math.inf)
    steady_state_counts: float | None = None
    settling_band_counts: float | None = None

    def controller(self, form: str = "parallel") -> PIDStructure:
        """The default PID structure of both axes in ``form``."""
        return PIDStructure(
            form=form, derivative_filter=self.derivative_filter, output_limit=self.command_limit
        )

    def conditions(self) -> dict:
        """What every reported number on this platform is conditioned on (JSON-ready)."""

        s = self.controller()
        loop = DualAxisSystem(
            self.plant_x,
            self.plant_y,
            self.sample_time,
            s,
            s,
            drive_x=self.drive_x,
            drive_y=self.drive_y,
        )
        return {
            "platform": self.name,
            "ideal": self.ideal,
            "units": {"x": self.plant_x.unit, "y": self.plant_y.unit, "command": "V"},
            "command_limit_V": self.command_limit,
            "command_limit_binds": dict(zip("xy", loop.command_limit_binds(), strict=True)),
            "derivative_filter_rad_s": self.derivative_filter,
            "drive": {"x": self.drive_x.as_dict(), "y": self.drive_y.as_dict()},
            "friction": {
                a: f.as_dict() if f.active else None
                for a, f in (("x", self.friction_x), ("y", self.friction_y))
            },
            "sample_time_s": self.sample_time,
        }


def _realistic_drive() -> Drive:
    return Drive(dac_bits=16, dac_range=10.0, delay=1, encoder_resolution=1e-6)


#: Rolling friction coefficient of a profile-rail (LM) guide: THK's catalogue gives
#: mu = 0.002-0.003; the upper end is taken (seals and the ball screw add drag).
GUIDE_FRICTION_COEFFICIENT = 0.003
STANDARD_GRAVITY = 9.80665


def _guide_friction(plant: Plant) -> LuGreFriction:
    """LuGre friction of an axis ``K / (s (s + a))`` on rolling guides, in V: the Coulomb
    level ``mu g`` expressed as the command that gives that deceleration,
    ``mu g / K`` V (independent of the unknown mass: ``K`` is force constant over mass),
    and the rest of Canudas de Wit et al. (1995)'s canonical set
    (:meth:`~dualaxis.elements.friction.LuGreFriction.canonical`)."""
    gain = plant.num[-1]  # K: the acceleration per volt of K / (s (s + a)), m/s^2/V
    return LuGreFriction.canonical(GUIDE_FRICTION_COEFFICIENT * STANDARD_GRAVITY / gain, gain)


def _motor_side_friction(plant: Plant, mode: StructuralMode) -> LuGreFriction:
    """:func:`_guide_friction` of the rigid ``plant`` (the whole table's Coulomb level)
    acting on the motor mass of ``mode``'s two-mass model: its bristle damping set for
    the motor side's acceleration per volt, ``K / (1 - mu)``."""
    gain = plant.num[-1]
    return LuGreFriction.canonical(
        GUIDE_FRICTION_COEFFICIENT * STANDARD_GRAVITY / gain, gain / (1.0 - mode.load_fraction)
    )


_REAL_X = Plant((0.1712,), (1.0, 13.82, 0.0), name="X", unit="m")
_REAL_Y = Plant((0.26615,), (1.0, 12.571, 0.0), name="Y", unit="m")
#: The first structural mode of ``paper-xy``'s axes. 160 Hz: the axial mode
#: ``sqrt(k / m) / 2 pi`` of the ball-screw axis of shohei/emt3102-cnc (moving mass 100 kg,
#: axial stiffness 1e8 N/m; FIELD-NOTES, "small public analogue"; our derivation), the one
#: sourced stiffness and mass pair in the notes; published ball-screw drives put their
#: first axial mode from tens to a few hundred Hz, moving with the carriage position and
#: the load (Vicente et al., "Modeling and vibration mode analysis of a ball screw
#: drive", Int. J. Adv. Manuf. Technol., 2012). Damping 0.05: an assumption (no sourced
#: value here; bolted structures and screw drives are lightly damped, a few per cent).
#: Half the moving mass on each side of the compliance: an assumption.
PAPER_XY_MODE = StructuralMode(frequency=160.0, damping=0.05, load_fraction=0.5)
_IDEAL_X = Plant((171.2,), (1.0, 13.82, 0.0), name="X", unit="m")
_IDEAL_Y = Plant((266.15,), (1.0, 12.571, 0.0), name="Y", unit="m")
_POLISHER = (
    Plant((266.15,), (1.0, 12.571, 0.0), name="phi", unit="rad"),
    Plant((171.2,), (1.0, 13.82, 0.0), name="X", unit="m"),
)


def _realistic_flexible(name: str) -> Platform:
    """The realistic table with its first structural mode on each axis
    (:data:`PAPER_XY_MODE`), its friction on the motor side: ``paper-xy``."""
    return Platform(
        name,
        _REAL_X.with_mode(PAPER_XY_MODE),
        _REAL_Y.with_mode(PAPER_XY_MODE),
        drive_x=_realistic_drive(),
        drive_y=_realistic_drive(),
        # The rigid plants' Coulomb level (mu g / K): the whole table's friction, applied
        # on the motor side (elements.structural_mode).
        friction_x=_motor_side_friction(_REAL_X, PAPER_XY_MODE),
        friction_y=_motor_side_friction(_REAL_Y, PAPER_XY_MODE),
        command_limit=10.0,
        derivative_filter=realistic_derivative_filter(1e-3),
        sample_time=1e-3,
        step=1e-3,
        ideal=False,
        travel=(DEFAULT_TRAVEL, DEFAULT_TRAVEL),
        steady_state_counts=REALISTIC_STEADY_STATE_COUNTS,
        settling_band_counts=REALISTIC_SETTLING_BAND_COUNTS,
    )


#: The presets by name (see the module docstring for what each stands for).
PLATFORMS: dict[str, Platform] = {
    "paper-xy": _realistic_flexible("paper-xy"),
    "paper-xy-rigid": Platform(
        "paper-xy-rigid",
        _REAL_X,
        _REAL_Y,
        drive_x=_realistic_drive(),
        drive_y=_realistic_drive(),
        friction_x=_guide_friction(_REAL_X),
        friction_y=_guide_friction(_REAL_Y),
        command_limit=10.0,
        derivative_filter=realistic_derivative_filter(1e-3),
        sample_time=1e-3,
        step=1e-3,
        ideal=False,
        travel=(DEFAULT_TRAVEL, DEFAULT_TRAVEL),
        steady_state_counts=REALISTIC_STEADY_STATE_COUNTS,
        settling_band_counts=REALISTIC_SETTLING_BAND_COUNTS,
    ),
    # The name the flexible table first shipped under: design files naming it still load.
    "paper-xy-flex": _realistic_flexible("paper-xy-flex"),
    "paper-xy-ideal": Platform("paper-xy-ideal", _IDEAL_X, _IDEAL_Y),
    "watch-polisher-ideal": Platform("watch-polisher-ideal", *_POLISHER),
    "watch-polisher": Platform("watch-polisher", *_POLISHER),
}


def get_platform(name: str) -> Platform:
    """The preset called ``name``; a :class:`DesignError` listing the choices if none."""
    try:
        return PLATFORMS[name]
    except (KeyError, TypeError):
        raise DesignError(
            f"unknown platform preset {name!r}; choose one of {', '.join(sorted(PLATFORMS))}"
        ) from None


#: The two axis plants of each preset, ``(x slot, y slot)``.
PRESETS: dict[str, tuple[Plant, Plant]] = {
    name: (p.plant_x, p.plant_y) for name, p in PLATFORMS.items()
}


def platform_preset(name: str) -> tuple[Plant, Plant]:
    """The two axis plants of the preset called ``name``."""
    p = get_platform(name)
    return p.plant_x, p.plant_y
