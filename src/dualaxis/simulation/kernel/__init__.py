"""Compiled batched simulation of the dual-axis loop (numba), and step metrics in one pass.

The fast path behind the tuner. It runs exactly the update order of the numpy reference
:func:`dualaxis.simulation.reference.simulate_reference`, with the same floating-point
expressions (the laws' sources are shared), so the two agree to rounding (the tests ask
for 1e-9 relative). The one deliberate difference is the neural compensator's ``tanh``,
computed by :func:`dualaxis.compensators.fast_tanh.fast_tanh` (within 3 ulp of numpy's)
so that it vectorises. Design, profile and measured figures: ``docs/performance.md``.

Files
-----
:mod:`.stages`        the fixed stages (sensor, errors/Eq. 1, PID, plant, series output)
:mod:`.metrics_pass`  the metrics stage and the assembly of :class:`~dualaxis.simulation.metrics.Metrics`
:mod:`.loop_template` the loop composing the stages, the template of :mod:`.build`
:mod:`.layout`        the block layout and modes shared by the template and this module
:mod:`.build`         one generated, disk-cached loop per compensator
this module           packing the arguments, launching, results

Entry points
------------
:func:`simulate_compiled`
    Full time series, a :class:`~dualaxis.simulation.SimulationResult` like the reference.
:func:`metrics_compiled`
    A metrics-only pass that stores no time series and returns the same
    :class:`~dualaxis.simulation.metrics.Metrics` as ``metrics.response_metrics(simulate_reference(...))``;
    with ``path=`` also the nearest-point contour error to that path over an evaluation
    window (:mod:`.path_stage`, ``Metrics.path``).

Every configuration the reference simulates is compiled: any strictly proper plant order
per axis (second-order axes take a scalar fast path), the three PID forms or any
setpoint weights, finite or infinite derivative filter, with or without output limit,
any compensator that provides :meth:`~dualaxis.compensators.Compensator.compiled`, on
steps or trajectories, with or without per-sample gain schedules.
"""

from __future__ import annotations

import math
import weakref
from typing import TYPE_CHECKING, Any

import numpy as np

from dualaxis.axis_elements import element_rows, reference_signals
from dualaxis.core.errors import DesignError
from dualaxis.machine.system import DualAxisSystem
from dualaxis.references.paths import Path, PathScenario
from dualaxis.references.paths.polyline import Polyline
from dualaxis.references.scenarios import Reference, StepScenario
from dualaxis.simulation.kernel.build import kernel_for
from dualaxis.simulation.kernel.element_pack import MAX_BLOCK_ELEMENTS, reuse_element_layout
from dualaxis.simulation.kernel.layout import LANES, MAX_BLOCK, METRICS, SERIES
from dualaxis.simulation.kernel.metrics_pass import N_RAW, kernel_targets, metrics_from_raw
from dualaxis.simulation.kernel.path_stage import (
    N_PATH,
    P_IAE,
    P_INT_D2,
    P_LOST,
    P_MAX,
    P_MAXABS,
    P_MIN,
    P_TMAX,
    trace,
)
from dualaxis.simulation.kernel.threads import get_threads, run_blocks, set_threads
from dualaxis.simulation.metrics import Metrics, PathContour
from dualaxis.simulation.reference import check_schedule
from dualaxis.simulation.result import SimulationResult

if TYPE_CHECKING:  # dualaxis.references.paths imports scipy.spatial: only where a path is traced
    from dualaxis.references.paths import Path
    from dualaxis.references.paths.polyline import Polyline

#: The chord tolerance of a traced path, m (``dualaxis.references.paths.polyline.TOLERANCE``).
TOLERANCE = 1e-9

__all__ = [
    "get_threads",
    "kernel_supports",
    "metrics_compiled",
    "path_contour",
    "path_contour_of",
    "path_window",
    "polyline_of",
    "set_threads",
    "simulate_compiled",
    "step_targets",
]


def kernel_supports(system: DualAxisSystem) -> bool:
    """Whether the compensator of ``system`` declares a compiled update (see
    :meth:`~dualaxis.compensators.Compensator.declares_compiled`)."""
    return type(system.compensator).declares_compiled()


def _candidates(args: tuple) -> int:
    """The number of candidates of packed arguments (the rows of the control group's gains)."""
    return int(args[1][0].shape[0])


def _f64(a: Any) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _trapezoid_weights(t: np.ndarray) -> np.ndarray:
    """Weights ``w`` with ``sum_k w_k f_k`` = the trapezoid rule on the grid ``t`` (s)."""
    dt = np.diff(t)
    w = np.zeros(t.size)
    w[:-1] += dt / 2.0
    w[1:] += dt / 2.0
    return w


#: The last layout of each recent (system, step) pair without a gain schedule: all
#: but the candidates' gains and compensator parameters stay the same from call to call
#: (a tuner evaluates one problem a few thousand times).
_PACKED: dict[tuple[int, int], tuple[Any, Any, tuple[Reference, Any, tuple]]] = {}


#: The scenarios whose layout a loop with axis elements reuses (immutable: frozen
#: dataclasses); the reference signals of the elements are then computed once.
_REUSED_WITH_ELEMENTS = (StepScenario, PathScenario)


def _pack(
    system: DualAxisSystem, params: Any, scenario: Any, scheduled_gains: Any = None
) -> tuple[Reference, Any, tuple]:
    """Validate and lay out the kernel arguments (float64 C arrays)."""
    if scheduled_gains is None and type(scenario) is StepScenario and not system.elements:
        got = _PACKED.get((id(system), id(scenario)))
        if got is not None and got[0] is system and got[1] is scenario:
            ref, kernel, args = got[2]
            gx, gy, pc = system.split(params)
            plant, control, reference, drives = args
            control = (
                _f64(np.hstack([gx, gy])),
                control[1],
                _f64(pc if pc.shape[1] else np.zeros((pc.shape[0], 1))),
                *control[3:],
            )
            return ref, kernel, (plant, control, reference, drives)
    if scheduled_gains is None and system.elements and type(scenario) in _REUSED_WITH_ELEMENTS:
        return reuse_element_layout(_PACKED, system, params, scenario, _pack_all)
        packed = _pack_all(system, params, scenario, None)
        if len(_PACKED) > 16:
            _PACKED.clear()
        _PACKED[(id(system), id(scenario))] = (system, scenario, packed)
        return packed
    return _pack_all(system, params, scenario, scheduled_gains)


def machine_arrays(system: DualAxisSystem, nk: int) -> tuple[tuple, tuple]:
    """One machine's plant and drive groups (see the loop template): the plants as the
    loop advances them (ZOH over the sample, or over a friction sub-step:
    :mod:`dualaxis.elements.mechanics`), output rows, friction settings and half rows;
    drive settings and ``nk`` samples of encoder noise per axis."""
    h = float(system.sample_time)
    px, py = mx, my = system.mechanics_x, system.mechanics_y
    plant = (
        _f64(px.A),
        _f64(px.B),
        _f64(system.discrete_x.C),
        _f64(py.A),
        _f64(py.B),
        _f64(system.discrete_y.C),
        _f64(np.stack([mx.settings(), my.settings()])),
        _f64(mx.half_row),
        _f64(my.half_row),
    )
    drives = (
        _f64(np.stack([system.drive_x.settings(h), system.drive_y.settings(h)])),
        _f64(np.stack([system.drive_x.noise(nk), system.drive_y.noise(nk)])),
    )
    return plant, drives


def stack_machines(machines: list[tuple[tuple, tuple]]) -> tuple[tuple, tuple]:
    """The plant and drive groups of several machines, stacked along a leading axis (the
    kernel's machine index); their shapes must agree (same plant orders)."""
    plant = tuple(_f64(np.stack([mc[0][i] for mc in machines])) for i in range(9))
    drives = tuple(_f64(np.stack([mc[1][i] for mc in machines])) for i in range(2))
    return plant, drives


def _pack_all(
    system: DualAxisSystem, params: Any, scenario: Any, scheduled_gains: Any = None
) -> tuple[Reference, Any, tuple]:
    """:func:`_pack` from scratch."""
    comp = system.compensator
    if not kernel_supports(system):
        raise DesignError(
            f"the compiled kernel does not implement compensator type "
            f"{type(comp).__name__!r} (its class declares no compiled update); "
            "use engine='numpy' (or 'auto')"
        )
    stage = comp.compiled()
    h = float(system.sample_time)
    gx, gy, pc = system.split(params)
    ref = scenario if isinstance(scenario, Reference) else scenario.sample(h)
    sched = check_schedule(scheduled_gains, ref.t.size)
    ctrl = np.empty((2, 4))
    for row, st in enumerate((system.controller_x, system.controller_y)):
        b, c = st.weights
        lim = math.inf if st.output_limit is None else float(st.output_limit)
        ctrl[row] = (b, c, st.filter_time, lim)
    theta = np.asarray(ref.theta, dtype=float)
    # The groups of the loop template's docstring (dualaxis.simulation.kernel.loop_template).
    plant, drives = stack_machines([machine_arrays(system, ref.t.size)])
    control = (
        _f64(np.hstack([gx, gy])),
        ctrl,
        _f64(pc if pc.shape[1] else np.zeros((pc.shape[0], 1))),
        _f64(stage.settings),
        np.float64(h),
        np.zeros((0, 6)) if sched is None else _f64(sched),
    )
    reference = (
        _f64(ref.t),
        _f64(ref.x),
        _f64(ref.y),
        _f64(np.sin(theta)),
        _f64(np.cos(theta)),
        _f64(_trapezoid_weights(ref.t)),
        _f64(ref.loads()),
        _f64(ref.curvature()),
    )
    if not system.elements:
        args = (plant, control, reference, drives)
        return ref, kernel_for(stage, comp.kind), args
    # The axis elements' arrays (dualaxis.simulation.kernel.element_chain).
    erows, esettings, cols, srng = element_rows(
        system.elements, system.split_elements(params), np.hstack([gx, gy]),
        system.element_context(),
    )  # fmt: skip
    layout = np.array([v for c, s_ in zip(cols, srng, strict=True) for v in (*c, *s_)], np.int64)
    control_el = (*control, _f64(erows), _f64(esettings), layout)
    reference_el = (*reference, reference_signals(ref.t, ref.x, ref.y, h))
    compiled = tuple(el.compiled() for el in system.elements)
    kinds = tuple(el.kind for el in system.elements)
    return (
        ref,
        kernel_for(stage, comp.kind, compiled, kinds),
        (plant, control_el, reference_el, drives),
    )


#: Smallest block worth a thread of its own. Waking a pool thread is cheap (~40 us), but
#: a call with two blocks lasts until the pool thread's block is done, and on a shared
#: machine that thread may share its CPU with another process. Measured on the paper's
#: neural problem (3,000 steps, medians of 40 calls) for 16 / 24 / 32 candidates:
#: - second CPU free: 1.65 / 1.79 / 2.07 ms in two blocks, 1.80 / 2.39 / 2.91 ms in one;
#: - one busy process: 3.03 / 3.35 / 3.89 ms in two blocks, 1.96 / 2.60 / 3.21 ms in one.
#: On another day's machine, one block won even when quiet. One block is kept for the
#: busy machine. (It was 8; CMA-ES's batches of 9-50 are the calls this decides.)
MIN_BLOCK = 24


def block_size(nb: int, threads: int, max_block: int = MAX_BLOCK) -> int:
    """Candidates per block: at most ``max_block`` (``MAX_BLOCK``), and as many blocks as a multiple of the
    thread count, so that the threads get about equal work (700 candidates on 2 threads:
    11 blocks of 60 and one of 40); a small batch is split over the threads down to
    ``MIN_BLOCK`` candidates a block (48 on 2 threads: 2 blocks of 24; 16 stay one block).
    Each block pays a fixed cost per sample (the stages' bookkeeping), which large blocks
    amortise; results do not depend on the block size. Blocks of more than ``LANES``
    candidates are a multiple of it (the last may be shorter) where that keeps the
    number of blocks, so that they need no padding (:data:`.layout.LANES`)."""
    n_blocks = max(1, -(-nb // max_block), min(threads, nb // MIN_BLOCK))
    if n_blocks >= threads:
        n_blocks = -(-n_blocks // threads) * threads
    size = max(1, -(-nb // n_blocks))
    whole = -(-size // LANES) * LANES
    # Whole vectors when that keeps the number of blocks (897 on 2 threads: 16 blocks of
    # 57 stay 57; rounded to 60 they would be 15, one thread's share short).
    return whole if size > LANES and -(-nb // whole) == n_blocks else size


#: No path: zero chords (the path stage is skipped; one compiled signature for all runs).
_NO_PATH = (np.zeros((0, 5)), np.zeros((2, 1)), np.zeros(3))


def _launch(
    kernel: Any,
    args: tuple,
    mode: int,
    targets: np.ndarray,
    out,
    raw,
    path_args: tuple = _NO_PATH,
    praw: np.ndarray | None = None,
    group: int | None = None,
) -> None:
    """Run the kernel over all blocks of candidates on the kernel's threads.

    A batch of one block runs in the calling thread: no hand-over at all (a
    one-candidate call costs ~0.1 ms). Larger batches are split into blocks that the
    calling thread and the pool threads pull one at a time (:mod:`.threads`). With
    ``group``, the rows are machines' groups of ``group`` rows each (the leading index
    of the plant and drive arrays); a block never straddles two groups.
    """
    nb = _candidates(args)
    group = nb if group is None else int(group)
    threads = get_threads()
    # One machine: blocks over the threads; several: each group's blocks as for one
    # thread (the groups give the threads their share).
    # A loop with axis elements (their arrays extend the control group) has a larger
    # fixed cost per sample and block: larger blocks (element_pack.MAX_BLOCK_ELEMENTS).
    limit = MAX_BLOCK_ELEMENTS if len(args[1]) > 6 else MAX_BLOCK
    bsize = block_size(group, threads if group == nb else 1, limit)
    n_blocks = (nb // group) * -(-group // bsize)
    bs, md = np.int64(bsize), np.int64(mode)
    pr = np.empty((1, N_PATH)) if praw is None else praw
    outputs = (out, raw, pr)
    gr = np.int64(group)

    def call(b0: int, b1: int) -> None:
        kernel(np.int64(b0), np.int64(b1), bs, gr, *args, path_args, md, targets, outputs)

    run_blocks(call, n_blocks, threads)


def simulate_compiled(
    system: DualAxisSystem, params: Any, scenario: Any, *, scheduled_gains: Any = None
) -> SimulationResult:
    """Compiled equivalent of :func:`~dualaxis.simulation.reference.simulate_reference`.

    Same arguments (including the optional ``(K+1, 6)`` ``scheduled_gains``) and the same
    :class:`~dualaxis.simulation.SimulationResult` with ``(B, K+1)`` series; agrees with
    the reference to rounding.
    """
    ref, kernel, args = _pack(system, params, scenario, scheduled_gains)
    nb, nk = _candidates(args), ref.t.size
    out = np.empty((8, nb, nk))
    _launch(kernel, args, SERIES, np.zeros(4), out, np.empty((1, N_RAW)))
    return SimulationResult(
        t=ref.t,
        reference=ref,
        x=out[0],
        y=out[1],
        e_x=out[2],
        e_y=out[3],
        contour_error=out[4],
        u_x=out[5],
        u_y=out[6],
        d=out[7],
    )


def metrics_targets(scenario: Any, targets: Any, path: Any, window: Any) -> tuple[float, float]:
    """The targets of the metrics pass: :func:`step_targets`, except that a path run
    without its own targets measures the step metrics against the origin (a path test's
    figures are the path's; a window needs a path)."""
    if path is None:
        if window is not None:
            raise DesignError("a path window needs a path")
        return step_targets(scenario, targets)
    if targets is None and not isinstance(scenario, StepScenario):
        return (0.0, 0.0)
    return step_targets(scenario, targets)


def step_targets(scenario: Any, targets: Any) -> tuple[float, float]:
    """The commanded final positions ``(x, y)`` (m): given, or a step scenario's own."""
    if targets is None:
        if isinstance(scenario, StepScenario):
            return scenario.targets
        raise DesignError(
            "metrics need the commanded final positions: pass targets=(x, y) in m "
            "for a scenario that is not a StepScenario"
        )
    try:
        tx, ty = (float(v) for v in targets)
    except (TypeError, ValueError):
        raise DesignError(f"targets must be two numbers (x, y) in m, got {targets!r}") from None
    if not (math.isfinite(tx) and math.isfinite(ty)):
        raise DesignError(f"targets must be finite, got {targets!r}")
    return tx, ty


_POLYLINES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def polyline_of(path: Path, tolerance: float = TOLERANCE) -> Polyline:
    """:meth:`Polyline.of` ``path``, kept while the path lives (a tuner evaluates the same
    path every generation; a circle of 50 mm radius takes ~10 ms to cut)."""

    if not isinstance(path, Path):
        raise DesignError(
            f"path must be a dualaxis.references.paths.Path (a PathScenario's .path), got {path!r}"
        )
    per_path = _POLYLINES.setdefault(path, {})
    key = float(tolerance)
    if key not in per_path:
        per_path[key] = Polyline.of(path, key)
    return per_path[key]


def path_window(window: Any, nk: int) -> np.ndarray:
    """The ``(K+1,)`` evaluation window (weights >= 0, default all 1)."""
    if window is None:
        return np.ones(nk)
    w = np.asarray(window, dtype=float)
    if w.shape != (nk,):
        raise DesignError(
            f"the path window must hold one weight per sample ({nk}), got shape {w.shape}"
        )
    if not (np.all(np.isfinite(w)) and np.all(w >= 0)):
        raise DesignError("the path window weights must be finite and non-negative")
    return w


def _nearest_chord(seg: np.ndarray, qx: float, qy: float) -> int:
    """The chord nearest to ``(qx, qy)``, by brute force (the first of equals)."""
    u = np.clip((qx - seg[:, 0]) * seg[:, 2] + (qy - seg[:, 1]) * seg[:, 3], 0.0, seg[:, 4])
    ex, ey = qx - seg[:, 0] - u * seg[:, 2], qy - seg[:, 1] - u * seg[:, 3]
    return int(np.argmin(ex * ex + ey * ey))


def _cap(seg: np.ndarray, step: float) -> int:
    """The most chords the search may move in one sample (see :mod:`.path_stage`): far
    more than ``step`` (m), the largest distance the reference moves in one."""
    return 64 + 8 * math.ceil(step / float(np.min(seg[:, 4])))


def _pack_path(poly: Polyline, ref: Reference, scenario: Any, h: float, w: np.ndarray) -> tuple:
    """The path stage's arguments: chords, ``(2, K+1)`` window and integration weights,
    ``[closed, cap, first chord]``. The first chord is the reference's at ``k = 0``: by
    its arc length for a :class:`~dualaxis.references.paths.PathScenario`, else the chord nearest
    to the first reference point."""
    seg = poly.chords()
    arc_length = getattr(scenario, "arc_length", None)
    if callable(arc_length):
        s = np.asarray(arc_length(h), float)
        i0 = int(poly.segment_at(s[:1])[0])
    else:
        i0 = _nearest_chord(seg, float(ref.x[0]), float(ref.y[0]))
    step = float(np.max(np.hypot(np.diff(ref.x), np.diff(ref.y)))) if ref.t.size > 1 else 0.0
    weights = np.stack([w, w * _trapezoid_weights(ref.t)])
    return (
        seg,
        _f64(weights),
        np.array([1.0 if poly.closed else 0.0, float(_cap(seg, step)), float(i0)]),
    )


def path_contour_of(
    path: Path,
    t: Any,
    x: Any,
    y: Any,
    window: Any = None,
    *,
    start_s: float | None = None,
    tolerance: float = TOLERANCE,
) -> tuple[PathContour, np.ndarray]:
    """The path stage alone on given positions (measured, or stored series): the
    :class:`~dualaxis.simulation.metrics.PathContour` of ``x, y`` (``(K,)`` or ``(B, K)``, m) at the
    times ``t`` (s) against ``path``, and the ``(B, K)`` signed distances (m).

    The same compiled search as the simulation's (:mod:`.path_stage`), starting from the
    chord of path arc length ``start_s`` (m), or else the chord nearest to the first
    point; its cap on the chords moved per sample follows the largest step of the
    positions themselves.
    """
    tt = _f64(np.asarray(t, float).reshape(-1))
    xs = _f64(np.atleast_2d(np.asarray(x, float)))
    ys = _f64(np.atleast_2d(np.asarray(y, float)))
    if xs.shape != ys.shape or xs.shape[1] != tt.size or tt.size < 2:
        raise DesignError("t, x and y must have one length (>= 2); x and y (K,) or (B, K)")
    poly = polyline_of(path, tolerance)
    seg = poly.chords()
    if start_s is None:
        i0 = _nearest_chord(seg, float(xs[0, 0]), float(ys[0, 0]))
    else:
        i0 = int(poly.segment_at(np.array([float(start_s)]))[0])
    w = path_window(window, tt.size)
    weights = _f64(np.stack([w, w * _trapezoid_weights(tt)]))
    with np.errstate(invalid="ignore"):
        jumps = np.hypot(np.diff(xs, axis=1), np.diff(ys, axis=1))
        step = float(np.max(np.where(np.isfinite(jumps), jumps, 0.0)))
    praw = np.full((xs.shape[0], N_PATH), np.nan)
    dist = np.empty(xs.shape)
    trace(
        seg, poly.closed, np.int64(_cap(seg, step)), np.int64(i0), tt, xs, ys, weights, praw, dist
    )
    return path_contour(praw, weights), dist


def path_contour(praw: np.ndarray, weights: np.ndarray) -> PathContour:
    """:class:`~dualaxis.simulation.metrics.PathContour` from the path stage's raw accumulators and
    the ``(2, K+1)`` window / integration weights."""
    total = float(np.sum(weights[1]))
    lost = praw[:, P_LOST] > 0.0
    maxabs = praw[:, P_MAXABS].copy()
    empty = ~np.isfinite(maxabs) & ~np.isnan(maxabs)  # no sample inside the window
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt(praw[:, P_INT_D2] / total) if total > 0 else np.full(lost.size, np.nan)
    out = {
        "max_abs": maxabs,
        "t_max_abs": praw[:, P_TMAX].copy(),
        "min": praw[:, P_MIN].copy(),
        "max": praw[:, P_MAX].copy(),
        "rms": rms,
        "iae": praw[:, P_IAE].copy(),
    }
    for v in out.values():
        v[lost | empty] = np.nan
    return PathContour(**out, lost=lost)


def metrics_compiled(
    system: DualAxisSystem,
    params: Any,
    scenario: Any,
    targets: tuple[float, float] | None = None,
    *,
    scheduled_gains: Any = None,
    path: Path | None = None,
    window: Any = None,
    tolerance: float = TOLERANCE,
    band: Any = None,
) -> Metrics:
    """Step and contour metrics of ``B`` candidates without storing the time series.

    Equivalent to ``metrics.response_metrics(simulate_reference(...), targets)`` — the same
    :class:`~dualaxis.simulation.metrics.Metrics` with the same definitions (10 %/90 % and 2 %-band
    exit times interpolated between samples, relative to the *commanded* target; NaN
    rise/settling/overshoot for an uncommanded axis; trapezoid integrals) — computed in
    the same pass as the simulation, with memory independent of the duration.

    Parameters
    ----------
    system, params, scenario, scheduled_gains
        As for :func:`simulate_compiled`.
    targets
        Commanded final positions ``(x, y)`` in m; defaults to ``scenario.targets`` for a
        :class:`~dualaxis.references.scenarios.StepScenario` (required otherwise, except with a
        ``path``: then ``(0, 0)``, no step metrics). An exact 0 marks an axis the move
        does not command.
    path
        A :class:`dualaxis.references.paths.Path` (a :class:`~dualaxis.references.paths.PathScenario`'s
        ``.path``, the geometry as run): also measure the nearest-point contour error of
        the true position to it, every sample, into ``Metrics.path``
        (:class:`~dualaxis.simulation.metrics.PathContour`; :mod:`.path_stage`).
    window
        With ``path``: ``(K+1,)`` weights of the samples (1 inside the evaluated part, 0
        outside: :meth:`~dualaxis.references.paths.PathScenario.window`); default all 1.
    tolerance
        With ``path``: the chord tolerance of its polyline, m (1 nm).
    band
        Half-width of the settling band, m: one number or ``(x, y)``; ``None``: 2 % of
        each target (:func:`dualaxis.simulation.metrics.axis_step_metrics`).
    """
    tgt = metrics_targets(scenario, targets, path, window)
    ref, kernel, args = _pack(system, params, scenario, scheduled_gains)
    nb = _candidates(args)
    raw = np.full((nb, N_RAW), np.nan)
    if path is None:
        _launch(kernel, args, METRICS, kernel_targets(tgt, band), np.empty((8, 1, 1)), raw)
        return metrics_from_raw(raw, ref.t, tgt)
    poly = polyline_of(path, tolerance)
    w = path_window(window, ref.t.size)
    path_args = _pack_path(poly, ref, scenario, float(system.sample_time), w)
    praw = np.full((nb, N_PATH), np.nan)
    _launch(
        kernel, args, METRICS, kernel_targets(tgt, band), np.empty((8, 1, 1)), raw, path_args, praw
    )
    m = metrics_from_raw(raw, ref.t, tgt)
    return m.with_path(path_contour(praw, path_args[1]))
