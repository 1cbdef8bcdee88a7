"""``dualaxis tune``: options -> a tuning problem -> :func:`dualaxis.pipeline.tune_with_baseline`
-> a run directory."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError
from ..io.jsonio import dumps
from .optimizer_options import OffspringOpt, ParentsOpt, PopsizeOpt, tune_options
from .options import JsonOpt, SpecOvershoot, SpecRise, SpecSettle, SpecSSE, make_fitness
from .output import err_console, fail, print_comparison, progress_bar

__all__ = ["tune"]

OptDesign = Annotated[
    Path | None,
    typer.Argument(
        help="Optional TOML design: its platform, sample time, PID forms/filters/limits and "
        "step size/duration are kept. Without it: the paper's X-Y platform.",
        show_default=False,
    ),
]


def _tuning_problem(
    design: Path | None, angle, compensator, form, fitness, sample_time, platform="paper-xy"
):
    """The problem the options describe, and the platform preset to record."""
    from ..compensators import make_compensator
    from ..io.design import load_design
    from ..scenarios import StepScenario
    from ..tuning import TuningProblem, default_bounds

    if design is None:
        return (
            TuningProblem.paper(
                angle,
                compensator,
                platform=platform,  # default: the realistic table (dualaxis.platforms)
                form=form or "parallel",
                fitness=fitness,
                sample_time=sample_time,
            ),
            platform,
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
    parents: ParentsOpt = None,
    offspring: OffspringOpt = None,
    popsize: PopsizeOpt = None,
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
    platform: Annotated[
        str,
        typer.Option(
            help="Platform preset without a design file: paper-xy (realistic, SI, +-10 V "
            "drive) | paper-xy-ideal (the paper as printed) | watch-polisher-ideal.",
        ),
    ] = "paper-xy",
    out: Annotated[
        Path, typer.Option(help="Output directory (design.toml, result.json, PNG figures).")
    ] = Path("runs/tune"),
    json_out: JsonOpt = False,
) -> None:
    """Tune PID gains (and compensator parameters) on a step along the line at θ."""
    from ..io.atomic import check_output_dir
    from ..io.runs import write_tune_run
    from ..pipeline import tune_with_baseline
    from ..tuning import CMAES_EVALUATIONS

    try:
        check_output_dir(out, "result.json")
        comp_kind = compensator
        if comp_kind is None and design is None:
            comp_kind = "neural"
        if design is not None and platform != "paper-xy":
            raise DesignError("--platform applies without a design file; the design names its own")
        problem, platform = _tuning_problem(
            design,
            15.0 if angle is None and design is None else angle,
            comp_kind,
            form,
            make_fitness(
                paper_fitness,
                spec_rise_time,
                spec_settling_time,
                spec_overshoot,
                spec_steady_state_error,
            ),
            sample_time,
            platform,
        )
        if baseline and problem.system.compensator.kind == "none":
            raise DesignError(
                "--baseline compares with the uncompensated design: choose --compensator pid or neural"
            )
        with progress_bar(
            "[bold]{task.fields[name]}", "{task.description}", transient=False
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
                platform=platform,
                callbacks=callbacks,
                **tune_options(
                    optimizer, seed, generations, evaluations, parents, offspring, popsize
                ),
            )
        written = write_tune_run(out, result.runs)
    except DesignError as exc:
        fail(str(exc))
    if result.certificate_failed:
        err_console.print(
            "[bold red]WARNING:[/] the tuned design does NOT pass its stability certificate "
            "(g1, g2, g3 < 1); see stability in result.json",
            highlight=False,
        )
    if baseline:
        print_comparison(list(result.runs), result.comparison())
    err_console.print(
        f"wrote {out}/design.toml, result.json, step_x.png, step_y.png, contour_error.png, fitness.png"
    )
    if json_out:
        typer.echo(dumps(written))
