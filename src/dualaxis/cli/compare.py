"""``dualaxis compare``: several control methods on the same tests, one report
(:func:`dualaxis.tuning.comparison.compare`, :mod:`dualaxis.io.compare_report`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from dualaxis.cli.options import (
    AccelOpt,
    EvaluationsOpt,
    ExecutorOpt,
    FeedOpt,
    JsonOpt,
    KvMaxOpt,
    OptimizerOpt,
    PopsizeOpt,
    RadiusOpt,
    SchedulerOpt,
    SizeOpt,
    executor_spec,
    output_dir,
)
from dualaxis.cli.output import console, err_console, fail, literal, progress_bar
from dualaxis.core.errors import DesignError
from dualaxis.core.jsonio import dumps

__all__ = ["compare"]


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(s) for s in text.split(",")]
    except ValueError:
        raise DesignError(f"--seeds {text!r}: give comma-separated integers, e.g. 1,2,3") from None
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise DesignError(f"--seeds {text!r}: give distinct non-negative integers")
    return seeds


def _methods_of(tune: list[str] | None) -> list[str]:
    out: list[str] = []
    for item in tune or []:
        out += [t.strip() for t in item.split(",") if t.strip()]
    return out


def compare(
    designs: Annotated[
        list[Path] | None,
        typer.Argument(
            help="Design files compared as they are.", metavar="[DESIGN]...", show_default=False
        ),
    ] = None,
    tune: Annotated[
        list[str] | None,
        typer.Option(
            "--tune",
            help="Methods to tune first, each with the same budget and seeds: none, koren, "
            "variable-gain, "
            "neural, or a design file used as a template (repeat or comma-separate).",
            show_default=False,
        ),
    ] = None,
    tests: Annotated[
        str, typer.Option(help="Tests: circle,corner,square,diamond,freeform,gcode:FILE,step.")
    ] = "circle",
    tune_on: Annotated[
        str | None,
        typer.Option(
            help="The test --tune tunes on (default: the first contour test; step).",
            show_default=False,
        ),
    ] = None,
    seeds: Annotated[str, typer.Option(help="Tuning seeds, comma-separated.")] = "1",
    evaluations: EvaluationsOpt = 300,
    optimizer: OptimizerOpt = "cmaes",
    popsize: PopsizeOpt = None,
    samples: Annotated[
        int, typer.Option(help="Machines drawn from the uncertainty set for p90 (0: none).")
    ] = 32,
    seed: Annotated[
        int, typer.Option(help="Sampling seed of the set (same for every method).")
    ] = 0,
    platform: Annotated[
        str | None,
        typer.Option(
            help="Platform preset the --tune methods are tuned on (default: the first "
            "design's, else paper-xy).",
            show_default=False,
        ),
    ] = None,
    radius: RadiusOpt = "50mm",
    feed: FeedOpt = "2m/min",
    accel: AccelOpt = "0.5m/s^2",
    size: SizeOpt = None,
    kv_max: KvMaxOpt = None,
    executor: ExecutorOpt = "local",
    workers: Annotated[
        int,
        typer.Option(help="Worker processes: a task is one seed's tune, or a design on a test."),
    ] = 1,
    scheduler: SchedulerOpt = None,
    out: Annotated[str, typer.Option(help="Output directory of the report.")] = "runs/compare",
    json_out: JsonOpt = False,
) -> None:
    """Compare designs and tuned methods on the same tests, nominal and at p90 over the
    uncertainty set: max and RMS contour error, G, reversal spike, corner error, peak
    command, time saturated, tuning time; ranks them and says what the network buys.
    Writes report.md, a self-contained report.html, results.csv and compare.png.
    The tunes and the measurements run on --executor (same results for any executor)."""
    from dualaxis.cli.contour import _names
    from dualaxis.core.atomic import check_output_dir
    from dualaxis.core.executor import open_executor
    from dualaxis.core.units import quantity
    from dualaxis.io.compare_report import report_lines, write_compare_report
    from dualaxis.io.design import load_design
    from dualaxis.machine.design import Design
    from dualaxis.machine.platforms import get_platform
    from dualaxis.tuning.comparison import Method, check_common, parse_tests
    from dualaxis.tuning.comparison import compare as run_compare
    from dualaxis.tuning.comparison_summary import network_verdict, ranking
    from dualaxis.tuning.comparison_tuning import tune_methods
    from dualaxis.tuning.request import ContourRequest, Search

    try:
        out_path = output_dir(out)
        seed_list = _seeds(seeds)
        methods_asked = _methods_of(tune)
        if not designs and not methods_asked:
            raise DesignError("give design files, or --tune none,koren,neural")
        if seed < 0:
            raise DesignError(f"--seed must be a non-negative integer, got {seed}")
        budget = Search(optimizer=optimizer, evaluations=evaluations, popsize=popsize)
        spec = executor_spec(executor, workers, scheduler)
        loaded = [load_design(p) for p in designs or []]
        if platform is None:
            platform = loaded[0].platform if loaded and loaded[0].platform else "paper-xy"
        get_platform(platform)
        step = get_platform(loaded[0].platform if loaded and loaded[0].platform else platform).step
        test_cases = parse_tests(
            tests,
            radius=quantity(radius, "length", "--radius"),
            feed=quantity(feed, "velocity", "--feed"),
            accel=quantity(accel, "acceleration", "--accel"),
            size=None if size is None else quantity(size, "length", "--size"),
            step_amplitude=step,
        )
        contour_names = [t.name for t in test_cases if t.name not in ("step", "gcode")]
        target = tune_on or (contour_names[0] if contour_names else "step")
        if target not in (*contour_names, "step") and tune_on is not None:
            raise DesignError(f"--tune-on {tune_on!r} is not one of the tests")
        contour = ContourRequest(
            tests=() if target == "step" else (target,),
            radius=radius,
            feed=feed,
            accel=accel,
            size=size,
            kv_max=kv_max,
        )
        if kv_max is not None:
            contour.kv()  # checked before any work
        check_output_dir(out_path, "compare")
        methods = [
            Method(n, (d,), source=f"given ({p})")
            for n, d, p in zip(_names(list(designs or [])), loaded, designs or [], strict=True)
        ]
        # Every name and template checked before any tuning: a tuned template is named
        # after its file, "-tuned" where a given design has that name.
        given = {m.name for m in methods}
        to_tune: list[tuple[str, Design | None]] = []
        for item in methods_asked:
            if item.endswith(".toml"):
                stem = _names([Path(item)])[0]
                to_tune.append(
                    (f"{stem}-tuned" if stem in given else stem, load_design(Path(item)))
                )
            else:
                to_tune.append((item, None))
        names = [m.name for m in methods] + [n for n, _ in to_tune]
        if len(set(names)) != len(names):
            raise DesignError(f"two methods share a name: {', '.join(names)}")
        check_common(methods)  # the given designs are comparable, before any tuning
        with (
            open_executor(spec) as ex,
            progress_bar("compare", "{task.description}", transient=True) as bar,
        ):
            total = len(methods_asked) * len(seed_list)
            task = bar.add_task(f"tuning ({evaluations} evaluations a seed)", total=max(total, 1))

            def on_seed(name: str, s: int) -> None:
                bar.update(task, description=f"tuned {name}, seed {s}")
                bar.advance(task)

            methods += tune_methods(
                to_tune,
                seed_list,
                budget=budget,
                contour=contour,
                platform=platform,
                on_seed=on_seed,
                executor=ex,
            )
            n_designs = sum(len(m.designs) for m in methods)
            task2 = bar.add_task("measuring", total=n_designs * len(test_cases))

            def step_done(text: str) -> None:
                bar.update(task2, description=f"measured {text}")
                bar.advance(task2)

            result = run_compare(
                methods,
                test_cases,
                samples=samples,
                seed=seed,
                conditions={
                    "budget": f"{optimizer}, {evaluations} evaluations per seed"
                    + ("" if popsize is None else f", popsize {popsize}"),
                    "tuning_seeds": seed_list if methods_asked else None,
                    "tuned_on": target if methods_asked else None,
                    "kv_max_1_per_s": contour.kv() if methods_asked else None,
                    # The tuning times are wall times of tasks on these workers.
                    "tuned_on_executor": (
                        f"{spec.kind}, {spec.workers} worker(s)" if methods_asked else None
                    ),
                },
                progress=step_done,
                executor=ex,
            )
        files = write_compare_report(out_path, result)
    except DesignError as exc:
        fail(str(exc))
    if json_out:
        typer.echo(
            dumps({"ranking": ranking(result), "network": network_verdict(result), "files": files})
        )
        return
    for line in report_lines(result):
        if line.startswith("## Figures"):
            break
        console.print(literal(line), soft_wrap=True)
    err_console.print(f"wrote {literal(out_path)}/" + ", ".join(files), soft_wrap=True)
