"""What the commands print: tables of an evaluation, a certificate, a comparison of tuned
designs and a gain schedule, and the one-line error.

Tables and progress go to stderr except the evaluation's (stdout), so ``--json`` leaves
stdout holding just the JSON object.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NoReturn

import typer
from rich.console import Console
from rich.table import Table

if TYPE_CHECKING:
    from rich.progress import Progress

__all__ = [
    "console",
    "err_console",
    "fail",
    "fmt",
    "print_comparison",
    "print_evaluation",
    "print_schedule",
    "print_stability",
    "progress_bar",
]

console = Console()
err_console = Console(stderr=True)


def fail(message: str, code: int = 2) -> NoReturn:
    """Print ``error: message`` on stderr (one line, never wrapped) and exit with ``code``."""
    err_console.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def progress_bar(label: str, detail: str, **settings: Any) -> Progress:
    """The commands' progress display on stderr: ``label``, the bar, ``detail`` (rich
    column templates such as ``"{task.description}"``) and the time elapsed."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn(label),
        BarColumn(),
        TextColumn(detail),
        TimeElapsedColumn(),
        console=err_console,
        **settings,
    )


def fmt(v, scale=1.0, digits=4) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return f"{v * scale:.{digits}g}"


def print_stability(st: dict) -> None:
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
        t.add_row(name, fmt(v), meaning)
    console.print(t)


def print_evaluation(res: dict) -> None:
    t = Table(title="Axis step metrics", show_header=True)
    t.add_column("axis")
    for col in ("rise time (s)", "settling 2 % (s)", "overshoot (%)", "steady-state error"):
        t.add_column(col, justify="right")
    units = {slot: res["platform"][slot].get("unit", "m") for slot in ("x", "y")}
    for slot in ("x", "y"):
        a = res["axes"][slot]
        label = f"{slot} ({res['platform'][slot]['name']})"
        if not a.get("commanded", True):
            label += " — not commanded"
        t.add_row(
            label,
            fmt(a["rise_time"]),
            fmt(a["settling_time"]),
            fmt(a["overshoot"]),
            f"{fmt(a['steady_state_error'], 1e6)} µ{units[slot]}",
        )
    console.print(t)
    c = res["contour_error"]
    # Both axes in m: µm. Mixed axes (the polisher's phi in rad): micro-units of the axes.
    u = "m" if units["x"] == units["y"] == "m" else "-units"
    line = (
        f"contour error (Eq. 1): max {fmt(c['max'], 1e6)} µ{u}, rms {fmt(c['rms'], 1e6)} µ{u}, "
        f"IAE {fmt(c['iae'], 1e6)} µ{u}·s;  cross-covariance C_xy {fmt(res['cross_covariance'])}"
        + (" m²" if u == "m" else "")
    )
    console.print(line, highlight=False)
    if "true_contour_error" in res:
        tc = res["true_contour_error"]
        console.print(
            f"true (nearest-point) contour error: max {fmt(tc['max'], 1e6)} µ{u}, "
            f"rms {fmt(tc['rms'], 1e6)} µ{u}",
            highlight=False,
        )
    print_stability(res["stability"])


def print_comparison(names: list[str], rows: list[tuple[str, list]]) -> None:
    """The table of :meth:`dualaxis.pipeline.BaselineComparison.comparison`."""
    t = Table(title="Tuned designs compared (same step, same seed)")
    t.add_column("")
    for name in names:
        t.add_column(name, justify="right")
    for label, vals in rows:
        t.add_row(label, *(fmt(v) for v in vals))
    err_console.print(t)


def print_schedule(sched) -> None:
    """Table 1 of a :class:`~dualaxis.tuning.GainSchedule`."""
    t = Table(title="Gain schedule (Table 1)")
    for c in ("θ (deg)", "kp_x", "ki_x", "kd_x", "kp_y", "ki_y", "kd_y", "Ō", "spec x", "spec y"):
        t.add_column(c, justify="right")
    for a, g, f, m in zip(
        sched.angles_deg, sched.gains, sched.fitness, sched.spec_met, strict=True
    ):
        t.add_row(f"{a:g}", *(f"{v:.4g}" for v in g), f"{f:.5g}", fmt(bool(m[0])), fmt(bool(m[1])))
    err_console.print(t)
