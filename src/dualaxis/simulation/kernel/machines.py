"""B candidates on M machines in one kernel call: the batched multi-plant evaluation.

The kernel's rows are laid out machine-major: ``M`` groups of the same ``B`` candidates,
group ``m`` simulated on machine ``m`` (its plants, friction, drives: the leading index
of the kernel's plant and drive arrays; see :mod:`.loop_template`). Every candidate meets
the same ``M`` machines (common random numbers: the differences between candidates are
not drowned in the differences between their samples), and one call fills both CPUs
however small ``B`` is. Each result is the same bits as the single-machine kernel's
run of that candidate on that machine: a block holds one machine, and candidates do not
interact.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.machine.system import DualAxisSystem
from dualaxis.references.paths import Path
from dualaxis.simulation.kernel import (
    TOLERANCE,
    _launch,
    _pack,
    _pack_path,
    machine_arrays,
    metrics_targets,
    path_contour,
    path_window,
    polyline_of,
    stack_machines,
)
from dualaxis.simulation.kernel.layout import METRICS
from dualaxis.simulation.kernel.metrics_pass import N_RAW, kernel_targets, metrics_from_raw
from dualaxis.simulation.kernel.path_stage import N_PATH
from dualaxis.simulation.metrics import Metrics

__all__ = ["metrics_on_machines"]


def _structure(system: DualAxisSystem) -> tuple:
    """What every machine of one call must share: all but the plant and drive arrays."""
    comp = system.compensator
    return (
        type(comp),
        comp.compiled().settings.tobytes(),
        system.param_names,
        float(system.sample_time),
        system.controller_x,
        system.controller_y,
        system.plant_x.order,
        system.plant_y.order,
        system.friction_x.active,
        system.friction_y.active,
        tuple(e.kind for e in system.elements),
    )


def metrics_on_machines(
    systems: Sequence[DualAxisSystem],
    params: Any,
    scenario: Any,
    targets: tuple[float, float] | None = None,
    *,
    path: Path | None = None,
    window: Any = None,
    tolerance: float = TOLERANCE,
    band: Any = None,
) -> list[Metrics]:
    """The metrics of ``B`` candidates on each of ``M`` machines, in one kernel call.

    Parameters
    ----------
    systems
        ``M`` machines of one structure (compensator, controllers, sample time, plant
        orders, which axes have friction); their plants, friction and drives may differ
        (an :class:`~dualaxis.machine.uncertainty.UncertaintySet`'s samples).
    params, scenario, targets, path, window, tolerance, band
        As for :func:`dualaxis.simulation.kernel.metrics_compiled`.

    Returns
    -------
    list of Metrics
        ``M`` entries, entry ``m`` the ``B`` candidates' metrics on machine ``m``.
    """
    machines = list(systems)
    if not machines:
        raise DesignError("metrics_on_machines needs at least one machine")
    first = _structure(machines[0])
    for i, s in enumerate(machines[1:], start=1):
        if _structure(s) != first:
            raise DesignError(
                f"machine {i} differs from machine 0 in more than its plants, friction and "
                "drives (compensator, controllers, sample time, plant order or friction)"
            )
    tgt = metrics_targets(scenario, targets, path, window)
    ref, kernel, (_, control, reference, _) = _pack(machines[0], params, scenario)
    nb, m = control[0].shape[0], len(machines)
    plant, drives = stack_machines([machine_arrays(s, ref.t.size) for s in machines])
    # Every per-candidate row repeats once per machine: the gains, the compensator's
    # parameters and, with axis elements, their rows (designed on the nominal model:
    # DualAxisSystem.element_model, so machine 0's rows are every machine's).
    tiled = (np.tile(control[0], (m, 1)), control[1], np.tile(control[2], (m, 1)), *control[3:])
    if len(control) > 6:
        tiled = (*tiled[:6], np.ascontiguousarray(np.tile(control[6], (m, 1))), *tiled[7:])
    args = (plant, tiled, reference, drives)
    raw = np.full((m * nb, N_RAW), np.nan)
    dummy = np.empty((8, 1, 1))
    if path is None:
        _launch(kernel, args, METRICS, kernel_targets(tgt, band), dummy, raw, group=nb)
        return [metrics_from_raw(raw[i * nb : (i + 1) * nb], ref.t, tgt) for i in range(m)]
    poly = polyline_of(path, tolerance)
    w = path_window(window, ref.t.size)
    path_args = _pack_path(poly, ref, scenario, float(machines[0].sample_time), w)
    praw = np.full((m * nb, N_PATH), np.nan)
    _launch(kernel, args, METRICS, kernel_targets(tgt, band), dummy, raw, path_args, praw, group=nb)
    out = []
    for i in range(m):
        rows = slice(i * nb, (i + 1) * nb)
        met = metrics_from_raw(raw[rows], ref.t, tgt)
        out.append(met.with_path(path_contour(praw[rows], path_args[1])))
    return out
