"""Tuning: the paper's problem (gains + compensator weights, Eqs. 21-23) on top of the
ask/tell optimisers, one angle (:func:`tune`) or a gain schedule over angles
(:func:`tune_schedule`).

Problem, algorithm and termination are kept apart (as in pymoo): a
:class:`TuningProblem` knows the loop, the scenario, the fitness and the search space;
:mod:`dualaxis.evolution` supplies the optimiser; ``generations`` and the optimiser's own
stop test (the paper's ``|O_max - O_min| < xi``) terminate.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import platform as _platform
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path as FilePath

import numpy as np

from .compensators import Compensator, NeuralCompensator, PIDCompensator, make_compensator
from .controllers import PIDStructure
from .errors import DesignError
from .evolution import (
    Bounds,
    GenerationRecord,
    OptimizationResult,
    make_optimizer,
    reflect_unit,
    run,
)
from .fitness import Fitness, FitnessResult, evaluate_fitness
from .io.atomic import atomic_write_text
from .io.design import Design
from .io.jsonio import dumps, finite_or_none
from .plants import platform_preset
from .scenarios import StepScenario
from .stability import certify, nominal_stable
from .system import DualAxisSystem

__all__ = [
    "GainSchedule",
    "TuneResult",
    "TuningProblem",
    "default_bounds",
    "package_versions",
    "tune",
    "tune_schedule",
]

#: Default PID gain ranges (log scale): they contain the paper's Table 1 gains
#: (kp ~ 1e-3..1e-1, ki ~ 1e-6..1e-3, kd ~ 3e-4..5e-3) and its Case 4 gains
#: (kp ~ 50..80, ki ~ 1.6e3..2.5e3, kd ~ 0.7..1.0).
PID_BOUNDS = {"kp": (1e-4, 1e3), "ki": (1e-7, 1e4), "kd": (1e-5, 1e2)}
#: Default neural weight ranges (linear): W1 maps eps (1/m) and D eps (s/m) into the
#: activation; W2 (V) sets the output. Effective gains up to ~100 V/m on eps, the order
#: of the axis PIDs' kp: enough to matter, small enough to keep g1-g3 reachable.
NEURAL_BOUNDS = {"w1": (-100.0, 100.0), "w1d": (-1.0, 1.0), "w2": (-1.0, 1.0), "bias": (-1.0, 1.0)}
#: Default cross-coupling PID ranges (log scale), containing the paper's Case 4 values.
CCC_BOUNDS = {"kp": (1e-6, 1e2), "ki": (1e-7, 1e2), "kd": (1e-7, 1e1)}


def default_bounds(system: DualAxisSystem) -> Bounds:
    """The default search space of ``system``'s parameter vector (see the constants above)."""
    lo, hi, sc = [], [], []
    for _axis in ("x", "y"):
        for g in ("kp", "ki", "kd"):
            lo.append(PID_BOUNDS[g][0])
            hi.append(PID_BOUNDS[g][1])
            sc.append("log")
    comp = system.compensator
    if isinstance(comp, NeuralCompensator):
        for name in comp.param_names:
            # w1_i1 weighs eps (m), w1_i2 weighs its rate D eps (m/s), w2_i the output (V).
            key = (
                "bias"
                if name == "bias"
                else ("w1d" if name.startswith("w1") and name.endswith("2") else name[:2])
            )
            lo.append(NEURAL_BOUNDS[key][0])
            hi.append(NEURAL_BOUNDS[key][1])
            sc.append("linear")
    elif isinstance(comp, PIDCompensator):
        for g in ("kp", "ki", "kd"):
            lo.append(CCC_BOUNDS[g][0])
            hi.append(CCC_BOUNDS[g][1])
            sc.append("log")
    return Bounds(np.array(lo), np.array(hi), tuple(sc), names=system.param_names)


@dataclass(frozen=True)
class TuningProblem:
    """What to tune: a loop structure, the step it is scored on, the fitness and the box.

    Calling the problem on an ``(n, P)`` population returns its fitness ``O_bar`` (higher
    is better); :meth:`feasible` is the paper's offspring filter (nominal stability).
    """

    system: DualAxisSystem
    scenario: StepScenario
    bounds: Bounds
    fitness: Fitness = field(default_factory=Fitness)
    engine: str = "auto"

    def __post_init__(self) -> None:
        if self.bounds.dim != self.system.n_params:
            raise DesignError(
                f"bounds have {self.bounds.dim} dimensions but the system has "
                f"{self.system.n_params} parameters"
            )
        if not isinstance(self.scenario, StepScenario):
            raise DesignError("tuning scores candidates on a step scenario")

    @classmethod
    def paper(
        cls,
        angle_deg: float = 15.0,
        compensator: str | Compensator = "neural",
        *,
        platform: str = "paper-xy",
        sample_time: float = 1e-3,
        amplitude: float = 1.0,
        duration: float = 3.0,
        form: str = "parallel",
        fitness: Fitness | None = None,
        bounds: Bounds | None = None,
    ) -> TuningProblem:
        """The paper's problem: ``platform`` at 1 kHz, a ``duration`` s step of
        ``amplitude`` m along ``angle_deg``, default fitness and search box."""
        comp = make_compensator(compensator) if isinstance(compensator, str) else compensator
        px, py = platform_preset(platform)
        s = PIDStructure(form=form)
        system = DualAxisSystem(px, py, sample_time, s, s, comp)
        return cls(
            system=system,
            scenario=StepScenario(angle_deg, amplitude, duration),
            bounds=bounds if bounds is not None else default_bounds(system),
            fitness=fitness if fitness is not None else Fitness(),
        )

    def feasible(self, x: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: both nominal PID loops are stable (the paper's step ii) and, with
        ``fitness.constraint = "reject"``, the compensator's certificate passes."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        ok = np.all(np.isfinite(x), axis=1)
        out = np.zeros(x.shape[0], dtype=bool)
        if np.any(ok):
            out[ok] = np.all(nominal_stable(self.system, x[ok]), axis=1)
        check = (
            self.fitness.constraint == "reject" and self.system.compensator.n_params and np.any(out)
        )
        if check:
            with np.errstate(all="ignore"):
                cert = certify(
                    self.system,
                    x[out],
                    self.scenario.theta,
                    paper_only=self.fitness.certificate == "paper",
                )
            out[out] = self.fitness.certified(cert)
        return out

    def evaluate(self, x: np.ndarray) -> FitnessResult:
        """Full fitness evaluation (metrics, certificate, verdicts) of a population."""
        return evaluate_fitness(self.system, x, self.scenario, self.fitness, engine=self.engine)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Fitness ``O_bar`` of a population (the optimiser's hot path)."""
        # The penalty is 1 without a compensator, or when feasible() already rejected
        # every candidate that fails the certificate: skip recomputing it.
        needs_g = self.system.compensator.n_params and self.fitness.constraint == "penalty"
        return evaluate_fitness(
            self.system,
            x,
            self.scenario,
            self.fitness,
            engine=self.engine,
            certificate=bool(needs_g),
        ).fitness

    def design(self, params: np.ndarray, platform: str | None = None) -> Design:
        return Design(self.system, np.asarray(params, float), self.scenario, platform)


def initial_population(
    problem: TuningProblem,
    n: int,
    seed: int,
    compensator_fraction: float = 0.01,
    warm_start: np.ndarray | None = None,
    warm_spread: float = 0.05,
) -> np.ndarray:
    """``n`` feasible starting points for the EP.

    Compensator parameters start within ``compensator_fraction`` of the box around "no
    compensation"; PID gains are uniform over their box, or, with ``warm_start`` (six PID
    gains, e.g. a tuned design without compensator), normal around it with standard
    deviation ``warm_spread`` of each (log) range, the warm start itself being the first
    point.

    Why near ``C_c = 0``: drawn uniformly over its whole box, the network destabilises
    almost every loop and the first generation scores ``O_bar = 0`` throughout (measured:
    100 of 100 at 15 deg), which also satisfies the paper's stop test at once. Starting
    near ``C_c = 0`` makes the first generation the uncoupled problem, and the search
    grows the compensator from there.
    """
    b = problem.bounds
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x1A17]))
    pid_dims = 6
    zero = np.clip(np.zeros(b.dim), b.lower, b.upper)
    u0 = np.clip(b.to_internal(zero[None, :])[0], 0.0, 1.0)
    first = np.empty((0, b.dim))
    if warm_start is not None:
        ws = np.asarray(warm_start, float).reshape(-1)[:pid_dims]
        if ws.size != pid_dims or not np.all(np.isfinite(ws)) or np.any(ws <= 0):
            raise DesignError("warm_start must hold six positive, finite PID gains")
        x0 = zero.copy()
        x0[:pid_dims] = np.clip(ws, b.lower[:pid_dims], b.upper[:pid_dims])
        u_ws = np.clip(b.to_internal(x0[None, :])[0], 0.0, 1.0)
        first = x0[None, :][problem.feasible(x0[None, :])]
    out = first
    fraction = compensator_fraction
    for _ in range(100):
        u = rng.uniform(size=(4 * n, b.dim))
        if warm_start is not None:
            u[:, :pid_dims] = reflect_unit(
                u_ws[:pid_dims] + warm_spread * rng.standard_normal((4 * n, pid_dims))
            )
        spread = fraction * (u[:, pid_dims:] - 0.5)
        u[:, pid_dims:] = np.clip(u0[pid_dims:] + spread, 0.0, 1.0)
        x = np.clip(b.to_external(u), b.lower, b.upper)
        ok = problem.feasible(x)
        out = np.vstack([out, x[ok]])
        if out.shape[0] >= n:
            return out[:n]
        if np.mean(ok) < 0.25:
            # Poor PID gains leave the certificate little room: shrink the network.
            fraction *= 0.5
    raise DesignError(
        "could not draw an initial population: almost no point of the search box "
        "stabilises the nominal loops (and passes the certificate); narrow the PID bounds"
    )


def package_versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": _platform.python_version()}
    for pkg in ("dualaxis", "numpy", "scipy", "numba", "cma", "matplotlib"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    return out


@dataclass(frozen=True)
class TuneResult:
    """Outcome of :func:`tune`: the best candidate, its full evaluation and the run's record."""

    problem: TuningProblem
    params: np.ndarray
    evaluation: FitnessResult
    optimization: OptimizationResult
    seed: int
    settings: dict
    run_time: float
    platform: str | None = None

    @property
    def design(self) -> Design:
        return self.problem.design(self.params, self.platform)

    @property
    def fitness(self) -> float:
        return float(self.evaluation.fitness[0])

    def spec_met(self) -> bool:
        v = self.evaluation.verdicts
        return bool(v["x"]["met"][0] and v["y"]["met"][0])

    def certified(self) -> bool:
        """Whether the certificate the fitness uses passes (g1-g3 < 1, or the loop gain)."""
        return bool(self.problem.fitness.certified(self.evaluation.certificate)[0])

    def to_dict(self) -> dict:
        ev = self.evaluation
        hist = self.optimization.history
        return {
            "optimizer": self.optimization.optimizer,
            "seed": self.seed,
            "settings": self.settings,
            "angle_deg": self.problem.scenario.angle_deg,
            "compensator": self.problem.system.compensator.kind,
            "params": dict(
                zip(self.problem.system.param_names, map(float, self.params), strict=True)
            ),
            "fitness": {
                "O_bar": finite_or_none(ev.fitness[0]),
                "O": finite_or_none(ev.objective[0]),
                "S": finite_or_none(ev.penalty[0]),
                "indices": {k: finite_or_none(v[0]) for k, v in ev.indices.items()},
            },
            **ev.metrics.to_dict(0),
            "spec": {
                "limits": {
                    "rise_time": self.problem.fitness.spec.rise_time,
                    "settling_time": self.problem.fitness.spec.settling_time,
                    "overshoot": self.problem.fitness.spec.overshoot,
                    "steady_state_error": self.problem.fitness.spec.steady_state_error,
                },
                "x": {k: bool(v[0]) for k, v in ev.verdicts["x"].items()},
                "y": {k: bool(v[0]) for k, v in ev.verdicts["y"].items()},
                "met": self.spec_met(),
            },
            "stability": ev.certificate.to_dict(0),
            "certified": self.certified(),
            "history": {
                k: [finite_or_none(v) for v in getattr(hist, k)]
                for k in ("generation", "evaluations", "best", "mean", "median", "worst", "sigma")
            },
            "generations": self.optimization.generation,
            "evaluations": self.optimization.evaluations,
            "discarded": self.optimization.discarded,
            "stop_reason": self.optimization.stop_reason,
            "run_time": self.run_time,
            "versions": package_versions(),
        }


def _optimizer_settings(optimizer: str, n_parents, n_offspring, popsize, extra) -> dict:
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


#: Default evaluation budget of CMA-ES: that of the paper's EP (100 parents x 7 offspring
#: x 25 generations), so the two are compared, and used, at equal cost.
CMAES_EVALUATIONS = 100 * 7 * 25
#: Default number of IPOP restarts of CMA-ES (the budget usually ends the run first).
CMAES_RESTARTS = 9
#: CMA-ES initial step of the compensator dimensions relative to the PID gains', and its
#: step around a warm start (unit-box coordinates): as for EP, start near "no compensation".
CMAES_COMPENSATOR_STD = 0.04
CMAES_WARM_SIGMA = 0.005


def _cmaes_defaults(problem: TuningProblem, s: dict, warm_start, seed) -> str:
    """Fill CMA-ES settings that make it work on this problem (measured by
    ``benchmarks/bench_optimizers.py``); returns a description of its start."""
    b = problem.bounds
    ncomp = problem.system.compensator.n_params
    opts = dict(s.get("options") or {})
    if ncomp and "CMA_stds" not in opts:
        opts["CMA_stds"] = [1.0] * 6 + [CMAES_COMPENSATOR_STD] * ncomp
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

    def restart_mean(rng):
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
    platform: str | None = "paper-xy",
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
        :data:`CMAES_EVALUATIONS` (the paper's EP budget) for CMA-ES.
    n_parents, n_offspring
        EP's ``omega_p`` and ``l`` (paper: 100 and 7).
    popsize
        CMA-ES initial population size (pycma's default if ``None``).
    settings
        Further optimiser settings (see :mod:`dualaxis.evolution`).
    callback
        Called with each :class:`~dualaxis.evolution.GenerationRecord`; ``True`` stops.
    platform
        Preset name recorded in the tuned design (``None`` for custom plants).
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
    opt_settings = _optimizer_settings(optimizer, n_parents, n_offspring, popsize, settings)
    # Budgets given as optimiser settings are the same thing as these arguments.
    generations = opt_settings.pop("max_generations", generations)
    evaluations = opt_settings.pop("max_evaluations", evaluations)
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
    t0 = time.perf_counter()
    with np.errstate(all="ignore"):
        res = run(opt, problem, max_generations=generations, callback=callback)
    run_time = time.perf_counter() - t0
    if res.x is None:
        raise DesignError("the optimiser found no candidate with a finite fitness")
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
            "restarts_done": getattr(opt, "restarts_done", None),
            "initial_population": init,
            "warm_start": None
            if warm_start is None
            else [float(v) for v in np.ravel(warm_start)[:6]],
            "fitness": problem.fitness.as_dict(),
        },
        run_time=run_time,
        platform=platform,
    )


# ----------------------------------------------------------------------------- schedules


@dataclass(frozen=True)
class GainSchedule:
    """PID gains tabulated by contour angle, interpolated for any tangent angle.

    Attributes
    ----------
    angles_deg : (n,) increasing angles, degrees
    gains : (n, 6) ``[kp_x, ki_x, kd_x, kp_y, ki_y, kd_y]`` at each angle
    fitness : (n,) tuned fitness at each angle
    spec_met : (n, 2) whether each axis met the specification at each angle
    compensator : (n, P_c) compensator parameters per angle (empty for ``none``)

    Interpolation is linear in angle on the *logarithm* of each gain (the gains are
    searched on a log scale and span decades; linear interpolation of the logarithm keeps
    them positive). Angles outside the table take the nearest end's gains.
    """

    angles_deg: np.ndarray
    gains: np.ndarray
    fitness: np.ndarray
    spec_met: np.ndarray
    compensator: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        a = np.asarray(self.angles_deg, float)
        g = np.asarray(self.gains, float)
        if a.ndim != 1 or a.size < 1 or g.shape != (a.size, 6):
            raise DesignError("a gain schedule needs n angles and an (n, 6) gain table")
        if np.any(np.diff(a) <= 0):
            raise DesignError("gain schedule angles must increase strictly")
        if not np.all(np.isfinite(g)) or np.any(g <= 0):
            raise DesignError("gain schedule gains must be positive and finite")

    def gains_at(self, theta) -> np.ndarray:
        """Gains at tangent angle(s) ``theta`` (rad): shape ``theta.shape + (6,)``."""
        deg = np.degrees(np.asarray(theta, float))
        a = np.asarray(self.angles_deg, float)
        logg = np.log(np.asarray(self.gains, float))
        out = np.stack([np.interp(deg, a, logg[:, j]) for j in range(6)], axis=-1)
        return np.exp(out)

    def to_dict(self) -> dict:
        return {
            "angles_deg": np.asarray(self.angles_deg).tolist(),
            "gain_names": ["kp_x", "ki_x", "kd_x", "kp_y", "ki_y", "kd_y"],
            "gains": np.asarray(self.gains).tolist(),
            "fitness": [finite_or_none(v) for v in self.fitness],
            "spec_met": np.asarray(self.spec_met, bool).tolist(),
            "compensator": np.asarray(self.compensator).tolist(),
            "interpolation": "linear in angle of log(gain); clamped outside the table",
            "meta": self.meta,
        }

    def to_json(self, path) -> None:
        atomic_write_text(path, dumps(self.to_dict()))

    @staticmethod
    def from_json(path) -> GainSchedule:
        try:
            d = json.loads(FilePath(path).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise DesignError(f"cannot read gain schedule {path}: {exc}") from None
        try:
            comp = np.asarray(d.get("compensator", []), float)
            return GainSchedule(
                angles_deg=np.asarray(d["angles_deg"], float),
                gains=np.asarray(d["gains"], float),
                fitness=np.asarray([np.nan if v is None else v for v in d["fitness"]], float),
                spec_met=np.asarray(d["spec_met"], bool),
                compensator=comp if comp.size else np.zeros((0, 0)),
                meta=d.get("meta", {}),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise DesignError(f"gain schedule {path} is malformed: {exc}") from None

    def to_csv(self, path) -> None:
        lines = ["angle_deg,kp_x,ki_x,kd_x,kp_y,ki_y,kd_y,fitness,spec_met_x,spec_met_y"]
        for a, g, f, m in zip(
            self.angles_deg, self.gains, self.fitness, self.spec_met, strict=True
        ):
            lines.append(
                ",".join(
                    [
                        f"{a:g}",
                        *(f"{v:.6e}" for v in g),
                        f"{f:.6g}",
                        str(bool(m[0])),
                        str(bool(m[1])),
                    ]
                )
            )
        atomic_write_text(path, "\n".join(lines) + "\n")


def _tune_one(job: dict) -> dict:
    """Worker: tune one angle and return a light, picklable summary."""
    problem = TuningProblem.paper(
        job["angle_deg"],
        job["compensator"],
        platform=job["platform"],
        sample_time=job["sample_time"],
        duration=job["duration"],
        form=job["form"],
        fitness=job["fitness"],
    )
    r = tune(
        problem,
        optimizer=job["optimizer"],
        seed=job["seed"],
        generations=job["generations"],
        evaluations=job["evaluations"],
        n_parents=job["n_parents"],
        n_offspring=job["n_offspring"],
        popsize=job["popsize"],
        platform=job["platform"],
    )
    return {"angle_deg": job["angle_deg"], "result": r.to_dict(), "params": r.params}


def parse_angles(spec: str) -> np.ndarray:
    """``"-90:90:15"`` (start:stop:step, inclusive) or ``"0,15,30"`` -> angles in degrees."""
    try:
        if ":" in spec:
            a, b, c = (float(v) for v in spec.split(":"))
            if c <= 0 or b < a:
                raise ValueError
            n = math.floor((b - a) / c + 1e-9) + 1
            out = a + c * np.arange(n)
        else:
            out = np.array([float(v) for v in spec.split(",")])
    except ValueError:
        raise DesignError(
            f"angles {spec!r} must be start:stop:step (e.g. -90:90:15) or a comma list"
        ) from None
    if out.size == 0 or not np.all(np.isfinite(out)) or np.any(np.abs(out) > 180):
        raise DesignError(f"angles {spec!r} must be finite degrees within ±180")
    if np.any(np.diff(np.sort(out)) == 0):
        raise DesignError(f"angles {spec!r} repeat an angle")
    return np.sort(out)


def tune_schedule(
    angles_deg: Sequence[float],
    *,
    compensator: str = "none",
    optimizer: str = "cmaes",
    seed: int = 0,
    generations: int | None = None,
    evaluations: int | None = None,
    n_parents: int | None = None,
    n_offspring: int | None = None,
    popsize: int | None = None,
    platform: str = "paper-xy",
    sample_time: float = 1e-3,
    duration: float = 3.0,
    form: str = "parallel",
    fitness: Fitness | None = None,
    workers: int = 1,
    progress: Callable[[float, dict], None] | None = None,
) -> tuple[GainSchedule, list[dict]]:
    """Tune every angle (in ``workers`` processes) and return the schedule and the
    per-angle results (``TuneResult.to_dict()`` of each, in angle order).

    Each angle gets its own seed from ``numpy.random.SeedSequence(seed).spawn``, so the
    schedule is repeatable whatever the number of workers.
    """
    angles = np.sort(np.asarray(angles_deg, float))
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise DesignError(f"seed must be a non-negative integer, got {seed!r}")
    for name, v in (("generations", generations), ("evaluations", evaluations)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise DesignError(f"{name} must be a positive integer, got {v!r}")
    for name, v in (("n_parents", n_parents), ("n_offspring", n_offspring), ("popsize", popsize)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise DesignError(f"{name} must be a positive integer, got {v!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise DesignError(f"workers must be a positive integer, got {workers!r}")
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(angles.size)]
    base = {
        "compensator": compensator,
        "optimizer": optimizer,
        "generations": generations,
        "evaluations": evaluations,
        "n_parents": n_parents,
        "n_offspring": n_offspring,
        "popsize": popsize,
        "platform": platform,
        "sample_time": sample_time,
        "duration": duration,
        "form": form,
        "fitness": fitness or Fitness(),
    }
    jobs = [{**base, "angle_deg": float(a), "seed": s} for a, s in zip(angles, seeds, strict=True)]
    # Validate the settings once in this process, so a bad option fails before forking.
    _optimizer_settings(optimizer, n_parents, n_offspring, popsize, None)
    done: dict[float, dict] = {}
    if workers == 1:
        for job in jobs:
            out = _tune_one(job)
            done[out["angle_deg"]] = out
            if progress:
                progress(out["angle_deg"], out["result"])
    else:
        # Each worker runs the compiled kernel on one thread so workers don't oversubscribe.
        env_threads = os.environ.get("NUMBA_NUM_THREADS")
        os.environ["NUMBA_NUM_THREADS"] = "1"
        try:
            # "spawn", not fork: the kernel's OpenMP threads make fork() unsafe.
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
                futures = [pool.submit(_tune_one, j) for j in jobs]
                for fut in as_completed(futures):
                    out = fut.result()
                    done[out["angle_deg"]] = out
                    if progress:
                        progress(out["angle_deg"], out["result"])
        finally:
            if env_threads is None:
                os.environ.pop("NUMBA_NUM_THREADS", None)
            else:
                os.environ["NUMBA_NUM_THREADS"] = env_threads
    results = [done[float(a)]["result"] for a in angles]
    params = np.array([done[float(a)]["params"] for a in angles])
    sched = GainSchedule(
        angles_deg=angles,
        gains=params[:, :6],
        fitness=np.array([r["fitness"]["O_bar"] or 0.0 for r in results]),
        spec_met=np.array([[r["spec"]["x"]["met"], r["spec"]["y"]["met"]] for r in results]),
        compensator=params[:, 6:],
        meta={
            "compensator": compensator,
            "optimizer": optimizer,
            "seed": seed,
            "angle_seeds": seeds,
            "generations": generations,
            "evaluations": evaluations,
            "platform": platform,
            "sample_time": sample_time,
            "duration": duration,
            "form": form,
            "versions": package_versions(),
        },
    )
    return sched, results


__all__ += ["parse_angles"]
