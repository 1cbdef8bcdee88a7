"""The ``dualaxis`` command line: a thin layer over the Python API.

Every command turns bad input into one line on stderr (``error: ...``) and exit
status 2; it never prints a traceback and never leaves a half-written result file.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from .errors import DesignError
from .io.jsonio import dumps
from .io.jsonio import to_jsonable as _clean

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Robust contour-error control design for dual-axis (X-Y) motion platforms.",
    pretty_exceptions_enable=False,
)
console = Console()
err_console = Console(stderr=True)


def _fail(message: str, code: int = 2) -> None:
    err_console.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def _fmt(v, scale=1.0, digits=4) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return f"{v * scale:.{digits}g}"


def _print_stability(st: dict) -> None:
    t = Table(title="Stability certificate", show_header=True)
    t.add_column("quantity")
    t.add_column("value", justify="right")
    t.add_column("meaning")
    rows = [
        ("nominal_stable", st["nominal_stable"], "both PID loops stable without compensator"),
        ("hinf_x", st["hinf_x"], "‖H_x‖∞ = ‖G_px/(1+G_px G_cx)‖∞, m/V"),
        ("hinf_y", st["hinf_y"], "‖H_y‖∞, m/V"),
        ("gamma_c", st["gamma_c"], "compensator gain bound γ_c"),
        ("gamma_eps", st.get("gamma_eps"), "gain bound of ε → d"),
        ("g1", st["g1"], "Eq. 15, must be < 1"),
        ("g2", st["g2"], "Eq. 17, must be < 1"),
        ("g3", st["g3"], "Eq. 19, must be < 1"),
        ("paper_certified", st.get("paper_certified"), "g1, g2, g3 < 1"),
        ("loop_gain", st["loop_gain"], "direct small-gain certificate, must be < 1"),
        ("loop_certified", st.get("loop_certified"), "loop_gain < 1"),
    ]
    if st.get("coupled_stable") is not None:
        rows.append(("coupled_stable", st["coupled_stable"], "exact / linearised coupled loop"))
    for name, v, meaning in rows:
        t.add_row(name, _fmt(v), meaning)
    console.print(t)


def _print_evaluation(res: dict) -> None:
    t = Table(title="Axis step metrics", show_header=True)
    t.add_column("axis")
    for col in ("rise time (s)", "settling 2 % (s)", "overshoot (%)", "steady-state error"):
        t.add_column(col, justify="right")
    units = {slot: res["platform"][slot].get("unit", "m") for slot in ("x", "y")}
    for slot in ("x", "y"):
        a = res["axes"][slot]
        label = f"{slot} ({res['platform'][slot]['name']})"
        if not a.get("commanded", True):
            label += " — not commanded"
        t.add_row(
            label,
            _fmt(a["rise_time"]),
            _fmt(a["settling_time"]),
            _fmt(a["overshoot"]),
            f"{_fmt(a['steady_state_error'], 1e6)} µ{units[slot]}",
        )
    console.print(t)
    c = res["contour_error"]
    # Both axes in m: µm. Mixed axes (the polisher's phi in rad): micro-units of the axes.
    u = "m" if units["x"] == units["y"] == "m" else "-units"
    line = (
        f"contour error (Eq. 1): max {_fmt(c['max'], 1e6)} µ{u}, rms {_fmt(c['rms'], 1e6)} µ{u}, "
        f"IAE {_fmt(c['iae'], 1e6)} µ{u}·s;  cross-covariance C_xy {_fmt(res['cross_covariance'])}"
        + (" m²" if u == "m" else "")
    )
    console.print(line, highlight=False)
    if "true_contour_error" in res:
        tc = res["true_contour_error"]
        console.print(
            f"true (nearest-point) contour error: max {_fmt(tc['max'], 1e6)} µ{u}, "
            f"rms {_fmt(tc['rms'], 1e6)} µ{u}",
            highlight=False,
        )
    _print_stability(res["stability"])


DesignArg = Annotated[Path, typer.Argument(help="TOML design file.", show_default=False)]
SpecRise = Annotated[
    float, typer.Option("--spec-rise-time", help="Specification: rise time limit, s.")
]
SpecSettle = Annotated[
    float, typer.Option("--spec-settling-time", help="Specification: 2 % settling time limit, s.")
]
SpecOvershoot = Annotated[
    float, typer.Option("--spec-overshoot", help="Specification: overshoot limit, %.")
]
SpecSSE = Annotated[
    float,
    typer.Option(
        "--spec-steady-state-error",
        help="Specification: 'zero' steady-state error, fraction of the step.",
    ),
]


def _fitness(paper_fitness: bool, rise: float, settle: float, overshoot: float, sse: float):
    from .fitness import Fitness, Specification

    spec = Specification(rise, settle, overshoot, sse)
    return Fitness.paper(spec=spec) if paper_fitness else Fitness(spec=spec)


JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of tables.")]


@app.command()
def evaluate(design: DesignArg, json_out: JsonOpt = False) -> None:
    """Simulate a design on its scenario and report axis metrics, contour error and the
    stability certificate."""
    from .evaluation import evaluate_design
    from .io.design import load_design

    try:
        res = evaluate_design(load_design(design))
    except DesignError as exc:
        _fail(str(exc))
    res = {"design": str(design), **res}
    if json_out:
        typer.echo(dumps(res))
    else:
        console.print(f"[bold]{design}[/]")
        _print_evaluation(_clean(res))


@app.command()
def certify(design: DesignArg, json_out: JsonOpt = False) -> None:
    """Report the stability certificate alone (nominal stability, ‖H‖∞, γ_c, g1–g3,
    loop gain)."""
    from .evaluation import certify_design
    from .io.design import load_design

    try:
        st = certify_design(load_design(design))
    except DesignError as exc:
        _fail(str(exc))
    if json_out:
        typer.echo(dumps({"design": str(design), "stability": st}))
    else:
        console.print(f"[bold]{design}[/]")
        _print_stability(_clean(st))


# ----------------------------------------------------------------------------- tuning

OptDesign = Annotated[
    Path | None,
    typer.Argument(
        help="Optional TOML design: its platform, sample time, PID forms/filters/limits and "
        "step size/duration are kept. Without it: the paper's X-Y platform.",
        show_default=False,
    ),
]


def _tuning_problem(design: Path | None, angle, compensator, form, fitness, sample_time):
    from .compensators import make_compensator
    from .io.design import load_design
    from .scenarios import StepScenario
    from .tuning import TuningProblem, default_bounds

    if design is None:
        return (
            TuningProblem.paper(
                angle,
                compensator,
                form=form or "parallel",
                fitness=fitness,
                sample_time=1e-3 if sample_time is None else sample_time,
            ),
            "paper-xy",
        )
    d = load_design(design)
    if not isinstance(d.scenario, StepScenario):
        raise DesignError(
            "tuning scores candidates on a step: the design's scenario must be kind = 'step'"
        )
    if sample_time is not None or form is not None:
        raise DesignError(
            "--sample-time and --form apply without a design file; edit the design instead"
        )
    comp = make_compensator(compensator or d.system.compensator.kind)
    if comp.kind == d.system.compensator.kind:
        comp = d.system.compensator  # keep its settings (N, hidden, ...)
    system = d.system.with_compensator(comp)
    sc = d.scenario
    scenario = StepScenario(sc.angle_deg if angle is None else angle, sc.amplitude, sc.duration)
    problem = TuningProblem(system, scenario, default_bounds(system), fitness)
    return problem, d.platform


def _progress_callback(progress, task, total, by_evaluations=False):
    def cb(rec):
        done = rec.evaluations if by_evaluations else rec.generation
        budget = (
            f"evals {rec.evaluations}/{total}"
            if by_evaluations
            else f"gen {rec.generation}/{total}"
        )
        progress.update(
            task,
            completed=min(done, total),
            description=f"{budget}  best {rec.best_so_far:.6g}  step {rec.sigma_max:.3g}",
        )

    return cb


def _print_comparison(names: list[str], rows: list[tuple[str, list]]) -> None:
    t = Table(title="Tuned designs compared (same step, same seed)")
    t.add_column("")
    for name in names:
        t.add_column(name, justify="right")
    for label, vals in rows:
        t.add_row(label, *(_fmt(v) for v in vals))
    err_console.print(t)


@app.command()
def tune(
    design: OptDesign = None,
    angle: Annotated[
        float | None,
        typer.Option(help="Contour angle θ of the step, degrees (default 15, or the design's)."),
    ] = None,
    compensator: Annotated[
        str | None, typer.Option(help="none | pid | neural (default neural, or the design's).")
    ] = None,
    optimizer: Annotated[
        str,
        typer.Option(
            help="cmaes (IPOP-CMA-ES, the default) | ep (the paper's evolutionary programming)."
        ),
    ] = "cmaes",
    seed: Annotated[
        int, typer.Option(help="Seed of every random draw; the same seed repeats the run.")
    ] = 0,
    generations: Annotated[
        int | None,
        typer.Option(help="Maximum generations (default: 25 for ep, unlimited for cmaes)."),
    ] = None,
    evaluations: Annotated[
        int | None,
        typer.Option(
            help="Maximum evaluated candidates (default: 17,500 for cmaes, the paper's EP budget)."
        ),
    ] = None,
    parents: Annotated[int | None, typer.Option(help="EP parents ω_p (paper: 100).")] = None,
    offspring: Annotated[
        int | None, typer.Option(help="EP offspring per parent l (paper: 7).")
    ] = None,
    popsize: Annotated[int | None, typer.Option(help="CMA-ES population size.")] = None,
    baseline: Annotated[
        bool,
        typer.Option(
            "--baseline",
            help="First tune the same problem without compensator, warm-start from it, and print a comparison.",
        ),
    ] = False,
    paper_fitness: Annotated[
        bool,
        typer.Option(
            "--paper-fitness",
            help="Eqs. 21-23 as printed: no contour-error term, certificate only as the Eq. 22 penalty.",
        ),
    ] = False,
    spec_rise_time: SpecRise = 1.2,
    spec_settling_time: SpecSettle = 2.0,
    spec_overshoot: SpecOvershoot = 5.0,
    spec_steady_state_error: SpecSSE = 1e-3,
    form: Annotated[
        str | None, typer.Option(help="PID form without a design file: parallel | pi-d | i-pd.")
    ] = None,
    sample_time: Annotated[
        float | None,
        typer.Option(help="Controller sample time without a design file, s (default 1e-3)."),
    ] = None,
    out: Annotated[
        Path, typer.Option(help="Output directory (design.toml, result.json, PNG figures).")
    ] = Path("runs/tune"),
    json_out: JsonOpt = False,
) -> None:
    """Tune PID gains (and compensator parameters) on a step along the line at θ."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .io.atomic import check_output_dir
    from .io.runs import write_tune_run
    from .pipeline import tune_with_baseline
    from .tuning import CMAES_EVALUATIONS

    try:
        check_output_dir(out, "result.json")
        comp_kind = compensator
        if comp_kind is None and design is None:
            comp_kind = "neural"
        problem, platform = _tuning_problem(
            design,
            15.0 if angle is None and design is None else angle,
            comp_kind,
            form,
            _fitness(
                paper_fitness,
                spec_rise_time,
                spec_settling_time,
                spec_overshoot,
                spec_steady_state_error,
            ),
            sample_time,
        )
        if baseline and problem.system.compensator.kind == "none":
            raise DesignError(
                "--baseline compares with the uncompensated design: choose --compensator pid or neural"
            )
        with Progress(
            TextColumn("[bold]{task.fields[name]}"),
            BarColumn(),
            TextColumn("{task.description}"),
            TimeElapsedColumn(),
            console=err_console,
            transient=False,
        ) as progress:
            by_evals = evaluations is not None or (optimizer == "cmaes" and generations is None)
            total = (evaluations or CMAES_EVALUATIONS) if by_evals else (generations or 25)

            def callbacks(name, prob):
                task = progress.add_task(
                    "", total=total, name=f"{name} θ={prob.scenario.angle_deg:g}°"
                )
                return _progress_callback(progress, task, total, by_evals)

            result = tune_with_baseline(
                problem,
                baseline=baseline,
                optimizer=optimizer,
                seed=seed,
                generations=generations,
                evaluations=evaluations,
                n_parents=parents,
                n_offspring=offspring,
                popsize=popsize,
                platform=platform,
                callbacks=callbacks,
            )
        written = write_tune_run(out, result.runs)
    except DesignError as exc:
        _fail(str(exc))
    if result.certificate_failed:
        err_console.print(
            "[bold red]WARNING:[/] the tuned design does NOT pass its stability certificate "
            "(g1, g2, g3 < 1); see stability in result.json",
            highlight=False,
        )
    if baseline:
        _print_comparison(list(result.runs), result.comparison())
    err_console.print(
        f"wrote {out}/design.toml, result.json, step_x.png, step_y.png, contour_error.png, fitness.png"
    )
    if json_out:
        typer.echo(dumps(written))


@app.command()
def schedule(
    angles: Annotated[
        str, typer.Option(help="start:stop:step (inclusive) or a comma list, degrees.")
    ] = "-90:90:15",
    compensator: Annotated[str, typer.Option(help="none | pid | neural.")] = "none",
    optimizer: Annotated[str, typer.Option(help="cmaes (default) | ep.")] = "cmaes",
    seed: Annotated[int, typer.Option(help="Seed; each angle gets its own derived seed.")] = 0,
    generations: Annotated[
        int | None, typer.Option(help="Maximum generations per angle (default: 25 for ep).")
    ] = None,
    evaluations: Annotated[
        int | None, typer.Option(help="Maximum evaluations per angle (default: 17,500 for cmaes).")
    ] = None,
    parents: Annotated[int | None, typer.Option(help="EP parents ω_p (paper: 100).")] = None,
    offspring: Annotated[
        int | None, typer.Option(help="EP offspring per parent l (paper: 7).")
    ] = None,
    popsize: Annotated[int | None, typer.Option(help="CMA-ES population size.")] = None,
    workers: Annotated[int, typer.Option(help="Worker processes (one angle each at a time).")] = 2,
    paper_fitness: Annotated[
        bool, typer.Option("--paper-fitness", help="Eqs. 21-23 as printed.")
    ] = False,
    spec_rise_time: SpecRise = 1.2,
    spec_settling_time: SpecSettle = 2.0,
    spec_overshoot: SpecOvershoot = 5.0,
    spec_steady_state_error: SpecSSE = 1e-3,
    form: Annotated[str, typer.Option(help="PID form: parallel | pi-d | i-pd.")] = "parallel",
    out: Annotated[
        Path,
        typer.Option(
            help="Output directory (table1.csv, schedule.json, results.json, schedule.png)."
        ),
    ] = Path("runs/schedule"),
    json_out: JsonOpt = False,
) -> None:
    """Tune every angle and write the gain schedule (the paper's Table 1)."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .io.atomic import check_output_dir
    from .io.runs import write_schedule_run
    from .tuning import parse_angles, tune_schedule

    try:
        check_output_dir(out, "schedule.json")
        grid = parse_angles(angles)
        with Progress(
            TextColumn("[bold]schedule"),
            BarColumn(),
            TextColumn("{task.description}"),
            TimeElapsedColumn(),
            console=err_console,
        ) as progress:
            task = progress.add_task(f"0/{grid.size} angles", total=grid.size)

            def cb(angle, res):
                progress.advance(task)
                progress.update(
                    task,
                    description=f"θ={angle:g}° Ō={res['fitness']['O_bar']:.6g} spec {'met' if res['spec']['met'] else 'NOT met'}",
                )

            sched, results = tune_schedule(
                grid,
                compensator=compensator,
                optimizer=optimizer,
                seed=seed,
                generations=generations,
                evaluations=evaluations,
                n_parents=parents,
                n_offspring=offspring,
                popsize=popsize,
                form=form,
                fitness=_fitness(
                    paper_fitness,
                    spec_rise_time,
                    spec_settling_time,
                    spec_overshoot,
                    spec_steady_state_error,
                ),
                workers=workers,
                progress=cb,
            )
        write_schedule_run(out, sched, results)
    except DesignError as exc:
        _fail(str(exc))
    t = Table(title="Gain schedule (Table 1)")
    for c in ("θ (deg)", "kp_x", "ki_x", "kd_x", "kp_y", "ki_y", "kd_y", "Ō", "spec x", "spec y"):
        t.add_column(c, justify="right")
    for a, g, f, m in zip(
        sched.angles_deg, sched.gains, sched.fitness, sched.spec_met, strict=True
    ):
        t.add_row(
            f"{a:g}", *(f"{v:.4g}" for v in g), f"{f:.5g}", _fmt(bool(m[0])), _fmt(bool(m[1]))
        )
    err_console.print(t)
    err_console.print(f"wrote {out}/table1.csv, schedule.json, results.json, schedule.png")
    if json_out:
        typer.echo(dumps(sched.to_dict()))


@app.command()
def reproduce(
    out: Annotated[Path, typer.Option(help="Output directory (replaced atomically).")],
    quick: Annotated[
        bool, typer.Option("--quick", help="Fewer angles and generations (under 2 minutes).")
    ] = False,
    workers: Annotated[int, typer.Option(help="Worker processes for the Case 1 angles.")] = 2,
    seed: Annotated[int, typer.Option(help="Master seed of every tuning run.")] = 0,
) -> None:
    """Reproduce the paper's Cases 1-4: report.md, report.html, figures, tables, summary.json."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .experiments import Settings
    from .experiments import reproduce as run_reproduction
    from .io.atomic import check_output_dir
    from .report import write_report

    try:
        check_output_dir(out, "summary.json")
        settings = (Settings.quick if quick else Settings.full)(workers=workers, seed=seed)
        with Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.completed:.0f}/{task.total:.0f}"),
            TimeElapsedColumn(),
            console=err_console,
        ) as progress:
            tasks: dict[str, int] = {}

            def cb(name: str, done: float, total: float) -> None:
                if name not in tasks:
                    tasks[name] = progress.add_task(name, total=total)
                progress.update(tasks[name], completed=done, total=total)

            rep = run_reproduction(settings, cb)
        write_report(rep, out)
    except DesignError as exc:
        _fail(str(exc))
    counts = rep.counts()
    err_console.print(
        f"{len(rep.claims)} claims: "
        + ", ".join(f"{n} {v}" for v, n in counts.items())
        + f" ({rep.run_time:.0f} s)"
    )
    err_console.print(f"wrote {out}/report.md, report.html, summary.json, figures/, tables/")


def main() -> None:
    """Console-script entry point: no traceback ever reaches the user."""
    try:
        app()
    except KeyboardInterrupt:
        err_console.print("interrupted")
        sys.exit(130)
    except DesignError as exc:  # raised outside a command's own handler
        err_console.print(f"[bold red]error:[/] {exc}", highlight=False)
        sys.exit(2)
    except Exception as exc:  # pragma: no cover - a bug; still no traceback for the user
        err_console.print(
            f"[bold red]internal error:[/] {type(exc).__name__}: {exc} "
            "(please report this with the design file)",
            highlight=False,
        )
        sys.exit(70)


if __name__ == "__main__":  # pragma: no cover
    main()
