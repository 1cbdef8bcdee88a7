"""Throughput of the compiled loop with every axis element on, against today's realistic
loop, in the same run (issue 24: at least 60 %).

``paper-xy`` (drives, LuGre friction, 1 kHz), Koren's PD CCC, B candidates (random PID
and element parameters around a stable point; a fresh population every call, seeded, as
a tuner's), the metrics pass with the path stage on the ISO circle (R = 50 mm, 2 m/min,
ccw, 90 deg over-runs) and on a 3 s step. "Every element" chains FF1/FF2, the model
inverse, friction feedforward (static and the LuGre model), reversal pulses, the
disturbance observer and ZPETC (whose per-candidate filter design, in Python, is part
of each call). The two loops alternate call by call; the figures are the medians of
``--repeats`` wall times each, whole calls (layout, rows, kernel, results), and of the
kernel alone (``--split``)::

    python benchmarks/bench_elements.py [--candidates 256] [--repeats 15] [--threads 2] [--split]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main() -> None:
    from dualaxis.axis_elements import (
        ZPETC,
        DisturbanceObserver,
        Feedforward,
        FrictionFeedforward,
        FrictionModelFeedforward,
        ModelInverse,
        ReversalPulse,
    )
    from dualaxis.compensators import PIDCompensator
    from dualaxis.machine.platforms import get_platform
    from dualaxis.machine.system import DualAxisSystem
    from dualaxis.references.paths import PathScenario, TrapezoidalProfile, standard
    from dualaxis.references.scenarios import StepScenario
    from dualaxis.simulation.kernel import metrics_compiled, set_threads

    ap = argparse.ArgumentParser()
    ap.add_argument("--candidates", type=int, default=256)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--split", action="store_true", help="also time the kernel alone")
    ap.add_argument("--platform", default="paper-xy", help="a realistic preset")
    args = ap.parse_args()
    set_threads(args.threads)
    plat = get_platform(args.platform)
    base = DualAxisSystem(
        plat.plant_x, plat.plant_y, 1e-3, plat.controller("parallel"),
        plat.controller("parallel"), PIDCompensator(), plat.drive_x, plat.drive_y,
        plat.friction_x, plat.friction_y,
    )  # fmt: skip
    els = (Feedforward(preview=1), ModelInverse(), FrictionFeedforward(preview=1),
           FrictionModelFeedforward(substeps=4), ReversalPulse(),
           DisturbanceObserver(order=3), ZPETC())  # fmt: skip
    full = base.with_elements(els)
    nb = args.candidates
    pid = np.array([5000.0, 5e4, 60.0, 3000.0, 3e4, 40.0, 500.0, 0.0])
    extra = np.array(
        [80.0, 47.0, 5.8, 3.7, 0.1, 0.1, 0.9, 0.9, 0.3, 0.2, 0.2, 0.1, 5e-3, 2e-3,
         20.0, 30.0, 0.7, 0.6]
    )  # fmt: skip
    rng = np.random.default_rng(1)
    pops = []  # (today's, every element's) population of each call, the same PIDs
    for _ in range(args.repeats + 1):
        pop = pid * rng.uniform(0.8, 1.2, (nb, pid.size))
        pops.append((pop, np.hstack([pop, extra * rng.uniform(0.8, 1.2, (nb, extra.size))])))
    prof = TrapezoidalProfile(2.0 / 60.0, 0.5)
    circle = PathScenario(standard.circle(0.05, overrun_deg=90.0), prof, dwell_after=0.1)
    window = circle.window(1e-3, "circle")
    step = StepScenario(15.0, 1e-3, 3.0)
    cases = {
        "circle + path stage": (circle, {"path": circle.path, "window": window}),
        "step (3 s)": (step, {}),
    }
    print(
        f"{args.platform}, B = {nb}, threads {args.threads}, repeats {args.repeats}, load {_load()}"
    )
    loops = {"today": base, "every element": full}
    for name, (sc, kw) in cases.items():
        nk = sc.sample(1e-3).t.size
        for i, s in enumerate(loops.values()):
            metrics_compiled(s, pops[0][i], sc, **kw)  # compile / load, warm
        wall: dict[str, list[float]] = {k: [] for k in loops}
        kern: dict[str, list[float]] = {k: [] for k in loops}
        for r in range(args.repeats):
            for i, (label, s) in enumerate(loops.items()):
                p = pops[r + 1][i]
                t0 = time.perf_counter()
                metrics_compiled(s, p, sc, **kw)
                wall[label].append(time.perf_counter() - t0)
                if args.split:
                    kern[label].append(_kernel_alone(s, p, sc, kw))
        med = {k: float(np.median(v)) for k, v in wall.items()}
        rates = {k: nb * nk / v / 1e6 for k, v in med.items()}
        print(
            f"{name}: {nk} steps; today's loop {rates['today']:.1f} M candidate-steps/s "
            f"({1e3 * med['today']:.1f} ms), every element "
            f"{rates['every element']:.1f} M/s ({1e3 * med['every element']:.1f} ms): "
            f"ratio {med['today'] / med['every element']:.2f} (medians of {args.repeats})"
        )
        if args.split:
            mk = {k: float(np.median(v)) for k, v in kern.items()}
            print(
                f"  kernel alone: today's {1e3 * mk['today']:.1f} ms, every element "
                f"{1e3 * mk['every element']:.1f} ms: ratio {mk['today'] / mk['every element']:.2f}"
            )
    print(f"load after {_load()}")


def _load() -> str:
    return " / ".join(f"{v:.1f}" for v in os.getloadavg())


def _kernel_alone(system, params, scenario, kw) -> float:
    """Wall time of the kernel's launch alone (the layout packed beforehand), s."""
    from dualaxis.simulation import kernel as k
    from dualaxis.simulation.kernel.layout import METRICS
    from dualaxis.simulation.kernel.metrics_pass import N_RAW

    ref, kernel, args = k._pack(system, params, scenario)
    nb = params.shape[0]
    tgt = k._f64(k.metrics_targets(scenario, None, kw.get("path"), kw.get("window")))
    raw = np.full((nb, N_RAW), np.nan)
    extra: tuple = ()
    if "path" in kw:
        w = k.path_window(kw["window"], ref.t.size)
        pa = k._pack_path(k.polyline_of(kw["path"]), ref, scenario, float(system.sample_time), w)
        extra = (pa, np.full((nb, k.N_PATH), np.nan))
    t0 = time.perf_counter()
    k._launch(kernel, args, METRICS, tgt, np.empty((8, 1, 1)), raw, *extra)
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
