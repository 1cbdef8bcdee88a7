"""Settling times of the example step designs, kernel and numpy, with each design's own
specification band (issue 23 item 3). ``benchmarks/fingerprint.py`` hashes no settling
time, so this is the bit-identity check of the band: run it on the code before and after
and compare (the paper presets' lines must match bit for bit).

Usage: ``python benchmarks/settling_band.py`` (prints one line per design and engine:
the settling times' hex and the band used).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

import dualaxis as da
from dualaxis.tuning.evaluation import design_specification

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ("paper-15deg", "polisher-case4-pid", "xy-pid-stiff", "xy-pid-step-tuned")


def main() -> None:
    for name in EXAMPLES:
        d = da.load_design(ROOT / "examples" / f"{name}.toml")
        rng = np.random.default_rng(0)
        pop = np.asarray(d.params) * np.exp(0.05 * rng.standard_normal((8, len(d.params))))
        spec = design_specification(d)
        band = spec.band(d.scenario.targets) if hasattr(spec, "band") else None
        kw = {} if band is None else {"band": band}
        for engine in ("kernel", "numpy"):
            m = da.simulate_metrics(d.system, pop, d.scenario, engine=engine, **kw)
            st = np.concatenate([m.x.settling_time, m.y.settling_time])
            digest = hashlib.sha256(st.tobytes()).hexdigest()[:16]
            print(f"{engine:6s} {name:20s} {digest} band={band} first={st[0]:.6g},{st[8]:.6g} s")
    # Where the band moves a number: a 50 um step at 15 deg on paper-xy-rigid (1 um
    # encoder; Y's target 12.9 um, 2 % of it a quarter count), stiff gains.
    from dualaxis.tuning.problem import TuningProblem

    p = TuningProblem.paper(15.0, "none", platform="paper-xy-rigid", amplitude=50e-6)
    x = np.array([[8000.0, 1e5, 200.0] * 2])
    band = p.fitness.spec.band(p.scenario.targets) if hasattr(p.fitness.spec, "band") else None
    kw = {} if band is None else {"band": band}
    for engine in ("kernel", "numpy"):
        m = da.simulate_metrics(p.system, x, p.scenario, engine=engine, **kw)
        ts = (float(m.x.settling_time[0]), float(m.y.settling_time[0]))
        print(f"{engine:6s} paper-xy-rigid 50um   band={band} settling x, y = {ts} s")


if __name__ == "__main__":
    main()
