"""The short verdict that ends ``evaluate`` and every ``tune``: is the specification met
per axis, does the certificate pass, how large is the contour error, and under which
conditions. Each line is ``(good, text)`` with ``good`` ``True``/``False`` or ``None``
for a plain note (see :func:`dualaxis.cli.output.print_verdict`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dualaxis.cli.output import fmt, si

__all__ = [
    "beyond",
    "certificate_line",
    "conditions_line",
    "contour_line",
    "infinite_reasons",
    "margin_lines",
    "spec_lines",
]

Line = tuple[bool | None, str]


def _unit(system: Any, slot: str) -> str:
    return str(getattr(getattr(system, f"plant_{slot}"), "unit", "m"))


def _axis_name(system: Any, slot: str) -> str:
    name = str(getattr(system, f"plant_{slot}").name)
    return slot.upper() if name.upper() == slot.upper() else f"{slot.upper()} ({name})"


def beyond(value: float, limit: float, digits: int = 3) -> str:
    """``value`` with enough significant digits (at least ``digits``) to differ from
    ``limit`` as printed: a settling time of 2.0017 s against a 2 s limit reads
    ``2.002``, never ``2 s ≥ 2 s``."""
    text = fmt(value, digits=digits)
    while digits < 12 and value != limit and float(text) == float(fmt(limit, digits=digits)):
        digits += 1
        text = fmt(value, digits=digits)
    return text


def _settling_text(spec: Any) -> str:
    """``"2 % settling"``, or with a least band ``"settling (±max(2 % of the step, 5 um))"``."""
    if getattr(spec, "settling_band", None) is None:
        return "2 % settling"
    return f"settling (±{spec.describe_band()})"


def _band_text(spec: Any) -> str:
    """``"±2 %"``, or ``"±(2 % of the step, at least 5 um)"``."""
    if getattr(spec, "settling_band", None) is None:
        return "±2 %"
    return f"±({spec.describe_band()})"


def spec_lines(
    system: Any, metrics: Any, verdicts: dict, spec: Any, amplitude: float
) -> list[Line]:
    """One line per axis: met, or which criteria fail and by how much."""
    lines: list[Line] = []
    limits = (
        f"rise < {spec.rise_time:g} s, {_settling_text(spec)} < {spec.settling_time:g} s, "
        f"overshoot < {spec.overshoot:g} %, steady-state error < {spec.describe_tolerance()}"
    )
    for slot in ("x", "y"):
        a = getattr(metrics, slot)
        v = verdicts[slot]
        name = _axis_name(system, slot)
        unit = _unit(system, slot)
        if not bool(a.commanded[0]):
            what = "not commanded (holds its position)"
        else:
            what = "commanded"
        if bool(v["met"][0]):
            lines.append((True, f"specification met on {name}, {what} ({limits})"))
            continue
        bad = []
        rt, st = float(a.rise_time[0]), float(a.settling_time[0])
        if not bool(v["rise_time"][0]):
            bad.append(
                f"rise time {beyond(rt, spec.rise_time)} s ≥ {spec.rise_time:g} s"
                if math.isfinite(rt)
                else "never rises to 90 % of the step"
            )
        if not bool(v["settling_time"][0]):
            bad.append(
                f"settling time {beyond(st, spec.settling_time)} s ≥ {spec.settling_time:g} s"
                if math.isfinite(st)
                else f"never settles in the {_band_text(spec)} band"
            )
        if not bool(v["overshoot"][0]):
            os_ = float(a.overshoot[0])
            bad.append(f"overshoot {beyond(os_, spec.overshoot)} % ≥ {spec.overshoot:g} %")
        if not bool(v["steady_state_error"][0]):
            e = float(a.steady_state_error[0])
            share = 100 * e / abs(amplitude)
            bad.append(
                f"steady-state error {si(e, unit, 3)} ({fmt(share, digits=3)} % of the step) "
                f"≥ {spec.describe_tolerance()}"
            )
        lines.append((False, f"specification NOT met on {name}: " + "; ".join(bad)))
    return lines


def certificate_line(system: Any, cert: Any, certificate: str = "paper") -> list[Line]:
    """Whether the certificates pass, with their numbers: the one ``certificate`` names
    (``"paper"``: g1-g3; ``"loop"``: the direct loop gain) first, then the other."""
    nominal = bool(cert.nominal_stable[0])
    if not system.compensator.active:
        return [
            (
                nominal,
                "no compensator: the certificate is nominal stability, "
                + ("both PID loops are stable" if nominal else "a PID loop is UNSTABLE"),
            )
        ]
    g = [float(getattr(cert, k)[0]) for k in ("g1", "g2", "g3")]
    gs = ", ".join(f"g{i + 1} = {fmt(v, digits=3)}" for i, v in enumerate(g))
    paper_ok = bool(cert.paper_certified[0])
    paper = (
        paper_ok,
        f"the paper's certificate {'passes' if paper_ok else 'does NOT pass'}: {gs} (each must be < 1)",
    )
    loop_gain = float(cert.loop_gain[0])
    if math.isnan(loop_gain):  # not computed (the tuner's screening path)
        return [paper]
    loop_ok = bool(cert.loop_certified[0])
    loop = (
        loop_ok,
        f"the direct loop-gain certificate {'passes' if loop_ok else 'does NOT pass'}: "
        f"loop gain {fmt(loop_gain, digits=3)} (must be < 1)",
    )
    lines: list[Line] = [loop, paper] if certificate == "loop" else [paper, loop]
    spectral = float(cert.frozen_spectral[0])
    if not math.isnan(spectral):
        local = " (linearised at the origin: local)" if cert.frozen_local else ""
        frozen_ok = bool(cert.frozen_stable[0])
        margin = float(cert.gain_margin[0])
        # NaN: the margin was not computed (a tuner's certificate skips its bisection).
        margin_text = (
            "" if math.isnan(margin) else f", compensator gain margin {fmt(margin, digits=3)}"
        )
        lines.append(
            (
                frozen_ok,
                f"the frozen-heading verdict (delay included){local} "
                f"{'passes' if frozen_ok else 'does NOT pass'}: spectral radius "
                f"{spectral:.6f}{margin_text}",
            )
        )
        reason = str(cert.lmi_reason[0])
        if reason != "not computed":
            lines.append((bool(cert.lmi_certified[0]), f"the any-heading LMI proof: {reason}"))
        sreason = str(cert.sector_reason[0])
        if sreason != "not computed" and not system.compensator.linear:
            lines.append(
                (bool(cert.sector_certified[0]), f"the circle criterion (tanh units): {sreason}")
            )
        sat = float(cert.saturation_eps[0])
        if not math.isnan(sat):
            lines.append(
                (None, f"the drive limit, locally: no command saturates while |ε| and the state "
                       f"stay in the invariant ellipsoid (|ε| up to {si(sat, 'm', 3)})")
            )  # fmt: skip
        lreason = str(cert.local_reason[0])
        if not lreason.startswith("not computed"):
            lines.append(
                (bool(cert.local_certified[0]), f"the drive limit along the test: {lreason}")
            )
    if certificate in ("frozen", "lmi", "sector", "local"):
        lines = lines[2:] + lines[:2]
    return lines


def contour_line(system: Any, metrics: Any) -> Line:
    c = metrics.contour
    units = sorted({_unit(system, s) for s in ("x", "y")})
    mx, iae = float(c["max"][0]), float(c["iae"][0])
    if len(units) == 1:
        u = units[0]
        return None, f"contour error (Eq. 1): max {si(mx, u, 3)}, IAE {si(iae, u, 3)}·s"
    mixed = " and ".join(units)  # the polisher: phi in rad beside X in m
    return (
        None,
        f"contour error (Eq. 1, {mixed} mixed, SI): max {fmt(mx, digits=3)}, "
        f"IAE {fmt(iae, digits=3)} ·s",
    )


def conditions_line(system: Any, scenario: Any, extra: str = "", move: str | None = None) -> Line:
    """The conditions the numbers hold under: the move (``scenario``'s and its duration,
    or ``move`` as given: the contour tests of a contour tune), the sample time, the
    command limit and whether the drives are ideal."""
    import math

    sc = scenario
    h = system.sample_time
    unit = _unit(system, "x")
    if move is not None:
        text = f"conditions: {move}, at a sample time of {si(h, 's')}"
    else:
        if getattr(sc, "kind", "") == "step":
            move = f"a {si(sc.amplitude, unit)} step along {fmt(sc.angle_deg)}°"
        else:
            move = f"the {getattr(sc, 'name', 'trajectory')} trajectory"
        text = f"conditions: {move}, {fmt(sc.duration)} s at a sample time of {si(h, 's')}"
    limits = [v for v in system.command_limits() if math.isfinite(v)]
    text += f", command limit ±{fmt(max(limits))} V" if limits else ", unlimited command"
    binds = system.command_limit_binds()
    forced = [
        f"{slot.upper()}: force limit {fmt(p.mechanics.force_limit)} N / "
        f"{fmt(p.mechanics.force_constant)} N/V"
        for slot, p, b in (("x", system.plant_x, binds[0]), ("y", system.plant_y, binds[1]))
        if b == "force"
    ]
    text += f" ({'; '.join(forced)})" if forced else ""
    if system.ideal_drives:
        text += ", ideal drives"
    else:
        parts = [
            name
            for name, on in (
                ("DAC", any(d.dac_bits is not None for d in (system.drive_x, system.drive_y))),
                (
                    "slew limit",
                    any(d.slew_rate is not None for d in (system.drive_x, system.drive_y)),
                ),
                ("encoder", any(d.encoder_resolution for d in (system.drive_x, system.drive_y))),
                ("delay", any(d.delay for d in (system.drive_x, system.drive_y))),
                ("noise", any(d.noise_std > 0 for d in (system.drive_x, system.drive_y))),
            )
            if on
        ]
        text += f", realistic drives ({', '.join(parts)})"
    frictions = sorted({f.model for f in (system.friction_x, system.friction_y) if f.active})
    text += f", {'/'.join(frictions)} friction" if frictions else ", no friction"
    loads = [a for a in ("x", "y") if getattr(sc, f"load_{a}", None) is not None]
    if loads:
        text += f", load on {' and '.join(a.upper() for a in loads)}"
    if system.compensator.active:
        text += f", {system.compensator.kind} compensator"
    else:
        text += ", no compensator"
    return None, text + (f"; {extra}" if extra else "")


def infinite_reasons(system: Any, cert: Any, i: int = 0) -> dict[str, str]:
    """Why each infinite certificate quantity of candidate ``i`` is infinite."""
    out: dict[str, str] = {}

    def val(name: str) -> float:
        return float(np.asarray(getattr(cert, name))[i])

    nominal = {s: bool(np.asarray(getattr(cert, f"nominal_stable_{s}"))[i]) for s in ("x", "y")}
    for s in ("x", "y"):
        if math.isinf(val(f"hinf_{s}")):
            out[f"hinf_{s}"] = (
                f"the {s.upper()} loop is unstable without compensator"
                if not nominal[s]
                else "the norm overflows double precision (extreme gains)"
            )
    comp = system.compensator
    if math.isinf(val("gamma_eps")):
        if getattr(comp, "integral", False):
            out["gamma_eps"] = "integral action: ki h z/(z-1) has unbounded gain at zero frequency"
        else:
            out["gamma_eps"] = "the compensator's gain from ε to d is unbounded"
    if math.isinf(val("gamma_c")):
        out["gamma_c"] = "the compensator's parameters overflow double precision"
    unstable = [s.upper() for s in ("x", "y") if not nominal[s]]
    for k, (hname, own) in {
        "g1": ("hinf_x", None),
        "g2": ("hinf_y", None),
        "g3": (None, None),
    }.items():
        del own
        if not math.isinf(val(k)):
            continue
        if unstable:
            out[k] = f"the {' and '.join(unstable)} loop is not nominally stable"
        elif "gamma_eps" in out:
            out[k] = "γ_ε is infinite"
        elif k == "g3" and (val("g1") >= 1 or val("g2") >= 1):
            out[k] = "Eq. 19 is defined only when g1 < 1 and g2 < 1"
        elif hname is not None and hname in out:
            out[k] = f"‖H_{hname[-1]}‖∞ is infinite"
        else:
            out[k] = "the product overflows double precision"
    if math.isinf(val("loop_gain")):
        if unstable:
            out["loop_gain"] = f"the {' and '.join(unstable)} loop is not nominally stable"
        elif "gamma_eps" in out:
            out["loop_gain"] = "the angle varies and the bound goes through γ_ε, which is infinite"
        else:
            out["loop_gain"] = "the gain overflows double precision"
    return out


def margin_lines(margins: Any, i: int = 0) -> list[Line]:
    """One line per axis: gain, phase and disk margins, Ms, Mt and ||KS|| of its loop as
    simulated (:mod:`dualaxis.stability.margins`); a note, not a pass/fail, unless the
    axis loop is unstable."""
    out: list[Line] = []
    for slot in ("x", "y"):
        r = getattr(margins, slot).row(i)
        if not r["stable"]:
            out.append((False, f"{slot.upper()} margins: the axis loop is UNSTABLE"))
            continue

        def num(v: float | None, digits: int = 3) -> str:
            return "inf" if v is None else fmt(v, digits=digits)

        def hz(v: float | None) -> str:
            return "" if v is None else f" at {v / (2 * math.pi):.3g} Hz"

        out.append(
            (
                None,
                f"{slot.upper()} margins: GM {num(r['gain_margin'])}{hz(r['gain_margin_frequency'])}, "
                f"PM {num(r['phase_margin'])} deg{hz(r['phase_margin_frequency'])}, "
                f"disk {num(r['disk_margin'])} (±{num(r['disk_phase_margin'])} deg), "
                f"Ms {num(r['ms'])}, Mt {num(r['mt'])}, ‖KS‖ {si(r['ks'], 'V/m')}",
            )
        )
    return out
