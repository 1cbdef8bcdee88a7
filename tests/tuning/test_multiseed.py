"""``run_seeds`` (dualaxis.tuning.multiseed): a seeded run's results in item order, the
same on any executor, with the kernel threads each task should have; a joined
cluster's workers keep their own."""

from __future__ import annotations

import os

import numpy as np

from dualaxis.core.executor import ExecutorSpec, open_executor
from dualaxis.simulation.kernel.threads import get_threads, set_threads
from dualaxis.tuning.multiseed import run_seeds


def seeded_draw(seed: int) -> tuple[list[float], int, int]:
    """A seeded computation (what a tune of one seed is, in small): its numbers, the
    kernel threads it ran with and the process."""
    rng = np.random.default_rng(seed)
    return rng.standard_normal(3).tolist(), get_threads(), os.getpid()


def test_run_seeds_in_this_process_in_order():
    seen: list[int] = []
    out = run_seeds(seeded_draw, [3, 1, 2], on_result=lambda i, r: seen.append(i))
    assert seen == [0, 1, 2] and {r[2] for r in out} == {os.getpid()}
    for s, r in zip([3, 1, 2], out, strict=True):
        assert r[0] == np.random.default_rng(s).standard_normal(3).tolist()
    assert run_seeds(seeded_draw, [3], ExecutorSpec()) == out[:1]  # a spec is opened here


def test_run_seeds_on_dask_is_the_same_and_sets_the_threads(dask_cluster):
    from dask.distributed import Client

    here = run_seeds(seeded_draw, [5, 6, 7])
    joined = ExecutorSpec("dask", scheduler=dask_cluster.scheduler_address)
    assert joined.task_threads() is None  # its workers were started with 1 thread each
    with open_executor(joined) as ex:
        there = run_seeds(seeded_draw, [5, 6, 7], ex)
        assert [r[0] for r in there] == [r[0] for r in here]
        assert {r[1] for r in there} == {1} and os.getpid() not in {r[2] for r in there}
    told = ExecutorSpec("dask", scheduler=dask_cluster.scheduler_address, threads=2)
    assert {r[1] for r in run_seeds(seeded_draw, [5, 6], told)} == {2}
    with Client(dask_cluster) as client:  # the session's workers back to their one thread
        client.run(set_threads, 1)
