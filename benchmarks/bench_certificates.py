"""Admissible Koren gain under each certificate, and what it buys on the circle (issue 22).

On ``paper-xy-rigid`` (one-sample delay, derivative filter 628 rad/s, 1 kHz) with the PID gains
of ``benchmarks/compare_compensators.py``'s ``none`` design (seed 1, parallel form,
Kv <= 67 1/s), Koren's PD cross-coupling controller with ``kd_c = 0``: the largest
``kp_c`` each certificate admits over every heading of the R = 50 mm circle at 2 m/min,

* ``paper``: g1, g2, g3 < 1 (Eqs. 15-19, axis loops without the delay);
* ``loop``: the direct loop gain < 1 (the time-varying bound over all headings);
* ``coupled_stable``: the frozen-heading roots without the delay (for comparison);
* ``frozen``: the exact frozen-heading boundary of the loop as simulated (delay included);
* ``lmi``: the common quadratic Lyapunov function (any heading sequence);
* ``sector``: the circle criterion (for Koren's linear map it is the LMI; for the network
  with one tanh unit, ``w2_1 = 1 V`` and ``w1_11`` = its gain at the origin, the largest
  such gain it proves with the unit as it is);
* ``sat``: the local certificate of the +-10 V limit at the LMI's gain: the circle's own
  peak command, and the invariant unsaturated ellipsoid's reach in contour error;

then the circle's peak radial error (ISO 230-4, both directions) of ``none`` and of the
Koren design at the LMI's admissible gain, the LMI's time per design, and a paper-sized
tune (EP 100 x 7, 25 generations, 15 deg step of 3 s) with ``lmi`` (Koren) and ``sector``
(the network) as the constraint against today's (``paper``) in the same run. A script::

    python benchmarks/bench_certificates.py [--skip-tune] [--skip-gains]
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

#: ``none``'s PID gains (kp, ki, kd per axis) from compare_compensators.py --seed 1.
NONE_PID = (5403.043421417311, 424334.0826759817, 1708.6574976904735,
            3164.5505702218743, 248519.25530951715, 1180.5386719154953)  # fmt: skip
RADIUS, FEED, ACCEL, OVERRUN = 0.05, 2.0 / 60.0, 0.5, 90.0


def design(kp_c: float | None):
    from dualaxis.io.design import parse_design

    gx, gy = NONE_PID[:3], NONE_PID[3:]
    data: dict = {
        "platform": "paper-xy-rigid",
        "controller": {
            "x": {"kp": gx[0], "ki": gx[1], "kd": gx[2], "form": "parallel"},
            "y": {"kp": gy[0], "ki": gy[1], "kd": gy[2], "form": "parallel"},
        },
    }
    if kp_c is not None:
        data["compensator"] = {"kind": "pid", "kp": kp_c, "kd": 0.0}
    return parse_design(data)


def boundary(passes, lo: float, hi: float, steps: int) -> float:
    """Largest gain in ``[lo, hi]`` (log bisection) with ``passes(gain)``; ``lo`` must pass."""
    for _ in range(steps):
        mid = math.sqrt(lo * hi)
        if passes(mid):
            lo = mid
        else:
            hi = mid
    return lo


def peak_radial(d) -> float:
    from dualaxis.contour_tests.plans import plan_test, run_plan

    plan = plan_test("circle", feed=FEED, accel=ACCEL, radius=RADIUS, overrun_deg=OVERRUN)
    c = run_plan(d, plan, {})
    return max(max(abs(r.radial_error_max), abs(r.radial_error_min)) for r in (c.cw, c.ccw))


def network(gain: float):
    """``none``'s PID with a 2-3-1 network whose one active unit has gain ``gain`` (V/m)."""
    from dualaxis.io.design import parse_design

    data = {
        "platform": "paper-xy-rigid",
        "controller": design_controllers(),
        "compensator": {
            "kind": "neural", "w1": [[gain, 0.0], [0.0, 0.0], [0.0, 0.0]],
            "w2": [1.0, 0.0, 0.0], "bias": 0.0,
        },
    }  # fmt: skip
    return parse_design(data)


def design_controllers() -> dict:
    gx, gy = NONE_PID[:3], NONE_PID[3:]
    return {
        "x": {"kp": gx[0], "ki": gx[1], "kd": gx[2], "form": "parallel"},
        "y": {"kp": gy[0], "ki": gy[1], "kd": gy[2], "form": "parallel"},
    }


def tunes(repeat: int) -> None:
    """Paper-sized tunes under today's certificate and the new ones, interleaved."""
    from dataclasses import replace

    from dualaxis.tuning import TuningProblem, tune
    from dualaxis.tuning.fitness import Fitness

    def run(kind: str, certificate: str) -> tuple[float, int]:
        prob = TuningProblem.paper(15.0, kind, platform="paper-xy-rigid", form="parallel")
        prob = replace(prob, fitness=Fitness(certificate=certificate))
        t0 = time.perf_counter()
        tune(prob, optimizer="ep", seed=0, generations=25, n_parents=100, n_offspring=7)
        lazy = prob.lazy_proof
        return time.perf_counter() - t0, 0 if lazy is None else lazy.proofs

    run("pid", "paper")  # warm the kernels
    run("neural", "paper")
    print("paper-sized tune (EP 100 x 7, 25 generations, 15 deg, 3 s), wall s, "
          f"load {os.getloadavg()[0]:.2f}:")  # fmt: skip
    for kind, new in (("pid", "lmi"), ("neural", "sector")):
        base, other, proofs = [], [], []
        for _ in range(repeat):
            base.append(run(kind, "paper")[0])
            t, n = run(kind, new)
            other.append(t)
            proofs.append(n)
        b, o = float(np.median(base)), float(np.median(other))
        print(f"  {kind:6s} paper {b:6.2f} s   {new:6s} {o:6.2f} s  ({o / b:.2f}x; "
              f"LMIs per tune {proofs})", flush=True)  # fmt: skip


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-tune", action="store_true")
    ap.add_argument("--skip-gains", action="store_true")
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    if not a.skip_gains:
        gains()
    if not a.skip_tune:
        tunes(a.repeat)


def gains() -> None:
    from dualaxis.stability import certify
    from dualaxis.stability.frozen import frozen_verdict, system_loop_model
    from dualaxis.stability.lmi import common_lyapunov_adaptive

    theta = np.linspace(0.0, 2.0 * math.pi, 721)

    def cert(g):
        d = design(g)
        return certify(d.system, d.params_2d, theta, margins=False)

    print(f"load average {os.getloadavg()[0]:.2f}; paper-xy-rigid, 1 kHz, delay 1 sample")
    paper = boundary(lambda g: bool(cert(g).paper_certified[0]), 10.0, 1e6, 40)
    loop = boundary(lambda g: bool(cert(g).loop_certified[0]), 10.0, 1e6, 40)
    nodelay = boundary(lambda g: bool(cert(g).coupled_stable[0]), 10.0, 1e7, 40)
    ref = design(1e4)
    fz = frozen_verdict(ref.system, ref.params_2d, theta)
    frozen = float(fz.gain_margin[0]) * 1e4
    times: list[float] = []

    def lmi_passes(g: float) -> bool:
        d = design(g)
        r = common_lyapunov_adaptive(system_loop_model(d.system, d.params_2d))
        times.append(r.seconds)
        print(f"  lmi at {g:10.4g} V/m: {r.reason} ({r.seconds:.2f} s)", flush=True)
        return r.certified

    assert lmi_passes(paper), "the LMI must certify the paper's admissible gain"
    lmi = boundary(lmi_passes, paper, frozen, 9)
    from dualaxis.stability.lure import lure_model
    from dualaxis.stability.sector import sector_certificate_adaptive

    def sector_passes(g: float) -> bool:
        d = network(g)
        r = sector_certificate_adaptive(lure_model(d.system, d.params_2d), 0, theta)
        print(f"  sector (network) at {g:10.4g} V/m: {r.reason} ({r.seconds:.2f} s)", flush=True)
        return r.certified

    nd = network(1e4)
    net_frozen = float(frozen_verdict(nd.system, nd.params_2d, theta).gain_margin[0]) * 1e4
    sector = boundary(sector_passes, paper, net_frozen, 9) if sector_passes(paper) else 0.0
    d_lmi = design(lmi)
    c_lmi = certify(d_lmi.system, d_lmi.params_2d, theta, margins=False, lmi=True)
    sat_eps = float(c_lmi.saturation_eps[0])
    print("admissible Koren gain kp_c (kd_c = 0), V/m, over every heading of the circle:")
    for name, v in (
        ("paper g1-g3", paper),
        ("loop gain", loop),
        ("coupled_stable (no delay)", nodelay),
        ("frozen exact (delay)", frozen),
        ("LMI, any heading sequence", lmi),
        ("sector, Koren (linear: = LMI)", lmi),
        ("sector, network, tanh unit", sector),
        ("network frozen (linearised)", net_frozen),
    ):
        print(f"  {name:28s} {v:12.4g}   ({v / paper:6.1f} x paper)")
    print(f"LMI time per design: median {np.median(times):.2f} s, max {max(times):.2f} s "
          f"over {len(times)} solves")  # fmt: skip
    t0 = time.perf_counter()
    e0 = peak_radial(design(None))
    e1 = peak_radial(design(lmi))
    ep = peak_radial(design(paper))
    print(
        f"peak radial error, R = 50 mm at 2 m/min (cw/ccw worst), {time.perf_counter() - t0:.0f} s:"
    )
    print(f"  none                 {1e6 * e0:7.2f} um")
    print(f"  Koren at paper limit {1e6 * ep:7.2f} um ({100 * (1 - ep / e0):5.1f} % less)")
    print(f"  Koren at LMI limit   {1e6 * e1:7.2f} um ({100 * (1 - e1 / e0):5.1f} % less)")
    from dualaxis.contour_tests.plans import plan_test, run_plan

    plan = plan_test("circle", feed=FEED, accel=ACCEL, radius=RADIUS, overrun_deg=OVERRUN)
    c = run_plan(d_lmi, plan, {})
    peak = max(float(np.max(np.abs(v["u_peak"]))) for r in c.effort.values() for v in r.values())
    print(f"drive limit, locally, at the LMI's gain: the circle's peak command {peak:.2f} V "
          f"(limit 10 V: {'inside' if peak < 10 else 'SATURATES'}); unsaturated invariant "
          f"ellipsoid reaches |eps| {1e6 * sat_eps:.1f} um at rest, "
          f"{1e6 * sat_eps * max(0.0, 1 - peak / 10):.1f} um about the circle")  # fmt: skip


if __name__ == "__main__":
    main()
