"""Case 2: the neural compensator at theta = 15 deg against Case 1 (the paper's Table 2).

The paper tunes the six PID gains and the network's weights together (population 15,
25 generations) and reports steady-state error and maximum overshoot per axis without and
with the compensator. We compare four designs at the same angle: the printed Table 1
gains (the paper's "without" design, as far as it is printed), the same with the X gains
x1000 (the unit reading of Case 1), our Case 1 design, and our Case 2 design; and we add
the contour error, which is what the compensator is for.
"""

from __future__ import annotations

import time

import numpy as np

from ..fitness import evaluate_fitness
from ..io.jsonio import to_jsonable
from ..kernel import run
from ..scenarios import StepScenario
from .case1 import UNIT_FACTOR, xy_system
from .common import (
    CaseResult,
    Claim,
    FigureItem,
    Progress,
    Settings,
    Table,
    _no_progress,
    close_to,
    fmt,
    seeds_for,
    tune_with_progress,
)
from .paper import TABLE1, TABLE2

__all__ = ["evaluate_designs", "run_case2", "tune_case2"]

#: Table 2's rows: key, label, unit, accessor on a FitnessResult (candidate 0).
_ROWS = (
    ("ss_error_x", "steady-state error, X", "m", lambda r: r.metrics.x.steady_state_error[0]),
    ("ss_error_y", "steady-state error, Y", "m", lambda r: r.metrics.y.steady_state_error[0]),
    ("overshoot_x", "max. overshoot, X", "%", lambda r: r.metrics.x.overshoot[0]),
    ("overshoot_y", "max. overshoot, Y", "%", lambda r: r.metrics.y.overshoot[0]),
    ("rise_x", "rise time, X", "s", lambda r: r.metrics.x.rise_time[0]),
    ("rise_y", "rise time, Y", "s", lambda r: r.metrics.y.rise_time[0]),
    ("settling_x", "2 % settling time, X", "s", lambda r: r.metrics.x.settling_time[0]),
    ("settling_y", "2 % settling time, Y", "s", lambda r: r.metrics.y.settling_time[0]),
    ("contour_max", "max. contour error |ε|", "µm", lambda r: r.metrics.contour["max"][0] * 1e6),
    ("contour_rms", "RMS contour error", "µm", lambda r: r.metrics.contour["rms"][0] * 1e6),
    ("cxy", "|C_xy|", "m²", lambda r: abs(r.metrics.cross_covariance[0])),
    ("fitness", "fitness Ō (Eq. 23)", "–", lambda r: r.fitness[0]),
    (
        "paper_certified",
        "g1, g2, g3 < 1 (Eqs. 15-19)",
        "–",
        lambda r: bool(r.certificate.paper_certified[0]),
    ),
    (
        "loop_certified",
        "direct loop gain < 1",
        "–",
        lambda r: bool(r.certificate.loop_certified[0]),
    ),
)

#: Rows measured from the time series (no limit on the drive command in the paper's model).
_EXTRA_ROWS = (
    ("u_peak_x", "peak drive command |u_x|", "V", None),
    ("u_peak_y", "peak drive command |u_y|", "V", None),
    ("gamma_c", "compensator gain bound γ_c", "V/m", None),
)

_DESIGNS = ("printed", "printed_x1000", "ours_none", "ours_neural", "ours_neural_alt")
_DESIGN_LABELS = {
    "printed": "printed Table 1 (without)",
    "printed_x1000": "printed, X ×1000 (without)",
    "ours_none": "our Case 1 (without)",
    "ours_neural": "our Case 2 (with neural)",
    "ours_neural_alt": "our Case 2, project fitness (with neural)",
}


def tune_case2(
    settings: Settings,
    progress: Progress = _no_progress,
    *,
    fitness=None,
    label="",
    warm_start: np.ndarray | None = None,
):
    """EP on all 16 parameters (six PID gains, ten network weights) at ``case2_angle``,
    with ``fitness`` (default ``settings.fitness``). ``warm_start``: six PID gains (our
    Case 1 design) around which the initial PID gains are drawn, the first parent being
    that design with the network near zero — so the search starts from the
    uncompensated design that Table 2 compares with.

    Returns the :class:`dualaxis.tuning.TuneResult`.
    """
    from ..tuning import TuningProblem

    problem = TuningProblem.paper(
        settings.case2_angle,
        "neural",
        sample_time=settings.sample_time,
        duration=settings.step_duration,
        form=settings.form,
        fitness=settings.fitness if fitness is None else fitness,
    )
    return tune_with_progress(
        problem,
        settings,
        task=f"Case 2: tuning the neural compensator{label}",
        seed=seeds_for(settings.seed, ["case2", "case2_alt"])["case2_alt" if label else "case2"],
        generations=settings.case2_generations,
        parents=settings.case2_parents,
        offspring=settings.case2_offspring,
        progress=progress,
        warm_start=warm_start,
    )


def evaluate_designs(settings: Settings, designs: dict[str, tuple[object, np.ndarray]]) -> dict:
    """Fitness evaluation (metrics, certificate) of named ``(system, params)`` designs on
    the Case 2 step."""
    sc = StepScenario(settings.case2_angle, 1.0, settings.step_duration)
    return {
        k: evaluate_fitness(system, np.atleast_2d(p), sc, settings.fitness)
        for k, (system, p) in designs.items()
    }


def run_case2(
    settings: Settings,
    progress: Progress = _no_progress,
    *,
    case1_gains: np.ndarray,
    tuned=None,
    tuned_alt=None,
) -> CaseResult:
    """Run Case 2. ``case1_gains``: our Case 1 gains at ``case2_angle`` (6,); ``tuned``
    (``tuned_alt``): already computed results of :func:`tune_case2` with
    ``settings.fitness`` (``settings.alt_fitness``)."""
    t0 = time.perf_counter()
    a = settings.case2_angle
    warm = np.asarray(case1_gains, float)
    res2 = tuned if tuned is not None else tune_case2(settings, progress, warm_start=warm)
    if tuned_alt is None and settings.alt_fitness is not None:
        tuned_alt = tune_case2(
            settings,
            progress,
            fitness=settings.alt_fitness,
            label=" (project fitness)",
            warm_start=warm,
        )
    none_sys = xy_system(settings.form, settings.sample_time)
    nn_sys = res2.problem.system
    g_pr = np.asarray(TABLE1[a], float) if a in TABLE1 else None
    designs = {
        "ours_none": (none_sys, np.asarray(case1_gains, float)),
        "ours_neural": (nn_sys, res2.params),
    }
    if tuned_alt is not None:
        designs["ours_neural_alt"] = (tuned_alt.problem.system, tuned_alt.params)
    if g_pr is not None:
        g_sc = g_pr.copy()
        g_sc[:3] *= UNIT_FACTOR
        designs = {
            "printed": (xy_system("parallel", settings.sample_time), g_pr),
            "printed_x1000": (xy_system("parallel", settings.sample_time), g_sc),
            **designs,
        }
    ev = evaluate_designs(settings, designs)
    values = {k: {key: get(r) for key, _, _, get in _ROWS} for k, r in ev.items()}
    sc = StepScenario(a, 1.0, settings.step_duration)
    for k, (system, p) in designs.items():
        sim = run(system, np.atleast_2d(p), sc)
        values[k]["u_peak_x"] = float(np.max(np.abs(sim.u_x)))
        values[k]["u_peak_y"] = float(np.max(np.abs(sim.u_y)))
        c = getattr(system.compensator, "gain_bound", None)
        values[k]["gamma_c"] = float(c(np.atleast_2d(p)[:, 6:])[0]) if p.size > 6 else 0.0

    out = CaseResult(key="case2", title=f"Case 2 — neural compensator at θ = {a:g}° (Table 2)")
    out.tables.append(_table2(values))
    out.tables.append(_table_weights(res2))
    out.claims += _claims(settings, values, res2)
    out.figures += _figures(settings, designs)
    out.text += _text(settings, values, res2)
    out.data = to_jsonable(
        {
            "designs": {k: np.asarray(p, float).tolist() for k, (_, p) in designs.items()},
            "values": values,
            "tuning": {k: v for k, v in res2.to_dict().items() if k not in ("versions",)},
        }
    )
    out.run_time = time.perf_counter() - t0
    return out


def _table2(values: dict) -> Table:
    cols = ["measure", "unit", "paper without", "paper with"] + [
        _DESIGN_LABELS[d] for d in _DESIGNS if d in values
    ]
    rows = []
    for key, label, unit, _ in _ROWS + _EXTRA_ROWS:
        p = TABLE2.get(key, (None, None))
        rows.append([label, unit, p[0], p[1], *(values[d][key] for d in _DESIGNS if d in values)])
    return Table(
        name="case2_table2",
        title="Table 2: performance without / with the neural compensator (1 m step)",
        columns=cols,
        rows=rows,
        note="The paper prints only the first four rows; ours are measured on the same step.",
    )


def _table_weights(res2) -> Table:
    names = res2.problem.system.param_names
    return Table(
        name="case2_parameters",
        title="Our Case 2 design: the 16 tuned parameters",
        columns=["parameter", "value"],
        rows=[[n, float(v)] for n, v in zip(names, res2.params, strict=True)],
        note="W1 rows weigh (ε, Dε); the output is Σ w2_j [ψ(w1_j·v + b) − ψ(b)] (C_c(0) = 0).",
    )


def _claims(settings, values, res2) -> list[Claim]:
    claims = []
    has_printed = "printed" in values
    for key, label, unit, _ in _ROWS[:4]:
        p_without, p_with = TABLE2[key]
        tol = 1e-6 if unit == "m" else 0.01
        if has_printed:
            ours = values["printed"][key]
            ok = close_to(ours, p_without, rel=0.1, abs_tol=tol)
            claims.append(
                Claim(
                    id=f"table2.{key}.without",
                    claim=f"Without the compensator at {settings.case2_angle:g}°, {label} = {p_without:g} {unit} (Table 2).",
                    paper=p_without,
                    ours={
                        "printed_table1": ours,
                        "x1000": values["printed_x1000"][key],
                        "our_case1": values["ours_none"][key],
                    },
                    verdict="reproduced" if ok else "not reproduced",
                    reason=(
                        f"The printed Table 1 gains give {fmt(ours)} {unit} "
                        f"(with X ×1000: {fmt(values['printed_x1000'][key])}; our Case 1 design: "
                        f"{fmt(values['ours_none'][key])})"
                        + (", within 10 % of the paper." if ok else ", not the printed value.")
                    ),
                )
            )
        ours = values["ours_neural"][key]
        reached = ours <= p_with * 1.1 + (tol if unit == "m" else 0.0)
        alt = values.get("ours_neural_alt", {}).get(key)
        alt_txt = "" if alt is None else f"; with the project's fitness: {fmt(alt)} {unit}"
        alt_txt = (
            f" (our design without the network: {fmt(values['ours_none'][key])} {unit}{alt_txt})"
        )
        claims.append(
            Claim(
                id=f"table2.{key}.with",
                claim=f"With the neural compensator at {settings.case2_angle:g}°, {label} = {p_with:g} {unit} (Table 2).",
                paper=p_with,
                ours={"paper_fitness": ours, "project_fitness": alt},
                verdict="reproduced" if reached else "not reproduced",
                reason=(
                    f"The paper's network weights are not printed; re-tuned with the paper's fitness our "
                    f"design gives {fmt(ours)} {unit}, which "
                    + ("reaches" if reached else "does not reach")
                    + f" the printed level{alt_txt}."
                ),
            )
        )
    # Improved: at least 10 % smaller with the compensator. "Nothing to improve": both
    # already below a floor (1 µm, 0.01 %) — then the claimed improvement cannot show.
    floors = {"m": 1e-6, "%": 0.01}
    status = {}
    for key, _, unit, _ in _ROWS[:4]:
        w, n = values["ours_neural"][key], values["ours_none"][key]
        if w <= floors[unit] and n <= floors[unit]:
            status[key] = "nothing to improve"
        elif w <= 0.9 * n:
            status[key] = "improved"
        else:
            status[key] = "not improved"
    n_imp = sum(v == "improved" for v in status.values())
    n_zero = sum(v == "nothing to improve" for v in status.values())
    claims.append(
        Claim(
            id="table2.improvement",
            claim="The neural compensator improves steady-state error and overshoot on both axes over "
            "the uncompensated design (Table 2, 'performance ... better than the system without').",
            paper="all four measures smaller with the compensator",
            ours={
                k: {
                    "without": values["ours_none"][k],
                    "with": values["ours_neural"][k],
                    "status": v,
                }
                for k, v in status.items()
            }
            | {
                "contour_max_um": [
                    values["ours_none"]["contour_max"],
                    values["ours_neural"]["contour_max"],
                ]
            },
            verdict="reproduced" if n_imp == 4 else "not reproduced",
            reason=f"With the paper's fitness our network improves {n_imp} of the 4 measures by at "
            f"least 10 % ({n_zero} were already below 1 µm / 0.01 % without it); contour error max "
            f"{fmt(values['ours_none']['contour_max'])} → {fmt(values['ours_neural']['contour_max'])} µm"
            + (
                f" (project fitness: {fmt(values['ours_neural_alt']['contour_max'])} µm)"
                if "ours_neural_alt" in values
                else ""
            )
            + ".",
        )
    )
    h = res2.optimization.history
    spread = float(h.best[-1] - h.worst[-1]) if len(h) else float("nan")
    claims.append(
        Claim(
            id="case2.convergence",
            claim="With a population of 15 the parameters converge after 25 generations (Case 2).",
            paper={"population": 15, "generations": 25},
            ours={
                "population": settings.case2_parents,
                "generations": res2.optimization.generation,
                "final_parent_spread": spread,
                "stop_reason": res2.optimization.stop_reason,
            },
            verdict="reproduced" if spread < 1e-5 else "not reproduced",
            reason=f"After {res2.optimization.generation} generations the parents' fitness spread is "
            f"{fmt(spread)} (ξ = 1e-5).",
        )
    )
    return claims


def _text(settings, values, res2) -> list[str]:
    v = values["ours_neural"]
    return [
        f"EP tuned all {res2.problem.system.n_params} parameters together at θ = {settings.case2_angle:g}° "
        f"({res2.optimization.generation} generations, {settings.case2_parents} parents × "
        f"{settings.case2_offspring} offspring, {res2.optimization.evaluations} evaluations, "
        f"{res2.run_time:.1f} s). Its fitness is Ō = {fmt(v['fitness'])}, against "
        f"{fmt(values['ours_none']['fitness'])} for our Case 1 design, from which the search "
        f"started (warm start); its network's gain bound is γ_c = {fmt(v['gamma_c'])} V/m"
        + (
            " — the best candidate is the warm start itself, with no network."
            if v["gamma_c"] == 0
            else "."
        )
        + " The tuned loops are far faster than the printed Y loop (rise "
        f"{fmt(values['ours_none']['rise_x'])} s / {fmt(values['ours_none']['rise_y'])} s): the fitness "
        "rewards every reduction of the rise time and the model, like the paper's, has no limit on the "
        f"drive command (peak {fmt(values['ours_none']['u_peak_x'])} V on X for the 1 m step).",
        "The paper's 'without' column is compared with the printed Table 1 design at this angle, "
        "the only uncompensated design it prints. The 'with' column cannot be checked as a design "
        "(the weights are not printed); we check whether the method, re-run, reaches the printed "
        "level.",
        f"Stability: paper certificate (g1, g2, g3 < 1) {'holds' if v['paper_certified'] else 'fails'}, "
        f"direct loop-gain certificate {'holds' if v['loop_certified'] else 'fails'} for our Case 2 design.",
    ]


_CURVES = (("ours_none", "--"), ("ours_neural", "-"), ("ours_neural_alt", ":"))


def _figures(settings, designs) -> list[FigureItem]:
    from .plotting import new_figure

    a = settings.case2_angle
    sc = StepScenario(a, 1.0, settings.step_duration)
    tx, ty = sc.targets
    sims = {
        k: run(s, np.atleast_2d(p), sc) for k, (s, p) in designs.items() if k.startswith("ours")
    }
    fig, axes = new_figure(1, 2, size=(11, 4))
    for k, (ax, nm, tgt) in enumerate(((axes[0][0], "x", tx), (axes[0][1], "y", ty))):
        for key, style in _CURVES:
            if key not in sims:
                continue
            s = sims[key]
            ax.plot(s.t, getattr(s, nm)[0] / tgt, style, label=_DESIGN_LABELS[key])
        ax.axhline(1.05, color="C3", lw=0.8, ls="--", label="5 % overshoot limit")
        ax.axhspan(0.98, 1.02, color="0.85", label="2 % band")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{nm.upper()} position / commanded ({tgt:.4g} m)")
        ax.set_title(f"({'ab'[k]}) {nm.upper()} axis, θ = {a:g}°")
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="lower right")
    figs = [
        FigureItem(
            "case2_fig7_step_responses",
            f"Fig. 7: step responses with and without the neural compensator at θ = {a:g}°",
            fig,
            "Compare with the paper's Figs. 6-7.",
        )
    ]
    fig, axes = new_figure(1, 2, size=(11, 4))
    for key, style in _CURVES:
        if key not in sims:
            continue
        s = sims[key]
        axes[0][0].plot(s.t, s.contour_error[0] * 1e6, style, label=_DESIGN_LABELS[key])
        axes[0][1].plot(s.t, s.d[0], style, label=_DESIGN_LABELS[key])
    axes[0][0].set_ylabel("contour error ε (µm)")
    axes[0][0].set_title("(a) contour error (Eq. 1)")
    axes[0][1].set_ylabel("compensator output d (V)")
    axes[0][1].set_title("(b) compensator output")
    for ax in (axes[0][0], axes[0][1]):
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    figs.append(
        FigureItem(
            "case2_contour_error",
            f"Contour error and compensator output at θ = {a:g}°, without and with the neural compensator",
            fig,
        )
    )
    return figs
