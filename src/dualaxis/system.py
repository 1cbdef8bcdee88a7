"""The dual-axis closed loop as a structure, and the layout of its parameter vector.

A :class:`DualAxisSystem` fixes everything that is *not* tuned — the two plants, the
sample time, the PID forms/filters/limits and the compensator's structure. What is
tuned is a flat parameter vector (or a ``(B, P)`` population of them)::

    [kp_x, ki_x, kd_x, kp_y, ki_y, kd_y, *compensator parameters]

which is the paper's individual ``k_i = [k_PID, k_NN]`` (Section 3.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .compensators import Compensator, NoCompensator
from .compensators.base import parameter_rows
from .controllers import PIDStructure, check_gains
from .errors import DesignError
from .plants import DiscretePlant, Plant, discretize

__all__ = ["PID_PARAM_NAMES", "DualAxisSystem"]

PID_PARAM_NAMES = ("kp_x", "ki_x", "kd_x", "kp_y", "ki_y", "kd_y")


@dataclass(frozen=True)
class DualAxisSystem:
    """Two PID axis loops coupled through a cross-coupling compensator (Fig. 3).

    Parameters
    ----------
    plant_x, plant_y
        Axis plants (the x slot is the axis along ``cos(theta)``).
    sample_time
        Controller sample time ``h`` in s (default 1 ms, a 1 kHz drive).
    controller_x, controller_y
        Fixed PID structure per axis.
    compensator
        Structure of the compensator ``C_c``.
    """

    plant_x: Plant
    plant_y: Plant
    sample_time: float = 1e-3
    controller_x: PIDStructure = field(default_factory=PIDStructure)
    controller_y: PIDStructure = field(default_factory=PIDStructure)
    compensator: Compensator = field(default_factory=NoCompensator)

    def __post_init__(self) -> None:
        h = self.sample_time
        if isinstance(h, bool) or not isinstance(h, int | float) or not math.isfinite(h) or h <= 0:
            raise DesignError(f"sample_time must be a positive finite number of seconds, got {h!r}")

    @cached_property
    def discrete_x(self) -> DiscretePlant:
        return discretize(self.plant_x, self.sample_time)

    @cached_property
    def discrete_y(self) -> DiscretePlant:
        return discretize(self.plant_y, self.sample_time)

    @property
    def param_names(self) -> tuple[str, ...]:
        return PID_PARAM_NAMES + tuple(f"c_{n}" for n in self.compensator.param_names)

    @property
    def n_params(self) -> int:
        return 6 + self.compensator.n_params

    def check_params(self, params: np.ndarray) -> np.ndarray:
        """Validate a parameter vector or population; returns a ``(B, P)`` float array."""
        p = parameter_rows(params)
        if p.ndim != 2 or p.shape[1] != self.n_params:
            raise DesignError(
                f"parameters must have {self.n_params} columns ({', '.join(self.param_names)}), "
                f"got shape {p.shape}"
            )
        check_gains(p[:, 0:3], "X-axis PID gains")
        check_gains(p[:, 3:6], "Y-axis PID gains")
        self.compensator.check_params(p[:, 6:])
        return p

    def split(self, params: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(gains_x (B, 3), gains_y (B, 3), compensator (B, P_c))`` views of a population."""
        p = self.check_params(params)
        return p[:, 0:3], p[:, 3:6], p[:, 6:]

    def with_compensator(self, compensator: Compensator) -> DualAxisSystem:
        return DualAxisSystem(
            self.plant_x,
            self.plant_y,
            self.sample_time,
            self.controller_x,
            self.controller_y,
            compensator,
        )
