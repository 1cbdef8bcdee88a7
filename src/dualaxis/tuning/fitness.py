"""The paper's fitness (Eqs. 21-23) and the specification, batched over a population.

``O = exp(-(z0 C + z1 Err + z2 Tr + z3 Os [+ z4 E]))`` with the normalised indices

* ``C   = |C_xy| / A^2`` — the paper's cross-covariance of the axis positions, made
  dimensionless by the step size ``A`` (its sign follows the quadrant of the move, so
  the magnitude is what is penalised; with a signed value a negative ``C_xy`` would push
  ``O`` above 1).
* ``Err = sum over axes |e_ss| / (tol |A|)`` — steady-state errors in units of the
  specification's "zero" tolerance (0.1 % of the step), like ``Tr`` and ``Os`` below are
  in units of their limits. (Normalising by the step alone makes a 0.2 % error cost
  less than a millisecond of rise time, and the tuner then ignores the integral gain.)
* ``Tr  = sum over commanded axes t_r / T_r,spec`` (1.2 s). A rise that is never reached
  counts as ``2 t_f`` so that ranking among poor candidates stays meaningful.
* ``Os  = sum over commanded axes OS / OS_spec`` (5 %).
* An axis that the move does not command (X at θ = ±90°, Y at 0°) has no rise time or
  overshoot. With ``uncommanded = "step"`` (default) it is scored on its own step of the
  same amplitude (one extra simulation of that axis's loop) — the paper's Table 1 lists
  tuned X gains at ±90°, so its X loop was scored there too; with ``"hold"`` only its
  deviation (in ``Err``) counts and its gains are left free.
* ``E   = (max|eps| + IAE(eps) / t_f) / (|A| contour_scale)`` — *our* contour-error
  term (``z4 = contour_weight``): the peak and the mean contour error as fractions of the
  step, in units of ``contour_scale``. Eq. 21 has no contour-error term; measured at 15°,
  the paper's fitness alone lets the tuned network *raise* the peak contour error
  (see ``docs/fitness.md``), so the default fitness adds it. ``Fitness.paper()`` is the
  paper-faithful setting (``z4 = 0`` and the Eq. 22 penalty).

Penalty (Eq. 22) ``S = 1 - [(1/3) sum_j w_j Db_j / max(Db_j, eps_s)]^rho`` with
``Db_j = max(0, g_j - 1)`` over the certificate's ``g1, g2, g3`` (``rho = 3``,
``eps_s = 0.01``), and ``O_bar = O S`` (Eq. 23). A candidate whose nominal loops are
unstable or whose simulation diverges gets ``O_bar = 0``.

Eq. 22 is weak: violating one condition costs only ``1 - (1/3)^3 = 3.7 %`` of the
fitness, two cost 30 %, and the tuner happily trades the certificate for performance
(measured: a tuned network with ``g2 = 19``). With ``constraint = "reject"`` (the
default) a candidate that fails the certificate is discarded like one whose nominal loops
are unstable (the paper's step ii, extended), so every tuned design is certified;
``"penalty"`` keeps Eq. 22 alone, as printed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.machine.system import DualAxisSystem
from dualaxis.references.scenarios import StepScenario
from dualaxis.simulation import simulate_metrics
from dualaxis.simulation.metrics import SETTLING_FRACTION, Metrics, PathContour
from dualaxis.stability import certify, nominal_stable
from dualaxis.tuning.screening import command_peaks

__all__ = [
    "Fitness",
    "FitnessResult",
    "Specification",
    "evaluate_fitness",
    "penalty",
    "platform_specification",
    "step_exponent",
]


#: The certificates a fitness can use (see :class:`Fitness`).
CERTIFICATES = ("paper", "loop", "frozen", "lmi", "sector", "local")

#: The certificates that need the LMIs of :func:`~dualaxis.stability.certify` (``lmi=True``).
LMI_CERTIFICATES = ("lmi", "sector", "local")


@dataclass(frozen=True)
class Specification:
    """Time-domain specification of each commanded axis (the paper's Section 4).

    Parameters
    ----------
    rise_time
        Upper bound on the 10-90 % rise time, s (1.2).
    settling_time
        Upper bound on the 2 % settling time, s (2.0).
    overshoot
        Upper bound on the overshoot, % (5).
    steady_state_error
        "Zero" steady-state error, as a fraction of the step amplitude (1e-3: 0.1 %).
        An uncommanded axis must hold its position within this tolerance too.
    steady_state_tolerance
        The same tolerance as an absolute error in the axis unit (m), replacing the
        fraction: a realistic platform's is a few encoder counts
        (:func:`platform_specification`); ``None``: the fraction.
    settling_band
        The least half-width of the settling band, m: the band of an axis is
        ``max(2 % of its target, settling_band)`` (:meth:`band`), so that it lies above a
        quantised axis's dither; a realistic platform's is a few encoder counts
        (:func:`platform_specification`); ``None``: 2 % of the target (the paper's).
    """

    rise_time: float = 1.2
    settling_time: float = 2.0
    overshoot: float = 5.0
    steady_state_error: float = 1e-3
    steady_state_tolerance: float | None = None
    settling_band: float | None = None

    def band(self, targets: tuple[float, float]) -> tuple[float | None, float | None] | None:
        """Half-widths of the settling bands of a move to ``targets`` (m, per axis):
        ``max(2 % of |target|, settling_band)``, ``None`` where the 2 % is the wider (the
        metrics' default, the same bits as without a band); ``None``: 2 % on both."""
        if self.settling_band is None:
            return None
        floor = self.settling_band
        fx, fy = (SETTLING_FRACTION * abs(float(v)) for v in targets)
        return (None if fx >= floor else floor, None if fy >= floor else floor)

    def band_widths(self, targets: tuple[float, float]) -> dict[str, float]:
        """``{"x": m, "y": m}``: the settling half-widths of a move to ``targets`` as
        measured (``max(2 % of |target|, settling_band)``), for reports."""
        floor = 0.0 if self.settling_band is None else self.settling_band
        return {
            a: max(SETTLING_FRACTION * abs(float(v)), floor)
            for a, v in zip("xy", targets, strict=True)
        }

    def describe_band(self) -> str:
        """``"2 % of the step"`` or ``"2 % of the step, at least 5 um"``."""
        text = f"{100 * SETTLING_FRACTION:g} % of the step"
        if self.settling_band is not None:
            text += f", at least {self.settling_band * 1e6:.4g} um"
        return text

    def tolerance(self, amplitude: float) -> float:
        """The steady-state tolerance (axis unit) on a step of ``amplitude``."""
        if self.steady_state_tolerance is not None:
            return self.steady_state_tolerance
        return self.steady_state_error * abs(amplitude)

    def describe_tolerance(self) -> str:
        """``"0.1 % of the step"`` or ``"2 um"``-style text of the tolerance."""
        if self.steady_state_tolerance is not None:
            return f"{self.steady_state_tolerance * 1e6:.4g} um"
        return f"{100 * self.steady_state_error:g} % of the step"

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            if name in ("steady_state_tolerance", "settling_band") and v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, int | float) or not (v > 0):
                raise DesignError(f"specification {name} must be a positive number, got {v!r}")

    def verdicts(self, metrics: Metrics, amplitude: float) -> dict[str, dict[str, np.ndarray]]:
        """Per axis, ``(B,)`` boolean arrays: each criterion and ``met`` (all of them).

        For an uncommanded axis rise time, settling time and overshoot do not apply (they
        pass); its steady-state error is its final deviation."""
        out = {}
        tol = self.tolerance(amplitude)
        for name in ("x", "y"):
            a = getattr(metrics, name)
            cmd = a.commanded
            v = {
                "rise_time": ~cmd | (a.rise_time < self.rise_time),
                "settling_time": ~cmd | (a.settling_time < self.settling_time),
                "overshoot": ~cmd | (a.overshoot < self.overshoot),
                "steady_state_error": a.steady_state_error < tol,
            }
            v["met"] = (
                v["rise_time"] & v["settling_time"] & v["overshoot"] & v["steady_state_error"]
            )
            out[name] = v
        return out


@dataclass(frozen=True)
class Fitness:
    """Weights and penalty settings of Eqs. 21-23.

    Parameters
    ----------
    weights
        ``(z0, z1, z2, z3)`` on ``C_xy``, ``Err``, ``Tr``, ``Os``; the paper's
        ``(1.5, 0.4, 0.2, 0.4)``.
    contour_weight
        ``z4`` on the contour-error term ``E`` (ours, default 1; 0 is paper-faithful).
    contour_scale
        Contour error, as a fraction of the step, that counts as one unit of ``E``
        (1e-3: 1 mm on a 1 m move).
    rho, eps_s, constraint_weights
        Eq. 22's severity exponent (3), tiny constant (0.01) and ``w_c1..3`` (1, 1, 1).
    certificate
        ``"paper"``: the penalty uses ``g1, g2, g3`` (Eq. 22 as printed); ``"loop"``: it
        uses the direct loop-gain certificate in all three slots; ``"frozen"``: the exact
        frozen-heading verdict of the loop as simulated (delay included; not a proof for
        a varying heading); ``"lmi"``: the common quadratic Lyapunov function of that
        loop (a proof for every heading sequence, linear compensators); ``"sector"``: the
        circle criterion with the network's tanh units as they are (the LMI for a linear
        compensator); ``"local"``: that proof, and the candidate's tests never drive a
        command to its limit, so the drive limit holds locally (the unsaturated invariant
        ellipsoid of :mod:`dualaxis.stability.saturation` about the test's run). The last
        four enter the penalty as pass (0) or fail (2) in all three slots.
    uncommanded
        ``"step"`` or ``"hold"``: how an axis the move does not command is scored (see the
        module docstring).
    constraint
        ``"reject"``: candidates failing the certificate are infeasible (discarded by the
        tuner); ``"penalty"``: Eq. 22 alone.
    spec
        The specification whose bounds normalise ``Tr`` and ``Os``.
    """

    weights: tuple[float, float, float, float] = (1.5, 0.4, 0.2, 0.4)
    contour_weight: float = 1.0
    contour_scale: float = 1e-3
    rho: float = 3.0
    eps_s: float = 0.01
    constraint_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    certificate: str = "paper"
    uncommanded: str = "step"
    constraint: str = "reject"
    spec: Specification = field(default_factory=Specification)

    @classmethod
    def paper(cls, **overrides) -> Fitness:
        """The paper's Eqs. 21-23 as printed: no contour term, Eq. 22 penalty only."""
        return cls(**{"contour_weight": 0.0, "constraint": "penalty", **overrides})

    def __post_init__(self) -> None:
        w = tuple(self.weights)
        if len(w) != 4 or not all(math.isfinite(v) and v >= 0 for v in w):
            raise DesignError(f"fitness weights must be four non-negative numbers, got {w!r}")
        for name in ("contour_weight",):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise DesignError(f"fitness {name} must be non-negative, got {v!r}")
        for name in ("contour_scale", "rho", "eps_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise DesignError(f"fitness {name} must be positive, got {v!r}")
        if self.certificate not in CERTIFICATES:
            raise DesignError(
                f"fitness certificate must be one of {', '.join(CERTIFICATES)}, "
                f"got {self.certificate!r}"
            )
        if self.constraint not in ("reject", "penalty"):
            raise DesignError(
                f"fitness constraint must be 'reject' or 'penalty', got {self.constraint!r}"
            )
        if self.uncommanded not in ("step", "hold"):
            raise DesignError(
                f"fitness uncommanded must be 'step' or 'hold', got {self.uncommanded!r}"
            )

    def as_dict(self) -> dict:
        d = asdict(self)
        d["weights"] = list(self.weights)
        d["constraint_weights"] = list(self.constraint_weights)
        return d

    def own_steps(self, scenario: StepScenario) -> dict[str, float]:
        """``{axis: angle_deg}`` of the axes this fitness scores on a step of their own for
        ``scenario``: the axes the move does not command (final target exactly 0, as the
        metrics decide ``commanded``) with ``uncommanded = "step"``, each costing one
        more closed-loop simulation per candidate (X along 0 deg, Y along 90 deg)."""
        if self.uncommanded != "step":
            return {}
        tx, ty = scenario.targets
        return {a: own for a, own, tg in (("x", 0.0, tx), ("y", 90.0, ty)) if tg == 0.0}

    def certified(self, certificate) -> np.ndarray:
        """``(B,)`` bool: the certificate this fitness uses passes (``g1..g3 < 1`` for
        ``"paper"``, ``loop_gain < 1`` for ``"loop"``)."""
        if self.certificate == "paper":
            return np.asarray(certificate.paper_certified, bool)
        if self.certificate == "frozen":
            return np.asarray(certificate.frozen_stable, bool) & np.asarray(
                certificate.nominal_stable, bool
            )
        if self.certificate == "lmi":
            return np.asarray(certificate.lmi_certified, bool)
        if self.certificate == "sector":
            return np.asarray(certificate.sector_certified, bool)
        if self.certificate == "local":
            return np.asarray(certificate.local_certified, bool)
        return np.asarray(certificate.loop_certified, bool)

    def certificate_terms(self, certificate) -> np.ndarray:
        """``(B, 3)`` the terms Eq. 22 penalises: ``g1..g3`` (``"paper"``), the loop gain
        three times (``"loop"``), or 0 / 2 for a passed / failed verdict."""
        if self.certificate == "paper":
            return np.column_stack([certificate.g1, certificate.g2, certificate.g3])
        if self.certificate == "loop":
            return np.repeat(np.asarray(certificate.loop_gain, float)[:, None], 3, axis=1)
        g = np.where(self.certified(certificate), 0.0, 2.0)
        return np.repeat(g[:, None], 3, axis=1)


def penalty(
    g: np.ndarray, rho: float = 3.0, eps_s: float = 0.01, weights=(1.0, 1.0, 1.0)
) -> np.ndarray:
    """Eq. 22 for ``g`` of shape ``(B, 3)``: 1 where every ``g_j <= 1``, down to
    ``1 - (sum w_j / 3)^rho`` when every condition is violated by more than ``eps_s``."""
    g = np.asarray(g, dtype=float)
    db = np.maximum(0.0, np.where(np.isnan(g), np.inf, g) - 1.0)
    with np.errstate(invalid="ignore"):
        ratio = np.where(np.isinf(db), 1.0, db / np.maximum(db, eps_s))
    return 1.0 - (np.sum(np.asarray(weights) * ratio, axis=-1) / 3.0) ** rho


@dataclass(frozen=True)
class FitnessResult:
    """Fitness of a population; arrays are ``(B,)``.

    Attributes
    ----------
    objective : ``O`` (Eq. 21)
    penalty : ``S`` (Eq. 22)
    fitness : ``O_bar = O S`` (Eq. 23), 0 for unstable or diverging candidates
    indices : the normalised ``C``, ``Err``, ``Tr``, ``Os``, ``E``
    metrics : the step metrics
    certificate : the stability certificate
    verdicts : the specification verdicts per axis
    path : with a contour objective, the path figures of each of its runs
        (``{label: PathContour}``), else ``None``
    robust : with a robust problem, the robust evaluation, else ``None``
    """

    objective: np.ndarray
    penalty: np.ndarray
    fitness: np.ndarray
    indices: dict[str, np.ndarray]
    metrics: Metrics
    certificate: object
    verdicts: dict[str, dict[str, np.ndarray]]
    path: dict[str, PathContour] | None = None
    #: With a robust problem, its :class:`~dualaxis.tuning.robust_objective.RobustEvaluation`.
    robust: Any = None


def evaluate_fitness(
    system: DualAxisSystem,
    params: np.ndarray,
    scenario: StepScenario,
    fitness: Fitness | None = None,
    *,
    engine: str = "auto",
    certificate: bool = True,
    nominal: np.ndarray | None = None,
) -> FitnessResult:
    """Simulate, measure, certify and score a population on a step scenario.

    Parameters
    ----------
    system
        The loop structure.
    params
        ``(B, P)`` population.
    scenario
        The step move (the paper scores each candidate on a step along the line at θ).
    fitness
        Weights and penalty settings (paper defaults).
    engine
        Simulation engine (see :func:`dualaxis.simulation.simulate_metrics`).
    certificate
        Compute the certificate (``g1..g3`` for the penalty). ``False`` is the tuner's fast
        path when the penalty is known to be 1 — no compensator, or candidates already
        screened by the certificate (``constraint = "reject"``): only nominal stability is
        checked, ``S = 1`` and ``FitnessResult.certificate`` is ``None``.
    nominal
        With ``certificate=False``: the ``(B,)`` nominal stability of ``params`` if the
        caller already has it (the tuner's ``feasible()`` computed it), so that it is not
        computed again; ``None`` computes it.
    """

    fit = fitness or Fitness()
    if not isinstance(scenario, StepScenario):
        raise DesignError("the fitness is defined on a step scenario")
    p = system.check_params(params)
    with np.errstate(all="ignore"):
        return _evaluate(system, p, scenario, fit, engine, certificate, nominal)


def _evaluate(system, p, scenario, fit, engine, with_certificate, nominal) -> FitnessResult:

    if with_certificate:
        local = fit.certificate == "local"
        cert = certify(
            system, p, scenario.theta, margins=False, lmi=fit.certificate in LMI_CERTIFICATES,
            peaks=command_peaks(system, p, [scenario]) if local else None,
        )  # fmt: skip
        stable = np.asarray(cert.nominal_stable, bool)
    else:
        cert = None
        if nominal is not None and np.shape(nominal) == (p.shape[0],):
            stable = np.asarray(nominal, bool)
        else:
            stable = np.all(nominal_stable(system, p), axis=1)
    band = fit.spec.band(scenario.targets)
    m = simulate_metrics(system, p, scenario, engine=engine, band=band)
    own = {
        name: getattr(
            simulate_metrics(
                system, p, StepScenario(angle, scenario.amplitude, scenario.duration), engine=engine
            ),
            name,
        )
        for name, angle in fit.own_steps(scenario).items()
        if not np.all(getattr(m, name).commanded)
    }
    expo, indices = step_exponent(m, scenario, fit, own)
    with np.errstate(over="ignore", invalid="ignore"):
        objective = np.exp(-expo)
    if cert is None:
        s = np.ones(p.shape[0])
    else:
        s = penalty(fit.certificate_terms(cert), fit.rho, fit.eps_s, fit.constraint_weights)
    ok = stable & np.isfinite(objective)
    objective = np.where(ok, objective, 0.0)
    return FitnessResult(
        objective=objective,
        penalty=s,
        fitness=np.where(ok, objective * s, 0.0),
        indices=indices,
        metrics=m,
        certificate=cert,
        verdicts=fit.spec.verdicts(m, scenario.amplitude),
    )


def platform_specification(
    spec: Specification, system, counts: float | None, band_counts: float | None = None
) -> Specification:
    """``spec`` with its steady-state tolerance set to ``counts`` encoder counts of
    ``system``'s coarser encoder (m) and its settling band's least half-width to
    ``band_counts`` of them; each left as it is when ``None`` or when the drives have no
    encoder (an ideal sensor: the fractions of the step stay)."""
    res = [d.encoder_resolution for d in (system.drive_x, system.drive_y)]
    res = [r for r in res if r]
    if not res:
        return spec
    if counts is not None:
        spec = replace(spec, steady_state_tolerance=float(counts) * max(res))
    if band_counts is not None:
        spec = replace(spec, settling_band=float(band_counts) * max(res))
    return spec


def step_exponent(
    m: Metrics, scenario: StepScenario, fit: Fitness, own: dict[str, Any]
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The exponent ``z0 C + z1 Err + z2 Tr + z3 Os + z4 E`` of Eq. 21 (``(B,)``) and its
    indices, from the step metrics ``m``; ``own`` holds the axis metrics of each
    uncommanded axis's own step (:meth:`Fitness.own_steps`; an axis left out is scored
    on its deviation alone)."""
    a = abs(scenario.amplitude)
    tf = scenario.duration
    c = np.abs(m.cross_covariance) / a**2
    tol = fit.spec.tolerance(a)
    err = (m.x.steady_state_error + m.y.steady_state_error) / tol
    tr = np.zeros(m.batch_size)
    os_ = np.zeros(m.batch_size)
    for name in ("x", "y"):
        ax = getattr(m, name)
        if not np.all(ax.commanded):
            if name not in own:  # "hold": only its deviation (in Err) counts
                continue
            ax = own[name]
            err = err + ax.steady_state_error / tol
        rise = np.where(np.isfinite(ax.rise_time), ax.rise_time, 2.0 * tf)
        tr = tr + rise / fit.spec.rise_time
        os_ = os_ + ax.overshoot / fit.spec.overshoot
    e = (m.contour["max"] + m.contour["iae"] / tf) / (a * fit.contour_scale)
    z0, z1, z2, z3 = fit.weights
    expo = z0 * c + z1 * err + z2 * tr + z3 * os_ + fit.contour_weight * e
    return expo, {"C": c, "Err": err, "Tr": tr, "Os": os_, "E": e}
