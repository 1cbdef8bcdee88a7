"""Template of the compiled loop: stages composed per sample, blocks of candidates in turn.

This file is a *template*, not a module of the package: :mod:`.build` writes a copy of
it per compensator kind (into the kernel cache directory), binds ``compensator_init`` /
``compensator_update`` as that copy's globals and calls the copy's :func:`kernel`. The
names bound here (the ``none`` compensator's) only make the file importable on its own.

Why a copy instead of passing the compensator's update as an argument: numba types a
jitted function passed as an argument by its *dispatcher object* (the type is the
``Dispatcher`` instance, whose mangled name carries its address), so the loop would be
compiled anew per function object, and an on-disk cache entry keyed by an object of one
process is never found by the next (numba issue #6251, "Cannot cache functions with
callable arguments", and PR #6373, which makes such functions cacheable but with a
separate cache entry per function argument; a ``FunctionType`` argument instead avoids
the re-specialisation but cannot be inlined, numba issue #6972, "Wrapper or type to
avoid inlining"). A global of the copy is a compile-time constant: inlined and cached.
numba's cache does not see edits of functions defined in other files ("Cache
invalidation fails to recognize changes in functions defined in a different file",
numba's ``jit`` docs, *Cache notes*), so :mod:`.build` names each copy after a digest of
every source its compiled loop depends on.

Each sample ``k``: reference -> sensor (encoder, noise) -> errors and Eq. 1 ->
compensator -> two PIDs with the Eq. 3 feed-forward -> actuator (DAC, slew limit, delay)
(:func:`_controls`) -> output (time series, or metrics accumulated in the pass, with the
optional path stage of :mod:`.path_stage`) -> plant (exact ZOH of the command less the
load, or friction sub-steps) (:func:`_plants`). Exactly the update order of
:func:`dualaxis.simulation.reference.simulate_reference`, with the same floating-point
expressions, so the two agree to rounding.

Arguments travel in named groups (tuples, unpacked where used; numba passes a tuple of
arrays as a struct, so grouping costs nothing: ``docs/performance.md``):

``plant``      ``(ax, bx, cx, ay, by, cy, mech, vx, vy)``: the ZOH plants (per sample, or
               per friction sub-step), output rows, friction settings and half rows
``control``    ``(gains, ctrl, pc, csettings, h, gain_sched)``: per-candidate gains and
               compensator parameters, PID structures, sample time, gain schedule
``reference``  ``(t, rx, ry, sn, cs, tw, loads, kk)``: the sampled reference, its
               trapezoid weights, the load disturbances and the path's curvature
``drives``     ``(drive, noise)``: drive settings and encoder noise per axis
``path``       ``(pseg, pwin, pset)``: the path stage's chords, weights and settings
``outputs``    ``(out, raw, praw)``: series, raw metrics, raw path figures
"""

# Each group is unpacked whole wherever it is used, so that a group's layout reads the
# same everywhere (numba drops the unused names): hence RUF059 is off in this file.
# ruff: noqa: RUF059

import math

import numpy as np
from numba import njit

from dualaxis.compensators.none import NoCompensator
from dualaxis.simulation.kernel.layout import LANES, METRICS
from dualaxis.simulation.kernel.metrics_pass import metrics_finish, metrics_init, metrics_step
from dualaxis.simulation.kernel.path_stage import path_finish, path_init, path_step
from dualaxis.simulation.kernel.stages import (
    actuate,
    errors,
    measure,
    pid_axis,
    plant_update,
    plant_update_friction,
    record_series,
    sense,
)

_DEFAULT = NoCompensator().compiled()
compensator_init = _DEFAULT.init  # rebound by build.py in each generated copy
compensator_update = _DEFAULT.update  # rebound by build.py in each generated copy

#: The time loops' compilation: numba's ``_nrt=False`` (no reference counting; see
#: :func:`_time_loop`), an option numba's type stubs do not list.
_without_refcounts = njit(cache=True, fastmath=False, error_model="numpy", _nrt=False)  # type: ignore[call-overload]
#: The per-sample halves shared by both time loops: inlined at numba's IR level.
_inline = njit(cache=True, inline="always", fastmath=False, error_model="numpy")


@njit(cache=True, fastmath=False, error_model="numpy")
def block(i0, i1, m, plant, control, reference, drives, path, mode, targets, outputs):
    """Simulate candidates ``i0 .. i1-1`` together: time outside, candidates inside.

    A single candidate's sample is one long dependency chain (measure, errors,
    compensator, PID, plant) that leaves the CPU mostly idle. Advancing a block of
    independent candidates per sample lets their chains overlap, and short passes over
    unit-stride rows of block-local arrays let LLVM vectorise several of them.

    Writes the series (mode ``SERIES``) into ``out[:, i, :]`` or the raw metrics (mode
    ``METRICS``) into ``raw[i, :]``, and with a path (``pseg``: the chords of
    :mod:`.path_stage`, ``pwin``: window and integration weights per sample, ``pset``:
    ``[closed, cap, first chord]``; none: zero chords) the raw path figures into
    ``praw[i, :]``. The groups are those of the module's docstring; the plant and
    drive arrays hold one machine per leading index, and the block simulates machine
    ``m`` (all of a block's candidates run on one machine).

    The block-local arrays have ``n`` columns: ``i1 - i0``, or that padded to a multiple
    of ``LANES`` where it pays; the columns past the block's candidates repeat its last
    one and are not written out. Candidates do not interact, so the results are the same
    bits whatever the padding (or the block size).
    """
    ax, bx, cx, ay, by, cy, mech, vx, vy = plant
    ax, bx, cx, ay, by, cy, mech, vx, vy = (
        ax[m], bx[m], cx[m], ay[m], by[m], cy[m], mech[m], vx[m], vy[m]
    )  # fmt: skip
    gains, ctrl, pc, csettings, h, gain_sched = control
    t, rx, ry, sn, cs, tw, loads, kk = reference
    drive, noise = drives
    drive, noise = drive[m], noise[m]
    pseg, pwin, pset = path
    out, raw, praw = outputs
    n_out = i1 - i0
    rem = n_out % LANES
    n = n_out + LANES - rem if n_out > LANES and rem >= 2 else n_out
    nk = t.size
    tx, ty = targets[0], targets[1]
    band_x, band_y = targets[2], targets[3]  # settling bands, fractions of tx, ty
    metrics = mode == METRICS
    do_x = metrics and tx != 0.0 and math.isfinite(tx)
    do_y = metrics and ty != 0.0 and math.isfinite(ty)
    # Per-sample gains shared by all candidates (gain scheduling), else per candidate.
    scheduled = gain_sched.shape[0] > 0
    # The path stage (metrics pass only): zero chords, none.
    tracing = metrics and pseg.shape[0] > 0
    closed = pset[0] > 0.0
    cap = int(pset[1])

    # Block-local copies, one row per quantity and one column per candidate. The shared
    # inputs are copied too: while the time loops counted references, the counts of
    # arrays that both threads touch bounced a cache line between the cores at every
    # sample (kept: the copies cost nothing measurable).
    ax, bx, cx, ay, by, cy, ctrl = (
        ax.copy(),
        bx.copy(),
        cx.copy(),
        ay.copy(),
        by.copy(),
        cy.copy(),
        ctrl.copy(),
    )
    ctrl_x, ctrl_y = ctrl[0].copy(), ctrl[1].copy()
    gk = np.empty((6, n))
    for j in range(n):
        for c in range(6):
            gk[c, j] = gains[i0 + min(j, n_out - 1), c]
    npc = pc.shape[1]
    cp = np.empty((npc, n))
    for j in range(n):
        for c in range(npc):
            cp[c, j] = pc[i0 + min(j, n_out - 1), c]
    sx = np.zeros((ax.shape[0], n))
    sy = np.zeros((ay.shape[0], n))
    tmp = np.zeros(max(ax.shape[0], ay.shape[0]))
    pst_x = np.zeros((3, n))
    pst_y = np.zeros((3, n))
    yx, yy, ex, ey = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    eps, d, ux, uy = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    dx, dy = np.zeros(n), np.zeros(n)  # the compensator's corrections of the commands, V
    ws = compensator_init(cp, csettings, n)
    ma, acc = metrics_init(n)
    pidx, pacc = path_init(n, int(pset[2]))
    # The drives (see dualaxis.elements.drive): with an ideal sensor the controller sees the true
    # positions, with an ideal actuator the plant gets the command; the arrays are then
    # shared and the stages skipped, so an ideal drive costs nothing.
    drive_x, drive_y = drive[0].copy(), drive[1].copy()
    sensing = drive_x[4] > 0.0 or drive_y[4] > 0.0
    for k in range(nk):
        if noise[0, k] != 0.0 or noise[1, k] != 0.0:
            sensing = True
            break
    # Typed bool from its first definition: starting from the constant False made numba
    # compile the time loops twice (for Literal[bool](False) and for bool), ~40 % of a
    # fresh machine's compile time.
    acting = drive[0, 0] > 0.0 or drive[1, 0] > 0.0
    for a in range(2):
        dr = drive[a]
        if dr[1] > -np.inf or dr[2] < np.inf or dr[3] < np.inf or dr[5] > 0:
            acting = True
    mx = np.zeros(n) if sensing else yx
    my = np.zeros(n) if sensing else yy
    tex = np.zeros(n) if sensing else ex
    tey = np.zeros(n) if sensing else ey
    teps = np.zeros(n) if sensing else eps
    in_x = np.zeros(n) if acting else ux
    in_y = np.zeros(n) if acting else uy
    prev_x, prev_y, held_x, held_y = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    held2_x, held2_y = np.zeros(n), np.zeros(n)  # the second sample of a 2-sample delay
    # Friction (see dualaxis.elements.mechanics): sub-steps and a bristle state per axis.
    mech_x, mech_y = mech[0].copy(), mech[1].copy()
    vx, vy = vx.copy(), vy.copy()
    fric_x, fric_y = mech_x[0] > 0.0, mech_y[0] > 0.0
    zx, zy = np.zeros(n), np.zeros(n)
    fpx, fpy = np.zeros(n), np.zeros(n)  # friction force of the last sub-step, V

    # The block's state, grouped as the per-sample halves use it.
    ref = (t, rx, ry, sn, cs, loads, kk)
    ctl = (h, scheduled, gk, gain_sched, ctrl_x, ctrl_y, cp, csettings, ws, pst_x, pst_y)
    sig = (yx, yy, ex, ey, eps, d, ux, uy, mx, my, tex, tey, teps, in_x, in_y, dx, dy)
    drv = (
        sensing,
        acting,
        noise,
        drive_x,
        drive_y,
        prev_x,
        prev_y,
        held_x,
        held_y,
        held2_x,
        held2_y,
    )
    pl = (ax, bx, cx, ay, by, cy, sx, sy, tmp, fric_x, fric_y)
    fr = (mech_x, mech_y, vx, vy, zx, zy, fpx, fpy)
    met = (ma, acc, tw, tx, ty, do_x, do_y, band_x, band_y)
    # The time loops are compiled without numba's reference counting (``_nrt=False``):
    # every array they use is owned here, alive until this function returns.
    if tracing:
        trc = (pseg, closed, cap, pidx, pacc, pwin)
        _time_loop_traced(n, nk, ref, ctl, sig, drv, pl, fr, met, trc)
    else:
        _time_loop(i0, n, n_out, nk, metrics, ref, ctl, sig, drv, pl, fr, met, out)
    if metrics:
        metrics_finish(ma, acc, t, i0, n_out, raw, band_x, band_y)
    if tracing:
        path_finish(pacc, i0, n_out, praw)


@_inline
def _eq3_couple(ws, cp, csettings, ex, ey, eps, snk, csk, kk, d, dx, dy, n, h):
    """The compensator's update on the Eq. 1 contour error, its output distributed by
    Eq. 3: ``+sin(theta) d`` on X, ``-cos(theta) d`` on Y (``CompiledStage.couple``'s
    default; the PIDs add ``1.0 * dx``, the same bits as ``sin(theta) * d``)."""
    compensator_update(ws, cp, csettings, eps, d, n, h)
    for j in range(n):
        dx[j] = snk * d[j]
        dy[j] = -csk * d[j]


#: Rebound by build.py to a compensator's own ``CompiledStage.couple`` where it has one.
compensator_couple = _eq3_couple


@_inline
def _controls(k, n, ref, ctl, sig, drv, pl):
    """The first half of sample ``k``: sensor, errors and Eq. 1, compensator, PIDs with
    the Eq. 3 feed-forward, actuator; leaves the positions, errors and applied commands
    of the sample in ``sig``."""
    t, rx, ry, sn, cs, loads, kk = ref
    h, scheduled, gk, gain_sched, ctrl_x, ctrl_y, cp, csettings, ws, pst_x, pst_y = ctl
    yx, yy, ex, ey, eps, d, ux, uy, mx, my, tex, tey, teps, in_x, in_y, dx, dy = sig
    sensing, acting, noise, drive_x, drive_y, prev_x, prev_y, held_x, held_y, held2_x, held2_y = drv
    ax, bx, cx, ay, by, cy, sx, sy, tmp, fric_x, fric_y = pl
    rxk, ryk, snk, csk = rx[k], ry[k], sn[k], cs[k]
    if scheduled:
        for c in range(6):
            for j in range(n):
                gk[c, j] = gain_sched[k, c]
    measure(sx, cx, yx, n)
    measure(sy, cy, yy, n)
    if sensing:
        sense(yx, noise[0, k], drive_x[4], mx, n)
        sense(yy, noise[1, k], drive_y[4], my, n)
    errors(rxk, ryk, snk, csk, mx, my, ex, ey, eps, n)
    compensator_couple(ws, cp, csettings, ex, ey, eps, snk, csk, kk[k], d, dx, dy, n, h)
    pid_axis(gk, 0, ctrl_x, h, rxk, mx, 1.0, dx, pst_x, ux, n)
    pid_axis(gk, 3, ctrl_y, h, ryk, my, 1.0, dy, pst_y, uy, n)
    if acting:
        actuate(ux, drive_x, prev_x, held_x, held2_x, in_x, n)
        actuate(uy, drive_y, prev_y, held_y, held2_y, in_y, n)
    if sensing:  # the reported errors are the tool's, from the true positions
        errors(rxk, ryk, snk, csk, yx, yy, tex, tey, teps, n)


@_inline
def _plants(k, n, ref, sig, pl, fr):
    """The second half of sample ``k``: both plants over the sample (ZOH, or friction
    sub-steps) from the applied commands less the loads."""
    t, rx, ry, sn, cs, loads, kk = ref
    yx, yy, ex, ey, eps, d, ux, uy, mx, my, tex, tey, teps, in_x, in_y, dx, dy = sig
    ax, bx, cx, ay, by, cy, sx, sy, tmp, fric_x, fric_y = pl
    mech_x, mech_y, vx, vy, zx, zy, fpx, fpy = fr
    if fric_x:
        plant_update_friction(ax, bx, vx, mech_x, sx, zx, fpx, in_x, loads[0, k], tmp, n)
    else:
        plant_update(ax, bx, sx, in_x, loads[0, k], tmp, n)
    if fric_y:
        plant_update_friction(ay, by, vy, mech_y, sy, zy, fpy, in_y, loads[1, k], tmp, n)
    else:
        plant_update(ay, by, sy, in_y, loads[1, k], tmp, n)


@_without_refcounts
def _time_loop(i0, n, n_out, nk, metrics, ref, ctl, sig, drv, pl, fr, met, out):
    """The samples of one block, on the arrays :func:`block` owns: the series, or the
    metrics without a path.

    Compiled without numba's reference counting (``_nrt=False``; nothing here allocates).
    With it, every array an inlined stage receives is increfed and decrefed, ~50 calls
    of numba's out-of-line ``NRT_incref``/``NRT_decref`` per sample: they are calls even
    on views without a meminfo, and each spills the vector registers. Measured without
    them on one thread, the same bits: 515 -> 456 ns per sample for 12 candidates, 649 ->
    558 ns for 16, 1872 -> 1837 ns for 64 (paper-xy-ideal, neural)."""
    t = ref[0]
    yx, yy, ex, ey, eps, d, ux, uy, mx, my, tex, tey, teps, in_x, in_y, dx, dy = sig
    ma, acc, tw, tx, ty, do_x, do_y, band_x, band_y = met
    for k in range(nk):
        tk = t[k]
        tkm1 = t[k - 1] if k > 0 else tk
        _controls(k, n, ref, ctl, sig, drv, pl)
        if metrics:
            metrics_step(
                ma, acc, k, nk, tk, tkm1, tw[k], yx, yy, teps, tx, ty, do_x, do_y, n, band_x, band_y
            )  # fmt: skip
        else:
            record_series(out, i0, k, yx, yy, tex, tey, teps, ux, uy, d, n_out)
        _plants(k, n, ref, sig, pl, fr)


@_without_refcounts
def _time_loop_traced(n, nk, ref, ctl, sig, drv, pl, fr, met, trc):
    """:func:`_time_loop` of the metrics pass with the path stage after the metrics
    (:mod:`.path_stage`). A loop of its own: one branch on the path inside the loop that
    every step run takes made that loop 2-3 % slower (measured); the samples themselves
    are the same two halves, :func:`_controls` and :func:`_plants`."""
    t = ref[0]
    yx, yy, ex, ey, eps, d, ux, uy, mx, my, tex, tey, teps, in_x, in_y, dx, dy = sig
    ma, acc, tw, tx, ty, do_x, do_y, band_x, band_y = met
    pseg, closed, cap, pidx, pacc, pwin = trc
    for k in range(nk):
        tk = t[k]
        tkm1 = t[k - 1] if k > 0 else tk
        _controls(k, n, ref, ctl, sig, drv, pl)
        metrics_step(
            ma, acc, k, nk, tk, tkm1, tw[k], yx, yy, teps, tx, ty, do_x, do_y, n, band_x, band_y
        )  # fmt: skip
        path_step(pseg, closed, cap, pidx, pacc, yx, yy, tk, pwin[0, k], pwin[1, k], n)
        _plants(k, n, ref, sig, pl, fr)


@njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
def kernel(b0, b1, bsize, group, plant, control, reference, drives, path, mode, targets, outputs):
    """Blocks ``b0 .. b1-1`` of ``bsize`` candidates, one after the other; see :func:`block`.

    The rows are ``M`` groups of ``group`` candidates, group ``m`` on machine ``m`` (the
    leading index of the plant and drive arrays; one machine: ``M = 1``, ``group`` = all
    rows). A group is cut into ``ceil(group / bsize)`` blocks, which never straddle two.

    Serial and ``nogil``: the launcher (:mod:`dualaxis.simulation.kernel`) runs it on its
    own threads, which pull blocks one at a time (no OpenMP: see ``docs/performance.md``).
    """
    per_group = (group + bsize - 1) // bsize
    for blk in range(b0, b1):
        m, c = blk // per_group, blk % per_group
        i0 = m * group + c * bsize
        block(
            i0, min((m + 1) * group, i0 + bsize), m, plant, control, reference, drives, path,
            mode, targets, outputs,
        )  # fmt: skip
