"""Evaluate one design end to end: simulate, measure, certify.

:func:`evaluate` and :func:`certify_design` are the engine behind ``dualaxis evaluate``
and ``dualaxis certify``; they return result objects (:class:`Evaluation`,
:class:`~dualaxis.stability.Certificate`) whose ``to_dict()`` is the JSON those
commands print.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.machine.design import Design
from dualaxis.references.scenarios import StepScenario
from dualaxis.simulation import SimulationResult, simulate, simulate_metrics
from dualaxis.simulation.metrics import Metrics, contour_stats, drive_effort, response_metrics
from dualaxis.stability import Certificate, certify, nominal_stable
from dualaxis.stability.margins import AxisMargins, axis_margins
from dualaxis.tuning.fitness import Specification, platform_specification
from dualaxis.tuning.screening import command_peaks

__all__ = ["Evaluation", "certify_design", "evaluate", "sample_time_check", "scenario_angles"]


def scenario_angles(scenario: Any, sample_time: float) -> np.ndarray | float:
    """The contour angle(s) a certificate must cover: one angle for a step, all sampled
    tangent angles for a trajectory (rad)."""
    if isinstance(scenario, StepScenario):
        return scenario.theta
    return scenario.sample(sample_time).theta


def certify_design(design: Design) -> Certificate:
    """The stability certificate of a design, over every angle its scenario visits, with
    the frozen-heading margins, the any-heading LMI proof of the loop as simulated and the
    drive limit's local certificate along the design's scenario (one simulation)."""
    theta = scenario_angles(design.scenario, design.system.sample_time)
    with np.errstate(all="ignore"):  # huge or unstable gains: the report says so, not numpy
        peaks = command_peaks(design.system, design.params_2d, [design.scenario])
        return certify(design.system, design.params_2d, theta, lmi=True, peaks=peaks)


@dataclass(frozen=True)
class Evaluation:
    """One design simulated on its scenario, measured and certified.

    Attributes
    ----------
    design : the evaluated design
    simulation : its time series (one candidate)
    metrics : step and Eq. 1 contour metrics (one candidate)
    certificate : the stability certificate over the scenario's angles
    true_contour_error : ``{"max", "rms", "iae"}`` of the nearest-point distance to the
        path (m, m, m s), for a trajectory with a path; else ``None``
    margins : per-axis margins of the loops as simulated
        (:func:`~dualaxis.stability.margins.axis_margins`), or ``None``
    """

    design: Design
    simulation: SimulationResult
    metrics: Metrics
    certificate: Certificate
    true_contour_error: dict[str, float] | None = None
    margins: AxisMargins | None = None

    # One design's figures as plain scalars: ``metrics`` and ``certificate`` keep the
    # batched layout (arrays of one candidate) that populations use.

    @property
    def contour_error(self) -> dict[str, float]:
        """Eq. 1 contour error of the run: ``{"max", "rms", "iae"}`` in m, m, m s."""
        return {k: float(np.asarray(v).reshape(-1)[0]) for k, v in self.metrics.contour.items()}

    @property
    def paper_certified(self) -> bool:
        """The paper's conditions ``g1, g2, g3 < 1`` hold (Eqs. 15-19)."""
        return bool(np.asarray(self.certificate.paper_certified).reshape(-1)[0])

    @property
    def loop_certified(self) -> bool:
        """The direct loop-gain certificate holds."""
        return bool(np.asarray(self.certificate.loop_certified).reshape(-1)[0])

    @property
    def nominal_stable(self) -> bool:
        """Both PID axis loops are stable without the compensator."""
        return bool(np.asarray(self.certificate.nominal_stable).reshape(-1)[0])

    def sample_time_check(self, factor: int = 10) -> dict:
        """:func:`sample_time_check` of this design on its scenario."""
        return sample_time_check(
            self.design.system,
            self.design.params,
            self.design.scenario,
            float(self.metrics.contour["max"][0]),
            _targets(self),
            factor,
        )

    def effort(self) -> dict:
        """Peak and RMS command (V), time saturated (s), peak velocity (m/s) and
        acceleration (m/s^2) per axis (:func:`~dualaxis.simulation.metrics.drive_effort`)."""
        limits = self.design.system.command_limits()
        return _effort_dict(drive_effort(self.simulation, limits))

    def to_dict(self) -> dict:
        """JSON-ready: platform, sample time, scenario, metrics, stability (and the true
        contour error where there is a path)."""
        system = self.design.system
        out = {
            "platform": {
                # num/den always; a plant given physically adds its mass, kf, damping
                **{
                    a: {"num": list(p.num), "den": list(p.den), **p.as_dict(), "unit": p.unit}
                    for a, p in (("x", system.plant_x), ("y", system.plant_y))
                },
                "preset": self.design.platform,
            },
            "sample_time": system.sample_time,
            "scenario": self.design.scenario.as_dict(),
            **self.metrics.to_dict(0),
            "stability": {**self.certificate.to_dict(0), "scope": certificate_scope(self)},
            "effort": self.effort(),
            "sample_time_check": self.sample_time_check(),
            "conditions": system.conditions(),
        }
        if self.true_contour_error is not None:
            out["true_contour_error"] = dict(self.true_contour_error)
        if self.margins is not None:
            out["margins"] = self.margins.to_dict(0)
        return out


def sample_time_check(
    system: Any,
    params: np.ndarray,
    scenario: Any,
    here: float,
    targets: tuple[float, float] | None = None,
    factor: int = 10,
) -> dict:
    """The design (gains, derivative filter, drives, friction) simulated at a ``factor``
    times finer sample time: its Eq. 1 contour error max (m) beside this run's ``here``
    and the relative change. A controller whose contour error moves by more than ~20 %
    was tuned to its discretisation, not to the machine. A one-sample delay stays one
    (shorter) sample."""
    from dataclasses import replace

    fine = replace(system, sample_time=system.sample_time / factor)
    with np.errstate(all="ignore"):
        m = simulate_metrics(fine, np.atleast_2d(params), scenario, targets)
    there = float(m.contour["max"][0])
    return {
        "factor": factor,
        "sample_time_s": fine.sample_time,
        "contour_error_max": there,
        "contour_error_max_here": here,
        "relative_change": (there - here) / here if here > 0 else None,
    }


def _targets(ev: Evaluation) -> tuple[float, float]:
    if isinstance(ev.design.scenario, StepScenario):
        return ev.design.scenario.targets
    ref = ev.simulation.reference
    return float(ref.x[-1]), float(ref.y[-1])


def _effort_dict(effort: dict) -> dict:
    return {axis: {k: float(v[0]) for k, v in vals.items()} for axis, vals in effort.items()}


def certificate_scope(ev: Evaluation) -> str:
    """What the small-gain certificate covers for this run, in one sentence.

    The certificate is about the *linear* loop (plants, PIDs, the compensator's gain
    bound); a saturated command, DAC and encoder quantisation, a computation delay (which
    the frozen verdict and the LMI of the loop as simulated do include), noise, friction and load disturbances are outside it (a load is an input, not part of
    the loop, but what it does to the contour error is not what the certificate bounds). The sentence says which of those acted in this run and for how
    long the command was saturated."""
    system = ev.design.system
    eff = ev.effort()
    outside = []
    sat = {a: eff[a]["saturated_time"] for a in ("x", "y") if eff[a]["saturated_time"] > 0}
    if sat:
        outside.append(
            "command saturated " + ", ".join(f"{a.upper()} {t:.4g} s" for a, t in sat.items())
        )
    ref = ev.simulation.reference
    for axis, drive, friction, load in (
        ("X", system.drive_x, system.friction_x, ref.load_x),
        ("Y", system.drive_y, system.friction_y, ref.load_y),
    ):
        parts = [
            name
            for name, on in (
                ("DAC quantisation", drive.dac_bits is not None),
                ("slew limit", drive.slew_rate is not None),
                ("one-sample delay (in frozen_* and lmi_*, not g1-g3)", drive.delay > 0),
                ("encoder quantisation", drive.encoder_resolution is not None),
                ("measurement noise", drive.noise_std > 0),
                (f"{friction.model} friction", friction.active),
                ("load disturbance", load is not None and bool(np.any(load != 0.0))),
            )
            if on
        ]
        if parts:
            outside.append(f"{axis}: {', '.join(parts)}")
    local = ""
    sat_eps = float(ev.certificate.saturation_eps[0])
    if not sat and math.isfinite(sat_eps):
        # The drive limit did not act; the local certificate says how far the state may
        # be pushed before it would (stability.saturation).
        local = (
            f"; the command limit: local certificate, no saturation inside the invariant "
            f"ellipsoid reaching |eps| {sat_eps:.3g} m"
        )
    # Each axis element states its own place (dualaxis.axis_elements.base.certificate_note).
    notes = local + "".join(f"; {el.certificate_note()}" for el in system.elements)
    if not outside:
        return "covers this run: the loop stayed linear (no saturation, ideal drives)" + notes
    return "linear loop only; outside it in this run: " + "; ".join(outside) + notes


def _require_nominal(design: Design, certificate: Certificate) -> None:
    """Refuse a design whose axis loops are unstable, saying whether the sample time is
    the cause (the continuous-time loop with the same gains is stable)."""
    system = design.system
    bad = [
        (name, plant.name)
        for name, plant, ok in (
            ("x", system.plant_x, certificate.nominal_stable_x[0]),
            ("y", system.plant_y, certificate.nominal_stable_y[0]),
        )
        if not ok
    ]
    if bad:
        axes = ", ".join(f"{slot} ({label})" for slot, label in bad)
        h = system.sample_time
        hint = "a simulation of an unstable loop has no meaningful metrics"
        try:
            with np.errstate(all="ignore"):
                continuous = bool(np.all(nominal_stable(system, design.params_2d, "continuous")))
        except (DesignError, ArithmeticError, ValueError, np.linalg.LinAlgError):
            continuous = False
        if continuous:
            hint = (
                f"the same gains stabilise the continuous-time loop, so the sample time "
                f"{h:.3g} s is too long for them: sample faster"
            )
        raise DesignError(
            f"the PID gains do not stabilise the nominal loop of axis {axes} at a sample time of {h:.3g} s; {hint}"
        )


def _diverged(design: Design, certificate: Certificate) -> DesignError:
    """Why a simulation of nominally stable loops did not stay finite."""
    if design.system.compensator.active and not bool(certificate.certified[0]):
        lg = float(certificate.loop_gain[0])
        return DesignError(
            "the simulation diverged (non-finite positions): the compensator destabilises the "
            f"loop, and the design does not pass its stability certificate (loop gain {lg:.3g}, "
            "must be < 1); reduce the compensator's gains"
        )
    return DesignError(
        "the simulation diverged (non-finite positions) although the linear loop is stable: "
        "the values overflow double precision; check the gains, output limits and scenario sizes"
    )


def evaluate(design: Design) -> Evaluation:
    """Simulate ``design`` on its scenario (the compiled kernel wherever the compensator
    has a compiled update, else the numpy reference: :func:`dualaxis.simulation.simulate`,
    equal to rounding), measure it and certify it.

    Raises :class:`DesignError` if a nominal axis loop is unstable or the simulation
    diverges.
    """
    system = design.system
    certificate = certify_design(design)
    _require_nominal(design, certificate)
    with np.errstate(all="ignore"):
        result = simulate(system, design.params_2d, design.scenario)
    if not np.all(np.isfinite(result.x)) or not np.all(np.isfinite(result.y)):
        raise _diverged(design, certificate)
    if isinstance(design.scenario, StepScenario):
        targets = design.scenario.targets
    else:
        targets = (float(result.reference.x[-1]), float(result.reference.y[-1]))
    true_error = None
    path = getattr(design.scenario, "path", None)
    if path is not None:
        dist = path.distance(result.x[0], result.y[0])
        stats = contour_stats(result.t, dist)  # same definitions as the Eq. 1 statistics
        true_error = {k: float(stats[k]) for k in ("max", "rms", "iae")}
    band = design_specification(design).band(targets)
    metrics = response_metrics(result, targets, band)
    margins = axis_margins(system, design.params_2d)
    return Evaluation(design, result, metrics, certificate, true_error, margins)


def design_specification(design: Design) -> Specification:
    """The step specification a design is judged by: ``dualaxis tune``'s default, with the
    steady-state tolerance and least settling band of its ``[spec]`` or its platform
    preset (encoder counts on a realistic platform;
    :func:`~dualaxis.tuning.fitness.platform_specification`)."""
    from dualaxis.machine.platforms import get_platform

    counts, band = design.steady_state_counts, design.settling_band_counts
    if design.platform is not None:
        plat = get_platform(design.platform)
        counts = plat.steady_state_counts if counts is None else counts
        band = plat.settling_band_counts if band is None else band
    return platform_specification(Specification(), design.system, counts, band)
