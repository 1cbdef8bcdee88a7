"""The ``dualaxis`` command line: a thin layer over the Python API.

Every command turns bad input into one line on stderr (``error: ...``) and exit
status 2 — usage errors of the option parser included — and never prints a traceback
or leaves a half-written result. Ctrl-C (SIGINT) prints ``interrupted`` and exits with
130, SIGTERM prints ``terminated`` and exits with 143; either way worker processes are
stopped and no partial output is left (a staged result directory is removed).
"""

from __future__ import annotations

import contextlib
import signal
import sys
import warnings
from collections.abc import Iterator
from typing import Annotated, Any

import typer
from typer.core import TyperCommand, TyperGroup

from dualaxis.cli.compare import compare
from dualaxis.cli.contour import contour
from dualaxis.cli.evaluate import certify, evaluate
from dualaxis.cli.export import export
from dualaxis.cli.output import err_console, error_line, literal
from dualaxis.cli.pareto import pareto
from dualaxis.cli.reproduce import reproduce
from dualaxis.cli.robustness import robustness
from dualaxis.cli.schedule import schedule
from dualaxis.cli.tune import tune
from dualaxis.core.errors import DesignError
from dualaxis.core.exit_freeze import freeze_heap_at_exit

__all__ = ["Terminated", "app", "main"]

#: Exit statuses: Ctrl-C and SIGTERM, as a shell reports them (128 + signal number).
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by the SIGTERM handler: unwinds like Ctrl-C (workers
    stopped, staging removed) but reports ``terminated`` and exits with 143."""


def _flag_metavar(param: Any) -> None:
    # A flag takes no value: show none in --help (typer would show "<bool>").
    if getattr(param, "is_flag", False) and param.metavar is None:
        param.metavar = ""


class _Command(TyperCommand):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for p in self.params:
            _flag_metavar(p)

    def get_help_option(self, ctx: Any) -> Any:
        opt = super().get_help_option(ctx)
        if opt is not None:
            _flag_metavar(opt)
        return opt


@contextlib.contextmanager
def _signals() -> Iterator[list[bool]]:
    """SIGTERM raises :class:`Terminated` in the main thread while a command runs (the
    previous handler is restored afterwards); yields a flag list set when it fired."""
    fired: list[bool] = []

    def on_term(signum: int, frame: Any) -> None:
        fired.append(True)
        raise Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, on_term)
    except ValueError:  # not the main thread: leave signals alone
        yield fired
        return
    try:
        yield fired
    finally:
        signal.signal(signal.SIGTERM, previous)


def interrupt_behind(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C or SIGTERM behind ``exc``: a signal that lands while a compiled (numba)
    function returns surfaces as ``SystemError: ... returned a result with an exception
    set``, the interrupt as its cause. ``None``: a real error."""
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            return seen
        seen = seen.__cause__ or seen.__context__
    return None


def _error_line(message: str, code: int) -> int:
    error_line(message)
    return code


def _parser_exceptions() -> tuple[Any, Any, Any, Any]:
    """The option parser's exception classes: typer >= 0.24 vendors click, older typer
    uses the click package."""
    import importlib

    try:
        ce: Any = importlib.import_module("typer._click.exceptions")
        abort = importlib.import_module("typer.exceptions").Abort
    except ImportError:  # pragma: no cover - older typer
        ce = importlib.import_module("click.exceptions")
        abort = ce.Abort
    # No such class: a name that matches nothing.
    no_args = getattr(ce, "NoArgsIsHelpError", None) or type("_Never", (Exception,), {})
    return abort, ce.ClickException, no_args, ce.UsageError


class _Group(TyperGroup):
    """The command group, with one error line for usage errors and the interrupt rules."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for p in self.params:
            _flag_metavar(p)

    def get_help_option(self, ctx: Any) -> Any:
        opt = super().get_help_option(ctx)
        if opt is not None:
            _flag_metavar(opt)
        return opt

    def main(  # type: ignore[override]
        self,
        args: Any = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        Abort, ClickException, NoArgsIsHelpError, UsageError = _parser_exceptions()
        code = 0
        with _signals() as terminated, warnings.catch_warnings():
            # numpy's overflow warnings and the like are not for the user: every command
            # checks its results and says what is wrong in its own words.
            warnings.simplefilter("ignore")
            try:
                rv = super().main(
                    args=args,
                    prog_name=prog_name,
                    complete_var=complete_var,
                    standalone_mode=False,
                    **extra,
                )
                code = rv if isinstance(rv, int) and not isinstance(rv, bool) else 0
            except NoArgsIsHelpError as exc:
                err_console.file.write(exc.format_message() + "\n")
                code = 2
            except UsageError as exc:
                hint = "" if exc.ctx is None else f" (see '{exc.ctx.command_path} --help')"
                code = _error_line(exc.format_message() + hint, exc.exit_code)
            except ClickException as exc:
                code = _error_line(exc.format_message(), exc.exit_code)
            except DesignError as exc:  # raised outside a command's own handler
                code = _error_line(str(exc), 2)
            except Abort:
                code = EXIT_INTERRUPTED
            except KeyboardInterrupt:  # raised outside typer's own handler
                code = EXIT_INTERRUPTED
            except SystemError as exc:
                if interrupt_behind(exc) is None:
                    raise
                code = EXIT_INTERRUPTED
            if terminated:
                code = EXIT_TERMINATED
            if code in (EXIT_INTERRUPTED, EXIT_TERMINATED):
                err_console.print("terminated" if terminated else "interrupted")
        if standalone_mode:
            sys.exit(code)
        return code


app = typer.Typer(
    cls=_Group,
    add_completion=False,
    no_args_is_help=True,
    help="Robust contour-error control design for dual-axis (X-Y) motion platforms.",
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        from dualaxis._version import package_version

        __version__ = package_version()

        typer.echo(f"dualaxis {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Show the version and exit."
        ),
    ] = False,
) -> None:
    """Robust contour-error control design for dual-axis (X-Y) motion platforms."""
    _check_environment()


#: Environment variables read as a positive number of threads (kernel, numba).
THREAD_VARIABLES = ("DUALAXIS_THREADS", "NUMBA_NUM_THREADS")


def _check_environment() -> None:
    """Refuse a thread count in the environment that is not a positive integer: it
    would be ignored silently (the kernel then takes the CPU count)."""
    import os

    for var in THREAD_VARIABLES:
        v = os.environ.get(var, "").strip()
        if v and not (v.isdigit() and int(v) >= 1):
            raise DesignError(f"{var}={v!r} is not a positive integer (threads per kernel launch)")


for command in (
    evaluate,
    certify,
    tune,
    schedule,
    reproduce,
    contour,
    export,
    robustness,
    compare,
    pareto,
):
    app.command(cls=_Command)(command)


def main() -> None:
    """Console-script entry point: no traceback ever reaches the user."""
    freeze_heap_at_exit()
    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover - the group handles it; a last resort
        err_console.print("interrupted")
        sys.exit(EXIT_INTERRUPTED)
    except DesignError as exc:  # pragma: no cover - the group handles it; a last resort
        sys.exit(_error_line(str(exc), 2))
    except Exception as exc:  # pragma: no cover - a bug; still no traceback for the user
        if interrupt_behind(exc) is not None:
            err_console.print("interrupted")
            sys.exit(EXIT_INTERRUPTED)
        err_console.print(
            f"internal error: {type(exc).__name__}: {literal(exc)} "
            "(please report this with the design file)",
            soft_wrap=True,
        )
        sys.exit(70)
