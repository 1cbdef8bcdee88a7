"""What an optimisation records: one :class:`GenerationRecord` per generation, the
:class:`History` of them as arrays, and the :class:`OptimizationResult`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["GenerationRecord", "History", "OptimizationResult"]


@dataclass(frozen=True)
class GenerationRecord:
    """Summary of one generation (one ask/tell cycle).

    ``best``/``mean``/``median``/``worst`` are over the *parents* after selection (EP)
    or the evaluated population (CMA-ES); a ``-inf`` member makes ``mean`` ``-inf``.
    ``sigma`` is the mean step size in unit-box coordinates, i.e. as a fraction of each
    dimension's range (EP: mean over parents of their own ``σ``; CMA-ES: pycma's overall
    ``sigma``), ``sigma_min``/``sigma_max`` its extremes (CMA-ES: per-coordinate
    standard deviations). ``evaluations`` is cumulative, ``discarded`` this generation's.
    """

    generation: int
    evaluations: int
    best: float
    mean: float
    median: float
    worst: float
    sigma: float
    sigma_min: float
    sigma_max: float
    discarded: int
    best_so_far: float


#: Fields of :class:`GenerationRecord` that are counts (int arrays in a :class:`History`).
_COUNTS = ("generation", "evaluations", "discarded")


@dataclass(frozen=True)
class History:
    """Per-generation arrays, one entry per :class:`GenerationRecord` field."""

    generation: np.ndarray
    evaluations: np.ndarray
    best: np.ndarray
    mean: np.ndarray
    median: np.ndarray
    worst: np.ndarray
    sigma: np.ndarray
    sigma_min: np.ndarray
    sigma_max: np.ndarray
    discarded: np.ndarray
    best_so_far: np.ndarray

    @classmethod
    def from_records(cls, records: Sequence[GenerationRecord]) -> History:
        """Stack ``records`` into arrays (counts as ``int``, statistics as ``float``)."""
        cols = {}
        for f in fields(GenerationRecord):
            dtype = int if f.name in _COUNTS else float
            cols[f.name] = np.array([getattr(r, f.name) for r in records], dtype=dtype)
        return cls(**cols)

    def __len__(self) -> int:
        return int(self.generation.size)


@dataclass(frozen=True)
class OptimizationResult:
    """Outcome (so far) of an optimisation.

    Attributes
    ----------
    x
        Best candidate ever evaluated, external units, ``(dim,)``; ``None`` before any
        candidate with a finite fitness was evaluated.
    fitness
        Its fitness (higher is better); ``-inf`` if none.
    generation
        Number of completed generations (ask/tell cycles); the initial population is
        generation 1.
    evaluations
        Number of candidates evaluated (told); discarded candidates are not evaluated.
    discarded
        Number of candidates rejected by the ``feasible`` hook (resampled or dropped).
    stop_reason
        Why the run stopped, ``""`` while it has not.
    history
        Per-generation statistics.
    optimizer
        Registry name of the optimiser (``"ep"``, ``"cmaes"``).
    """

    x: np.ndarray | None
    fitness: float
    generation: int
    evaluations: int
    discarded: int
    stop_reason: str
    history: History
    optimizer: str
