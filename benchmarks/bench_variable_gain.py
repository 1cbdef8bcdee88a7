"""Koren & Lo's variable-gain CCC against no compensator and Koren's fixed-gain CCC
(issue 24, item 5), at the same PID and the same coupling gain.

On ``paper-xy-rigid`` (realistic drives: +-10 V, 16-bit DAC, one-sample delay, 1 um encoders,
LuGre friction; 1 kHz) at the PID gains of compare_compensators.py's ``none`` design
(``bench_certificates.NONE_PID``), with the coupling P gain ``kp_c`` (``kd_c = 0``) at

* 1.717e5 V/m: the largest gain of the certificate scan that the any-heading LMI admits
  for the fixed-gain CCC (``benchmarks/results/2026-12-24-certificates.md``); the
  variable-gain CCC's certificate is that of this same linear part;
* 1.89e3 V/m: the paper's g1-g3 limit.

Tests (``dualaxis contour``'s analyses): the ISO 230-4 circle R = 50 mm at 2 m/min
(worse direction's peak radial error F, circular error G, largest reversal spike), a 90
deg corner with 20 mm legs (Grbl-blended, the same feed), and the 100 mm figure eight
(peak nearest-point contour error). For the variable-gain design on the circle also the
estimates against the true contour error along the evaluated turn, and the largest
``|kappa| |e|`` (what the certificate leaves out). A script::

    nice -n 10 python benchmarks/bench_variable_gain.py > benchmarks/results/...
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_certificates import ACCEL, FEED, NONE_PID, OVERRUN, RADIUS

GAINS = (1.717e5, 1.89e3)
#: The same PID without integral action: a type-1, lag-dominated loop (Kv = 67 1/s, ~0.5
#: mm of lag at 2 m/min); the any-heading LMI certifies 1.717e5 V/m for this loop too
#: (certify(..., lmi=True) over 25 headings: "certified", 21 s at load 17).
GAINS_TYPE1 = (1.717e5,)


def design(kind: str, gain: float, integral: bool = True, **extra):
    from dualaxis.io.design import parse_design

    gx, gy = NONE_PID[:3], NONE_PID[3:]
    kx, ky = (gx[1], gy[1]) if integral else (0.0, 0.0)
    data: dict = {
        "platform": "paper-xy-rigid",
        "controller": {
            "x": {"kp": gx[0], "ki": kx, "kd": gx[2], "form": "parallel"},
            "y": {"kp": gy[0], "ki": ky, "kd": gy[2], "form": "parallel"},
        },
    }
    if kind != "none":
        data["compensator"] = {"kind": kind, "kp": gain, "kd": 0.0, **extra}
    return parse_design(data)


def figures(d) -> dict:
    from dualaxis.contour_tests.plans import plan_test, run_plan

    c = run_plan(d, plan_test("circle", feed=FEED, accel=ACCEL, radius=RADIUS,
                              overrun_deg=OVERRUN), {})  # fmt: skip
    k = run_plan(d, plan_test("corner", feed=FEED, accel=ACCEL, size=0.02, angle_deg=90.0), {})
    f = run_plan(d, plan_test("freeform", feed=FEED, accel=ACCEL), {})
    spikes = [abs(s.height_m) for r in (c.cw, c.ccw) for s in r.spikes]
    peak = max(
        float(np.max(np.abs(v["u_peak"]))) for p in (c, k, f) for run in p.effort.values()
        for v in run.values()
    )  # fmt: skip
    return {
        "F": max(max(abs(r.radial_error_max), abs(r.radial_error_min)) for r in (c.cw, c.ccw)),
        "Fmax": max(r.radial_error_max for r in (c.cw, c.ccw)),
        "Fmin": min(r.radial_error_min for r in (c.cw, c.ccw)),
        "G": max(c.cw.circular_error, c.ccw.circular_error),
        "spike": max(spikes) if spikes else math.nan,
        "corner": k.corners[0].peak_contour_error,
        "freeform": f.max,
        "u_peak": peak,
    }


def estimates(d) -> dict:
    """Along the ccw circle run of ``d``: the Eq. 1 and the variable-gain estimates of the
    contour error against the true one (nearest point, signed) over the evaluated turn,
    and the largest ``|kappa| |e|``."""
    from dualaxis.compensators.variable_gain import contour_estimate
    from dualaxis.contour_tests.plans import plan_test
    from dualaxis.simulation import simulate

    plan = plan_test("circle", feed=FEED, accel=ACCEL, radius=RADIUS, overrun_deg=OVERRUN)
    sc = plan.runs["ccw"]
    res = simulate(d.system, d.params_2d, sc)
    ref = res.reference
    w = sc.window(d.system.sample_time, "circle") > 0
    true = sc.contour_errors(res).signed[0]
    ex, ey, kappa = res.e_x[0], res.e_y[0], ref.curvature()
    line = np.sin(ref.theta) * ex - np.cos(ref.theta) * ey
    vg = contour_estimate(ex, ey, ref.theta, kappa)
    return {
        "line_err": float(np.max(np.abs(line - true)[w])),
        "vg_err": float(np.max(np.abs(vg - true)[w])),
        "true_max": float(np.max(np.abs(true[w]))),
        "kappa_e": float(np.max((np.abs(kappa) * np.hypot(ex, ey))[w])),
        "lag": float(np.max(np.hypot(ex, ey)[w])),
    }


def table(gains, integral: bool) -> dict:
    """The comparison rows at ``gains``; returns the variable-gain designs by gain."""
    rows: list[tuple[str, float, dict]] = [("none", 0.0, {})]
    for g in gains:
        rows += [("pid", g, {}), ("pid", g * (1 + 1e-4), {}), ("variable-gain", g, {}),
                 ("variable-gain", g, {"max_correction": math.inf})]  # fmt: skip
    print("| compensator | kp_c, V/m | F, um | F max / min, um | G, um | spike, um | "
          "corner, um | figure eight, um | u_peak, V |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    vg_designs = {}
    for kind, g, extra in rows:
        d = design(kind, g, integral, **extra)
        f = figures(d)
        label = kind if not extra else f"{kind} (max_correction = inf)"
        gain = "—" if kind == "none" else f"{g:.6g}"
        print(
            f"| {label} | {gain} | {f['F'] * 1e6:.2f} | "
            f"{f['Fmax'] * 1e6:+.2f} / {f['Fmin'] * 1e6:+.2f} | {f['G'] * 1e6:.2f} | "
            f"{f['spike'] * 1e6:.2f} | {f['corner'] * 1e6:.1f} | {f['freeform'] * 1e6:.2f} | "
            f"{f['u_peak']:.2f} |",
            flush=True,
        )
        if kind == "variable-gain" and not extra:
            vg_designs[g] = d
    return vg_designs


def lmi_check(gain: float) -> str:
    """The any-heading LMI's verdict on the variable-gain design's linear part (the
    certificate of the kind: Koren's fixed-gain CCC, same PID) for the type-1 loop."""
    from dualaxis.stability import certify

    d = design("variable-gain", gain, False)
    t = time.time()
    c = certify(d.system, d.params_2d, np.linspace(-np.pi, np.pi, 25), lmi=True)
    return (
        f"ki = 0, kp_c = {gain:.4g} V/m: frozen_stable {bool(c.frozen_stable[0])}, "
        f"lmi {c.lmi_reason[0]} ({time.time() - t:.0f} s); scope: {c.scope}"
    )


def main() -> None:
    t0 = time.time()
    print("# Variable-gain CCC (Koren & Lo 1991) vs none and fixed-gain Koren\n")
    print(f"load average at start: {os.getloadavg()[0]:.1f} (2 cores)\n")
    print("## The `none` design's PID (with integral action)\n")
    vg_designs = table(GAINS, True)
    print("\n## The same PID without integral action (ki = 0: type 1, lag-dominated)\n")
    vg_designs.update({-g: d for g, d in table(GAINS_TYPE1, False).items()})
    print("\nAlong the ccw circle's evaluated turn (variable-gain design), um:\n")
    print("| kp_c, V/m | true max \\|eps\\| | Eq. 1 estimate's max error | variable-gain "
          "estimate's max error | max \\|e\\| (lag) | max \\|kappa\\| \\|e\\| |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for g, d in vg_designs.items():
        e = estimates(d)
        print(
            f"| {abs(g):.4g}{' (ki = 0)' if g < 0 else ''} | {e['true_max'] * 1e6:.3f} | {e['line_err'] * 1e6:.3f} | "
            f"{e['vg_err'] * 1e6:.4f} | {e['lag'] * 1e6:.1f} | {e['kappa_e']:.2e} |",
            flush=True,
        )
    for g in GAINS_TYPE1:
        print(f"\nCertificate: {lmi_check(g)}")
    print(f"\nwall time {time.time() - t0:.0f} s; load average at end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
