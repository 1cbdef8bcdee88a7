"""Robust figures: a design judged over an uncertainty set's samples, not one model.

* :func:`reduce_samples` -- the robust objectives over ``M`` samples of a figure: the worst
  case, a percentile (the 90th by default), or mean + k std;
* :func:`loop_stable` -- whether the linear PID axis loops of each machine, with its
  drive's computation delay, are stable (the delay the nominal screen leaves out);
* :func:`monte_carlo` -- a seeded Monte Carlo of one design over its set
  (:meth:`~dualaxis.machine.design.Design.uncertainty_set`), all samples in one kernel
  call (:func:`~dualaxis.simulation.kernel.machines.metrics_on_machines`);
* :func:`sample_bound`, :func:`supported_violation` -- how many samples a claim needs:
  a fixed design that passes ``N`` independent samples violates the specification with
  probability at most ``eps`` at confidence ``1 - beta`` if
  ``N >= ln(1/beta) / ln(1/(1 - eps))`` (FIELD-NOTES Part 2, *Verification by
  sampling*: 135 samples for ``eps = 0.05, beta = 1e-3``).

A sample whose loop is unstable, or whose figure is not finite, counts as worse than any
finite figure (``inf``) in every objective.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.elements.controllers import pid_polynomials
from dualaxis.lti.domains import MIN_DECAY
from dualaxis.machine.design import Design
from dualaxis.machine.system import DualAxisSystem
from dualaxis.machine.uncertainty import FACTOR_NAMES, PlantSamples, UncertaintySet
from dualaxis.references.scenarios import StepScenario
from dualaxis.simulation.kernel.machines import metrics_on_machines

__all__ = [
    "OBJECTIVES",
    "RobustnessResult",
    "loop_stable",
    "loop_stable_machines",
    "monte_carlo",
    "percentile",
    "reduce_samples",
    "sample_bound",
    "supported_violation",
]

#: The robust objectives over samples (see :func:`reduce_samples`).
OBJECTIVES = ("worst", "p90", "mean-std")


def percentile(values: Any, q: float) -> np.ndarray:
    """The ``q``-th percentile along the first axis, numpy's linear interpolation between
    order statistics, with ``inf`` values kept: ``inf`` wherever the interpolation
    touches one (numpy's own gives NaN there)."""
    s = np.sort(np.asarray(values, dtype=float), axis=0)
    pos = q / 100.0 * (s.shape[0] - 1)
    lo, hi = math.floor(pos), math.ceil(pos)
    frac = pos - lo
    a, b = s[lo], s[hi]
    with np.errstate(invalid="ignore"):
        val = a + frac * (b - a)
    return np.where(np.isinf(a) | (np.isinf(b) & (frac > 0)), np.inf, val)


def reduce_samples(values: Any, objective: str = "p90", k: float = 1.0) -> np.ndarray:
    """The robust figure of ``(M, B)`` sample values (lower is better), per candidate.

    ``worst``: the largest; ``p90``: the 90th percentile (numpy's linear interpolation
    between order statistics); ``mean-std``: mean + ``k`` standard deviations
    (population, ``ddof = 0``). A non-finite value counts as ``inf``.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim == 1:
        v = v[:, None]
    if v.ndim != 2 or v.shape[0] < 1:
        raise DesignError(f"sample values must be (M, B) with M >= 1, got shape {v.shape}")
    if not (isinstance(k, int | float) and math.isfinite(k) and k >= 0):
        raise DesignError(f"the mean-std weight k must be a finite number >= 0, got {k!r}")
    v = np.where(np.isfinite(v), v, np.inf)
    if objective == "worst":
        return np.max(v, axis=0)
    if objective == "p90":
        return percentile(v, 90.0)
    if objective == "mean-std":
        with np.errstate(invalid="ignore"):
            out = np.mean(v, axis=0) + k * np.std(v, axis=0)
        return np.where(np.any(np.isinf(v), axis=0), np.inf, out)
    raise DesignError(f"robust objective {objective!r} is not one of {', '.join(OBJECTIVES)}")


def _check_probability(p: Any, what: str) -> float:
    if isinstance(p, bool) or not isinstance(p, int | float) or not 0 < p < 1:
        raise DesignError(f"{what} must be a probability strictly between 0 and 1, got {p!r}")
    return float(p)


def sample_bound(epsilon: float, beta: float) -> int:
    """The fewest samples ``N >= ln(1/beta) / ln(1/(1 - epsilon))`` that a fixed design
    must pass to violate with probability at most ``epsilon`` at confidence ``1 - beta``."""
    e, b = _check_probability(epsilon, "epsilon"), _check_probability(beta, "beta")
    return math.ceil(math.log(1.0 / b) / -math.log1p(-e))


def supported_violation(n: int, beta: float) -> float:
    """The violation probability ``epsilon = 1 - beta^(1/n)`` that ``n`` passed samples
    support at confidence ``1 - beta`` (the bound of :func:`sample_bound` solved for it)."""
    b = _check_probability(beta, "beta")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise DesignError(f"the number of samples must be a positive integer, got {n!r}")
    return -math.expm1(math.log(b) / n)


def _axis_stable(plant_num: np.ndarray, plant_den: np.ndarray, gains, structure, h, delay):
    nc, dc = pid_polynomials(gains, structure, h)
    radius = math.exp(-MIN_DECAY * h)
    out = np.empty(nc.shape[0], dtype=bool)
    shift = np.zeros(int(delay) + 1)
    shift[0] = 1.0  # z^delay
    for i in range(nc.shape[0]):
        # 1 + z^-d P(z) C(z) = 0  <=>  den_P den_C z^d + num_P num_C = 0
        char = np.polyadd(
            np.polymul(np.polymul(plant_den, dc[i]), shift), np.polymul(plant_num, nc[i])
        )
        out[i] = bool(np.all(np.abs(np.roots(np.trim_zeros(char, "f"))) < radius))
    return out


def loop_stable(system: DualAxisSystem, params: Any) -> np.ndarray:
    """``(B, 2)`` bool: whether each candidate's discrete X and Y PID loops (no
    compensator, no friction, no quantisation) are stable with the drives' delays.

    The characteristic polynomial ``den_P den_C z^d + num_P num_C`` of each axis, roots
    decaying at least at :data:`~dualaxis.lti.domains.MIN_DECAY`."""
    gx, gy, _ = system.split(params)
    h = float(system.sample_time)
    cols = []
    for dp, g, st, dr in (
        (system.discrete_x, gx, system.controller_x, system.drive_x),
        (system.discrete_y, gy, system.controller_y, system.drive_y),
    ):
        cols.append(_axis_stable(dp.num_z, dp.den_z, g, st, h, dr.delay))
    return np.column_stack(cols)


def _rows_conv(fixed: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``(B, L + K - 1)``: the product of the polynomial ``fixed`` (``(L,)``) with each
    row of ``rows`` (``(B, K)``), descending powers."""
    out = np.zeros((rows.shape[0], fixed.size + rows.shape[1] - 1))
    for i, c in enumerate(fixed):
        out[:, i : i + rows.shape[1]] += c * rows
    return out


def _char_rows(num_p, den_p, nc, dc, delay: int) -> np.ndarray:
    """``(B, n)`` characteristic polynomials ``den_P den_C z^d + num_P num_C``."""
    den = _rows_conv(np.r_[np.asarray(den_p, float), np.zeros(int(delay))], dc)
    num = _rows_conv(np.asarray(num_p, float), nc)
    out = den.copy()
    out[:, den.shape[1] - num.shape[1] :] += num
    return out


def loop_stable_machines(systems: Any, params: Any) -> np.ndarray:
    """``(M, B)`` bool: :func:`loop_stable` of both axes on each of ``M`` machines of one
    structure, batched: every characteristic polynomial is padded to one degree with
    roots at 0 (which decay at any rate) and its roots are the eigenvalues of one stack
    of companion matrices (what :func:`numpy.roots` computes, one at a time)."""
    machines = list(systems)
    first = machines[0]
    gx, gy, _ = first.split(params)
    h = float(first.sample_time)
    nb = gx.shape[0]
    pid = [
        pid_polynomials(g, st, h) for g, st in ((gx, first.controller_x), (gy, first.controller_y))
    ]
    polys = []
    for s in machines:
        for ax, (nc, dc) in enumerate(pid):
            dp = s.discrete_x if ax == 0 else s.discrete_y
            dr = s.drive_x if ax == 0 else s.drive_y
            polys.append(_char_rows(dp.num_z, dp.den_z, nc, dc, dr.delay))
    width = max(p.shape[1] for p in polys)
    char = np.stack([np.pad(p, ((0, 0), (0, width - p.shape[1]))) for p in polys])
    char = char.reshape(-1, width)  # (M * 2 * B, n + 1)
    lead = char[:, :1]
    n = width - 1
    comp = np.zeros((char.shape[0], n, n))
    with np.errstate(all="ignore"):
        comp[:, 0, :] = -char[:, 1:] / lead
    comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    ok = np.all(np.isfinite(comp), axis=(1, 2)) & (lead[:, 0] != 0)
    radius = math.exp(-MIN_DECAY * h)
    stable = np.zeros(char.shape[0], dtype=bool)
    if np.any(ok):
        eig = np.linalg.eigvals(comp[ok])
        stable[ok] = np.all(np.abs(eig) < radius, axis=1)
    return np.asarray(stable.reshape(len(machines), 2, nb).all(axis=1))


#: The figures of a step Monte Carlo (SI units) and of a path one.
STEP_FIGURES = (
    "contour_max",
    "contour_rms",
    "settling_x",
    "settling_y",
    "overshoot_x",
    "overshoot_y",
)
PATH_FIGURES = ("path_max", "path_rms")


@dataclass(frozen=True)
class RobustnessResult:
    """A design over ``N`` samples of its set.

    Attributes
    ----------
    samples : the machines and their factors
    figures : name -> ``(N,)`` values (m, s, 1); the first is the one ranked
    nominal : name -> the nominal machine's value
    stable : ``(N,)`` bool, the linear loops with the delays stable and the figures finite
    """

    samples: PlantSamples
    figures: dict[str, np.ndarray]
    nominal: dict[str, float]
    stable: np.ndarray

    @property
    def ranked(self) -> str:
        """The figure samples are ranked by (contour or path peak)."""
        return next(iter(self.figures))

    @property
    def fraction_unstable(self) -> float:
        return float(np.mean(~self.stable))

    def worst_index(self) -> int:
        """The worst sample: an unstable one if any (the first), else the ranked figure's
        largest."""
        unstable = np.flatnonzero(~self.stable)
        if unstable.size:
            return int(unstable[0])
        return int(np.argmax(self.figures[self.ranked]))

    def sensitivity(self) -> dict[str, float]:
        """Which parameter hurts most: the Spearman rank correlation of each varied
        factor (:data:`~dualaxis.machine.uncertainty.FACTOR_NAMES`) with the ranked figure
        over the samples (unstable samples ranked last; average ranks for ties); a factor
        that does not vary is left out. Sorted by magnitude, largest first."""

        y = np.where(self.stable, self.figures[self.ranked], np.inf)
        y = np.where(np.isnan(y), np.inf, y)
        ry = _ranks(y)
        out = {}
        for i, name in enumerate(FACTOR_NAMES):
            f = self.samples.factors[:, i]
            if not np.all(np.isfinite(f)) or np.ptp(f) == 0 or np.ptp(ry) == 0:
                continue
            out[name] = float(np.corrcoef(_ranks(f), ry)[0, 1])
        return dict(sorted(out.items(), key=lambda kv: -abs(kv[1])))

    def percentiles(self, qs: tuple[float, ...] = (50.0, 90.0, 99.0)) -> dict[str, dict]:
        """Per figure: the percentiles ``qs`` and the worst (unstable samples as inf)."""
        out = {}
        for name, v in self.figures.items():
            w = np.where(self.stable & np.isfinite(v), v, np.inf)
            out[name] = {f"p{q:g}": float(percentile(w, q)) for q in qs}
            out[name]["worst"] = float(np.max(w))
        return out


def _ranks(v: np.ndarray) -> np.ndarray:
    """Ranks 1..N with ties given their average rank (``inf`` ranks last)."""
    order = np.argsort(v, kind="stable")
    ranks = np.empty(v.size)
    ranks[order] = np.arange(1, v.size + 1)
    for value in np.unique(v):  # average the ranks of ties
        tie = v == value
        if np.count_nonzero(tie) > 1:
            ranks[tie] = ranks[tie].mean()
    return ranks


def _figures(metrics: Any, step: bool) -> dict[str, np.ndarray]:
    if step:
        return {
            "contour_max": metrics.contour["max"],
            "contour_rms": metrics.contour["rms"],
            "settling_x": metrics.x.settling_time,
            "settling_y": metrics.y.settling_time,
            "overshoot_x": metrics.x.overshoot,
            "overshoot_y": metrics.y.overshoot,
        }
    return {"path_max": metrics.path.max_abs, "path_rms": metrics.path.rms}


def monte_carlo(
    design: Design, n: int, seed: int, uncertainty: UncertaintySet | None = None
) -> RobustnessResult:
    """``design`` on ``n`` machines drawn from its set (or ``uncertainty``) from ``seed``.

    Step scenarios give the step figures (:data:`STEP_FIGURES`); a scenario with a path
    (:class:`~dualaxis.references.paths.PathScenario`) the nearest-point contour error to
    it over its window (:data:`PATH_FIGURES`)."""
    u = design.uncertainty_set() if uncertainty is None else uncertainty
    samples = u.sample(design.system, n, seed)
    scenario = design.scenario
    step = isinstance(scenario, StepScenario)
    kwargs: dict[str, Any] = {}
    if isinstance(scenario, StepScenario):
        from dualaxis.tuning.evaluation import design_specification

        kwargs["band"] = design_specification(design).band(scenario.targets)
    else:
        path = getattr(scenario, "path", None)
        if path is None:
            raise DesignError(
                "robustness runs a step scenario or a path scenario; this design's "
                f"scenario ({type(scenario).__name__}) has neither targets nor a path"
            )
        window = getattr(scenario, "window", None)
        kwargs = {
            "path": path,
            "window": window(design.system.sample_time) if callable(window) else None,
        }
    params = design.params_2d
    runs = metrics_on_machines([design.system, *samples.systems], params, scenario, **kwargs)
    per = [_figures(m, step) for m in runs]
    names = list(per[0])
    figures = {k: np.array([float(p[k][0]) for p in per[1:]]) for k in names}
    nominal = {k: float(per[0][k][0]) for k in names}
    stable = np.array([bool(np.all(loop_stable(s, params))) for s in samples.systems])
    stable &= np.isfinite(figures[names[0]])
    return RobustnessResult(samples, figures, nominal, stable)
