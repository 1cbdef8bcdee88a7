"""The kernel's threads: a small pool of Python threads that pull blocks and sleep when idle.

The compiled loop is serial and releases the GIL (``nogil``). A launch splits the
candidates into blocks; the calling thread and ``threads - 1`` pool threads each take
the next block number from a shared counter until none is left, so a thread that is
slowed down (a busy machine, another process on its core) simply takes fewer blocks.
Idle pool threads wait on a queue (a futex, no spinning), so between launches the
kernel uses no CPU at all.

This replaces numba's ``parallel=True``/``prange``: its OpenMP layer (libgomp) spins
its workers after every parallel region, and a region waits for every worker to be
scheduled; measured on a shared two-CPU machine, that made a tune 2-8x slower under
load (``docs/performance.md``). The thread count is set once: ``DUALAXIS_THREADS``, else
``NUMBA_NUM_THREADS``, else the CPUs this process may run on; :func:`set_threads`
changes it.
"""

from __future__ import annotations

import itertools
import os
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor

__all__ = ["default_threads", "get_threads", "run_blocks", "set_threads"]

_LOCK = threading.Lock()
_POOL: ThreadPoolExecutor | None = None
_POOL_SIZE = 0
_THREADS: int | None = None


def default_threads() -> int:
    """``DUALAXIS_THREADS``, else ``NUMBA_NUM_THREADS``, else the usable CPUs (at least 1)."""
    for var in ("DUALAXIS_THREADS", "NUMBA_NUM_THREADS"):
        v = os.environ.get(var, "").strip()
        if v:
            try:
                return max(1, int(v))
            except ValueError:
                continue
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def get_threads() -> int:
    """Threads a kernel launch may use (fixed at the first use; see :func:`set_threads`)."""
    global _THREADS
    if _THREADS is None:
        _THREADS = default_threads()
    return _THREADS


def set_threads(n: int) -> None:
    """Use at most ``n >= 1`` threads per kernel launch (the calling thread included)."""
    global _THREADS
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"threads must be a positive integer, got {n!r}")
    _THREADS = n


def _pool(workers: int) -> ThreadPoolExecutor:
    global _POOL, _POOL_SIZE
    with _LOCK:
        if _POOL is None or _POOL_SIZE < workers:
            old = _POOL
            _POOL = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="dualaxis-kernel")
            _POOL_SIZE = workers
            if old is not None:
                old.shutdown(wait=False)
        return _POOL


def _forget_pool() -> None:  # pragma: no cover - runs in a forked child
    # A forked child has none of the parent's threads: start a fresh pool when needed.
    global _POOL, _POOL_SIZE
    _POOL, _POOL_SIZE = None, 0


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def run_blocks(call: Callable[[int, int], None], n_blocks: int, threads: int) -> None:
    """Run ``call(b, b + 1)`` for every block ``b < n_blocks`` on up to ``threads`` threads.

    With one thread (or one block) this is ``call(0, n_blocks)`` in the calling thread.
    Otherwise the calling thread works too, and returns when every block is done; the
    first exception raised by any thread is re-raised.
    """
    threads = min(threads, n_blocks)
    if threads <= 1:
        call(0, n_blocks)
        return
    counter = itertools.count()  # next() is atomic under the GIL
    failed = threading.Event()

    def work() -> None:
        try:
            while not failed.is_set():
                b = next(counter)
                if b >= n_blocks:
                    return
                call(b, b + 1)
        except BaseException:
            failed.set()
            raise

    pool = _pool(threads - 1)
    futures: list[Future] = [pool.submit(work) for _ in range(threads - 1)]
    try:
        work()
    finally:
        for f in futures:
            f.result()
