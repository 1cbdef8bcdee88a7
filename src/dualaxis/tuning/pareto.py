"""Multi-objective tuning: the Pareto front of a tuning problem with pymoo
(``dualaxis pareto``; the optional extra ``pip install dualaxis[pareto]``).

The objectives (all minimised, SI units) of a candidate, :data:`OBJECTIVES`:

``contour``       the peak nearest-point contour error on the contour test, the worst of
                  its runs (a circle: both directions, the evaluated turn), m
``settling``      the 2 % settling time of the step, the slower commanded axis, s
``peak_command``  the largest drive command on the contour test's runs, either axis, V
``p90``           the 90th percentile of ``contour`` over ``samples`` machines of the
                  uncertainty set (common random numbers: the same machines for every
                  candidate of the run), a sample whose linear loop is unstable counting
                  as :data:`CAP` ``["p90"]``

The constraints (pymoo's ``G <= 0``), :data:`CONSTRAINTS`: ``spec`` -- the step
specification, the sum of its relative violations (:func:`~.contour_objective.step_violation`);
``certificate`` -- the problem's certificate passes (``0``) or not (``1``); ``margins``
-- the margin limits (``--max-ms``, ..., :class:`~dualaxis.stability.margins.MarginLimits`)
hold on both axis loops (``0``) or not (``1``); both loops nominally stable always.

:class:`ParetoObjectives` evaluates a whole population in one batched kernel call per
run (the contour, the step and the set's ``M`` machines with the population, B x M, in
one), so one pymoo generation is one call: the pymoo problem is vectorised
(``elementwise=False``). The decision variables are the search box's unit coordinates
(log-scaled gains: :class:`~dualaxis.optim.Bounds`). Same seed, same bits.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.simulation import simulate, simulate_metrics
from dualaxis.stability import certify, nominal_stable
from dualaxis.tuning.contour_objective import step_violation
from dualaxis.tuning.initial import initial_population
from dualaxis.tuning.machine_batches import metrics_per_machine
from dualaxis.tuning.problem import TuningProblem
from dualaxis.tuning.robust import loop_stable, percentile
from dualaxis.tuning.screening import LAZY, prove, screen_rows

__all__ = [
    "ALGORITHMS",
    "CAP",
    "CONSTRAINTS",
    "OBJECTIVES",
    "UNITS",
    "ParetoFront",
    "ParetoObjectives",
    "hypervolume",
    "nondominated",
    "pareto_front",
    "parse_objectives",
    "require_pymoo",
]

OBJECTIVES = ("contour", "settling", "peak_command", "p90")
CONSTRAINTS = ("spec", "certificate", "margins")
ALGORITHMS = ("nsga2", "nsga3")
#: The value of an objective that is not finite (an unstable or diverged candidate):
#: worse than any real one, finite so that pymoo's sorting and hypervolume work.
CAP = {"contour": 1.0, "settling": 100.0, "peak_command": 1e4, "p90": 1.0}
UNITS = {"contour": "m", "settling": "s", "peak_command": "V", "p90": "m"}


def require_pymoo() -> None:
    """Refuse, in one line, a Pareto run without pymoo installed."""
    try:
        import pymoo  # noqa: F401
    except ImportError:
        raise DesignError(
            "pareto needs pymoo, an optional extra: pip install 'dualaxis[pareto]'"
        ) from None


def parse_objectives(text: str, names: tuple[str, ...] = OBJECTIVES) -> tuple[str, ...]:
    """Comma-separated names of ``names``: at least two, each once."""
    items = tuple(t.strip() for t in str(text).split(","))
    bad = [t for t in items if t not in names]
    if bad:
        raise DesignError(
            f"unknown objective/constraint {bad[0]!r}; choose from {', '.join(names)}"
        )
    if len(set(items)) != len(items):
        raise DesignError(f"{text!r} names one twice")
    return items


@dataclass
class ParetoObjectives:
    """The objectives and constraints of a population of ``problem`` (which has a
    contour objective), on ``samples`` machines of ``design_set`` drawn from
    ``sample_seed`` for ``p90``. Call it with ``(B, P)`` external parameters; it returns
    ``(F, G)``, ``(B, k)`` and ``(B, c)``, and counts the evaluations."""

    problem: TuningProblem
    objectives: tuple[str, ...]
    constraints: tuple[str, ...] = CONSTRAINTS
    samples: int = 16
    sample_seed: int = 0
    uncertainty: Any = None
    evaluations: int = 0
    _machines: list = field(default_factory=list, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.problem.objective is None:
            raise DesignError("pareto needs a contour test (the contour objective)")
        if "p90" in self.objectives:
            if not (isinstance(self.samples, int) and 1 <= self.samples <= 10_000):
                raise DesignError(f"--samples must be from 1 to 10000, got {self.samples!r}")
            drawn = self.uncertainty.sample(self.problem.system, self.samples, self.sample_seed)
            self._machines = list(drawn.systems)

    def _runs(self) -> list[tuple[Any, np.ndarray]]:
        obj = self.problem.objective
        assert obj is not None
        h = self.problem.system.sample_time
        return [(r.scenario, r.window(h)) for r in obj.runs]

    def _p90(self, x: np.ndarray) -> np.ndarray:
        worst = np.zeros((len(self._machines), x.shape[0]))
        for sc, w in self._runs():
            mets = metrics_per_machine(self._machines, x, sc, path=sc.path, window=w)
            peaks = [m.path.max_abs if m.path is not None else np.inf for m in mets]
            worst = np.maximum(worst, np.array(peaks, dtype=float))
        stable = np.array([np.all(loop_stable(s, x), axis=1) for s in self._machines])
        worst = np.where(stable & np.isfinite(worst), worst, np.inf)
        return np.asarray(percentile(worst, 90.0))

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        prob, obj = self.problem, self.problem.objective
        assert obj is not None
        system = prob.system
        p = system.check_params(np.atleast_2d(np.asarray(x, float)))
        self.evaluations += p.shape[0]
        cols: dict[str, np.ndarray] = {}
        with np.errstate(all="ignore"):
            stable = np.all(nominal_stable(system, p), axis=1)
            figures = obj.measure(system, p, prob.engine)
            cols["contour"] = np.max([pc.max_abs for pc in figures.values()], axis=0)
            if "settling" in self.objectives or "spec" in self.constraints:
                m = simulate_metrics(system, p, prob.scenario, engine=prob.engine)
                axes = [a for a in (m.x, m.y) if bool(np.all(a.commanded))]
                cols["settling"] = np.max([a.settling_time for a in axes], axis=0)
            if "peak_command" in self.objectives:
                peak = np.zeros(p.shape[0])
                for sc, _ in self._runs():
                    res = simulate(system, p, sc)
                    peak = np.maximum(peak, np.max(np.abs(res.u_x), axis=1))
                    peak = np.maximum(peak, np.max(np.abs(res.u_y), axis=1))
                cols["peak_command"] = peak
            if "p90" in self.objectives:
                cols["p90"] = self._p90(p)
            g = []
            if "spec" in self.constraints:
                sc = prob.scenario
                g.append(step_violation(m, prob.fitness.spec, sc.amplitude, sc.duration))
            if "certificate" in self.constraints:
                ok = stable.copy()
                if system.compensator.n_params and np.any(ok):
                    which = prob.fitness.certificate
                    if which in LAZY:
                        # A proof costs seconds per candidate: the search keeps its
                        # necessary screen, and pareto_front proves the final front.
                        ok[ok] = screen_rows(system, p[ok], prob.angles, which)
                    else:
                        cert = certify(system, p[ok], prob.angles, margins=False)
                        ok[ok] = prob.fitness.certified(cert)
                g.append(np.where(ok, 0.0, 1.0))
            if "margins" in self.constraints:
                ok = stable.copy()
                if np.any(ok):
                    ok[ok] = prob.margin_limits.check(system, p[ok])
                g.append(np.where(ok, 0.0, 1.0))
        f = np.column_stack(
            [
                np.where(stable & np.isfinite(cols[k]), np.minimum(cols[k], CAP[k]), CAP[k])
                for k in self.objectives
            ]
        )
        unstable = np.where(stable, 0.0, 1.0)
        gg = np.column_stack([np.where(np.isfinite(v), v, 1e6) for v in g] + [unstable])
        return f, gg


@dataclass(frozen=True)
class ParetoFront:
    """The feasible non-dominated candidates of a run.

    Attributes
    ----------
    params : ``(n, P)`` external parameters, sorted by the first objective
    values : ``(n, k)`` objective values (SI: :data:`UNITS`)
    objectives, constraints : the names
    history : per generation ``(evaluations, (m, k) feasible non-dominated values)``
    settings : algorithm, population, generations, seed, samples
    """

    params: np.ndarray
    values: np.ndarray
    objectives: tuple[str, ...]
    constraints: tuple[str, ...]
    history: tuple[tuple[int, np.ndarray], ...]
    settings: dict


def _algorithm(name: str, pop_size: int, k: int, sampling: np.ndarray) -> Any:
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.algorithms.moo.nsga3 import NSGA3
    from pymoo.util.ref_dirs import get_reference_directions

    if name == "nsga2":
        return NSGA2(pop_size=pop_size, sampling=sampling)
    if name == "nsga3":
        parts = max(1, {2: pop_size - 1, 3: 6, 4: 4}.get(k, 3))
        dirs = get_reference_directions("das-dennis", k, n_partitions=parts)
        n = max(pop_size, len(dirs))
        return NSGA3(ref_dirs=dirs, pop_size=n, sampling=sampling[:n])
    raise DesignError(f"--algorithm {name!r} is not one of {', '.join(ALGORITHMS)}")


def pareto_front(
    evaluator: ParetoObjectives,
    *,
    algorithm: str = "nsga2",
    pop_size: int = 24,
    generations: int = 10,
    seed: int = 0,
    warm_start: np.ndarray | None = None,
    callback: Callable[[int, int], None] | None = None,
) -> ParetoFront:
    """Run ``algorithm`` (NSGA-II or NSGA-III) for ``generations`` of ``pop_size`` on
    ``evaluator``'s objectives, seeded; ``warm_start`` (``(P,)`` external parameters)
    joins the first population; ``callback(generation, evaluations)`` after each."""
    require_pymoo()
    from pymoo.core.callback import Callback
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    for name, v, hi in (("--pop-size", pop_size, 10_000), ("--generations", generations, 100_000)):
        if isinstance(v, bool) or not isinstance(v, int) or not 2 <= v <= hi:
            raise DesignError(f"{name} must be an integer from 2 to {hi}, got {v!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise DesignError(f"--seed must be a non-negative integer, got {seed!r}")
    bounds = evaluator.problem.bounds
    k = len(evaluator.objectives)
    n_constr = len(evaluator.constraints) + 1

    def external(u: np.ndarray) -> np.ndarray:
        return np.clip(bounds.to_external(np.asarray(u, float)), bounds.lower, bounds.upper)

    class _Problem(Problem):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__(n_var=bounds.dim, n_obj=k, n_ieq_constr=n_constr, xl=0.0, xu=1.0)

        def _evaluate(self, u: np.ndarray, out: dict, *args: Any, **kwargs: Any) -> None:
            out["F"], out["G"] = evaluator(external(u))

    history: list[tuple[int, np.ndarray]] = []

    class _Record(Callback):  # type: ignore[misc]
        def notify(self, algo: Any) -> None:
            opt = algo.opt
            feas = opt.get("feas").ravel() if opt is not None else np.zeros(0, bool)
            f = opt.get("F")[feas] if opt is not None else np.zeros((0, k))
            history.append((evaluator.evaluations, np.array(f, float)))
            if callback is not None:
                callback(algo.n_gen, evaluator.evaluations)

    # The tuner's start (initial_population): PID gains over the box, a compensator near
    # "no compensation" -- drawn over its whole box, the network fails the certificate
    # almost everywhere and the first generations hold no feasible point. ``warm_start``
    # (a design's parameters) is the first member.
    n0 = max(pop_size, 2 * k * k)
    start = initial_population(evaluator.problem, n0, seed)
    if warm_start is not None:
        start = np.vstack([np.asarray(warm_start, float)[None, :], start[:-1]])
    sampling = np.clip(bounds.to_internal(start), 0.0, 1.0)
    res = minimize(
        _Problem(),
        _algorithm(algorithm, pop_size, k, sampling),
        ("n_gen", generations),
        seed=seed,
        callback=_Record(),
        verbose=False,
        save_history=False,
    )
    if res.X is None or res.F is None:
        raise DesignError(
            "no candidate met the constraints ("
            + ", ".join(evaluator.constraints)
            + "): raise --generations or --pop-size, or drop a constraint (--constraints)"
        )
    u, f = np.atleast_2d(res.X), np.atleast_2d(res.F)
    order = np.lexsort(f.T[::-1])
    params, values = external(u[order]), f[order]
    keep = _proven(evaluator, params)
    return ParetoFront(
        params=params[keep],
        values=values[keep],
        objectives=evaluator.objectives,
        constraints=evaluator.constraints,
        history=tuple(history),
        settings={
            "algorithm": algorithm,
            "pop_size": pop_size,
            "generations": generations,
            "seed": seed,
            "evaluations": evaluator.evaluations,
            "samples": evaluator.samples if "p90" in evaluator.objectives else 0,
            "sample_seed": evaluator.sample_seed,
            "refused_by_proof": int(np.count_nonzero(~keep)),
        },
    )


def _proven(evaluator: ParetoObjectives, params: np.ndarray) -> np.ndarray:
    """``(n,)`` bool: the front's points whose certificate proof holds. Under ``lmi``,
    ``sector`` or ``local`` the search screened candidates by necessary conditions only;
    each point of the front is proven here (:func:`~.screening.prove`, seconds each), and
    a refused point leaves the front (a subset of a front is still non-dominated)."""
    prob, keep = evaluator.problem, np.ones(params.shape[0], dtype=bool)
    which = prob.fitness.certificate
    if "certificate" not in evaluator.constraints or which not in LAZY:
        return keep
    if not prob.system.compensator.n_params:
        return keep
    for i, row in enumerate(params):
        keep[i] = prove(prob.system, row, which, prob.angles, tests=prob.tests)
    if not np.any(keep):
        raise DesignError(
            f"no point of the front passes the {which} certificate's proof "
            f"({params.shape[0]} refused): raise --generations, or use --certificate frozen"
        )
    return keep


def hypervolume(values: np.ndarray, reference: np.ndarray, scale: np.ndarray) -> float:
    """The hypervolume of ``values`` ``(n, k)`` dominated up to ``reference``, each
    objective divided by ``scale`` first (pymoo's exact HV)."""
    require_pymoo()
    from pymoo.indicators.hv import HV

    v = np.atleast_2d(np.asarray(values, float))
    if v.size == 0:
        return 0.0
    ref = np.asarray(reference, float) / scale
    inside = np.all(v / scale < ref, axis=1)
    if not np.any(inside):
        return 0.0
    return float(HV(ref_point=ref)(v[inside] / scale))


def nondominated(values: np.ndarray) -> np.ndarray:
    """``(n,)`` bool: the rows no other row dominates (all <=, one <)."""
    v = np.atleast_2d(np.asarray(values, float))
    keep = np.ones(v.shape[0], bool)
    for i in range(v.shape[0]):
        dom = np.all(v <= v[i], axis=1) & np.any(v < v[i], axis=1)
        keep[i] = not np.any(dom)
    return keep
