"""The Pareto front's hypervolume against evaluations: NSGA-II (pymoo) beside weighted-sum
CMA-ES runs of the same budget, on the same objectives, constraints and machines; and the
front with and without the network.

Every evaluated candidate of every run is archived; a run's front after ``n`` evaluations
is the feasible non-dominated set of its first ``n`` candidates, and its hypervolume is
measured in objectives divided by the reference point (so the box is the unit cube).
CMA-ES minimises ``sum_i w_i f_i / ref_i`` (+ 10 + the constraint violation where a
constraint is violated): once with equal weights on the whole budget (``cmaes-ws1``), once
with the budget split over four weight vectors (``cmaes-ws4``).

    python benchmarks/bench_pareto.py [--compensator none] [--pop 24] [--generations 12]
        [--objectives contour,settling,peak_command] [--seeds 1,2,3] [--network]
        [--executor local|dask] [--workers N]

Each seed's run (and, with ``--network``, each compensator's) is one task of the executor
(:func:`dualaxis.tuning.multiseed.run_seeds`): the same fronts on any executor; the wall
times of runs that share the cores are not those of runs one after the other.
"""

from __future__ import annotations

import argparse
import os
import time

import cma
import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.core.executor import EXECUTORS, ExecutorSpec
from dualaxis.machine.uncertainty import preset_uncertainty
from dualaxis.tuning.multiseed import run_seeds
from dualaxis.tuning.pareto import (
    ParetoObjectives,
    hypervolume,
    nondominated,
    pareto_front,
)
from dualaxis.tuning.request import ContourRequest, TuneRequest

#: The reference point (the worst value counted) of each objective, SI.
REF = {"contour": 2e-3, "settling": 3.0, "peak_command": 10.5, "p90": 2e-3}


class Archive:
    """Wraps the evaluator: keeps every candidate's objectives and feasibility."""

    def __init__(self, ev: ParetoObjectives) -> None:
        self.ev, self.f, self.ok = ev, [], []

    def __call__(self, x):
        f, g = self.ev(x)
        self.f.append(f)
        self.ok.append(np.all(g <= 0, axis=1))
        return f, g

    def curve(self, ref, points):
        f, ok = np.vstack(self.f), np.concatenate(self.ok)
        out = []
        for n in points:
            fn = f[:n][ok[:n]]
            fn = fn[nondominated(fn)] if fn.size else fn
            out.append(hypervolume(fn, ref, ref))
        return out

    def front(self):
        f, ok = np.vstack(self.f), np.concatenate(self.ok)
        fn = f[ok]
        return fn[nondominated(fn)] if fn.size else fn


def evaluator(comp: str, objectives, samples: int) -> ParetoObjectives:
    req = TuneRequest(compensator=comp, contour=ContourRequest(tests=("circle",), radius="50mm"))
    return ParetoObjectives(
        req.problem(),
        objectives,
        ("certificate",),
        samples,
        0,
        preset_uncertainty("paper-xy"),
    )


def run_nsga2(comp, objectives, samples, pop, gens, seed):
    ev = evaluator(comp, objectives, samples)
    arch = Archive(ev)
    t0 = time.perf_counter()
    # pareto_front calls the evaluator it is given: hand it the archive's view.
    wrapped = _Wrapped(ev, arch)
    pareto_front(wrapped, pop_size=pop, generations=gens, seed=seed)  # type: ignore[arg-type]
    return arch, time.perf_counter() - t0


class _Wrapped:
    """The evaluator's interface with the archive recording each call."""

    def __init__(self, ev, arch):
        self._ev, self._arch = ev, arch

    def __getattr__(self, name):
        return getattr(self._ev, name)

    def __call__(self, x):
        return self._arch(x)


def run_cmaes(comp, objectives, samples, budget, weights, seed, popsize):
    ev = evaluator(comp, objectives, samples)
    arch = Archive(ev)
    b = ev.problem.bounds
    ref = np.array([REF[k] for k in objectives])
    t0 = time.perf_counter()
    per = budget // len(weights)
    for j, w in enumerate(weights):
        es = cma.CMAEvolutionStrategy(
            np.full(b.dim, 0.5),
            0.2,
            {"bounds": [0, 1], "seed": seed + j + 1, "popsize": popsize, "verbose": -9},
        )
        used = 0
        while used < per:
            u = np.array(es.ask())[: per - used]
            x = np.clip(b.to_external(u), b.lower, b.upper)
            f, g = arch(x)
            cv = np.sum(np.maximum(g, 0.0), axis=1)
            s = (f / ref) @ np.asarray(w) + np.where(cv > 0, 10.0 + cv, 0.0)
            if u.shape[0] < popsize:
                break
            es.tell(list(u), list(s))
            used += u.shape[0]
    return arch, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--compensator", default="none")
    ap.add_argument("--objectives", default="contour,settling,peak_command")
    ap.add_argument("--pop", type=int, default=24)
    ap.add_argument("--generations", type=int, default=12)
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--seeds", default="1", help="comma-separated; one run per seed")
    ap.add_argument("--network", action="store_true", help="fronts of none and neural")
    ap.add_argument("--executor", choices=EXECUTORS, default="local", help="local | dask")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (1: this one)")
    ap.add_argument("--scheduler", default=None, help="--executor dask: join this scheduler")
    a = ap.parse_args()
    try:
        spec = ExecutorSpec(a.executor, a.workers, a.scheduler)
    except DesignError as exc:
        ap.error(str(exc))
    objectives = tuple(a.objectives.split(","))
    ref = np.array([REF[o] for o in objectives])
    print(f"platform paper-xy, circle R 50 mm at 2 m/min, 1 kHz; objectives {objectives}")
    print(f"reference point {dict(zip(objectives, ref, strict=True))}; constraint: certificate")
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print(f"executor {spec.kind}, {spec.workers} worker(s): one task per run (seed)")
    seeds = [int(s) for s in a.seeds.split(",")]
    # Each seed's run is one task; its lines print in seed order as the tasks finish.
    if a.network:
        jobs = [(comp, objectives, a, seed, ref) for comp in ("none", "neural") for seed in seeds]
        texts = run_seeds(network_front, jobs, spec)
    else:
        texts = run_seeds(hv_curves, [(a, objectives, seed, ref) for seed in seeds], spec)
    for text in texts:
        print(text)


def _point(objectives, row) -> str:
    scale = {"contour": (1e6, "um"), "p90": (1e6, "um"), "settling": (1.0, "s")}
    return ", ".join(
        f"{o} {scale.get(o, (1.0, 'V'))[0] * v:.4g} {scale.get(o, (1.0, 'V'))[1]}"
        for o, v in zip(objectives, row, strict=True)
    )


def network_front(job) -> str:
    """One compensator's front of one seed, ``(comp, objectives, args, seed, ref)``: the
    lines to print."""
    comp, objectives, a, seed, ref = job
    arch, wall = run_nsga2(comp, objectives, a.samples, a.pop, a.generations, seed)
    n = sum(f.shape[0] for f in arch.f)
    fr = arch.front()
    fr = fr[np.argsort(fr[:, 0])]
    hv = arch.curve(ref, [n])[0]
    lines = [f"\n{comp}, seed {seed}: {n} evaluations, {wall:.1f} s; HV {hv:.4f}; {len(fr)} points"]
    lines.append("  lowest contour: " + _point(objectives, fr[0]))
    if "peak_command" in objectives:
        col = objectives.index("peak_command")
        for limit in (6.5, 7.0):
            ok = fr[fr[:, col] <= limit]
            if ok.size:
                lines.append(
                    f"  lowest contour with peak command <= {limit} V: " + _point(objectives, ok[0])
                )
    return "\n".join(lines)


def hv_curves(job) -> str:
    """The hypervolume curves of one seed, ``(args, objectives, seed, ref)``: NSGA-II and
    the two weighted-sum CMA-ES runs of its budget, as the table's lines."""
    a, objectives, seed, ref = job
    k = len(objectives)
    arch, wall = run_nsga2(a.compensator, objectives, a.samples, a.pop, a.generations, seed)
    budget = sum(f.shape[0] for f in arch.f)
    pts = np.linspace(budget / 6, budget, 6).astype(int)
    rows = {"nsga2": (arch.curve(ref, pts), wall)}
    eq = [np.full(k, 1.0 / k)]
    simplex = [np.eye(k)[i] * 0.7 + 0.3 / k for i in range(k)] + [np.full(k, 1.0 / k)]
    for name, ws in (("cmaes-ws1", eq), ("cmaes-ws4", simplex)):
        arch_c, wall_c = run_cmaes(a.compensator, objectives, a.samples, budget, ws, seed, a.pop)
        rows[name] = (arch_c.curve(ref, pts), wall_c)
    lines = [f"\ncompensator {a.compensator}; budget {budget} evaluations; seed {seed}"]
    lines.append("| run | " + " | ".join(f"HV @{n}" for n in pts) + " | wall s |")
    lines.append("|---|" + "---|" * (len(pts) + 1))
    for name, (curve, w) in rows.items():
        lines.append(f"| {name} | " + " | ".join(f"{v:.4f}" for v in curve) + f" | {w:.1f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
