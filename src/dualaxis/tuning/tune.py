"""Tune one problem: :func:`tune`, and the CMA-ES defaults that make it work here.

Problem, algorithm and termination are kept apart (as in pymoo): a
:class:`~dualaxis.tuning.TuningProblem` knows the loop, the scenario, the fitness and the
search space; :mod:`dualaxis.optim` supplies the optimiser; ``generations``,
``evaluations`` and the optimiser's own stop test (the paper's ``|O_max - O_min| < xi``)
terminate.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import TypedDict

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.optim import GenerationRecord, IPOPRestarts, make_optimizer, optimize
from dualaxis.tuning.initial import initial_population
from dualaxis.tuning.problem import TuningProblem
from dualaxis.tuning.result import TuneResult

__all__ = [
    "CMAES_COMPENSATOR_STD",
    "CMAES_EVALUATIONS",
    "CMAES_RESTARTS",
    "CMAES_WARM_SIGMA",
    "TuneOptions",
    "check_certifiable",
    "optimizer_settings",
    "tune",
]


class TuneOptions(TypedDict, total=False):
    """The optimiser, seed and budget of a tuning run: the keyword arguments of
    :func:`tune` of that name (documented there, with their defaults), which
    :func:`~dualaxis.tuning.tune_schedule` and :func:`dualaxis.tuning.pipeline.tune_with_baseline`
    take as ``**options: Unpack[TuneOptions]`` and pass on."""

    optimizer: str
    seed: int
    generations: int | None
    evaluations: int | None
    n_parents: int | None
    n_offspring: int | None
    popsize: int | None


def optimizer_settings(
    optimizer: str,
    n_parents: int | None,
    n_offspring: int | None,
    popsize: int | None,
    extra: dict | None,
) -> dict:
    """The optimiser settings of ``tune``'s arguments, refusing those of the other optimiser
    (EP takes ``n_parents``/``n_offspring``, CMA-ES ``popsize``)."""
    s = dict(extra or {})
    if optimizer == "ep":
        if n_parents is not None:
            s["n_parents"] = n_parents
        if n_offspring is not None:
            s["n_offspring"] = n_offspring
        if popsize is not None:
            raise DesignError("--popsize is a CMA-ES setting; EP takes --parents and --offspring")
    elif optimizer == "cmaes":
        if popsize is not None:
            s["popsize"] = popsize
        if n_parents is not None or n_offspring is not None:
            raise DesignError("--parents/--offspring are EP settings; CMA-ES takes --popsize")
    else:
        raise DesignError(f"unknown optimizer {optimizer!r}; choose ep or cmaes")
    return s


def check_certifiable(problem: TuningProblem, *, strict: bool = False) -> None:
    """Refuse, before any work is spent, a problem whose compensator structure can never
    pass the certificate its fitness uses (the compensator's
    :meth:`~dualaxis.compensators.Compensator.certificate_obstacle`).

    With ``constraint="reject"`` every candidate would be discarded, so this always
    raises :class:`DesignError`; with ``"penalty"`` every candidate would score
    ``O_bar = 0`` (Eq. 22 with infinite g's), which is what the paper's printed fitness
    does to Case 4's PID compensator and is raised only with ``strict``.
    """
    fit = problem.fitness
    reason = problem.system.compensator.certificate_obstacle(fit.certificate)
    if reason is None:
        return
    if fit.constraint == "reject":
        hint = (
            "tune the PD compensator (no ki) or use the loop-gain certificate (--certificate loop)"
            if fit.certificate == "paper"
            else "choose another --certificate"
        )
        raise DesignError(f"{reason}, so every candidate would be rejected; {hint}")
    if strict:
        raise DesignError(
            f"{reason}, so the Eq. 22 penalty scores every candidate 0; tune the PD "
            "compensator (no ki) or use the loop-gain certificate (--certificate loop)"
        )


#: Default evaluation budget of CMA-ES: that of the paper's EP (100 parents x 7 offspring
#: x 25 generations), so the two are compared, and used, at equal cost.
CMAES_EVALUATIONS = 100 * 7 * 25
#: Default number of IPOP restarts of CMA-ES (the budget usually ends the run first).
CMAES_RESTARTS = 9
#: CMA-ES initial step of the compensator dimensions relative to the PID gains', and its
#: step around a warm start (unit-box coordinates): as for EP, start near "no compensation".
CMAES_COMPENSATOR_STD = 0.04
CMAES_WARM_SIGMA = 0.005


def _cmaes_defaults(
    problem: TuningProblem, s: dict, warm_start: np.ndarray | None, seed: int
) -> str:
    """Fill CMA-ES settings that make it work on this problem (measured by
    ``benchmarks/bench_optimizers.py``); returns a description of its start."""
    b = problem.bounds
    ncomp = problem.system.compensator.n_params
    opts = dict(s.get("options") or {})
    if ncomp and "CMA_stds" not in opts:
        nel = b.dim - 6 - ncomp  # the axis elements' parameters: the PID gains' scale
        opts["CMA_stds"] = [1.0] * 6 + [CMAES_COMPENSATOR_STD] * ncomp + [1.0] * nel
    s["options"] = opts
    s.setdefault("restarts", CMAES_RESTARTS)
    zero = np.clip(np.zeros(b.dim), b.lower, b.upper)
    init = "mean at the centre of the PID box, no compensation"
    if warm_start is not None and "x0" not in s:
        x0 = zero.copy()
        x0[:6] = np.clip(np.asarray(warm_start, float)[:6], b.lower[:6], b.upper[:6])
        s["x0"] = x0
        s.setdefault("sigma0", CMAES_WARM_SIGMA)
        if problem.feasible(x0[None, :])[0]:
            s.setdefault("inject", x0[None, :])  # the warm start itself is a candidate
        init = "mean at the warm start (itself evaluated)"
    elif "x0" not in s:
        x0 = zero.copy()
        x0[:6] = b.to_external(np.full((1, b.dim), 0.5))[0, :6]
        s["x0"] = x0

    def restart_mean(rng: np.random.Generator) -> np.ndarray:
        # IPOP restarts: random PID gains (uniform in the log box), no compensation.
        u = rng.uniform(size=b.dim)
        x = zero.copy()
        x[:6] = b.to_external(u[None, :])[0, :6]
        return x

    s.setdefault("restart_mean", restart_mean)
    return init


def tune(
    problem: TuningProblem,
    *,
    optimizer: str = "cmaes",
    seed: int = 0,
    generations: int | None = None,
    evaluations: int | None = None,
    n_parents: int | None = None,
    n_offspring: int | None = None,
    popsize: int | None = None,
    settings: dict | None = None,
    callback: Callable[[GenerationRecord], bool | None] | None = None,
    platform: str | None = None,
    warm_start: np.ndarray | None = None,
) -> TuneResult:
    """Tune ``problem`` with the chosen optimiser; the same seed repeats the run exactly.

    Parameters
    ----------
    problem
        What to tune.
    optimizer
        ``"cmaes"`` (default: IPOP-CMA-ES, chosen by ``benchmarks/bench_optimizers.py``)
        or ``"ep"`` (the paper's evolutionary programming).
    seed
        Seed of the optimiser's ``numpy.random.Generator``.
    generations
        Maximum number of generations; default 25 for EP (the paper's), unlimited for
        CMA-ES (whose budget is ``evaluations``).
    evaluations
        Maximum number of evaluated candidates; default unlimited for EP and
        :data:`CMAES_EVALUATIONS` (the paper's EP budget) for CMA-ES; for a robust
        problem (either optimiser, no ``generations``) its
        :meth:`~dualaxis.tuning.robust_objective.RobustObjective.default_evaluations`.
    n_parents, n_offspring
        EP's ``omega_p`` and ``l`` (paper: 100 and 7).
    popsize
        CMA-ES initial population size (pycma's default if ``None``).
    settings
        Further optimiser settings (see :mod:`dualaxis.optim`).
    callback
        Called with each :class:`~dualaxis.optim.GenerationRecord`; ``True`` stops.
    platform
        Preset name recorded in the tuned design; ``None`` (default): the preset whose
        plants, drives and friction the problem has, if any (see
        :meth:`TuningProblem.design`).
    warm_start
        Six PID gains to start from (EP: the initial parents cluster around them, see
        :func:`initial_population`; CMA-ES: its mean starts there with a small step).
        ``None`` searches the whole PID box, as the paper does.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise DesignError(f"seed must be a non-negative integer, got {seed!r}")
    for name, v in (("generations", generations), ("evaluations", evaluations)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise DesignError(f"{name} must be a positive integer, got {v!r}")
    check_certifiable(problem)
    opt_settings = optimizer_settings(optimizer, n_parents, n_offspring, popsize, settings)
    # Budgets given as optimiser settings are the same thing as these arguments.
    generations = opt_settings.pop("max_generations", generations)
    evaluations = opt_settings.pop("max_evaluations", evaluations)
    if problem.robust is not None and generations is None and evaluations is None:
        evaluations = problem.robust.default_evaluations()
    if optimizer == "ep" and generations is None and evaluations is None:
        generations = 25
    if optimizer == "cmaes" and evaluations is None and generations is None:
        evaluations = CMAES_EVALUATIONS
    # The stop test |O_max - O_min| < xi, relative to the best: the exponential fitness can
    # be ~1e-30 over a whole first generation, which the absolute test takes for converged.
    opt_settings.setdefault("xi_relative", True)
    init = "uniform"
    if optimizer == "ep" and "initial_population" not in opt_settings:
        if problem.system.compensator.n_params or warm_start is not None:
            n0 = opt_settings.get("n_parents", 100)
            opt_settings["initial_population"] = initial_population(
                problem, n0, seed, warm_start=warm_start
            )
            init = "near C_c = 0" + (", around the warm start" if warm_start is not None else "")
    elif optimizer == "cmaes":
        init = _cmaes_defaults(problem, opt_settings, warm_start, seed)
    opt = make_optimizer(
        optimizer,
        problem.bounds,
        seed=int(seed),
        feasible=problem.feasible,
        max_generations=generations,
        max_evaluations=evaluations,
        **opt_settings,
    )
    problem._lazy.clear()  # a fresh record of the best candidates for this run
    t0 = time.perf_counter()
    with np.errstate(all="ignore"):
        res = optimize(opt, problem, max_generations=generations, callback=callback)
    run_time = time.perf_counter() - t0
    if res.x is None:
        raise DesignError("the optimiser found no candidate with a finite fitness")
    lazy = problem.lazy_proof
    if lazy is not None:
        # "lmi" / "sector" / "local": the search ran on their necessary screen; prove the best
        # candidates now, best first (tuning.screening).
        proven = lazy.best_proven(problem.angles)
        if proven is None:
            local = lazy.which == "local"
            raise DesignError(
                f"none of the {lazy.proofs} best candidates passes the {lazy.which} "
                "certificate (each passed its necessary screen; "
                + (
                    "its proof fails or its test saturates a drive): try softer PID gains "
                    "(the i-pd form keeps a step's commands low), "
                    if local
                    else "its proof fails): try "
                )
                + "--certificate frozen, or a smaller compensator box"
            )
        res = replace(res, x=proven[0], fitness=proven[1])
    assert res.x is not None
    best = problem.evaluate(res.x[None, :])
    hidden = ("initial_population", "x0", "restart_mean", "inject")
    recorded = {k: v for k, v in opt_settings.items() if k not in hidden}
    if "options" in recorded:
        recorded["options"] = {k: v for k, v in recorded["options"].items()}
    return TuneResult(
        problem=problem,
        params=np.asarray(res.x, float),
        evaluation=best,
        optimization=res,
        seed=int(seed),
        settings={
            "optimizer": optimizer,
            "generations": generations,
            "evaluations": evaluations,
            **recorded,
            "restarts_done": opt.restarts_done if isinstance(opt, IPOPRestarts) else None,
            "initial_population": init,
            "warm_start": None
            if warm_start is None
            else [float(v) for v in np.ravel(warm_start)[:6]],
            "fitness": problem.fitness.as_dict(),
        },
        run_time=run_time,
        platform=problem.design(res.x, platform).platform,
    )
