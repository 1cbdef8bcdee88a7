"""Executors for the parallel layers: one ``map`` over large batches, ordered results.

The schedule's angles, the robustness Monte Carlo's chunks of samples, ``compare``'s
designs and multi-seed benchmarks are embarrassingly parallel: a list of independent
tasks, each a large batch (an angle's whole tune, a few dozen machines in one kernel
call), never one task per candidate. :func:`open_executor` gives an :class:`Executor`
whose :meth:`~Executor.map` runs ``fn`` over the items and returns the results in item
order, whatever order they finish in:

``local``  this machine's worker processes (``multiprocessing`` "spawn", started at the
           first map and kept until the executor closes), the default, no dependency
           beyond the standard library; one worker runs the tasks in this process;
``dask``   ``dask.distributed`` (the optional extra ``pip install dualaxis[dask]``;
           :mod:`dualaxis.core.executor.dask_cluster`, imported only then): a ``LocalCluster``
           of ``workers`` processes started with the executor, or an existing cluster
           joined by its scheduler's address.

Why here, in ``core``: an executor knows nothing of machines or tuners -- it runs a
picklable function over picklable items -- and every layer above it (tuning's schedule
and Monte Carlo, ``compare``'s tunes and measurements and multi-seed runs through
:mod:`dualaxis.tuning.multiseed`, ``benchmarks/``) uses it. The kernel's threads per
worker reach the worker processes as environment variables (``DUALAXIS_THREADS``,
``NUMBA_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, read when the kernel is first used), so
that ``workers x threads <= cores`` without importing the simulation layer.

Guarantees (``tests/core/test_executor.py``):

* the results are those of ``[fn(x) for x in items]``: a task's result depends on its
  item only, never on the worker or the executor, so the same seeds give the same bits
  for any executor and worker count;
* a worker that dies mid-map is retried: ``local`` restarts its pool and resubmits the
  unfinished items (up to ``retries`` times), dask reschedules the task on another
  worker (a started cluster ``retries`` times, a joined one its scheduler's
  ``allowed-failures``); past that the map raises one ``DesignError`` line naming the
  item (``tests/cli/test_compare_executor.py`` kills real dask workers);
* an exception while waiting -- Ctrl-C (``KeyboardInterrupt``), an error from a task or
  from ``on_result`` -- stops the tasks still queued or running (``local`` terminates
  its workers; dask cancels the futures and closes a cluster it started) and
  propagates. Writers stage their output (:func:`dualaxis.core.atomic.staged_directory`),
  so an interrupted map never leaves a half-written result.
"""

from __future__ import annotations

from dualaxis.core.executor.local import (
    LocalExecutor,
    exit_with_parent,
    sigint_deferred,
    stop_pool,
)
from dualaxis.core.executor.spec import (
    EXECUTORS,
    Executor,
    ExecutorSpec,
    chunks,
    dask_available,
    scoped_environment,
)

__all__ = [
    "EXECUTORS",
    "Executor",
    "ExecutorSpec",
    "LocalExecutor",
    "chunks",
    "dask_available",
    "exit_with_parent",
    "open_executor",
    "scoped_environment",
    "sigint_deferred",
    "stop_pool",
]


def open_executor(spec: ExecutorSpec | None = None) -> Executor:
    """The executor ``spec`` describes (default: ``local`` with one worker)."""
    spec = spec or ExecutorSpec()
    if spec.kind == "dask":
        from dualaxis.core.executor.dask_cluster import DaskExecutor

        return DaskExecutor(spec)
    return LocalExecutor(spec)
