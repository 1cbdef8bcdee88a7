"""Case 1: no compensator, theta = -90..90 deg — our tuned Table 1 and a check of the
printed one.

Three measurements:

1. The printed Table 1 gains, simulated on the printed plants in each PID form
   (parallel, PI-D, I-PD), against the specification (:func:`check_printed_table1`).
2. A unit check: the printed gains of one axis multiplied by factors ``10**k``; for each
   angle and form, the factors with which that axis meets the specification
   (:func:`scale_scan`), and the characteristic polynomials as printed and with the X
   gains per mm (x1000) (:func:`characteristic_polynomials`).
3. Our own Table 1: the paper's EP run at every angle (:func:`tune_table1`, through
   :func:`dualaxis.tuning.tune_schedule`).

Without a compensator the two axis loops are decoupled: the angle only splits the step
between the axes, so each axis's *normalised* step metrics do not depend on theta, and an
axis the move does not command (X at +-90 deg, Y at 0 deg) has no influence on the fitness
at all. The report shows what this means for a table of "optimal gains per angle".
"""

from __future__ import annotations

import time

import numpy as np

from ..compensators import NoCompensator
from ..controllers import FORMS, PIDStructure
from ..io.jsonio import to_jsonable
from ..kernel import run, run_metrics
from ..plants import platform_preset
from ..scenarios import StepScenario
from ..stability import nominal_stable
from ..system import DualAxisSystem
from .common import (
    CaseResult,
    Claim,
    FigureItem,
    Progress,
    Settings,
    Table,
    _no_progress,
    fmt,
)
from .paper import SPEC_XY, TABLE1, table1_gains

__all__ = [
    "UNIT_FACTOR",
    "characteristic_polynomials",
    "check_printed_table1",
    "run_case1",
    "scale_scan",
    "tune_table1",
    "xy_system",
]

#: The scale factor of the unit-mismatch hypothesis: gains per mm instead of per m.
UNIT_FACTOR = 1000.0


def xy_system(
    form: str = "parallel", sample_time: float = 1e-3, compensator=None, platform="paper-xy"
):
    """The paper's X-Y platform (or another preset) with both axes in PID ``form``."""
    px, py = platform_preset(platform)
    s = PIDStructure(form=form)
    return DualAxisSystem(px, py, sample_time, s, s, compensator or NoCompensator())


_CRITERIA = ("rise_time", "settling_time", "overshoot", "steady_state_error")
_CRITERION_LABEL = {
    "rise_time": "rise time",
    "settling_time": "settling time",
    "overshoot": "overshoot",
    "steady_state_error": "steady-state error",
}


def _failures(row: dict) -> str:
    """'X: rise time, settling time; Y: steady-state error (0.25 %)' for a check row."""
    parts = []
    for ax in ("x", "y"):
        f = row[ax]["failed"]
        if f:
            txt = ", ".join(_CRITERION_LABEL[k] for k in f)
            if f == ["steady_state_error"]:
                txt += f" ({100 * row[ax]['steady_state_error']:.2g} % of the step)"
            parts.append(f"{ax.upper()}: {txt}")
    return "; ".join(parts) or "none"


def _axis_rows(m, v, i: int) -> dict:
    out = {}
    for ax in ("x", "y"):
        a = getattr(m, ax)
        out[ax] = {
            "commanded": bool(a.commanded[i]),
            "rise_time": float(a.rise_time[i]),
            "settling_time": float(a.settling_time[i]),
            "overshoot": float(a.overshoot[i]),
            "steady_state_error": float(a.steady_state_error[i]),
            "met": bool(v[ax]["met"][i]),
            "failed": [k for k in _CRITERIA if not bool(v[ax][k][i])],
        }
    return out


def check_printed_table1(
    settings: Settings, *, forms=tuple(FORMS), angles=None, x_factor: float = UNIT_FACTOR
) -> list[dict]:
    """Printed Table 1 gains (and the same with the X gains times ``x_factor``) in each
    PID form at each angle: step metrics and specification verdicts per axis.

    Returns one dict per (angle, form, variant) with keys ``angle_deg``, ``form``,
    ``variant`` (``"printed"`` or ``"x*1000"``), ``gains`` and ``x``/``y`` metrics.
    """
    angles = tuple(sorted(TABLE1)) if angles is None else tuple(angles)
    out = []
    for form in forms:
        system = xy_system(form, settings.sample_time)
        for a in angles:
            g = np.asarray(TABLE1[a], float)
            gs = g.copy()
            gs[:3] *= x_factor
            sc = StepScenario(a, 1.0, settings.step_duration)
            m = run_metrics(system, np.vstack([g, gs]), sc)
            v = SPEC_XY.verdicts(m, sc.amplitude)
            for i, variant in enumerate(("printed", f"x*{x_factor:g}")):
                out.append(
                    {
                        "angle_deg": a,
                        "form": form,
                        "variant": variant,
                        "gains": (g if i == 0 else gs).tolist(),
                        **_axis_rows(m, v, i),
                    }
                )
    return out


def scale_scan(settings: Settings, *, forms=tuple(FORMS), angles=None) -> list[dict]:
    """For each angle, form and axis: the printed gains of that axis times
    ``10**linspace(*settings.scale_exponents)`` (the other axis as printed), and which
    factors make that axis meet the specification.

    Returns dicts with ``angle_deg``, ``form``, ``axis``, ``commanded``, ``factors``,
    ``met`` (per factor), the metrics per factor, ``lo``/``hi`` (smallest and largest
    factor meeting the spec, ``None`` if none) and ``unit_factor_met`` (x1000).
    """
    lo_e, hi_e, n = settings.scale_exponents
    factors = np.unique(np.r_[np.logspace(lo_e, hi_e, int(n)), 1.0, UNIT_FACTOR])
    angles = tuple(sorted(TABLE1)) if angles is None else tuple(angles)
    out = []
    for form in forms:
        system = xy_system(form, settings.sample_time)
        for a in angles:
            g = np.asarray(TABLE1[a], float)
            sc = StepScenario(a, 1.0, settings.step_duration)
            for ax, cols in (("x", slice(0, 3)), ("y", slice(3, 6))):
                pop = np.repeat(g[None, :], factors.size, axis=0)
                pop[:, cols] *= factors[:, None]
                m = run_metrics(system, pop, sc)
                v = SPEC_XY.verdicts(m, sc.amplitude)[ax]
                am = getattr(m, ax)
                stable = np.all(nominal_stable(system, pop), axis=1)
                met = np.asarray(v["met"], bool) & stable
                ok = factors[met]
                out.append(
                    {
                        "angle_deg": a,
                        "form": form,
                        "axis": ax,
                        "commanded": bool(am.commanded[0]),
                        "factors": factors,
                        "met": met,
                        "stable": stable,
                        "rise_time": am.rise_time,
                        "settling_time": am.settling_time,
                        "overshoot": am.overshoot,
                        "steady_state_error": am.steady_state_error,
                        "lo": float(ok.min()) if ok.size else None,
                        "hi": float(ok.max()) if ok.size else None,
                        "unit_factor_met": bool(met[np.argmin(np.abs(factors - UNIT_FACTOR))]),
                        "printed_met": bool(met[np.argmin(np.abs(factors - 1.0))]),
                    }
                )
    return out


def characteristic_polynomials(gains: np.ndarray, platform: str = "paper-xy") -> list[dict]:
    """Continuous closed-loop polynomials ``s^3 + (a + K kd) s^2 + K kp s + K ki`` of each
    axis for each row of ``gains`` ``(n, 6)``, with roots (rad/s) and the slowest pole."""
    plants = platform_preset(platform)
    out = []
    for row in np.atleast_2d(gains):
        for ax, plant, g in (("x", plants[0], row[:3]), ("y", plants[1], row[3:])):
            # K / (s (s + a)) with PID kp + ki/s + kd s: s^2 (s + a) + K (kd s^2 + kp s + ki).
            den = np.polymul(plant.den, [1.0, 0.0])
            char = np.polyadd(den, np.polymul(plant.num, [g[2], g[0], g[1]]))
            roots = np.roots(char)
            out.append(
                {
                    "axis": ax,
                    "coefficients": char.tolist(),
                    "roots": roots,
                    "slowest_pole": float(np.max(roots.real)),
                }
            )
    return out


def tune_table1(settings: Settings, progress: Progress = _no_progress, *, angles=None):
    """Our Table 1: the paper's EP with no compensator at each angle.

    Returns ``(schedule, results)`` from :func:`dualaxis.tuning.tune_schedule`.
    """
    from ..tuning import tune_schedule

    angles = settings.case1_angles if angles is None else tuple(angles)
    done = [0]

    def tick(angle, result):
        done[0] += 1
        progress("Case 1: tuning Table 1", done[0], len(angles))

    progress("Case 1: tuning Table 1", 0, len(angles))
    return tune_schedule(
        angles,
        compensator="none",
        optimizer=settings.optimizer,
        seed=settings.seed,
        generations=settings.case1_generations,
        n_parents=settings.case1_parents if settings.optimizer == "ep" else None,
        n_offspring=settings.case1_offspring if settings.optimizer == "ep" else None,
        platform="paper-xy",
        sample_time=settings.sample_time,
        duration=settings.step_duration,
        form=settings.form,
        fitness=settings.fitness,
        workers=settings.workers,
        progress=tick,
    )


# --------------------------------------------------------------------------- the case


def run_case1(settings: Settings, progress: Progress = _no_progress, *, tuned=None) -> CaseResult:
    """Run Case 1. ``tuned`` may pass an already computed ``(schedule, results)`` of
    :func:`tune_table1` (Cases 2-3 reuse it)."""
    t0 = time.perf_counter()
    progress("Case 1: printed Table 1", 0, 3)
    printed = check_printed_table1(settings)
    progress("Case 1: printed Table 1", 1, 3)
    scan = scale_scan(settings)
    progress("Case 1: printed Table 1", 2, 3)
    polys = _poly_rows()
    progress("Case 1: printed Table 1", 3, 3)
    sched, results = tuned if tuned is not None else tune_table1(settings, progress)

    res = CaseResult(key="case1", title="Case 1 — no compensator, θ = −90°…90° (Table 1)")
    res.tables += [
        _table_printed(printed),
        _table_scan(scan),
        _table_polys(polys),
        _table_ours(sched, results),
    ]
    res.figures += _figures(settings, sched, results, scan)
    res.claims += _claims(settings, printed, scan, sched, results)
    res.text += _text(settings, printed, scan, sched, results)
    res.data = to_jsonable(
        {
            "printed_check": printed,
            "scale_scan": [
                {
                    k: v
                    for k, v in r.items()
                    if k
                    in (
                        "angle_deg",
                        "form",
                        "axis",
                        "lo",
                        "hi",
                        "commanded",
                        "unit_factor_met",
                        "printed_met",
                    )
                }
                for r in scan
            ],
            "schedule": sched.to_dict(),
            "tuning": [_light(r) for r in results],
        }
    )
    res.run_time = time.perf_counter() - t0
    return res


def _light(r: dict) -> dict:
    """A tuning result without its per-generation history and versions (kept short)."""
    return {k: v for k, v in r.items() if k not in ("history", "versions")}


def _poly_rows() -> list[dict]:
    rows = []
    for a in sorted(TABLE1):
        g = np.asarray(TABLE1[a], float)
        gs = g.copy()
        gs[:3] *= UNIT_FACTOR
        for variant, gg in (("printed", g), ("x*1000", gs)):
            for p in characteristic_polynomials(gg):
                if variant == "x*1000" and p["axis"] == "y":
                    continue
                rows.append({"angle_deg": a, "variant": variant, **p})
    return rows


# --------------------------------------------------------------------------- tables


def _met_str(row: dict) -> str:
    return "yes" if row["x"]["met"] and row["y"]["met"] else "no"


def _table_printed(printed: list[dict]) -> Table:
    rows = []
    for r in printed:
        for ax in ("x", "y"):
            a = r[ax]
            rows.append(
                [
                    r["angle_deg"],
                    r["form"],
                    r["variant"],
                    ax.upper(),
                    a["commanded"],
                    a["rise_time"],
                    a["settling_time"],
                    a["overshoot"],
                    a["steady_state_error"],
                    a["met"],
                ]
            )
    return Table(
        name="case1_printed_table1_check",
        title="Printed Table 1 gains on the printed plants (1 m step, spec: rise < 1.2 s, "
        "2 % settling < 2 s, overshoot < 5 %, ss error < 0.1 %)",
        columns=[
            "angle_deg",
            "form",
            "variant",
            "axis",
            "commanded",
            "rise_time_s",
            "settling_time_s",
            "overshoot_pct",
            "ss_error_m",
            "spec_met",
        ],
        rows=rows,
        note="variant x*1000: the X-axis gains multiplied by 1000 (gains per mm read as per m); "
        "an uncommanded axis only has to hold its position.",
    )


def _table_scan(scan: list[dict]) -> Table:
    rows = [
        [
            r["angle_deg"],
            r["form"],
            r["axis"].upper(),
            r["commanded"],
            r["printed_met"],
            r["lo"],
            r["hi"],
            r["unit_factor_met"],
        ]
        for r in scan
    ]
    return Table(
        name="case1_unit_scan",
        title="Scale factors k (gains of one axis times k, the other as printed) with which "
        "that axis meets the specification",
        columns=[
            "angle_deg",
            "form",
            "axis",
            "commanded",
            "met_as_printed",
            "smallest_factor_met",
            "largest_factor_met",
            "met_at_x1000",
        ],
        rows=rows,
        note="Factors on a log grid; the met range is reported by its ends (it was contiguous "
        "wherever checked in the CSV of factors).",
    )


def _table_polys(polys: list[dict]) -> Table:
    rows = [
        [
            p["angle_deg"],
            p["variant"],
            p["axis"].upper(),
            *p["coefficients"][1:],
            p["slowest_pole"],
        ]
        for p in polys
    ]
    return Table(
        name="case1_characteristic_polynomials",
        title="Continuous characteristic polynomials s³ + a₂ s² + a₁ s + a₀ of the printed Table 1 "
        "loops (and of X with gains ×1000)",
        columns=["angle_deg", "variant", "axis", "a2", "a1", "a0", "slowest_pole_rad_s"],
        rows=rows,
    )


def _table_ours(sched, results) -> Table:
    rows = []
    for a, g, r in zip(sched.angles_deg, sched.gains, results, strict=True):
        ax, ay = r["axes"]["x"], r["axes"]["y"]
        rows.append(
            [
                float(a),
                *map(float, g),
                r["fitness"]["O_bar"],
                ax["commanded"],
                ay["commanded"],
                ax["rise_time"],
                ay["rise_time"],
                ax["settling_time"],
                ay["settling_time"],
                ax["overshoot"],
                ay["overshoot"],
                r["spec"]["met"],
            ]
        )
    return Table(
        name="case1_table1_ours",
        title="Our Table 1: EP-tuned PID gains per angle, no compensator",
        columns=[
            "angle_deg",
            "kp_x",
            "ki_x",
            "kd_x",
            "kp_y",
            "ki_y",
            "kd_y",
            "fitness",
            "x_commanded",
            "y_commanded",
            "rise_x_s",
            "rise_y_s",
            "settling_x_s",
            "settling_y_s",
            "overshoot_x_pct",
            "overshoot_y_pct",
            "spec_met",
        ],
        rows=rows,
        note="x/y_commanded: whether the move along θ commands that axis; an uncommanded axis "
        "is scored on its own step (fitness.uncommanded = 'step') or only held ('hold').",
    )


# --------------------------------------------------------------------------- claims and text


def _printed_summary(printed: list[dict], angle: float) -> dict:
    out = {}
    for r in printed:
        if r["angle_deg"] != angle:
            continue
        out[f"{r['form']} {r['variant']}"] = _met_str(r)
    return out


def _claims(settings, printed, scan, sched, results) -> list[Claim]:
    claims = []
    by = {(r["angle_deg"], r["form"], r["variant"]): r for r in printed}
    for a in sorted(TABLE1):
        met_forms = [f for f in FORMS if _met_str(by[(a, f, "printed")]) == "yes"]
        met_scaled = [f for f in FORMS if _met_str(by[(a, f, "x*1000")]) == "yes"]
        px = by[(a, "parallel", "printed")]["x"]
        py = by[(a, "parallel", "printed")]["y"]
        ours = {
            "met_as_printed_in_forms": met_forms,
            "met_with_x_gains_x1000_in_forms": met_scaled,
            "parallel_x_rise_time_s": px["rise_time"],
            "parallel_y_rise_time_s": py["rise_time"],
            "parallel_x_ss_error_m": px["steady_state_error"],
            "parallel_y_ss_error_m": py["steady_state_error"],
            "parallel_failed": {
                ax: by[(a, "parallel", "printed")][ax]["failed"] for ax in ("x", "y")
            },
        }
        if met_forms:
            verdict = "reproduced"
            reason = (
                f"As printed both axes meet the specification in the {', '.join(met_forms)} form."
            )
        else:
            verdict = "not reproduced"
            row_sc = by[(a, "parallel", "x*1000")]
            scaled = (
                f"; with the X gains ×1000 it does in the {', '.join(met_scaled)} form"
                if met_scaled
                else f"; with the X gains ×1000 the parallel form still misses {_failures(row_sc)}"
            )
            reason = (
                f"As printed no PID form meets it (parallel form, {settings.step_duration:g} s step, "
                f"misses {_failures(by[(a, 'parallel', 'printed')])}){scaled}."
            )
        claims.append(
            Claim(
                id=f"table1.{a:+g}deg",
                claim=f"Table 1 gains at θ = {a:g}° meet the specification on the printed plants "
                "(rise < 1.2 s, 2 % settling < 2 s, overshoot < 5 %, zero steady-state error).",
                paper={
                    "gains": dict(
                        zip(
                            ("kp_x", "ki_x", "kd_x", "kp_y", "ki_y", "kd_y"), TABLE1[a], strict=True
                        )
                    )
                },
                ours=ours,
                verdict=verdict,
                reason=reason,
            )
        )

    # The unit-mismatch finding, in one entry.
    xs = [r for r in scan if r["axis"] == "x" and r["commanded"] and r["form"] == "parallel"]
    ys = [r for r in scan if r["axis"] == "y" and r["commanded"] and r["form"] == "parallel"]
    lo = max((r["lo"] for r in xs if r["lo"] is not None), default=None)
    hi = min((r["hi"] for r in xs if r["hi"] is not None), default=None)
    n1000 = sum(r["unit_factor_met"] for r in xs)
    ny = sum(r["printed_met"] for r in ys)
    # Transient criteria only (rise, settling, overshoot): "zero steady-state error" is read
    # as < 0.1 % at the end of the step, which slow integral action can miss by a little.
    transient = {
        "x_x1000": sum(
            not (set(by[(a, "parallel", "x*1000")]["x"]["failed"]) - {"steady_state_error"})
            for a in sorted(TABLE1)
            if by[(a, "parallel", "x*1000")]["x"]["commanded"]
        ),
        "y_printed": sum(
            not (set(by[(a, "parallel", "printed")]["y"]["failed"]) - {"steady_state_error"})
            for a in sorted(TABLE1)
            if by[(a, "parallel", "printed")]["y"]["commanded"]
        ),
    }
    claims.append(
        Claim(
            id="table1.units",
            claim="Table 1's gains are for the printed plants G_px = 171.2/(s(s+13.82)), "
            "G_py = 266.15/(s(s+12.571)) in m/V.",
            paper="Units of the gains not printed; plants in m/V.",
            ours={
                "x_factor_range_met_at_every_commanded_angle_parallel": [lo, hi]
                if lo is not None and hi is not None and lo <= hi
                else None,
                "x_met_at_x1000": f"{n1000}/{len(xs)} commanded angles",
                "y_met_as_printed": f"{ny}/{len(ys)} commanded angles",
                "transient_criteria_met": {
                    "x_x1000": f"{transient['x_x1000']}/{len(xs)}",
                    "y_printed": f"{transient['y_printed']}/{len(ys)}",
                },
            },
            verdict="not reproduced",
            reason=(
                "The Y gains work as printed at "
                f"{ny}/{len(ys)} angles, but the X gains meet the specification only when multiplied "
                f"by a factor in about [{fmt(lo)}, {fmt(hi)}] (parallel form, every commanded angle), "
                f"and ×1000 works at {n1000}/{len(xs)} — consistent with X gains printed per mm "
                f"(rise, settling and overshoot alone: X ×1000 {transient['x_x1000']}/{len(xs)}, "
                f"Y {transient['y_printed']}/{len(ys)}; the rest miss only the 0.1 % steady-state "
                f"tolerance at {settings.step_duration:g} s)."
                if lo is not None and hi is not None and lo <= hi
                else f"The X gains meet the specification at no common scale factor; ×1000 works at "
                f"{n1000}/{len(xs)} commanded angles."
            ),
        )
    )

    # 15 deg, Fig. 5.
    r15 = by.get((15.0, "parallel", "printed"))
    if r15 is not None:
        claims.append(
            Claim(
                id="case1.fig5_printed_15deg",
                claim="At θ = 15° the Case 1 design achieves the prespecified specification (Fig. 5).",
                paper="specification achieved",
                ours={
                    "x": {
                        k: r15["x"][k] for k in ("rise_time", "settling_time", "overshoot", "met")
                    },
                    "y": {
                        k: r15["y"][k] for k in ("rise_time", "settling_time", "overshoot", "met")
                    },
                },
                verdict="reproduced" if _met_str(r15) == "yes" else "not reproduced",
                reason="With the printed 15° gains (parallel form) the X axis "
                + ("meets" if r15["x"]["met"] else "misses")
                + " and the Y axis "
                + ("meets" if r15["y"]["met"] else "misses")
                + " the specification.",
            )
        )

    met = [bool(r["spec"]["met"]) for r in results]
    n_ok = sum(met)
    bad = [float(a) for a, m in zip(sched.angles_deg, met, strict=True) if not m]
    claims.append(
        Claim(
            id="case1.tuned_spec",
            claim="The EA finds PID gains that meet the specification at every angle (Case 1, Table 1).",
            paper="specification achieved at every angle",
            ours={"angles_met": f"{n_ok}/{len(met)}", "angles_not_met": bad, "run": settings.label},
            verdict="reproduced" if n_ok == len(met) else "not reproduced",
            reason=(
                f"Our EP ({settings.case1_generations} generations, {settings.case1_parents} parents) "
                f"meets it at {n_ok} of {len(met)} angles"
                + (f", not at {', '.join(f'{b:g}°' for b in bad)}." if bad else ".")
            ),
        )
    )

    spreads = []
    for r in results:
        h = r["history"]
        best, worst = h["best"][-1], h["worst"][-1]
        spreads.append(None if best is None or worst is None else best - worst)
    xi = 1e-5
    conv = [s is not None and s < xi for s in spreads]
    finite = [s for s in spreads if s is not None]
    claims.append(
        Claim(
            id="case1.convergence",
            claim="The control gains converge after 25 evolutionary generations (Case 1; stop test "
            "|Ō_max − Ō_min| < ξ = 1e-5 over the parents).",
            paper={"generations": 25, "xi": xi},
            ours={
                "generations": settings.case1_generations,
                "parents": settings.case1_parents,
                "angles_converged": f"{sum(conv)}/{len(conv)}",
                "largest_final_spread": max(finite) if finite else None,
            },
            verdict="reproduced"
            if all(conv) and settings.case1_generations <= 25
            else "not reproduced",
            reason=(
                f"After {settings.case1_generations} generations the parents' fitness spread is below "
                f"ξ at {sum(conv)} of {len(conv)} angles (largest spread {fmt(max(finite) if finite else None)})."
            ),
        )
    )
    return claims


def _text(settings, printed, scan, sched, results) -> list[str]:
    by = {(r["angle_deg"], r["form"], r["variant"]): r for r in printed}
    r15 = by.get((15.0, "parallel", "printed"))
    xs = [r for r in scan if r["axis"] == "x" and r["commanded"]]
    paras = [
        "**Printed Table 1.** Each row was simulated on the printed plants at "
        f"{1 / settings.sample_time:g} Hz for a 1 m step along its angle "
        f"({settings.step_duration:g} s), in each PID form. The Y gains give a well-damped loop "
        "that rises in about 1 s, but the X gains make the X loop far too slow: for 15° its "
        "characteristic polynomial is s³ + 13.96 s² + 0.380 s + 3.1e-4.",
    ]
    if r15 is not None:
        paras.append(
            f"At 15° (parallel form) the printed X loop has rise time {fmt(r15['x']['rise_time'])} s and "
            f"steady-state error {fmt(r15['x']['steady_state_error'])} m after {settings.step_duration:g} s; "
            f"the Y loop rises in {fmt(r15['y']['rise_time'])} s and settles in "
            f"{fmt(r15['y']['settling_time'])} s."
        )
    for form in FORMS:
        sub = [r for r in xs if r["form"] == form]
        n = sum(r["unit_factor_met"] for r in sub)
        lo = max((r["lo"] for r in sub if r["lo"] is not None), default=None)
        hi = min((r["hi"] for r in sub if r["hi"] is not None), default=None)
        rng = (
            f"factors in [{fmt(lo)}, {fmt(hi)}] work at every commanded angle"
            if lo is not None and hi is not None and lo <= hi
            else "no single factor works at every commanded angle"
        )
        paras.append(
            f"**Unit check, {form} form.** Multiplying the X gains by 1000 (gains per mm instead "
            f"of per m) makes the X axis meet the specification at {n} of {len(sub)} commanded "
            f"angles; {rng}."
        )
    hold = settings.fitness.uncommanded == "hold"
    paras.append(
        "**Our Table 1.** Without a compensator the axis loops are decoupled, so an axis's "
        "normalised step metrics are the same at every angle where it is commanded; only C_xy, "
        "weighted by cos θ sin θ, differs between angles. The variation of the gains with the "
        "angle in Table 1 (ours and, we infer, the paper's) is therefore mostly the optimiser's "
        "scatter, not a property of the problem. "
        + (
            "An uncommanded axis (X at ±90°, Y at 0°) does not enter the fitness at all here "
            "(fitness.uncommanded = 'hold'): its gains are arbitrary stabilising values."
            if hold
            else "An uncommanded axis (X at ±90°, Y at 0°) is scored on its own step of the same "
            "size (fitness.uncommanded = 'step'), so its gains are tuned too, as the paper's "
            "Table 1 implies."
        )
    )
    rises = [
        r["axes"][ax]["rise_time"]
        for r in results
        for ax in ("x", "y")
        if r["axes"][ax]["commanded"] and r["axes"][ax]["rise_time"] is not None
    ]
    n_met = sum(bool(r["spec"]["met"]) for r in results)
    if rises:
        paras.append(
            f"Our EP meets the specification at {n_met} of {len(results)} angles, with rise times "
            f"from {fmt(min(rises))} s to {fmt(max(rises))} s — far below the paper's 1.2 s bound "
            "and the printed Y loop's 1 s: the fitness rewards every reduction of the rise time and "
            "the model (like the paper's) has no limit on the drive voltage, so the search drives the "
            "gains up until overshoot or the sampled loop's stability limits them. Our gains are therefore orders of "
            "magnitude above the printed ones; they are a valid answer to the printed problem, not "
            "a practical servo design."
        )
    return paras


# --------------------------------------------------------------------------- figures


def _figures(settings, sched, results, scan) -> list[FigureItem]:
    from .plotting import new_figure

    figs = []
    # Table 1 gains, ours against printed.
    fig, axes = new_figure(2, 3, size=(12, 6.5))
    names = ("kp", "ki", "kd")
    units = ("V/m", "V/(m·s)", "V·s/m")
    printed = table1_gains()
    angles_p = np.array(sorted(TABLE1))
    ours = np.asarray(sched.gains)
    angles_o = np.asarray(sched.angles_deg)
    cmd = np.array(
        [[r["axes"]["x"]["commanded"], r["axes"]["y"]["commanded"]] for r in results], bool
    )
    for row, ax_name in enumerate(("X", "Y")):
        for col in range(3):
            ax = axes[row][col]
            j = 3 * row + col
            ax.semilogy(angles_p, printed[:, j], "s", color="C3", label="paper (printed)")
            if row == 0:
                ax.semilogy(
                    angles_p,
                    printed[:, j] * UNIT_FACTOR,
                    "s",
                    mfc="none",
                    color="C1",
                    label="paper ×1000",
                )
            c = cmd[:, row]
            ax.semilogy(angles_o[c], ours[c, j], "o-", color="C0", label="ours")
            if np.any(~c):
                ax.semilogy(
                    angles_o[~c], ours[~c, j], "x", color="0.5", label="ours (axis not commanded)"
                )
            ax.set_xlabel("contour angle θ (deg)")
            ax.set_ylabel(f"{names[col]}_{ax_name.lower()} ({units[col]})")
            ax.set_xticks(np.arange(-90, 91, 30))
            ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=7)
    axes[1][0].legend(fontsize=7)
    figs.append(
        FigureItem(
            "case1_table1_gains",
            "Table 1: PID gains per angle, ours vs printed",
            fig,
            "Compare with the paper's Table 1. Hollow squares: the printed X gains ×1000.",
        )
    )

    # Fig. 5 / Fig. 6: step responses and contour error at 15 deg (or the Case 2 angle).
    a = settings.case2_angle
    if a in list(map(float, angles_o)):
        i = list(map(float, angles_o)).index(a)
        g_ours = ours[i]
        g_pr = np.asarray(TABLE1[a], float)
        g_sc = g_pr.copy()
        g_sc[:3] *= UNIT_FACTOR
        system = xy_system(settings.form, settings.sample_time)
        sc = StepScenario(a, 1.0, settings.step_duration)
        sim = run(system, np.vstack([g_ours, g_pr, g_sc]), sc)
        tx, ty = sc.targets
        labels = ("ours (tuned)", "paper Table 1 as printed", "paper Table 1, X gains ×1000")
        styles = ("-", "--", ":")
        fig, axes = new_figure(1, 2, size=(11, 4))
        for k, (ax, sig, tgt, nm) in enumerate(
            ((axes[0][0], sim.x, tx, "X"), (axes[0][1], sim.y, ty, "Y"))
        ):
            for b in range(3):
                ax.plot(sim.t, sig[b] / tgt, styles[b], label=labels[b])
            ax.axhline(1.05, color="C3", lw=0.8, ls="--", label="5 % overshoot limit")
            ax.axhspan(0.98, 1.02, color="0.85", label="2 % band")
            ax.set_xlabel("time (s)")
            ax.set_ylabel(f"{nm} position / commanded ({tgt:.4g} m)")
            ax.set_title(f"({'ab'[k]}) {nm} axis, θ = {a:g}°")
            ax.grid(True, alpha=0.3)
        axes[0][0].legend(fontsize=7, loc="lower right")
        figs.append(
            FigureItem(
                "case1_fig5_step_responses",
                f"Fig. 5: step responses of the X and Y loops at θ = {a:g}°, no compensator",
                fig,
                "Normalised by the commanded position; compare with the paper's Fig. 5.",
            )
        )
        fig, axes = new_figure(1, 2, size=(11, 4))
        axes[0][0].plot(sim.t, sim.contour_error[0] * 1e6, label=labels[0])
        axes[0][0].plot(sim.t, sim.contour_error[2] * 1e6, ":", label=labels[2])
        axes[0][0].set_ylabel("contour error ε (µm)")
        axes[0][0].set_title("(a) ours and printed ×1000")
        axes[0][1].plot(sim.t, sim.contour_error[1] * 1e3, "--", color="C1", label=labels[1])
        axes[0][1].set_ylabel("contour error ε (mm)")
        axes[0][1].set_title("(b) printed Table 1 gains")
        for ax in (axes[0][0], axes[0][1]):
            ax.set_xlabel("time (s)")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
        figs.append(
            FigureItem(
                "case1_fig6_contour_error",
                f"Fig. 6: contour error (Eq. 1) without compensator at θ = {a:g}°",
                fig,
                "Compare with the paper's Fig. 6.",
            )
        )

    # Unit scan at the Case 2 angle.
    sub = [r for r in scan if r["axis"] == "x" and r["angle_deg"] == a]
    if sub:
        fig, axes = new_figure(1, 4, size=(14, 3.6))
        keys = (
            ("rise_time", "rise time (s)", 1.2),
            ("settling_time", "2 % settling time (s)", 2.0),
            ("overshoot", "overshoot (%)", 5.0),
            ("steady_state_error", "steady-state error (m)", 1e-3),
        )
        for col, (key, label, limit) in enumerate(keys):
            ax = axes[0][col]
            for r in sub:
                y = np.asarray(r[key], float)
                y = np.where(np.isfinite(y) & r["stable"], y, np.nan)
                if key == "overshoot":
                    ax.semilogx(r["factors"], y, label=r["form"])
                else:
                    ax.loglog(r["factors"], y, label=r["form"])
            ax.axhline(limit, color="C3", ls="--", lw=0.8, label="specification")
            ax.axvline(UNIT_FACTOR, color="0.3", ls=":", lw=0.8, label="×1000")
            ax.set_xlabel("scale factor on the printed X gains")
            ax.set_ylabel(label)
            ax.grid(True, which="both", alpha=0.3)
        axes[0][0].legend(fontsize=7)
        figs.append(
            FigureItem(
                "case1_unit_scan",
                f"Unit check: X-axis step metrics at θ = {a:g}° against a scale factor on the printed X gains",
                fig,
                "A rise time missing from the plot means 90 % was not reached within the step; "
                "factors at which the sampled loop is unstable are left out.",
            )
        )
    return figs
