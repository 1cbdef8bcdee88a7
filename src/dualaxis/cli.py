"""The ``dualaxis`` command line: a thin layer over the Python API.

Every command turns bad input into one line on stderr (``error: ...``) and exit
status 2; it never prints a traceback and never leaves a half-written result file.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from .errors import DesignError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Robust contour-error control design for dual-axis (X-Y) motion platforms.",
    pretty_exceptions_enable=False,
)
console = Console()
err_console = Console(stderr=True)


def _fail(message: str, code: int = 2) -> None:
    err_console.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _clean(o):
    """Replace non-finite floats by None so the output is strict JSON."""
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_clean(v) for v in o]
    return o


def dumps(obj) -> str:
    """Strict JSON (no NaN/Infinity tokens) with numpy values converted."""
    return json.dumps(_clean(json.loads(json.dumps(obj, default=_json_default))), indent=2)


def _fmt(v, scale=1.0, digits=4) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return f"{v * scale:.{digits}g}"


def _print_stability(st: dict) -> None:
    t = Table(title="Stability certificate", show_header=True)
    t.add_column("quantity")
    t.add_column("value", justify="right")
    t.add_column("meaning")
    rows = [
        ("nominal_stable", st["nominal_stable"], "both PID loops stable without compensator"),
        ("hinf_x", st["hinf_x"], "‖H_x‖∞ = ‖G_px/(1+G_px G_cx)‖∞, m/V"),
        ("hinf_y", st["hinf_y"], "‖H_y‖∞, m/V"),
        ("gamma_c", st["gamma_c"], "compensator gain bound γ_c"),
        ("gamma_eps", st.get("gamma_eps"), "gain bound of ε → d"),
        ("g1", st["g1"], "Eq. 15, must be < 1"),
        ("g2", st["g2"], "Eq. 17, must be < 1"),
        ("g3", st["g3"], "Eq. 19, must be < 1"),
        ("paper_certified", st.get("paper_certified"), "g1, g2, g3 < 1"),
        ("loop_gain", st["loop_gain"], "direct small-gain certificate, must be < 1"),
        ("loop_certified", st.get("loop_certified"), "loop_gain < 1"),
    ]
    if st.get("coupled_stable") is not None:
        rows.append(("coupled_stable", st["coupled_stable"], "exact / linearised coupled loop"))
    for name, v, meaning in rows:
        t.add_row(name, _fmt(v), meaning)
    console.print(t)


def _print_evaluation(res: dict) -> None:
    t = Table(title="Axis step metrics", show_header=True)
    t.add_column("axis")
    for col in ("rise time (s)", "settling 2 % (s)", "overshoot (%)", "steady-state error (µm)"):
        t.add_column(col, justify="right")
    for slot in ("x", "y"):
        a = res["axes"][slot]
        label = f"{slot} ({res['platform'][slot]['name']})"
        if not a.get("commanded", True):
            label += " — not commanded"
        t.add_row(
            label,
            _fmt(a["rise_time"]),
            _fmt(a["settling_time"]),
            _fmt(a["overshoot"]),
            _fmt(a["steady_state_error"], 1e6),
        )
    console.print(t)
    c = res["contour_error"]
    line = (
        f"contour error (Eq. 1): max {_fmt(c['max'], 1e6)} µm, rms {_fmt(c['rms'], 1e6)} µm, "
        f"IAE {_fmt(c['iae'], 1e6)} µm·s;  cross-covariance C_xy {_fmt(res['cross_covariance'])} m²"
    )
    console.print(line, highlight=False)
    if "true_contour_error" in res:
        tc = res["true_contour_error"]
        console.print(
            f"true (nearest-point) contour error: max {_fmt(tc['max'], 1e6)} µm, "
            f"rms {_fmt(tc['rms'], 1e6)} µm",
            highlight=False,
        )
    _print_stability(res["stability"])


DesignArg = Annotated[Path, typer.Argument(help="TOML design file.", show_default=False)]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of tables.")]


@app.command()
def evaluate(design: DesignArg, json_out: JsonOpt = False) -> None:
    """Simulate a design on its scenario and report axis metrics, contour error and the
    stability certificate."""
    from .design import load_design
    from .evaluation import evaluate_design

    try:
        res = evaluate_design(load_design(design))
    except DesignError as exc:
        _fail(str(exc))
    res = {"design": str(design), **res}
    if json_out:
        typer.echo(dumps(res))
    else:
        console.print(f"[bold]{design}[/]")
        _print_evaluation(_clean(res))


@app.command()
def certify(design: DesignArg, json_out: JsonOpt = False) -> None:
    """Report the stability certificate alone (nominal stability, ‖H‖∞, γ_c, g1–g3,
    loop gain)."""
    from .design import load_design
    from .evaluation import certify_design

    try:
        st = certify_design(load_design(design))
    except DesignError as exc:
        _fail(str(exc))
    if json_out:
        typer.echo(dumps({"design": str(design), "stability": st}))
    else:
        console.print(f"[bold]{design}[/]")
        _print_stability(_clean(st))


def main() -> None:
    """Console-script entry point: no traceback ever reaches the user."""
    try:
        app()
    except KeyboardInterrupt:
        err_console.print("interrupted")
        sys.exit(130)
    except DesignError as exc:  # raised outside a command's own handler
        err_console.print(f"[bold red]error:[/] {exc}", highlight=False)
        sys.exit(2)
    except Exception as exc:  # pragma: no cover - a bug; still no traceback for the user
        err_console.print(
            f"[bold red]internal error:[/] {type(exc).__name__}: {exc} "
            "(please report this with the design file)",
            highlight=False,
        )
        sys.exit(70)


if __name__ == "__main__":  # pragma: no cover
    main()
