"""The fixed stages of the compiled loop, each a small function that numba inlines.

A sample of the loop (see :mod:`.loop`) is: reference -> sensor (:func:`measure`) ->
errors and Eq. 1 (:func:`errors`) -> compensator (the compensator's own compiled update)
-> axis controllers (:func:`pid_axis`) -> output (series or metrics) -> plant
(:func:`plant_update`). Every stage works on a *block* of ``n`` candidates: rows of
block-local arrays, one column per candidate, so that LLVM vectorises the loops over
``j`` (see ``docs/performance.md``). The laws themselves are shared with the reference
simulator: :func:`dualaxis.elements.controllers.pid_law`,
:func:`dualaxis.elements.contour.line_contour_error`.

Functions take and write arrays but are ``inline="always"``: inlined into the loop at
numba's IR level, they cost no call; the time loops that inline them are compiled without
reference counting (see :func:`.loop._time_loop`).
"""

from __future__ import annotations

from numba import njit

from dualaxis.elements.contour import line_contour_error
from dualaxis.elements.controllers import pid_law
from dualaxis.elements.drive import applied, measured
from dualaxis.elements.friction.law import friction_substep

__all__ = [
    "actuate",
    "errors",
    "measure",
    "pid_axis",
    "plant_update",
    "plant_update_friction",
    "record_series",
    "sense",
]

_inline = njit(cache=True, inline="always", fastmath=False, error_model="numpy")


@_inline
def measure(s, c, y, n):
    """Sensor: ``y[j] = C s[:, j]`` (m) for a plant state ``s`` of shape ``(order, n)``."""
    if s.shape[0] == 2:  # the paper's second-order axes: scalars, no inner loop
        c0, c1 = c[0], c[1]
        for j in range(n):
            y[j] = 0.0 + s[0, j] * c0 + s[1, j] * c1
    elif s.shape[0] == 4:  # a first structural mode: the same sums, unrolled
        c0, c1, c2, c3 = c[0], c[1], c[2], c[3]
        for j in range(n):
            y[j] = 0.0 + s[0, j] * c0 + s[1, j] * c1 + s[2, j] * c2 + s[3, j] * c3
    else:
        for j in range(n):
            acc = 0.0
            for q in range(s.shape[0]):
                acc += s[q, j] * c[q]
            y[j] = acc


@_inline
def sense(y, noise, resolution, m, n):
    """Encoder: ``m[j] = measured(y[j] + noise)`` quantised to ``resolution`` (m)."""
    for j in range(n):
        m[j] = measured(y[j], noise, resolution)


@_inline
def actuate(u, drive, previous, held, held2, plant_input, n):
    """Drive output chain: DAC and slew limit on the commands ``u`` (overwritten with the
    applied values, V), then the plant input over this sample: the same, or with a
    one-sample delay the previous sample's (``held``), with two the one before
    (``held2``). ``drive`` is :meth:`dualaxis.elements.drive.Drive.settings`."""
    step, low, high, max_step, delay = drive[0], drive[1], drive[2], drive[3], drive[5]
    for j in range(n):
        a = applied(u[j], previous[j], step, low, high, max_step)
        previous[j] = a
        u[j] = a
        if delay > 1.0:
            plant_input[j] = held2[j]
            held2[j] = held[j]
            held[j] = a
        elif delay > 0.0:
            plant_input[j] = held[j]
            held[j] = a
        else:
            plant_input[j] = a


@_inline
def errors(rx, ry, sn, cs, yx, yy, ex, ey, eps, n):
    """Tracking errors ``e = r - y`` (m) and the Eq. 1 contour error ``eps`` (m)."""
    for j in range(n):
        e_x = rx - yx[j]
        e_y = ry - yy[j]
        ex[j] = e_x
        ey[j] = e_y
        eps[j] = line_contour_error(e_x, e_y, sn, cs)


@_inline
def pid_axis(g, g0, ctrl, h, r, y, ff, d, pst, u, n):
    """One axis's 2-DOF PID for the block, with the Eq. 3 feed-forward ``ff * d``.

    ``g`` holds the gains (rows ``g0 .. g0+2`` = kp, ki, kd), ``ctrl`` the structure
    ``(b, c, Tf, limit)``, ``pst`` the state rows (integral, derivative, previous
    ``c r - y``); writes the commands ``u`` (V).
    """
    b, c, tf, lim = ctrl[0], ctrl[1], ctrl[2], ctrl[3]
    for j in range(n):
        u[j], pst[0, j], pst[1, j], pst[2, j] = pid_law(
            g[g0, j], g[g0 + 1, j], g[g0 + 2, j], b, c, tf, h, lim,
            r, y[j], ff * d[j], pst[0, j], pst[1, j], pst[2, j],
        )  # fmt: skip


@_inline
def _step4(a, bv, s, j, f):
    """``s[:, j] <- A s[:, j] + B f`` for a fourth-order plant (a structural mode), with
    the general loop's sums in its order: the same bits, as straight-line arithmetic."""
    x0, x1, x2, x3 = s[0, j], s[1, j], s[2, j], s[3, j]
    s[0, j] = 0.0 + x0 * a[0, 0] + x1 * a[0, 1] + x2 * a[0, 2] + x3 * a[0, 3] + f * bv[0]
    s[1, j] = 0.0 + x0 * a[1, 0] + x1 * a[1, 1] + x2 * a[1, 2] + x3 * a[1, 3] + f * bv[1]
    s[2, j] = 0.0 + x0 * a[2, 0] + x1 * a[2, 1] + x2 * a[2, 2] + x3 * a[2, 3] + f * bv[2]
    s[3, j] = 0.0 + x0 * a[3, 0] + x1 * a[3, 1] + x2 * a[3, 2] + x3 * a[3, 3] + f * bv[3]


@_inline
def plant_update(a, bv, s, u, w, tmp, n):
    """Hold ``u - w`` (command less load, V) over one sample through the ZOH plant:
    ``s <- A s + B (u - w)``."""
    order = s.shape[0]
    if order == 2:
        a00, a01, a10, a11 = a[0, 0], a[0, 1], a[1, 0], a[1, 1]
        b0, b1 = bv[0], bv[1]
        for j in range(n):
            s0, s1 = s[0, j], s[1, j]
            uj = u[j] - w
            s[0, j] = 0.0 + s0 * a00 + s1 * a01 + uj * b0
            s[1, j] = 0.0 + s0 * a10 + s1 * a11 + uj * b1
    elif order == 4:
        for j in range(n):
            _step4(a, bv, s, j, u[j] - w)
    else:
        for j in range(n):
            for r in range(order):
                acc = 0.0
                for q in range(order):
                    acc += s[q, j] * a[r, q]
                tmp[r] = acc + (u[j] - w) * bv[r]
            for r in range(order):
                s[r, j] = tmp[r]


@_inline
def plant_update_friction(a, bv, half_row, mech, s, z, fp, u, w, tmp, n):
    """One sample of a frictional axis: ``nsub`` sub-steps of the plant's ZOH over ``hs``,
    each with the friction force held at the predicted mid-step velocity
    (:mod:`dualaxis.elements.friction.law`). ``z`` is the bristle state, ``fp`` the force of the
    last sub-step (V), ``mech`` :meth:`~dualaxis.elements.mechanics.AxisMechanics.settings`
    and ``half_row`` its ``half_row``."""
    nsub, hs, hg = int(mech[1]), mech[2], mech[10]
    fc, fs, vs, s2, ve, s0, s1 = mech[3], mech[4], mech[5], mech[6], mech[7], mech[8], mech[9]
    order = s.shape[0]
    if order == 2:
        a00, a01, a10, a11 = a[0, 0], a[0, 1], a[1, 0], a[1, 1]
        b0, b1 = bv[0], bv[1]
        h0, h1 = half_row[0], half_row[1]
        # Sub-steps outside, candidates inside: the inner loop is straight-line arithmetic
        # that LLVM vectorises (an inner loop over sub-steps would prevent it).
        for _ in range(nsub):
            for j in range(n):
                x0, x1 = s[0, j], s[1, j]
                uj = u[j] - w
                v_mid = 0.0 + x0 * h0 + x1 * h1 + hg * (uj - fp[j])
                fj, z[j] = friction_substep(v_mid, z[j], fc, fs, vs, s2, ve, s0, s1, hs)
                fp[j] = fj
                f = uj - fj
                s[0, j] = 0.0 + x0 * a00 + x1 * a01 + f * b0
                s[1, j] = 0.0 + x0 * a10 + x1 * a11 + f * b1
    elif order == 4:
        h0, h1, h2, h3 = half_row[0], half_row[1], half_row[2], half_row[3]
        for _ in range(nsub):
            for j in range(n):
                uj = u[j] - w
                v_mid = 0.0 + s[0, j] * h0 + s[1, j] * h1 + s[2, j] * h2 + s[3, j] * h3
                v_mid += hg * (uj - fp[j])
                fp[j], z[j] = friction_substep(v_mid, z[j], fc, fs, vs, s2, ve, s0, s1, hs)
                _step4(a, bv, s, j, uj - fp[j])
    else:
        for j in range(n):
            uj = u[j] - w
            for _ in range(nsub):
                v_mid = 0.0
                for q in range(order):
                    v_mid += s[q, j] * half_row[q]
                v_mid += hg * (uj - fp[j])
                fp[j], z[j] = friction_substep(v_mid, z[j], fc, fs, vs, s2, ve, s0, s1, hs)
                f = uj - fp[j]
                for r in range(order):
                    acc = 0.0
                    for q in range(order):
                        acc += s[q, j] * a[r, q]
                    tmp[r] = acc + f * bv[r]
                for r in range(order):
                    s[r, j] = tmp[r]


@_inline
def record_series(out, i0, k, yx, yy, ex, ey, eps, ux, uy, d, n):
    """Time-series output: write sample ``k`` of every signal of the block."""
    for j in range(n):
        i = i0 + j
        out[0, i, k] = yx[j]
        out[1, i, k] = yy[j]
        out[2, i, k] = ex[j]
        out[3, i, k] = ey[j]
        out[4, i, k] = eps[j]
        out[5, i, k] = ux[j]
        out[6, i, k] = uy[j]
        out[7, i, k] = d[j]
