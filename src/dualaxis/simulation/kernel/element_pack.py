"""The kernel arguments of a loop with axis elements, reused from call to call.

A tuner evaluates one loop on one scenario a few thousand times; of the arguments that
:func:`dualaxis.simulation.kernel._pack_all` lays out, only the candidates' gains,
compensator parameters and element rows change between calls. The rest -- the
machine's arrays, the reference with its trapezoid weights and loads, the elements'
reference signals (:func:`dualaxis.axis_elements.reference_signals`), settings and
layout, and the generated loop -- is kept from the last call on the same system and
scenario (both immutable, held by the cache so that their ids stay theirs). The rows
are recomputed (:func:`dualaxis.axis_elements.candidate_rows`: ZPETC's design follows
each candidate's PID gains), so the arrays are the bits :func:`_pack_all` would lay out;
the rows of the last population on each system are kept too, since an objective runs
one population on several scenarios (a circle both ways, a corner, the own steps).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from dualaxis.axis_elements import candidate_rows

__all__ = ["MAX_BLOCK_ELEMENTS", "reuse_element_layout"]

#: The largest block of a loop with axis elements (``layout.MAX_BLOCK`` without): their
#: stages add a fixed cost per sample and block (a dozen short passes per element and
#: axis, the per-sample scalars) that larger blocks amortise. Measured with every element
#: on (paper-xy, Koren, 256 candidates on 2 threads, medians of 21 alternating calls,
#: load ~20): the 3 s step 53.2 ms in blocks of 64, 48.4 ms in blocks of 128 (the loop
#: without elements 33.4 / 33.5 ms); the ISO circle 360 / 346 ms (263 / 261 ms). Results
#: do not depend on the block size. (Here, not in :mod:`.layout`: the compiled loops
#: depend on that file, not on this one.)
MAX_BLOCK_ELEMENTS = 128

#: Entries kept before a cache is emptied (a run touches a few systems and scenarios).
MAX_ENTRIES = 16
#: The last population's element rows per system: ``id -> (system, shape, bytes, rows)``.
_ROWS: dict[int, tuple[Any, tuple[int, ...], bytes, np.ndarray]] = {}


def _f64(a: Any) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def reuse_element_layout(
    cache: dict, system: Any, params: Any, scenario: Any, pack_all: Callable[..., tuple]
) -> tuple:
    """``(reference, kernel, args)`` of ``system`` (with axis elements) on ``scenario``
    for the population ``params``: the last call's layout on the same pair with this
    population's rows, or ``pack_all(system, params, scenario, None)`` (then kept)."""
    key = (id(system), id(scenario))
    got = cache.get(key)
    if got is not None and got[0] is system and got[1] is scenario:
        ref, kernel, (plant, control, reference, drives) = got[2]
        p = system.check_params(params)  # once: the slices below are system.split's
        nc = system.compensator.n_params
        gains, pc = p[:, 0:6], p[:, 6 : 6 + nc]
        rows = _rows_of(system, p, gains)
        if rows.shape[1] == control[6].shape[1]:
            control = (
                _f64(gains),
                control[1],
                _f64(pc if pc.shape[1] else np.zeros((pc.shape[0], 1))),
                *control[3:6],
                _f64(rows),
                *control[7:],
            )
            return ref, kernel, (plant, control, reference, drives)
    packed = pack_all(system, params, scenario, None)
    if len(cache) > MAX_ENTRIES:
        cache.clear()
    cache[key] = (system, scenario, packed)
    return packed


def _rows_of(system: Any, params: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """The element rows of the validated ``(B, P)`` population ``params`` (the columns of
    :meth:`~dualaxis.machine.system.DualAxisSystem.split_elements`), the last
    population's again if it is the same bits."""
    p = np.ascontiguousarray(params, dtype=np.float64)
    key = p.tobytes()
    got = _ROWS.get(id(system))
    if got is not None and got[0] is system and got[1] == p.shape and got[2] == key:
        return got[3]
    parts, c0 = [], 6 + system.compensator.n_params
    for e in system.elements:
        parts.append(p[:, c0 : c0 + e.n_params])
        c0 += e.n_params
    rows = candidate_rows(system.elements, parts, gains, system.element_context())
    if len(_ROWS) > MAX_ENTRIES:
        _ROWS.clear()
    _ROWS[id(system)] = (system, p.shape, key, rows)
    return rows
