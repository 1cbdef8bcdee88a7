"""What the structural mode changes in tuned gains and errors (issue 23, item 2).

Tunes the PID of both axes (no compensator) on ``paper-xy-rigid`` and ``paper-xy`` (the
same table with its 160 Hz, zeta 0.05 first mode per axis), seeded, with the same
budget: once on the 1 mm step at 15 deg and once on the R = 50 mm circle at 2 m/min
without ``--kv-max``, and on ``paper-xy`` once more with ``--max-ms 2``. Prints a
Markdown table: gains, position-loop gain Kv, margins of the tuned loops *on the
flexible plant*, the step's steady-state errors and the circle's peak radial error.

    nice -n 10 python benchmarks/structural_mode.py [--evaluations 300] [--seed 1]
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

import numpy as np

from dualaxis.contour_tests.run import contour_test
from dualaxis.machine.platforms import get_platform
from dualaxis.stability.margins import axis_margins
from dualaxis.tuning.findings import velocity_gain
from dualaxis.tuning.request import ContourRequest, Search, TuneRequest


def run(platform: str, test: bool, evaluations: int, seed: int, margins: dict):
    req = TuneRequest(
        platform=platform,
        margins=margins,
        compensator="none",
        contour=ContourRequest(tests=("circle",)) if test else ContourRequest(),
        search=Search(evaluations=evaluations, seed=seed),
    )
    t0 = time.perf_counter()
    res = req.run().tuned
    return req.problem(), res, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--evaluations", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    flex = get_platform("paper-xy")
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores)\n")
    print(
        "| tuned on | platform | kp_x | ki_x | kd_x | kp_y | ki_y | kd_y | Kv_x (1/s) | "
        "GM_x on flex | PM_x on flex (deg) | Ms_x on flex | e_ss x, y (um) | "
        "circle peak radial (um) | time (s) |"
    )
    print("|" + "---|" * 15)
    cases = [("paper-xy-rigid", {}), ("paper-xy", {}), ("paper-xy", {"max_ms": 2.0})]
    for test in (False, True):
        for name, margins in cases:
            prob, res, dt = run(name, test, args.evaluations, args.seed, margins)
            p = np.asarray(res.params, float)
            # The tuned gains judged on the flexible table (a rigid tune put on the real one).
            on_flex = replace(prob.system, plant_x=flex.plant_x, plant_y=flex.plant_y)
            m = axis_margins(on_flex, p[None, :]).x.row(0)
            ev = res.evaluation
            ess = [float(getattr(ev.metrics, a).steady_state_error[0]) * 1e6 for a in "xy"]
            kv = velocity_gain(prob.system.plant_x, p[0])
            # The circle on the platform the design was tuned on (its own model).
            circ = contour_test(res.design, "circle", radius=0.05)
            circle = f"{abs(circ.radial_error_max) * 1e6:.3g}"
            print(
                f"| {'circle' if test else 'step'} | {name}"
                + (" --max-ms 2" if margins else "")
                + " | "
                + " | ".join(f"{v:.4g}" for v in p[:6])
                + f" | {kv:.3g} | "
                + (
                    f"{m['gain_margin']:.3g} | {m['phase_margin']:.3g} | {m['ms']:.3g}"
                    if m["stable"]
                    else "UNSTABLE | - | -"
                )
                + f" | {ess[0]:.3g}, {ess[1]:.3g} | {circle} | {dt:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
