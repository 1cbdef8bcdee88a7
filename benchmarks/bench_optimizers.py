"""EP against CMA-ES on the paper's tuning problem at equal numbers of evaluations.

The problem is :meth:`dualaxis.tuning.TuningProblem.paper` at 15 deg (``paper-xy``, a
3 s step of 1 m, 1 kHz) with the default fitness, in three configurations:

``none``
    the six PID gains alone;
``neural-cold``
    gains and the 2-H-1 network from scratch (the default ``dualaxis tune``);
``neural-warm``
    the same, warm-started from the same optimiser's tuned ``none`` design of the same
    seed (what ``dualaxis tune --baseline`` does).

Optimisers (each run is one :func:`dualaxis.tuning.tune` call):

``ep``
    the paper's EP as :func:`tune` runs it (omega_p = 100, l = 7, 25 generations:
    ``100 + 24 * 700 = 16,900`` evaluations nominally; discarded offspring lower it).
``cmaes``
    CMA-ES capped at the same number of evaluations, with pycma's default population,
    and the three settings it needs on this problem (see :func:`cmaes_settings`).
``cmaes-shipped``
    CMA-ES with :func:`tune`'s defaults (same budget): a diagnostic row showing what
    ``--optimizer cmaes`` does today.

Run ``python benchmarks/bench_optimizers.py`` (about 4 min on 2 cores), ``--quick`` for a
smoke run, ``--json`` for the raw numbers (histories included) on stdout; the table then
goes to stderr. Progress always goes to stderr. ``--executor local|dask --workers N``
runs each (optimiser, seed) as one task (:func:`dualaxis.tuning.multiseed.run_seeds`):
the same designs and fitness values, but the runs then share the cores, so their wall
times (and seconds to a target) are not those of runs one after the other.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.core.executor import EXECUTORS, ExecutorSpec
from dualaxis.core.jsonio import dumps
from dualaxis.tuning import TuneResult, TuningProblem, package_versions, tune
from dualaxis.tuning.multiseed import run_seeds

#: Configuration name -> (compensator, warm start from the tuned ``none`` design).
CONFIGS: dict[str, tuple[str, bool]] = {
    "none": ("none", False),
    "neural-cold": ("neural", False),
    "neural-warm": ("neural", True),
}
OPTIMIZERS = ("ep", "cmaes", "cmaes-shipped")
#: Fractions of the best fitness seen by any optimiser in a configuration.
TARGET_FRACTIONS = (0.99, 0.999)
ANGLE_DEG = 15.0
#: Initial CMA-ES step of a compensator weight, relative to the PID gains' (see below).
CMA_COMPENSATOR_STD = 0.04
#: Initial CMA-ES step (unit box) around a warm start: EP's ``warm_spread``.
CMA_WARM_SIGMA0 = 0.05


@dataclass(frozen=True)
class Budget:
    """EP's population sizes and generations; their evaluation count is both budgets."""

    n_parents: int = 100
    n_offspring: int = 7
    generations: int = 25

    @property
    def evaluations(self) -> int:
        """Nominal evaluations: the initial parents, then ``l`` offspring per parent."""
        return self.n_parents + (self.generations - 1) * self.n_parents * self.n_offspring


PAPER = Budget()
QUICK = Budget(n_parents=10, n_offspring=3, generations=4)


def cmaes_popsize(dim: int, popsize: int | None) -> int:
    """pycma's default population ``4 + floor(3 ln dim)`` unless one is given."""
    return popsize if popsize is not None else 4 + int(3 * math.log(dim))


def cmaes_settings(problem: TuningProblem, budget: Budget, warm: bool, popsize: int | None):
    """``(popsize, generations, settings)`` of the benchmark's CMA-ES.

    * pycma's absolute function-value stops (``tolfun``, ``tolfunhist``,
      ``tolflatfitness``) are off: ``O_bar = exp(-J)`` is ~1e-20 over a whole first
      generation, which ``tolfun = 1e-11`` takes for convergence (measured: the shipped
      settings stop after generation 1). The relative xi test of :func:`tune` stays on.
    * Compensator weights start with ``CMA_COMPENSATOR_STD`` times the PID gains' step
      (``CMA_stds``), i.e. near "no compensation" like EP's initial population: with the
      full step (0.25 of the weight box) the certificate rejects almost every candidate.
    * Around a warm start, ``sigma0 = CMA_WARM_SIGMA0`` (EP's warm spread) instead of
      0.25, which would throw away the warm start's gains.
    * Generations are not the limit (twice the nominal number); ``max_evaluations``
      caps the run at EP's nominal budget.
    """
    dim = problem.system.n_params
    lam = cmaes_popsize(dim, popsize)
    options: dict = {"tolfun": 0.0, "tolfunhist": 0.0, "tolflatfitness": 10**9}
    if dim > 6:
        options["CMA_stds"] = [1.0] * 6 + [CMA_COMPENSATOR_STD] * (dim - 6)
    settings = {"options": options, "max_evaluations": budget.evaluations}
    if warm:
        settings["sigma0"] = CMA_WARM_SIGMA0
    return lam, 2 * math.ceil(budget.evaluations / lam), settings


def run_one(
    config: str,
    optimizer: str,
    seed: int,
    budget: Budget,
    warm_start: np.ndarray | None,
    popsize: int | None,
) -> tuple[dict, TuneResult | None]:
    """One tuning run; returns its record (a failed run is recorded, not raised)."""
    compensator, warm = CONFIGS[config]
    problem = TuningProblem.paper(ANGLE_DEG, compensator)
    kw: dict = {"seed": seed, "platform": "paper-xy", "warm_start": warm_start}
    if optimizer == "ep":
        kw.update(
            optimizer="ep",
            generations=budget.generations,
            n_parents=budget.n_parents,
            n_offspring=budget.n_offspring,
        )
        lam = None
    else:
        kw["optimizer"] = "cmaes"
        if optimizer == "cmaes":
            lam, gens, settings = cmaes_settings(problem, budget, warm, popsize)
        else:  # tune()'s defaults; only the budget is ours
            lam = cmaes_popsize(problem.system.n_params, popsize)
            gens = 2 * math.ceil(budget.evaluations / lam)
            settings = {"max_evaluations": budget.evaluations}
        kw.update(generations=gens, popsize=lam, settings=settings)
    records: list = []  # (GenerationRecord, seconds since the start)
    t0 = time.perf_counter()

    def on_generation(r) -> None:
        records.append((r, time.perf_counter() - t0))

    try:
        res = tune(problem, callback=on_generation, **kw)
        error = None
    except DesignError as exc:
        res, error = None, str(exc)
    wall = time.perf_counter() - t0
    rec = {
        "config": config,
        "optimizer": optimizer,
        "seed": seed,
        "popsize": lam,
        "ok": res is not None,
        "error": error,
        "wall_time": wall,
        "warm_start": None if warm_start is None else [float(v) for v in warm_start],
    }
    history = {
        "evaluations": [r.evaluations for r, _ in records],
        "best_so_far": [r.best_so_far for r, _ in records],
        "time": [t for _, t in records],
    }
    if res is None:
        last = records[-1][0] if records else None
        rec.update(
            fitness=None,
            evaluations=last.evaluations if last else 0,
            generations=last.generation if last else 0,
            discarded=None,
            stop_reason=error,
            history=history,
        )
        return rec, None
    o, ev = res.optimization, res.evaluation
    rec.update(
        fitness=res.fitness,
        evaluations=int(o.evaluations),
        generations=int(o.generation),
        discarded=int(o.discarded),
        stop_reason=o.stop_reason,
        history=history,
        contour_max=float(ev.metrics.contour["max"][0]),
        contour_iae=float(ev.metrics.contour["iae"][0]),
        spec_met=res.spec_met(),
        certified=bool(problem.fitness.certified(ev.certificate)[0]),
        params=[float(v) for v in res.params],
    )
    return rec, res


def evaluations_to_reach(rec: dict, target: float, key: str = "evaluations") -> float:
    """Evaluations (or, with ``key="time"``, seconds) after which the run's best-so-far
    first reached ``target``; inf if it never did."""
    h = rec["history"]
    for n, b in zip(h[key], h["best_so_far"], strict=True):
        if b is not None and b >= target:
            return float(n)
    return math.inf


def _median(values: Sequence[float]) -> float:
    """Median, inf when the middle value is (half or more targets not reached)."""
    v = np.sort(np.asarray(values, float))
    if v.size == 0:
        return math.nan
    n = v.size
    return float(v[n // 2]) if n % 2 else float(0.5 * (v[n // 2 - 1] + v[n // 2]))


def _low_median(values: Sequence[float]) -> float:
    """The lower median: a value at least half the entries reach or beat (with an even
    count the ordinary median can lie above what half the runs reached)."""
    v = np.sort(np.asarray(values, float))
    return float(v[(v.size - 1) // 2]) if v.size else math.nan


def _fitness_stats(rs: list[dict]) -> list[float]:
    # A failed run produced no design: it scores O_bar = 0 in the statistics.
    return [r["fitness"] if r["ok"] else 0.0 for r in rs]


def summarise(runs: list[dict]) -> dict:
    """Per-configuration targets, per-(configuration, optimiser) statistics and ratios.

    Targets, in order: ``common`` — the lower of EP's and CMA-ES's median best ``O_bar``,
    a level both reach in half their runs, so their evaluations to it compare — then
    ``TARGET_FRACTIONS`` of the best ``O_bar`` seen by any run of the configuration.
    Evaluations (and seconds) to a target are medians over seeds with "never" = inf; with
    an even number of seeds, the lower median (and so is ``common``).
    """
    out: dict = {}
    for config in CONFIGS:
        cr = [r for r in runs if r["config"] == config]
        if not cr:
            continue
        by_opt = {o: [r for r in cr if r["optimizer"] == o] for o in OPTIMIZERS}
        by_opt = {o: rs for o, rs in by_opt.items() if rs}
        best_seen = max((r["fitness"] for r in cr if r["ok"]), default=0.0)
        medians = [_low_median(_fitness_stats(by_opt[o])) for o in ("ep", "cmaes") if o in by_opt]
        common = min(medians) if medians else math.nan
        labels = ["common", *(f"{100 * f:g} %" for f in TARGET_FRACTIONS)]
        targets = [common, *(f * best_seen for f in TARGET_FRACTIONS)]
        per_opt = {}
        for opt, rs in by_opt.items():
            fit = _fitness_stats(rs)
            ok = [r for r in rs if r["ok"]]
            best = max(ok, key=lambda r: r["fitness"]) if ok else None
            reach = [[evaluations_to_reach(r, t) for r in rs] for t in targets]
            per_opt[opt] = {
                "runs": len(rs),
                "failed": len(rs) - len(ok),
                "fitness_median": _median(fit),
                "fitness_min": min(fit),
                "fitness_max": max(fit),
                "evaluations_median": _median([r["evaluations"] for r in rs]),
                "evaluations_min": min(r["evaluations"] for r in rs),
                "evaluations_max": max(r["evaluations"] for r in rs),
                "to_target_median": [_low_median(x) for x in reach],
                "to_target_reached": [int(np.isfinite(x).sum()) for x in reach],
                "to_target_seconds_median": [
                    _low_median([evaluations_to_reach(r, t, "time") for r in rs]) for t in targets
                ],
                "spec_met": sum(bool(r.get("spec_met")) for r in rs),
                "certified": sum(bool(r.get("certified")) for r in rs),
                "best_seed": None if best is None else best["seed"],
                "best_contour_max": None if best is None else best["contour_max"],
                "best_contour_iae": None if best is None else best["contour_iae"],
                "best_spec_met": None if best is None else best["spec_met"],
                "best_certified": None if best is None else best["certified"],
                "wall_median": _median([r["wall_time"] for r in rs]),
                "wall_total": sum(r["wall_time"] for r in rs),
                "stop_reasons": sorted({_short_reason(r["stop_reason"]) for r in rs}),
            }
        ratios = {}
        if "ep" in per_opt and "cmaes" in per_opt:
            e, c = per_opt["ep"], per_opt["cmaes"]
            speed = [
                _speedup(a, b, e["evaluations_median"])
                for a, b in zip(e["to_target_median"], c["to_target_median"], strict=True)
            ]
            ratios = {
                "fitness_median_cmaes_over_ep": _ratio(c["fitness_median"], e["fitness_median"]),
                "to_target_ep_over_cmaes": [v for v, _ in speed],
                "to_target_lower_bound": [lb for _, lb in speed],
                "wall_median_ep_over_cmaes": _ratio(e["wall_median"], c["wall_median"]),
                "seconds_to_common": {
                    "ep": e["to_target_seconds_median"][0],
                    "cmaes": c["to_target_seconds_median"][0],
                },
            }
        out[config] = {
            "best_seen": best_seen,
            "target_labels": labels,
            "targets": targets,
            "optimizers": per_opt,
            "ratios": ratios,
        }
    return out


def _ratio(a: float, b: float) -> float:
    if not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return math.nan
    return a / b


def _speedup(ep_to: float, cma_to: float, ep_evaluations: float) -> tuple[float, bool]:
    """``(EP / CMA-ES evaluations to a target, is it a lower bound)``: when EP never
    reaches it, its whole budget over CMA-ES's count bounds the ratio from below."""
    if math.isfinite(ep_to) or not math.isfinite(cma_to):
        return _ratio(ep_to, cma_to), False
    return _ratio(ep_evaluations, cma_to), True


def _short_reason(reason: str | None) -> str:
    r = reason or ""
    if r.startswith("fitness spread"):
        return "xi"
    if r.startswith("pycma"):
        return "pycma " + ",".join(re.findall(r"'(\w+)'", r))
    if "max_generations" in r:
        return "generations"
    if "max_evaluations" in r:
        return "evaluations"
    if "no candidate" in r:
        return "failed: no finite fitness"
    return r[:40]


def _fmt_evals(v: float, reached: int, n: int) -> str:
    if not math.isfinite(v):
        return f"never ({reached}/{n})"
    return f"{v:,.0f} ({reached}/{n})"


def _fmt_ratio(v: float, lower_bound: bool = False) -> str:
    if not math.isfinite(v):
        return "n/a"
    return f"{'> ' if lower_bound else ''}{v:.3g}x"


def format_table(summary: dict, budget: Budget, seeds: Sequence[int]) -> str:
    """The human-readable report: one block per configuration, then the ratios."""
    lines = [
        f"EP vs CMA-ES, paper problem at {ANGLE_DEG:g} deg (paper-xy, 3 s step, 1 kHz), "
        f"default fitness; seeds {list(seeds)}",
        f"budget: EP omega_p={budget.n_parents}, l={budget.n_offspring}, "
        f"{budget.generations} generations = {budget.evaluations:,} evaluations nominal; "
        "CMA-ES capped at the same",
        "O_bar: best of each run, median [min, max] over seeds (failed run = 0); "
        "evals: actual evaluations, median",
        "to <target>: median evaluations until the run's best reached the target "
        "(runs that did / runs); targets: 'common' = the lower of EP's and CMA-ES's "
        "median O_bar, 'f %' = f % of the best O_bar seen in the configuration",
        "eps_max, IAE: peak contour error and its time integral of the best seed's design; "
        "spec / cert: runs whose design meets the spec / passes g1-g3 < 1; "
        "wall: median per run",
        "",
    ]
    for config, s in summary.items():
        labels, t = s["target_labels"], s["targets"]
        lines.append(
            f"[{config}]  best O_bar seen {s['best_seen']:.6g}; targets "
            + ", ".join(f"{lab} = {v:.6g}" for lab, v in zip(labels, t, strict=True))
        )
        lines.append(
            f"{'optimizer':<14} {'O_bar median [min, max]':<31} {'evals':>7} "
            + " ".join(f"{'to ' + lab:>16}" for lab in labels)
            + f" {'eps_max um':>10} {'IAE um*s':>9} {'spec':>5} {'cert':>5} {'wall s':>7}  stop"
        )
        for opt, o in s["optimizers"].items():
            n = o["runs"]
            fit = f"{o['fitness_median']:.6g} [{o['fitness_min']:.4g}, {o['fitness_max']:.4g}]"
            cm = "-" if o["best_contour_max"] is None else f"{1e6 * o['best_contour_max']:.3f}"
            ci = "-" if o["best_contour_iae"] is None else f"{1e6 * o['best_contour_iae']:.3f}"
            fail = f" ({o['failed']} failed)" if o["failed"] else ""
            reach = " ".join(
                f"{_fmt_evals(v, k, n):>16}"
                for v, k in zip(o["to_target_median"], o["to_target_reached"], strict=True)
            )
            lines.append(
                f"{opt:<14} {fit:<31} {o['evaluations_median']:>7,.0f} {reach} "
                f"{cm:>10} {ci:>9} {o['spec_met']:>2}/{n:<2} {o['certified']:>2}/{n:<2} "
                f"{o['wall_median']:>7.1f}  {'; '.join(o['stop_reasons'])}{fail}"
            )
        r = s["ratios"]
        if r:
            speed = ", ".join(
                f"to {lab} {_fmt_ratio(v, lb)}"
                for lab, v, lb in zip(
                    labels, r["to_target_ep_over_cmaes"], r["to_target_lower_bound"], strict=True
                )
            )
            lines.append(
                "ratios: O_bar median CMA-ES/EP "
                f"{_fmt_ratio(r['fitness_median_cmaes_over_ep'])}; evaluations EP/CMA-ES "
                f"{speed}; wall per run EP/CMA-ES {_fmt_ratio(r['wall_median_ep_over_cmaes'])}; "
                f"seconds to common: EP {r['seconds_to_common']['ep']:.1f}, "
                f"CMA-ES {r['seconds_to_common']['cmaes']:.1f}"
            )
        lines.append("")
    return "\n".join(lines)


def run_group(job: tuple[str, int, Budget, int | None]) -> list[dict]:
    """One optimiser and seed, ``(optimizer, seed, budget, popsize)``: every configuration
    in turn, ``neural-warm`` from this group's tuned ``none`` design (a task of
    :func:`~dualaxis.tuning.multiseed.run_seeds`)."""
    opt, seed, budget, popsize = job
    runs: list[dict] = []
    baseline = None  # the tuned `none` design of this optimiser and seed
    for config, (_, warm) in CONFIGS.items():
        ws = None
        if warm:
            ws = None if baseline is None else np.asarray(baseline["params"][:6])
            if ws is None:  # no baseline design: the warm run cannot start
                continue
        rec, _ = run_one(config, opt, seed, budget, ws, popsize)
        runs.append(rec)
        if config == "none" and rec["ok"]:
            baseline = rec
    return runs


def run_benchmark(
    seeds: Sequence[int],
    budget: Budget,
    popsize: int | None = None,
    optimizers: Sequence[str] = OPTIMIZERS,
    progress=None,
    executor: ExecutorSpec | None = None,
) -> dict:
    """Every configuration x optimiser x seed; returns runs, summary and settings. Each
    (optimiser, seed) is one task of ``executor`` (default: this process, one after the
    other); the runs come back in optimiser, seed, configuration order whatever it is."""
    total = len(CONFIGS) * len(optimizers) * len(seeds)
    t0 = time.perf_counter()
    jobs = [(opt, seed, budget, popsize) for opt in optimizers for seed in seeds]
    finished = [0]

    def report(_: int, group: list[dict]) -> None:
        for rec in group:
            finished[0] += 1
            if progress:
                fit = "failed" if not rec["ok"] else f"O_bar={rec['fitness']:.6g}"
                progress(
                    f"[{finished[0]:>2}/{total}] {rec['config']:<12} {rec['optimizer']:<14} "
                    f"seed {rec['seed']}: {fit}, {rec['evaluations']:,} evaluations, "
                    f"{rec['wall_time']:.1f} s (total {time.perf_counter() - t0:.0f} s)"
                )

    runs = [rec for group in run_seeds(run_group, jobs, executor, report) for rec in group]
    return {
        "problem": {
            "angle_deg": ANGLE_DEG,
            "platform": "paper-xy",
            "duration_s": 3.0,
            "sample_time_s": 1e-3,
            "fitness": "default (Fitness())",
        },
        "budget": {**asdict(budget), "evaluations": budget.evaluations},
        "seeds": list(seeds),
        "cmaes": {
            "popsize": popsize,
            "compensator_std": CMA_COMPENSATOR_STD,
            "warm_sigma0": CMA_WARM_SIGMA0,
        },
        "target_fractions": list(TARGET_FRACTIONS),
        "runs": runs,
        "summary": summarise(runs),
        "wall_time": time.perf_counter() - t0,
        "versions": package_versions(),
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 per configuration (5)")
    ap.add_argument(
        "--quick", action="store_true", help="tiny budget (omega_p=10, l=3, 4 generations)"
    )
    ap.add_argument("--json", action="store_true", help="raw numbers as JSON on stdout")
    ap.add_argument("--popsize", type=int, default=None, help="CMA-ES population (pycma's default)")
    ap.add_argument("--executor", choices=EXECUTORS, default="local", help="local | dask")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (1: this one)")
    ap.add_argument("--scheduler", default=None, help="--executor dask: join this scheduler")
    args = ap.parse_args(argv)
    if args.seeds < 1:
        ap.error("--seeds must be at least 1")
    if args.popsize is not None and args.popsize < 2:
        ap.error("--popsize must be at least 2")
    budget = QUICK if args.quick else PAPER
    seeds = list(range(args.seeds))

    def progress(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    try:
        spec = ExecutorSpec(args.executor, args.workers, args.scheduler)
    except DesignError as exc:
        ap.error(str(exc))
    result = run_benchmark(seeds, budget, args.popsize, progress=progress, executor=spec)
    result["executor"] = {"kind": spec.kind, "workers": spec.workers}
    table = format_table(result["summary"], budget, seeds)
    table += f"total wall time {result['wall_time']:.0f} s"
    if args.json:
        print(table, file=sys.stderr)
        print(dumps(result))
    else:
        print(table, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
