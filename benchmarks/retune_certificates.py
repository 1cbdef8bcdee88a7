"""docs/compensators.md's circle/corner comparison re-tuned under every certificate
(issue 22, item 5).

The designs of ``compare_compensators.py`` (``paper-xy-rigid``: +-10 V, 16-bit DAC, one-sample
delay, 1 um encoders, LuGre friction, 1 kHz; tuned on the ISO 230-4 circle R = 50 mm at
2 m/min, cw and ccw, 90 deg over-runs, 0.5 m/s^2; objective the worse direction's peak
nearest-point contour error; parallel PID, ``kp`` capped at Kv = 67 1/s) tuned again with
each certificate as the constraint: ``paper`` (g1-g3), ``frozen`` (exact per heading, not a
proof for a path), ``lmi`` (common Lyapunov function, linear compensators), ``sector`` (the
circle criterion with the network's tanh units; Koren: = lmi) and ``local`` (lmi / sector,
and the circle's runs never saturate a drive).

``none`` is compare_compensators.py's seed-1 design (17,500 evaluations; no compensator:
nothing to certify beyond nominal stability, so one design serves every certificate), run
again here. Koren's PD and the 2-3-1 network start from its PID gains with the compensator at a
start gain each certificate is known to admit (the scans of
``benchmarks/results/2026-12-24-certificates.md``: 1e3 V/m under ``paper``, 1e5 V/m under
the others; Koren ``kp_c``, the network's first unit ``w1_11`` with ``w2_1 = 1 V``),
injected as CMA-ES's first candidate; the compensators' boxes are widened to 3e5 V/m so
that the certificate, not the box, binds (the contour box stops at 5.8e4 V/m). Every tuned
design is then run through ``dualaxis contour``'s analyses: the circle (peak radial error
F = the worse of |F max|, |F min| over cw/ccw, circular error G) and a 90 deg corner with
20 mm legs at the same feed, not tuned on (peak contour error). Short budgets: the numbers
compare certificates at equal cost, they are not converged optima. A script::

    nice -n 10 python benchmarks/retune_certificates.py --seed 1 --evaluations 1200 \
        > benchmarks/results/2026-12-24-certificates-retuned.txt
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_certificates import NONE_PID
from compare_compensators import ACCEL, CORNER_LEG, FEED, OVERRUN, RADIUS, problem_of

CERTS = ("paper", "frozen", "lmi", "sector", "local")
START = {"paper": 1e3, "frozen": 1e5, "lmi": 1e5, "sector": 1e5, "local": 1e5}
#: ``--starts edge``: just inside each certificate's admissible scanned gain (the same
#: results page: paper 1.893e3; frozen boundary 2.415e5; lmi 1.717e5; the network's
#: sector 1.059e5), per compensator kind.
EDGE = {
    "pid": {"paper": 1.85e3, "frozen": 2.3e5, "lmi": 1.7e5, "sector": 1.7e5, "local": 1.7e5},
    "neural": {"paper": 1.85e3, "frozen": 2.3e5, "sector": 1.05e5, "local": 1.05e5},
}
WIDE = 3e5  # V/m: the compensators' widened box


def widened(prob):
    """``prob`` with the compensator's gain dimensions reaching :data:`WIDE`."""
    b = prob.bounds
    lo, hi = np.array(b.lower, float), np.array(b.upper, float)
    names = prob.system.param_names
    for i, n in enumerate(names):
        if n == "c_kp" or (n.startswith("c_w1_") and n.endswith("1")):
            hi[i] = WIDE
            if lo[i] < 0:
                lo[i] = -WIDE
    from dualaxis.tuning.bounds import IntegralTimeBounds

    if isinstance(b, IntegralTimeBounds):
        nb = IntegralTimeBounds(lo, hi, tuple(b.scale), names, pairs=b.pairs,
                                ti_lower=b.ti_lower, ti_upper=b.ti_upper)  # fmt: skip
    else:
        nb = type(b)(lo, hi, tuple(b.scale), names=names)
    return replace(prob, bounds=nb)


def start_row(prob, pid: np.ndarray, gain: float) -> np.ndarray:
    b = prob.bounds
    c = np.clip(np.zeros(b.dim - 6), b.lower[6:], b.upper[6:])
    names = prob.system.param_names[6:]
    if prob.system.compensator.kind == "pid":
        c[names.index("c_kp")] = gain
    else:
        c[names.index("c_w1_11")] = gain
        c[names.index("c_w2_1")] = 1.0
    return np.r_[pid[:6], c]


def coupling_gain(system, params: np.ndarray) -> float:
    """Koren's ``kp_c``; the network's small-signal gain on eps at the origin,
    ``sum_j w2_j psi'(b) w1_j1`` (V/m)."""
    comp = system.compensator
    pc = params[None, 6:]
    if comp.kind == "pid":
        return float(pc[0, 0])
    if comp.kind != "neural":
        return 0.0
    w1, w2, b = comp.unpack(pc)
    slope = comp.slope * (1.0 - np.tanh(0.5 * comp.beta * b[0]) ** 2)
    return float(np.sum(w2[0] * slope * w1[0, :, 0]))


def figures(design) -> dict:
    from dualaxis.contour_tests.plans import plan_test, run_plan

    c = run_plan(design, plan_test("circle", feed=FEED, accel=ACCEL, radius=RADIUS,
                                   overrun_deg=OVERRUN), {})  # fmt: skip
    k = run_plan(design, plan_test("corner", feed=FEED, accel=ACCEL, size=CORNER_LEG,
                                   angle_deg=90.0), {})  # fmt: skip
    return {
        "F": max(max(abs(r.radial_error_max), abs(r.radial_error_min)) for r in (c.cw, c.ccw)),
        "G": max(c.cw.circular_error, c.ccw.circular_error),
        "corner": k.corners[0].peak_contour_error,
    }


def run_one(prob, seed: int, evaluations: int, settings: dict | None) -> dict:
    from dualaxis.core.errors import DesignError
    from dualaxis.tuning import tune

    t0 = time.perf_counter()
    try:
        res = tune(prob, optimizer="cmaes", seed=seed, evaluations=evaluations,
                   platform="paper-xy-rigid", settings=settings)  # fmt: skip
    except DesignError as exc:
        return {"error": str(exc), "wall": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    lazy = prob.lazy_proof
    out = {
        "wall": wall,
        "params": res.params,
        "gain": coupling_gain(prob.system, res.params),
        "certified": res.certified(),
        "proofs": None if lazy is None else lazy.proofs,
        **figures(res.design),
    }
    cert = res.evaluation.certificate
    if cert is not None and prob.fitness.certificate == "local":
        out["local_eps"] = float(cert.local_eps[0])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--evaluations", type=int, default=1200, help="per tuned design")
    ap.add_argument("--starts", choices=("safe", "edge"), default="safe",
                    help="compensator start: 1e3 / 1e5 V/m (safe) or just inside the edge")  # fmt: skip
    ap.add_argument("--kinds", default="pid,neural", help="compensators to re-tune")
    ap.add_argument("--certificates", default=",".join(CERTS), help="certificates to tune under")
    args = ap.parse_args()
    from dualaxis.tuning import CMAES_WARM_SIGMA, check_certifiable

    t_all = time.perf_counter()
    load0 = os.getloadavg()
    print(f"# re-tuned under every certificate: paper-xy, 1 kHz, circle R 50 mm at 2 m/min; "
          f"CMA-ES {args.evaluations} evaluations per design, seed {args.seed}, "
          f"{args.starts} starts; "
          f"load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}\n", flush=True)  # fmt: skip
    base = problem_of("none", "parallel", False, 67.0)
    pid = np.asarray(NONE_PID, dtype=float)
    none = {"params": pid, "certified": True, "wall": math.nan,
            **figures(base.design(pid, "paper-xy-rigid"))}  # fmt: skip
    rows = [("none", "—", none)]
    print(f"none: F {1e6 * none['F']:.2f} um, G {1e6 * none['G']:.2f} um, corner "
          f"{1e6 * none['corner']:.1f} um", flush=True)  # fmt: skip
    for kind in args.kinds.split(","):
        for cert in args.certificates.split(","):
            prob = widened(problem_of(kind, "parallel", False, 67.0))
            prob = replace(prob, fitness=replace(prob.fitness, certificate=cert))
            try:
                check_certifiable(prob)
            except Exception as exc:  # the network under lmi: refused up front
                rows.append((kind, cert, {"error": str(exc).split(";")[0], "wall": 0.0}))
                print(f"{kind} {cert}: refused up front", flush=True)
                continue
            g0 = START[cert] if args.starts == "safe" else EDGE[kind][cert]
            x0 = start_row(prob, none["params"], g0)
            settings = {"x0": x0, "sigma0": CMAES_WARM_SIGMA, "inject": x0[None, :]}
            r = run_one(prob, args.seed, args.evaluations, settings)
            rows.append((kind, cert, r))
            if "error" in r:
                print(f"{kind} {cert}: {r['error']} ({r['wall']:.0f} s)", flush=True)
            else:
                print(f"{kind} {cert}: gain {r['gain']:.4g} V/m, F {1e6 * r['F']:.2f} um, "
                      f"G {1e6 * r['G']:.2f} um, corner {1e6 * r['corner']:.1f} um, "
                      f"certified {r['certified']}, {r['wall']:.0f} s", flush=True)  # fmt: skip
    f0 = none["F"]
    print("\n| compensator | certificate | tuned coupling gain, V/m | F, µm (vs none) | G, µm | "
          "corner, µm | certified | LMI proofs | tuning time |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for kind, cert, r in rows:
        if "error" in r:
            print(f"| {kind} | `{cert}` | — | {r['error']} | | | | | {r['wall']:.0f} s |")
            continue
        gain = "—" if kind == "none" else f"{r['gain']:.4g}"
        rel = "" if kind == "none" else f" ({100 * (r['F'] / f0 - 1):+.1f} %)"
        proofs = "—" if r.get("proofs") is None else str(r["proofs"])
        wall = "69 s (docs/compensators.md)" if kind == "none" else f"{r['wall']:.0f} s"
        extra = f", tolerates \\|ε\\| {1e6 * r['local_eps']:.1f} µm" if "local_eps" in r else ""
        print(f"| {kind} | `{cert}` | {gain} | {1e6 * r['F']:.2f}{rel} | {1e6 * r['G']:.2f} | "
              f"{1e6 * r['corner']:.1f} | {'yes' if r['certified'] else 'no'}{extra} | "
              f"{proofs} | {wall} |")  # fmt: skip
    load1 = os.getloadavg()
    print(f"\ntotal {time.perf_counter() - t_all:.0f} s; load average after "
          f"{load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
