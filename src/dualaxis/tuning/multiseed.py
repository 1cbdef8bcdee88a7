"""Independent runs on an executor: :func:`run_seeds` (multi-seed studies, benchmarks) and
:func:`map_runs` (``compare``'s tunes and measurements).

A *run* is one call ``fn(item)``: a whole tune of one seed, one design measured on one
test. Runs are large tasks (seconds to minutes each), so one task is one run, never one
candidate. Each task first sets the kernel's threads of the process it runs in to the
executor's :meth:`~dualaxis.core.executor.ExecutorSpec.task_threads` (``workers x
threads <= cores``; a joined cluster's workers keep their own), then calls ``fn``.

The results are ``[fn(x) for x in items]`` in item order: a run's result depends on its
item only (its seed is in the item, never taken from the worker), so the same items
give the same bits for any executor and worker count -- the kernel's rows do not
interact, so its thread count changes no bit either.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from dualaxis.core.executor import Executor, ExecutorSpec, open_executor
from dualaxis.simulation.kernel.threads import get_threads, set_threads

__all__ = ["map_runs", "run_seeds"]


@dataclass(frozen=True)
class _Threaded:
    """``fn`` run with the kernel on ``threads`` threads (``None``: the process's own);
    picklable whenever ``fn`` is (a module-level function, a ``functools.partial``)."""

    fn: Callable[[Any], Any]
    threads: int | None

    def __call__(self, item: Any) -> Any:
        if self.threads is not None and self.threads != get_threads():
            set_threads(int(self.threads))
        return self.fn(item)


def map_runs(
    executor: Executor,
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    on_result: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """``[fn(x) for x in items]`` on the open ``executor``, each task with the executor's
    kernel threads; ``on_result(i, result)`` as each run finishes (completion order)."""
    return executor.map(_Threaded(fn, executor.spec.task_threads()), items, on_result)


def run_seeds(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    executor: ExecutorSpec | Executor | None = None,
    on_result: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """``[fn(x) for x in items]``, one task per item, on ``executor``.

    Parameters
    ----------
    fn : a picklable function of one item (module-level, or a ``functools.partial`` of
        one), e.g. one seed's whole tune
    items : the seeds, or any picklable per-run arguments (a ``(config, seed)`` pair)
    executor : an :class:`~dualaxis.core.executor.ExecutorSpec` (opened here and closed
        at the end), an open :class:`~dualaxis.core.executor.Executor` (left open), or
        ``None``: this process, one run after the other
    on_result : called as ``on_result(i, result)`` in this thread as run ``i`` finishes

    Returns
    -------
    The results in item order. A worker that dies is retried, then reported as one
    ``DesignError``; Ctrl-C stops the runs (:mod:`dualaxis.core.executor`).
    """
    if isinstance(executor, Executor):
        return map_runs(executor, fn, items, on_result)
    with open_executor(executor) as ex:
        return map_runs(ex, fn, items, on_result)
