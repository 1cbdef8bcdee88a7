"""The tuned methods of a comparison (``dualaxis compare --tune``): every method tuned
once per seed with the same budget, each (method, seed) one task of an executor.

A method is a loop structure (``none``, ``koren``, ``neural``: the keys of
:data:`~dualaxis.tuning.comparison.COMPENSATOR_OF`) on a platform preset, or a design
file used as a template. Its tune of seed ``s`` is the request's own tune
(:meth:`~dualaxis.tuning.request.TuneRequest.run`) with the budget's seed replaced by
``s``: it depends on the method and the seed alone, so the designs are the same bits
for any executor and worker count (:mod:`dualaxis.tuning.multiseed`).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.core.executor import Executor, open_executor
from dualaxis.machine.design import Design
from dualaxis.tuning.comparison import COMPENSATOR_OF, Method
from dualaxis.tuning.multiseed import map_runs
from dualaxis.tuning.request import DEFAULT_PLATFORM, TuneRequest

__all__ = ["tune_method", "tune_methods", "tune_seed"]


def tune_method(
    name: str,
    template: Design | None,
    seeds: list[int],
    *,
    budget: Any,
    contour: Any,
    platform: str = "paper-xy",
    on_seed: Callable[[str, int], None] | None = None,
    executor: Executor | None = None,
) -> Method:
    """Tune method ``name`` once per seed with the same ``budget`` (a
    :class:`~dualaxis.tuning.search.Search` whose seed is replaced by each of ``seeds``)
    on the ``contour`` tests (a :class:`~dualaxis.tuning.request.ContourRequest`; no
    tests: the step). ``template`` is a design file tuned as it is (its compensator and
    loop elements); else ``name`` is a key of :data:`COMPENSATOR_OF` on ``platform``.
    One method of :func:`tune_methods` (``on_seed(name, seed)`` as each seed's tune
    finishes; ``executor`` runs the seeds)."""
    (method,) = tune_methods(
        [(name, template)],
        seeds,
        budget=budget,
        contour=contour,
        platform=platform,
        on_seed=on_seed,
        executor=executor,
    )
    return method


def tune_methods(
    asked: list[tuple[str, Design | None]],
    seeds: list[int],
    *,
    budget: Any,
    contour: Any,
    platform: str = "paper-xy",
    on_seed: Callable[[str, int], None] | None = None,
    executor: Executor | None = None,
) -> list[Method]:
    """Every ``(name, template)`` of ``asked`` tuned once per seed (see
    :func:`tune_method`), each (method, seed) one task of ``executor`` (default: this
    process; :func:`~dualaxis.tuning.multiseed.map_runs`); ``on_seed(name, seed)`` is
    called as each finishes. A tune's design depends on its method and seed only: the
    same bits for any executor and worker count."""
    requests, keys = [], []
    for name, template in asked:
        if template is None and name not in COMPENSATOR_OF:
            raise DesignError(
                f"--tune {name!r}: not a method ({', '.join(COMPENSATOR_OF)}) nor a design file"
            )
        for s in seeds:
            keys.append((name, int(s)))
            requests.append(
                TuneRequest(
                    design=template,
                    platform=platform if template is None else DEFAULT_PLATFORM,
                    compensator=None if template is not None else COMPENSATOR_OF[name],
                    contour=contour,
                    search=replace(budget, seed=int(s)),
                )
            )

    def finished(i: int, _: Any) -> None:
        if on_seed is not None:
            on_seed(*keys[i])

    with contextlib.ExitStack() as stack:
        ex = executor or stack.enter_context(open_executor())
        tuned = map_runs(ex, tune_seed, requests, finished)
    out, n = [], len(seeds)
    for k, (name, template) in enumerate(asked):
        runs = tuned[k * n : (k + 1) * n]
        source = "tuned from " + ("the template" if template is not None else f"{platform}")
        designs, times = tuple(d for d, _ in runs), tuple(t for _, t in runs)
        out.append(Method(name, designs, tuple(int(s) for s in seeds), times, source))
    return out


def tune_seed(request: TuneRequest) -> tuple[Design, float]:
    """One (method, seed) of :func:`tune_methods`, a task: the tuned design and the
    optimiser's wall time (s) after one warm-up evaluation (the kernel's one-time
    compilation or cache load is not the method's tuning time)."""
    problem = request.problem()
    with np.errstate(all="ignore"):
        mid = problem.bounds.to_external(np.full((1, problem.bounds.dim), 0.5))
        problem(np.clip(mid, problem.bounds.lower, problem.bounds.upper))
    t0 = time.perf_counter()
    run = request.run().tuned
    return run.design, time.perf_counter() - t0
