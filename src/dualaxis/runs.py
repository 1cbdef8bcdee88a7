"""Run directories: what ``dualaxis tune`` and ``dualaxis schedule`` write, atomically.

Everything is first written into a hidden temporary folder beside the target and moved
into place only when complete, so an interrupted or failed run never leaves a
half-written result.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .design import save_design
from .errors import DesignError
from .figures import (
    contour_error_figure,
    fitness_history_figure,
    save_png,
    schedule_figure,
    step_response_figure,
)
from .jsonio import dumps
from .simulation import simulate as simulate_run

if TYPE_CHECKING:
    from .tuning import AngleResult

__all__ = [
    "check_output_dir",
    "comparison_rows",
    "staged_directory",
    "write_schedule_run",
    "write_tune_run",
]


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
def staged_directory(out: Path, marker: str):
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


def _um(v):
    return None if v is None else 1e6 * v


def comparison_rows(results: dict) -> list[tuple[str, list]]:
    """Rows ``(label, [value per run])`` comparing tuned designs (``{name: result dict}``)."""

    def col(f):
        return [f(r) for r in results.values()]

    return [
        ("contour error max (µm)", col(lambda r: _um(r["contour_error"]["max"]))),
        ("contour error RMS (µm)", col(lambda r: _um(r["contour_error"]["rms"]))),
        ("contour error IAE (µm·s)", col(lambda r: _um(r["contour_error"]["iae"]))),
        ("X rise time (s)", col(lambda r: r["axes"]["x"]["rise_time"])),
        ("Y rise time (s)", col(lambda r: r["axes"]["y"]["rise_time"])),
        ("X overshoot (%)", col(lambda r: r["axes"]["x"]["overshoot"])),
        ("Y overshoot (%)", col(lambda r: r["axes"]["y"]["overshoot"])),
        ("X steady-state error (µm)", col(lambda r: _um(r["axes"]["x"]["steady_state_error"]))),
        ("Y steady-state error (µm)", col(lambda r: _um(r["axes"]["y"]["steady_state_error"]))),
        ("fitness Ō", col(lambda r: r["fitness"]["O_bar"])),
        ("specification met", col(lambda r: r["spec"]["met"])),
        ("g1, g2, g3 < 1 (certified)", col(lambda r: r["certified"])),
        ("run time (s)", col(lambda r: r["run_time"])),
    ]


def write_tune_run(out: Path, runs: dict) -> dict:
    """Write a tuning run: for the main result (the last of ``runs``, ``{name: TuneResult}``)
    ``design.toml`` and ``result.json`` in ``out``; for each earlier one (a baseline) the
    same in ``out/<name>/``; figures of all of them side by side. Returns the main
    result's dict."""
    names = list(runs)
    main = names[-1]
    dicts = {n: runs[n].to_dict() for n in names}
    if len(names) > 1:
        dicts[main]["compared_with"] = {
            n: {"dir": n, "contour_error": dicts[n]["contour_error"]} for n in names[:-1]
        }
    sims = {}
    for n, r in runs.items():
        with np.errstate(all="ignore"):
            sims[n] = simulate_run(r.problem.system, r.params[None, :], r.problem.scenario)
    with staged_directory(out, "result.json") as tmp:
        for n, r in runs.items():
            d = tmp if n == main else tmp / n
            d.mkdir(exist_ok=True)
            save_design(r.design, d / "design.toml")
            (d / "result.json").write_text(dumps(dicts[n]) + "\n", encoding="utf-8")
        r = runs[main]
        spec = r.problem.fitness.spec
        s = r.problem.system
        save_png(step_response_figure(sims, "x", spec, s.plant_x.name), tmp / "step_x.png")
        save_png(step_response_figure(sims, "y", spec, s.plant_y.name), tmp / "step_y.png")
        save_png(contour_error_figure(sims), tmp / "contour_error.png")
        save_png(
            fitness_history_figure({n: dicts[n]["history"] for n in names}), tmp / "fitness.png"
        )
    return dicts[main]


def write_schedule_run(out: Path, schedule, results: Sequence[AngleResult]) -> None:
    """Write ``table1.csv``, ``schedule.json``, ``results.json`` (per angle) and
    ``schedule.png`` into ``out``."""
    with staged_directory(out, "schedule.json") as tmp:
        schedule.to_csv(tmp / "table1.csv")
        schedule.to_json(tmp / "schedule.json")
        rows = [r.to_dict() for r in results]
        (tmp / "results.json").write_text(dumps(rows) + "\n", encoding="utf-8")
        save_png(schedule_figure(schedule), tmp / "schedule.png")
