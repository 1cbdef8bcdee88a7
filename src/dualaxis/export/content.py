"""What every export holds, as one mapping: the design's plants, its discrete controllers
as transfer-function coefficients, the compensator with its parameters, and where the
design came from.

Discrete controllers are in ``z``, coefficients in descending powers: per axis the
feedback part ``C_fb(z)`` (from the measured position, entering with a minus sign) and
the setpoint part ``C_r(z)`` of the 2-DOF PID ``u = C_r(z) r - C_fb(z) y`` (before the
limit), with the backward-Euler integral ``ki h z/(z - 1)`` and the filtered derivative
``kd (z - 1)/((Tf + h) z - Tf)`` of :mod:`dualaxis.elements.controllers`.
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any

import numpy as np

from dualaxis._version import package_version
from dualaxis.axis_elements import element_rows
from dualaxis.core.errors import DesignError
from dualaxis.core.jsonio import to_jsonable
from dualaxis.export.elements_c import elements_c
from dualaxis.io.design import design_to_dict

__all__ = ["SCHEMA", "SCHEMA_VERSION", "design_hash", "export_content", "pid_transfer"]

#: The name and version of the export's JSON schema (``export/schema.json``).
SCHEMA = "dualaxis-export"
SCHEMA_VERSION = 2


def design_hash(design: Any) -> str:
    """SHA-256 of the design's canonical JSON (its design-file mapping), hex."""
    text = json.dumps(to_jsonable(design_to_dict(design)), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def pid_transfer(gains, structure, h: float) -> dict:
    """``{"feedback": (num, den), "setpoint": (num, den)}``: the PID's two parts in z."""
    kp, ki, kd = (float(g) for g in gains)
    b, c = structure.weights
    tf = structure.filter_time
    z_minus_1 = np.array([1.0, -1.0])
    deriv_den = np.array([tf + h, -tf])
    den = np.polymul(z_minus_1, deriv_den)

    def part(wp: float, wd: float) -> tuple[list, list]:
        num = np.polyadd(kp * wp * den, ki * h * np.polymul([1.0, 0.0], deriv_den))
        total = np.polyadd(num, kd * wd * np.polymul(z_minus_1, z_minus_1))
        return [float(v) for v in total], [float(v) for v in den]

    return {"feedback": part(1.0, 1.0), "setpoint": part(b, c)}


def _controller(gains, structure, h: float) -> dict:
    kp, ki, kd = (float(g) for g in gains)
    b, c = structure.weights
    n = structure.derivative_filter
    return {
        "kp": kp,
        "ki": ki,
        "kd": kd,
        "form": structure.form,
        "b": b,
        "c": c,
        "derivative_filter_rad_s": None if math.isinf(n) else n,
        "output_limit_V": structure.output_limit,
        "transfer_z": pid_transfer(gains, structure, h),
    }


def _schedule(schedule: Any) -> dict | None:
    if schedule is None:
        return None
    return {
        "angles_deg": [float(v) for v in schedule.angles_deg],
        "gain_names": ["kp_x", "ki_x", "kd_x", "kp_y", "ki_y", "kd_y"],
        "gains": [[float(v) for v in row] for row in schedule.gains],
        "interpolation": "linear in angle of log(gain); clamped outside the table",
    }


def _elements(system: Any, params_2d: np.ndarray) -> list[dict]:
    if not system.elements:
        return []
    gx, gy, _ = system.split(params_2d)
    rows, _, cols, _ = element_rows(
        system.elements, system.split_elements(params_2d), np.hstack([gx, gy]),
        system.element_context(),
    )  # fmt: skip
    out = []
    context = system.element_context()
    for el, p, (c0, c1) in zip(
        system.elements, system.split_elements(params_2d), cols, strict=True
    ):
        # The structure with the model a model-based element reads of the loop written
        # out (the disturbance observer's plant and delay), so the file holds it whole.
        table = to_jsonable(el.with_nominal(context).as_dict())
        out.append(
            {
                "kind": el.kind,
                "placement": el.placement,
                "parameter_names": list(el.param_names),
                "parameters": [float(v) for v in p[0]],
                "settings": {k: v for k, v in table.items() if k != "kind"},
                "rows": [float(v) for v in rows[0, c0:c1]],
                "certificate": el.certificate_note(),
            }
        )
    return out


def _c_interface(system: Any, params_2d: np.ndarray) -> dict | None:
    try:
        el = elements_c(system, params_2d)
    except DesignError:  # an element without C: the data formats still hold it
        return None
    names = [line.split("/*")[0].strip() for line in el.inputs.splitlines() if line.strip()]
    return {"preview_samples": el.preview, "history_samples": el.history, "extra_inputs": names}


def export_content(design: Any, source: str | None = None, schedule: Any = None) -> dict:
    """The export's content (JSON-ready; see ``docs/export.md`` and ``schema.json``)."""
    s = design.system
    gx, gy, pc = s.split(design.params_2d)
    comp = s.compensator
    return {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "provenance": {
            "design_sha256": design_hash(design),
            "design_file": source,
            "tool": "dualaxis",
            "version": package_version(),
            "tuned_on": design.tuned_on,
        },
        "sample_time_s": s.sample_time,
        "units": {"position": "m", "command": "V", "time": "s"},
        "plants": {
            a: {"num": list(map(float, p.num)), "den": list(map(float, p.den)), "unit": p.unit}
            for a, p in (("x", s.plant_x), ("y", s.plant_y))
        },
        "controllers": {
            "x": _controller(gx[0], s.controller_x, s.sample_time),
            "y": _controller(gy[0], s.controller_y, s.sample_time),
        },
        "compensator": {
            "kind": comp.kind,
            "parameter_names": list(comp.param_names),
            "parameters": [float(v) for v in pc[0]],
            "settings": to_jsonable(comp.as_dict(pc if comp.n_params else None)),
        },
        "control_law": (
            "eps = sin(theta) (ref_x - pos_x) - cos(theta) (ref_y - pos_y); d = C_c(eps); "
            "u_x = PID_x(ref_x, pos_x) + sin(theta) d; u_y = PID_y(ref_y, pos_y) - cos(theta) d"
            + (
                "; with axis elements, in order: PID_x reads the set-point rp_x (the reference "
                "unless a prefilter replaces it) and add_x (V, the elements' commands) is added "
                "to its output before the limit, likewise on Y"
                if s.elements
                else ""
            )
        ),
        "schedule": _schedule(schedule),
        "axis_elements": _elements(s, design.params_2d),
        "c_interface": _c_interface(s, design.params_2d),
    }
