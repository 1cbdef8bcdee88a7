"""The ``dualaxis`` command line: a thin layer over the Python API.

Every command turns bad input into one line on stderr (``error: ...``) and exit
status 2; it never prints a traceback and never leaves a half-written result file.
"""

from __future__ import annotations

import sys

import typer

from ..errors import DesignError
from .evaluate import certify, evaluate
from .output import err_console
from .reproduce import reproduce
from .schedule import schedule
from .tune import tune

__all__ = ["app", "main"]

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Robust contour-error control design for dual-axis (X-Y) motion platforms.",
    pretty_exceptions_enable=False,
)
for command in (evaluate, certify, tune, schedule, reproduce):
    app.command()(command)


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
