"""docs/compensators.md's gain scans and circle/corner comparison under every certificate
(issue 22, item 5).

On ``paper-xy-rigid`` (realistic drives: +-10 V, 16-bit DAC, one-sample delay, 1 um encoders,
LuGre friction; 1 kHz) at the PID gains of compare_compensators.py's ``none`` design
(seed 1), along each compensator's gain -- Koren's P ``kp_c`` (``kd_c = 0``); the network
with one hidden unit, ``w2_1 = 1 V``, ``w1_11`` = the gain (its small-signal gain in V/m) --
every certificate's verdict over every heading of the R = 50 mm circle at 2 m/min:

* ``paper``: g1-g3 < 1; ``loop``: the time-varying small gain (isometry-tightened);
* ``frozen``: the exact frozen-heading verdict with the delay (the network's: linearised);
* ``lmi``: the common Lyapunov function (linear compensators only);
* ``sector``: the circle criterion with the network's tanh units (Koren: = lmi);
* ``sat``: the local certificate of the drive limit: ``lmi`` holds and the circle's own
  commands stay below the limit, so its trajectory lies in the unsaturated region; the
  margin's ellipsoid is printed as the largest contour error it reaches.

and the circle's worse peak radial error F, its circular error G and a 90 deg corner's peak
(20 mm legs, same feed). Then, per certificate, the best (largest) scanned gain it admits
and those figures: the comparison table. A script::

    nice -n 10 python benchmarks/scan_certificates.py > benchmarks/results/...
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

GAINS = (0.0, 1e2, 1e3, 1.89e3, 3.162e3, 1e4, 3.162e4, 1e5, 1.5e5, 1.717e5, 2e5, 2.4e5, 3.162e5)
NAMES = ("paper", "loop", "frozen", "lmi", "sector", "sat")


def design(kind: str, gain: float):
    from dualaxis.io.design import parse_design

    gx, gy = NONE_PID[:3], NONE_PID[3:]
    data: dict = {
        "platform": "paper-xy-rigid",
        "controller": {
            "x": {"kp": gx[0], "ki": gx[1], "kd": gx[2], "form": "parallel"},
            "y": {"kp": gy[0], "ki": gy[1], "kd": gy[2], "form": "parallel"},
        },
    }
    if gain > 0 and kind == "pid":
        data["compensator"] = {"kind": "pid", "kp": gain, "kd": 0.0}
    elif gain > 0:
        w1 = [[gain, 0.0], [0.0, 0.0], [0.0, 0.0]]
        data["compensator"] = {"kind": "neural", "w1": w1, "w2": [1.0, 0.0, 0.0], "bias": 0.0}
    return parse_design(data)


def figures(d) -> dict:
    from dualaxis.contour_tests.plans import plan_test, run_plan

    c = run_plan(d, plan_test("circle", feed=FEED, accel=ACCEL, radius=RADIUS,
                              overrun_deg=OVERRUN), {})  # fmt: skip
    k = run_plan(d, plan_test("corner", feed=FEED, accel=ACCEL, size=0.02, angle_deg=90.0), {})
    peak = max(
        float(np.max(np.abs(v["u_peak"]))) for run in c.effort.values() for v in run.values()
    )
    return {
        "F": max(max(abs(r.radial_error_max), abs(r.radial_error_min)) for r in (c.cw, c.ccw)),
        "G": max(c.cw.circular_error, c.ccw.circular_error),
        "corner": k.corners[0].peak_contour_error,
        "u_peak": float(peak),
    }


def verdicts(d, theta) -> dict:
    from dualaxis.stability import certify

    c = certify(d.system, d.params_2d, theta, margins=False, lmi=True)
    linear = d.system.compensator.linear
    return {
        "paper": bool(c.paper_certified[0]),
        "loop": bool(c.loop_certified[0]),
        "frozen": bool(c.frozen_stable[0]),
        "lmi": bool(c.lmi_certified[0]),
        "sector": bool(c.sector_certified[0]) if not linear else bool(c.lmi_certified[0]),
        "sat_eps": float(c.saturation_eps[0]),
    }


def main() -> None:
    theta = np.linspace(0.0, 2.0 * math.pi, 721)
    t0 = time.perf_counter()
    print(f"load average {os.getloadavg()[0]:.2f}; paper-xy realistic, 1 kHz, none's PID")
    best: dict = {}
    for kind in ("pid", "neural"):
        label = "Koren kp_c" if kind == "pid" else "network w1_11 (w2_1 = 1 V)"
        print(f"\n### {label}\n")
        print("| gain, V/m | F, um | G, um | corner, um | u_peak, V | "
              + " | ".join(NAMES) + " |")  # fmt: skip
        print("|---" * (5 + len(NAMES)) + "|")
        for g in GAINS:
            d = design(kind, g)
            v = verdicts(d, theta)
            f = figures(d)
            # The local saturation certificate covers the circle when the proof of the
            # linear loop holds and the circle's commands stay below the limit.
            sat = v["lmi"] and f["u_peak"] < 10.0
            v["sat"] = sat
            marks = " | ".join("yes" if v[n] else "no" for n in NAMES)
            print(f"| {g:.4g} | {1e6 * f['F']:.2f} | {1e6 * f['G']:.2f} | "
                  f"{1e6 * f['corner']:.1f} | {f['u_peak']:.2f} | {marks} |", flush=True)  # fmt: skip
            for n in NAMES:
                if v[n] and (g >= best.get((kind, n), (-1.0,))[0]):
                    best[(kind, n)] = (g, f, v["sat_eps"])
        print()
    print("\n### Best admitted scanned gain per certificate\n")
    print("| compensator | certificate | gain, V/m | F, um | G, um | corner, um |")
    print("|---|---|---|---|---|---|")
    for (kind, n), (g, f, _) in best.items():
        print(f"| {kind} | {n} | {g:.4g} | {1e6 * f['F']:.2f} | {1e6 * f['G']:.2f} | "
              f"{1e6 * f['corner']:.1f} |")  # fmt: skip
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
