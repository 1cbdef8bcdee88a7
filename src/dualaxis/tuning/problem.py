"""What is tuned: :class:`TuningProblem` (loop, scenario, fitness, search box) and the
paper's starting population for it, :func:`initial_population`."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from dualaxis.compensators import Compensator, make_compensator
from dualaxis.core.errors import DesignError
from dualaxis.machine.design import Design, check_drive_limits
from dualaxis.machine.platforms import PLATFORMS, get_platform
from dualaxis.machine.system import DualAxisSystem
from dualaxis.optim import Bounds
from dualaxis.references.scenarios import StepScenario
from dualaxis.simulation import simulate_metrics
from dualaxis.stability import certify, nominal_stable
from dualaxis.stability.margins import MarginLimits
from dualaxis.stability.screen import nominal_screen, paper_screen
from dualaxis.tuning.bounds import default_bounds
from dualaxis.tuning.contour_objective import ContourObjective, step_violation
from dualaxis.tuning.fitness import (
    LMI_CERTIFICATES,
    Fitness,
    FitnessResult,
    Specification,
    evaluate_fitness,
    penalty,
    platform_specification,
)
from dualaxis.tuning.robust_objective import RobustObjective, robust_result
from dualaxis.tuning.screening import LAZY, LazyProof, command_peaks, screen_rows

__all__ = ["TuningProblem", "default_form"]


def default_form(platform: str) -> str:
    """The PID form a tuning run on ``platform`` uses unless told otherwise: the paper's
    ``parallel`` on an idealised platform, ``i-pd`` on a realistic one.

    Why ``i-pd`` there: a realistic loop's integral time is bounded
    (:mod:`dualaxis.tuning.bounds`), and in the ``parallel`` form the PID zero at
    ``1/Ti`` overshoots the step -- measured on ``paper-xy`` (15 deg, 1 mm): 7 % at
    kp = 3000 V/m, kd = 300 V s/m, Ti = 1 s, and no tuned design within the 5 % of the
    specification; the ``i-pd`` form feeds the reference through the integral only (no
    zero, no derivative kick) and meets it (docs/tuning.md).
    """
    return "parallel" if get_platform(platform).ideal else "i-pd"


@dataclass(frozen=True)
class TuningProblem:
    """What to tune: a loop structure, the step it is scored on, the fitness and the box.

    Calling the problem on an ``(n, P)`` population returns its fitness ``O_bar`` (higher
    is better); :meth:`feasible` is the paper's offspring filter (nominal stability).

    With an ``objective`` (:class:`~dualaxis.tuning.ContourObjective`) the fitness is
    that of the contour tests instead (the step then only serves as the optional
    constraint and for the reports), and the certificate covers every tangent angle
    of the tests' paths.

    Attributes
    ----------
    system
        The loop: plants, sample time (s), PID structures and compensator; its parameter
        vector (``P`` values: six PID gains, then the compensator's) is what is tuned.
    scenario
        The step each candidate is scored on (angle in degrees, amplitude in m,
        duration in s).
    bounds
        The search box of the parameter vector (``P`` dimensions).
    fitness
        The fitness definition (weights, specification, certificate handling).
    engine
        Simulation engine of :func:`~dualaxis.tuning.fitness.evaluate_fitness` (``"auto"``,
        ``"kernel"``, ``"numpy"``).
    objective
        ``None`` (the paper's step fitness), or the contour tests the candidates are
        scored on.
    """

    system: DualAxisSystem
    scenario: StepScenario
    bounds: Bounds
    fitness: Fitness = field(default_factory=Fitness)
    engine: str = "auto"
    objective: ContourObjective | None = None
    #: Score over sampled machines (:mod:`.robust_objective`), or ``None``: nominal only.
    robust: RobustObjective | None = None
    #: Filter with the stability screen (:mod:`dualaxis.stability.screen`); ``False``
    #: filters with plain ``nominal_stable`` and ``certify``: the same verdicts, slower.
    screen: bool = True
    #: Hard margin constraints on both axis loops (:mod:`dualaxis.stability.margins`):
    #: a candidate outside them is infeasible, whatever ``fitness.constraint`` says.
    margin_limits: MarginLimits = field(default_factory=MarginLimits)
    #: Rows (as bytes) that :meth:`feasible` found nominally stable since the last
    #: evaluation, so that :meth:`__call__` does not compute nominal stability again.
    _stable_rows: dict[bytes, bool] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    #: The lazy LMI proof of ``"lmi"`` / ``"sector"`` (:class:`~.screening.LazyProof`).
    _lazy: dict[str, LazyProof] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.bounds.dim != self.system.n_params:
            raise DesignError(
                f"bounds have {self.bounds.dim} dimensions but the system has "
                f"{self.system.n_params} parameters"
            )
        if not isinstance(self.scenario, StepScenario):
            raise DesignError("tuning scores candidates on a step scenario")
        check_drive_limits(self.system, self.scenario)
        if self.objective is not None and not isinstance(self.objective, ContourObjective):
            raise DesignError("a tuning objective must be a ContourObjective")
        if self.robust is not None and not isinstance(self.robust, RobustObjective):
            raise DesignError("a robust tuning objective must be a RobustObjective")

    @cached_property
    def angles(self):
        """The contour angle(s) (rad) the certificate must hold for: the step's, or with an
        objective every tangent angle of its paths (and the step's, with step
        constraints)."""
        if self.objective is None:
            return self.scenario.theta
        th = self.objective.angles(self.system.sample_time)
        if self.objective.step_constraints:
            th = np.unique(np.r_[th, self.scenario.theta])
        return th

    @property
    def tests(self) -> tuple:
        """The scenarios a design of this problem is judged on (what the ``"local"``
        certificate checks against the drive limit): the step, or the contour objective's
        runs (and the step, with step constraints)."""
        if self.objective is None:
            return (self.scenario,)
        runs = tuple(r.scenario for r in self.objective.runs)
        return runs + ((self.scenario,) if self.objective.step_constraints else ())

    @classmethod
    def paper(
        cls,
        angle_deg: float = 15.0,
        compensator: str | Compensator = "neural",
        *,
        platform: str = "paper-xy-ideal",
        sample_time: float | None = None,
        amplitude: float | None = None,
        duration: float = 3.0,
        form: str | None = None,
        fitness: Fitness | None = None,
        bounds: Bounds | None = None,
    ) -> TuningProblem:
        """The paper's problem on a named platform (:mod:`dualaxis.machine.platforms`; default the
        paper's idealisation): a ``duration`` s step of ``amplitude`` m along
        ``angle_deg``, default fitness and search box. ``sample_time`` and ``amplitude``
        default to the platform's (1 ms; 1 m ideal, 1 mm realistic); the PID structure
        takes the platform's command limit and derivative filter, the drives its drives;
        ``form`` defaults to :func:`default_form` (``parallel``; ``i-pd`` if realistic)."""
        comp = make_compensator(compensator) if isinstance(compensator, str) else compensator
        plat = get_platform(platform)
        s = plat.controller(form or default_form(platform))
        h = plat.sample_time if sample_time is None else sample_time
        system = DualAxisSystem(
            plat.plant_x,
            plat.plant_y,
            h,
            s,
            s,
            comp,
            plat.drive_x,
            plat.drive_y,
            plat.friction_x,
            plat.friction_y,
            plat.travel,
        )
        amplitude = plat.step if amplitude is None else amplitude
        return cls(
            system=system,
            scenario=StepScenario(angle_deg, amplitude, duration),
            bounds=bounds if bounds is not None else default_bounds(system, duration=duration),
            fitness=fitness
            if fitness is not None
            else Fitness(
                spec=platform_specification(
                    Specification(), system, plat.steady_state_counts, plat.settling_band_counts
                )
            ),
        )

    def feasible(self, x: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: both nominal PID loops are stable (the paper's step ii) and, with
        ``fitness.constraint = "reject"``, the compensator's certificate passes."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        ok = np.all(np.isfinite(x), axis=1)
        out = np.zeros(x.shape[0], dtype=bool)
        if not np.any(ok):
            return out
        check = self.fitness.constraint == "reject" and bool(self.system.compensator.n_params)
        with np.errstate(all="ignore"):
            if not self.screen:
                out[ok] = nominal_stable(self.system, x[ok]).all(axis=1)
                if check and np.any(out):
                    out[out] = self._certified(x[out])
            elif check and self.fitness.certificate == "paper":
                # The verdicts of nominal_stable and certify(paper_only=True), bit for bit,
                # with the roots computed once and most H-infinity sweeps skipped.
                out[ok] = paper_screen(self.system, x[ok], self.angles)[1]
            else:
                # nominal_stable's verdicts, bit for bit, from compiled bounded roots.
                out[ok] = nominal_screen(self.system, x[ok])
                if check and np.any(out):
                    out[out] = self._certified(x[out])
        if self.margin_limits.active and np.any(out):
            with np.errstate(all="ignore"):
                out[out] = self.margin_limits.check(self.system, x[out])
        rows = self._stable_rows
        if len(rows) > 1 << 17:  # feasible() without evaluations (a caller's own filter)
            rows.clear()
        for r in x[out]:
            rows[r.tobytes()] = True
        return out

    def _certified(self, x: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: the fitness's certificate (or, for ``"lmi"`` and ``"sector"``, its
        necessary screen: :mod:`~dualaxis.tuning.screening`) passes for rows ``x``."""
        return screen_rows(self.system, x, self.angles, self.fitness.certificate)

    def _known_stable(self, x: np.ndarray) -> np.ndarray | None:
        """Nominal stability of ``x`` as :meth:`feasible` found it, if it saw every row."""
        rows = self._stable_rows
        if not rows:
            return None
        x = np.asarray(x, dtype=float)
        known = x.ndim == 2 and all(r.tobytes() in rows for r in x)
        rows.clear()  # one generation's worth: the next feasible() calls refill it
        return np.ones(x.shape[0], dtype=bool) if known else None

    def evaluate(self, x: np.ndarray) -> FitnessResult:
        """Full fitness evaluation (metrics, certificate, verdicts) of a population; with
        :attr:`robust`, its fitness is the robust one over every training sample."""
        if self.objective is not None:
            res = self._evaluate_contour(x, certificate=True, nominal=None)
        else:
            res = evaluate_fitness(self.system, x, self.scenario, self.fitness, engine=self.engine)
        return res if self.robust is None else robust_result(self, x, res, race=False)

    def _evaluate_contour(
        self, x: np.ndarray, *, certificate: bool, nominal: np.ndarray | None
    ) -> FitnessResult:
        """The fitness of the contour objective (see :mod:`.contour_objective`): the step's
        metrics and verdicts beside it (its penalty as the step fitness's)."""

        obj = self.objective
        assert obj is not None
        p = self.system.check_params(x)
        fit = self.fitness
        with np.errstate(all="ignore"):
            if certificate:
                local = fit.certificate == "local"
                cert = certify(
                    self.system,
                    p,
                    self.angles,
                    margins=False,
                    lmi=fit.certificate in LMI_CERTIFICATES,
                    peaks=command_peaks(self.system, p, self.tests) if local else None,
                )
                stable = np.asarray(cert.nominal_stable, bool)
            else:
                cert = None
                stable = (
                    np.asarray(nominal, bool)
                    if nominal is not None and np.shape(nominal) == (p.shape[0],)
                    else np.all(nominal_stable(self.system, p), axis=1)
                )
            figures = obj.measure(self.system, p, self.engine)
            j = obj.cost(figures)
            sc = self.scenario
            band = fit.spec.band(sc.targets)
            m = simulate_metrics(self.system, p, sc, engine=self.engine, band=band)
            violation = (
                step_violation(m, fit.spec, sc.amplitude, sc.duration)
                if obj.step_constraints
                else None
            )
            o = obj.fitness(j, violation)
            if cert is None:
                s = np.ones(p.shape[0])
            else:
                s = penalty(fit.certificate_terms(cert), fit.rho, fit.eps_s, fit.constraint_weights)
        o = np.where(stable, o, 0.0)
        indices = {"J": j}
        if violation is not None:
            indices["step_violation"] = violation
        return FitnessResult(
            objective=o,
            penalty=s,
            fitness=np.where(stable, o * s, 0.0),
            indices=indices,
            metrics=m,
            certificate=cert,
            verdicts=fit.spec.verdicts(m, sc.amplitude),
            path=figures,
        )

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Fitness ``O_bar`` of a population (the optimiser's hot path)."""
        # The penalty is 1 without a compensator, or when feasible() already rejected
        # every candidate that fails the certificate: skip recomputing it.
        needs_g = self.system.compensator.n_params and self.fitness.constraint == "penalty"
        known = self._known_stable(x)
        if self.robust is not None:
            if needs_g:
                f = self.evaluate(x).fitness  # the certificate's penalty: a full evaluation
            else:
                f = self.robust.evaluate(
                    self.system, x, self.scenario, self.fitness, self.objective, race=True
                ).fitness
        elif self.objective is not None:
            f = self._evaluate_contour(
                x, certificate=bool(needs_g), nominal=None if needs_g else known
            ).fitness
        else:
            f = evaluate_fitness(
                self.system, x, self.scenario, self.fitness, engine=self.engine,
                certificate=bool(needs_g), nominal=None if needs_g else known,
            ).fitness  # fmt: skip
        if (lazy := self.lazy_proof) is not None:
            lazy.record(x, f)
        return f

    @property
    def lazy_proof(self) -> LazyProof | None:
        """The lazy LMI of a ``"lmi"`` / ``"sector"`` constraint (``None`` otherwise)."""
        fit = self.fitness
        if fit.certificate not in LAZY or fit.constraint != "reject":
            return None
        if not self.system.compensator.n_params:
            return None
        return self._lazy.setdefault(
            "proof", LazyProof(self.system, fit.certificate, tests=self.tests)
        )

    def design(
        self, params: np.ndarray, platform: str | None = None, tuned_on: dict | None = None
    ) -> Design:
        """The design file of ``params`` on this problem.

        ``platform`` names the preset to record; it is kept only if its plants, drives
        and friction are this problem's (a design file naming a preset loads the
        preset's). Without one (or when it does not fit) the preset whose elements these
        are is recorded, or none: the design file then spells the plants out.
        ``tuned_on``: what the design was tuned on (a contour objective's record), kept
        in the file as ``[tuned_on]``.
        """
        fits = platform is not None and _is_preset(platform, self.system)
        name = platform if fits else preset_of(self.system)
        return Design(self.system, np.asarray(params, float), self.scenario, name, tuned_on)


def _is_preset(name: str, system: DualAxisSystem) -> bool:
    plat = PLATFORMS.get(name)
    return plat is not None and all(
        getattr(plat, f) == getattr(system, f)
        for f in ("plant_x", "plant_y", "drive_x", "drive_y", "friction_x", "friction_y")
    )


def preset_of(system: DualAxisSystem) -> str | None:
    """The name of the preset whose plants, drives and friction ``system`` has, if any."""
    return next((name for name in PLATFORMS if _is_preset(name, system)), None)
