"""``dualaxis evaluate`` and ``dualaxis certify``: one design file, simulated and certified."""

from __future__ import annotations

from contextlib import nullcontext
from typing import Any

import numpy as np
import typer

from dualaxis.cli.options import DesignArg, JsonOpt
from dualaxis.cli.output import (
    console,
    err_console,
    fail,
    literal,
    print_evaluation,
    print_stability,
)
from dualaxis.cli.output import print_verdict as show_verdict
from dualaxis.core.errors import DesignError
from dualaxis.core.jsonio import dumps, to_jsonable

__all__ = ["certify", "evaluate"]

#: Exit status of ``certify`` when the design does not pass its certificate.
EXIT_NOT_CERTIFIED = 1


def _values(cert: Any) -> dict:
    """Candidate 0 of a certificate with ``inf`` kept (the JSON has ``null`` instead)."""
    from dataclasses import fields

    out: dict = {}
    for f in fields(cert):
        v = getattr(cert, f.name)
        if isinstance(v, str | bool):
            out[f.name] = v
            continue
        x = np.asarray(v)[0]
        out[f.name] = str(x) if isinstance(x, str) else x.item()
    return out


def _load(design):
    from dualaxis.io.design import load_design

    return load_design(design)


def _workload(d) -> Any:
    """Refuse a scenario whose simulation cannot fit; returns its estimate."""
    from dualaxis.tuning.workload import Workload, check

    samples = d.scenario.duration / d.system.sample_time + 1
    return check(
        Workload(samples=samples, series=1.0, what="the scenario"),
        "use a longer sample_time or a shorter scenario",
    )


def _status(w):
    """A spinner with the estimate while a long simulation runs (the kernel releases the
    GIL, so it keeps turning); nothing for a short one."""
    from dualaxis.tuning.workload import describe

    if w.seconds < 1.0:
        return nullcontext()
    from rich.text import Text

    return err_console.status(Text(f"simulating {describe(w)}"))


def evaluate(design: DesignArg, json_out: JsonOpt = False) -> None:
    """Simulate a design on its scenario and report axis metrics, contour error, the
    stability certificate and a verdict."""
    from dualaxis.cli.verdict import (
        certificate_line,
        conditions_line,
        contour_line,
        infinite_reasons,
        margin_lines,
        spec_lines,
    )
    from dualaxis.references.scenarios import StepScenario
    from dualaxis.tuning.evaluation import design_specification
    from dualaxis.tuning.evaluation import evaluate as evaluate_design
    from dualaxis.tuning.findings import form_findings, stiffness_findings

    try:
        d = _load(design)
        w = _workload(d)
        with _status(w):
            ev = evaluate_design(d)
    except DesignError as exc:
        fail(str(exc))
    cert, system = ev.certificate, d.system
    infinite = infinite_reasons(system, cert)
    spec = design_specification(d)
    verdicts = None
    if isinstance(d.scenario, StepScenario):
        verdicts = spec.verdicts(ev.metrics, d.scenario.amplitude)
    res = {"design": str(design), **ev.to_dict()}
    res["stability"]["infinite"] = infinite
    if verdicts is not None:
        res["spec"] = {
            "limits": {
                "rise_time": spec.rise_time,
                "settling_time": spec.settling_time,
                "overshoot": spec.overshoot,
                "steady_state_error": spec.steady_state_error,
                "steady_state_tolerance": spec.tolerance(d.scenario.amplitude),
                "settling_band": spec.band_widths(d.scenario.targets),
                "settling_band_least": spec.settling_band,
            },
            **{s: {k: bool(v[0]) for k, v in verdicts[s].items()} for s in ("x", "y")},
            "met": bool(verdicts["x"]["met"][0] and verdicts["y"]["met"][0]),
        }
    if json_out:
        typer.echo(dumps(res))
        return
    console.print(literal(design), style="bold", soft_wrap=True)
    print_evaluation(to_jsonable(res), _values(cert), infinite)
    lines = []
    if verdicts is not None:
        lines += spec_lines(system, ev.metrics, verdicts, spec, d.scenario.amplitude)
    lines += [*certificate_line(system, cert), contour_line(system, ev.metrics)]
    if ev.margins is not None:
        lines += margin_lines(ev.margins)
    lines += stiffness_findings(system, d.params)
    lines += form_findings(system, d.params)
    lines.append(
        conditions_line(system, d.scenario, "the specification is dualaxis tune's default")
    )
    show_verdict(lines, out=console)


def certify(design: DesignArg, json_out: JsonOpt = False) -> None:
    """Report the stability certificate alone (nominal stability, ‖H‖∞, γ_c, g1–g3, loop
    gain). Exit status: 0 if the design is certified (g1, g2, g3 < 1 or loop gain < 1),
    1 if it is not (an unstable or uncertified design is a result, not an error),
    2 for bad input."""
    from dualaxis.cli.verdict import certificate_line, infinite_reasons, margin_lines
    from dualaxis.stability.margins import axis_margins
    from dualaxis.tuning.evaluation import certify_design

    try:
        d = _load(design)
        cert = certify_design(d)
        margins = axis_margins(d.system, d.params_2d)
    except DesignError as exc:
        fail(str(exc))
    st = cert.to_dict(0)
    infinite = infinite_reasons(d.system, cert)
    certified = bool(cert.certified[0])
    if json_out:
        notes = [el.certificate_note() for el in d.system.elements]
        typer.echo(
            dumps(
                {
                    "design": str(design),
                    "stability": {**st, "infinite": infinite, "axis_elements": notes},
                    "margins": margins.to_dict(0),
                }
            )
        )
    else:
        console.print(literal(design), style="bold", soft_wrap=True)
        print_stability(_values(cert), infinite)
        for el in d.system.elements:  # what the certificate says of each axis element
            console.print(literal(f"axis element {el.certificate_note()}"), soft_wrap=True)
        lines = certificate_line(d.system, cert)
        lines += margin_lines(margins)
        lines.append(
            (
                certified,
                "certified (exit status 0)"
                if certified
                else f"NOT certified by either certificate (exit status {EXIT_NOT_CERTIFIED})",
            )
        )
        show_verdict(lines, out=console)
    if not certified:
        raise typer.Exit(EXIT_NOT_CERTIFIED)
