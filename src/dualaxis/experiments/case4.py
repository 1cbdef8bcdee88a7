"""Case 4: the watch cambered-surface polisher (Section 4.4, Figs. 12-13).

* Kinematics (:mod:`dualaxis.polisher`): the printed equations, their reduction to an X
  command ``X = 97 - 30 sin(2 theta_phi)`` mm, and their inconsistencies.
* The printed characteristic polynomials against the closed loops of the printed plants
  and gains (:func:`check_polynomials`).
* Which PID form makes the printed fixed gains meet the stated specification (rise
  < 1.5 s, overshoot < 5 %, zero steady-state error), at the drive's sample time and
  near-continuously (:func:`check_forms`).
* Cross-coupling compensators on top of the fixed gains, in the form that meets the
  specification: none, the printed PID compensator, a PID compensator tuned by us and a
  neural compensator tuned by us, both with the same fitness and budget
  (:func:`tune_compensator`). Compared on the polishing path (Fig. 12) and on line moves
  at angles theta = -90..90 deg in the phi-X plane (Fig. 13).

Units: phi (x slot) in rad, X (y slot) in m; the phi-X "contour error" therefore mixes
rad and m, as the paper's does. We report it times 1e6 ("µ-units": µrad along phi,
µm along X).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from .. import polisher
from ..compensators import NeuralCompensator, NoCompensator, PIDCompensator
from ..controllers import FORMS, PIDStructure
from ..evolution import Bounds
from ..fitness import evaluate_fitness
from ..io.jsonio import to_jsonable
from ..kernel import run, run_metrics
from ..metrics import contour_stats
from ..plants import platform_preset
from ..scenarios import StepScenario
from ..stability import certify
from ..system import DualAxisSystem
from .case1 import characteristic_polynomials
from .common import (
    CaseResult,
    Claim,
    FigureItem,
    Progress,
    Settings,
    Table,
    _no_progress,
    fmt,
    seeds_for,
    tune_with_progress,
)
from .paper import CASE4_CHAR_POLY, CASE4_GAINS, CASE4_PID_COMPENSATOR, SPEC_POLISHER

__all__ = [
    "check_forms",
    "check_polynomials",
    "fixed_gain_bounds",
    "polisher_gains",
    "polisher_system",
    "run_case4",
    "tune_compensator",
]

_COMP_LABELS = {
    "none": "no compensator",
    "pid_printed": "PID compensator, printed gains",
    "pid_step": "PID compensator, tuned on the step (paper's fitness)",
    "neural_step": "neural compensator, tuned on the step (paper's fitness)",
    "pid_path": "PID compensator, tuned on the path contour error",
    "neural_path": "neural compensator, tuned on the path contour error",
}


def polisher_gains() -> np.ndarray:
    """The printed fixed gains as a parameter vector ``[kp, ki, kd]`` phi, then X."""
    return np.array([*CASE4_GAINS["phi"], *CASE4_GAINS["x"]], float)


def polisher_system(form: str, sample_time: float, compensator=None) -> DualAxisSystem:
    """The ``watch-polisher`` preset (phi in the x slot) with both axes in ``form``."""
    pphi, px = platform_preset("watch-polisher")
    s = PIDStructure(form=form)
    return DualAxisSystem(pphi, px, sample_time, s, s, compensator or NoCompensator())


def check_polynomials() -> list[dict]:
    """The printed Delta_phi, Delta_x coefficients against the closed loop of the printed
    plant and gains (``den_p s + num_p (kd s^2 + kp s + ki)``), with the roots."""
    g = polisher_gains()
    ours = characteristic_polynomials(g[None, :], platform="watch-polisher")
    rows = []
    for axis, o in zip(("phi", "x"), ours, strict=True):
        a, k = CASE4_CHAR_POLY[axis]
        kp, ki, kd = CASE4_GAINS[axis]
        printed = [1.0, a + k * kd, k * kp, k * ki]
        rows.append(
            {
                "axis": axis,
                "printed": printed,
                "ours": o["coefficients"],
                "max_rel_diff": float(
                    np.max(np.abs(np.subtract(printed, o["coefficients"])) / np.abs(printed))
                ),
                "roots": o["roots"],
            }
        )
    return rows


def check_forms(settings: Settings) -> list[dict]:
    """Step metrics of the fixed gains in every PID form, unit step on each axis, at the
    drive's sample time and at ``fine_sample_time``; verdicts against the Case 4 spec."""
    rows = []
    g = polisher_gains()
    sc = StepScenario(45.0, math.sqrt(2.0), max(2.0, settings.case4_duration))  # targets (1, 1)
    for h in (settings.sample_time, settings.fine_sample_time):
        for form in FORMS:
            m = run_metrics(polisher_system(form, h), g, sc)
            v = SPEC_POLISHER.verdicts(m, 1.0)
            for ax, name in (("x", "phi"), ("y", "X")):
                a = getattr(m, ax)
                rows.append(
                    {
                        "sample_time": h,
                        "form": form,
                        "axis": name,
                        "rise_time": float(a.rise_time[0]),
                        "settling_time": float(a.settling_time[0]),
                        "overshoot": float(a.overshoot[0]),
                        "steady_state_error": float(a.steady_state_error[0]),
                        "met": bool(v[ax]["met"][0]),
                    }
                )
    return rows


def _forms_met(rows, h) -> list[str]:
    out = []
    for form in FORMS:
        sub = [r for r in rows if r["form"] == form and r["sample_time"] == h]
        if sub and all(r["met"] for r in sub):
            out.append(form)
    return out


def fixed_gain_bounds(system: DualAxisSystem, gains: np.ndarray, rel: float = 1e-9) -> Bounds:
    """The default search box of ``system`` with the six PID gains pinned to ``gains``
    (a box of relative width ``rel``), so that only the compensator is searched."""
    from ..tuning import default_bounds

    b = default_bounds(system)
    lo, hi = b.lower.copy(), b.upper.copy()
    g = np.asarray(gains, float)
    lo[:6], hi[:6] = g * (1 - rel), g * (1 + rel)
    return Bounds(lo, hi, b.scale, names=b.names)


def case4_fitness(settings: Settings):
    """The tuning fitness of Case 4: ``settings.fitness`` with the Case 4 specification
    and the direct loop-gain certificate. The paper's g1-g3 cannot certify a PID
    compensator with integral action (its gain from eps is unbounded: g1 = g2 = g3 = inf),
    so with them every PID compensator, the printed one included, would score 0."""
    return replace(settings.fitness, spec=SPEC_POLISHER, certificate="loop")


def tune_compensator(
    settings: Settings,
    system: DualAxisSystem,
    seed: int,
    progress: Progress = _no_progress,
    label: str = "",
):
    """EP on the compensator parameters alone, the printed PID gains fixed, on a step of
    ``case4_amplitude`` at ``case4_tune_angle``; the paper's fitness with the Case 4
    specification normalising rise time and overshoot. Returns a ``TuneResult``."""
    from ..tuning import TuningProblem

    problem = TuningProblem(
        system=system,
        scenario=StepScenario(
            settings.case4_tune_angle, settings.case4_amplitude, settings.case4_duration
        ),
        bounds=fixed_gain_bounds(system, polisher_gains()),
        fitness=case4_fitness(settings),
    )
    return tune_with_progress(
        problem,
        settings,
        task=f"Case 4: tuning the {label or system.compensator.kind} compensator",
        seed=seed,
        generations=settings.case4_generations,
        parents=settings.case4_parents,
        offspring=settings.case4_offspring,
        progress=progress,
        platform="watch-polisher",
    )


def _opt_dict(res) -> dict:
    h = res.history
    return {
        "x": None if res.x is None else np.asarray(res.x).tolist(),
        "objective": res.fitness,
        "generations": res.generation,
        "evaluations": res.evaluations,
        "discarded": res.discarded,
        "stop_reason": res.stop_reason,
        "best": np.asarray(h.best).tolist(),
    }


def path_objective(system: DualAxisSystem, reference, scale: float = 1e-6):
    """Objective (higher is better) of a compensator on a trajectory: minus the Eq. 1
    contour error's maximum plus RMS, in units of ``scale`` (the metrics-only kernel)."""
    targets = (float(reference.x[-1]), float(reference.y[-1]))

    def evaluate(x: np.ndarray) -> np.ndarray:
        m = run_metrics(system, x, reference, targets)
        return -(m.contour["max"] + m.contour["rms"]) / scale

    return evaluate


def tune_on_path(
    settings: Settings,
    system: DualAxisSystem,
    seed: int,
    progress: Progress = _no_progress,
    label: str = "",
):
    """Our own tuning (not the paper's): the compensator parameters alone, the printed PID
    gains fixed, minimising the Eq. 1 contour error (maximum + RMS) on the polishing path.
    Candidates must be nominally stable and pass the direct loop-gain certificate at the
    path's extreme and median tangent angles (frozen). Same budget as :func:`tune_compensator`; the paper's stop test is
    off (``xi = 0``), so every generation runs. Returns the
    :class:`~dualaxis.evolution.OptimizationResult` (``x``: the full parameter vector)."""
    from ..evolution import make_optimizer
    from ..evolution import run as run_optimizer
    from ..stability import nominal_stable

    ref = polisher.polishing_scenario(rate_deg_s=settings.polish_rate_deg_s).sample(
        system.sample_time
    )
    bounds = fixed_gain_bounds(system, polisher_gains())

    # Frozen-angle certificates at the ends and middle of the path's tangent range: with a
    # varying angle the bound goes through the eps -> d gain, infinite for a PID with
    # integral action, although the loop gain at every frozen angle is finite and small.
    angles = np.unique(
        [float(np.min(ref.theta)), float(np.median(ref.theta)), float(np.max(ref.theta))]
    )

    def feasible(x):
        x = np.atleast_2d(x)
        ok = np.all(nominal_stable(system, x), axis=1)
        for th in angles:
            if np.any(ok):
                with np.errstate(all="ignore"):
                    ok[ok] = np.asarray(certify(system, x[ok], th).loop_certified, bool)
        return ok

    zero = np.clip(np.zeros(bounds.dim), bounds.lower, bounds.upper)
    zero[:6] = polisher_gains()
    total = settings.case4_generations
    task = f"Case 4: tuning the {label or system.compensator.kind} compensator on the path"
    ep = settings.optimizer == "ep"
    if ep:
        rng = np.random.default_rng(seed)
        u0 = np.clip(bounds.to_internal(zero[None, :])[0], 0.0, 1.0)
        u = np.repeat(u0[None, :], settings.case4_parents, axis=0)
        u[1:, 6:] = np.clip(
            u[1:, 6:] + 0.01 * rng.standard_normal((settings.case4_parents - 1, bounds.dim - 6)),
            0,
            1,
        )
        init = np.clip(bounds.to_external(u), bounds.lower, bounds.upper)
        init = init[feasible(init)]
        extra = {
            "n_parents": settings.case4_parents,
            "n_offspring": settings.case4_offspring,
            "initial_population": init,
        }
    else:
        extra = {
            "x0": zero,
            "sigma0": 0.05,
            "popsize": settings.case4_parents * settings.case4_offspring,
        }
    opt = make_optimizer(
        settings.optimizer,
        bounds,
        seed=seed,
        feasible=feasible,
        xi=0.0,
        max_generations=total,
        **extra,
    )
    progress(task, 0, total)
    with np.errstate(all="ignore"):
        return run_optimizer(
            opt,
            path_objective(system, ref),
            max_generations=total,
            callback=lambda rec: progress(task, rec.generation, total),
        )


def run_case4(settings: Settings, progress: Progress = _no_progress) -> CaseResult:
    """Run Case 4."""
    t0 = time.perf_counter()
    h = settings.sample_time
    polys = check_polynomials()
    forms = check_forms(settings)
    met_fine = _forms_met(forms, settings.fine_sample_time)
    met_drive = _forms_met(forms, h)
    form = (met_fine or met_drive or ["i-pd"])[0]

    seeds = seeds_for(
        settings.seed, ["case4_neural", "case4_pid", "case4_neural_path", "case4_pid_path"]
    )
    nn_sys = polisher_system(form, h, NeuralCompensator())
    pid_sys = polisher_system(form, h, PIDCompensator())
    r_nn = tune_compensator(settings, nn_sys, seeds["case4_neural"], progress, "neural")
    r_pid = tune_compensator(settings, pid_sys, seeds["case4_pid"], progress, "PID")
    p_nn = tune_on_path(settings, nn_sys, seeds["case4_neural_path"], progress, "neural")
    p_pid = tune_on_path(settings, pid_sys, seeds["case4_pid_path"], progress, "PID")
    g = polisher_gains()
    designs = {
        "none": (polisher_system(form, h), g),
        "pid_printed": (pid_sys, np.r_[g, CASE4_PID_COMPENSATOR]),
        "pid_step": (pid_sys, r_pid.params),
        "neural_step": (nn_sys, r_nn.params),
        "pid_path": (pid_sys, p_pid.x),
        "neural_path": (nn_sys, p_nn.x),
    }
    progress("Case 4: evaluating", 0, 2)
    path_runs = _path_runs(settings, designs)
    progress("Case 4: evaluating", 1, 2)
    sweep = _angle_sweep(settings, designs)
    progress("Case 4: evaluating", 2, 2)
    fit = _tuning_fitness(settings, designs)
    kin = _kinematics_rows()
    report = polisher.consistency_report()

    out = CaseResult(
        key="case4", title="Case 4 — the watch cambered-surface polisher (Figs. 12-13)"
    )
    out.tables += [
        _table_kinematics(kin),
        _table_polys(polys),
        _table_forms(forms),
        _table_compensators(designs, path_runs, sweep, fit),
        _table_sweep(settings, sweep),
    ]
    out.claims += _claims(
        settings, polys, forms, met_fine, met_drive, path_runs, sweep, fit, report, r_pid.params[6:]
    )
    out.figures += _figures(settings, path_runs, sweep, kin)
    out.text += _text(settings, form, met_fine, met_drive, r_nn, r_pid, report)
    out.data = to_jsonable(
        {
            "form": form,
            "forms": forms,
            "polynomials": polys,
            "kinematics_consistency": report,
            "closed_loop_match": closed_loop_match(),
            "designs": {k: np.asarray(p).tolist() for k, (_, p) in designs.items()},
            "path": {
                k: {m: v[m] for m in ("eq1_max", "eq1_rms", "true_max", "true_rms")}
                for k, v in path_runs.items()
            },
            "angle_sweep": sweep,
            "tuning_fitness": fit,
            "tuning": {
                "neural_step": {k: v for k, v in r_nn.to_dict().items() if k != "versions"},
                "pid_step": {k: v for k, v in r_pid.to_dict().items() if k != "versions"},
                "neural_path": _opt_dict(p_nn),
                "pid_path": _opt_dict(p_pid),
            },
        }
    )
    out.run_time = time.perf_counter() - t0
    return out


def _path_runs(settings, designs) -> dict:
    sc = polisher.polishing_scenario(rate_deg_s=settings.polish_rate_deg_s)
    out = {}
    for k, (system, p) in designs.items():
        r = run(system, p, sc)
        true = sc.path.distance(r.x[0], r.y[0])
        e1 = contour_stats(r.t, r.contour_error[0])
        tr = contour_stats(r.t, true)
        out[k] = {
            "result": r,
            "true": true,
            "eq1_max": float(e1["max"]),
            "eq1_rms": float(e1["rms"]),
            "true_max": float(tr["max"]),
            "true_rms": float(tr["rms"]),
        }
    return out


def _angle_sweep(settings, designs) -> list[dict]:
    rows = []
    for a in settings.case4_angles:
        sc = StepScenario(a, settings.case4_amplitude, settings.case4_duration)
        row = {"angle_deg": a}
        for k, (system, p) in designs.items():
            m = run_metrics(system, p, sc)
            c = certify(system, p, sc.theta)
            row[k] = {
                "max": float(m.contour["max"][0]),
                "rms": float(m.contour["rms"][0]),
                "paper_certified": bool(c.paper_certified[0]),
                "loop_certified": bool(c.loop_certified[0]),
                "coupled_stable": bool(c.coupled_stable[0]),
            }
        rows.append(row)
    return rows


def _tuning_fitness(settings, designs) -> dict:
    sc = StepScenario(settings.case4_tune_angle, settings.case4_amplitude, settings.case4_duration)
    fit = case4_fitness(settings)
    return {
        k: float(evaluate_fitness(s, np.atleast_2d(p), sc, fit).fitness[0])
        for k, (s, p) in designs.items()
    }


def _kinematics_rows() -> list[dict]:
    th = np.radians(np.arange(-15.0, 15.1, 5.0))
    rw = polisher.axis_moves(th)
    mx = polisher.matrix_moves(th)
    xc = polisher.x_command(th)
    return [
        {
            "theta_phi_deg": float(np.degrees(t)),
            "X_move": float(rw["X_move"][i]),
            "Y_move": float(rw["Y_move"][i]),
            "Z_move": float(rw["Z_move"][i]),
            "X_closed_form": float(xc[i]),
            "X_matrix": float(mx["X_move"][i]),
            "Y_matrix": float(mx["Y_move"][i]),
            "Z_matrix": float(mx["Z_move"][i]),
        }
        for i, t in enumerate(th)
    ]


# --------------------------------------------------------------------------- tables


def _table_kinematics(kin) -> Table:
    return Table(
        name="case4_kinematics",
        title="Polisher kinematics (mm) with θr1 = θφ, θr2 = 90°: the printed rewritten equations, "
        "the closed form X = 97 − 30 sin 2θφ, and the printed matrix equation solved for the moves",
        columns=list(kin[0].keys()),
        rows=[list(r.values()) for r in kin],
    )


def _table_polys(polys) -> Table:
    rows = []
    for p in polys:
        rows.append(
            [
                p["axis"],
                *p["printed"][1:],
                *p["ours"][1:],
                p["max_rel_diff"],
                "; ".join(f"{r.real:.4g}{r.imag:+.4g}j" for r in p["roots"]),
            ]
        )
    return Table(
        name="case4_characteristic_polynomials",
        title="Case 4 characteristic polynomials: printed formula vs the closed loop of the printed plant and gains",
        columns=[
            "axis",
            "printed_a2",
            "printed_a1",
            "printed_a0",
            "ours_a2",
            "ours_a1",
            "ours_a0",
            "max_rel_diff",
            "roots_rad_s",
        ],
        rows=rows,
    )


def _table_forms(forms) -> Table:
    return Table(
        name="case4_pid_forms",
        title="Case 4 fixed gains in each PID form: unit step per axis (spec: rise < 1.5 s, overshoot < 5 %, "
        "zero steady-state error)",
        columns=[
            "sample_time_s",
            "form",
            "axis",
            "rise_time_s",
            "settling_time_s",
            "overshoot_pct",
            "ss_error",
            "spec_met",
        ],
        rows=[list(r.values()) for r in forms],
    )


def _table_compensators(designs, path_runs, sweep, fit) -> Table:
    rows = []
    for k, (_, p) in designs.items():
        pr = path_runs[k]
        mx = [r[k]["max"] for r in sweep]
        rows.append(
            [
                _COMP_LABELS[k],
                ", ".join(f"{v:.4g}" for v in p[6:]) or "—",
                pr["eq1_max"] * 1e6,
                pr["true_max"] * 1e6,
                pr["true_rms"] * 1e6,
                float(np.max(mx)) * 1e6,
                float(np.mean(mx)) * 1e6,
                all(r[k]["coupled_stable"] for r in sweep),
                all(r[k]["paper_certified"] or r[k]["loop_certified"] for r in sweep),
                fit[k],
            ]
        )
    return Table(
        name="case4_compensators",
        title="Case 4 compensators on the fixed gains: polishing path and line moves (µ-units: µrad/µm)",
        columns=[
            "compensator",
            "parameters",
            "path_eq1_max",
            "path_true_max",
            "path_true_rms",
            "lines_max_of_max",
            "lines_mean_of_max",
            "coupled_stable_all_angles",
            "certified_all_angles",
            "fitness_at_tuning_step",
        ],
        rows=rows,
    )


def _table_sweep(settings, sweep) -> Table:
    keys = list(_COMP_LABELS)
    return Table(
        name="case4_angle_sweep",
        title=f"Case 4 maximum contour error (µ-units) of a {settings.case4_amplitude:g} step along the line at θ",
        columns=["angle_deg", *(f"{k}_max" for k in keys), *(f"{k}_rms" for k in keys)],
        rows=[
            [r["angle_deg"], *(r[k]["max"] * 1e6 for k in keys), *(r[k]["rms"] * 1e6 for k in keys)]
            for r in sweep
        ],
    )


# --------------------------------------------------------------------------- claims, text


def _claims(
    settings, polys, forms, met_fine, met_drive, path_runs, sweep, fit, report, pid_tuned
) -> list[Claim]:
    claims = [
        Claim(
            id="case4.x_command",
            claim="With the second rotation axis at 90° the polisher kinematics reduce to an X command that "
            "is a function of the working angle θφ (Section 4.4).",
            paper="X_move = −p_X cθr1 cθr2 + p_Y cθr1 sθr2 − p_Z sθr1 − X_roffset − 20 − d2 + X_offset",
            ours={
                "X_move_mm": "97 − 30 sin(2 θφ)",
                "range_mm": report["x_range"],
                "max_deviation_closed_form_mm": report["x_closed_form_max_deviation"],
            },
            verdict="reproduced",
            reason="With θr1 = θφ (the φ axis turning with the working angle) and θr2 = 90° the printed "
            "rewritten equation gives X = 97 − 30 sin 2θφ mm, 112 → 82 mm over −15°…15°.",
        ),
        Claim(
            id="case4.kinematics_consistency",
            claim="The printed matrix equation and its rewritten form are the same kinematics, with the Y and Z "
            "axes fixed while polishing.",
            paper="Y and Z axes fixed; rewritten equations follow from the matrix equation",
            ours={
                "X_matrix_minus_rewritten_at_0_mm": report["x_matrix_minus_rewritten_at_0"],
                "X_relative_difference_max_mm": report["x_relative_matrix_vs_rewritten_max"],
                "Y_span_mm": report["y_span_rewritten"],
                "Z_span_mm": report["z_span_rewritten"],
                "printed_rotation_orthogonality_error": report[
                    "printed_rotation_orthogonality_error"
                ],
            },
            verdict="not reproduced",
            reason=f"Solved from the printed matrix, X differs by {report['x_matrix_minus_rewritten_at_0']:g} mm "
            f"(and its sweep shape by up to {report['x_relative_matrix_vs_rewritten_max']:.3g} mm), the matrix's "
            f"(1,1) entry makes it no rotation, and the rewritten equations move Y by "
            f"{report['y_span_rewritten']:.3g} mm and Z by {report['z_span_rewritten']:.3g} mm over the sweep.",
        ),
    ]
    for p in polys:
        ok = p["max_rel_diff"] < 1e-12
        claims.append(
            Claim(
                id=f"case4.characteristic_polynomial_{p['axis']}",
                claim=f"The {p['axis']} loop's characteristic polynomial is "
                f"s³ + ({CASE4_CHAR_POLY[p['axis']][0]} + {CASE4_CHAR_POLY[p['axis']][1]} kd)s² + "
                f"{CASE4_CHAR_POLY[p['axis']][1]} kp s + {CASE4_CHAR_POLY[p['axis']][1]} ki.",
                paper=p["printed"],
                ours={
                    "coefficients": p["ours"],
                    "roots_rad_s": [[r.real, r.imag] for r in p["roots"]],
                },
                verdict="reproduced" if ok else "not reproduced",
                reason=(
                    "It is exactly the closed loop of the printed plant and PID (any 2-DOF form); "
                    "with the printed gains its roots are "
                    + ", ".join(f"{r.real:.4g}{r.imag:+.3g}j" for r in p["roots"])
                    + " rad/s."
                )
                if ok
                else f"It differs from the closed loop by {p['max_rel_diff']:.3g} (relative).",
            )
        )
    fine = settings.fine_sample_time
    per = {
        f: {
            r["axis"]: {k: r[k] for k in ("rise_time", "overshoot", "steady_state_error", "met")}
            for r in forms
            if r["form"] == f and r["sample_time"] == fine
        }
        for f in FORMS
    }
    claims.append(
        Claim(
            id="case4.gains_spec",
            claim="The fixed gains meet rise time < 1.5 s, overshoot < 5 % and zero steady-state error (Case 4).",
            paper={
                "phi": CASE4_GAINS["phi"],
                "x": CASE4_GAINS["x"],
                "spec": {"rise_time": 1.5, "overshoot": 5.0},
            },
            ours={
                "forms_met_near_continuous": met_fine,
                "forms_met_at_drive_rate": met_drive,
                f"metrics_at_h={fine:g}s": per,
            },
            verdict="reproduced" if met_fine else "not reproduced",
            reason=(
                f"They do in the {', '.join(met_fine)} form only "
                + "(overshoot: "
                + ", ".join(f"{f} {fmt(per[f]['phi']['overshoot'])} %" for f in FORMS)
                + ")."
                if met_fine
                else "In no PID form (overshoot: "
                + ", ".join(f"{f} {fmt(per[f]['phi']['overshoot'])} %" for f in FORMS)
                + ")."
            ),
        )
    )
    mean_max = {k: float(np.mean([r[k]["max"] for r in sweep])) for k in _COMP_LABELS}
    # Eq. 1 on the path: the true distance is dominated by the overshoot past the path's end
    # point, along the tangent, which no compensator acting on eps can see.
    path_max = {k: path_runs[k]["eq1_max"] for k in _COMP_LABELS}
    true_max = {k: path_runs[k]["true_max"] for k in _COMP_LABELS}
    none = path_max["none"]
    best_pid = min(path_max["pid_printed"], path_max["pid_path"])
    # The verdict compares the best neural design we could tune with the PID compensators:
    # better means at least 10 % less path contour error than either, and not worse on lines.
    better_path = path_max["neural_path"] <= 0.9 * best_pid
    better_lines = mean_max["neural_path"] <= mean_max["pid_printed"] * 1.0 + 1e-12
    step_effect = abs(path_max["neural_step"] - none) / none if none > 0 else 0.0
    claims.append(
        Claim(
            id="case4.neural_vs_pid",
            claim="The neural compensator gives smaller contour errors than the PID compensator "
            "(Figs. 12-13, 'excellence of the ANN decoupling compensation').",
            paper="ANN better than the PID compensator",
            ours={
                "path_eq1_max": {k: v * 1e6 for k, v in path_max.items()},
                "path_true_max": {k: v * 1e6 for k, v in true_max.items()},
                "lines_mean_of_max": {k: v * 1e6 for k, v in mean_max.items()},
                "units": "µrad/µm (phi-X plane, SI ×1e6)",
            },
            verdict="reproduced" if better_path and better_lines else "not reproduced",
            reason=(
                f"Tuned with the paper's step fitness neither compensator changes the path's maximum Eq. 1 contour error "
                f"by more than {100 * step_effect:.2g} % (the fixed gains give both axes the same "
                f"closed loop, so a line move has almost no contour error to remove); tuned on the path "
                f"itself the neural design reaches {fmt(path_max['neural_path'] * 1e6)} against "
                f"{fmt(path_max['pid_path'] * 1e6)} (PID, tuned the same way), "
                f"{fmt(path_max['pid_printed'] * 1e6)} (printed PID) and {fmt(none * 1e6)} (none)."
            ),
        )
    )
    claims.append(
        Claim(
            id="case4.pid_compensator_gains",
            claim="The EA (1000 generations, same fitness) gives the PID compensator k_dc = 0.00214, "
            "k_pc = 0.06293, k_ic = 0.0001.",
            paper=dict(zip(("kp_c", "ki_c", "kd_c"), CASE4_PID_COMPENSATOR, strict=True)),
            ours={
                "fitness_printed": fit["pid_printed"],
                "fitness_tuned": fit["pid_step"],
                "fitness_none": fit["none"],
                "tuned_gains_kp_ki_kd": [float(v) for v in pid_tuned],
                "paper_certificate_of_printed": "g1 = g2 = g3 = inf (integral action)",
            },
            verdict="not reproducible from the printed data",
            reason=f"The step the Case 4 compensators were scored on is not printed; on ours "
            f"({settings.case4_amplitude:g} at {settings.case4_tune_angle:g}°) the printed gains score "
            f"Ō = {fmt(fit['pid_printed'])}, ours {fmt(fit['pid_step'])}, no compensator {fmt(fit['none'])}; "
            "and with integral action the paper's g1-g3 are infinite, so Eq. 22 would score any such "
            "compensator 0.",
        )
    )
    return claims


def closed_loop_match() -> dict[str, float]:
    """Relative differences between the phi and X closed loops with the printed gains:
    ``char`` (characteristic polynomials) and, per PID form, the setpoint numerators."""
    (pp, ip, dp), (px, ix, dx) = CASE4_GAINS["phi"], CASE4_GAINS["x"]
    (_, kphi), (_, kx) = CASE4_CHAR_POLY["phi"], CASE4_CHAR_POLY["x"]
    cp = check_polynomials()
    a, b = np.asarray(cp[0]["ours"]), np.asarray(cp[1]["ours"])
    out = {"char": float(np.max(np.abs(a - b) / np.abs(a)))}
    for form, (wb, wc) in FORMS.items():
        na = kphi * np.array([dp * wc, pp * wb, ip])
        nb = kx * np.array([dx * wc, px * wb, ix])
        nz = np.abs(na) > 0
        out[form] = float(np.max(np.abs(na - nb)[nz] / np.abs(na)[nz]))
    return out


def _text(settings, form, met_fine, met_drive, r_nn, r_pid, report) -> list[str]:
    match = closed_loop_match()
    return [
        "**Kinematics.** With θr2 = 90° and the first rotation axis (φ) turning with the working angle, "
        "θr1 = θφ, the printed rewritten equations give X_move = 97 − 30 sin 2θφ mm: the polishing path in "
        "the φ–X plane runs from (−15°, 112 mm) to (15°, 82 mm). (With θr1 held at 0 the X command would "
        "be constant.) The printed equations are not consistent with each other: the matrix's (1,1) entry "
        "must be cθr1·cθr2 for the matrix to be a rotation; solving the printed matrix equation gives "
        f"X = 138 − 30 sin 2θφ − 16.5 sin θφ ({report['x_matrix_minus_rewritten_at_0']:g} mm off at θφ = 0, "
        f"shape off by up to {report['x_relative_matrix_vs_rewritten_max']:.3g} mm); and the rewritten "
        f"equations also move Y ({report['y_span_rewritten']:.3g} mm) and Z ({report['z_span_rewritten']:.3g} mm), "
        "which the text says are fixed. We use the rewritten X equation, which the paper evaluates with its "
        "settings.",
        f"**PID form.** The fixed gains meet the specification in the {', '.join(met_fine) or 'no'} form "
        f"near-continuously ({settings.fine_sample_time:g} s) and in the {', '.join(met_drive) or 'no'} form at "
        f"{1 / settings.sample_time:g} Hz; the compensators below use the {form} form.",
        f"**Why the compensators have little to do.** The printed gains place both axes' poles at the "
        f"same points (the two characteristic polynomials agree to {match['char']:.1g} relative), and in "
        f"I-PD form the setpoint enters only through ki, so both closed loops are K ki/Δ(s) with K ki equal "
        f"to {match['i-pd']:.1g} relative (parallel form: {match['parallel']:.1g}). Identical axis loops "
        "keep a line move exactly on its line: the uncompensated contour error of a step is near zero, "
        "and only the path's curvature leaves something to remove.",
        f"**Compensators.** The 'step' designs follow the paper: the compensator alone (PID gains pinned) "
        f"tuned on a {settings.case4_amplitude:g} step at {settings.case4_tune_angle:g}° (φ in rad, X in m) "
        "with the paper's fitness and the direct loop-gain certificate, "
        f"{settings.case4_generations} generations of {settings.case4_parents} parents × "
        f"{settings.case4_offspring} offspring (stopped: neural '{r_nn.optimization.stop_reason}', "
        f"PID '{r_pid.optimization.stop_reason}'). The 'path' designs are ours: the same budget "
        "spent on the contour error of the polishing path itself. The path sweeps θφ from −15° to 15° at "
        f"{settings.polish_rate_deg_s:g} °/s, both axes measured from the first point (the loop starts at "
        "rest there).",
    ]


def _figures(settings, path_runs, sweep, kin) -> list[FigureItem]:
    from .plotting import new_figure

    figs = []
    fig, axes = new_figure(1, 2, size=(11, 4))
    th = np.linspace(-15, 15, 121)
    mv = polisher.axis_moves(np.radians(th))
    mm = polisher.matrix_moves(np.radians(th))
    ax = axes[0][0]
    ax.plot(th, mv["X_move"], label="X (rewritten equations)")
    ax.plot(
        th,
        mm["X_move"] - (mm["X_move"][60] - mv["X_move"][60]),
        "--",
        label="X (matrix equation, shifted to agree at 0°)",
    )
    ax.set_xlabel("working angle θφ (deg)")
    ax.set_ylabel("X command (mm)")
    ax.set_title("(a) X command")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    ax = axes[0][1]
    ax.plot(th, mv["Y_move"] - mv["Y_move"][60], label="Y − Y(0)")
    ax.plot(th, mv["Z_move"] - mv["Z_move"][60], label="Z − Z(0)")
    ax.set_xlabel("working angle θφ (deg)")
    ax.set_ylabel("displacement (mm)")
    ax.set_title("(b) Y and Z moves the rewritten equations imply")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    figs.append(
        FigureItem(
            "case4_kinematics",
            "Polisher kinematics: the polishing path's X command, and the "
            "Y, Z moves the printed equations imply",
            fig,
        )
    )

    fig, axes = new_figure(1, 2, size=(11, 4.2))
    ref = path_runs["none"]["result"].reference
    curves = (("neural_path", "-"), ("pid_path", "-."), ("pid_printed", "--"), ("none", ":"))
    ax = axes[0][0]
    ax.plot(np.degrees(ref.x), ref.y * 1e3, "k-", lw=3, alpha=0.3, label="desired")
    for k, style in curves:
        r = path_runs[k]["result"]
        ax.plot(np.degrees(r.x[0]), r.y[0] * 1e3, style, lw=1, label=_COMP_LABELS[k])
    ax.set_xlabel("φ − φ₀ (deg)")
    ax.set_ylabel("X − X₀ (mm)")
    ax.set_title("(a) whole path")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    # The deviations are micrometres on a 30 mm path: enlarge the deviation itself.
    ax = axes[0][1]
    for k, style in curves:
        r = path_runs[k]["result"]
        ax.plot(np.degrees(ref.x), r.contour_error[0] * 1e6, style, lw=1, label=_COMP_LABELS[k])
    ax.set_xlabel("reference φ − φ₀ (deg)")
    ax.set_ylabel("deviation from the path, Eq. 1 (µrad/µm)")
    ax.set_title("(b) local enlargement: deviation normal to the path")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    figs.append(
        FigureItem(
            "case4_fig12_polishing_path",
            "Fig. 12: the polishing path, desired and actual",
            fig,
            "Compare with the paper's Fig. 12.",
        )
    )

    fig, axes = new_figure(1, 2, size=(11, 4))
    ang = [r["angle_deg"] for r in sweep]
    for col, (keys, title) in enumerate(
        (
            (("neural_step", "neural_path", "none"), "(a) neural compensator"),
            (("pid_printed", "pid_step", "pid_path", "none"), "(b) PID compensator"),
        )
    ):
        ax = axes[0][col]
        for k in keys:
            ax.plot(
                ang,
                [r[k]["max"] * 1e6 for r in sweep],
                "o-" if k != "none" else "x:",
                label=_COMP_LABELS[k],
            )
        ax.set_xlabel("line angle θ in the φ–X plane (deg)")
        ax.set_ylabel("max. contour error |ε| (µrad/µm)")
        ax.set_title(title)
        ax.set_xticks(np.arange(-90, 91, 30))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    figs.append(
        FigureItem(
            "case4_fig13_contour_error",
            "Fig. 13: maximum contour error against the line angle θ",
            fig,
            f"Steps of {settings.case4_amplitude:g} (rad/m) along the line at θ. "
            "Compare with the paper's Fig. 13.",
        )
    )

    fig, axes = new_figure(1, 1, size=(7, 4))
    ax = axes[0][0]
    for k, style in (
        ("neural_path", "-"),
        ("pid_path", "-."),
        ("pid_printed", "--"),
        ("neural_step", (0, (1, 3))),
        ("none", ":"),
    ):
        r = path_runs[k]["result"]
        ax.plot(r.t, path_runs[k]["true"] * 1e6, linestyle=style, label=_COMP_LABELS[k])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("true contour error (µrad/µm)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    figs.append(
        FigureItem("case4_path_contour_error", "Contour error along the polishing path", fig)
    )
    return figs
