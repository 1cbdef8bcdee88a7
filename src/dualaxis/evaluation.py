"""Evaluate one design end to end: simulate, measure, certify — the engine behind
``dualaxis evaluate`` and ``dualaxis certify``.
"""

from __future__ import annotations

import numpy as np

from .errors import DesignError
from .io.design import Design
from .metrics import contour_stats
from .metrics import evaluate as evaluate_metrics
from .scenarios import StepScenario
from .simulation import simulate
from .stability import certify
from .system import DualAxisSystem

__all__ = ["certify_design", "evaluate_design", "scenario_angles"]


def scenario_angles(scenario, sample_time: float) -> np.ndarray | float:
    """The contour angle(s) a certificate must cover: one angle for a step, all sampled
    tangent angles for a trajectory (rad)."""
    if isinstance(scenario, StepScenario):
        return scenario.theta
    return scenario.sample(sample_time).theta


def certify_design(design: Design) -> dict:
    """The stability report of a design as a JSON-ready dict."""
    theta = scenario_angles(design.scenario, design.system.sample_time)
    with np.errstate(all="ignore"):  # huge or unstable gains: the report says so, not numpy
        cert = certify(design.system, design.params_2d, theta)
    return cert.to_dict(0)


def _require_nominal(system: DualAxisSystem, stability: dict) -> None:
    bad = [
        (name, plant.name)
        for name, plant in (("x", system.plant_x), ("y", system.plant_y))
        if not stability[f"nominal_stable_{name}"]
    ]
    if bad:
        axes = ", ".join(f"{slot} ({label})" for slot, label in bad)
        raise DesignError(
            f"the PID gains do not stabilise the nominal loop of axis {axes}; "
            "a simulation of an unstable loop has no meaningful metrics"
        )


def evaluate_design(design: Design) -> dict:
    """Simulate ``design`` on its scenario and return metrics and certificate (JSON-ready).

    Raises :class:`DesignError` if a nominal axis loop is unstable.
    """
    system = design.system
    stability = certify_design(design)
    _require_nominal(system, stability)
    with np.errstate(all="ignore"):
        result = simulate(system, design.params_2d, design.scenario)
    if not np.all(np.isfinite(result.x)) or not np.all(np.isfinite(result.y)):
        raise DesignError("the simulation diverged (non-finite positions); check gains and limits")
    if isinstance(design.scenario, StepScenario):
        targets = design.scenario.targets
    else:
        targets = (float(result.reference.x[-1]), float(result.reference.y[-1]))
    metrics = evaluate_metrics(result, targets).to_dict(0)
    out = {
        "platform": {
            "x": {**system.plant_x.as_dict(), "unit": system.plant_x.unit},
            "y": {**system.plant_y.as_dict(), "unit": system.plant_y.unit},
            "preset": design.platform,
        },
        "sample_time": system.sample_time,
        "scenario": design.scenario.as_dict(),
        **metrics,
        "stability": stability,
    }
    path = getattr(design.scenario, "path", None)
    if path is not None:
        dist = path.distance(result.x[0], result.y[0])
        stats = contour_stats(result.t, dist)  # same definitions as the Eq. 1 statistics
        out["true_contour_error"] = {k: float(stats[k]) for k in ("max", "rms", "iae")}
    return out
