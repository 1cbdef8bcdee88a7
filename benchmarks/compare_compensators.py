"""What the cross-coupling compensator buys on the realistic table, measured (issue 10, item 6).

On ``paper-xy-rigid`` (SI plants, +-10 V, 16-bit DAC, one-sample delay, 1 um encoder, LuGre
friction on both axes, 1 kHz) three designs are tuned on the same ISO 230-4 circular
test -- R = 50 mm at 2 m/min, clockwise and counter-clockwise, 90 deg over-runs,
trapezoidal feed at 0.5 m/s^2 -- with the same objective (the worse direction's peak
nearest-point contour error over the evaluated turn, :class:`dualaxis.tuning.ContourObjective`),
the same optimiser, budget and seed, in the contour box of
:func:`dualaxis.tuning.contour_bounds` with the position-loop gain capped at
``Kv <= 67 1/s`` (the top of the 20-67 1/s of an ISG CNC example, FIELD-NOTES: the
stiffness a machine's structure allows, which the rigid-body model does not know; the
compensators' boxes are wide enough that the certificate, not the box, binds them):

``none``    the two PID loops alone;
``pid``     plus Koren's cross-coupling controller (the PD CCC of ``--compensator pid``);
``neural``  plus the paper's neural compensator (2-3-1).

The compensated runs start from the uncompensated run's PID gains (as ``dualaxis tune
--baseline``) with the compensator at the best *certified* point of a scan of its gain
(Koren's ``kp_c`` with ``kd_c = 0``; the network's small-signal gain with one hidden
unit), evaluated first, so each can only add to what the PID loops already do and to
what the scan found; every design must pass the stability certificate over every
heading of the circle. (From the tuner's own start near "no compensation" -- the bottom
of a log box for Koren's gains -- CMA-ES does not reach gains of 1e3 V/m within the
budget.) Then all three are
evaluated with the analyses of ``dualaxis contour`` (:mod:`dualaxis.contour_tests`) on the
circle they were tuned on (ISO 230-4 figures, reversal spikes) and on a 90 deg corner
they were *not* tuned on (20 mm legs at the same feed, Grbl-blended: peak contour error
at the corner, settling along the exit leg to 1 um).

The scans (at the uncompensated design's PID gains, over a range far wider than the
tuner's box) give the circle's cost and the certificate's verdict along each
compensator's gain: what the certificate leaves of the compensator.

Writes ``compare.json`` (every figure, the conditions, the designs) and ``compare.md``
(the table) into ``--out``, and the three designs as TOML. A script, not a test::

    python benchmarks/compare_compensators.py [--seed 1] [--evaluations 17500] [--kv-max 67]
        [--step-constraints] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

PLATFORM = "paper-xy-rigid"
RADIUS = 0.05  # m
FEED = 2.0 / 60.0  # m/s
ACCEL = 0.5  # m/s^2
OVERRUN = 90.0  # deg
CORNER_ANGLE = 90.0  # deg, included
CORNER_LEG = 0.02  # m
SETTLING_BANDS = (1e-6, 1e-5)  # m: the contour tests' default band, and 10 um
KINDS = ("none", "pid", "neural")


def um(v) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{1e6 * v:.2f}"


def problem_of(kind: str, form: str, step_constraints: bool, kv_max: float | None):
    """The tuning problem of one compensator kind on the circle."""
    from dualaxis.tuning import ContourObjective, TuningProblem, contour_bounds

    objective = ContourObjective.from_tests(
        ["circle"],
        feed=FEED,
        accel=ACCEL,
        radius=RADIUS,
        overrun_deg=OVERRUN,
        step_constraints=step_constraints,
    )
    prob = TuningProblem.paper(15.0, kind, platform=PLATFORM, form=form)
    bounds = contour_bounds(prob.system, duration=prob.scenario.duration, kv_max=kv_max)
    return replace(prob, objective=objective, bounds=bounds)


#: Gains of the scans, V/m: Koren's kp_c (kd_c = 0); the network's small-signal gain
#: w2_1 w1_11 psi'(0) with one hidden unit (w2_1 = 1 V, w1_11 = gain, the rest 0).
SCAN_GAINS = np.r_[0.0, np.logspace(0.0, 5.5, 12)]


def scan(kind: str, pid_gains: np.ndarray, prob) -> list[dict]:
    """Cost J of the circle and the certificate along the compensator's gain at the
    uncompensated design's PID gains, over a range far wider than the tuner reaches
    from its start near "no compensation"."""
    b = prob.bounds
    rows = []
    for g in SCAN_GAINS:
        c = np.clip(np.zeros(b.dim - 6), b.lower[6:], b.upper[6:])
        if kind == "pid":
            c[0] = max(g, b.lower[6])
        else:
            names = prob.system.param_names[6:]
            c[names.index("c_w1_11")] = g
            c[names.index("c_w2_1")] = 1.0 if g > 0 else 0.0
        rows.append(np.r_[pid_gains[:6], c])
    x = np.array(rows)
    ev = prob.evaluate(x)
    cert = ev.certificate
    assert cert is not None and ev.path is not None
    return [
        {
            "gain_V_per_m": float(g),
            "params": [float(v) for v in x[i]],
            "J": float(ev.indices["J"][i]),
            "g_max": float(max(cert.g1[i], cert.g2[i], cert.g3[i])),
            "certified": bool(cert.paper_certified[i]),
            "coupled_stable": bool(cert.coupled_stable[i]),
        }
        for i, g in enumerate(SCAN_GAINS)
    ]


def tune_three(
    seed: int, evaluations: int, form: str, step_constraints: bool, kv_max: float | None
) -> tuple[dict, dict]:
    """The three tuned runs, ``{kind: (TuneResult, wall)}``, and the compensators' scans.

    The compensated runs start from the uncompensated run's PID gains with the
    compensator at the best *certified* point of its scan (itself evaluated: CMA-ES's
    injected start), so each can only improve on the PID design and on its scan."""
    from dualaxis.tuning import CMAES_WARM_SIGMA, tune

    runs, scans = {}, {}
    none_params = None
    for kind in KINDS:
        prob = problem_of(kind, form, step_constraints, kv_max)
        settings = None
        if none_params is not None:
            scans[kind] = scan(kind, none_params, prob)
            inside = prob.bounds.contains(np.array([r["params"] for r in scans[kind]]))
            ok = [
                r
                for r, i in zip(scans[kind], inside, strict=True)
                if i and r["certified"] and np.isfinite(r["J"])
            ]
            x0 = np.array(min(ok, key=lambda r: r["J"])["params"])
            settings = {"x0": x0, "sigma0": CMAES_WARM_SIGMA, "inject": x0[None, :]}
        t0 = time.perf_counter()
        res = tune(
            prob,
            optimizer="cmaes",
            seed=seed,
            evaluations=evaluations,
            platform=PLATFORM,
            settings=settings,
        )
        wall = time.perf_counter() - t0
        print(
            f"  {kind:7s} tuned in {wall:6.1f} s ({res.optimization.evaluations} evaluations): "
            f"J = {res.evaluation.indices['J'][0]:.4g}, certified {res.certified()}, "
            f"step spec met {res.spec_met()}",
            flush=True,
        )
        runs[kind] = (res, wall)
        if kind == "none":
            none_params = res.params
    return runs, scans


def evaluate(design, conditions: dict) -> dict:
    """The circle and the corner of ``design``, with the analyses of ``dualaxis contour``."""
    from dualaxis.contour_tests.plans import plan_test, run_plan

    circle = run_plan(
        design,
        plan_test("circle", feed=FEED, accel=ACCEL, radius=RADIUS, overrun_deg=OVERRUN),
        conditions,
    )
    corners = {
        tol: run_plan(
            design,
            plan_test(
                "corner",
                feed=FEED,
                accel=ACCEL,
                size=CORNER_LEG,
                angle_deg=CORNER_ANGLE,
                tolerance=tol,
            ),
            conditions,
        )
        for tol in SETTLING_BANDS
    }
    return {"circle": circle, "corner": corners[SETTLING_BANDS[0]], "corners": corners}


def rows_of(kind: str, res, wall: float, ev: dict) -> dict:
    c, k = ev["circle"], ev["corner"]
    row: dict = {"compensator": kind}
    for run in (c.cw, c.ccw):
        spikes = {f"{s.axis}@{s.reversal_angle_deg:g}": s.height_m for s in run.spikes}
        row[f"spike_max_{run.direction}_m"] = max((abs(v) for v in spikes.values()), default=None)
        row[f"spikes_{run.direction}_m"] = spikes
        row[f"G_{run.direction}_m"] = run.circular_error
        row[f"F_max_{run.direction}_m"] = run.radial_error_max
        row[f"F_min_{run.direction}_m"] = run.radial_error_min
        row[f"closure_{run.direction}_m"] = run.closure
    row["Gb_m"] = c.bidirectional_circular_error
    row["D_m"] = c.mean_bidirectional_radial_error
    corner = k.corners[0]
    row["corner_peak_m"] = corner.peak_contour_error
    row["corner_side"] = corner.side
    row["corner_settled"] = corner.settled
    for tol, test in ev["corners"].items():
        c0 = test.corners[0]
        tag = f"{round(tol * 1e6):d}um"
        row[f"corner_settling_time_{tag}_s"] = c0.settling_time if c0.settled else None
        row[f"corner_settling_distance_{tag}_m"] = c0.settling_distance if c0.settled else None
    row["corner_path_max_m"] = k.profile.max
    row["J"] = float(res.evaluation.indices["J"][0])
    row["certified"] = res.certified()
    row["step_spec_met"] = res.spec_met()
    m = res.evaluation.metrics
    row["overshoot_x"] = float(m.x.overshoot[0])
    row["overshoot_y"] = float(m.y.overshoot[0])
    row["tune_wall_s"] = wall
    row["evaluations"] = res.optimization.evaluations
    row["params"] = dict(zip(res.problem.system.param_names, map(float, res.params), strict=True))
    return row


def scan_markdown(scans: dict[str, list[dict]]) -> str:
    kinds = list(scans)
    head = "| gain (V/m) | " + " | ".join(
        f"`{k}`: worse max \\|d\\| (µm), max(g1, g2, g3), certified" for k in kinds
    )
    out = [head + " |", "|---|" + "---|" * len(kinds)]
    for i, g in enumerate(SCAN_GAINS):
        cells = []
        for k in kinds:
            r = scans[k][i]
            cells.append(
                f"{10.0 * r['J']:.1f}, {r['g_max']:.3g}, {'yes' if r['certified'] else '**no**'}"
            )
        out.append(f"| {g:.3g} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def markdown(rows: list[dict], conditions: dict) -> str:
    def line(label, f):
        return f"| {label} | " + " | ".join(f(r) for r in rows) + " |"

    def ms(v):
        return "not settled" if v is None else f"{1e3 * v:.0f} ms"

    def mm(v):
        return "—" if v is None else f"{1e3 * v:.2f} mm"

    head = "| | " + " | ".join(f"`{r['compensator']}`" for r in rows) + " |"
    sep = "|---|" + "---|" * len(rows)
    out = [
        head,
        sep,
        "| **circle (tuned on)**, µm | |" + " |" * (len(rows) - 1),
        line("largest reversal spike, cw", lambda r: um(r["spike_max_cw_m"])),
        line("largest reversal spike, ccw", lambda r: um(r["spike_max_ccw_m"])),
        line("circular error G, cw", lambda r: um(r["G_cw_m"])),
        line("circular error G, ccw", lambda r: um(r["G_ccw_m"])),
        line("bi-directional circular error G(b)", lambda r: um(r["Gb_m"])),
        line(
            "radial error F (max / min), cw",
            lambda r: f"{um(r['F_max_cw_m'])} / {um(r['F_min_cw_m'])}",
        ),
        line(
            "radial error F (max / min), ccw",
            lambda r: f"{um(r['F_max_ccw_m'])} / {um(r['F_min_ccw_m'])}",
        ),
        line("mean bi-directional radial error D", lambda r: um(r["D_m"])),
        "| **90° corner (not tuned on)** | |" + " |" * (len(rows) - 1),
        line("peak contour error at the corner, µm", lambda r: um(r["corner_peak_m"])),
        line("side", lambda r: r["corner_side"]),
        line(
            "settling to 1 µm on the exit leg (time, distance)",
            lambda r: (
                f"{ms(r['corner_settling_time_1um_s'])}, {mm(r['corner_settling_distance_1um_m'])}"
            ),
        ),
        line(
            "settling to 10 µm on the exit leg (time, distance)",
            lambda r: (
                f"{ms(r['corner_settling_time_10um_s'])}, "
                f"{mm(r['corner_settling_distance_10um_m'])}"
            ),
        ),
        "| **tuning** | |" + " |" * (len(rows) - 1),
        line("objective J (worse direction's max \\|d\\| / 10 µm)", lambda r: f"{r['J']:.3f}"),
        line("certificate passed (all headings)", lambda r: "yes" if r["certified"] else "no"),
        line("step specification met (15°, 1 mm)", lambda r: "yes" if r["step_spec_met"] else "no"),
        line(
            "step overshoot X / Y", lambda r: f"{r['overshoot_x']:.1f} % / {r['overshoot_y']:.1f} %"
        ),
        line("tuning wall time", lambda r: f"{r['tune_wall_s']:.0f} s"),
    ]
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--evaluations", type=int, default=17_500, help="per tuned design")
    ap.add_argument("--form", default="parallel", help="PID form of all three (parallel)")
    ap.add_argument(
        "--step-constraints", action="store_true", help="the step specification as a constraint"
    )
    ap.add_argument(
        "--kv-max",
        type=float,
        default=67.0,
        help="position-loop gain ceiling, 1/s (67; 0: the sampling ceiling only)",
    )
    ap.add_argument("--out", default="runs/compare-compensators")
    args = ap.parse_args()

    from dualaxis.core.jsonio import dumps
    from dualaxis.io.design import save_design
    from dualaxis.machine.platforms import get_platform
    from dualaxis.tuning.result import package_versions

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()
    step_constraints = args.step_constraints
    kv_max = args.kv_max if args.kv_max > 0 else None
    conditions = {
        "platform": get_platform(PLATFORM).conditions(),
        "pid_form": args.form,
        "tuned_on": {
            "test": "circle (ISO 230-4), cw and ccw",
            "radius_m": RADIUS,
            "feed_m_per_min": 60 * FEED,
            "accel_m_per_s2": ACCEL,
            "overrun_deg": OVERRUN,
            "objective": "worst over cw/ccw of max |d| over the evaluated turn, d the "
            "nearest-point signed contour error; O = 1/(1+J), J = that / 10 um",
            "step_constraints": "15 deg, 1 mm, 3 s step: rise < 1.2 s, settling < 2 s, "
            "overshoot < 5 %, steady-state error < 0.1 %"
            if step_constraints
            else None,
        },
        "evaluated_on": {
            "circle": "the same circle, dualaxis contour's ISO 230-4 analysis",
            "corner": f"{CORNER_ANGLE:g} deg included angle, {1e3 * CORNER_LEG:g} mm legs, "
            f"{60 * FEED:g} m/min, {ACCEL:g} m/s^2, Grbl junction blending, settling bands "
            "1 um and 10 um",
        },
        "box": "tuning.contour_bounds"
        + (f", kp capped at Kv = {kv_max:g} 1/s" if kv_max else ", sampling ceiling"),
        "certificate": "the paper's g1, g2, g3 < 1 over every heading of the circle, as a "
        "constraint (candidates failing it are discarded)",
        "optimizer": "cmaes (IPOP); pid and neural start from none's PID gains with the "
        "compensator at the best certified point of its gain scan (evaluated first)",
        "evaluations": args.evaluations,
        "seed": args.seed,
        "load_average_before": list(load0),
    }
    print(
        f"compare compensators on {PLATFORM}: circle R {1e3 * RADIUS:g} mm at {60 * FEED:g} m/min, "
        f"{args.evaluations} evaluations each, seed {args.seed}, load {load0[0]:.2f}",
        flush=True,
    )
    runs, scans = tune_three(args.seed, args.evaluations, args.form, step_constraints, kv_max)
    rows, details = [], {}
    for kind, (res, wall) in runs.items():
        design = res.design
        save_design(design, out / f"{kind}.toml")
        ev = evaluate(design, {"compensator": kind})
        rows.append(rows_of(kind, res, wall, ev))
        details[kind] = {
            "circle": ev["circle"].to_dict(),
            "corner": {f"{tol:g} m": c.to_dict() for tol, c in ev["corners"].items()},
        }
    conditions["load_average_after"] = list(os.getloadavg())
    doc = {
        "conditions": conditions,
        "rows": rows,
        "scans": scans,
        "analyses": details,
        "versions": package_versions(),
    }
    (out / "compare.json").write_text(dumps(doc) + "\n", encoding="utf-8")
    table = markdown(rows, conditions) + "\n" + scan_markdown(scans)
    (out / "compare.md").write_text(table, encoding="utf-8")
    print()
    print(table)
    print(f"wrote {out}/compare.json, compare.md, " + ", ".join(f"{k}.toml" for k in KINDS))
    json.loads((out / "compare.json").read_text())  # strict JSON


if __name__ == "__main__":
    main()
