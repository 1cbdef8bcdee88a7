"""Options shared by several commands: design argument, ``--json``, the specification."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = [
    "DesignArg",
    "JsonOpt",
    "SpecOvershoot",
    "SpecRise",
    "SpecSSE",
    "SpecSettle",
    "make_fitness",
]

DesignArg = Annotated[Path, typer.Argument(help="TOML design file.", show_default=False)]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of tables.")]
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
