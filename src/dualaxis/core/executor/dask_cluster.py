"""The ``dask`` executor (:mod:`dualaxis.core.executor`): ``dask.distributed``, the
optional extra ``pip install dualaxis[dask]``. Imported only when asked for."""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Sequence
from typing import Any

from dualaxis.core.errors import DesignError
from dualaxis.core.executor.spec import Executor, ExecutorSpec, scoped_environment

__all__ = ["DaskExecutor"]

#: dask settings of a started cluster (its nannies hand this process's configuration to
#: the workers they start): no statistical profiler (it samples the task thread every
#: 10 ms) and the event loops' housekeeping every 1-2 s instead of every 20-500 ms. Each
#: wake-up takes the GIL from the task thread. An idle 2-worker cluster burnt 0.13 CPU s
#: per s with dask's defaults (0.08 in the workers, 0.05 here), 0.017 with these. And
#: without dask's ``MALLOC_TRIM_THRESHOLD_`` (65536) for the workers: setting it turns
#: off glibc's adaptive mmap threshold, so every array of 128 kB or more (a simulated
#: series, the kernel's outputs) would be a fresh mmap whose pages fault in at each use.
QUIET: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
}


class DaskExecutor(Executor):
    """A ``dask.distributed`` client: of a ``LocalCluster`` it starts (closed with the
    executor) or of the cluster at ``spec.scheduler``."""

    def __init__(self, spec: ExecutorSpec) -> None:
        from dask.distributed import Client, LocalCluster

        self.spec = spec
        self._cluster: Any = None
        self.client: Any = None
        try:
            if spec.scheduler is not None:
                self.client = Client(spec.scheduler, timeout="10s")
            else:
                import dask

                # Worker processes get the thread variables at every (re)start.
                variables = spec.environment()
                env = {"env": variables} if spec.processes else {}
                with scoped_environment(variables), dask.config.set(QUIET):
                    self._cluster = LocalCluster(
                        n_workers=spec.workers,
                        threads_per_worker=1,
                        processes=spec.processes,
                        dashboard_address=":0",  # any free port: never a running cluster's
                        # Failures reach the caller as exceptions (one DesignError
                        # line); the scheduler's own ERROR log of them would be a second.
                        silence_logs=logging.CRITICAL,
                        # A task whose worker died is rerun ``retries`` times, as on
                        # ``local``; then KilledWorker (a joined cluster: its own setting).
                        scheduler_kwargs={"allowed_failures": spec.retries},
                        **env,
                    )
                self.client = Client(self._cluster)
        except (OSError, TimeoutError) as exc:
            self.close()
            where = spec.scheduler or "a LocalCluster"
            raise DesignError(f"cannot reach the dask scheduler at {where}: {exc}") from None

    def map(
        self,
        fn: Callable[[Any], Any],
        items: Sequence[Any],
        on_result: Callable[[int, Any], None] | None = None,
    ) -> list[Any]:
        from dask.distributed import as_completed

        items = list(items)
        if not items:
            return []
        # pure=False: every map runs its tasks afresh (no result cached by key).
        futures = self.client.map(fn, items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        done: dict[int, Any] = {}
        try:
            for fut in as_completed(futures):
                i = index[fut.key]
                try:
                    done[i] = fut.result()
                except Exception as exc:
                    if type(exc).__name__ == "KilledWorker":
                        raise DesignError(_killed_message(exc, i, len(items))) from None
                    raise
                if on_result is not None:
                    on_result(i, done[i])
        except BaseException:
            self.client.cancel(futures, force=True)
            self.close()
            raise
        return [done[i] for i in range(len(items))]

    def close(self) -> None:
        client = getattr(self, "client", None)
        if client is not None:
            with contextlib.suppress(Exception):
                client.close()
            self.client = None
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()
            self._cluster = None


def _killed_message(exc: Exception, i: int, n: int) -> str:
    """One line for dask's ``KilledWorker``: which item, how often it was retried, where."""
    retries = getattr(exc, "allowed_failures", None)
    last = getattr(getattr(exc, "last_worker", None), "address", None)
    again = f"each of its {retries} retries" if isinstance(retries, int) else "its retries"
    where = f", the last on {last}" if last else ""
    return (
        f"a dask worker died running item {i} of {n}, and so did {again}{where}: "
        "see the workers' logs (memory, a crash in compiled code)"
    )
