"""``dualaxis schedule``: tune every angle of a grid into a gain schedule (Table 1)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import DesignError
from ..io.jsonio import dumps
from .optimizer_options import OffspringOpt, ParentsOpt, PopsizeOpt, tune_options
from .options import JsonOpt, SpecOvershoot, SpecRise, SpecSettle, SpecSSE, make_fitness
from .output import err_console, fail, print_schedule, progress_bar

__all__ = ["schedule"]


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
    parents: ParentsOpt = None,
    offspring: OffspringOpt = None,
    popsize: PopsizeOpt = None,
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
    from ..io.atomic import check_output_dir
    from ..io.runs import write_schedule_run
    from ..tuning import parse_angles, tune_schedule

    try:
        check_output_dir(out, "schedule.json")
        grid = parse_angles(angles)
        with progress_bar("[bold]schedule", "{task.description}") as progress:
            task = progress.add_task(f"0/{grid.size} angles", total=grid.size)

            def cb(angle, res):
                progress.advance(task)
                progress.update(
                    task,
                    description=f"θ={angle:g}° Ō={res.fitness:.6g} spec {'met' if res.spec_met else 'NOT met'}",
                )

            sched, results = tune_schedule(
                grid.tolist(),
                compensator=compensator,
                form=form,
                fitness=make_fitness(
                    paper_fitness,
                    spec_rise_time,
                    spec_settling_time,
                    spec_overshoot,
                    spec_steady_state_error,
                ),
                workers=workers,
                progress=cb,
                **tune_options(
                    optimizer, seed, generations, evaluations, parents, offspring, popsize
                ),
            )
        write_schedule_run(out, sched, results)
    except DesignError as exc:
        fail(str(exc))
    print_schedule(sched)
    err_console.print(f"wrote {out}/table1.csv, schedule.json, results.json, schedule.png")
    if json_out:
        typer.echo(dumps(sched.to_dict()))
