"""Design files (TOML): the platform, sample time, axis controllers, compensator and scenario.

A design file fixes one candidate completely::

    platform = "paper-xy"        # a preset, or [platform.x] / [platform.y] with num, den
    sample_time = 1e-3           # s
    [controller.x]
    kp = 2.221e-3                # V/m
    ki = 1.808e-6                # V/(m s)
    kd = 8.251e-4                # V s/m
    form = "parallel"            # parallel | pi-d | i-pd
    # N = 200.0                  # derivative filter, rad/s (omit: ideal derivative)
    # u_max = 10.0               # output limit, V (omit: unlimited)
    [controller.y]
    ...
    [compensator]
    kind = "none"                # none | pid | neural (with its parameters)
    [scenario]
    kind = "step"                # step | arc | points
    angle_deg = 15.0
    amplitude = 1.0              # m
    duration = 3.0               # s
    # [uncertainty]              # how far the real machine may be (default: the preset's)
    # gain = 0.10                # relative half-range of the plant gain (1)
    # pole = 0.20                # relative half-range of the plant poles (1)
    # mismatch = 0.05            # each axis's own deviation of both (1)
    # coulomb = [0.5, 2.0]       # friction factor range, per axis (1)
    # stribeck = [0.5, 2.0]      # factor on the Stribeck excess Fs - Fc (1)
    # delay = [0, 2]             # computation delay, samples
    # encoder_resolution = [1e-6, 2e-6]  # axis unit (m or rad)
    # mode_frequency = 0.12      # structural-mode frequency half-range, per axis (1)
    # mode_damping = [0.5, 1.5]  # factor range of its damping ratio (1)
    # [mode.x]                   # a preset's structural mode (own plants: these keys in
    # mode_hz = 160.0            # [platform.x]): Hz; mode_damping (1), mode_load_fraction (1)
    # [margins]                  # hard limits of a tune of this design (dualaxis tune):
    # max_ms = 1.6               # max_mt, max_ks (V/m), min_gm, min_pm (deg), min_disk_margin
    # [spec]
    # steady_state_counts = 2    # steady-state tolerance, encoder counts (default: platform's)
    # settling_band_counts = 5   # least settling half-width, encoder counts (default: platform's)
    # [tuned_on]                 # written by dualaxis tune --test ...: what it was tuned
    #                            # on (kept as it is, informative only)

Every key is checked: an unknown key, a wrong type or a bad value raises
:class:`~dualaxis.core.errors.DesignError` naming it (``controller.x.kp``, ...).
See ``docs/design-files.md`` for every key. The checked table is :mod:`.table`; the
``[scenario]`` readers are :mod:`.scenario_tables`.

Quantities follow one rule (:mod:`dualaxis.core.units`): a plain number is in the key's unit
(SI; degrees for ``*_deg``), a string such as ``"50 mm"``, ``"0.5 ms"`` or ``"2 m/min"``
is converted to it. :func:`save_design` writes plain SI numbers.
"""

from __future__ import annotations

import math
import os
import stat
import tomllib
from pathlib import Path as FilePath

import numpy as np

from dualaxis.axis_elements import ELEMENT_KINDS, AxisElement, element_class
from dualaxis.compensators import KINDS, Compensator, compensator_class
from dualaxis.core.atomic import atomic_write_text
from dualaxis.core.errors import DesignError
from dualaxis.core.units import dimension_of, quantity
from dualaxis.elements.controllers import FORMS, PIDStructure
from dualaxis.elements.drive import Drive
from dualaxis.elements.friction import MODELS, FrictionModel, friction_from_table
from dualaxis.elements.plants import Plant
from dualaxis.io.mode_tables import apply_mode_table, mode_table, with_mode_keys
from dualaxis.io.scenario_tables import _parse_scenario
from dualaxis.io.table import Table, _axis_dimension
from dualaxis.machine.design import Design, check_drive_limits, check_label
from dualaxis.machine.platforms import (
    DEFAULT_TRAVEL,
    PLATFORMS,
    Platform,
    realistic_derivative_filter,
)
from dualaxis.machine.system import DualAxisSystem
from dualaxis.machine.uncertainty import UncertaintySet, preset_uncertainty
from dualaxis.references.scenarios import check_samples

__all__ = [
    "design_to_dict",
    "load_design",
    "parse_design",
    "save_design",
]


# ----------------------------------------------------------------------------- parsing


#: The keys of a plant given physically (``Plant.mechanical``) instead of by num/den.
MECHANICAL_KEYS = (
    "mass",
    "force_constant",
    "motor_constant",
    "amplifier_gain",
    "damping",
    "force_limit",
)


def _parse_axis(t: Table, default_name: str) -> tuple[Plant, float]:
    """``[platform.x]``: the plant (:func:`_parse_plant`) and the axis's ``travel`` (m;
    default :data:`~dualaxis.machine.platforms.DEFAULT_TRAVEL` for an axis in m,
    unlimited for one in another unit)."""
    travel = t.data.pop("travel", None)
    plant = with_mode_keys(t, _parse_plant, default_name)
    if travel is None:
        return plant, DEFAULT_TRAVEL if plant.unit == "m" else math.inf
    if plant.unit != "m":
        raise DesignError(f"{t.name}.travel is for an axis in m, not in {plant.unit!r}")
    return plant, _travel(travel, f"{t.name}.travel")


def _travel(raw: object, name: str) -> float:
    """A travel as written (``"300 mm"``, plain m): positive and finite."""
    value = quantity(raw, "length", name)
    if not (math.isfinite(value) and value > 0):
        raise DesignError(f"{name} must be a positive, finite length, got {value:g}")
    return float(value)


def _parse_travel(t: Table, default: tuple[float, float]) -> tuple[float, float]:
    """``[travel]`` of a preset: ``x`` and ``y`` (m, or ``"300 mm"``), each optional."""
    out = [
        default[i] if not t.has(a) else _travel(t.data.pop(a), f"travel.{a}")
        for i, a in enumerate("xy")
    ]
    t.finish()
    return out[0], out[1]


def _parse_plant(t: Table, default_name: str) -> Plant:
    """``[platform.x]``: ``num``/``den``, or ``mass``, ``force_constant`` (or
    ``motor_constant`` x ``amplifier_gain``), ``damping``, ``force_limit``."""
    physical = [k for k in MECHANICAL_KEYS if t.has(k)]
    transfer = [k for k in ("num", "den") if t.has(k)]
    if physical and transfer:
        raise DesignError(
            f"[{t.name}] mixes a transfer function ({', '.join(transfer)}) with physical "
            f"parameters ({', '.join(physical)}): give one form"
        )
    name = t.string("name", default_name)
    if not physical:
        num = t.numbers("num")
        den = t.numbers("den")
        unit = t.string("unit", "m")
        t.finish()
        return Plant(tuple(num), tuple(den), name=name, unit=unit)
    unit = t.string("unit", "m")
    if unit != "m":
        raise DesignError(
            f"{t.name}.unit: a plant given by mass and force moves in m, not {unit!r}"
        )
    mass = t.quantity("mass", "mass", positive=True)
    if t.has("force_constant"):
        both = [k for k in ("motor_constant", "amplifier_gain") if t.has(k)]
        if both:
            raise DesignError(
                f"{t.name}: give force_constant (N/V) or motor_constant (N/A) with "
                f"amplifier_gain (A/V), not both (found {', '.join(both)})"
            )
        kf = t.quantity("force_constant", "force_constant", positive=True)
    elif t.has("motor_constant") or t.has("amplifier_gain"):
        kf = t.quantity("motor_constant", "motor_constant", positive=True) * t.quantity(
            "amplifier_gain", "amplifier_gain", positive=True
        )
    else:
        raise t._missing("force_constant")
    damping = t.quantity("damping", "damping", 0.0, nonneg=True)
    force_limit = t.quantity("force_limit", "force", None, positive=True)
    t.finish()
    return Plant.mechanical(mass, kf, damping, force_limit=force_limit, name=name)


def _parse_controller(t: Table, platform: Platform) -> tuple[PIDStructure, list[float]]:
    """``[controller.x]``: gains and structure; ``N`` and ``u_max`` default to the
    platform's derivative filter and command limit."""
    gains = [t.number(k, nonneg=True) for k in ("kp", "ki", "kd")]
    form = t.string("form", "parallel", choices=tuple(FORMS))
    n = t.quantity("N", "frequency", platform.derivative_filter, positive=True, allow_inf=True)
    u_max = t.quantity("u_max", "voltage", platform.command_limit, positive=True)
    b = t.number("b", None)
    c = t.number("c", None)
    t.finish()
    return PIDStructure(form=form, derivative_filter=n, output_limit=u_max, b=b, c=c), gains


def _parse_drive(t: Table, default: Drive, unit: str = "m") -> Drive:
    """``[drive.x]`` / ``[drive.y]``: DAC, slew limit, delay, encoder, noise; a missing key
    keeps the platform's value (``default``). ``unit``: the axis's position unit."""
    dim = _axis_dimension(unit)
    why = f"the axis is in {unit!r}"
    bits = t.number("dac_bits", default.dac_bits, positive=True)
    if bits is not None and bits != int(bits):
        raise DesignError(f"{t.name}.dac_bits must be a whole number of bits, got {bits!r}")
    delay = t.number("delay", float(default.delay), nonneg=True)
    seed = t.number("noise_seed", float(default.noise_seed), nonneg=True)
    drive = Drive(
        dac_bits=None if bits is None else int(bits),
        dac_range=t.quantity("dac_range", "voltage", default.dac_range, positive=True),
        slew_rate=t.quantity("slew_rate", "slew_rate", default.slew_rate, positive=True),
        delay=int(delay) if delay == int(delay) else -1,
        encoder_resolution=t.quantity(
            "encoder_resolution", dim, default.encoder_resolution, positive=True, why_plain=why
        ),
        noise_std=t.quantity("noise_std", dim, default.noise_std, nonneg=True, why_plain=why),
        noise_seed=int(seed) if seed == int(seed) else -1,
    )
    t.finish()
    return drive


def _parse_compensator(t: Table) -> tuple[Compensator, list[float]]:
    """``[compensator]``: its ``kind`` picks the registered class, which reads its own keys."""
    kind = t.string("kind", "none", choices=tuple(KINDS))
    return compensator_class(kind).from_table(t)


def _parse_elements(raw: object) -> tuple[tuple[AxisElement, ...], list[float]]:
    """``[[axis_element]]``: each table's ``kind`` picks the registered class, which reads
    its own keys; the elements act in the order of the file."""
    if not isinstance(raw, list):
        raise DesignError("axis_element must be an array of tables ([[axis_element]])")
    elements, params = [], []
    for i, entry in enumerate(raw):
        t = Table(entry, f"axis_element[{i}]")
        kind = t.string("kind", choices=tuple(ELEMENT_KINDS))
        el, p = element_class(kind).from_table(t)
        elements.append(el)
        params += p
    return tuple(elements), params


def _parse_friction(t: Table, axis: str, default: FrictionModel) -> FrictionModel:
    """``[friction.x]`` / ``[friction.y]``: a model and its parameters (V, m/s, V/m, V s/m);
    missing: the platform's; ``model = "none"``: no friction."""
    if not t.has(axis):
        return default
    table = t.table(axis)
    data = dict(table.data)
    table.data.clear()
    # Levels and velocities take units ("0.2 V", "1 mm/s"); the other keys are numbers in
    # the units the model declares (V/m, V s/m).
    dims = {"V": "voltage", "m/s": "velocity"}
    cls = (
        MODELS.get(data.get("model", "none"))
        if isinstance(data.get("model", "none"), str)
        else None
    )
    for key, unit in (cls.keys if cls else {}).items():
        if key in data and unit in dims and data[key] is not None:
            data[key] = quantity(data[key], dims[unit], f"friction.{axis}.{key}")
    return friction_from_table(data, f"friction.{axis}")


def parse_design(data: dict, *, base_dir: FilePath | None = None) -> Design:
    """Build a :class:`Design` from an already-parsed TOML mapping."""
    top = Table(data, "")
    platform = top.data.pop("platform", None)
    label = check_label(top.data.pop("label")) if top.has("label") else None
    if platform is None:
        raise DesignError("platform is missing: a preset name or [platform.x] and [platform.y]")
    preset = None
    if isinstance(platform, str):
        if platform not in PLATFORMS:
            raise DesignError(
                f"platform = {platform!r} is not a preset; choose {', '.join(PLATFORMS)} "
                "or give [platform.x] and [platform.y] with num and den"
            )
        preset = platform
        plat = PLATFORMS[platform]
        plant_x, plant_y = plat.plant_x, plat.plant_y
        if top.has("mode"):
            plant_x, plant_y = apply_mode_table(top.table("mode"), (plant_x, plant_y))
        travel = _parse_travel(top.table("travel", {}), plat.travel)
    else:
        if top.has("travel"):
            raise DesignError(
                "[travel] is for a preset platform; with own plants give travel in "
                "[platform.x] and [platform.y]"
            )
        pt = Table(platform, "platform")
        plant_x, travel_x = _parse_axis(pt.table("x"), "X")
        plant_y, travel_y = _parse_axis(pt.table("y"), "Y")
        pt.finish()
        travel = (travel_x, travel_y)
        plat = None
    h = top.quantity("sample_time", "time", 1e-3, positive=True)
    if plat is None:
        # Own plants: ideal drives, no command limit unless given, and the realistic
        # derivative filter at this sample time (an unfiltered derivative is no default
        # for a real axis: machine.platforms.realistic_derivative_filter).
        filt = realistic_derivative_filter(h) if 0 < h < float("inf") else float("inf")
        plat = Platform("custom", plant_x, plant_y, derivative_filter=filt)
    ct = top.table("controller")
    cx, gx = _parse_controller(ct.table("x"), plat)
    cy, gy = _parse_controller(ct.table("y"), plat)
    ct.finish()
    comp, pc = _parse_compensator(top.table("compensator", {"kind": "none"}))
    elements, pe = _parse_elements(top.data.pop("axis_element", []))
    dt = top.table("drive", {})
    drive_x = _parse_drive(dt.table("x", {}), plat.drive_x, plant_x.unit)
    drive_y = _parse_drive(dt.table("y", {}), plat.drive_y, plant_y.unit)
    dt.finish()
    ft = top.table("friction", {})
    friction_x = _parse_friction(ft, "x", plat.friction_x)
    friction_y = _parse_friction(ft, "y", plat.friction_y)
    ft.finish()
    scenario = _parse_scenario(
        top.table("scenario", {"kind": "step"}), base_dir, (plant_x.unit, plant_y.unit)
    )
    margin_limits = None
    if top.has("margins"):
        margin_limits = _parse_margins(top.table("margins"))
    steady_counts = band_counts = None
    if top.has("spec"):
        st = top.table("spec")
        steady_counts = st.number("steady_state_counts", None, positive=True)
        band_counts = st.number("settling_band_counts", None, positive=True)
        st.finish()
    uncertainty = None
    if top.has("uncertainty"):
        uncertainty = _parse_uncertainty(top.table("uncertainty"), preset)
    tuned_on = None
    if top.has("tuned_on"):
        record = top.table("tuned_on")
        tuned_on = dict(record.data)
        record.data.clear()
    top.finish()
    # The sampling first: discretising the plants at a sample time the scenario cannot
    # use (1e308 s, 1e-300 s) would fail in the matrix exponential with a cryptic message.
    check_samples(scenario.duration, h)
    system = DualAxisSystem(
        plant_x, plant_y, h, cx, cy, comp, drive_x, drive_y, friction_x, friction_y, travel,
        elements,
    )  # fmt: skip
    try:
        with np.errstate(all="ignore"):
            for d in (system.discrete_x, system.discrete_y):
                if not all(np.all(np.isfinite(m)) for m in (d.A, d.B, d.C)):
                    raise ValueError("the discrete plant matrices overflow")
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        if isinstance(exc, DesignError):
            raise
        raise DesignError(
            f"cannot discretise the plants at sample_time = {h:.3g} s ({exc})"
        ) from None
    params = system.check_params(np.array([*gx, *gy, *pc, *pe], dtype=float))[0]
    check_drive_limits(system, scenario)
    design = Design(
        system=system,
        params=params,
        scenario=scenario,
        platform=preset,
        tuned_on=tuned_on,
        uncertainty=uncertainty,
        label=label,
        margin_limits=margin_limits,
        steady_state_counts=steady_counts,
        settling_band_counts=band_counts,
    )
    if uncertainty is not None:
        uncertainty.check_nominal(system)
    return design


#: The ``[uncertainty]`` keys: relative half-ranges (1), factor ranges (1), samples, and
#: the encoder count in the axis unit (:mod:`dualaxis.machine.uncertainty`).
_UNCERTAINTY_SCALARS = ("gain", "pole", "mismatch", "mode_frequency")
_UNCERTAINTY_RANGES = ("coulomb", "stribeck", "delay", "encoder_resolution", "mode_damping")


def _parse_uncertainty(t: Table, preset: str | None) -> UncertaintySet:
    """``[uncertainty]``: the platform preset's set with the keys given replaced."""
    values: dict = {}
    for key in _UNCERTAINTY_SCALARS:
        if t.has(key):
            values[key] = t.number(key)
    for key in _UNCERTAINTY_RANGES:
        if t.has(key):
            pair = t.numbers(key)
            if len(pair) != 2:
                raise DesignError(f"uncertainty.{key} must be a range [low, high], got {pair!r}")
            values[key] = pair
    t.finish()
    return UncertaintySet.from_dict(values, preset_uncertainty(preset))


def _parse_margins(t: Table) -> dict:
    """``[margins]``: the hard margin limits of a tune of this design (checked)."""
    from dualaxis.stability.margins import MarginLimits

    values = {k: t.number(k) for k in list(t.data) if k in MARGIN_KEYS}
    t.finish()
    MarginLimits.from_dict(values)  # refuse a bad value here, naming it
    return values


#: The ``[margins]`` keys (:class:`dualaxis.stability.margins.MarginLimits`).
MARGIN_KEYS = ("max_ms", "max_mt", "max_ks", "min_gm", "min_pm", "min_disk_margin")


#: Largest design file read (bytes): a design with an inline point list of 1e5 points
#: is about 4 MB; anything far larger is not a design, and parsing it would take
#: minutes before it is refused.
MAX_DESIGN_BYTES = 16 * 1024 * 1024


def _missing(p: FilePath) -> str:
    """Why ``p`` does not exist, with a hint when it is a unit: ``--feed 2 m/min`` makes
    ``m/min`` the design argument."""
    text = f"design file {p} does not exist"
    if dimension_of(str(p)):
        text += (
            f" ('{p}' is a unit: write an option's value with its unit as one word, "
            f"--feed 2{p}, or quote it, --feed '2 {p}')"
        )
    return text


def read_design_text(path: str | FilePath) -> str:
    """The text of a design file: a regular file of at most :data:`MAX_DESIGN_BYTES`,
    UTF-8 (a byte-order mark allowed). A FIFO, a device or a directory is refused before
    it is opened (opening a FIFO blocks, ``/dev/zero`` never ends)."""
    p = FilePath(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise DesignError(_missing(p)) from None
    except (OSError, ValueError) as exc:
        raise DesignError(f"cannot read design file {p}: {exc}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise DesignError(f"design file {p} is {kind}: give a TOML file")
    if st.st_size > MAX_DESIGN_BYTES:
        raise DesignError(
            f"design file {p} is {st.st_size / 1e6:.3g} MB, more than a design file's "
            f"{MAX_DESIGN_BYTES / 1e6:.3g} MB"
        )
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_DESIGN_BYTES + 1)
        if len(raw) > MAX_DESIGN_BYTES:  # grew since stat()
            raise DesignError(f"design file {p} is larger than {MAX_DESIGN_BYTES / 1e6:.3g} MB")
        # utf-8-sig: a byte-order mark (some Windows editors write one) is not TOML.
        return raw.decode("utf-8-sig")
    except FileNotFoundError:
        raise DesignError(_missing(p)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DesignError(f"cannot read design file {p}: {exc}") from None


def load_design(path: str | FilePath) -> Design:
    """Read and validate a TOML design file (:func:`read_design_text`)."""
    p = FilePath(path)
    text = read_design_text(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(f"{p} is not valid TOML: {exc}") from None
    except RecursionError:
        raise DesignError(f"{p}: arrays or tables are nested too deeply") from None
    try:
        return parse_design(data, base_dir=p.parent)
    except RecursionError:
        raise DesignError(f"{p}: arrays or tables are nested too deeply") from None


def _controller_dict(structure: PIDStructure, gains: np.ndarray) -> dict:
    # N always written: a platform's default filter must not replace an explicit inf.
    return {
        "kp": float(gains[0]),
        "ki": float(gains[1]),
        "kd": float(gains[2]),
        **structure.as_dict(),
        "N": structure.derivative_filter,
    }


def design_to_dict(design: Design) -> dict:
    """The TOML-ready mapping of a design (inverse of :func:`parse_design`)."""
    s = design.system
    p = np.asarray(design.params, float)
    out: dict = {}
    if design.label is not None:
        out["label"] = design.label
    if design.platform is not None:
        out["platform"] = design.platform
        plat_ = PLATFORMS[design.platform]
        default = plat_.travel
        changed = {a: v for a, v, d in zip("xy", s.travel, default, strict=True) if v != d}
        if changed:
            out["travel"] = changed
        modes = mode_table((s.plant_x, s.plant_y), (plat_.plant_x, plat_.plant_y))
        if modes:
            out["mode"] = modes
    else:
        out["platform"] = {
            a: {
                **p.as_dict(),
                "unit": p.unit,
                # the travel where it is not the default of an axis in m
                **({"travel": v} if math.isfinite(v) and v != DEFAULT_TRAVEL else {}),
            }
            for a, p, v in (("x", s.plant_x, s.travel[0]), ("y", s.plant_y, s.travel[1]))
        }
    out["sample_time"] = s.sample_time
    out["controller"] = {
        "x": _controller_dict(s.controller_x, p[0:3]),
        "y": _controller_dict(s.controller_y, p[3:6]),
    }
    nc = s.compensator.n_params
    out["compensator"] = s.compensator.as_dict(p[6 : 6 + nc][None, :] if nc else None)
    if s.elements:
        out["axis_element"], c0 = [], 6 + nc
        for el in s.elements:
            out["axis_element"].append(el.as_dict(p[c0 : c0 + el.n_params]))
            c0 += el.n_params
    drives = {a: dr.as_dict() for a, dr in (("x", s.drive_x), ("y", s.drive_y)) if dr.as_dict()}
    if drives:
        out["drive"] = drives
    # Friction is written where it differs from the platform's (custom plants: none).
    plat = PLATFORMS.get(design.platform or "", None)
    frictions = {
        a: f.as_dict()
        for a, f, default in (
            ("x", s.friction_x, plat.friction_x if plat else FrictionModel()),
            ("y", s.friction_y, plat.friction_y if plat else FrictionModel()),
        )
        if f != default
    }
    if frictions:
        out["friction"] = frictions
    # A path test is written as its table (kind = "path" / "gcode"), read back the same.
    table = getattr(design.scenario, "settings", {}).get("scenario_table")
    out["scenario"] = dict(table) if table else design.scenario.as_dict()
    if design.uncertainty is not None:
        out["uncertainty"] = design.uncertainty.as_dict()
    if design.margin_limits:
        out["margins"] = dict(design.margin_limits)
    if design.steady_state_counts is not None:
        out["spec"] = {"steady_state_counts": design.steady_state_counts}
    if design.settling_band_counts is not None:
        out.setdefault("spec", {})["settling_band_counts"] = design.settling_band_counts
    if design.tuned_on is not None:
        out["tuned_on"] = design.tuned_on
    return out


def save_design(design: Design, path: str | FilePath) -> None:
    """Write ``design`` as TOML, atomically (no half-written file on failure)."""
    import tomli_w

    atomic_write_text(path, tomli_w.dumps(design_to_dict(design)))
