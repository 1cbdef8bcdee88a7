"""One entry point per result: :func:`simulate` (time series) and :func:`simulate_metrics`.

``engine="kernel"`` is the compiled loop (:mod:`dualaxis.simulation.kernel`),
``"numpy"`` the reference (:mod:`dualaxis.simulation.reference`), and ``"auto"``
(default) the kernel wherever the compensator has a compiled update, else the reference.
Both give the same results to rounding.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.machine.system import DualAxisSystem
from dualaxis.references.scenarios import StepScenario
from dualaxis.simulation.kernel import (
    kernel_supports,
    metrics_compiled,
    path_window,
    simulate_compiled,
    step_targets,
)
from dualaxis.simulation.metrics import Metrics, path_contour_stats, response_metrics
from dualaxis.simulation.reference import simulate_reference
from dualaxis.simulation.result import SimulationResult

__all__ = ["ENGINES", "resolve_engine", "simulate", "simulate_metrics"]

ENGINES = ("auto", "kernel", "numpy")


def resolve_engine(system: DualAxisSystem, engine: str) -> str:
    """``"kernel"`` or ``"numpy"`` for ``engine`` (one of :data:`ENGINES`)."""
    if engine not in ENGINES:
        raise DesignError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if engine == "auto":
        return "kernel" if kernel_supports(system) else "numpy"
    return engine


def simulate(
    system: DualAxisSystem,
    params: Any,
    scenario: Any,
    *,
    engine: str = "auto",
    scheduled_gains: Any = None,
) -> SimulationResult:
    """Simulate ``B`` candidates (rows of ``params``) of ``system`` on ``scenario``.

    Parameters
    ----------
    system
        Plants, sample time (s), PID structures and compensator structure.
    params
        ``(P,)`` or ``(B, P)`` parameter vectors (see :mod:`dualaxis.machine.system`).
    scenario
        A step or trajectory scenario, or a sampled :class:`~dualaxis.references.scenarios.Reference`.
    engine
        ``"auto"`` (default), ``"kernel"`` or ``"numpy"``.
    scheduled_gains
        Optional ``(K+1, 6)`` PID gains per sample (gain scheduling).
    """
    if resolve_engine(system, engine) == "kernel":
        return simulate_compiled(system, params, scenario, scheduled_gains=scheduled_gains)
    return simulate_reference(system, params, scenario, scheduled_gains=scheduled_gains)


def simulate_metrics(
    system: DualAxisSystem,
    params: Any,
    scenario: Any,
    targets: tuple[float, float] | None = None,
    *,
    engine: str = "auto",
    scheduled_gains: Any = None,
    path: Any = None,
    window: Any = None,
    band: Any = None,
) -> Metrics:
    """Step and contour metrics of ``B`` candidates: the one-pass compiled metrics, or
    ``metrics.response_metrics`` of the reference simulation (``engine="numpy"``, or ``"auto"``
    where the kernel does not apply). ``targets`` are the commanded final positions (m),
    by default the step scenario's.

    With ``path`` (a :class:`dualaxis.references.paths.Path`, for example a
    :class:`~dualaxis.references.paths.PathScenario`'s ``.path``) the metrics also hold
    ``Metrics.path`` (:class:`~dualaxis.simulation.metrics.PathContour`): the nearest-point contour
    error of the true position to it, over the samples weighted by ``window`` (``(K+1,)``,
    1 inside the evaluated part and 0 outside, default all 1; see
    :meth:`~dualaxis.references.paths.PathScenario.window`). The kernel computes it in the same pass
    from a 1 nm polyline of the path with a local search (exact to 1 nm while the nearest
    point moves continuously: :mod:`dualaxis.simulation.kernel.path_stage`); the numpy
    engine from the stored positions with :meth:`dualaxis.references.paths.Path.signed_distance`
    (the global nearest point). Without ``targets`` a path run has no step metrics
    (targets ``(0, 0)``) unless the scenario is a step. ``band``: the settling band's
    half-width, m (one number or ``(x, y)``; ``None``: 2 % of each target).
    """
    if resolve_engine(system, engine) == "kernel":
        return metrics_compiled(
            system,
            params,
            scenario,
            targets,
            scheduled_gains=scheduled_gains,
            path=path,
            window=window,
            band=band,
        )
    result = simulate_reference(system, params, scenario, scheduled_gains=scheduled_gains)
    if path is None:
        if window is not None:
            raise DesignError("a path window needs a path")
        return response_metrics(result, step_targets(scenario, targets), band)
    if targets is None and not isinstance(scenario, StepScenario):
        targets = (0.0, 0.0)
    m = response_metrics(result, step_targets(scenario, targets), band)
    w = path_window(window, result.t.size)
    if not hasattr(path, "signed_distance"):
        raise DesignError(f"path must be a dualaxis.references.paths.Path, got {path!r}")
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(result.x) & np.isfinite(result.y)
        signed = np.full(result.x.shape, np.nan)
        signed[ok] = path.signed_distance(result.x[ok], result.y[ok])
    return m.with_path(path_contour_stats(result.t, signed, w))
