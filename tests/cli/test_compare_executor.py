"""``dualaxis compare`` on the executors: the tuned designs and every figure the same bits
in this process and on a real dask ``LocalCluster`` of 2 workers (local x2 is the same
``map_runs`` on a process pool: ``benchmarks/bench_compare_executor.py`` checks its bits;
its spawn costs ~10 s here); a dask worker that dies on every try retried, then reported
in one line with exit 2 and no output. The dask tests skip only without the dask extra
(``tests/conftest.py::dask_cluster``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dualaxis.cli import app

ROOT = Path(__file__).resolve().parents[2]
STIFF = ROOT / "examples" / "xy-pid-stiff.toml"
#: Two methods, two seeds, a tiny budget; a small circle and two machines of the set.
TINY = ("--tune", "none,koren", "--seeds", "1,2", "--evaluations", "4", "--popsize", "4")
TINY += ("--radius", "5mm", "--samples", "3")


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def figures(out: Path) -> list[dict]:
    """``result.json``'s rows (floats as ``repr``: every bit) without the tuning wall time
    (the one measured, not computed, figure)."""
    rows = json.loads((out / "result.json").read_text())["rows"]
    for r in rows:
        assert r.pop("tuning_time_s") > 0
    return rows


def designs(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "designs").iterdir())}


@pytest.mark.slow
def test_compare_tune_is_the_same_bits_on_any_executor(dask_cluster, tmp_path):
    outs = {
        "local1": (),
        "dask": ("--executor", "dask", "--scheduler", dask_cluster.scheduler_address),
    }
    for name, opts in outs.items():
        r = run("compare", *TINY, *opts, "--out", tmp_path / name)
        assert r.exit_code == 0, r.output
    ref = figures(tmp_path / "local1")
    # In method, seed order whatever order the tasks finished in.
    assert [(r["method"], r["seed"]) for r in ref] == [
        (m, s) for m in ("none", "koren") for s in (1, 2)
    ]
    files = designs(tmp_path / "local1")
    assert len(files) == 4 and files["none-seed1.toml"] != files["none-seed2.toml"]
    assert ref[0]["max_contour_error_m"] != ref[1]["max_contour_error_m"]  # the seeds differ
    assert any(r["p50_max_contour_error_m"] is not None for r in ref)  # the set was measured
    assert figures(tmp_path / "dask") == ref
    assert designs(tmp_path / "dask") == files


def die_every_time(marker: str, job: object) -> None:
    """A task that kills its worker process (as a segfault or the OOM killer would),
    after noting in ``marker`` that it ran."""
    with open(marker, "a") as f:
        f.write(f"{os.getpid()}\n")
    os._exit(3)


#: ``dualaxis compare`` in a fresh process whose measurement task is
#: :func:`die_every_time` (the executor pickles it by reference to this module, which
#: the workers import: it is on their path), so that its whole stderr is the command's.
KILLER = """
import functools, sys
sys.path.insert(0, {here!r})
import test_compare_executor as t
import dualaxis.tuning.comparison as comparison
comparison.measure_run = functools.partial(t.die_every_time, {marker!r})
from dualaxis.cli import app
app({args!r}, prog_name="dualaxis")
"""


def warm_worker() -> None:
    """Import what unpickling the task needs, so that a worker dies as soon as it runs it."""
    import dualaxis.tuning.comparison  # noqa: F401


def test_a_dask_worker_that_dies_is_retried_then_reported(dask_cluster, tmp_path):
    from dask.distributed import Client

    marker, out = tmp_path / "ran", tmp_path / "o"
    # The session's cluster (up already; its scheduler allows one retry, as a started
    # cluster's does): the task kills one worker, is retried on the other, kills it too.
    args = [str(STIFF), "--samples", "0", "--executor", "dask"]
    args = ["compare", *args, "--scheduler", dask_cluster.scheduler_address, "--out", str(out)]
    code = KILLER.format(here=str(Path(__file__).parent), marker=str(marker), args=args)
    with Client(dask_cluster) as client:  # both workers import the task now, side by side
        client.run(warm_worker)
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert r.returncode == 2, r.stderr
    lines = (r.stdout + r.stderr).strip().splitlines()
    assert len(lines) == 1, r.stderr  # no traceback, no log line of dask's
    assert "a dask worker died running item 0 of 1, and so did each of its 1 retries" in lines[0]
    pids = marker.read_text().split()
    assert len(pids) == 2 and pids[0] != pids[1]  # retried once, on another worker
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ran"]  # no output, not even staged
    dask_cluster.wait_for_workers(2, timeout=60)  # the nannies restart them for the next test
