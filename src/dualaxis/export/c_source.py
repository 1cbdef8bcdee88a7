"""The design's whole discrete controller as dependency-free C99: a header and a source.

Interface (``PREFIX`` is ``dax`` unless given)::

    void dax_init(dax_state *s);                      /* zero state: the loop at rest */
    void dax_step(dax_state *s, const dax_inputs *in, dax_outputs *out);  /* one sample */

``dax_inputs`` holds the references and measured positions of both axes (m) and the
path direction ``sin_theta``, ``cos_theta`` of Eq. 1; ``dax_outputs`` the two commands
``u_x``, ``u_y`` (V, within the PID's own limit), the compensator output ``d`` (V) and
the contour error ``eps`` (m); with axis elements also the next set-points, the next
commanded reversals and (a disturbance observer) the commands the drives applied at the
previous sample, as far as they read them (:mod:`.elements_c`). Call ``dax_step`` once
per sample period ``DAX_H``; send the commands to the drives (their DAC, slew limit and
computation delay are the drive's). No allocation, no globals but constants; ``math.h``
only (``fabs``, ``floor``, ``copysign``, ``ldexp``, ``sqrt``; ``tanhf`` in ``float``). A
compensator that reads more of the path (the variable-gain CCC: its curvature) declares
its own members of ``dax_inputs`` after the others
(:data:`dualaxis.export.replay.COMPENSATOR_INPUTS`).

Every constant is a hexadecimal float literal, so the C holds the design's numbers
exactly. The statements follow the reference's order of operations, so that a compiler
that does not contract ``a * b + c`` into a fused multiply-add (``-ffp-contract=off``,
which the generated Makefile sets) reproduces :func:`dualaxis.export.replay.replay_controller`
to the bit in ``double``: the network's ``tanh`` is the kernel's own
(:mod:`dualaxis.compensators.fast_tanh`), not the platform's ``libm``.
"""

from __future__ import annotations

import math

import numpy as np

from dualaxis.compensators.base import c_double
from dualaxis.compensators.fast_tanh import C_SOURCE as FAST_TANH_C
from dualaxis.export.elements_c import elements_c

__all__ = ["c_files"]


def _pid_gains(name: str, gains, structure, h: float) -> str:
    b, c = structure.weights
    limit = math.inf if structure.output_limit is None else structure.output_limit
    kp, ki, kd = (float(g) for g in gains)
    fields = (kp, ki, kd, b, c, structure.filter_time, h, limit)
    names = ("kp", "ki", "kd", "b", "c", "filter_time", "h", "limit")
    body = ", ".join(f".{n} = {c_double(v)}" for n, v in zip(names, fields, strict=True))
    return f"static const PREFIX_pid_gains PREFIX_GAINS_{name} = {{{body}}};\n"


_HEADER = """\
/* PREFIX.h -- the discrete controller of a dualaxis design, generated code.
 *
 * @PROVENANCE@
 */
#ifndef PREFIX_CONTROLLER_H
#define PREFIX_CONTROLLER_H

#ifdef __cplusplus
extern "C" {
#endif

typedef @REAL@ PREFIX_real;

/* The sample period of the design, s: call PREFIX_step() once per period. */
#define PREFIX_SAMPLE_TIME @HEXH@

typedef struct {
    PREFIX_real integral; /* integral of r - y, m s */
    PREFIX_real deriv;    /* filtered derivative of c r - y, m/s */
    PREFIX_real v_prev;   /* previous c r - y, m */
} PREFIX_pid_state;

typedef struct {
    @STATE_FIELDS@
} PREFIX_compensator_state;

@ELEMENT_TYPES@typedef struct {
    PREFIX_pid_state x;
    PREFIX_pid_state y;
    PREFIX_compensator_state compensator;@ELEMENT_STATE@
} PREFIX_state;

typedef struct {
    PREFIX_real ref_x, ref_y; /* references, m */
    PREFIX_real pos_x, pos_y; /* measured positions, m */
    PREFIX_real sin_theta, cos_theta; /* path direction of the contour error (Eq. 1) */
    PREFIX_real theta;    /* the path's tangent angle, rad (read by a gain schedule only) */@ELEMENT_INPUTS@@COMP_INPUTS@
} PREFIX_inputs;

typedef struct {
    PREFIX_real u_x, u_y; /* drive commands, V (within the PID limit) */
    PREFIX_real d;        /* compensator output, V */
    PREFIX_real eps;      /* contour error of the measured positions, m */
} PREFIX_outputs;

void PREFIX_init(PREFIX_state *s);
void PREFIX_step(PREFIX_state *s, const PREFIX_inputs *in, PREFIX_outputs *out);

#ifdef __cplusplus
}
#endif
#endif /* PREFIX_CONTROLLER_H */
"""

_SOURCE = """\
/* PREFIX.c -- the discrete controller of a dualaxis design, generated code.
 *
 * @PROVENANCE@
 */
#include <math.h>
#include <string.h>

#include "PREFIX.h"

#define DAX_H @HEXH@

typedef struct {
    PREFIX_real kp, ki, kd; /* V/m, V/(m s), V s/m */
    PREFIX_real b, c;       /* setpoint weights of the P and D terms */
    PREFIX_real filter_time; /* derivative filter 1/N, s (0: backward difference) */
    PREFIX_real h;          /* sample time, s */
    PREFIX_real limit;      /* output limit, V (INFINITY: none) */
} PREFIX_pid_gains;

@GAINS@
@COMP_CONSTANTS@
@TANH@
@ELEMENT_CONSTANTS@
/* One sample of the 2-DOF PID with conditional-integration anti-windup: the integrator
 * holds while the output is beyond the limit and the error pushes it further. */
static PREFIX_real PREFIX_pid_step(PREFIX_pid_state *s, const PREFIX_pid_gains *g,
                                   PREFIX_real r, PREFIX_real y, PREFIX_real ff)
{
    const PREFIX_real e = r - y;
    const PREFIX_real v = g->c * r - y;
    PREFIX_real held, p, u;
    s->deriv = (g->filter_time * s->deriv + (v - s->v_prev)) / (g->filter_time + g->h);
    held = s->integral;
    s->integral = s->integral + g->h * e;
    p = g->kp * (g->b * r - y);
    u = p + g->ki * s->integral + g->kd * s->deriv + ff;
    if (@FABS@(u) > g->limit && e * u > 0.0) {
        s->integral = held;
    }
    u = p + g->ki * s->integral + g->kd * s->deriv + ff;
    if (u > g->limit) {
        u = g->limit;
    } else if (u < -g->limit) {
        u = -g->limit;
    }
    s->v_prev = v;
    return u;
}

static PREFIX_real PREFIX_compensator_step(PREFIX_compensator_state *c, PREFIX_real eps)
{
    PREFIX_real d;
@COMP_STEP@    return d;
}

@ELEMENT_STEP@void PREFIX_init(PREFIX_state *s)
{
    memset(s, 0, sizeof *s);
}

@SCHEDULE@
void PREFIX_step(PREFIX_state *s, const PREFIX_inputs *in, PREFIX_outputs *out)
{
    const PREFIX_real eps = in->sin_theta * (in->ref_x - in->pos_x)
                            - in->cos_theta * (in->ref_y - in->pos_y);
    /* The compensator's input and the gains of its output on the axes (Eq. 3). */
    PREFIX_real eps_c = eps, gain_x = in->sin_theta, gain_y = in->cos_theta;
@COUPLING@    const PREFIX_real d = PREFIX_compensator_step(&s->compensator, eps_c);
    PREFIX_pid_gains gx = PREFIX_GAINS_X, gy = PREFIX_GAINS_Y;
@SCHEDULE_CALL@@ELEMENT_CALL@@PID_CALLS@
    out->d = d;
    out->eps = eps;
}
"""


_SCHEDULE = """\
/* The gain schedule: each PID gain interpolated linearly in the tangent angle (deg) on
 * its logarithm, clamped at the table's ends (numpy.interp's rule, GainSchedule). */
#define DAX_SCHED_N @N@
static const PREFIX_real DAX_SCHED_DEG[DAX_SCHED_N] = {@DEG@};
static const PREFIX_real DAX_SCHED_LOG[6][DAX_SCHED_N] = {@LOG@};

static PREFIX_real PREFIX_interp(PREFIX_real x, const PREFIX_real *fp)
{
    const PREFIX_real *xp = DAX_SCHED_DEG;
    int j = 0;
    PREFIX_real slope, v;
    if (x != x) {
        return x;
    }
    if (x >= xp[DAX_SCHED_N - 1]) {
        return fp[DAX_SCHED_N - 1];
    }
    if (x < xp[0]) {
        return fp[0];
    }
    while (j < DAX_SCHED_N - 1 && xp[j + 1] <= x) {
        ++j;
    }
    if (xp[j] == x) {
        return fp[j];
    }
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
    v = slope * (x - xp[j]) + fp[j];
    if (v != v) {
        v = slope * (x - xp[j + 1]) + fp[j + 1];
    }
    return v;
}

static void PREFIX_schedule(PREFIX_real theta, PREFIX_pid_gains *gx, PREFIX_pid_gains *gy)
{
    const PREFIX_real deg = theta * @RAD2DEG@;
    gx->kp = @EXP@(PREFIX_interp(deg, DAX_SCHED_LOG[0]));
    gx->ki = @EXP@(PREFIX_interp(deg, DAX_SCHED_LOG[1]));
    gx->kd = @EXP@(PREFIX_interp(deg, DAX_SCHED_LOG[2]));
    gy->kp = @EXP@(PREFIX_interp(deg, DAX_SCHED_LOG[3]));
    gy->ki = @EXP@(PREFIX_interp(deg, DAX_SCHED_LOG[4]));
    gy->kd = @EXP@(PREFIX_interp(deg, DAX_SCHED_LOG[5]));
}
"""


def _schedule_source(schedule, real: str) -> str:
    deg = np.asarray(schedule.angles_deg, float)
    logg = np.log(np.asarray(schedule.gains, float))
    rows = ", ".join("{" + ", ".join(c_double(v) for v in logg[:, j]) + "}" for j in range(6))
    text = _SCHEDULE
    for key, value in {
        "N": str(deg.size),
        "DEG": ", ".join(c_double(v) for v in deg),
        "LOG": rows,
        "RAD2DEG": c_double(180.0 / math.pi),
        "EXP": "exp" if real == "double" else "expf",
    }.items():
        text = text.replace(f"@{key}@", value)
    return text


def c_files(
    design, provenance: str, *, prefix: str = "dax", real: str = "double", schedule=None
) -> dict:
    """``{"PREFIX.h": text, "PREFIX.c": text}`` of ``design``'s controller, with its PID
    gains following ``schedule`` (a :class:`~dualaxis.tuning.GainSchedule`) if given.

    ``real`` is ``"double"`` (the reference's arithmetic) or ``"float"``."""
    system = design.system
    gx, gy, pc = system.split(design.params_2d)
    h = system.sample_time
    code = system.compensator.exported_c(pc[0])
    gains = _pid_gains("X", gx[0], system.controller_x, h) + _pid_gains(
        "Y", gy[0], system.controller_y, h
    )
    step = "".join(f"    {line}\n" for line in code.step.splitlines())
    el = elements_c(system, design.params_2d)
    pid = (
        "    out->u_x = PREFIX_pid_step(&s->x, &gx, in->ref_x, in->pos_x, gain_x * d);\n"
        "    out->u_y = PREFIX_pid_step(&s->y, &gy, in->ref_y, in->pos_y, -gain_y * d);\n"
    )
    if system.elements:  # the set-points and added commands of the elements (Eq. 3 + FF)
        pid = (
            "    out->u_x = PREFIX_pid_step(&s->x, &gx, rp_x, in->pos_x, gain_x * d + add_x);\n"
            "    out->u_y = PREFIX_pid_step(&s->y, &gy, rp_y, in->pos_y, -gain_y * d + add_y);\n"
        )
    fields = "\n    ".join(f.replace("dax_real", "PREFIX_real") for f in code.state)
    subs = {
        "PROVENANCE": provenance.replace("*/", "* /").replace("\n", "\n * "),
        "STATE_FIELDS": fields,
        "GAINS": gains,
        "COMP_CONSTANTS": code.constants.replace("dax_real", "PREFIX_real"),
        "COMP_STEP": step.replace("dax_real", "PREFIX_real"),
        "COUPLING": "".join(f"    {line}\n" for line in code.coupling.splitlines()),
        "COMP_INPUTS": "".join(f"\n    {m}" for m in code.inputs),
        "HEXH": c_double(h),
        "REAL": real,
        "TANH": (
            FAST_TANH_C
            + "static inline PREFIX_real dax_tanh(PREFIX_real v) { return dax_fast_tanh(v); }"
            if real == "double"
            else "static inline PREFIX_real dax_tanh(PREFIX_real v) { return tanhf(v); }"
        ),
        "FABS": "fabs" if real == "double" else "fabsf",
        "ELEMENT_TYPES": el.types,
        "ELEMENT_STATE": el.state,
        "ELEMENT_INPUTS": el.inputs,
        "ELEMENT_CONSTANTS": el.constants,
        "ELEMENT_STEP": el.step,
        "ELEMENT_CALL": el.call,
        "PID_CALLS": pid,
        "SCHEDULE": "" if schedule is None else _schedule_source(schedule, real),
        "SCHEDULE_CALL": "" if schedule is None else "    PREFIX_schedule(in->theta, &gx, &gy);\n",
    }
    out = {}
    for name, template in ((f"{prefix}.h", _HEADER), (f"{prefix}.c", _SOURCE)):
        text = template
        for key, value in subs.items():
            text = text.replace(f"@{key}@", value)
        text = text.replace("dax_real", "PREFIX_real")
        text = text.replace("PREFIX_CONTROLLER_H", f"{prefix.upper()}_CONTROLLER_H")
        out[name] = text.replace("PREFIX", prefix)
    return out
