"""What the user asked for: :class:`TuneRequest` (``dualaxis tune``) and
:class:`ScheduleRequest` (``dualaxis schedule``), and the rules that turn a request into
the :class:`~dualaxis.tuning.TuningProblem` and the optimiser's settings.

A request holds the user's values as given -- quantities may be text with a unit
(``"0.5 ms"``, ``"2m/min"``, ``"67 1/s"``) -- and owns every default and check: the
compensator when none is named, the PID form of a contour tune, the contour search box
and its ``kv_max`` cap, the workload estimate. Each check raises
:class:`~dualaxis.core.errors.DesignError` with one line naming the option. The command
line only parses its options into a request and prints the results.

>>> from dualaxis.tuning.request import Search, TuneRequest
>>> req = TuneRequest(angle="15", compensator="pid", search=Search(evaluations=300))
>>> req.problem().scenario.angle_deg
15.0
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

from dualaxis.compensators import make_compensator
from dualaxis.contour_tests.travel import check_travel, sized_by
from dualaxis.core.errors import DesignError
from dualaxis.core.executor import ExecutorSpec
from dualaxis.core.units import quantity
from dualaxis.machine.design import Design
from dualaxis.machine.platforms import get_platform
from dualaxis.references.scenarios import StepScenario, check_samples
from dualaxis.stability.margins import MarginLimits
from dualaxis.tuning.bounds import contour_bounds, default_bounds
from dualaxis.tuning.contour_objective import ContourObjective
from dualaxis.tuning.fitness import CERTIFICATES, Fitness, Specification, platform_specification
from dualaxis.tuning.pipeline import tune_with_baseline
from dualaxis.tuning.problem import TuningProblem
from dualaxis.tuning.schedule import parse_angles, tune_schedule
from dualaxis.tuning.search import MAX_GENERATION, Search
from dualaxis.tuning.tune import check_certifiable
from dualaxis.tuning.workload import Workload

__all__ = [
    "DEFAULT_ANGLE",
    "DEFAULT_COMPENSATOR",
    "DEFAULT_PLATFORM",
    "MAX_GENERATION",
    "ContourRequest",
    "FitnessRequest",
    "ScheduleRequest",
    "Search",
    "TuneRequest",
    "check_angle",
    "check_sampling",
]

#: The compensator ``tune`` and ``schedule`` use when neither the request nor a design
#: file names one: the paper's method is the neural compensator on top of the PID loops,
#: and both commands tune the same thing unless told otherwise.
DEFAULT_COMPENSATOR = "neural"
#: The platform preset of a request without a design file: the realistic table.
DEFAULT_PLATFORM = "paper-xy"
#: The step angle (deg) of a tune without a design file.
DEFAULT_ANGLE = 15.0
#: The step's duration (s) of a tune or schedule without a design file.
STEP_DURATION = 3.0


def check_angle(angle: float | None, what: str = "--angle") -> None:
    """A contour angle must be a finite number of degrees within ±360."""
    if angle is not None and not (math.isfinite(angle) and abs(angle) <= 360.0):
        raise DesignError(f"{what} must be a finite angle within ±360 degrees, got {angle:g}")


def check_sampling(duration: float, sample_time: float, what: str = "--sample-time") -> int:
    """The sample time (s) must be positive, finite and give 2 to ``MAX_SAMPLES`` samples
    in a ``duration`` s run (checked before the plants are discretised at it); returns
    ``K``."""
    if not (math.isfinite(sample_time) and sample_time > 0):
        raise DesignError(
            f"{what} must be a positive, finite number of seconds, got {sample_time:g}"
        )
    try:
        return check_samples(duration, sample_time)
    except DesignError as exc:
        raise DesignError(f"{what} = {sample_time:.3g} s: {exc}") from None


def _positive(value: str | float, dimension: str, what: str) -> float:
    v = quantity(value, dimension, what)
    if not (math.isfinite(v) and v > 0):
        raise DesignError(f"{what} must be a positive, finite quantity, got {v:g}")
    return v


@dataclass(frozen=True)
class FitnessRequest:
    """The fitness asked for: the paper's printed one (``paper``) or the default, the
    step specification (times in s or text with a unit, ``"800 ms"``; overshoot in %;
    steady-state error as a fraction of the step) and the certificate (one of
    :data:`~dualaxis.tuning.fitness.CERTIFICATES`)."""

    paper: bool = False
    rise_time: str | float = 1.2
    settling_time: str | float = 2.0
    overshoot: float = 5.0
    #: ``None``: the platform's tolerance (encoder counts on a realistic platform,
    #: :func:`~dualaxis.tuning.fitness.platform_specification`), else 1e-3 of the step.
    steady_state_error: float | None = None
    certificate: str = "paper"

    def build(self) -> Fitness:
        """The :class:`~dualaxis.tuning.fitness.Fitness`; a :class:`DesignError` names a
        bad value."""
        rise = quantity(self.rise_time, "time", "--spec-rise-time")
        settle = quantity(self.settling_time, "time", "--spec-settling-time")
        sse = 1e-3 if self.steady_state_error is None else self.steady_state_error
        for name, v in (
            ("--spec-rise-time", rise),
            ("--spec-settling-time", settle),
            ("--spec-overshoot", self.overshoot),
            ("--spec-steady-state-error", sse),
        ):
            if not (math.isfinite(v) and v > 0):
                raise DesignError(f"{name} must be a positive, finite number, got {v:g}")
        if self.certificate not in CERTIFICATES:
            raise DesignError(
                f"--certificate {self.certificate!r} is not one of {', '.join(CERTIFICATES)}"
            )
        spec = Specification(rise, settle, self.overshoot, sse)
        if self.paper:
            return Fitness.paper(spec=spec, certificate=self.certificate)
        return Fitness(spec=spec, certificate=self.certificate)


@dataclass(frozen=True)
class ContourRequest:
    """The contour tests to tune on (none: the step), their settings and the contour
    search box's stiffness cap ``kv_max`` (1/s, a number or text such as ``"67 1/s"``;
    ``None``: the sampling ceiling). Lengths, feed and acceleration are SI or text with a
    unit (``"50mm"``, ``"2m/min"``, ``"0.5m/s^2"``); angles in degrees."""

    tests: tuple[str, ...] = ()
    radius: str | float = "50mm"
    feed: str | float = "2m/min"
    accel: str | float = "0.5m/s^2"
    size: str | float | None = None
    corner_angle: float = 90.0
    corners: str = "blend"
    overrun: float = 90.0
    figure: str = "max_abs"
    aggregate: str = "worst"
    scale: str | float = "10um"
    kv_max: str | float | None = None
    step_constraints: bool = False

    def kv(self) -> float | None:
        """``kv_max`` in 1/s (``None``: not capped)."""
        if self.kv_max is None:
            return None
        text = self.kv_max
        try:
            kv = float(text.removesuffix("1/s").strip() if isinstance(text, str) else text)
        except ValueError:
            raise DesignError(f"--kv-max {text!r} is not a gain in 1/s") from None
        if not (math.isfinite(kv) and kv > 0):
            raise DesignError(f"--kv-max must be a positive gain in 1/s, got {text!r}")
        return kv

    def sized_by(self, test: str, design_test: dict | None = None) -> tuple[str, Any] | None:
        """The setting that sized ``test``'s path as typed, ``(name, value)``
        (``("--radius", "30")``; a design file's ``("scenario.radius", 30.0)``), for
        :func:`~dualaxis.contour_tests.travel.check_travel`'s hint; ``None``: a default."""
        key = sized_by(test)
        if key is None:
            return None
        if not self.tests and design_test is not None:
            return (f"scenario.{key}", design_test[key]) if key in design_test else None
        value = {"radius": self.radius, "size": self.size}[key]
        return None if value is None else (f"--{key}", value)

    def objective(self, design_test: dict | None = None) -> ContourObjective | None:
        """The :class:`~dualaxis.tuning.ContourObjective` of the tests; without tests, that
        of ``design_test`` (a design file's ``[scenario]`` path test) if there is one,
        else ``None`` (then ``kv_max`` and ``step_constraints`` are refused)."""
        if not self.tests and design_test is not None:
            return ContourObjective.from_table(
                design_test,
                figure=self.figure,
                aggregate=self.aggregate,
                scale=_positive(self.scale, "length", "--contour-scale"),
                step_constraints=self.step_constraints,
            )
        if not self.tests:
            if self.step_constraints or self.kv_max is not None:
                raise DesignError(
                    "--step-constraints and --kv-max apply to tuning on contour tests (--test)"
                )
            return None
        values = {
            "--feed": _positive(self.feed, "velocity", "--feed"),
            "--accel": _positive(self.accel, "acceleration", "--accel"),
            "--radius": _positive(self.radius, "length", "--radius"),
            "--contour-scale": _positive(self.scale, "length", "--contour-scale"),
        }
        size = None if self.size is None else _positive(self.size, "length", "--size")
        return ContourObjective.from_tests(
            list(self.tests),
            feed=values["--feed"],
            accel=values["--accel"],
            radius=values["--radius"],
            size=size,
            angle_deg=self.corner_angle,
            corners=self.corners,
            overrun_deg=self.overrun,
            figure=self.figure,
            aggregate=self.aggregate,
            scale=values["--contour-scale"],
            step_constraints=self.step_constraints,
        )


@dataclass(frozen=True)
class TuneRequest:
    """One tuning run as asked for: the loop (a loaded ``design``, or a ``platform``
    preset with ``form`` and ``sample_time``), the step angle ``angle`` (deg, or text
    such as ``"0.5 rad"``), the ``compensator``, the fitness, the contour tests, the
    search and whether to tune a ``baseline`` first.

    Rules (all here, none in the command line):

    * no ``compensator``: the design's, else :data:`DEFAULT_COMPENSATOR`;
    * no ``angle``: the design's step angle, else :data:`DEFAULT_ANGLE`;
    * no ``form`` without a design: ``parallel`` on contour tests (``i-pd``, the
      realistic step default, feeds the reference through the integral only and lags a
      contour: docs/tuning.md), else :func:`~dualaxis.tuning.default_form`;
    * with a design: its platform, forms, filters, limits, sample time and step are
      kept, so ``form``, ``sample_time`` and a ``platform`` other than the default are
      refused;
    * on contour tests: the contour box (:func:`~dualaxis.tuning.contour_bounds`),
      capped at ``kv_max``.
    """

    design: Design | None = None
    platform: str = DEFAULT_PLATFORM
    angle: str | float | None = None
    compensator: str | None = None
    form: str | None = None
    sample_time: str | float | None = None
    fitness: FitnessRequest = field(default_factory=FitnessRequest)
    contour: ContourRequest = field(default_factory=ContourRequest)
    search: Search = field(default_factory=Search)
    baseline: bool = False
    #: Margin limits from the options (``{"max_ms": 1.6, ...}``; ``None`` values ignored).
    margins: dict = field(default_factory=dict)
    #: ``--robust`` and its options (:mod:`dualaxis.tuning.robust_request`), or ``None``.
    robust: Any = None

    @property
    def platform_name(self) -> str | None:
        """The preset recorded in the tuned designs: the design's, else the request's."""
        return self.platform if self.design is None else self.design.platform

    def _angle(self) -> float | None:
        angle = None if self.angle is None else quantity(self.angle, "angle", "--angle", unit="deg")
        check_angle(angle)
        return angle

    def _step_problem(self, angle: float | None, fitness: Fitness) -> TuningProblem:
        if self.design is None:
            platform = self.platform
            h = (
                None
                if self.sample_time is None
                else quantity(self.sample_time, "time", "--sample-time")
            )
            check_sampling(STEP_DURATION, get_platform(platform).sample_time if h is None else h)
            form = self.form
            if form is None and self.contour.tests:
                form = "parallel"
            return TuningProblem.paper(
                DEFAULT_ANGLE if angle is None else angle,
                self.compensator or DEFAULT_COMPENSATOR,
                platform=platform,
                form=form,
                fitness=fitness,
                sample_time=h,
            )
        if self.platform != DEFAULT_PLATFORM:
            raise DesignError("--platform applies without a design file; the design names its own")
        d = self.design
        test = self._design_test()
        if not isinstance(d.scenario, StepScenario) and test is None:
            raise DesignError(
                "tuning scores candidates on a step or a path test: the design's scenario "
                "must be kind = 'step', 'path' or 'gcode'"
            )
        if self.sample_time is not None or self.form is not None:
            raise DesignError(
                "--sample-time and --form apply without a design file; edit the design instead"
            )
        comp = make_compensator(self.compensator or d.system.compensator.kind)
        if comp.kind == d.system.compensator.kind:
            comp = d.system.compensator  # keep its settings (N, hidden, integral action, ...)
        system = d.system.with_compensator(comp)
        sc = d.scenario
        if isinstance(sc, StepScenario):
            scenario = StepScenario(
                sc.angle_deg if angle is None else angle, sc.amplitude, sc.duration
            )
        else:  # a path test: the step is reported (a constraint with --step-constraints)
            step = get_platform(d.platform).step if d.platform else 1e-3
            scenario = StepScenario(DEFAULT_ANGLE if angle is None else angle, step, STEP_DURATION)
        return TuningProblem(
            system, scenario, default_bounds(system, duration=scenario.duration), fitness
        )

    def _design_test(self) -> dict | None:
        """The design file's own path test (``[scenario] kind = "path"`` / ``"gcode"``)."""
        if self.design is None:
            return None
        table = getattr(self.design.scenario, "settings", {}).get("scenario_table")
        return dict(table) if table else None

    @cached_property
    def _problem(self) -> TuningProblem:

        angle = self._angle()
        problem = self._step_problem(angle, self.fitness.build())
        objective = self.contour.objective(self._design_test())
        if objective is not None:
            for test, plan in objective.plans.items():
                given = self.contour.sized_by(test, self._design_test())
                check_travel(problem.system.travel, plan, given)
            bounds = contour_bounds(
                problem.system, duration=problem.scenario.duration, kv_max=self.contour.kv()
            )
            problem = replace(problem, objective=objective, bounds=bounds)
        if self.baseline and problem.system.compensator.kind == "none":
            raise DesignError(
                "--baseline compares with the uncompensated design: choose --compensator pid or neural"
            )
        counts = self._steady_state_counts()
        if self.fitness.steady_state_error is not None:
            counts = None
        band = self._settling_band_counts()
        if counts is not None or band is not None:
            spec = platform_specification(problem.fitness.spec, problem.system, counts, band)
            problem = replace(problem, fitness=replace(problem.fitness, spec=spec))
        limits = self.margin_limits()
        if limits.active:
            problem = replace(problem, margin_limits=limits)
        if self.robust is not None:
            if self.baseline and self.robust.outer_loop:
                raise DesignError("--outer-loop and --baseline: choose one")
            rob = self.robust.objective_for(problem, self.design, self.platform, self.search.seed)
            problem = replace(problem, robust=rob)
        check_certifiable(problem, strict=True)
        return problem

    def _steady_state_counts(self) -> float | None:
        """The steady-state tolerance in encoder counts: the design's ``[spec]``, else its
        (or the request's) platform preset's; ``None``: the fraction of the step."""
        if self.design is not None:
            if self.design.steady_state_counts is not None:
                return self.design.steady_state_counts
            name = self.design.platform
            return None if name is None else get_platform(name).steady_state_counts
        return get_platform(self.platform).steady_state_counts

    def _settling_band_counts(self) -> float | None:
        """The least settling half-width in encoder counts: the design's ``[spec]``, else
        its (or the request's) platform preset's; ``None``: 2 % of the step."""
        if self.design is not None:
            if self.design.settling_band_counts is not None:
                return self.design.settling_band_counts
            name = self.design.platform
            return None if name is None else get_platform(name).settling_band_counts
        return get_platform(self.platform).settling_band_counts

    def margin_limits(self) -> MarginLimits:
        """The margin constraints: the design file's ``[margins]``, with the options'
        (``--max-ms`` ...) over them."""
        given = {k: v for k, v in self.margins.items() if v is not None}
        base = dict(self.design.margin_limits or {}) if self.design is not None else {}
        return MarginLimits.from_dict({**base, **given})

    @property
    def search_used(self) -> Search:
        """The search run: the request's, with a robust tune's default budget if it gives
        none."""
        if self.robust is None:
            return self.search
        return self.robust.search(self.search, self.problem())

    def problem(self) -> TuningProblem:
        """The :class:`~dualaxis.tuning.TuningProblem` asked for (built once); a
        :class:`DesignError` names the first bad value."""
        return self._problem

    def workload(self) -> Workload:
        """The work of the run(s) (the baseline's too), for
        :func:`~dualaxis.tuning.workload.check`."""
        problem = self.problem()
        sc, h = problem.scenario, problem.system.sample_time
        samples = sc.duration / h + 1
        if problem.objective is not None:
            samples = problem.objective.samples(h) + (
                samples if problem.objective.step_constraints else 0.0
            )
        if problem.robust is not None:
            samples *= problem.robust.machines_per_candidate()
        return self.search_used.workload(
            samples=samples,
            dim=problem.bounds.dim,
            runs=2 if self.baseline else 1,
            path=problem.objective is not None,
            certified=problem.system.compensator.n_params > 0,
        )

    def run(self, callbacks: Any = None) -> Any:
        """Tune (:func:`~dualaxis.tuning.pipeline.tune_with_baseline`); returns its
        :class:`~dualaxis.tuning.pipeline.BaselineComparison`."""

        if self.robust is not None and self.robust.outer_loop:
            return self.robust.run(self.problem(), self.search_used, self.platform_name, callbacks)
        return tune_with_baseline(
            self.problem(),
            baseline=self.baseline,
            platform=self.platform_name,
            callbacks=callbacks,
            **self.search_used.options(),
        )


@dataclass(frozen=True)
class ScheduleRequest:
    """A gain schedule as asked for: the ``angles`` grid (text, see
    :func:`~dualaxis.tuning.parse_angles`), the loop (``platform``, ``form``,
    ``sample_time``), the ``compensator``, the fitness, the search per angle and the
    number of worker processes (no ``compensator``: :data:`DEFAULT_COMPENSATOR`)."""

    angles: str = "-90:90:15"
    compensator: str | None = None
    platform: str = DEFAULT_PLATFORM
    form: str | None = None
    sample_time: str | float | None = None
    fitness: FitnessRequest = field(default_factory=FitnessRequest)
    search: Search = field(default_factory=Search)
    workers: int = 2
    #: ``local`` (this machine's processes) or ``dask`` (:mod:`dualaxis.core.executor`),
    #: and the dask scheduler to join (``None``: a LocalCluster of ``workers``).
    executor: str = "local"
    scheduler: str | None = None

    def executor_spec(self) -> ExecutorSpec | None:
        """The dask executor of the schedule, or ``None``: the local processes (whose
        ``workers`` :attr:`grid` checks)."""
        if self.executor == "local" and self.scheduler is None:
            return None
        return ExecutorSpec(self.executor, self.workers, self.scheduler)

    @property
    def kind(self) -> str:
        """The compensator kind tuned: the request's, else :data:`DEFAULT_COMPENSATOR`."""
        return self.compensator or DEFAULT_COMPENSATOR

    @cached_property
    def grid(self) -> Sequence[float]:
        """The angles (deg), sorted."""

        grid = parse_angles(self.angles).tolist()
        if isinstance(self.workers, bool) or self.workers < 1:
            raise DesignError(f"--workers must be an integer from 1, got {self.workers!r}")
        return grid

    def step_sample_time(self) -> float:
        """The controller's sample time, s (the platform's unless given)."""
        h_opt = (
            None
            if self.sample_time is None
            else quantity(self.sample_time, "time", "--sample-time")
        )
        h = get_platform(self.platform).sample_time if h_opt is None else h_opt
        check_sampling(STEP_DURATION, h)
        return h

    def workload(self) -> Workload:
        """The work of the whole schedule (every angle, ``workers`` at a time)."""
        grid, h = self.grid, self.step_sample_time()
        self.fitness.build()
        return self.search.workload(
            samples=STEP_DURATION / h + 1,
            dim=6 + make_compensator(self.kind).n_params,
            runs=len(grid),
            parallel=min(self.workers, len(grid)),
            what="the schedule",
            certified=make_compensator(self.kind).n_params > 0,
        )

    def built_fitness(self) -> Fitness:
        """The fitness, with the platform's steady-state tolerance in encoder counts
        unless ``--spec-steady-state-error`` gave a fraction, and its least settling band."""
        fit = self.fitness.build()
        plat = get_platform(self.platform)
        res = [d.encoder_resolution for d in (plat.drive_x, plat.drive_y) if d.encoder_resolution]
        if not res:
            return fit
        spec = fit.spec
        if self.fitness.steady_state_error is None and plat.steady_state_counts is not None:
            spec = replace(spec, steady_state_tolerance=plat.steady_state_counts * max(res))
        if plat.settling_band_counts is not None:
            spec = replace(spec, settling_band=plat.settling_band_counts * max(res))
        return replace(fit, spec=spec)

    def run(self, progress: Any = None, on_evaluations: Any = None) -> Any:
        """Tune every angle (:func:`~dualaxis.tuning.tune_schedule`; ``progress`` per
        finished angle, ``on_evaluations`` with the evaluations done while they run);
        returns ``(GainSchedule, [AngleResult, ...])``."""

        return tune_schedule(
            list(self.grid),
            compensator=self.kind,
            platform=self.platform,
            form=self.form,
            sample_time=self.step_sample_time(),
            fitness=self.built_fitness(),
            workers=self.workers,
            progress=progress,
            on_evaluations=on_evaluations,
            executor=self.executor_spec(),
            **self.search.options(),
        )
