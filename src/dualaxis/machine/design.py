"""A design: the assembled machine, its parameter vector and the run it is judged on.

:class:`Design` is what :func:`dualaxis.load_design` returns and :func:`dualaxis.evaluate`
takes; :func:`check_drive_limits` refuses drives that cannot do what the run asks.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.machine.system import DualAxisSystem
from dualaxis.machine.uncertainty import UncertaintySet, preset_uncertainty
from dualaxis.references.paths import PathScenario
from dualaxis.references.scenarios import StepScenario, TrajectoryScenario

__all__ = ["LABEL_PATTERN", "Design", "check_drive_limits", "check_label", "default_label"]


@dataclass(frozen=True)
class Design:
    """One complete design: the system structure, its parameter vector and a scenario.

    A design is immutable; its ``with_*`` methods return a changed copy::

        d2 = d.with_gains(kp_x=5e4, kd_y=300.0)       # by parameter name (SI units)
        d3 = d.with_params(tuned.params)              # a whole parameter vector
        d4 = d.with_scenario(da.StepScenario(30.0, 1e-3, 2.0))

    ``system.param_names`` lists the names: ``kp_x, ki_x, kd_x, kp_y, ki_y, kd_y``
    (V/m, V/(m s), V s/m) and the compensator's own, prefixed ``c_``.
    """

    system: DualAxisSystem
    params: np.ndarray  # (P,)
    scenario: StepScenario | TrajectoryScenario | PathScenario
    platform: str | None = None  # preset name, if one was used
    #: What the design was tuned on (a tuner's record: tests, feed, objective, figures),
    #: the ``[tuned_on]`` table; ``None`` if not recorded. Informative only: nothing is
    #: simulated from it.
    tuned_on: dict | None = None
    #: How far the real machine may be from this model, the ``[uncertainty]`` table;
    #: ``None``: the platform's preset set (:meth:`uncertainty_set`).
    uncertainty: UncertaintySet | None = None
    #: The design's name in tables and result files (``dualaxis tune --label``, the
    #: top-level ``label`` key); ``None``: named after its file.
    label: str | None = None
    #: Margin limits a tune of this design must meet, the ``[margins]`` table
    #: (``max_ms``, ``max_mt``, ``max_ks``, ``min_gm``, ``min_pm``, ``min_disk_margin``;
    #: :class:`dualaxis.stability.margins.MarginLimits`); ``None``: none.
    margin_limits: dict | None = None
    #: The steady-state tolerance of its specification in encoder counts, the
    #: ``[spec] steady_state_counts`` key; ``None``: the platform's.
    steady_state_counts: float | None = None
    #: The least settling half-width of its specification in encoder counts, the
    #: ``[spec] settling_band_counts`` key; ``None``: the platform's.
    settling_band_counts: float | None = None

    def uncertainty_set(self) -> UncertaintySet:
        """The design's own ``[uncertainty]``, else its platform preset's set."""
        return (
            self.uncertainty if self.uncertainty is not None else preset_uncertainty(self.platform)
        )

    @property
    def params_2d(self) -> np.ndarray:
        """The parameters as a population of one, ``(1, P)``."""
        return self.params[None, :]

    def with_params(self, params: Any) -> Design:
        """This design with the whole parameter vector ``params (P,)`` replaced."""
        p = self.system.check_params(np.asarray(params, dtype=float))
        if p.shape[0] != 1:
            raise DesignError(f"with_params takes one design's {p.shape[1]} parameters")
        return replace(self, params=p[0].copy())

    def with_gains(self, **values: float) -> Design:
        """This design with the named parameters changed: ``with_gains(kp_x=5e4)``.

        Names are ``system.param_names``; an unknown name is refused with the list."""
        names = self.system.param_names
        params = np.array(self.params, dtype=float)
        for name, value in values.items():
            if name not in names:
                raise DesignError(f"unknown parameter {name!r}; this design has {', '.join(names)}")
            params[names.index(name)] = value
        return self.with_params(params)

    def with_scenario(self, scenario: StepScenario | TrajectoryScenario) -> Design:
        """This design judged on another scenario (drive limits checked against it)."""
        check_drive_limits(self.system, scenario)
        return replace(self, scenario=scenario)

    def with_system(self, system: DualAxisSystem) -> Design:
        """This design on another assembled machine with the same parameter layout."""
        if system.param_names != self.system.param_names:
            raise DesignError(
                "with_system needs the same parameter layout "
                f"({', '.join(self.system.param_names)}); got {', '.join(system.param_names)}"
            )
        check_drive_limits(system, self.scenario)
        return replace(self, system=system)


#: What a design's label may hold: it names files and table columns.
LABEL_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")


def check_label(label: Any, what: str = "label") -> str:
    """``label`` if it is a design label: 1 to 64 letters, digits, ``_ . + -``, starting
    with a letter or digit (it names files and table columns); else a
    :class:`DesignError` naming ``what``."""
    if not isinstance(label, str) or LABEL_PATTERN.fullmatch(label) is None:
        raise DesignError(
            f"{what} must be 1 to 64 letters, digits, '_', '.', '+' or '-' starting with a "
            f"letter or digit, got {label!r}"
        )
    return label


def default_label(folder: str) -> str:
    """The label of a design written to ``folder`` without one: the folder's name with
    what a label cannot hold replaced by ``_`` (``design`` if nothing is left)."""
    text = re.sub(r"[^A-Za-z0-9_.+-]+", "_", folder).strip("_.+-")[:64]
    return text if text else "design"


def check_drive_limits(system: DualAxisSystem, scenario: Any) -> None:
    """Refuse drives that cannot do what the run asks of them (a unit slip, as a rule).

    * An **encoder resolution larger than the commanded move** of an axis (a step's
      ``A cos(theta)``, ``A sin(theta)``): the controller would never see the move.
    * A **slew rate too low to take the command from 0 to its limit within the run**
      (``limit / slew_rate > duration``): the drive could never use its own range, which
      is what a slew rate typed in V/ms instead of V/s looks like. Refused rather than
      warned about: a design file has one outcome, a design or one clear error line.

    Trajectories (``arc``, ``points``) are checked for the slew rate only.
    """
    moves: tuple[float | None, float | None] = (None, None)
    if isinstance(scenario, StepScenario):
        moves = scenario.targets
    limits = system.command_limits()
    for axis, drive, move, limit, plant in (
        ("x", system.drive_x, moves[0], limits[0], system.plant_x),
        ("y", system.drive_y, moves[1], limits[1], system.plant_y),
    ):
        res = drive.encoder_resolution
        if res is not None and move is not None and move != 0 and res > abs(move):
            raise DesignError(
                f"drive.{axis}.encoder_resolution = {res:.3g} {plant.unit} is larger than "
                f"the {plant.name} move of {abs(move):.3g} {plant.unit} (the step of "
                f"{scenario.amplitude:.3g} along {scenario.angle_deg:g} deg): the encoder "
                "would not see it; use a finer encoder or a larger step"
            )
        rate = drive.slew_rate
        if rate is not None and math.isfinite(limit):
            needed = limit / rate
            if needed > scenario.duration:
                raise DesignError(
                    f"drive.{axis}.slew_rate = {rate:.3g} V/s needs {needed:.3g} s to take "
                    f"the command from 0 to its {limit:.3g} V limit, longer than the "
                    f"{scenario.duration:.3g} s run: give at least "
                    f"{limit / scenario.duration:.3g} V/s (a unit slip? '10 V/ms' is 1e4 V/s)"
                )
