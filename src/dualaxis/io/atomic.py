"""Atomic writes: a file through a temporary file and a rename, a directory staged beside
its target and swapped in whole.

A failure (an exception, an interrupt) therefore never leaves a half-written file or a
half-written result directory: the previous content stays as it was.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import DesignError

__all__ = [
    "atomic_file",
    "atomic_write_text",
    "check_output_dir",
    "staged_directory",
]


@contextmanager
def atomic_file(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (its name plus ``suffix``) to write; on
    success it replaces ``path`` in one rename, on failure it is removed."""
    target = Path(path)
    tmp = target.with_name(target.name + suffix)
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    tmp.replace(target)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def check_output_dir(out: Path, marker: str) -> Path:
    """Refuse an output directory that cannot be (re)written, before any work is done.

    ``out`` may not exist yet, be empty, or hold a previous result of the same command
    (recognised by its ``marker`` file, e.g. ``result.json``), which will be replaced.
    Anything else — a file, a non-empty directory of something else, an unwritable
    place — raises :class:`DesignError`. Returns the directory that will hold the
    staging folder.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DesignError(f"--out {out} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not (out / marker).is_file():
        raise DesignError(
            f"--out {out} is a non-empty directory without a previous result ({marker}); "
            "refusing to replace it"
        )
    parent = out.resolve().parent
    probe = parent
    while not probe.exists():
        probe = probe.parent
    try:  # access() says yes to root everywhere: really create (and remove) a folder
        if not probe.is_dir():
            raise OSError("not a directory")
        os.rmdir(tempfile.mkdtemp(prefix=f".{out.name}.probe-", dir=probe))
    except OSError:
        raise DesignError(f"--out {out}: cannot write in {probe}") from None
    return parent


@contextmanager
def staged_directory(out: Path, marker: str) -> Iterator[Path]:
    """Yield an empty temporary folder beside ``out``; on success it *replaces* ``out``
    whole (a previous result is swapped out, never merged with), on failure it is deleted
    and ``out`` is left as it was. See :func:`check_output_dir` for what is refused."""
    out = Path(out)
    parent = check_output_dir(out, marker)
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=parent))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)
    except OSError as exc:
        raise DesignError(f"cannot write to {parent}: {exc.strerror}") from None
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    final = out.resolve()
    if final.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=parent))
        old.rmdir()
        final.rename(old)
        tmp.rename(final)
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(final)
