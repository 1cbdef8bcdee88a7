"""Robust tuning: :class:`RobustObjective`, a candidate scored over ``M`` sampled machines.

A :class:`~dualaxis.tuning.TuningProblem` with ``robust=RobustObjective(...)`` scores each
candidate on its nominal machine and on ``M`` machines drawn once from an
:class:`~dualaxis.machine.uncertainty.UncertaintySet` (the *training set*), all in one
kernel call per scenario (:func:`~dualaxis.simulation.kernel.machines.metrics_on_machines`).

Per machine the candidate's *cost* ``J`` is the nominal problem's own: on a step the
exponent of Eq. 21 (:func:`~dualaxis.tuning.fitness.step_exponent`; the nominal fitness
is ``exp(-J)``); on contour tests the objective's cost
(:meth:`~dualaxis.tuning.ContourObjective.cost`). The robust cost reduces the ``M``
sample costs (:func:`~dualaxis.tuning.robust.reduce_samples`: ``worst``, ``p90`` or
``mean-std``), and ``O = 1 / (1 + J)`` of it on both: the same ranking as ``exp(-J)``,
which underflows to 0 for the step exponents of a realistic platform (``J`` of a few
hundred) and would rank every candidate alike.

Constraints
-----------
A candidate is *feasible* when its nominal machine and every sample have stable linear
axis loops with the drives' delays (:func:`~dualaxis.tuning.robust.loop_stable`) and a
finite cost, and (on a step, or on contour tests with ``step_constraints``) the nominal
machine meets the step specification. A feasible candidate scores ``(1 + O) / 2`` in
``(1/2, 1]``; an infeasible one ``O' / (2 (1 + v))`` below ``1/2``, ``O'`` computed over
its stable samples only and ``v`` the fraction of unstable samples plus the nominal
step's relative violation (:func:`~dualaxis.tuning.contour_objective.step_violation`).
A candidate whose nominal loop is unstable scores 0. So an unstable sample is never a
silently good number: every feasible candidate ranks above it.

Common random numbers: the training set is drawn once from ``seed`` and every candidate
of every generation meets the same machines. The kernel gives each (candidate, machine)
the same bits whatever else is in the call, so a figure never depends on the population.

Racing (``racing=True``): every candidate is first scored on the first ``M // 4``
samples (at least 1); the best ``race_keep`` fraction (by that score, ties by index) is
then scored on all ``M``; the others get their short-race score capped just below the
kept candidates' lowest full score. Every kept candidate's fitness is its full-``M``
fitness, bit for bit, and no dropped candidate ranks above one: the best of a
generation, and so the tuned design's figure, is always a full-``M`` figure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.machine.system import DualAxisSystem
from dualaxis.machine.uncertainty import UncertaintySet, perturbed
from dualaxis.references.scenarios import StepScenario
from dualaxis.simulation.kernel.machines import metrics_on_machines
from dualaxis.tuning.contour_objective import ContourObjective, step_violation
from dualaxis.tuning.fitness import Fitness, step_exponent
from dualaxis.tuning.robust import OBJECTIVES, loop_stable_machines, percentile, reduce_samples

__all__ = ["DEFAULT_SAMPLES", "RobustEvaluation", "RobustObjective", "robust_result"]

#: Training samples of a robust tune unless told otherwise.
DEFAULT_SAMPLES = 32
#: Most training samples (each costs one simulation per candidate).
MAX_SAMPLES = 4096
#: The default budget of a robust tune, in nominal tunes' worth of machine simulations:
#: a robust tune spends by default this many times the simulations of the nominal
#: tune's default budget (:data:`~dualaxis.tuning.CMAES_EVALUATIONS` candidates on one
#: machine), spread over its training machines (:meth:`RobustObjective.default_evaluations`).
ROBUST_BUDGET = 3
#: The nominal tune's default evaluations (:data:`dualaxis.tuning.tune.CMAES_EVALUATIONS`;
#: repeated here, below :mod:`.tune`).
_NOMINAL_EVALUATIONS = 100 * 7 * 25


@dataclass(frozen=True)
class RobustEvaluation:
    """A population scored over the training set; arrays ``(B,)`` unless said.

    Attributes
    ----------
    fitness : the constrained robust fitness (module docstring), 0 if nominally unstable
    objective : ``O`` of the robust cost
    robust : the robust cost ``J`` (the objective over the samples; ``inf``: unstable)
    nominal : the nominal machine's cost ``J``
    values : ``(M, B)`` each sample's cost (``inf`` where its loop is unstable)
    unstable : ``(M, B)`` bool, the sample's linear loop unstable or its cost not finite
    nominal_stable : the nominal machine's linear loops (with delays) stable
    violation : the nominal step's relative violation (0: met), or ``None``
    nominal_metrics : the nominal machine's metrics of the problem's step (or ``None``)
    path : the nominal machine's path figures per contour run (or ``None``)
    """

    fitness: np.ndarray
    objective: np.ndarray
    robust: np.ndarray
    nominal: np.ndarray
    values: np.ndarray
    unstable: np.ndarray
    nominal_stable: np.ndarray
    violation: np.ndarray | None
    nominal_metrics: Any = None
    path: dict | None = None

    def summary(self, i: int = 0) -> dict:
        """Candidate ``i``'s figures, JSON-ready: nominal, robust, p50, p90, worst cost
        and the unstable samples."""
        v = self.values[:, i]

        def fin(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "nominal_cost": fin(self.nominal[i]),
            "robust_cost": fin(self.robust[i]),
            "p50_cost": fin(float(percentile(v, 50.0))),
            "p90_cost": fin(float(percentile(v, 90.0))),
            "worst_cost": fin(float(np.max(v))),
            "unstable_samples": int(np.count_nonzero(self.unstable[:, i])),
        }


@dataclass(frozen=True, eq=False)
class RobustObjective:
    """Score candidates over ``samples`` machines of ``uncertainty`` (module docstring).

    Parameters
    ----------
    uncertainty
        The set the training machines are drawn from.
    samples
        ``M``, the training samples drawn from ``seed`` (1 .. 4096).
    objective
        ``worst``, ``p90`` (default) or ``mean-std`` over the samples' costs.
    k
        The weight of the standard deviation of ``mean-std`` (>= 0).
    seed
        Seed of the training draws.
    racing
        Score on ``M // 4`` samples first and on all ``M`` only the best ``race_keep``.
    race_keep
        The fraction (0, 1] of each generation raced on all ``M``.
    extra
        ``(E, len(FACTOR_NAMES))`` factor rows appended to the draws (the outer loop's
        worst samples), or ``None``.
    """

    uncertainty: UncertaintySet
    samples: int = DEFAULT_SAMPLES
    objective: str = "p90"
    k: float = 1.0
    seed: int = 0
    racing: bool = False
    race_keep: float = 0.5
    extra: np.ndarray | None = None
    _machines: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.uncertainty, UncertaintySet):
            raise DesignError("a robust objective needs an UncertaintySet")
        m = self.samples
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or not 1 <= m <= MAX_SAMPLES:
            raise DesignError(f"--samples must be an integer from 1 to {MAX_SAMPLES}, got {m!r}")
        if self.objective not in OBJECTIVES:
            raise DesignError(
                f"--objective {self.objective!r} is not one of {', '.join(OBJECTIVES)}"
            )
        k = self.k
        if (
            isinstance(k, bool)
            or not isinstance(k, int | float)
            or not (math.isfinite(k) and k >= 0)
        ):
            raise DesignError(f"--k must be a finite number >= 0, got {k!r}")
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or s < 0:
            raise DesignError(f"the samples' seed must be a non-negative integer, got {s!r}")
        r = self.race_keep
        if isinstance(r, bool) or not isinstance(r, int | float) or not 0 < r <= 1:
            raise DesignError(f"race_keep must be a fraction in (0, 1], got {r!r}")
        if self.uncertainty == UncertaintySet():
            raise DesignError("the uncertainty set varies nothing: a robust tune needs ranges")
        if self.extra is not None:
            e = np.asarray(self.extra, float)
            if e.ndim != 2 or e.shape[1] != self.factors_base().shape[1]:
                raise DesignError("extra training samples must be rows of factors")
            object.__setattr__(self, "extra", e)

    def factors_base(self) -> np.ndarray:
        """The ``(M, F)`` factors of the ``M`` draws from ``seed``."""
        return self.uncertainty.draw(int(self.samples), int(self.seed))

    def factors(self) -> np.ndarray:
        """The training set's factors: the draws, then the ``extra`` rows."""
        f = self.factors_base()
        return f if self.extra is None else np.vstack([f, self.extra])

    @property
    def size(self) -> int:
        """Training machines: ``M`` plus the extra rows."""
        return int(self.samples) + (0 if self.extra is None else int(self.extra.shape[0]))

    def with_extra(self, rows: np.ndarray) -> RobustObjective:
        """This objective with the factor ``rows`` appended to its training set."""
        rows = np.atleast_2d(np.asarray(rows, float))
        extra = rows if self.extra is None else np.vstack([self.extra, rows])
        return RobustObjective(
            self.uncertainty,
            self.samples,
            self.objective,
            self.k,
            self.seed,
            self.racing,
            self.race_keep,
            extra,
        )

    def machines_per_candidate(self) -> float:
        """Machine simulations one candidate costs on average: the nominal machine and
        the training set, or with racing ``1 + M/4 + race_keep (1 + M)`` (the kept
        candidates are scored again on every machine, the short race's included)."""
        m = self.size
        if not self.racing or m < 2:
            return 1.0 + m
        m0 = max(1, m // 4)
        return 1.0 + m0 + self.race_keep * (1.0 + m)

    def default_evaluations(self) -> int:
        """The default evaluation budget: :data:`ROBUST_BUDGET` nominal budgets of
        machine simulations over :meth:`machines_per_candidate` (1,591 candidates at
        ``M = 32`` without racing, 2,059 with it), so that a robust tune costs a few
        nominal tunes, not ``M + 1``."""
        return max(1, round(ROBUST_BUDGET * _NOMINAL_EVALUATIONS / self.machines_per_candidate()))

    def machines(self, system: DualAxisSystem) -> tuple[DualAxisSystem, ...]:
        """The training machines around ``system`` (built once per system)."""
        got = self._machines.get(id(system))
        if got is None or got[0] is not system:
            self.uncertainty.check_nominal(system)
            got = (system, tuple(perturbed(system, row) for row in self.factors()))
            self._machines.clear()
            self._machines[id(system)] = got
        return got[1]

    def as_dict(self) -> dict:
        """What the objective is, JSON/TOML-ready."""
        return {
            "uncertainty": self.uncertainty.as_dict(),
            "samples": int(self.samples),
            "training_samples": self.size,
            "objective": self.objective,
            "k": float(self.k),
            "samples_seed": int(self.seed),
            "racing": bool(self.racing),
            "race_keep": float(self.race_keep),
            "constraints": "nominal and sampled linear loops stable (with delays), "
            "nominal step specification met",
        }

    # ------------------------------------------------------------------ evaluation

    def evaluate(
        self,
        system: DualAxisSystem,
        params: np.ndarray,
        scenario: StepScenario,
        fit: Fitness,
        contour: ContourObjective | None = None,
        *,
        race: bool = False,
        machines: tuple[DualAxisSystem, ...] | None = None,
    ) -> RobustEvaluation:
        """Score ``params`` (``(B, P)``) on the nominal ``system`` and the training
        machines (or ``machines``); with ``race`` (and :attr:`racing`), the racing rule:
        then only ``fitness`` is the generation's (the other arrays are the short
        race's)."""
        ms = self.machines(system) if machines is None else tuple(machines)
        p = system.check_params(params)
        if not (race and self.racing) or p.shape[0] < 2 or len(ms) < 2:
            return self._score(system, ms, p, scenario, fit, contour)
        m0 = max(1, len(ms) // 4)
        short = self._score(system, ms[:m0], p, scenario, fit, contour)
        keep_n = max(1, math.ceil(self.race_keep * p.shape[0]))
        order = np.argsort(-short.fitness, kind="stable")
        kept = np.sort(order[:keep_n])
        full = self._score(system, ms, p[kept], scenario, fit, contour)
        fitness = short.fitness.copy()
        floor = np.nextafter(np.min(full.fitness), -np.inf) if full.fitness.size else 0.0
        fitness = np.minimum(fitness, max(floor, 0.0))
        fitness[kept] = full.fitness
        return RobustEvaluation(
            fitness,
            short.objective,
            short.robust,
            short.nominal,
            short.values,
            short.unstable,
            short.nominal_stable,
            short.violation,
        )

    def _costs(self, machines, p, scenario, fit, contour):
        """Each machine's cost ``(len(machines), B)``, the first machine's step metrics
        (or ``None``) and path figures (or ``None``)."""
        h = float(machines[0].sample_time)
        if contour is None:
            runs = metrics_on_machines(machines, p, scenario, band=fit.spec.band(scenario.targets))
            own: list[dict] = [{} for _ in machines]
            for name, angle in fit.own_steps(scenario).items():
                if np.all(getattr(runs[0], name).commanded):
                    continue
                sc = StepScenario(angle, scenario.amplitude, scenario.duration)
                for i, mm in enumerate(metrics_on_machines(machines, p, sc)):
                    own[i][name] = getattr(mm, name)
            costs = np.vstack(
                [step_exponent(m, scenario, fit, o)[0] for m, o in zip(runs, own, strict=True)]
            )
            return costs, runs[0], None
        per: list[dict] = [{} for _ in machines]
        for r in contour.runs:
            out = metrics_on_machines(
                machines, p, r.scenario, path=r.scenario.path, window=r.window(h)
            )
            for i, mm in enumerate(out):
                per[i][r.label] = mm.path
        costs = np.vstack([contour.cost(f) for f in per])
        step = (
            metrics_on_machines(machines[:1], p, scenario, band=fit.spec.band(scenario.targets))[0]
            if contour.step_constraints
            else None
        )
        return costs, step, per[0]

    def _score(self, system, samples, p, scenario, fit, contour) -> RobustEvaluation:
        machines = (system, *samples)
        with np.errstate(all="ignore"):
            costs, step, path = self._costs(machines, p, scenario, fit, contour)
            verdict = loop_stable_machines(machines, p)
            nominal_ok, unstable = verdict[0], ~verdict[1:]
            values = np.where(np.isfinite(costs[1:]) & ~unstable, costs[1:], np.inf)
            unstable = unstable | ~np.isfinite(values)
            robust = reduce_samples(values, self.objective, self.k)
            # Over the stable samples only: what guides an infeasible candidate.
            stable_cols = [
                reduce_samples(values[~unstable[:, j], j], self.objective, self.k)[0]
                if np.any(~unstable[:, j])
                else np.inf
                for j in range(p.shape[0])
            ]
            partial = np.asarray(stable_cols, float)
            o_full, o_part = _o_of(robust), _o_of(partial)
            violation = None
            v = np.mean(unstable, axis=0)
            if step is not None:
                violation = step_violation(step, fit.spec, scenario.amplitude, scenario.duration)
                v = v + violation
            feasible = (v <= 0.0) & np.isfinite(robust)
            score = np.where(feasible, 0.5 * (1.0 + o_full), 0.5 * o_part / (1.0 + v))
            ok = nominal_ok & np.isfinite(costs[0])
            score = np.where(ok & np.isfinite(score), score, 0.0)
        return RobustEvaluation(
            score, o_full, robust, costs[0], values, unstable, nominal_ok, violation, step, path
        )


def _o_of(j: np.ndarray) -> np.ndarray:
    """``O = 1 / (1 + J)`` of a cost, 0 for an infinite one."""
    j = np.asarray(j, float)
    ok = np.isfinite(j)
    return np.where(ok, 1.0 / (1.0 + np.where(ok, j, 0.0)), 0.0)


def robust_result(problem: Any, x: np.ndarray, nominal: Any, *, race: bool = False) -> Any:
    """``nominal`` (the problem's :class:`~dualaxis.tuning.fitness.FitnessResult` of
    ``x``) with its objective and fitness replaced by the robust ones of
    ``problem.robust`` (times the certificate's penalty ``S``); the robust evaluation is
    kept as ``robust`` and its costs among the indices (``J_nominal``, ``J_robust``)."""
    from dataclasses import replace

    rob = problem.robust.evaluate(
        problem.system, x, problem.scenario, problem.fitness, problem.objective, race=race
    )
    return replace(
        nominal,
        objective=rob.objective,
        fitness=rob.fitness * nominal.penalty,
        indices={**nominal.indices, "J_nominal": rob.nominal, "J_robust": rob.robust},
        robust=rob,
    )
