"""Options shared by several commands: design argument, ``--json``, the optimiser's
population sizes and budget, the specification."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from ..tuning import TuneOptions

__all__ = [
    "DesignArg",
    "JsonOpt",
    "OffspringOpt",
    "ParentsOpt",
    "PopsizeOpt",
    "SpecOvershoot",
    "SpecRise",
    "SpecSSE",
    "SpecSettle",
    "make_fitness",
    "tune_options",
]

DesignArg = Annotated[Path, typer.Argument(help="TOML design file.", show_default=False)]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of tables.")]
ParentsOpt = Annotated[int | None, typer.Option(help="EP parents ω_p (paper: 100).")]
OffspringOpt = Annotated[int | None, typer.Option(help="EP offspring per parent l (paper: 7).")]
PopsizeOpt = Annotated[int | None, typer.Option(help="CMA-ES population size.")]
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


def make_fitness(paper_fitness: bool, rise: float, settle: float, overshoot: float, sse: float):
    """The fitness of ``--paper-fitness`` and the ``--spec-*`` options."""
    from ..fitness import Fitness, Specification

    spec = Specification(rise, settle, overshoot, sse)
    return Fitness.paper(spec=spec) if paper_fitness else Fitness(spec=spec)


def tune_options(
    optimizer: str,
    seed: int,
    generations: int | None,
    evaluations: int | None,
    parents: int | None,
    offspring: int | None,
    popsize: int | None,
) -> TuneOptions:
    """The optimiser, seed and budget options as :func:`dualaxis.tuning.tune` takes them
    (``--parents``, ``--offspring`` are its ``n_parents``, ``n_offspring``)."""
    return {
        "optimizer": optimizer,
        "seed": seed,
        "generations": generations,
        "evaluations": evaluations,
        "n_parents": parents,
        "n_offspring": offspring,
        "popsize": popsize,
    }
