"""Run directories: what ``dualaxis tune`` and ``dualaxis schedule`` write, atomically.

Everything is first written into a hidden temporary folder beside the target and moved
into place only when complete (:func:`dualaxis.io.atomic.staged_directory`), so an
interrupted or failed run never leaves a half-written result.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..kernel import run as simulate_run
from .atomic import staged_directory
from .design import save_design
from .figures import (
    contour_error_figure,
    fitness_history_figure,
    save_png,
    schedule_figure,
    step_response_figure,
)
from .jsonio import dumps

__all__ = [
    "comparison_rows",
    "write_schedule_run",
    "write_tune_run",
]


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


def write_schedule_run(out: Path, schedule, results: list[dict]) -> None:
    """Write ``table1.csv``, ``schedule.json``, ``results.json`` (per angle) and
    ``schedule.png`` into ``out``."""
    with staged_directory(out, "schedule.json") as tmp:
        schedule.to_csv(tmp / "table1.csv")
        schedule.to_json(tmp / "schedule.json")
        (tmp / "results.json").write_text(dumps(results) + "\n", encoding="utf-8")
        save_png(schedule_figure(schedule), tmp / "schedule.png")
