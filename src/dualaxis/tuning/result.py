"""The outcome of a tuning run, :class:`TuneResult`, and its JSON form."""

from __future__ import annotations

import platform as _platform
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, cast

import numpy as np

from dualaxis.contour_tests.plans import scenario_of_table
from dualaxis.core.jsonio import finite_or_none
from dualaxis.machine.design import Design
from dualaxis.optim import OptimizationResult
from dualaxis.simulation import simulate
from dualaxis.simulation.metrics import drive_effort
from dualaxis.tuning.evaluation import sample_time_check
from dualaxis.tuning.fitness import FitnessResult
from dualaxis.tuning.problem import TuningProblem

if TYPE_CHECKING:
    from dualaxis.stability import Certificate

__all__ = ["TuneResult", "package_versions"]


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a result depends on (recorded with it)."""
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
    """Outcome of :func:`~dualaxis.tuning.tune`: the best candidate, its full evaluation
    and the run's record.

    Attributes
    ----------
    problem
        What was tuned.
    params
        The best parameter vector, ``(P,)`` in the system's units (PID gains, then the
        compensator's parameters).
    evaluation
        Its full fitness evaluation (metrics, certificate, verdicts).
    optimization
        The optimiser's result (counters, stop reason, history).
    seed
        Seed of the run.
    settings
        The optimiser settings used, as recorded in the JSON.
    run_time
        Wall time of the optimisation, s.
    platform
        Preset name recorded in the tuned design (``None`` for custom plants).
    """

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
        """The tuned design (system, parameters, scenario; with a contour objective, what
        it was tuned on: :meth:`tuned_on`). Tuned on contour tests, its scenario is the
        first test's path test (``[scenario] kind = "path"``), so that ``contour`` and
        ``evaluate`` run the design on what it was tuned on."""
        d = self.problem.design(self.params, self.platform, self.tuned_on())
        obj = self.problem.objective
        if obj is not None and obj.tables:
            d = replace(d, scenario=scenario_of_table(obj.tables[0]))
        if self.problem.robust is not None:  # the [uncertainty] table it was tuned over
            d = replace(d, uncertainty=self.problem.robust.uncertainty)
        return d

    def robust(self) -> dict | None:
        """With a robust problem: the set, ``M``, objective, seeds and the tuned design's
        costs over its training set (nominal, robust, p50, p90, worst, unstable), and the
        outer loop's rounds if it ran; else ``None``."""
        rob = self.problem.robust
        if rob is None:
            return None
        out = {**rob.as_dict(), "run_seed": self.seed}
        if self.evaluation.robust is not None:
            out["figures"] = self.evaluation.robust.summary(0)
        if "outer_loop" in self.settings:
            out["outer_loop"] = self.settings["outer_loop"]
        return out

    def tuned_on(self) -> dict | None:
        """With a contour objective: the objective (tests, settings, figure, aggregate,
        scale) and the tuned design's path figures per run (m, s), JSON/TOML-ready (no
        ``None``); else ``None``."""
        obj = self.problem.objective
        if obj is None:
            return None
        ev = self.evaluation
        out = obj.as_dict()
        figures = ev.path or {}
        out["result"] = {
            "J": float(ev.indices["J"][0]),
            "fitness": float(ev.fitness[0]),
            **{
                label: {k: v for k, v in pc.to_dict(0).items() if v is not None}
                for label, pc in figures.items()
            },
        }
        return out

    @property
    def fitness(self) -> float:
        """Fitness ``O_bar`` of the best candidate (higher is better)."""
        return float(self.evaluation.fitness[0])

    def spec_met(self) -> bool:
        """Whether both axes meet the step specification."""
        v = self.evaluation.verdicts
        return bool(v["x"]["met"][0] and v["y"]["met"][0])

    def certified(self) -> bool:
        """Whether the certificate the fitness uses passes (g1-g3 < 1, or the loop gain)."""
        return bool(self.problem.fitness.certified(self.evaluation.certificate)[0])

    def effort(self) -> dict:
        """What the tuned design asks of the drives on the tuning step, from a
        re-simulation with every stage of the model it was tuned on: peak and RMS command
        (V), time saturated (s), peak velocity (m/s) and acceleration (m/s^2) per axis."""

        system = self.problem.system
        with np.errstate(all="ignore"):
            sim = simulate(system, self.params[None, :], self.problem.scenario)
        eff = drive_effort(sim, system.command_limits())
        return {a: {k: float(v[0]) for k, v in vals.items()} for a, vals in eff.items()}

    def sample_time_check(self, factor: int = 10) -> dict:
        """The tuned design at a ``factor`` times finer sample time
        (:func:`dualaxis.tuning.evaluation.sample_time_check`)."""

        here = float(self.evaluation.metrics.contour["max"][0])
        return sample_time_check(
            self.problem.system, self.params, self.problem.scenario, here, factor=factor
        )

    def to_dict(self) -> dict:
        """The result as strict-JSON-ready data (``results.json``)."""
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
                    "settling_band": self.problem.fitness.spec.band_widths(
                        self.problem.scenario.targets
                    ),
                    "settling_band_least": self.problem.fitness.spec.settling_band,
                },
                "x": {k: bool(v[0]) for k, v in ev.verdicts["x"].items()},
                "y": {k: bool(v[0]) for k, v in ev.verdicts["y"].items()},
                "met": self.spec_met(),
            },
            # FitnessResult types its certificate loosely; tune() always computes one.
            "stability": cast("Certificate", ev.certificate).to_dict(0),
            "certified": self.certified(),
            "effort": self.effort(),
            "sample_time_check": self.sample_time_check(),
            "conditions": {
                "platform": self.platform,
                **self.problem.system.conditions(),
                **(
                    {}
                    if self.problem.objective is None
                    else {"tuned_on_tests": self.problem.objective.settings}
                ),
            },
            **({} if self.problem.objective is None else {"tuned_on": self.tuned_on()}),
            **({} if self.problem.robust is None else {"robust": self.robust()}),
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
