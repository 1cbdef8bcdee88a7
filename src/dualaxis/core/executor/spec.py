"""The executors' common part: :class:`ExecutorSpec` (which executor, how large), the
:class:`Executor` interface, and helpers (:func:`chunks`, :func:`scoped_environment`).
See :mod:`dualaxis.core.executor`."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from dualaxis.core.errors import DesignError

__all__ = [
    "EXECUTORS",
    "MAX_WORKERS",
    "THREAD_VARIABLES",
    "Executor",
    "ExecutorSpec",
    "chunks",
    "dask_available",
    "scoped_environment",
]

EXECUTORS = ("local", "dask")
#: Environment variables that set a worker's kernel and BLAS threads.
THREAD_VARIABLES = ("DUALAXIS_THREADS", "NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS")
#: Most workers accepted (a typo guard: 10,000 worker processes would hang the machine).
MAX_WORKERS = 1024


def dask_available() -> bool:
    """Whether ``dask.distributed`` can be imported (the ``dask`` extra is installed)."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        return False
    return True


def chunks(n: int, size: int) -> list[range]:
    """``range(n)`` cut into consecutive ranges of ``size`` (the last may be shorter): a
    partition that depends on ``n`` and ``size`` only, never on the worker count."""
    if size < 1:
        raise DesignError(f"a chunk size must be a positive integer, got {size!r}")
    return [range(a, min(a + size, n)) for a in range(0, n, size)]


@dataclass(frozen=True)
class ExecutorSpec:
    """Which executor, and how large.

    Attributes
    ----------
    kind : ``"local"`` or ``"dask"``
    workers : worker processes (``local``; a started ``LocalCluster``'s workers)
    scheduler : a dask scheduler's address to join (``tcp://host:8786``); ``None``: start
        a ``LocalCluster``
    threads : kernel (and BLAS) threads per worker process; ``None``: the CPUs this
        process may use divided among the workers (at least 1), so that
        ``workers x threads <= cores``
    processes : a started ``LocalCluster`` runs its workers as processes (``False``:
        threads of this process, for cheap tests)
    retries : how often a task whose worker died is run again: ``local`` restarts its
        pool, a started ``LocalCluster`` reschedules it (dask's ``allowed-failures``; a
        joined cluster keeps its scheduler's own setting)
    """

    kind: str = "local"
    workers: int = 1
    scheduler: str | None = None
    threads: int | None = None
    processes: bool = True
    retries: int = 1

    def __post_init__(self) -> None:
        if self.kind not in EXECUTORS:
            raise DesignError(f"--executor {self.kind!r} is not one of {', '.join(EXECUTORS)}")
        threads = 1 if self.threads is None else self.threads
        for name, v in (("workers", self.workers), ("threads", threads)):
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_WORKERS:
                raise DesignError(f"--{name} must be an integer from 1 to {MAX_WORKERS}, got {v!r}")
        if isinstance(self.retries, bool) or not isinstance(self.retries, int) or self.retries < 0:
            raise DesignError(f"retries must be a non-negative integer, got {self.retries!r}")
        if self.scheduler is not None:
            if self.kind != "dask":
                raise DesignError("--scheduler joins a dask cluster: use it with --executor dask")
            if not isinstance(self.scheduler, str) or not self.scheduler.strip():
                raise DesignError("--scheduler must be an address such as tcp://host:8786")
        if self.kind == "dask" and not dask_available():
            raise DesignError(
                "--executor dask needs dask.distributed: pip install 'dualaxis[dask]'"
            )

    def worker_threads(self) -> int:
        """Kernel threads of each worker (see ``threads``)."""
        if self.threads is not None:
            return self.threads
        try:
            cpus = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):  # pragma: no cover - not Linux
            cpus = os.cpu_count() or 1
        return max(1, cpus // self.workers)

    def task_threads(self) -> int | None:
        """The kernel threads a task should set, or ``None`` where the tasks keep the
        setting of the process they run in: this one (``local`` with one worker), or a
        joined cluster's workers (started with their own ``DUALAXIS_THREADS``; this
        process does not know their cores) -- unless ``threads`` is given."""
        if (self.kind == "local" and self.workers == 1) or self.scheduler is not None:
            return self.threads
        return self.worker_threads()

    def environment(self) -> dict[str, str]:
        """The worker processes' thread variables (:data:`THREAD_VARIABLES`): the kernel's
        ``worker_threads``, and one BLAS thread (the package's BLAS calls are small
        matrices -- roots, eigenvalues -- where OpenBLAS's spinning threads only cost:
        measured 10x slower Monte Carlo chunks with two BLAS threads on a busy machine)."""
        env = dict.fromkeys(THREAD_VARIABLES, str(self.worker_threads()))
        env["OPENBLAS_NUM_THREADS"] = "1"
        return env


class Executor:
    """Runs ``fn`` over items (see the module docstring); a context manager."""

    spec: ExecutorSpec

    def map(
        self,
        fn: Callable[[Any], Any],
        items: Sequence[Any],
        on_result: Callable[[int, Any], None] | None = None,
    ) -> list[Any]:
        """``[fn(x) for x in items]``, computed by the workers; ``on_result(i, result)``
        is called in this thread as each item ``i`` finishes (in completion order)."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the workers (a started cluster is shut down)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@contextlib.contextmanager
def scoped_environment(env: dict[str, str]) -> Iterator[None]:
    """Set the environment variables ``env`` for the ``with`` block only (the worker
    processes started in it inherit them)."""
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for var, old in saved.items():
            if old is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = old
