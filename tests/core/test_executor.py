"""The executors (dualaxis.core.executor): ordered results equal to a plain loop for any
executor and worker count, a dying worker retried or reported, an interrupted map
stopping its tasks, bad specs refused in one line. The dask tests use one real
LocalCluster (the session's ``dask_cluster``) and skip only without the dask extra."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from dualaxis.core.errors import DesignError
from dualaxis.core.executor import ExecutorSpec, chunks, dask_available, open_executor


def square_with_pid(x: int) -> tuple[int, int, str | None]:
    return x * x, os.getpid(), os.environ.get("DUALAXIS_THREADS")


def die_once(arg: tuple[str, int]) -> int:
    """Kill the worker process the first time (a marker file remembers), then succeed."""
    marker, x = arg
    if x == 1 and not Path(marker).exists():
        Path(marker).write_text("died")
        os._exit(3)
    return 10 * x


def die_always(x: int) -> int:
    if x == 1:
        os._exit(3)
    return x


def slow_unless_first(x: int) -> int:
    if x > 0:
        time.sleep(30.0)
    return os.getpid()


def test_chunks_depend_on_n_and_size_only():
    parts = chunks(53, 25)
    assert [len(p) for p in parts] == [25, 25, 3]
    assert [i for p in parts for i in p] == list(range(53))
    with pytest.raises(DesignError, match="chunk size"):
        chunks(3, 0)


@pytest.mark.parametrize(
    ("kwargs", "msg"),
    [
        ({"kind": "spark"}, "--executor 'spark' is not one of local, dask"),
        ({"workers": 0}, "--workers must be an integer from 1"),
        ({"workers": True}, "--workers must be an integer from 1"),
        ({"threads": 0}, "--threads must be an integer from 1"),
        ({"scheduler": "tcp://127.0.0.1:1"}, "use it with --executor dask"),
        ({"retries": -1}, "retries must be"),
    ],
)
def test_bad_specs_are_one_clear_error(kwargs, msg):
    with pytest.raises(DesignError) as exc:
        ExecutorSpec(**kwargs)
    assert msg in str(exc.value) and "\n" not in str(exc.value)


def test_threads_per_worker_keep_workers_times_threads_within_the_cpus():
    cpus = len(os.sched_getaffinity(0))
    for w in (1, 2, 3, 8):
        spec = ExecutorSpec("local", w)
        assert spec.worker_threads() == max(1, cpus // w)
        assert w * spec.worker_threads() <= max(cpus, w)
    assert ExecutorSpec("local", 1).task_threads() is None  # this process keeps its own
    assert ExecutorSpec("local", 2, threads=1).environment()["DUALAXIS_THREADS"] == "1"


def test_local_results_are_ordered_and_the_workers_get_their_threads():
    items = list(range(7))
    seen: list[int] = []
    with open_executor(ExecutorSpec("local", 1)) as ex:
        one = ex.map(square_with_pid, items, lambda i, r: seen.append(i))
    assert [r[0] for r in one] == [x * x for x in items] and seen == items
    assert {r[1] for r in one} == {os.getpid()}  # one worker: this process
    with open_executor(ExecutorSpec("local", 2, threads=1)) as ex:
        two = ex.map(square_with_pid, items)
    assert [r[0] for r in two] == [r[0] for r in one]
    assert os.getpid() not in {r[1] for r in two}
    assert {r[2] for r in two} == {"1"}  # workers x threads <= cores


def test_local_worker_that_dies_is_retried_then_reported(tmp_path):
    marker = str(tmp_path / "died")
    with open_executor(ExecutorSpec("local", 2, threads=1)) as ex:
        out = ex.map(die_once, [(marker, x) for x in range(4)])
    assert out == [0, 10, 20, 30] and Path(marker).exists()
    with open_executor(ExecutorSpec("local", 2, threads=1, retries=1)) as ex:
        with pytest.raises(DesignError, match=r"a worker process died 2 time\(s\)"):
            ex.map(die_always, list(range(4)))


def test_local_interrupt_stops_the_workers():
    def interrupt(i, pid):
        interrupt.pid = pid
        raise KeyboardInterrupt

    t0 = time.monotonic()
    with open_executor(ExecutorSpec("local", 2, threads=1)) as ex:
        with pytest.raises(KeyboardInterrupt):
            ex.map(slow_unless_first, [0, 1, 2], interrupt)
    assert time.monotonic() - t0 < 20.0  # not the 30 s tasks
    with pytest.raises(ProcessLookupError):  # the worker was terminated
        for _ in range(50):
            os.kill(interrupt.pid, 0)
            time.sleep(0.1)


def test_dask_needs_its_extra_or_says_how_to_install_it(monkeypatch):
    if not dask_available():
        with pytest.raises(DesignError, match=r"pip install 'dualaxis\[dask\]'"):
            ExecutorSpec("dask")
        return
    import dualaxis.core.executor.spec as mod

    monkeypatch.setattr(mod, "dask_available", lambda: False)
    with pytest.raises(DesignError, match=r"pip install 'dualaxis\[dask\]'"):
        ExecutorSpec("dask")


def test_dask_results_equal_the_local_ones(dask_cluster):
    items = list(range(9))
    spec = ExecutorSpec("dask", scheduler=dask_cluster.scheduler_address)
    with open_executor(spec) as ex:
        out = ex.map(square_with_pid, items)
    assert [r[0] for r in out] == [x * x for x in items]
    assert {r[2] for r in out} == {"1"}  # the cluster's workers run one kernel thread
    assert os.getpid() not in {r[1] for r in out}


def test_dask_worker_that_dies_is_retried(dask_cluster, tmp_path):
    marker = str(tmp_path / "died")
    spec = ExecutorSpec("dask", scheduler=dask_cluster.scheduler_address)
    with open_executor(spec) as ex:
        out = ex.map(die_once, [(marker, x) for x in range(4)])
    assert out == [0, 10, 20, 30] and Path(marker).exists()
    dask_cluster.wait_for_workers(2, timeout=30)  # the nanny restarted it


def test_dask_interrupt_cancels_the_clusters_tasks(dask_cluster):
    from dask.distributed import Client

    def interrupt(i, pid):
        raise KeyboardInterrupt

    spec = ExecutorSpec("dask", scheduler=dask_cluster.scheduler_address)
    t0 = time.monotonic()
    with open_executor(spec) as ex:
        with pytest.raises(KeyboardInterrupt):
            ex.map(slow_unless_first, [0, 1, 2], interrupt)
    assert time.monotonic() - t0 < 20.0
    with Client(dask_cluster) as c:
        for _ in range(100):  # the scheduler forgets the cancelled tasks
            if c.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)) == 0:
                break
            time.sleep(0.1)
        assert c.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)) == 0


def test_dask_in_process_cluster_starts_and_closes(tmp_path):
    pytest.importorskip(
        "dask.distributed", reason="the dask extra is not installed: pip install 'dualaxis[dask]'"
    )
    with open_executor(ExecutorSpec("dask", 2, processes=False, retries=2)) as ex:
        cluster = ex._cluster  # type: ignore[attr-defined]
        assert ex.map(abs, [-3, 2, -1]) == [3, 2, 1]
        assert cluster.scheduler.allowed_failures == 2  # a dead worker's task: 2 reruns
    assert ex._cluster is None and cluster.status.name == "closed"  # type: ignore[attr-defined]
