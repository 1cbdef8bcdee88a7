"""``dualaxis evaluate`` and ``dualaxis certify``: one design file, simulated and certified."""

from __future__ import annotations

import typer

from ..errors import DesignError
from ..io.jsonio import dumps, to_jsonable
from .options import DesignArg, JsonOpt
from .output import console, fail, print_evaluation, print_stability

__all__ = ["certify", "evaluate"]


def evaluate(design: DesignArg, json_out: JsonOpt = False) -> None:
    """Simulate a design on its scenario and report axis metrics, contour error and the
    stability certificate."""
    from ..evaluation import evaluate as evaluate_design
    from ..io.design import load_design

    try:
        res = evaluate_design(load_design(design)).to_dict()
    except DesignError as exc:
        fail(str(exc))
    res = {"design": str(design), **res}
    if json_out:
        typer.echo(dumps(res))
    else:
        console.print(f"[bold]{design}[/]")
        print_evaluation(to_jsonable(res))


def certify(design: DesignArg, json_out: JsonOpt = False) -> None:
    """Report the stability certificate alone (nominal stability, ‖H‖∞, γ_c, g1–g3,
    loop gain)."""
    from ..evaluation import certify_design
    from ..io.design import load_design

    try:
        st = certify_design(load_design(design)).to_dict(0)
    except DesignError as exc:
        fail(str(exc))
    if json_out:
        typer.echo(dumps({"design": str(design), "stability": st}))
    else:
        console.print(f"[bold]{design}[/]")
        print_stability(to_jsonable(st))
