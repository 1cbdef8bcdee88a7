"""One entry point per result: :func:`simulate` (time series) and :func:`simulate_metrics`.

``engine="kernel"`` is the compiled loop (:mod:`dualaxis.simulation.kernel`),
``"numpy"`` the reference (:mod:`dualaxis.simulation.reference`), and ``"auto"``
(default) the kernel wherever the compensator has a compiled update, else the reference.
Both give the same results to rounding.
"""

from __future__ import annotations

from typing import Any

from ..errors import DesignError
from ..metrics import Metrics, response_metrics
from ..system import DualAxisSystem
from .kernel import kernel_supports, metrics_compiled, simulate_compiled, step_targets
from .reference import simulate_reference
from .result import SimulationResult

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
        ``(P,)`` or ``(B, P)`` parameter vectors (see :mod:`dualaxis.system`).
    scenario
        A step or trajectory scenario, or a sampled :class:`~dualaxis.scenarios.Reference`.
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
) -> Metrics:
    """Step and contour metrics of ``B`` candidates: the one-pass compiled metrics, or
    ``metrics.response_metrics`` of the reference simulation (``engine="numpy"``, or ``"auto"``
    where the kernel does not apply). ``targets`` are the commanded final positions (m),
    by default the step scenario's."""
    if resolve_engine(system, engine) == "kernel":
        return metrics_compiled(system, params, scenario, targets, scheduled_gains=scheduled_gains)
    result = simulate_reference(system, params, scenario, scheduled_gains=scheduled_gains)
    return response_metrics(result, step_targets(scenario, targets))
