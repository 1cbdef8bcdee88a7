"""The ``dualaxis`` command line (``dualaxis = "dualaxis.cli:main"``).

:mod:`.app` builds the typer ``app`` from one module per command (:mod:`.evaluate` for
``evaluate`` and ``certify``, :mod:`.tune`, :mod:`.schedule`, :mod:`.reproduce`);
:mod:`.output` prints, :mod:`.options` holds the options several commands share.

This module imports nothing itself, so that :func:`main` can catch a Ctrl-C that comes
while the command line is still importing (typer, rich, numpy): it exits with 130 and
``interrupted`` instead of a traceback.
"""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["app", "main"]


def main() -> None:
    """Console-script entry point (see :func:`dualaxis.cli.app.main`)."""
    try:
        from .app import main as run
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        sys.exit(130)
    run()


def __getattr__(name: str) -> Any:
    if name == "app":
        from .app import app

        return app
    raise AttributeError(f"module 'dualaxis.cli' has no attribute {name!r}")
