"""Wall time of tuning: a paper-sized run, the 13-angle gain schedule, and how time grows.

* A paper-sized tune: EP with omega_p = 100 parents and l = 7 offspring each (700
  candidates a generation), 25 generations, a 15 deg step of 3 s at 1 kHz, the neural
  compensator — with the time split between the compiled simulation, the stability
  certificate, the nominal-stability filter and the rest (optimiser, fitness arithmetic).
* The 13-angle schedule (-90..90 deg in 15 deg steps) with ``tune_schedule``, without
  compensator (the paper's Case 1) and with the neural one, on as many worker processes
  as the machine has CPUs.
* A table of the time per generation against the population size and the simulated
  duration.

The machine may be shared: the load average is printed before and after. A script, not
a test::

    python benchmarks/bench_tune.py [--quick] [--workers N] [--skip-schedule]
"""

from __future__ import annotations

import argparse
import os
import time
from collections import defaultdict
from contextlib import contextmanager

import numpy as np


@contextmanager
def timed_calls(targets):
    """Accumulate wall time spent in ``module.name`` for each ``(module, name)``."""
    spent: dict[str, float] = defaultdict(float)
    saved = []
    for mod, name in targets:
        fn = getattr(mod, name)
        saved.append((mod, name, fn))

        def wrapper(*a, _fn=fn, _name=name, **k):
            t0 = time.perf_counter()
            try:
                return _fn(*a, **k)
            finally:
                spent[_name] += time.perf_counter() - t0

        setattr(mod, name, wrapper)
    try:
        yield spent
    finally:
        for mod, name, fn in saved:
            setattr(mod, name, fn)


def paper_tune(generations: int, n_parents: int, duration: float, seed: int = 0):
    from dualaxis import fitness, kernel
    from dualaxis.tuning import TuningProblem, tune
    from dualaxis.tuning import problem as tuning_problem

    problem = TuningProblem.paper(15.0, "neural", duration=duration)
    # Patched where they are looked up: TuningProblem.feasible calls them in tuning.problem.
    targets = [(kernel, "simulate_metrics"), (fitness, "certify"), (tuning_problem, "certify")]
    targets += [
        (m, "nominal_stable") for m in (fitness, tuning_problem) if hasattr(m, "nominal_stable")
    ]
    with timed_calls(targets) as spent:
        t0 = time.perf_counter()
        res = tune(
            problem,
            optimizer="ep",
            generations=generations,
            n_parents=n_parents,
            n_offspring=7,
            seed=seed,
        )
        wall = time.perf_counter() - t0
    return wall, res, dict(spent)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small table, schedule without network")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--skip-schedule", action="store_true")
    args = ap.parse_args()

    from dualaxis import simulation as kernel
    from dualaxis.tuning import TuningProblem, parse_angles, tune_schedule

    load0 = os.getloadavg()
    print(
        f"dualaxis tuning benchmark, {os.cpu_count()} CPUs, load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}"
    )
    # Load (or compile) the kernel before timing anything.
    warm = TuningProblem.paper(15.0, "neural")
    kernel.metrics_compiled(warm.system, np.ones((1, warm.system.n_params)), warm.scenario)

    print(
        "\nPaper-sized tune: EP, omega_p = 100, l = 7, 25 generations, 15 deg, 3 s at 1 kHz, neural"
    )
    wall, res, spent = paper_tune(25, 100, 3.0)
    opt = res.optimization
    n_eval = getattr(opt, "evaluations", None)
    print(
        f"  wall time {wall:.2f} s; {opt.generation} generations ({opt.stop_reason}), "
        f"{n_eval} fitness evaluations, best O_bar {float(np.max(opt.fitness)):.4g}"
    )
    sim = spent.get("simulate_metrics", 0.0)
    cert = spent.get("certify", 0.0)
    nom = spent.get("nominal_stable", 0.0)
    rest = wall - sim - cert - nom
    print(
        f"  simulation (kernel) {sim:.2f} s ({100 * sim / wall:.0f} %), stability certificate "
        f"{cert:.2f} s ({100 * cert / wall:.0f} %), nominal-stability filter {nom:.2f} s "
        f"({100 * nom / wall:.0f} %), rest {rest:.2f} s ({100 * rest / wall:.0f} %)"
    )
    if n_eval:
        steps = n_eval * 3000
        print(f"  kernel throughput inside the tune: {steps / sim / 1e6:.1f} M candidate-steps/s")
    print(f"  target <= 5 s: {'met' if wall <= 5.0 else 'NOT met'}")

    if not args.skip_schedule:
        angles = parse_angles("-90:90:15")
        kinds = ("none",) if args.quick else ("none", "neural")
        for comp in kinds:
            print(
                f"\n13-angle schedule, compensator {comp}: EP 100 x 7, 25 generations per angle, "
                f"{args.workers} worker process(es)"
            )
            t0 = time.perf_counter()
            _, results = tune_schedule(
                angles,
                compensator=comp,
                optimizer="ep",
                generations=25,
                n_parents=100,
                n_offspring=7,
                workers=args.workers,
            )
            wall_s = time.perf_counter() - t0
            per = [r.run_time for r in results]
            extra = f"; per angle {min(per):.1f}-{max(per):.1f} s inside the workers" if per else ""
            print(f"  wall time {wall_s:.1f} s for {angles.size} angles{extra}")
            print(f"  target <= 60 s: {'met' if wall_s <= 60.0 else 'NOT met'}")

    gens = 5
    print(f"\nTime per generation against size (EP, l = 7, neural, 15 deg, {gens} generations)")
    pops = (25, 50, 100) if args.quick else (25, 50, 100, 200)
    durations = (1.0, 3.0) if args.quick else (1.0, 2.0, 3.0, 6.0)
    head = " ".join(f"{f'{d:g} s':>22s}" for d in durations)
    print(f"  {'omega_p':>8s} {'offspring':>9s} {head}")
    for n_par in pops:
        cells = []
        for d in durations:
            w, r, sp = paper_tune(gens, n_par, d)
            g = max(r.optimization.generation, 1)
            cells.append(
                f"{w / g:6.3f} ({sp.get('simulate_metrics', 0.0) / g:5.3f}, {r.optimization.evaluations / g:5.0f})"
            )
        print(f"  {n_par:8d} {7 * n_par:9d} " + " ".join(f"{c:>22s}" for c in cells))
    print(
        "  cells: wall s per generation (kernel s per generation, fitness evaluations per generation)"
    )
    load1 = os.getloadavg()
    print(f"\nload average after: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")


if __name__ == "__main__":
    main()
