"""Per-axis plant models: SISO LTI transfer functions and their exact ZOH discretisation.

Units are SI throughout: an axis maps a drive voltage (V) to a position (m or rad). Named
platforms (plants with their drives) are in :mod:`dualaxis.platforms`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import signal

from .errors import DesignError

__all__ = [
    "DiscretePlant",
    "Plant",
    "discretize",
]


def _coefficients(values, what: str) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError) as exc:
        raise DesignError(f"{what} must be a list of numbers, got {values!r}") from exc
    if arr.ndim != 1 or arr.size == 0:
        raise DesignError(f"{what} must be a non-empty list of numbers")
    if not np.all(np.isfinite(arr)):
        raise DesignError(f"{what} has a non-finite coefficient: {arr.tolist()}")
    nz = np.flatnonzero(arr)
    if nz.size == 0:
        raise DesignError(f"{what} is identically zero")
    return arr[nz[0] :].copy()


@dataclass(frozen=True)
class Plant:
    """A strictly proper SISO transfer function ``num(s)/den(s)`` for one axis.

    Parameters
    ----------
    num, den
        Polynomial coefficients in descending powers of ``s``. Leading zeros are
        dropped. The plant must be strictly proper (``deg num < deg den``) and all
        coefficients finite.
    name
        Label used in reports (for example ``"X"`` or ``"phi"``).
    unit
        Unit of the axis output, for labels only (``"m"`` or ``"rad"``).
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    name: str = "axis"
    unit: str = "m"

    def __post_init__(self) -> None:
        num = _coefficients(self.num, f"plant {self.name!r} numerator")
        den = _coefficients(self.den, f"plant {self.name!r} denominator")
        if num.size >= den.size:
            raise DesignError(
                f"plant {self.name!r} is not strictly proper: numerator degree {num.size - 1} "
                f">= denominator degree {den.size - 1}"
            )
        # Normalise to a monic denominator so that equal plants compare equal.
        lead = den[0]
        object.__setattr__(self, "num", tuple(float(v) for v in num / lead))
        object.__setattr__(self, "den", tuple(float(v) for v in den / lead))

    @property
    def order(self) -> int:
        """Number of states (degree of the denominator)."""
        return len(self.den) - 1

    @cached_property
    def poles(self) -> np.ndarray:
        """Open-loop poles (rad/s)."""
        return np.roots(self.den)

    def evaluate(self, s: np.ndarray) -> np.ndarray:
        """Frequency response ``G(s)`` at complex points ``s``."""
        s = np.asarray(s)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def as_dict(self) -> dict:
        return {"num": list(self.num), "den": list(self.den), "name": self.name}


@dataclass(frozen=True)
class DiscretePlant:
    """Exact zero-order-hold discretisation ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k]``.

    ``num_z``/``den_z`` hold the same discrete transfer function in descending
    powers of ``z`` (``den_z`` monic); ``D`` is zero because the plant is strictly
    proper and the hold adds no feedthrough.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    num_z: np.ndarray
    den_z: np.ndarray
    sample_time: float

    @property
    def order(self) -> int:
        return self.A.shape[0]


def discretize(plant: Plant, sample_time: float) -> DiscretePlant:
    """ZOH-discretise ``plant`` at ``sample_time`` seconds (exact for a piecewise-constant input)."""
    if not (
        isinstance(sample_time, int | float) and math.isfinite(sample_time) and sample_time > 0
    ):
        raise DesignError(
            f"sample_time must be a positive finite number of seconds, got {sample_time!r}"
        )
    A, B, C, D = signal.tf2ss(plant.num, plant.den)
    Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, B, C, D), sample_time, method="zoh")
    numz, denz = signal.ss2tf(Ad, Bd, Cd, Dd)
    numz = np.atleast_1d(np.squeeze(numz))
    # ss2tf returns a numerator padded to the denominator's length: strictly proper, so the
    # leading coefficient is (numerically) zero; drop it explicitly rather than by tolerance.
    numz = numz[1:] if numz.size == denz.size else numz
    return DiscretePlant(
        A=np.ascontiguousarray(Ad, dtype=float),
        B=np.ascontiguousarray(np.ravel(Bd), dtype=float),
        C=np.ascontiguousarray(np.ravel(Cd), dtype=float),
        num_z=np.asarray(numz, dtype=float),
        den_z=np.asarray(denz, dtype=float),
        sample_time=float(sample_time),
    )
