"""The robustness Monte Carlo of ``dualaxis robustness``: one design over ``N`` machines
of its uncertainty set, in chunks an :class:`~dualaxis.core.executor.Executor` runs.

:func:`robustness_study` draws the ``N`` factor rows from the seed in this process
(:meth:`~dualaxis.machine.uncertainty.UncertaintySet.draw`, cheap), cuts them into
chunks of :data:`CHUNK` samples and hands each chunk to a worker, which builds its
machines (:func:`~dualaxis.machine.uncertainty.perturbed`) and measures them
(:func:`evaluate_machines`):

* the step (the design's own step scenario, ``test="step"``): its contour peak and RMS,
  settling and overshoot of all the chunk's machines in one kernel call
  (:func:`~dualaxis.simulation.kernel.machines.metrics_on_machines`), and the peak
  command of each machine's simulated series;
* a contour test (``circle``, ``corner``, ...; the plans of ``dualaxis contour``): the
  nearest-point contour error of every run on all the chunk's machines in one kernel
  call per run (the path stage over ``M`` machines), and each machine's full test
  analysis (:func:`~dualaxis.contour_tests.plans.run_plan`: the circle's reversal-spike
  height and circular deviation G, the corners' settling, the peak command);
* the design's own path scenario: the path figures only;
* whether each machine's linear loops are stable with its delay
  (:func:`~dualaxis.tuning.robust.loop_stable`), and whether it is certified under each
  registered certificate (:data:`~dualaxis.tuning.fitness.CERTIFICATES`, as the tuner's
  fitness reads them: :meth:`~dualaxis.tuning.fitness.Fitness.certified`).

The chunks are fixed by ``N`` and :data:`CHUNK` alone and each machine's figures are
those of its own row (the kernel's rows do not interact), so the same seed gives the
same bits for any executor and worker count.

**Tornado (one at a time).** Each varied factor is set to its low and its high end with
the others nominal (:func:`factor_extremes`), and the ranked figure is measured on
those ``2 F`` machines: the tornado bar of a factor spans its two values. One at a
time ignores interactions; the report gives the Spearman rank correlation of each
factor with the figure over the random samples beside it
(:meth:`~dualaxis.tuning.robust.RobustnessResult.sensitivity`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from dualaxis.contour_tests.plans import effort_summary, run_plan
from dualaxis.core.errors import DesignError
from dualaxis.core.executor import Executor, chunks, open_executor
from dualaxis.machine.design import Design
from dualaxis.machine.system import DualAxisSystem
from dualaxis.machine.uncertainty import _N_UNIFORMS, FACTOR_NAMES, PlantSamples, perturbed
from dualaxis.references.scenarios import StepScenario
from dualaxis.simulation import simulate
from dualaxis.simulation.kernel.machines import metrics_on_machines
from dualaxis.simulation.kernel.threads import get_threads, set_threads
from dualaxis.simulation.metrics import drive_effort
from dualaxis.stability.certificate import certify
from dualaxis.tuning.contour_objective import TUNING_TESTS, ContourObjective
from dualaxis.tuning.fitness import CERTIFICATES, Fitness
from dualaxis.tuning.robust import RobustnessResult, loop_stable

__all__ = [
    "CHUNK",
    "TESTS",
    "MonteCarloStudy",
    "check_certificates",
    "evaluate_machines",
    "factor_extremes",
    "robustness_study",
]

#: Samples per task: large enough for one kernel call to fill a block of candidates,
#: small enough for progress and for two workers to share a few hundred samples evenly.
CHUNK = 25
#: What a study runs: the design's own step, or a contour test.
TESTS = ("step", *TUNING_TESTS)


@dataclass(frozen=True)
class MonteCarloStudy:
    """One design's Monte Carlo.

    Attributes
    ----------
    test : what ran (``design``, ``step`` or a contour test)
    result : figures, nominal values, stability and factors of the ``N`` samples
    certified : certificate name -> ``(N,)`` bool (:data:`CERTIFICATES`)
    nominal_certified : certificate name -> the nominal machine's verdict
    tornado : factor -> ``(low, high)`` ranked figure at its two ends, others nominal
    extremes : factor -> ``(low, high)`` factor values of the tornado
    """

    test: str
    result: RobustnessResult
    certified: dict[str, np.ndarray]
    nominal_certified: dict[str, bool]
    tornado: dict[str, tuple[float, float]]
    extremes: dict[str, tuple[float, float]]

    def fraction_certified(self) -> dict[str, float]:
        """Per certificate, the fraction of samples it certifies."""
        return {k: float(np.mean(v)) for k, v in self.certified.items()}

    def worst_system(self, design: Design) -> DualAxisSystem:
        """The worst sample's machine, rebuilt from its factors."""
        return perturbed(design.system, self.result.samples.factors[self.result.worst_index()])


def _test_of(design: Design, objective: ContourObjective | None) -> str:
    if objective is not None:
        if len(objective.plans) != 1:
            raise DesignError("a robustness study runs one contour test at a time")
        return next(iter(objective.plans))
    return "step" if isinstance(design.scenario, StepScenario) else "design"


def _peak_command(system: DualAxisSystem, params: np.ndarray, scenario: Any) -> float:
    with np.errstate(all="ignore"):
        eff = drive_effort(simulate(system, params, scenario), system.command_limits())
    return float(max(np.max(eff["x"]["u_peak"]), np.max(eff["y"]["u_peak"])))


def _analysis(
    design: Design, system: DualAxisSystem, objective: ContourObjective, strict: bool = False
) -> dict:
    """The test analysis of one machine (``dualaxis contour``'s), as flat figures; NaN
    where it fails (an unstable or diverging machine), unless ``strict`` (the nominal
    machine: a test the design cannot run at all is the user's to hear about)."""
    out = {"peak_command": math.nan}
    plan = next(iter(objective.plans.values()))
    if plan.test == "circle":
        out |= {"spike_height": math.nan, "circular_error": math.nan}
    elif plan.test != "freeform":
        out |= {"settling": math.nan}
    try:
        res: Any = run_plan(dataclasses.replace(design, system=system), plan, {})
    except DesignError:
        if strict:
            raise
        return out
    eff = effort_summary(res)
    out["peak_command"] = max(eff["peak_command_x_V"], eff["peak_command_y_V"])
    if plan.test == "circle":
        spikes = [abs(s.height_m) for run in (res.cw, res.ccw) for s in run.spikes]
        out["spike_height"] = max(spikes) if spikes else 0.0
        out["circular_error"] = float(res.bidirectional_circular_error)
    elif plan.test != "freeform":
        times = [c.settling_time if c.settled else math.inf for c in res.corners]
        out["settling"] = float(max(times)) if times else 0.0
    return out


def _certified(system: DualAxisSystem, params: np.ndarray, angles: Any, names: tuple) -> dict:
    """Per certificate name, whether ``system`` is certified (False where it fails)."""
    if not names:
        return {}
    try:
        with np.errstate(all="ignore"):
            lmi = any(n in ("lmi", "sector") for n in names)
            cert = certify(system, params, angles, margins=False, lmi=lmi)
        return {n: bool(Fitness(certificate=n).certified(cert)[0]) for n in names}
    except (DesignError, ValueError, ArithmeticError, np.linalg.LinAlgError):
        return dict.fromkeys(names, False)


def evaluate_machines(job: dict[str, Any]) -> dict[str, Any]:
    """A worker's task: the figures of ``job["design"]`` on the machines of
    ``job["rows"]`` (factor rows; ``None``: the nominal machine), ``(M,)`` arrays.

    ``job`` also holds the contour test's ``objective`` (or ``None``), the certificate
    ``names`` to check, their ``angles`` (rad) and the kernel ``threads`` to use."""
    if job.get("threads") and job["threads"] != get_threads():
        set_threads(int(job["threads"]))
    design: Design = job["design"]
    objective: ContourObjective | None = job["objective"]
    rows = job["rows"]
    systems = [design.system if r is None else perturbed(design.system, r) for r in rows]
    params = design.params_2d
    figures: dict[str, list[float]] = {}

    def put(name: str, values: Any) -> None:
        figures.setdefault(name, []).extend(float(v) for v in np.ravel(values))

    h = float(design.system.sample_time)
    with np.errstate(all="ignore"):
        if objective is None and isinstance(design.scenario, StepScenario):
            from dualaxis.tuning.evaluation import design_specification

            band = design_specification(design).band(design.scenario.targets)
            for m in metrics_on_machines(systems, params, design.scenario, band=band):
                put("contour_max", m.contour["max"])
                put("contour_rms", m.contour["rms"])
                put("settling_x", m.x.settling_time)
                put("settling_y", m.y.settling_time)
                put("overshoot_x", m.x.overshoot)
                put("overshoot_y", m.y.overshoot)
            if job.get("detail", True):
                put("peak_command", [_peak_command(s, params, design.scenario) for s in systems])
        else:
            runs = objective.runs if objective is not None else None
            scenarios: list[tuple[Any, Any]] = (
                [(r.scenario, r.window(h)) for r in runs]
                if runs is not None
                else [(design.scenario, _own_window(design))]
            )
            peak = np.full(len(systems), -np.inf)
            rms = np.full(len(systems), -np.inf)
            for sc, window in scenarios:
                ms = metrics_on_machines(systems, params, sc, path=sc.path, window=window)
                peak = np.maximum(peak, [float(m.path.max_abs[0]) for m in ms])  # type: ignore[union-attr]
                rms = np.maximum(rms, [float(m.path.rms[0]) for m in ms])  # type: ignore[union-attr]
            put("contour_max", peak)
            put("contour_rms", rms)
            if objective is not None and job.get("detail", True):
                for s in systems:
                    for k, v in _analysis(design, s, objective, job.get("strict", False)).items():
                        put(k, [v])
        stable = np.array([bool(np.all(loop_stable(s, params))) for s in systems])
    names = tuple(job.get("names", ()))
    certified: dict[str, list[bool]] = {n: [] for n in names}
    for s in systems:
        for n, ok in _certified(s, params, job["angles"], names).items():
            certified[n].append(ok)
    return {
        "figures": {k: np.asarray(v) for k, v in figures.items()},
        "stable": stable,
        "certified": {k: np.asarray(v, bool) for k, v in certified.items()},
    }


def _own_window(design: Design) -> Any:
    window = getattr(design.scenario, "window", None)
    if getattr(design.scenario, "path", None) is None:
        raise DesignError(
            "robustness runs a step scenario or a path scenario; this design's scenario "
            f"({type(design.scenario).__name__}) has neither targets nor a path: name a --test"
        )
    return window(design.system.sample_time) if callable(window) else None


def factor_extremes(u: Any) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per varied factor, the two factor rows of the one-at-a-time tornado: that factor
    at its low and at its high end (the set's uniforms at 0 and at 1), the others nominal
    (factor 1; the delay and the encoder NaN, their nominal values). A factor whose two
    ends agree is not varied and has no bar."""
    width = _N_UNIFORMS  # the uniforms of one draw (UncertaintySet.factors)
    low = u.factors(np.zeros((1, width)))[0]
    high = u.factors(np.ones((1, width)))[0]  # the delay's draw is clamped to its top
    base = np.ones(len(FACTOR_NAMES))
    for name in ("delay", "encoder_resolution"):
        base[FACTOR_NAMES.index(name)] = np.nan
    out = {}
    for i, name in enumerate(FACTOR_NAMES):
        lo, hi = low[i], high[i]
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo == hi:
            continue
        a, b = base.copy(), base.copy()
        a[i], b[i] = lo, hi
        out[name] = (a, b)
    return out


#: The certificates a study checks unless told: those that cost milliseconds per sample.
#: ``lmi`` and ``sector`` solve an LMI per sample (seconds each); name them to have them.
QUICK_CERTIFICATES = ("paper", "loop", "frozen")
#: What a study can check per sample (``"all"``): every certificate but ``local``, whose
#: verdict needs the sample's own test runs.
SAMPLE_CERTIFICATES = tuple(c for c in CERTIFICATES if c != "local")


def check_certificates(names: tuple[str, ...] | None) -> tuple[str, ...]:
    """The certificate names to check: ``None`` is :data:`QUICK_CERTIFICATES`, ``"all"``
    every one a sample can be checked by (:data:`SAMPLE_CERTIFICATES`); an unknown name,
    and ``local``, are refused."""
    if names == ("all",):
        names = SAMPLE_CERTIFICATES
    out = tuple(QUICK_CERTIFICATES if names is None else names)
    if "local" in out:
        raise DesignError(
            "the local certificate needs each sample's own test runs and is not checked per "
            "sample; check lmi and sector here, and the design's local verdict with certify"
        )
    unknown = [c for c in out if c not in SAMPLE_CERTIFICATES]
    if unknown:
        raise DesignError(
            f"unknown certificate(s) {', '.join(unknown)}; choose from "
            f"{', '.join(SAMPLE_CERTIFICATES)}"
        )
    return out


def robustness_study(
    design: Design,
    n: int,
    seed: int,
    *,
    objective: ContourObjective | None = None,
    certificates: tuple[str, ...] | None = None,
    executor: Executor | None = None,
    progress: Callable[[int, int], None] | None = None,
    chunk: int | None = None,
) -> MonteCarloStudy:
    """``design`` on ``n`` machines of its set drawn from ``seed`` (see the module
    docstring): on its own scenario, or on the one contour test of ``objective``
    (:meth:`~dualaxis.tuning.contour_objective.ContourObjective.from_tests`);
    ``certificates`` are the names to check (default :data:`QUICK_CERTIFICATES`); ``executor``
    (default: this process) runs the chunks of ``chunk`` samples (default :data:`CHUNK`);
    ``progress(done, n)`` is called as chunks finish. Neither the executor nor ``chunk``
    changes a bit of the result."""
    names = check_certificates(certificates)
    test = _test_of(design, objective)
    u = design.uncertainty_set()
    u.check_nominal(design.system)
    factors = u.draw(n, seed)
    h = float(design.system.sample_time)
    if objective is not None:
        angles = objective.angles(h)
    elif isinstance(design.scenario, StepScenario):
        angles = np.atleast_1d(design.scenario.theta)
    else:
        angles = np.unique(np.round(np.mod(design.scenario.sample(h).theta, 2 * np.pi), 9))
    ex = executor or open_executor()
    base = {
        "design": design,
        "objective": objective,
        "angles": angles,
        "threads": ex.spec.task_threads(),
    }
    parts = chunks(n, CHUNK if chunk is None else chunk)
    extremes = factor_extremes(u)
    tornado_rows: list[np.ndarray | None] = [r for pair in extremes.values() for r in pair]
    # First the nominal machine (its certificates; a test it cannot run fails the study
    # before the samples run), and the tornado's machines (the ranked figure only).
    jobs = [
        {**base, "rows": [None], "names": names, "strict": True},
        {**base, "rows": tornado_rows or [None], "names": (), "detail": False},
        *({**base, "rows": [factors[i] for i in p], "names": names} for p in parts),
    ]
    done = [0]

    def count(i: int, _: Any) -> None:
        if i >= 2:
            done[0] += len(parts[i - 2])
            if progress is not None:
                progress(done[0], n)

    extra, torn, *out = ex.map(evaluate_machines, jobs, count)
    cat = {k: np.concatenate([o["figures"][k] for o in out]) for k in out[0]["figures"]}
    stable = np.concatenate([o["stable"] for o in out])
    stable &= np.isfinite(cat["contour_max"])
    nominal = {k: float(v[0]) for k, v in extra["figures"].items()}
    nominal |= {k: math.nan for k in cat if k not in nominal}
    ranked = torn["figures"]["contour_max"]
    tornado = {
        name: (float(ranked[2 * j]), float(ranked[2 * j + 1])) for j, name in enumerate(extremes)
    }
    ends = {
        name: (float(a[FACTOR_NAMES.index(name)]), float(b[FACTOR_NAMES.index(name)]))
        for name, (a, b) in extremes.items()
    }
    samples = PlantSamples(u, (), factors, int(seed))
    result = RobustnessResult(samples, cat, nominal, stable)
    certified = {k: np.concatenate([o["certified"][k] for o in out]) for k in names}
    nominal_cert = {k: bool(extra["certified"][k][0]) for k in names}
    return MonteCarloStudy(test, result, certified, nominal_cert, tornado, ends)
