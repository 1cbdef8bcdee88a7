"""Uncertainty sets: how far a real table may be from its model, and seeded samples of it.

An :class:`UncertaintySet` gives, for each physical parameter of the loop, a range that a
real machine's value may take; :meth:`UncertaintySet.sample` draws ``M`` perturbed
:class:`~dualaxis.machine.system.DualAxisSystem` s from it, reproducibly from one seed.

The parameters and how a draw moves them
----------------------------------------
``gain`` (1, relative half-range)
    The plant gain ``K`` (force constant times amplifier gain over mass), one factor
    ``1 + gain * U(-1, 1)`` common to both axes (same motor and amplifier type).
``pole`` (1, relative half-range)
    The plant's poles (for ``K / (s (s + a))`` the mechanical pole ``a = b / m``), every
    pole scaled by one common factor ``1 + pole * U(-1, 1)`` (the denominator's
    coefficient of ``s^(n-i)`` times the factor to the ``i``; with mechanics, the damping).
``mismatch`` (1, relative half-range)
    Each axis's own deviation of gain and of pole, on top of the common factors:
    ``1 + mismatch * U(-1, 1)``, drawn per axis and per parameter. It is what makes the
    two axes differ, the source of contour error that a matched design cancels.
``coulomb``, ``stribeck`` (1, factor range ``[low, high]``)
    The friction levels, log-uniform, drawn per axis independently: the Coulomb level
    ``Fc`` times the first; the Stribeck excess ``Fs - Fc`` times the second (so that
    ``Fs >= Fc`` holds in every sample). A frictionless axis stays frictionless.
``delay`` (samples, integer range ``[low, high]`` within 0-2)
    The drive's computation delay, one draw for both axes (one controller computes
    both); ``None`` keeps the nominal drive's.
``encoder_resolution`` (axis unit, m or rad, range ``[low, high]``)
    The encoder's count, log-uniform, one draw for both axes; ``None`` keeps the nominal.

``mode_frequency`` (1, relative half-range), ``mode_damping`` (1, factor range)
    A structural mode's frequency, ``1 + mode_frequency * U(-1, 1)``, and damping ratio,
    log-uniform in ``mode_damping`` (kept below 1), drawn per axis independently (the
    axes are different structures). An axis without a mode stays rigid. They come from
    a second block of uniforms drawn after the first, so a set's other draws are the
    same with or without them.

Every factor of a draw is recorded (:attr:`PlantSamples.factors`, columns
:data:`FACTOR_NAMES`), so that a report can say which parameter hurts most.

Sampling
--------
One :class:`numpy.random.SeedSequence` ``[seed, SAMPLING_TAG]`` gives a ``(M, 12)``
array of uniforms, one column per draw, mapped to the ranges. The first ``M`` samples of
``M + 1`` are the first ``M`` of ``M`` (row-major draws), and the same seed gives the
same bits on any machine and for any worker count.

Presets
-------
:data:`PRESET_SETS` holds one set per platform preset (:func:`preset_uncertainty`); each
value's rationale is given beside it. Few numeric ranges for table parameters are
published (``FIELD-NOTES``, Part 2, *Ranges*: "no sourced numeric ranges for table
parameters were found"), so the defaults are stated assumptions of the size the robust
tuning issue asks for (gain +-10 %, pole +-20 %, friction x0.5-x2), to be replaced by a
machine's identification confidence intervals where those exist.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.elements.drive import MAX_DELAY
from dualaxis.elements.friction import FrictionModel
from dualaxis.elements.plants import Mechanics, Plant
from dualaxis.machine.system import DualAxisSystem

__all__ = [
    "FACTOR_NAMES",
    "PRESET_SETS",
    "SAMPLING_TAG",
    "PlantSamples",
    "UncertaintySet",
    "preset_uncertainty",
]

#: Mixed into every sampling seed, so that a set's draws never coincide with another
#: stream seeded with the same integer (the tuners', the noise's).
SAMPLING_TAG = 0x0A5E7
#: The recorded factors of a draw, one column each (the delay in samples and the
#: encoder resolution in the axis unit; the others are factors on the nominal).
FACTOR_NAMES = (
    "gain_x",
    "gain_y",
    "pole_x",
    "pole_y",
    "coulomb_x",
    "coulomb_y",
    "stribeck_x",
    "stribeck_y",
    "delay",
    "encoder_resolution",
    "mode_frequency_x",
    "mode_frequency_y",
    "mode_damping_x",
    "mode_damping_y",
)
#: The uniforms of one draw: common gain, common pole, per-axis gain and pole
#: deviations (4), friction (4), delay, encoder.
_N_UNIFORMS = 12
#: The second block: mode frequency and damping of X and Y.
_N_MODE_UNIFORMS = 4


def _relative(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise DesignError(f"uncertainty {what} must be a finite number, got {value!r}")
    if value < 0:
        raise DesignError(
            f"uncertainty {what} = {value!r} is an empty range: a relative half-range is >= 0"
        )
    if value >= 1:
        raise DesignError(
            f"uncertainty {what} = {value!r} reaches a factor of {1 - value:g}: the set would "
            "hold plants whose sign or stability flips (unstable plants); give a half-range below 1"
        )
    return float(value)


def _pair(value: Any, what: str, unit: str) -> tuple[float, float]:
    if (
        not isinstance(value, tuple | list)
        or len(value) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        raise DesignError(f"uncertainty {what} must be a range [low, high] ({unit}), got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise DesignError(f"uncertainty {what} must be finite, got {value!r}")
    if lo > hi:
        raise DesignError(f"uncertainty {what} = [{lo:g}, {hi:g}] is inverted (low > high)")
    return lo, hi


@dataclass(frozen=True)
class UncertaintySet:
    """Ranges of a real machine's parameters around its model (see the module docstring).

    Parameters
    ----------
    gain, pole, mismatch
        Relative half-ranges (1), each in ``[0, 1)``: the common plant gain, the common
        pole factor, each axis's own deviation of both.
    coulomb, stribeck
        Factor ranges ``(low, high)`` (1, ``0 < low <= high``) of the friction levels,
        per axis independently.
    delay
        ``(low, high)`` samples, integers within ``0 .. MAX_DELAY``; ``None``: nominal.
    encoder_resolution
        ``(low, high)`` in the axis unit (m or rad), ``0 < low <= high``; ``None``: nominal.
    mode_frequency
        Relative half-range (1, in ``[0, 1)``) of each axis's structural-mode frequency.
    mode_damping
        Factor range ``(low, high)`` (1, ``0 < low <= high``) of its damping ratio.
    """

    gain: float = 0.0
    pole: float = 0.0
    mismatch: float = 0.0
    coulomb: tuple[float, float] = (1.0, 1.0)
    stribeck: tuple[float, float] = (1.0, 1.0)
    delay: tuple[int, int] | None = None
    encoder_resolution: tuple[float, float] | None = None
    mode_frequency: float = 0.0
    mode_damping: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        for name in ("gain", "pole", "mismatch", "mode_frequency"):
            object.__setattr__(self, name, _relative(getattr(self, name), name))
        # With each half-range below 1, a common times an own factor stays positive.
        for name in ("coulomb", "stribeck", "mode_damping"):
            lo, hi = _pair(getattr(self, name), name, "factor")
            if lo <= 0:
                raise DesignError(
                    f"uncertainty {name} = [{lo:g}, {hi:g}]: factors must be positive "
                    "(a negative or zero friction level or damping is not one)"
                )
            object.__setattr__(self, name, (lo, hi))
        if self.delay is not None:
            lo, hi = _pair(self.delay, "delay", "samples")
            if lo != int(lo) or hi != int(hi) or lo < 0 or hi > MAX_DELAY:
                raise DesignError(
                    f"uncertainty delay = [{lo:g}, {hi:g}] must be whole samples "
                    f"within 0 .. {MAX_DELAY}"
                )
            object.__setattr__(self, "delay", (int(lo), int(hi)))
        if self.encoder_resolution is not None:
            lo, hi = _pair(self.encoder_resolution, "encoder_resolution", "axis unit")
            if lo <= 0:
                raise DesignError(
                    f"uncertainty encoder_resolution = [{lo:g}, {hi:g}] must be positive"
                )
            object.__setattr__(self, "encoder_resolution", (lo, hi))

    @classmethod
    def from_dict(cls, data: dict, base: UncertaintySet | None = None) -> UncertaintySet:
        """``base`` (default: no uncertainty) with the keys of ``data`` replaced; an unknown
        key is refused, naming the known ones."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise DesignError(
                f"unknown key(s) in [uncertainty]: {', '.join(unknown)}; "
                f"known: {', '.join(sorted(known))}"
            )
        values: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in data.items() if k in known
        }
        return replace(base or cls(), **values)

    def as_dict(self) -> dict:
        """The ``[uncertainty]`` table of this set (every key; ranges as lists)."""
        out: dict = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is not None:
                out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    def check_nominal(self, system: DualAxisSystem) -> None:
        """Refuse a nominal ``system`` with an unstable plant pole: the set's samples scale
        the poles, and a plant unstable to begin with has no meaningful neighbourhood
        here (a set whose own ranges would flip a pole is refused when it is built)."""
        for plant in (system.plant_x, system.plant_y):
            if np.any(np.real(plant.poles) > 1e-12 * max(1.0, float(np.max(np.abs(plant.poles))))):
                raise DesignError(
                    f"uncertainty: plant {plant.name!r} has an unstable pole; the set "
                    "perturbs stable (or integrating) plants only"
                )
            mode = getattr(plant, "mode", None)
            if mode is not None and self.mode_frequency:
                top = replace(mode, frequency=mode.frequency * (1.0 + self.mode_frequency))
                top.check_sampling(system.sample_time, f"uncertainty mode_frequency, {plant.name}")

    def factors(self, u: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
        """The ``(M, len(FACTOR_NAMES))`` factors of ``(M, 12)`` uniforms in ``[0, 1)``
        and the ``(M, 4)`` of the mode block (``None``: its midpoints, nominal modes)."""
        u = np.asarray(u, dtype=float)
        v = np.full((u.shape[0], _N_MODE_UNIFORMS), 0.5) if v is None else np.asarray(v, float)

        def sym(col: int, half: float) -> np.ndarray:
            return 1.0 + half * (2.0 * u[:, col] - 1.0)

        def logu(col: int, lo: float, hi: float) -> np.ndarray:
            return np.exp(math.log(lo) + u[:, col] * (math.log(hi) - math.log(lo)))

        out = np.empty((u.shape[0], len(FACTOR_NAMES)))
        out[:, 0] = sym(0, self.gain) * sym(2, self.mismatch)
        out[:, 1] = sym(0, self.gain) * sym(3, self.mismatch)
        out[:, 2] = sym(1, self.pole) * sym(4, self.mismatch)
        out[:, 3] = sym(1, self.pole) * sym(5, self.mismatch)
        out[:, 4] = logu(6, *self.coulomb)
        out[:, 5] = logu(7, *self.coulomb)
        out[:, 6] = logu(8, *self.stribeck)
        out[:, 7] = logu(9, *self.stribeck)
        if self.delay is None:
            out[:, 8] = np.nan
        else:
            lo, hi = self.delay
            out[:, 8] = np.minimum(lo + np.floor(u[:, 10] * (hi - lo + 1)), hi)
        out[:, 9] = (
            np.nan if self.encoder_resolution is None else logu(11, *self.encoder_resolution)
        )
        zlo, zhi = self.mode_damping
        out[:, 10] = 1.0 + self.mode_frequency * (2.0 * v[:, 0] - 1.0)
        out[:, 11] = 1.0 + self.mode_frequency * (2.0 * v[:, 1] - 1.0)
        out[:, 12] = np.exp(math.log(zlo) + v[:, 2] * (math.log(zhi) - math.log(zlo)))
        out[:, 13] = np.exp(math.log(zlo) + v[:, 3] * (math.log(zhi) - math.log(zlo)))
        return out

    def draw(self, m: int, seed: int) -> np.ndarray:
        """The ``(m, len(FACTOR_NAMES))`` factors of ``m`` draws from ``seed``."""
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 1:
            raise DesignError(f"the number of samples must be a positive integer, got {m!r}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise DesignError(f"the sampling seed must be a non-negative integer, got {seed!r}")
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), SAMPLING_TAG]))
        u = rng.random((int(m), _N_UNIFORMS))
        # The modes' uniforms from a stream of their own: drawn after ``u`` from the same
        # one, the first k of m draws would differ from the k of a shorter sample.
        mode_rng = np.random.default_rng(np.random.SeedSequence([int(seed), SAMPLING_TAG, 1]))
        return self.factors(u, mode_rng.random((int(m), _N_MODE_UNIFORMS)))

    def sample(self, system: DualAxisSystem, m: int, seed: int) -> PlantSamples:
        """``m`` machines drawn from this set around ``system``, from ``seed``."""
        f = self.draw(m, seed)
        self.check_nominal(system)
        return PlantSamples(self, tuple(perturbed(system, row) for row in f), f, int(seed))


@dataclass(frozen=True)
class PlantSamples:
    """``M`` perturbed machines and the factors each was drawn with."""

    uncertainty: UncertaintySet
    systems: tuple[DualAxisSystem, ...]
    factors: np.ndarray  # (M, len(FACTOR_NAMES))
    seed: int

    def __len__(self) -> int:
        return len(self.systems)

    def factor_dict(self, i: int) -> dict[str, float]:
        """The named factors of sample ``i`` (NaN: that parameter is not varied)."""
        return {n: float(v) for n, v in zip(FACTOR_NAMES, self.factors[i], strict=True)}


def _scaled_plant(
    plant: Plant, gain: float, pole: float, mode_f: float = 1.0, mode_z: float = 1.0
) -> Plant:
    """``plant`` with its gain times ``gain`` and every pole times ``pole``; a plant with a
    structural mode: its rigid plant so, with the mode's frequency times ``mode_f`` and
    damping times ``mode_z`` (below 1)."""
    mode = getattr(plant, "mode", None)
    if mode is not None and plant.rigid is not None:
        rigid = _scaled_plant(plant.rigid, gain, pole)
        moved = replace(
            mode,
            frequency=mode.frequency * mode_f,
            damping=min(mode.damping * mode_z, MAX_MODE_DAMPING),
        )
        return rigid.with_mode(moved)
    mech = plant.mechanics
    if mech is not None:
        # K = kf / m, a = b / m: the force constant carries the gain, the damping the pole.
        scaled = Mechanics(
            mech.mass, mech.force_constant * gain, mech.damping * pole, mech.force_limit
        )
        return Plant(scaled.num, scaled.den, plant.name, plant.unit, scaled)
    # Monic denominator: its roots r -> pole * r scale the coefficient of s^(n-i) by pole^i.
    # The gain is the numerator's (K of K / (s (s + a))), independent of the poles.
    den = np.asarray(plant.den, float) * pole ** np.arange(len(plant.den))
    num = np.asarray(plant.num, float) * gain
    return Plant(tuple(num), tuple(den), plant.name, plant.unit)


def _scaled_friction(model: FrictionModel, coulomb: float, stribeck: float) -> FrictionModel:
    if not model.active or not hasattr(model, "coulomb"):
        return model
    fc = float(model.coulomb)
    static = getattr(model, "static", None)
    changes: dict[str, Any] = {"coulomb": float(fc * coulomb)}
    if static is not None:
        changes["static"] = float(fc * coulomb + (float(static) - fc) * stribeck)
    return replace(model, **changes)  # type: ignore[type-var]


#: The largest damping ratio a scaled mode takes (a factor range may reach past 1).
MAX_MODE_DAMPING = 0.99


def _mode_factors(f: np.ndarray, i: int, j: int) -> tuple[float, float]:
    # A factor row from before the mode columns existed leaves the modes nominal.
    return (float(f[i]), float(f[j])) if f.shape[0] > j else (1.0, 1.0)


def perturbed(system: DualAxisSystem, f: np.ndarray) -> DualAxisSystem:
    """``system`` moved by one row of factors (:data:`FACTOR_NAMES`)."""
    delay, res = f[8], f[9]
    ctx = system.element_context()

    def drive(d: Any) -> Any:
        changes: dict[str, Any] = {}
        if not math.isnan(delay):
            changes["delay"] = int(delay)
        if not math.isnan(res):
            changes["encoder_resolution"] = float(res)
        return replace(d, **changes) if changes else d

    return replace(
        system,
        plant_x=_scaled_plant(system.plant_x, f[0], f[2], *_mode_factors(f, 10, 12)),
        plant_y=_scaled_plant(system.plant_y, f[1], f[3], *_mode_factors(f, 11, 13)),
        friction_x=_scaled_friction(system.friction_x, f[4], f[6]),
        friction_y=_scaled_friction(system.friction_y, f[5], f[7]),
        drive_x=drive(system.drive_x),
        drive_y=drive(system.drive_y),
        # a model-based element keeps the nominal model: the controller does not know
        # the sampled machine
        elements=tuple(e.with_nominal(ctx) for e in system.elements),
        element_model=ctx if system.elements else system.element_model,
    )


#: The presets' sets. Common to all: gain +-10 % (amplifier gain and motor force constant
#: tolerances; no sourced range, FIELD-NOTES Part 2) and pole +-20 % (damping and moving
#: mass change with lubrication, temperature and payload; a = b / m and K ~ 1 / m move
#: together with mass, FIELD-NOTES Part 2), +-5 % between the axes (Y carries X: the axes
#: are not the same machine; an assumption).
_PLANT_ONLY = UncertaintySet(gain=0.10, pole=0.20, mismatch=0.05)
# Friction x0.5-x2 per axis: load changes Coulomb friction markedly (Lee et al., IJMTM
# 2015, in FIELD-NOTES Part 2) and THK's own rolling coefficient spans 0.002-0.003
# (x0.67-x1 of the preset's); the Stribeck excess likewise. Delay 0-2 samples around the
# nominal one (a faster drive, or one more period on a fieldbus or in the amplifier). The
# encoder stays the nominal 1 um: a machine's encoder is known.
_REALISTIC = replace(_PLANT_ONLY, coulomb=(0.5, 2.0), stribeck=(0.5, 2.0), delay=(0, 2))
_REALISTIC_FLEXIBLE = replace(_REALISTIC, mode_frequency=0.12, mode_damping=(0.5, 1.5))
PRESET_SETS: dict[str, UncertaintySet] = {
    "paper-xy-rigid": _REALISTIC,
    # paper-xy's modes as well: frequency +-12 % (a stiffness +-25 %, systune's example
    # range in FIELD-NOTES, moves sqrt(k) by +-12 %; the carriage position and the load
    # move a ball screw's axial mode too) and damping x0.5-x1.5 (systune's +-50 %).
    "paper-xy": _REALISTIC_FLEXIBLE,
    "paper-xy-flex": _REALISTIC_FLEXIBLE,
    # The idealisations have no friction and ideal drives: the plants alone vary.
    "paper-xy-ideal": _PLANT_ONLY,
    "watch-polisher-ideal": _PLANT_ONLY,
    "watch-polisher": _PLANT_ONLY,
}


def preset_uncertainty(platform: str | None) -> UncertaintySet:
    """The set of the preset ``platform``; a custom platform (``None``) gets the plant
    ranges only (:data:`PRESET_SETS`'s common part)."""
    if platform is None:
        return _PLANT_ONLY
    try:
        return PRESET_SETS[platform]
    except KeyError:
        raise DesignError(
            f"no uncertainty set for platform {platform!r}; choose one of "
            f"{', '.join(sorted(PRESET_SETS))} or give [uncertainty]"
        ) from None
