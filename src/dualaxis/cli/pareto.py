"""``dualaxis pareto``: the Pareto front of a design's loop with pymoo
(:class:`dualaxis.tuning.pareto_request.ParetoRequest`), written by
:func:`dualaxis.io.pareto_files.write_pareto`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from dualaxis.cli.options import (
    AccelOpt,
    CertificateOpt,
    CompensatorOpt,
    FeedOpt,
    JsonOpt,
    MaxKsOpt,
    MaxMsOpt,
    MaxMtOpt,
    MinDiskOpt,
    MinGmOpt,
    MinPmOpt,
    PlatformOpt,
    RadiusOpt,
    SpecOvershoot,
    SpecRise,
    SpecSettle,
    SpecSSE,
    fitness_request,
    margin_options,
    output_dir,
)
from dualaxis.cli.output import console, err_console, fail, literal, progress_bar
from dualaxis.core.errors import DesignError
from dualaxis.core.jsonio import dumps

__all__ = ["pareto"]


def pareto(
    design: Annotated[
        Path | None,
        typer.Argument(
            help="Optional TOML design: its loop (and a start point).", show_default=False
        ),
    ] = None,
    objectives: Annotated[
        str, typer.Option(help="Objectives, comma-separated: contour, settling, peak_command, p90.")
    ] = "contour,settling,peak_command",
    constraints: Annotated[
        str,
        typer.Option(
            help="Constraints: certificate, spec (the step specification), margins (the "
            "--max-ms/--min-gm/... limits; on whenever one is given); '' for none."
        ),
    ] = "certificate",
    test: Annotated[
        str, typer.Option(help="The contour test: circle | corner | square | diamond | freeform.")
    ] = "circle",
    compensator: CompensatorOpt = None,
    platform: PlatformOpt = "paper-xy",
    radius: RadiusOpt = "50mm",
    feed: FeedOpt = "2m/min",
    accel: AccelOpt = "0.5m/s^2",
    algorithm: Annotated[str, typer.Option(help="nsga2 | nsga3.")] = "nsga2",
    pop_size: Annotated[int, typer.Option(help="Population per generation.")] = 24,
    generations: Annotated[int, typer.Option(help="Generations.")] = 10,
    seed: Annotated[int, typer.Option(help="Seed (same seed, same front).")] = 0,
    samples: Annotated[int, typer.Option(help="Machines of the uncertainty set for p90.")] = 16,
    sample_seed: Annotated[int, typer.Option(help="Seed of the set's machines.")] = 0,
    certificate: CertificateOpt = "paper",
    spec_rise_time: SpecRise = "1.2",
    spec_settling_time: SpecSettle = "2.0",
    spec_overshoot: SpecOvershoot = 5.0,
    spec_steady_state_error: SpecSSE = 1e-3,
    max_ms: MaxMsOpt = None,
    max_mt: MaxMtOpt = None,
    max_ks: MaxKsOpt = None,
    min_gm: MinGmOpt = None,
    min_pm: MinPmOpt = None,
    min_disk_margin: MinDiskOpt = None,
    pick: Annotated[
        int | None,
        typer.Option(help="Write design.toml of point K of the front.", show_default=False),
    ] = None,
    out: Annotated[str, typer.Option(help="Output directory.")] = "runs/pareto",
    json_out: JsonOpt = False,
) -> None:
    """The Pareto front (NSGA-II, or NSGA-III) of contour error, settling time, peak
    command and p90 over the uncertainty set, under the certificate (and the step
    specification): front.csv, front.json (each point's design), front.png, and with
    --pick K the design.toml of point K. Needs the extra: pip install 'dualaxis\\[pareto]'."""
    from dualaxis.core.atomic import check_output_dir
    from dualaxis.io.design import load_design
    from dualaxis.io.pareto_files import front_designs, write_pareto
    from dualaxis.tuning.pareto import require_pymoo
    from dualaxis.tuning.pareto_request import ParetoRequest

    try:
        require_pymoo()
        out_path = output_dir(out)
        if pick is not None and pick < 0:
            raise DesignError(f"--pick must be a point number >= 0, got {pick}")
        if sample_seed < 0:
            raise DesignError(f"--sample-seed must be a non-negative integer, got {sample_seed}")
        request = ParetoRequest(
            design=None if design is None else load_design(design),
            platform=platform,
            compensator=compensator,
            test=test,
            radius=radius,
            feed=feed,
            accel=accel,
            objectives=objectives,
            constraints=constraints,
            fitness=fitness_request(
                False,
                spec_rise_time,
                spec_settling_time,
                spec_overshoot,
                spec_steady_state_error,
                certificate,
            ),
            algorithm=algorithm,
            pop_size=pop_size,
            generations=generations,
            seed=seed,
            samples=samples,
            sample_seed=sample_seed,
            margins=margin_options(max_ms, max_mt, max_ks, min_gm, min_pm, min_disk_margin),
        )
        request.evaluator()  # every check before any work
        check_output_dir(out_path, "pareto")
        with progress_bar("pareto", "{task.description}", transient=True) as bar:
            task = bar.add_task("", total=generations)

            def cb(gen: int, evals: int) -> None:
                bar.update(
                    task, completed=gen, description=f"gen {gen}/{generations}, {evals} evaluations"
                )

            front, ev = request.run(cb)
        designs = front_designs(front, ev.problem, request.platform if design is None else None)
        conditions = {
            "platform": designs[0].platform or "custom",
            "compensator": ev.problem.system.compensator.kind,
            "test": {k: v for k, v in ev.problem.objective.settings.items()},
            **ev.problem.system.conditions(),
        }
        files = write_pareto(out_path, front, designs, conditions=conditions, pick=pick)
    except DesignError as exc:
        fail(str(exc))
    if json_out:
        typer.echo(dumps({"points": len(designs), "settings": front.settings, "files": files}))
        return
    names = front.objectives
    console.print(
        literal(
            f"{len(designs)} points on the front ({front.settings['evaluations']} evaluations):"
        )
    )
    console.print(literal("  point " + " ".join(f"{n:>14s}" for n in names)))
    scale = {"contour": 1e6, "p90": 1e6, "settling": 1.0, "peak_command": 1.0}
    unit = {"contour": "µm", "p90": "µm", "settling": "s", "peak_command": "V"}
    for k, v in enumerate(front.values):
        cells = " ".join(
            f"{scale[n] * a:>11.4g} {unit[n]:2s}" for n, a in zip(names, v, strict=True)
        )
        console.print(literal(f"  {k:5d} {cells}"))
    err_console.print(f"wrote {literal(out_path)}/" + ", ".join(files), soft_wrap=True)
