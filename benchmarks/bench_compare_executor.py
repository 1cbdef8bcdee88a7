"""``dualaxis compare --tune`` wall time against the executor and its worker count.

The command: two methods (``none``, ``koren``) tuned with two seeds each on a tiny
budget, then every design measured on the circle, nominal and over ``--samples``
machines of the ``paper-xy`` set. It runs as a whole command in a fresh process (imports,
the executor's start and shutdown included: what a user waits for), once per
configuration and repeat:

``local x1``  the tasks one after the other in the command's process;
``local x2``  two spawned worker processes, one kernel thread each;
``dask x2``   a ``LocalCluster`` of two worker processes, one kernel thread each.

Printed per run: the wall time, the CPU time of the command and all its worker processes
(user + system, ``RUSAGE_CHILDREN``), the 1-min load average before it. Then the median
of the repeats per configuration, and whether every configuration gave the same bits
(``result.json``'s rows without the tuning wall time, and every tuned design's file).
The repeats rotate the configurations' order, so that a load change does not favour
one of them. Run it as::

    nice -n 10 python benchmarks/bench_compare_executor.py --repeats 2
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CONFIGS = {
    "local x1": ("--executor", "local", "--workers", "1"),
    "local x2": ("--executor", "local", "--workers", "2"),
    "dask x2": ("--executor", "dask", "--workers", "2"),
}


def command(args: argparse.Namespace, out: Path, opts: tuple[str, ...]) -> list[str]:
    tiny = ["--evaluations", str(args.evaluations), "--popsize", str(args.popsize)]
    tiny += ["--radius", args.radius, "--samples", str(args.samples)]
    base = [sys.executable, "-m", "dualaxis", "compare", "--tune", "none,koren"]
    return [*base, "--seeds", "1,2", *tiny, *opts, "--out", str(out)]


def fingerprint(out: Path) -> str:
    """Everything computed (not measured) of a run: the rows less the tuning wall time,
    and the tuned designs' files."""
    rows = json.loads((out / "result.json").read_text())["rows"]
    for r in rows:
        r.pop("tuning_time_s")
    files = {p.name: p.read_text() for p in sorted((out / "designs").iterdir())}
    return json.dumps([rows, files], sort_keys=True)


def run_once(args: argparse.Namespace, name: str, out: Path) -> dict:
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(command(args, out, CONFIGS[name]), capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{name} failed ({done.returncode}): {done.stderr.strip()}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall": wall, "cpu": cpu, "load": load, "bits": fingerprint(out)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--evaluations", type=int, default=40)
    ap.add_argument("--popsize", type=int, default=8)
    ap.add_argument("--radius", default="10mm")
    ap.add_argument("--samples", type=int, default=8)
    args = ap.parse_args()
    print(
        f"compare --tune none,koren --seeds 1,2 --evaluations {args.evaluations} --popsize "
        f"{args.popsize} --radius {args.radius} --samples {args.samples} (paper-xy, circle at "
        f"2 m/min, 1 kHz); cpus {len(os.sched_getaffinity(0))}, load {os.getloadavg()}",
        flush=True,
    )
    names = list(CONFIGS)
    runs: dict[str, list[dict]] = {n: [] for n in names}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):
            order = names[rep % len(names) :] + names[: rep % len(names)]
            for name in order:
                r = run_once(args, name, Path(tmp) / f"{name.replace(' ', '')}-{rep}")
                runs[name].append(r)
                same = r["bits"] == runs[names[0]][0]["bits"] if runs[names[0]] else None
                print(
                    f"repeat {rep} {name}: wall {r['wall']:6.2f} s  cpu {r['cpu']:6.2f} s  "
                    f"load {r['load']:5.2f}  same bits as local x1: {same}",
                    flush=True,
                )
    same = len({r["bits"] for rs in runs.values() for r in rs}) == 1
    print(f"\nmedian (min) of {args.repeats} repeats, s; every run the same bits: {same}")
    print("| executor | wall | cpu | load at start |")
    print("|---|---|---|---|")
    for name, rs in runs.items():
        w, c = [r["wall"] for r in rs], [r["cpu"] for r in rs]
        loads = ", ".join(f"{r['load']:.1f}" for r in rs)
        print(
            f"| {name} | {statistics.median(w):.2f} ({min(w):.2f}) | "
            f"{statistics.median(c):.2f} ({min(c):.2f}) | {loads} |"
        )
    med = {n: statistics.median(r["wall"] for r in rs) for n, rs in runs.items()}
    print(
        f"\nwall medians: local x2 / local x1 {med['local x2'] / med['local x1']:.2f}, "
        f"dask x2 / local x2 {med['dask x2'] / med['local x2']:.2f}"
    )


if __name__ == "__main__":
    main()
