"""What the commands print: tables of an evaluation, a certificate, a comparison of tuned
designs and a gain schedule, verdicts, and the one-line error.

Tables and progress go to stderr except the evaluation's (stdout), so ``--json`` leaves
stdout holding just the JSON object.

Everything is printed *literally*: both consoles have rich's markup, highlighting and
emoji codes switched off, styles are applied with :class:`rich.text.Text` only, and
progress columns that show names or paths are built with ``markup=False``. A design
file called ``[v2].toml`` or ``a:b:c``, a path with ``[/`` in it, or any other user text
is shown as typed, never interpreted.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NoReturn

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

if TYPE_CHECKING:
    from rich.progress import Progress

__all__ = [
    "console",
    "eng",
    "err_console",
    "error_line",
    "fail",
    "fmt",
    "literal",
    "print_comparison",
    "print_evaluation",
    "print_schedule",
    "print_stability",
    "print_verdict",
    "progress_bar",
    "si",
]


def _console(stderr: bool) -> Console:
    return Console(stderr=stderr, markup=False, highlight=False, emoji=False)


console = _console(False)
err_console = _console(True)

# Control characters (a newline in a file name, an escape sequence) would break the
# one-line error or drive the terminal: they are shown escaped, as Python writes them.
_CONTROL = {c: repr(chr(c))[1:-1] for c in (*range(0x20), 0x7F)}


def literal(text: Any) -> str:
    """``str(text)`` with control characters escaped (``\\n``, ``\\x1b``, ...)."""
    return str(text).translate(_CONTROL)


def error_line(message: str) -> None:
    """Print ``error: message`` on stderr: one line, never wrapped, printed literally."""
    err_console.print(Text.assemble(("error:", "bold red"), " ", literal(message)), soft_wrap=True)


def fail(message: str, code: int = 2) -> NoReturn:
    """Print ``error: message`` on stderr (:func:`error_line`) and exit with ``code``."""
    error_line(message)
    raise typer.Exit(code)


def fmt(v: Any, scale: float = 1.0, digits: int = 4) -> str:
    """A table cell: ``digits`` significant digits (``%.4g``), ``inf``/``-inf``/``nan`` for
    non-finite numbers, ``—`` for a value that does not exist (``None``), yes/NO."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    x = float(v) * scale
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}g}"


def eng(v: Any, digits: int = 4) -> str:
    """Engineering notation: a mantissa in [1, 1000) with ``digits`` significant digits and
    an exponent that is a multiple of 3 (``2.221e-3``, ``90.25e-3``, ``1.623e3``)."""
    if v is None:
        return "—"
    x = float(v)
    if not math.isfinite(x):
        return fmt(x)
    if x == 0:
        return "0"
    e = 3 * math.floor(math.log10(abs(x)) / 3)
    m = x / 10.0**e
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(m))))
    text = f"{m:.{decimals}f}"
    if abs(float(text)) >= 1000:  # rounding carried into the next group: 999.96 -> 1.000e3
        e += 3
        m = x / 10.0**e
        text = f"{m:.{digits - 1}f}"
    return text if e == 0 else f"{text}e{e}"


_PREFIXES = ((1.0, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n"))


def si(v: Any, unit: str = "m", digits: int = 4) -> str:
    """A length (or angle) with the SI prefix that suits its size: ``882.6 mm``,
    ``4.25 µm``, ``12 nrad``; ``—`` if it does not exist."""
    if v is None:
        return "—"
    x = float(v)
    if not math.isfinite(x) or x == 0:
        return f"{fmt(x)} {unit}"
    for scale, prefix in _PREFIXES:
        if abs(x) >= scale:
            return f"{fmt(x / scale, digits=digits)} {prefix}{unit}"
    return f"{fmt(x, digits=digits)} {unit}"  # below a nano-unit: rounding noise, plainly


def progress_bar(label: str, detail: str, **settings: Any) -> Progress:
    """The commands' progress display on stderr: ``label``, the bar, ``detail`` (column
    templates such as ``"{task.description}"``) and the time elapsed. Both texts are
    printed literally (``markup=False``): a task named after a file shows as typed."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn(label, markup=False, style="bold"),
        BarColumn(),
        TextColumn(detail, markup=False),
        TimeElapsedColumn(),
        console=err_console,
        **settings,
    )


# --------------------------------------------------------------------------- tables

#: What each certificate quantity means, in the order printed.
_STABILITY_ROWS = (
    ("nominal_stable", "both PID loops stable without compensator"),
    ("hinf_x", "‖H_x‖∞ = ‖G_px/(1+G_px G_cx)‖∞, m/V"),
    ("hinf_y", "‖H_y‖∞, m/V"),
    ("gamma_c", "compensator gain bound γ_c"),
    ("gamma_eps", "gain bound of ε → d"),
    ("g1", "Eq. 15, must be < 1"),
    ("g2", "Eq. 17, must be < 1"),
    ("g3", "Eq. 19, must be < 1"),
    ("paper_certified", "g1, g2, g3 < 1"),
    ("loop_gain", "direct small-gain certificate, must be < 1"),
    ("loop_certified", "loop_gain < 1"),
    ("frozen_spectral", "max |eig| of the loop as simulated (delay), frozen headings"),
    ("frozen_stable", "frozen_spectral < 1: exact at each frozen heading"),
    ("gain_margin", "largest factor on the compensator keeping frozen_stable"),
    ("lmi_certified", "common Lyapunov function: any heading sequence"),
    ("lmi_reason", "the LMI's verdict"),
    ("sector_certified", "circle criterion, tanh units as they are: any heading sequence"),
    ("sector_reason", "the circle criterion's verdict"),
    ("saturation_eps", "largest |ε| of the unsaturated invariant ellipsoid (local), m"),
    ("local_certified", "proof + the test never saturates: the drive limit, locally"),
    ("local_reason", "the local certificate's verdict"),
    ("local_eps", "largest |ε| deviation about the test inside the margin ellipsoid, m"),
)


def print_stability(st: dict, infinite: dict[str, str] | None = None) -> None:
    """The certificate table. ``st`` holds the values with ``inf`` kept (not the JSON's
    ``null``); ``infinite`` says why a quantity is infinite (printed beside it)."""
    infinite = infinite or {}
    t = Table(title="Stability certificate", show_header=True)
    t.add_column("quantity")
    t.add_column("value", justify="right")
    t.add_column("meaning")
    rows = list(_STABILITY_ROWS)
    if st.get("coupled_stable") is not None:
        rows.append(("coupled_stable", "exact / linearised coupled loop"))
    for name, meaning in rows:
        if name not in st:
            continue
        why = infinite.get(name)
        value = st[name] if isinstance(st[name], str) else fmt(st[name])
        t.add_row(name, value, meaning + (f" — inf: {why}" if why else ""))
    console.print(t)


def print_evaluation(res: dict, stability: dict, infinite: dict[str, str]) -> None:
    """Tables of ``Evaluation.to_dict()`` (``res``); the certificate from ``stability``
    (``inf`` kept) with the reasons ``infinite``."""
    t = Table(title="Axis step metrics", show_header=True)
    t.add_column("axis")
    # A least settling band (a realistic specification) names the band in um per axis.
    band = res.get("spec", {}).get("limits", {})
    settle = "settling 2 % (s)"
    if band.get("settling_band_least") is not None:
        widths = band["settling_band"]
        settle = f"settling ±{widths['x'] * 1e6:.3g} / ±{widths['y'] * 1e6:.3g} um (s)"
    for col in ("rise time (s)", settle, "overshoot (%)", "steady-state error"):
        t.add_column(col, justify="right")
    units = {slot: res["platform"][slot].get("unit", "m") for slot in ("x", "y")}
    for slot in ("x", "y"):
        a = res["axes"][slot]
        label = f"{slot} ({literal(res['platform'][slot]['name'])})"
        if not a.get("commanded", True):
            label += " — not commanded"
        t.add_row(
            label,
            fmt(a["rise_time"]),
            fmt(a["settling_time"]),
            fmt(a["overshoot"]),
            si(a["steady_state_error"], units[slot]),
        )
    console.print(t)
    c = res["contour_error"]
    # Both axes in m: m. Mixed axes (the polisher's phi in rad): "units" of the axes.
    u = "m" if units["x"] == units["y"] == "m" else "units"
    console.print(
        f"contour error (Eq. 1): max {si(c['max'], u)}, rms {si(c['rms'], u)}, "
        f"IAE {si(c['iae'], u)}·s;  cross-covariance C_xy {fmt(res['cross_covariance'])}"
        + (" m²" if u == "m" else "")
    )
    if "true_contour_error" in res:
        tc = res["true_contour_error"]
        console.print(
            f"true (nearest-point) contour error: max {si(tc['max'], u)}, rms {si(tc['rms'], u)}"
        )
    print_stability(stability, infinite)


def print_verdict(
    lines: list[tuple[bool | None, str]], title: str = "verdict", out: Console | None = None
) -> None:
    """A short verdict: one line per point, ``ok`` / ``NOT`` / ``note`` in front (on
    stdout unless ``out`` is given)."""
    out = out or console
    out.print(Text(f"{title}:", style="bold"))
    for good, text in lines:
        mark = (
            ("  note  ", "yellow")
            if good is None
            else (("  ok    ", "green") if good else ("  NOT   ", "bold red"))
        )
        out.print(Text.assemble(mark, literal(text)), soft_wrap=True)


def print_comparison(
    names: list[str],
    rows: list[tuple[str, list]],
    basis: str = "same step, same seed",
    out: Console | None = None,
) -> None:
    """The table of :meth:`dualaxis.tuning.pipeline.BaselineComparison.comparison` (on
    stdout unless ``out`` is given); ``basis``: what the runs share
    (:attr:`~dualaxis.tuning.pipeline.BaselineComparison.basis`)."""
    t = Table(title=f"Tuned designs compared ({basis})")
    t.add_column("")
    for name in names:
        t.add_column(literal(name), justify="right")
    for label, vals in rows:
        t.add_row(label, *(fmt(v) for v in vals))
    (out or console).print(t)


def print_schedule(sched, out: Console | None = None) -> None:
    """Table 1 of a :class:`~dualaxis.tuning.GainSchedule` (on stdout unless ``out`` is
    given); gains in engineering notation (``90.25e-3``), so that gains of very different
    sizes keep their digits."""
    out = out or console
    from rich import box

    t = Table(
        title="Gain schedule (Table 1)",
        box=box.SIMPLE_HEAD,
        padding=(0, 0),  # the box's one-space divider separates columns: 80 columns suffice
        pad_edge=False,
        show_edge=False,
    )
    for c in ("θ°", "kp_x", "ki_x", "kd_x", "kp_y", "ki_y", "kd_y", "Ō", "x met", "y met"):
        t.add_column(c, justify="right", no_wrap=True)
    for a, g, f, m in zip(
        sched.angles_deg, sched.gains, sched.fitness, sched.spec_met, strict=True
    ):
        t.add_row(
            f"{a:g}", *(eng(v) for v in g), fmt(f, digits=3), fmt(bool(m[0])), fmt(bool(m[1]))
        )
    width = out.width
    need = t.__rich_measure__(out, out.options).maximum
    if need > width and not out.is_terminal:
        # Redirected output has no width to respect: never cut a number short.
        wide = Console(file=out.file, markup=False, highlight=False, emoji=False, width=need)
        wide.print(t)
    else:
        out.print(t)
