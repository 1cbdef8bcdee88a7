"""Robust vs nominal tuning on the ISO 230-4 circle: the must-hold figures of issue 23.

For each compensator (none, Koren's ``pid``, ``neural``) on ``paper-xy`` with its preset
set, R = 50 mm at 2 m/min (cw and ccw, the ``dualaxis tune --test circle`` problem):

* a nominal tune (the default budget, CMA-ES, seed ``--seed``) and a robust tune
  (``--samples`` training machines, ``p90``, its default budget, the same seed), timed
  in the same run;
* both designs on ``--fresh`` fresh machines drawn from ``--fresh-seed`` (a seed never
  used in tuning): the peak radial error ``max |F|`` of each machine (the larger of cw
  and ccw; a machine whose linear loop is unstable counts as infinite), its nominal
  value, p50, p90, worst and the fraction unstable;
* the must-holds: (a) the robust design's p90 within 2x of its own nominal; (b) that p90
  at least 3x below the nominal design's p90; (c) the robust tune's wall time at most
  4x the nominal tune's;
* the B x M kernel throughput on the circle (path stage) beside the single-plant kernel.

A script, not a test (minutes per compensator)::

    nice -n 10 python benchmarks/bench_robust_tuning.py [--comps none pid neural]
        [--seed 0] [--samples 32] [--racing] [--fresh 1000] [--fresh-seed 20261224]
        [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace

import numpy as np


def peak_errors(problem, params, machines) -> np.ndarray:
    """``(len(machines),)`` peak radial error (m), the larger of the runs; inf unstable."""
    from dualaxis.simulation.kernel.machines import metrics_on_machines
    from dualaxis.tuning.robust import loop_stable_machines

    h = float(problem.system.sample_time)
    p = np.asarray(params, float)[None, :]
    peak = np.zeros(len(machines))
    for r in problem.objective.runs:
        for lo in range(0, len(machines), 250):  # bounded memory per call
            chunk = machines[lo : lo + 250]
            out = metrics_on_machines(
                chunk, p, r.scenario, path=r.scenario.path, window=r.window(h)
            )
            v = np.array([float(m.path.max_abs[0]) for m in out])
            peak[lo : lo + len(chunk)] = np.maximum(peak[lo : lo + len(chunk)], v)
    stable = np.concatenate(
        [
            loop_stable_machines(machines[lo : lo + 250], p)[:, 0]
            for lo in range(0, len(machines), 250)
        ]
    )
    return np.where(stable & np.isfinite(peak), peak, np.inf)


def stats(nominal: float, v: np.ndarray) -> dict:
    from dualaxis.tuning.robust import percentile

    return {
        "nominal_um": 1e6 * nominal,
        "p50_um": 1e6 * float(percentile(v, 50.0)),
        "p90_um": 1e6 * float(percentile(v, 90.0)),
        "worst_um": 1e6 * float(np.max(v)),
        "unstable": float(np.mean(~np.isfinite(v))),
    }


def throughput(problem, platform: str, m: int = 32, b: int = 13, reps: int = 3) -> dict:
    """Candidate-steps/s of B x M in one call vs B on the nominal machine, circle cw."""
    from dualaxis.machine.uncertainty import PRESET_SETS
    from dualaxis.simulation import simulate_metrics
    from dualaxis.simulation.kernel.machines import metrics_on_machines

    r = problem.objective.runs[0]
    h = float(problem.system.sample_time)
    w = r.window(h)
    x = problem.bounds.to_external(
        np.random.default_rng(1).uniform(size=(4 * b, problem.bounds.dim))
    )
    x = x[problem.feasible(x)][:b]
    ms = (problem.system, *PRESET_SETS[platform].sample(problem.system, m - 1, 5).systems)
    steps = r.samples(h)

    def best(fn):
        fn()
        ts = []
        for _ in range(reps):
            t = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t)
        return min(ts)

    t_bm = best(lambda: metrics_on_machines(ms, x, r.scenario, path=r.scenario.path, window=w))
    t_1 = best(
        lambda: simulate_metrics(problem.system, x, r.scenario, path=r.scenario.path, window=w)
    )
    n = x.shape[0]
    return {
        "B": n,
        "M": m,
        "steps": steps,
        "bxm_Msteps_per_s": n * m * steps / t_bm / 1e6,
        "single_Msteps_per_s": n * steps / t_1 / 1e6,
    }


def render(path: str) -> str:
    """The markdown table of a ``--json`` file."""
    data = json.load(open(path))
    lines = [
        "| compensator | design | nominal (µm) | p50 (µm) | p90 (µm) | worst (µm) | unstable "
        "| evaluations | tuning time (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for comp, row in data["rows"].items():
        for name in ("nominal", "robust"):
            r = row[name]
            lines.append(
                f"| {comp} | {name} | {r['nominal_um']:.1f} | {r['p50_um']:.1f} | "
                f"{r['p90_um']:.1f} | {r['worst_um']:.1f} | {100 * r['unstable']:.1f} % | "
                f"{r['evaluations']} | {row['tune_s'][name]:.0f} |"
            )
    lines += [
        "",
        "| compensator | (a) p90 <= 2x own nominal | (b) p90 >= 3x better | (c) time <= 4x |",
    ]
    lines.append("|---|---|---|---|")
    for comp, row in data["rows"].items():
        a, b = row["robust"], row["nominal"]
        t = row["tune_s"]
        lines.append(
            f"| {comp} | {a['p90_um'] / a['nominal_um']:.2f}x: "
            f"{'met' if row['must_hold']['a_p90_within_2x_nominal'] else 'NOT met'} | "
            f"{b['p90_um'] / a['p90_um']:.2f}x: "
            f"{'met' if row['must_hold']['b_p90_3x_better'] else 'NOT met'} | "
            f"{t['robust'] / t['nominal']:.2f}x: "
            f"{'met' if row['must_hold']['c_time_within_4x'] else 'NOT met'} |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--comps", nargs="+", default=["none", "pid", "neural"])
    ap.add_argument("--platform", default="paper-xy", help="a realistic preset with a set")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--objective", default="p90")
    ap.add_argument("--racing", action="store_true")
    ap.add_argument(
        "--evaluations", type=int, default=None, help="robust budget (default: its own)"
    )
    ap.add_argument("--nominal-evaluations", type=int, default=None, help="(smoke runs)")
    ap.add_argument("--fresh", type=int, default=1000)
    ap.add_argument("--fresh-seed", type=int, default=20261224)
    ap.add_argument("--json", default=None)
    ap.add_argument(
        "--reuse-nominal",
        default=None,
        help="take the nominal tunes (rows and times) from this earlier --json run of the "
        "same seed instead of tuning them again",
    )
    ap.add_argument(
        "--baseline-from",
        default=None,
        help="warm-start each compensated tune from the PID gains of the uncompensated "
        "design of the same kind (nominal or robust) in this earlier --json run, as "
        "`tune --baseline` does; its times include that design's",
    )
    ap.add_argument("--render", default=None, help="print the tables of a --json file and stop")
    args = ap.parse_args()
    if args.render:
        print(render(args.render))
        return

    from dualaxis.machine.uncertainty import PRESET_SETS
    from dualaxis.tuning import tune
    from dualaxis.tuning.request import ContourRequest, Search, TuneRequest
    from dualaxis.tuning.robust_objective import RobustObjective

    print(f"load average {os.getloadavg()}", flush=True)
    rows = {}
    base = json.load(open(args.baseline_from))["rows"]["none"] if args.baseline_from else None

    def warm(kind):
        return None if base is None else np.asarray(base[kind]["params"][:6])

    def base_time(kind):
        return 0.0 if base is None else base["tune_s"][kind]

    for comp in args.comps:
        req = TuneRequest(
            platform=args.platform,
            compensator=comp,
            contour=ContourRequest(tests=("circle",)),
            search=Search(seed=args.seed),
        )
        p = req.problem()
        if comp == args.comps[0]:
            print("throughput", throughput(p, args.platform), flush=True)
        u = PRESET_SETS[args.platform]
        rp = replace(
            p,
            robust=RobustObjective(
                u, args.samples, args.objective, seed=args.seed, racing=args.racing
            ),
        )
        # Compile the kernels first: neither timed tune pays for it.
        x0 = p.bounds.to_external(np.full((1, p.bounds.dim), 0.5))
        rp.robust.evaluate(rp.system, x0, rp.scenario, rp.fitness, rp.objective)
        reused = None
        if args.reuse_nominal:
            reused = json.load(open(args.reuse_nominal))["rows"][comp]
            t_nom = reused["tune_s"]["nominal"]
        else:
            t = time.perf_counter()
            nom = tune(
                p, seed=args.seed, evaluations=args.nominal_evaluations, warm_start=warm("nominal")
            )
            t_nom = time.perf_counter() - t + base_time("nominal")
            print(f"{comp}: nominal tune {t_nom:.1f} s", flush=True)
        t = time.perf_counter()
        rob = tune(rp, seed=args.seed, evaluations=args.evaluations, warm_start=warm("robust"))
        t_rob = time.perf_counter() - t + base_time("robust")
        print(
            f"{comp}: robust tune {t_rob:.1f} s, {rob.optimization.evaluations} evals", flush=True
        )
        fresh = u.sample(p.system, args.fresh, args.fresh_seed).systems
        row = {"tune_s": {"nominal": t_nom, "robust": t_rob}}
        runs = [("robust", rob)] if reused else [("nominal", nom), ("robust", rob)]
        if reused:
            row["nominal"] = reused["nominal"]
        for name, res in runs:
            nominal = peak_errors(p, res.params, (p.system,))[0]
            row[name] = stats(nominal, peak_errors(p, res.params, fresh))
            row[name]["params"] = [float(v) for v in res.params]
            row[name]["fitness"] = res.fitness
            row[name]["evaluations"] = res.optimization.evaluations
            if res.evaluation.robust is not None:
                row[name]["training"] = res.evaluation.robust.summary(0)
        a, b = row["robust"], row["nominal"]
        row["must_hold"] = {
            "a_p90_within_2x_nominal": bool(a["p90_um"] <= 2 * a["nominal_um"]),
            "b_p90_3x_better": bool(np.isfinite(a["p90_um"]) and b["p90_um"] >= 3 * a["p90_um"]),
            "c_time_within_4x": bool(t_rob <= 4 * t_nom),
        }
        rows[comp] = row
        print(comp, json.dumps(row), flush=True)
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"args": vars(args), "rows": rows}, f, indent=1)
    print(f"load average {os.getloadavg()}", flush=True)


if __name__ == "__main__":
    main()
