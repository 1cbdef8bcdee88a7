"""Several control methods on the same tests: :func:`compare` (``dualaxis compare``).

A *method* is a design given as it is, or a loop structure tuned here (:func:`tune_method`:
``none``, ``koren`` -- Koren's fixed-gain CCC, the ``pid`` compensator --
``variable-gain`` -- Koren & Lo's, on the path's curvature -- ``neural``, or a
design file used as a template) with the same budget and the same seeds as every other
tuned method. Each design of each method then runs every test
(:func:`measure`):

* on the nominal machine, analysed as ``dualaxis contour`` does (the circle after
  ISO 230-4: ``G``, reversal spikes; corners; the contour error along a free-form or
  G-code path; the Eq. 1 contour error of a step), with the command each drive gave;
* over the design's uncertainty set (its ``[uncertainty]``, else its platform preset's:
  :meth:`~dualaxis.machine.design.Design.uncertainty_set`), ``samples`` machines drawn
  from one seed -- the same machines for every method (common random numbers) -- all in
  one kernel call per run (:func:`~dualaxis.simulation.kernel.machines.metrics_on_machines`):
  the 90th percentile of the peak nearest-point contour error (a step: of the Eq. 1
  contour error). A sample whose linear loop is unstable counts as ``inf``.

The tunes (:func:`~dualaxis.tuning.comparison_tuning.tune_method`) are
:mod:`.comparison_tuning`'s; the ranking and the words on what the network buys are
:mod:`.comparison_summary`'s.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from dualaxis.contour_tests.plans import Plan, effort_summary, plan_test, run_plan
from dualaxis.contour_tests.run import test_conditions
from dualaxis.core.errors import DesignError
from dualaxis.core.executor import Executor, open_executor
from dualaxis.machine.design import Design
from dualaxis.references.scenarios import StepScenario
from dualaxis.simulation import simulate
from dualaxis.simulation.metrics import drive_effort, response_metrics
from dualaxis.tuning.machine_batches import metrics_per_machine
from dualaxis.tuning.multiseed import map_runs
from dualaxis.tuning.robust import loop_stable, percentile

__all__ = [
    "COMPENSATOR_OF",
    "FIGURES",
    "TESTS",
    "Comparison",
    "Method",
    "TestCase",
    "check_common",
    "compare",
    "measure",
    "measure_run",
    "parse_tests",
]

#: The tests a comparison may run (``gcode`` takes ``gcode:FILE``).
TESTS = ("circle", "corner", "square", "diamond", "freeform", "gcode", "step")
#: Built-in tunable methods and their compensator kind.
COMPENSATOR_OF = {
    "none": "none",
    "koren": "pid",
    "pid": "pid",
    "neural": "neural",
    "variable-gain": "variable-gain",  # Koren & Lo's CCC, gains on the path's curvature
}
#: The step of the ``step`` test: angle (deg) and duration (s); the amplitude is the
#: platform's nominal step (1 mm on the realistic tables).
STEP_ANGLE_DEG, STEP_DURATION = 15.0, 3.0
#: The figures of one row and their units (``None``: not measured on that test).
FIGURES = {
    "max_contour_error_m": "peak contour error (circle: largest |radial error| about the centre)",
    "rms_contour_error_m": "RMS contour error over the evaluated part",
    "circular_error_G_m": "ISO 230-4 circular error G, the worse direction (circle)",
    "reversal_spike_m": "largest reversal spike height (circle)",
    "corner_error_m": "worst corner's peak contour error (corner tests)",
    "peak_command_V": "largest drive command, either axis",
    "saturated_time_s": "time a drive spent at its limit, the worse axis",
    "settling_time_s": "2 % settling time, the slower axis (step)",
    "nominal_kernel_max_m": "peak nearest-point contour error on the nominal machine (kernel)",
    "p50_max_contour_error_m": "median over the set of the same figure",
    "p90_max_contour_error_m": "90th percentile over the set of the same figure",
    "fraction_unstable": "share of the set's machines whose linear loops are unstable",
}


@dataclass(frozen=True)
class TestCase:
    """One test of a comparison: its ``name`` (``circle``, ..., ``gcode``, ``step``), the
    contour plan (``None`` for the step) and the step's scenario (``None`` otherwise)."""

    __test__ = False  # not a pytest class, whatever its name

    name: str
    plan: Plan | None = None
    step: StepScenario | None = None

    @property
    def label(self) -> str:
        return self.name


def parse_tests(
    text: str,
    *,
    radius: float = 0.05,
    feed: float = 2.0 / 60.0,
    accel: float = 0.5,
    size: float | None = None,
    step_amplitude: float = 1e-3,
) -> list[TestCase]:
    """The tests of ``--tests`` (comma-separated; ``gcode:FILE`` for a program) at the
    given radius (m), feed (m/s), acceleration (m/s^2), size (m) and step (m)."""
    items = [t.strip() for t in str(text).split(",")]
    if not items or not all(items):
        raise DesignError(f"--tests {text!r}: give comma-separated tests, e.g. circle,corner")
    out: list[TestCase] = []
    for item in items:
        name, _, arg = item.partition(":")
        if name not in TESTS:
            raise DesignError(f"--tests: unknown test {name!r}; choose from {', '.join(TESTS)}")
        if any(t.name == name and name != "gcode" for t in out):
            raise DesignError(f"--tests names {name} twice")
        if name == "step":
            out.append(TestCase("step", step=StepScenario(STEP_ANGLE_DEG, step_amplitude, 3.0)))
            continue
        if name == "gcode" and not arg:
            raise DesignError("--tests gcode needs its program: gcode:FILE")
        if arg and name != "gcode":
            raise DesignError(f"--tests {item!r}: only gcode takes a :FILE")
        if name == "gcode" and not FilePath(arg).is_file():
            raise DesignError(f"--tests gcode: no such program file {arg!r}")
        kw: dict[str, Any] = {"feed": feed, "accel": accel}
        if name == "circle":
            kw["radius"] = radius
        elif name == "gcode":
            kw["gcode"] = arg
        elif size is not None:
            kw["size"] = size
        out.append(TestCase(name, plan=plan_test(name, **kw)))
    return out


@dataclass(frozen=True)
class Method:
    """One method compared: its ``name``, its designs (one per seed; one for a given
    design), the seeds (``None``: given, not tuned), the tuning wall time of each (s;
    NaN: not tuned) and where it came from."""

    name: str
    designs: tuple[Design, ...]
    seeds: tuple[int | None, ...] = (None,)
    tuning_time: tuple[float, ...] = (math.nan,)
    source: str = "given"

    @property
    def neural(self) -> bool:
        """The method is the paper's network (its compensator is ``neural``)."""
        return self.designs[0].system.compensator.kind == "neural"

    @property
    def tuned(self) -> bool:
        return self.seeds[0] is not None


def _circle_rms(result: Any) -> float:
    d = np.concatenate([result.cw.radial_deviation, result.ccw.radial_deviation])
    return float(np.sqrt(np.mean(d**2)))


def _nominal(design: Design, test: TestCase) -> dict[str, float]:
    """The nominal figures of ``design`` on ``test`` (m, V, s; NaN: not measured)."""
    row = dict.fromkeys(FIGURES, math.nan)
    system = design.system
    if test.step is not None:
        sc = test.step
        with np.errstate(all="ignore"):
            res = simulate(system, design.params_2d, sc)
        if not (np.all(np.isfinite(res.x)) and np.all(np.isfinite(res.y))):
            raise DesignError(f"the step of {design.label or 'a design'} diverged")
        m = response_metrics(res, sc.targets)
        eff = drive_effort(res, system.command_limits())
        settle = [float(ax.settling_time[0]) for ax in (m.x, m.y) if bool(ax.commanded[0])]
        row.update(
            max_contour_error_m=float(m.contour["max"][0]),
            rms_contour_error_m=float(m.contour["rms"][0]),
            peak_command_V=max(float(eff[a]["u_peak"][0]) for a in "xy"),
            saturated_time_s=max(float(eff[a]["saturated_time"][0]) for a in "xy"),
            settling_time_s=max(settle) if settle else math.nan,
        )
        return row
    assert test.plan is not None
    result = run_plan(design, test.plan, test_conditions(design, test.plan))
    summary = result.summary()
    effort = effort_summary(result)
    row["peak_command_V"] = max(effort["peak_command_x_V"], effort["peak_command_y_V"])
    row["saturated_time_s"] = max(effort["saturated_time_x_s"], effort["saturated_time_y_s"])
    if test.name == "circle":
        row["max_contour_error_m"] = max(
            abs(summary["radial_error_F_max_m"]), abs(summary["radial_error_F_min_m"])
        )
        row["rms_contour_error_m"] = _circle_rms(result)
        row["circular_error_G_m"] = max(
            summary["circular_error_G_cw_m"], summary["circular_error_G_ccw_m"]
        )
        spikes = [summary[f"largest_reversal_spike_{d}_m"] for d in ("cw", "ccw")]
        row["reversal_spike_m"] = float(np.nanmax(spikes)) if not np.all(np.isnan(spikes)) else 0.0
        return row
    row["max_contour_error_m"] = summary["max_contour_error_m"]
    row["rms_contour_error_m"] = summary["rms_contour_error_m"]
    if "worst_corner_peak_contour_error_m" in summary:
        row["corner_error_m"] = summary["worst_corner_peak_contour_error_m"]
    return row


def _runs(test: TestCase, h: float) -> list[tuple[Any, Any]]:
    """``(scenario, path-kwargs)`` of each run of ``test`` for the kernel's path stage."""
    if test.step is not None:
        return [(test.step, {})]
    assert test.plan is not None
    tags = ("circle",) if test.name == "circle" else None
    return [(sc, {"path": sc.path, "window": sc.window(h, tags)}) for sc in test.plan.runs.values()]


def _peak(metrics: Any, on_path: bool) -> float:
    """A run's peak contour error: nearest-point to the path, or Eq. 1 for a step."""
    if not on_path:
        return float(metrics.contour["max"][0])
    assert metrics.path is not None
    return float(metrics.path.max_abs[0])


def over_set(design: Design, test: TestCase, samples: int, seed: int) -> dict[str, float]:
    """The peak contour error of ``design`` on ``test`` over ``samples`` machines of its
    set (seeded): the nominal machine's (kernel), the 90th percentile and the fraction
    unstable. Each sample's figure is the worst of the test's runs."""
    u = design.uncertainty_set()
    drawn = u.sample(design.system, samples, seed)
    machines = [design.system, *drawn.systems]
    h = float(design.system.sample_time)
    worst = np.zeros(len(machines))
    with np.errstate(all="ignore"):
        for scenario, kw in _runs(test, h):
            mets = metrics_per_machine(machines, design.params_2d, scenario, **kw)
            peaks = [_peak(m, bool(kw)) for m in mets]
            worst = np.maximum(worst, np.where(np.isfinite(peaks), peaks, np.inf))
    stable = np.array([bool(np.all(loop_stable(s, design.params_2d))) for s in drawn.systems])
    values = np.where(stable, worst[1:], np.inf)
    return {
        "nominal_kernel_max_m": float(worst[0]),
        "p50_max_contour_error_m": float(percentile(values, 50.0)),
        "p90_max_contour_error_m": float(percentile(values, 90.0)),
        "fraction_unstable": float(np.mean(~np.isfinite(values))),
    }


def measure(design: Design, test: TestCase, samples: int = 0, seed: int = 0) -> dict[str, float]:
    """Every figure of :data:`FIGURES` of ``design`` on ``test``: nominal, and with
    ``samples > 0`` over its uncertainty set from ``seed``."""
    row = _nominal(design, test)
    if samples > 0:
        row.update(over_set(design, test, samples, seed))
    return row


@dataclass(frozen=True)
class Comparison:
    """What :func:`compare` measured.

    Attributes
    ----------
    methods : the methods, in the order given
    tests : the tests
    rows : one per method, seed and test: ``method``, ``seed``, ``test``, ``tuning_time_s``
        and :data:`FIGURES` (SI)
    conditions : what every number shares (platform, drives, friction, sample time,
        budget, seeds, tests, set, samples)
    """

    methods: tuple[Method, ...]
    tests: tuple[TestCase, ...]
    rows: tuple[dict, ...]
    conditions: dict = field(default_factory=dict)


def check_common(methods: list[Method]) -> dict:
    """The conditions every method shares; a comparison across platforms, sample times or
    drive limits is refused (it would not be fair). No methods: nothing to check."""
    if not methods:
        return {}
    first = methods[0].designs[0]
    ref = first.system.conditions()
    for m in methods:
        for d in m.designs:
            c = d.system.conditions()
            keys = [
                k
                for k in ("sample_time_s", "drive", "command_limit_V", "friction")
                if c.get(k) != ref.get(k)
            ]
            if d.system.plant_x != first.system.plant_x or d.system.plant_y != first.system.plant_y:
                keys.insert(0, "plants")
            if keys:
                raise DesignError(
                    f"method {m.name} differs from {methods[0].name} in {', '.join(keys)}: a "
                    "comparison needs the same platform, drives and sample time for every method"
                )
    return {"platform": first.platform or "custom", **ref}


def compare(
    methods: list[Method],
    tests: list[TestCase],
    *,
    samples: int = 32,
    seed: int = 0,
    conditions: dict | None = None,
    progress: Callable[[str], None] | None = None,
    executor: Executor | None = None,
) -> Comparison:
    """Run every design of every method on every test (:func:`measure`), the set's
    ``samples`` machines drawn from ``seed`` for all of them; ``conditions`` (the budget,
    seeds, ...) are added to the shared ones; ``progress`` is told each step as it
    finishes. Each (design, test) is one task of ``executor`` (default: this process);
    the rows are in method, seed, test order and the same bits for any executor."""
    if not methods:
        raise DesignError("compare needs at least one design or --tune method")
    if not tests:
        raise DesignError("compare needs at least one test")
    if isinstance(samples, bool) or not isinstance(samples, int) or not 0 <= samples <= 100_000:
        raise DesignError(f"--samples must be an integer from 0 to 100000, got {samples!r}")
    names = [m.name for m in methods]
    if len(set(names)) != len(names):
        raise DesignError(f"two methods share a name: {', '.join(names)}")
    common = check_common(methods)
    first = methods[0].designs[0]
    if samples:
        common["uncertainty_set"] = first.uncertainty_set().as_dict()
    common.update(samples=samples, sampling_seed=seed, tests=[t.label for t in tests])
    common.update(conditions or {})
    for t in tests:
        if t.plan is not None:
            common[f"test_{t.label}"] = {
                k: v for k, v in t.plan.settings.items() if k != "accepted_not_executed"
            }
        else:
            assert t.step is not None
            common["test_step"] = t.step.as_dict()
    keys, jobs = [], []
    for m in methods:
        for design, s, tt in zip(m.designs, m.seeds, m.tuning_time, strict=True):
            for t in tests:
                keys.append({"method": m.name, "seed": s, "test": t.label, "tuning_time_s": tt})
                jobs.append((design, t, samples, seed))

    def finished(i: int, _: Any) -> None:
        if progress is not None:
            k = keys[i]
            s = k["seed"]
            progress(f"{k['method']}" + ("" if s is None else f" seed {s}") + f": {k['test']}")

    with contextlib.ExitStack() as stack:
        ex = executor or stack.enter_context(open_executor())
        measured = map_runs(ex, measure_run, jobs, finished)
    rows = tuple({**k, **row} for k, row in zip(keys, measured, strict=True))
    return Comparison(tuple(methods), tuple(tests), rows, common)


def measure_run(job: tuple[Design, TestCase, int, int]) -> dict[str, float]:
    """One (design, test) of :func:`compare`, a task: :func:`measure` of
    ``(design, test, samples, seed)``."""
    return measure(*job)
