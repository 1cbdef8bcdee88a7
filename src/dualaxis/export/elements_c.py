"""The design's axis elements in the C export: each element's own C
(:meth:`~dualaxis.axis_elements.AxisElement.c_code`) chained in the design's order, with
the reference window they read.

The elements read the reference around the current sample: the centred derivatives of
the feedforwards need ``r[k+1]``, ZPETC needs its preview ``r[k+p]`` and its past. The C
takes what a look-ahead interpolator has, the next ``PREFIX_PREVIEW`` set-points
(``ahead_x[j] = r[k+1+j]``, held at the path's end), and keeps the past
``PREFIX_HISTORY`` set-points itself (the start held before the first sample, as the
simulators hold it). The reversal pulse reads the next commanded reversal from the
inputs (``rev_next_*``, ``rev_sign_*``), the disturbance observer the command each drive
applied at the previous sample (``applied_*``: after its DAC and slew limit, which are
the drive's). See ``docs/export.md``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from dualaxis.axis_elements import element_rows

__all__ = ["ElementsC", "elements_c"]


class ElementsC(NamedTuple):
    """Text spliced into the export's templates (empty without elements)."""

    types: str  # header: one state struct per element
    state: str  # members of PREFIX_state
    inputs: str  # extra members of PREFIX_inputs
    constants: str  # source: file-scope constants and functions
    step: str  # source: PREFIX_elements_step
    call: str  # the call inside PREFIX_step
    preview: int
    history: int


def _indent(text: str, pad: str = "    ") -> str:
    return "".join(f"{pad}{line}\n" if line else "\n" for line in text.splitlines())


def elements_c(system: Any, params_2d: np.ndarray) -> ElementsC:
    """The C of ``system``'s axis elements for the one design in ``params_2d``."""
    if not system.elements:
        return ElementsC("", "", "", "", "", "", 0, 0)
    gx, gy, _ = system.split(params_2d)
    rows, sets, cols, sranges = element_rows(
        system.elements, system.split_elements(params_2d), np.hstack([gx, gy]),
        system.element_context(),
    )  # fmt: skip
    codes = []
    for i, (el, (c0, c1), (s0, s1)) in enumerate(zip(system.elements, cols, sranges, strict=True)):
        codes.append(el.exported_c(rows[0, c0:c1], sets[s0:s1], f"PREFIX_e{i}"))
    preview = max(c.preview for c in codes)
    history = max(c.history for c in codes)
    types = state = constants = body = ""
    inputs: list[str] = []
    for i, (el, code) in enumerate(zip(system.elements, codes, strict=True)):
        fields = "\n    ".join(code.state) or "char unused; /* no state */"
        types += f"typedef struct {{ /* {el.kind} */\n    {fields}\n}} PREFIX_e{i}_state;\n\n"
        state += f"\n    PREFIX_e{i}_state e{i}; /* {el.kind} */"
        inputs += [f for f in code.inputs if f not in inputs]
        constants += f"/* axis element {i}: {el.kind} */\n{code.constants}\n"
        body += f"    {{ /* axis element {i}: {el.kind} */\n"
        body += f"        PREFIX_e{i}_state *e = &s->e{i};\n        (void)e;\n"
        body += _indent(code.step, "        ") + "    }\n"
    if history:
        state += (
            "\n    PREFIX_real hist_x[PREFIX_HISTORY], hist_y[PREFIX_HISTORY]; /* r[k-H..k-1] */"
        )
    state += "\n    long k;      /* samples since init */\n    int started; /* 0 before the first sample */"
    if preview:
        inputs.insert(
            0,
            "dax_real ahead_x[PREFIX_PREVIEW], ahead_y[PREFIX_PREVIEW]; "
            "/* r[k+1..k+PREVIEW], m (held at the path's end) */",
        )
    n = history + 1 + preview
    fill = ""
    if history:
        fill += (
            "    if (first) {\n        for (j = 0; j < PREFIX_HISTORY; ++j) {\n"
            "            s->hist_x[j] = in->ref_x;\n            s->hist_y[j] = in->ref_y;\n"
            "        }\n    }\n    for (j = 0; j < PREFIX_HISTORY; ++j) {\n"
            "        wx[j] = s->hist_x[j];\n        wy[j] = s->hist_y[j];\n    }\n"
        )
    fill += "    wx[PREFIX_HISTORY] = in->ref_x;\n    wy[PREFIX_HISTORY] = in->ref_y;\n"
    if preview:
        fill += (
            "    for (j = 0; j < PREFIX_PREVIEW; ++j) {\n"
            "        wx[PREFIX_HISTORY + 1 + j] = in->ahead_x[j];\n"
            "        wy[PREFIX_HISTORY + 1 + j] = in->ahead_y[j];\n    }\n"
        )
    shift = (
        "    for (j = 0; j < PREFIX_HISTORY; ++j) {\n"
        "        s->hist_x[j] = wx[j + 1];\n        s->hist_y[j] = wy[j + 1];\n    }\n"
        if history
        else ""
    )
    step = f"""\
#define REF_X(j) wx[PREFIX_HISTORY + (j)]
#define REF_Y(j) wy[PREFIX_HISTORY + (j)]
/* The axis elements, in the design's order: their commands (V) added to the PIDs'
 * outputs before the limit, and the PIDs' set-points (m). */
static void PREFIX_elements_step(PREFIX_state *s, const PREFIX_inputs *in, PREFIX_real *px,
                                 PREFIX_real *py, PREFIX_real *prx, PREFIX_real *pry)
{{
    PREFIX_real wx[{n}], wy[{n}];
    PREFIX_real add_x = 0.0, add_y = 0.0, rp_x = in->ref_x, rp_y = in->ref_y;
    const PREFIX_real t = (PREFIX_real)s->k * DAX_H;
    const int first = !s->started;
    int j = 0;
    (void)t;
    (void)j;
    (void)first;
    (void)wx;
    (void)wy;
{fill}{body}{shift}    s->started = 1;
    s->k += 1;
    *px = add_x;
    *py = add_y;
    *prx = rp_x;
    *pry = rp_y;
}}
#undef REF_X
#undef REF_Y
"""
    call = (
        "    PREFIX_real add_x, add_y, rp_x, rp_y;\n"
        "    PREFIX_elements_step(s, in, &add_x, &add_y, &rp_x, &rp_y);\n"
    )
    defines = f"#define PREFIX_PREVIEW {preview}\n#define PREFIX_HISTORY {history}\n\n"
    return ElementsC(
        defines + types,
        state,
        "".join(f"\n    {f}" for f in inputs),
        constants,
        step,
        call,
        preview,
        history,
    )
