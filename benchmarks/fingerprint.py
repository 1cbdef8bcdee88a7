"""Fingerprints of the package's results, for refactors that must change no number.

Run it before and after a change and compare the printed SHA-256 digests: every line must
match. It covers the compiled kernel and the numpy reference (step and circle runs of the
example designs, with every realistic stage), the certificate, the stability screen, short
EP and CMA-ES tunes, a contour-test analysis and the paper's quick reproduction.

    python benchmarks/fingerprint.py [--skip-reproduce] > before.txt
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import dualaxis as da

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ["paper-15deg", "xy-pid-stiff", "xy-pid-step-tuned", "neural-arc", "polisher-case4-pid"]


def digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a, dtype=float))
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def _population(design, n: int = 24, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    base = np.asarray(design.params, dtype=float)
    return base * np.exp(0.05 * rng.standard_normal((n, base.size)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-reproduce", action="store_true")
    args = ap.parse_args()
    for name in EXAMPLES:
        d = da.load_design(ROOT / "examples" / f"{name}.toml")
        pop = _population(d)
        res = da.simulate(d.system, pop, d.scenario)
        print(f"kernel  {name:22s} {digest(res.x, res.y, res.u_x, res.u_y)}")
        ref = da.simulate(d.system, pop[:3], d.scenario, engine="numpy")
        print(f"numpy   {name:22s} {digest(ref.x, ref.y, ref.u_x, ref.u_y)}")
        if isinstance(d.scenario, da.StepScenario):
            m = da.simulate_metrics(d.system, pop, d.scenario)
            print(f"metrics {name:22s} {digest(m.contour['max'], m.contour['iae'])}")
        theta = getattr(d.scenario, "theta", None)
        theta = np.linspace(-np.pi / 2, np.pi / 2, 13) if callable(theta) else theta
        cert = da.certify(d.system, pop, theta)
        print(f"certify {name:22s} {digest(cert.g1, cert.g2, cert.g3, cert.loop_gain)}")
    from dualaxis.contour_tests.plans import plan_test, run_plan

    d = da.load_design(ROOT / "examples" / "xy-pid-stiff.toml")
    circ = run_plan(d, plan_test("circle", feed=2 / 60, accel=0.5), {})
    text = json.dumps(circ.to_dict(), sort_keys=True, default=str)
    print(f"circle  xy-pid-stiff           {hashlib.sha256(text.encode()).hexdigest()[:16]}")
    _every_element()
    for opt in ("ep", "cmaes"):
        for comp in ("none", "neural"):
            p = da.TuningProblem.paper(angle_deg=15.0, compensator=comp)
            t = da.tune(p, seed=3, evaluations=700, optimizer=opt)
            print(f"tune    {opt:5s} {comp:16s} {digest(t.params, [t.fitness])}")
    if not args.skip_reproduce:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "r"
            subprocess.run(
                [sys.executable, "-m", "dualaxis", "reproduce", "--quick", "--out", str(out)],
                check=True,
                capture_output=True,
            )
            summary = json.loads((out / "summary.json").read_text())
            summary.pop("run")  # when, how long and with which versions: not results
            text = json.dumps(summary, sort_keys=True)
            print(
                f"reproduce --quick              {hashlib.sha256(text.encode()).hexdigest()[:16]}"
            )


#: Every axis element on (the disturbance observer too) with Koren's CCC on the realistic
#: table: the loop of tests/axis_elements/test_elements_loop.py.
ELEMENTS = """
platform = "paper-xy"
sample_time = 1e-3
[controller.x]
kp = 5000.0
ki = 50000.0
kd = 60.0
[controller.y]
kp = 3000.0
ki = 30000.0
kd = 40.0
[compensator]
kind = "pid"
kp = 800.0
ki = 0.0
kd = 0.0
[[axis_element]]
kind = "feedforward"
ff1_x = 80.0
ff1_y = 47.0
ff2_x = 5.8
ff2_y = 3.7
preview = 1
[[axis_element]]
kind = "model-inverse"
gain_x = 0.1
gain_y = 0.2
[[axis_element]]
kind = "friction-feedforward"
fraction_x = 0.9
fraction_y = 0.8
smoothing_velocity = "0.2 mm/s"
preview = 1
[[axis_element]]
kind = "friction-model-feedforward"
fraction_x = 0.3
fraction_y = 0.2
substeps = 4
[[axis_element]]
kind = "reversal-pulse"
amplitude_x = 0.2
amplitude_y = 0.1
duration = "5 ms"
lead = "2 ms"
[[axis_element]]
kind = "disturbance-observer"
order = 3
bandwidth_x = 20.0
bandwidth_y = 30.0
gain_x = 0.7
gain_y = 0.6
[[axis_element]]
kind = "zpetc"
"""


def _every_element() -> None:
    """Series and metrics of the kernel with every axis element, on a step and on the ISO
    circle with its path stage; the numpy reference on a short circle."""
    from dualaxis.references.paths import PathScenario, TrapezoidalProfile, standard
    from dualaxis.simulation.kernel import metrics_compiled, simulate_compiled

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "every-element.toml"
        path.write_text(ELEMENTS)
        d = da.load_design(path)
    pop = _population(d, 24, 7)
    prof = TrapezoidalProfile(2.0 / 60.0, 0.5)
    circle = PathScenario(standard.circle(0.05, overrun_deg=90.0), prof, dwell_after=0.1)
    step = da.StepScenario(15.0, 1e-3, 3.0)
    for name, sc in (("step", step), ("circle", circle)):
        res = simulate_compiled(d.system, pop, sc)
        print(f"kernel  every-element {name:8s} {digest(res.x, res.y, res.u_x, res.u_y, res.d)}")
        if name == "step":
            m = metrics_compiled(d.system, pop, sc)
        else:
            m = metrics_compiled(d.system, pop, sc, path=sc.path, window=sc.window(1e-3, "circle"))
            print(f"path    every-element {name:8s} {digest(m.path.max_abs, m.path.rms)}")
        print(f"metrics every-element {name:8s} {digest(m.contour['max'], m.contour['iae'])}")
    short = PathScenario(standard.circle(0.005, overrun_deg=30.0), prof, dwell_after=0.05)
    ref = da.simulate(d.system, pop[:3], short, engine="numpy")
    print(f"numpy   every-element circle5  {digest(ref.x, ref.y, ref.u_x, ref.u_y, ref.d)}")


if __name__ == "__main__":
    main()
