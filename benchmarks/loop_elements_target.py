"""The target of issue 24 on the realistic table: reversal spikes <= 2 um and circular
error G <= 3 um on the R = 50 mm circle at 2 m/min, within the drive limit (item 6).

``paper-xy-rigid`` (m/V plants, +-10 V, 16-bit DAC, one-sample delay, 1 um encoder, LuGre
friction on both axes, 1 kHz), the ISO 230-4 circular test of ``dualaxis contour``
(cw and ccw, 90 deg over-runs, trapezoidal feed at 0.5 m/s^2), the same objective, box
and optimiser as ``benchmarks/compare_compensators.py`` (worse direction's peak
nearest-point contour error; ``contour_bounds`` with ``Kv <= 67 1/s``; CMA-ES, seeded),
for combinations of axis elements (ordinary design-file configurations):

``ff+fric+rev``        FF1/FF2 feedforward, friction feedforward, reversal pulses
``ff+model+rev``       the same with the friction *model* (LuGre) run on the reference
``ff+model+rev+koren``  and with Koren's PD cross-coupling controller
``zpetc+model+rev``    ZPETC prefilter, friction-model feedforward, reversal pulses

Each starts from the same hand-set point (PID at Kv = 60 1/s, the plant's ideal FF1/FF2,
the whole friction model, no pulse), evaluated first. Then the best design's remaining
error is taken apart: the same design with an ideal encoder (quantisation), without the
drive's delay, without friction (the spike), and on the linear loop alone (lag). A
script, not a test::

    python benchmarks/loop_elements_target.py [--seed 1] [--evaluations 3000] [--only NAME]

(``--only`` runs one combination; each writes ``<name>.toml`` and ``<name>.json``.)
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

RADIUS, FEED, ACCEL, OVERRUN, KV = 0.05, 2.0 / 60.0, 0.5, 90.0, 60.0


def _elements(name: str):
    from dualaxis.axis_elements import (
        ZPETC,
        Feedforward,
        FrictionFeedforward,
        FrictionModelFeedforward,
        ReversalPulse,
    )

    if "+model" in name:
        fric = FrictionModelFeedforward(preview=1)
    else:
        fric = FrictionFeedforward(smoothing_velocity=1e-4, preview=1)
    if name.startswith("zpetc"):
        return (ZPETC(), fric, ReversalPulse())
    return (Feedforward(preview=1), fric, ReversalPulse())


def problem_of(name: str):
    from dualaxis.tuning import ContourObjective, TuningProblem, contour_bounds

    kind = "pid" if name.endswith("koren") else "none"
    objective = ContourObjective.from_tests(
        ["circle"], feed=FEED, accel=ACCEL, radius=RADIUS, overrun_deg=OVERRUN
    )
    prob = TuningProblem.paper(15.0, kind, platform="paper-xy-rigid", form="parallel")
    system = prob.system.with_elements(_elements(name))
    bounds = contour_bounds(system, duration=prob.scenario.duration, kv_max=67.0)
    return replace(prob, system=system, objective=objective, bounds=bounds)


def start_point(prob) -> np.ndarray:
    """PID at Kv = 60 1/s (Ti = 80 ms, kd = 0.025 kp), ideal FF1/FF2, whole friction
    model, no pulse (5 ms, 2 ms lead); Koren's gain at the bottom of its box."""
    from dualaxis.axis_elements.base import plant_inverse

    s = prob.system
    x = []
    for plant in (s.plant_x, s.plant_y):
        k, a = plant.num[-1], plant.den[1]
        kp = KV * a / k
        x += [kp, kp / 0.08, 0.025 * kp]
    x += list(prob.bounds.lower[6 : 6 + s.compensator.n_params])
    for el in s.elements:
        if el.kind == "feedforward":
            (ax, ix), (ay, iy) = (plant_inverse(p) for p in (s.plant_x, s.plant_y))
            x += [ax, ay, ix, iy]
        elif el.kind in ("friction-feedforward", "friction-model-feedforward"):
            x += [1.0, 1.0]
        elif el.kind == "reversal-pulse":
            x += [0.0, 0.0, 5e-3, 2e-3]
    return np.clip(np.array(x), prob.bounds.lower, prob.bounds.upper)


def circle_figures(design) -> dict:
    from dualaxis.contour_tests.plans import plan_test, run_plan

    c = run_plan(design, plan_test("circle", feed=FEED, accel=ACCEL, radius=RADIUS,
                                   overrun_deg=OVERRUN), {})  # fmt: skip
    runs = {}
    for run in (c.cw, c.ccw):
        eff = c.effort[run.direction]
        runs[run.direction] = {
            "G_um": 1e6 * run.circular_error,
            "spike_um": 1e6 * max(abs(s.height_m) for s in run.spikes),
            "F_max_um": 1e6 * run.radial_error_max,
            "F_min_um": 1e6 * run.radial_error_min,
            "u_peak_V": max(eff[a]["u_peak"] for a in "xy"),
            "saturated_s": max(eff[a]["saturated_time"] for a in "xy"),
        }
    return runs


def anatomy(design) -> dict:
    """The same design's figures with one imperfection of the table removed at a time,
    then all of them (the linear loop: what is left is lag). Without the delay, the
    elements' preview is one sample less (it anticipated that delay)."""
    from dualaxis.elements.friction import FrictionModel

    s = design.system
    no_enc = {"drive_x": replace(s.drive_x, encoder_resolution=None),
              "drive_y": replace(s.drive_y, encoder_resolution=None)}  # fmt: skip
    no_dac = {"drive_x": replace(s.drive_x, dac_bits=None),
              "drive_y": replace(s.drive_y, dac_bits=None)}  # fmt: skip
    early = tuple(
        replace(e, preview=max(e.preview - 1, 0)) if hasattr(e, "preview") else e
        for e in s.elements
    )
    no_delay = {"drive_x": replace(s.drive_x, delay=0), "drive_y": replace(s.drive_y, delay=0),
                "elements": early}  # fmt: skip
    no_fric = {"friction_x": FrictionModel(), "friction_y": FrictionModel()}
    lin_drive = {
        a: replace(getattr(s, a), encoder_resolution=None, dac_bits=None, delay=0)
        for a in ("drive_x", "drive_y")
    }
    variants = {
        "as is": s,
        "ideal encoder": replace(s, **no_enc),
        "ideal DAC": replace(s, **no_dac),
        "no delay": replace(s, **no_delay),
        "no friction": replace(s, **no_fric),
        "linear loop (none of these)": replace(s, **no_fric, **lin_drive, elements=early),
    }
    return {k: circle_figures(replace(design, system=v))["ccw"] for k, v in variants.items()}


def mismatch(design) -> dict:
    """The design with its friction feedforward wrong by a factor (its fractions times
    ``k``): for a static friction map the same residual as a plant whose friction is
    ``1/k`` times the model's."""
    names = design.system.param_names
    cols = [i for i, n in enumerate(names) if n.endswith(("_fraction_x", "_fraction_y"))]
    out = {}
    for k in (0.5, 0.8, 1.25, 2.0):
        p = np.array(design.params, float)
        p[cols] *= k
        out[f"friction feedforward x{k:g}"] = circle_figures(replace(design, params=p))["ccw"]
    return out


def main() -> None:
    from dualaxis.tuning import CMAES_WARM_SIGMA, tune

    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--evaluations", type=int, default=3000)
    ap.add_argument("--only", default=None)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    names = [
        "ff+fric+rev",
        "ff+model+rev",
        "ff+model+rev+koren",
        "zpetc+model+rev",
    ]
    out = {}
    for name in [n for n in names if args.only in (None, n)]:
        prob = problem_of(name)
        x0 = start_point(prob)
        t0 = time.perf_counter()
        start = circle_figures(prob.design(x0, platform="paper-xy-rigid"))
        settings = {"x0": x0, "sigma0": CMAES_WARM_SIGMA, "inject": x0[None, :]}
        res = tune(prob, optimizer="cmaes", seed=args.seed, evaluations=args.evaluations,
                   platform="paper-xy-rigid", settings=settings)  # fmt: skip
        wall = time.perf_counter() - t0
        figs = circle_figures(res.design)
        out[name] = {
            "start": start,
            "tuned": figs,
            "J": float(res.evaluation.indices["J"][0]),
            "params": dict(zip(prob.system.param_names, map(float, res.params), strict=True)),
            "wall_s": wall,
            "evaluations": res.optimization.evaluations,
        }
        print(name, json.dumps(out[name], indent=1), flush=True)
        from dualaxis.io.design import save_design

        save_design(res.design, f"{name}.toml")
        out[name]["anatomy"] = anatomy(res.design)
        print(name, "anatomy", json.dumps(out[name]["anatomy"], indent=1), flush=True)
        out[name]["mismatch"] = mismatch(res.design)
        print(name, "mismatch", json.dumps(out[name]["mismatch"], indent=1), flush=True)
        with open(args.out or f"{name}.json", "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
