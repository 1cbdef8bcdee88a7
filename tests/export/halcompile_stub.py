"""A stand-in for LinuxCNC's ``halcompile`` (not installed here), enough to compile a
``.comp`` file's C body with ``cc`` and run it: the declarations are parsed as
``halcompile.g`` parses them, and the C is laid out as its ``prologue`` writes it (the
``include`` files first, the instance struct with one pointer per pin, the functions'
prototypes, the code that sets up an instance -- here the test's driver --, then one
macro per pin, variable and ``FUNCTION``; the body after ``;;`` last). ``hal_float_t`` and
``hal_bit_t`` are ``hal_types.h``'s (double and _Bool, volatile as in LinuxCNC 2.8).

What it does not check: halcompile's own grammar beyond these declarations, the RTAPI
headers and the module's registration (``export``, ``rtapi_app_main``)."""

from __future__ import annotations

import re

_PIN = re.compile(
    r"^pin\s+(in|out|io)\s+(float|bit)\s+([#A-Za-z_][-#A-Za-z0-9_.]*)\s*(?:\[(\d+)\])?"
    r'\s*(?:=\s*(\S+))?\s*(?:"(?:\\.|[^\\"])*")?\s*;$'
)
_VARIABLE = re.compile(r"^variable\s+(\w+)\s+(\w+)\s*(?:=\s*(\S+))?\s*;$")
_OTHER = re.compile(r"^(component|function|license|include)\b.*;$")


def to_c(name: str) -> str:
    """halcompile's ``to_c``: a HAL name (``x_ahead-#``) as the C name (``x_ahead``)."""
    name = re.sub(r"[-._]*#+", "", name).replace("#", "").replace(".", "_").replace("-", "_")
    return re.sub("_+", "_", name)


def parse(comp: str) -> tuple[list, list, list[str], list[str], str]:
    """``(pins, variables, includes, functions, body)`` of a ``.comp`` text; pins are
    ``(c_name, type, array, dir, default)``. A declaration it does not know raises
    ``ValueError``."""
    head, body = comp.split("\n;;\n", 1)
    head = re.sub(r"/\*.*?\*/", "", head, flags=re.S)
    pins, variables, includes, functions = [], [], [], []
    for line in (ln.strip() for ln in head.splitlines()):
        if not line:
            continue
        if m := _PIN.match(line):
            d, t, name, n, default = m.groups()
            if bool(n) != ("#" in name):
                raise ValueError(f"array pin names need one # block: {line}")
            pins.append((to_c(name), t, int(n or 0), d, default))
        elif m := _VARIABLE.match(line):
            variables.append(m.groups())
        elif m := _OTHER.match(line):
            if m.group(1) == "include":
                includes.append(line[len("include") : -1].strip())
            elif m.group(1) == "function":
                functions.append(line.split()[1].rstrip(";"))
        else:
            raise ValueError(f"not a halcompile declaration: {line}")
    return pins, variables, includes, functions, body


def translation_unit(comp: str, driver: str = "") -> str:
    """The C halcompile would write for ``comp``, with ``driver`` (e.g. a ``main`` that
    sets up an instance and calls its function) where halcompile puts its own set-up
    code: before the pin macros."""
    pins, variables, includes, functions, body = parse(comp)
    out = [
        "typedef volatile double hal_float_t;",
        "typedef volatile _Bool hal_bit_t;",
        *[f"#include {i}" for i in includes],
        "struct __comp_state {",
        "    struct __comp_state *_next;",
    ]
    for name, t, n, _, _ in pins:
        out.append(f"    hal_{t}_t *{name}{f'[{n}]' if n else ''};")
    for ctype, name, _ in variables:
        out.append(f"    {ctype} {name};")
    out.append("};")
    out += [f"static void {f}(struct __comp_state *__comp_inst, long period);" for f in functions]
    out += [
        driver,
        "#define FUNCTION(name) static void name(struct __comp_state *__comp_inst, long period)",
        "#define fperiod (period * 1e-9)",
    ]
    for name, _, n, d, _ in pins:
        ref = f"(__comp_inst->{name}[i])" if n else f"__comp_inst->{name}"
        value = f"(0+*{ref})" if d == "in" else f"(*{ref})"
        out.append(f"#define {name}{'(i)' if n else ''} {value}")
    for _, name, _ in variables:
        out.append(f"#define {name} (__comp_inst->{name})")
    return "\n".join(out) + "\n" + body
