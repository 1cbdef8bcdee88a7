"""A LinuxCNC configuration for the design: INI and HAL snippets for the two joints'
``pid`` components, and a HAL component (``.comp``) for what ``pid`` cannot hold.

Mapping onto ``pid`` (``src/hal/components/pid.c``: output = bias + Pgain e + Igain
error_i + Dgain error_d + FF0 cmd + FF1 cmd' + FF2 cmd'', error_i += e T, error_d and
cmd' backward differences over the servo period T), with positions in mm and the output
in V (a drive in velocity or torque mode behind a +-10 V DAC):

* ``Pgain = kp/1000``, ``Igain = ki/1000``, ``Dgain = kd/1000`` (V/mm, V/(mm s), V s/mm);
* the setpoint weights by feedforward: ``P (b r - y) = P e - (1 - b) P r`` gives
  ``FF0 = -(1 - b) Pgain``, and ``D (c r - y) = D e' - (1 - c) D r'`` gives
  ``FF1 = -(1 - c) Dgain``; ``maxoutput`` = the PID's limit.

Exact: the P, I and D terms and the setpoint weights, for an ideal derivative
(``N = inf``) while the output stays within its limit. Approximated: a derivative
filter (``pid`` has none; the deviation is reported), and anti-windup (``pid`` holds the
integrator while the *previous* output was limited, the design while the present one
would be). Not expressible in ``pid``: the cross-coupling compensator -- for it the
``.comp`` component runs the whole exported controller (both PIDs and the compensator).
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from dualaxis.axis_elements import element_rows
from dualaxis.export.elements_c import elements_c
from dualaxis.export.replay import COMPENSATOR_INPUTS, compensator_inputs

__all__ = ["element_feedforward", "element_pins", "linuxcnc_files", "linuxcnc_pid_gains"]


def linuxcnc_pid_gains(gains, structure, ff: tuple = (0.0, 0.0)) -> dict[str, float]:
    """``pid``'s parameters for one axis PID, positions in mm and output in V, with the
    velocity and acceleration feedforward ``ff = (FF1, FF2)`` (V s/m, V s^2/m) of the
    design's feedforward elements added to ``FF1``, ``FF2`` (V s/mm, V s^2/mm)."""
    kp, ki, kd = (float(g) for g in gains)
    b, c = structure.weights
    limit = structure.output_limit
    return {
        "P": kp / 1000.0,
        "I": ki / 1000.0,
        "D": kd / 1000.0,
        "FF0": -(1.0 - b) * kp / 1000.0,
        "FF1": -(1.0 - c) * kd / 1000.0 + float(ff[0]) / 1000.0,
        "FF2": float(ff[1]) / 1000.0,
        "BIAS": 0.0,
        "DEADBAND": 0.0,
        "MAX_OUTPUT": 0.0 if limit is None else float(limit),
    }


def element_feedforward(system: Any, params_2d: Any) -> tuple[list, list[str]]:
    """``([(FF1_x, FF2_x), (FF1_y, FF2_y)], kinds pid cannot hold)``: the sum of the
    elements' ``pid``-held feedforward (:meth:`~dualaxis.axis_elements.AxisElement.pid_feedforward`)
    and the kinds of the others."""
    ff = [[0.0, 0.0], [0.0, 0.0]]
    rest: list[str] = []
    if not system.elements:
        return ff, rest
    gx, gy, _ = system.split(params_2d)
    rows, sets, cols, srng = element_rows(
        system.elements, system.split_elements(params_2d), np.hstack([gx, gy]),
        system.element_context(),
    )  # fmt: skip
    for el, (c0, c1), (s0, s1) in zip(system.elements, cols, srng, strict=True):
        held = el.pid_feedforward(rows[0, c0:c1], sets[s0:s1])
        if held is None:
            rest.append(el.kind)
            continue
        ff[0][0] += held[0]
        ff[1][0] += held[1]
        ff[0][1] += held[2]
        ff[1][1] += held[3]
    return ff, rest


def _notes(design: Any, scheduled: bool) -> list[str]:
    s = design.system
    notes = []
    ff, rest = element_feedforward(s, design.params_2d)
    if any(v for pair in ff for v in pair):
        notes.append(
            "feedforward elements: FF1 and FF2 of both pid joints hold them (exact values, "
            "V s/mm and V s^2/mm); pid differentiates the command backwards, the design "
            "centred and `preview` samples ahead: the timing is approximated"
        )
    for kind in rest:
        notes.append(
            f"the {kind!r} axis element cannot be held by pid: dualaxis_xy.comp, built on "
            "the C export, runs it with the whole controller"
        )
    if scheduled:
        notes.append(
            "the gain schedule cannot be held by pid (fixed gains): the pid joints carry the "
            "design's own gains; dualaxis_xy.comp follows the schedule (read sin/cos theta "
            "and theta)"
        )
    for axis, st in (("X", s.controller_x), ("Y", s.controller_y)):
        if not math.isinf(st.derivative_filter):
            notes.append(
                f"{axis}: the design's derivative filter N = {st.derivative_filter:g} rad/s "
                "has no pid parameter; pid differentiates unfiltered (approximated)"
            )
    if s.compensator.active:
        notes.append(
            f"the {s.compensator.kind!r} cross-coupling compensator cannot be held by pid: "
            "use the dualaxis_xy.comp component instead of the two pid joints"
        )
    notes.append(
        "anti-windup: pid holds its integrator while the previous output was limited, the "
        "design while the present one would be: equal while unsaturated (approximated)"
    )
    return notes


def linuxcnc_files(design: Any, c_files: dict, provenance: str, scheduled: bool = False) -> dict:
    """``{"dualaxis.ini": ..., "dualaxis.hal": ..., "dualaxis_xy.comp": ...,
    "README-linuxcnc.txt": ...}``."""
    s = design.system
    gx, gy, _ = s.split(design.params_2d)
    period_ns = round(s.sample_time * 1e9)
    ini = [f"# dualaxis: {provenance.splitlines()[0]}", "# positions in mm, output in V"]
    ff, _ = element_feedforward(s, design.params_2d)
    for joint, gains, st in ((0, gx[0], s.controller_x), (1, gy[0], s.controller_y)):
        ini.append(f"\n[JOINT_{joint}]")
        ini += [f"{k} = {v!r}" for k, v in linuxcnc_pid_gains(gains, st, ff[joint]).items()]
    ini.append(f"\n[EMCMOT]\nSERVO_PERIOD = {period_ns}")
    hal = ["# dualaxis: the two joints' pid loops (loadrt pid num_chan=2 or names=...)"]
    for joint in (0, 1):
        for key, pin in (("P", "Pgain"), ("I", "Igain"), ("D", "Dgain"), ("FF0", "FF0"),
                         ("FF1", "FF1"), ("FF2", "FF2"), ("BIAS", "bias"),
                         ("DEADBAND", "deadband"), ("MAX_OUTPUT", "maxoutput")):  # fmt: skip
            hal.append(f"setp pid.{joint}.{pin} [JOINT_{joint}]{key}")
    comp = _comp(design, provenance.splitlines()[0])
    readme = "\n".join(
        [
            "dualaxis LinuxCNC export",
            "",
            provenance,
            "",
            "What is exact and what is approximated:",
            *[f"- {n}" for n in _notes(design, scheduled)],
            "",
            "The dualaxis_xy component (both PIDs and the compensator in one function)",
            "includes the C export (dax.h, dax.c): keep them in the same folder.",
            "  halcompile --install dualaxis_xy.comp",
            "  loadrt dualaxis_xy",
            "  addf dualaxis-xy.0 servo-thread",
            "  net x-cmd joint.0.motor-pos-cmd => dualaxis-xy.0.x-cmd   (and x-fb, y-cmd, y-fb)",
            "  net x-out dualaxis-xy.0.x-out => <the X axis DAC>          (volts)",
            "The servo thread's period must equal the design's sample time "
            f"({s.sample_time:g} s = {period_ns} ns).",
            *_pin_notes(design),
        ]
    )
    return {
        **c_files,
        "dualaxis.ini": "\n".join(ini) + "\n",
        "dualaxis.hal": "\n".join(hal) + "\n",
        "dualaxis_xy.comp": comp,
        "README-linuxcnc.txt": readme + "\n",
    }


def _pin_notes(design: Any) -> list[str]:
    """The README's lines on the input pins the elements read (none without any)."""
    pins = element_pins(elements_c(design.system, design.params_2d))
    if not pins:
        return []
    out = ["", "The axis elements read these input pins every period (unconnected: 0):"]
    for name, what in pins:
        out.append(f"  dualaxis-xy.0.{name.replace('_', '-')}: {what}")
        if name.startswith("applied_"):  # the drive's applied command of the last period
            a = name[-1]
            out.append(
                f"    without a read-back: net {a}-out dualaxis-xy.0.{name.replace('_', '-')} "
                f"(the {a}-out signal above: HAL hands it over at the next period; exact "
                "unless the DAC quantises or clips or a slew limit acts: approximated)"
            )
    return out


COMP_TEMPLATE = """\
component dualaxis_xy "PROVENANCE: both axis PIDs and the cross-coupling compensator";
include "dax.c";
pin in float x_cmd "X reference, mm";
pin in float x_fb "X measured position, mm";
pin in float y_cmd "Y reference, mm";
pin in float y_fb "Y measured position, mm";
pin in float sin_theta "sine of the path direction (Eq. 1)";
pin in float cos_theta = 1.0 "cosine of the path direction (Eq. 1)";
pin in float theta "the path's tangent angle, rad (read by a gain schedule)";
@PINS@pin in bit enable "run the loop; false resets it and outputs 0";
pin out float x_out "X drive command, V";
pin out float y_out "Y drive command, V";
pin out float contour_error "contour error of the measured positions, mm";
variable dax_state state;
variable int running = 0;
function _;
license "MIT";
;;
/* dax.c is included above, before halcompile's pin macros. Each pin is a macro of its
 * name, and some pins share their name with the dax_inputs member they fill: the pins
 * are read first, then those macros are undefined before the members are named. */

FUNCTION(_) {
    dax_inputs in;
    dax_outputs out;
    int j = 0;
@READ@    (void)j;
    (void)period;
@UNDEF@    if (!enable) {
        running = 0;
        x_out = 0.0;
        y_out = 0.0;
        return;
    }
    if (!running) {
        dax_init(&state);
        running = 1;
    }
    in.ref_x = x_cmd * 1e-3;
    in.ref_y = y_cmd * 1e-3;
    in.pos_x = x_fb * 1e-3;
    in.pos_y = y_fb * 1e-3;
@AHEAD@@FILL@    dax_step(&state, &in, &out);
    x_out = out.u_x;
    y_out = out.u_y;
    contour_error = out.eps * 1e3;
}
"""


def element_pins(el: Any) -> list[tuple[str, str]]:
    """``[(member, description)]``: the ``dax_inputs`` members the elements declare beyond
    the set-points ahead, each a pin of the same name on the component, described by the
    comment of its declaration (its unit first, as the elements write them)."""
    pins = []
    for line in el.inputs.splitlines():
        decl, _, rest = line.partition("/*")
        if "[" in decl or not decl.strip():
            continue  # the set-points ahead: pins of their own (mm)
        what = rest.split("*/")[0].strip().replace('"', "'")
        for name in re.findall(r"\b(\w+)\s*[,;]", decl):
            axis = name.rsplit("_", 1)[-1].upper()
            pins.append((name, f"{axis}: {what}" if axis in ("X", "Y") else what))
    return pins


def _comp(design: Any, title: str) -> str:
    """The HAL component with the pins of the elements' extra inputs: the next
    ``PREVIEW`` commanded positions per axis (mm) and every other member they declare
    (:func:`element_pins`: the next commanded reversals, the applied commands)."""
    el = elements_c(design.system, design.params_2d)
    pins = ahead = ""
    if el.preview:
        for a in "xy":
            pins += f'pin in float {a}_ahead-#[{el.preview}] "{a.upper()} reference 1..{el.preview} samples ahead, mm";\n'
        ahead = (
            f"    for (j = 0; j < {el.preview}; ++j) {{\n"
            "        in.ahead_x[j] = x_ahead(j) * 1e-3;\n        in.ahead_y[j] = y_ahead(j) * 1e-3;\n    }\n"
        )
    same = ["sin_theta", "cos_theta", "theta"]  # pins named as the members they fill
    for name, what in element_pins(el):
        pins += f'pin in float {name} "{what}";\n'
        same.append(name)
    scaled = []  # the compensator's inputs: pins in LinuxCNC's units, scaled to SI
    for name in compensator_inputs(design):
        unit, factor = COMPENSATOR_INPUTS[name]
        pins += f'pin in float {name} "{name.replace("_", " ")}, {unit}";\n'
        scaled.append((name, factor))
    names = same + [n for n, _ in scaled]
    read = "".join(f"    const dax_real pin_{n} = {n};\n" for n in names)
    undef = "".join(f"#undef {n}\n" for n in names)
    fill = "".join(f"    in.{n} = pin_{n};\n" for n in same)
    fill += "".join(f"    in.{n} = pin_{n} * {f!r};\n" for n, f in scaled)
    return (
        COMP_TEMPLATE.replace("PROVENANCE", title)
        .replace("@PINS@", pins)
        .replace("@AHEAD@", ahead)
        .replace("@READ@", read)
        .replace("@UNDEF@", undef)
        .replace("@FILL@", fill)
    )
