"""Evolutionary optimisers with an ask/tell interface: the paper's EP and CMA-ES.

The optimiser layer of tuning, kept apart from the fitness function and the CLI (after
pymoo's split of problem, algorithm and termination, and the ask/tell loops of pycma,
evosax, Optuna and nevergrad)::

    opt = make_optimizer("ep", bounds, seed=1)
    while not opt.stop():
        x = opt.ask()              # (n, dim) candidates, external units
        opt.tell(x, fitness(x))    # (n,) fitness, HIGHER IS BETTER
    opt.result.x, opt.result.fitness, opt.result.history

or simply ``run(opt, fitness, max_generations=200)``.

Conventions
-----------
* **Fitness is maximised** — the paper maximises ``Ō ∈ [0, 1]`` (Eq. 23). ``-inf`` marks an
  invalid candidate (the worst possible score); ``NaN`` is treated as ``-inf``.
* The optimisers search an internal *unit box* ``[0, 1]^dim``: coordinate ``i`` is
  ``u = (T(x) − T(lo)) / (T(hi) − T(lo))`` with ``T`` the identity for a ``"linear"``
  dimension and ``log10`` for a ``"log"`` one (gains span decades). Step sizes ``σ`` are
  therefore fractions of each dimension's range, the same for every dimension.
* A ``feasible(x) -> bool array`` hook (external units, ``(n, dim)`` in, ``(n,)`` out)
  screens candidates *before* they are handed out for evaluation — the paper's step (ii):
  offspring whose PID gains do not stabilise the nominal loops are discarded. Discarded
  candidates are redrawn (up to ``max_resamples`` rounds) and counted; none of them is
  ever returned by :meth:`Optimizer.ask`.
* Every random draw comes from one ``numpy.random.Generator`` made from ``seed``: the same
  seed (and a deterministic fitness) gives a bit-for-bit identical run.

See ``docs/evolution.md`` for the algorithms as implemented and why each default is what it is.
"""

from __future__ import annotations

import abc
import inspect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar

import numpy as np

from .errors import DesignError

__all__ = [
    "CMAES",
    "OPTIMIZERS",
    "SCALES",
    "Bounds",
    "EvolutionaryProgramming",
    "GenerationRecord",
    "History",
    "OptimizationResult",
    "Optimizer",
    "make_optimizer",
    "reflect_unit",
    "run",
    "tournament_select",
]

#: Per-dimension scales of a :class:`Bounds`.
SCALES = ("linear", "log")

#: ``feasible(x)``: ``(n, dim)`` external candidates -> ``(n,)`` bool, True = keep.
FeasibleFn = Callable[[np.ndarray], Any]
#: ``evaluate(x)``: ``(n, dim)`` external candidates -> ``(n,)`` fitness, higher is better.
EvaluateFn = Callable[[np.ndarray], Any]


# --------------------------------------------------------------------------- search space


@dataclass(frozen=True, eq=False)
class Bounds:
    """A box search space with a linear or logarithmic scale per dimension.

    Parameters
    ----------
    lower, upper
        Bounds per dimension in external (physical) units; ``lower < upper``, finite, and
        ``lower > 0`` on ``"log"`` dimensions.
    scale
        ``"linear"`` or ``"log"``, one for all dimensions or one per dimension. A log
        dimension is searched uniformly in ``log10`` (a gain range of 1e-3…1e2 gets as much
        search effort per decade at the bottom as at the top).
    names
        Optional dimension names, used in error messages (e.g. ``("kp_x", ...)``).

    Notes
    -----
    The internal space is the unit box ``[0, 1]^dim`` (see the module docstring).
    :meth:`to_internal` and :meth:`to_external` are exact inverses up to rounding and do
    not clip: points outside the box map outside ``[0, 1]``.
    """

    lower: np.ndarray
    upper: np.ndarray
    scale: tuple[str, ...] | str = "linear"
    names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        lo = np.array(self.lower, dtype=float).reshape(-1)
        hi = np.array(self.upper, dtype=float).reshape(-1)
        if lo.size == 0 or lo.shape != hi.shape:
            raise DesignError(
                f"bounds: lower and upper must be non-empty and of equal length, got {lo.size} and {hi.size}"
            )
        d = lo.size
        names = tuple(f"x[{i}]" for i in range(d)) if self.names is None else tuple(self.names)
        if len(names) != d:
            raise DesignError(f"bounds: {len(names)} names given for {d} dimensions")
        scale = (self.scale,) * d if isinstance(self.scale, str) else tuple(self.scale)
        if len(scale) != d:
            raise DesignError(f"bounds: {len(scale)} scales given for {d} dimensions")
        for i in range(d):
            n = names[i]
            if scale[i] not in SCALES:
                raise DesignError(f"bounds.{n}: scale must be one of {SCALES}, got {scale[i]!r}")
            if not (math.isfinite(lo[i]) and math.isfinite(hi[i]) and lo[i] < hi[i]):
                raise DesignError(
                    f"bounds.{n}: need finite lower < upper, got [{lo[i]!r}, {hi[i]!r}]"
                )
            if scale[i] == "log" and lo[i] <= 0:
                raise DesignError(
                    f"bounds.{n}: a log-scale dimension needs lower > 0, got {lo[i]!r}"
                )
        lo.flags.writeable = False
        hi.flags.writeable = False
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "names", names)
        is_log = np.array([s == "log" for s in scale])
        t_lo = np.where(is_log, np.log10(np.where(is_log, lo, 1.0)), lo)
        t_hi = np.where(is_log, np.log10(np.where(is_log, hi, 1.0)), hi)
        for a in (is_log, t_lo, t_hi):
            a.flags.writeable = False
        object.__setattr__(self, "_is_log", is_log)
        object.__setattr__(self, "_t_lo", t_lo)
        object.__setattr__(self, "_t_span", t_hi - t_lo)

    @property
    def dim(self) -> int:
        """Number of dimensions."""
        return int(self.lower.size)

    @property
    def is_log(self) -> np.ndarray:
        """``(dim,)`` bool: which dimensions are on a log scale."""
        return self._is_log  # type: ignore[attr-defined]

    def _check(self, x: Any, what: str) -> np.ndarray:
        a = np.asarray(x, dtype=float)
        if a.ndim == 0 or a.shape[-1] != self.dim:
            raise DesignError(f"{what} must have last dimension {self.dim}, got shape {a.shape}")
        return a

    def to_internal(self, x: Any) -> np.ndarray:
        """Map external points ``(..., dim)`` to unit-box coordinates ``(..., dim)``."""
        a = self._check(x, "bounds.to_internal: x")
        is_log = self.is_log
        if np.any(is_log & ~(a > 0)):
            raise DesignError("bounds.to_internal: a log-scale dimension got a value <= 0 (or NaN)")
        t = np.where(is_log, np.log10(np.where(is_log, a, 1.0)), a)
        return (t - self._t_lo) / self._t_span  # type: ignore[attr-defined]

    def to_external(self, u: Any) -> np.ndarray:
        """Map unit-box coordinates ``(..., dim)`` to external points ``(..., dim)``.

        Points inside the unit box land inside ``[lower, upper]`` exactly (rounding in
        ``10**`` is clipped away, so bound checks downstream never see ``upper·(1+1e-16)``).
        """
        a = self._check(u, "bounds.to_external: u")
        t = self._t_lo + a * self._t_span  # type: ignore[attr-defined]
        x = t.copy()
        x[..., self.is_log] = 10.0 ** t[..., self.is_log]  # only there: no overflow elsewhere
        inside = (a >= 0.0) & (a <= 1.0)
        return np.where(inside, np.clip(x, self.lower, self.upper), x)

    def contains(self, x: Any) -> np.ndarray:
        """``(...)`` bool: whether each external point lies in the closed box."""
        a = self._check(x, "bounds.contains: x")
        return np.all((a >= self.lower) & (a <= self.upper), axis=-1)


def reflect_unit(u: np.ndarray) -> np.ndarray:
    """Fold coordinates into ``[0, 1]`` by mirror reflection at the faces (any distance).

    A step of length ``s`` past a face lands ``s`` inside it; far excursions fold
    repeatedly (a triangle wave of period 2), so the result is always in the box.
    """
    y = np.mod(u, 2.0)
    return np.where(y > 1.0, 2.0 - y, y)


_BOUNDARY = {"reflect": reflect_unit, "clip": lambda u: np.clip(u, 0.0, 1.0)}


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class GenerationRecord:
    """Summary of one generation (one ask/tell cycle).

    ``best``/``mean``/``median``/``worst`` are over the *parents* after selection (EP)
    or the evaluated population (CMA-ES); a ``-inf`` member makes ``mean`` ``-inf``.
    ``sigma`` is the mean step size in unit-box coordinates (EP: mean over parents of
    their own ``σ``; CMA-ES: pycma's overall ``sigma``), ``sigma_min``/``sigma_max`` its
    extremes (CMA-ES: per-coordinate standard deviations).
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
        cols = {}
        for f in fields(GenerationRecord):
            dtype = int if f.name in ("generation", "evaluations", "discarded") else float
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


#: Consecutive generations with no feasible candidate after which a run stops (CMA-ES:
#: restarts, if it has restarts left).
MAX_EMPTY_GENERATIONS = 10

# --------------------------------------------------------------------------- validation


def _int_setting(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise DesignError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _float_setting(
    value: Any, name: str, *, low: float, high: float = math.inf, open_low: bool = True
) -> float:
    ok = (
        not isinstance(value, bool)
        and isinstance(value, int | float | np.integer | np.floating)
        and math.isfinite(float(value))
    )
    if ok:
        v = float(value)
        ok = (v > low if open_low else v >= low) and v <= high
    if not ok:
        rng = f"{'(' if open_low else '['}{low:g}, {high:g}]"
        raise DesignError(f"{name} must be a finite number in {rng}, got {value!r}")
    return float(value)


def _optional_limit(value: Any, name: str) -> int | None:
    return None if value is None else _int_setting(value, name, 1)


def _clean_fitness(fitness: Any, n: int) -> np.ndarray:
    try:
        f = np.array(fitness, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise DesignError(f"tell: fitness must be {n} real numbers ({exc})") from None
    if f.size != n:
        raise DesignError(f"tell: got {f.size} fitness values for {n} candidates")
    f[np.isnan(f)] = -np.inf  # NaN = invalid = worst
    return f


# --------------------------------------------------------------------------- base class


class Optimizer(abc.ABC):
    """Ask/tell optimiser over a :class:`Bounds` box; fitness is maximised.

    Subclasses implement :meth:`_ask_internal` (unit-box candidates, already screened by
    ``feasible``) and :meth:`_tell_internal`; the base class does the bookkeeping
    (feasibility resampling, best-so-far, history, termination).

    Common settings
    ---------------
    feasible
        Optional hook ``feasible(x) -> (n,) bool`` on external ``(n, dim)`` candidates.
    max_resamples
        Redraw rounds for rejected candidates; a candidate still rejected after that is
        dropped (EP) or scored worst without evaluation (CMA-ES), so :meth:`ask` may
        return fewer rows than the nominal population.
    xi
        Stop when ``max − min`` of the parents' fitness is below ``xi`` (the paper's
        ``|Ō_max − Ō_min| < ξ``); ``0`` disables it.
    xi_relative
        Compare the spread with ``xi |best|`` instead of ``xi`` (default ``False``, the
        paper's absolute test). For a fitness like ``exp(-J)`` whose first generations can
        all be ~1e-30, the absolute test "converges" on a population that has not started.
    max_generations, max_evaluations
        Optional budgets (``None`` = unlimited).
    seed
        Seed of the one ``numpy.random.Generator`` (``None``: fresh OS entropy).
    """

    #: Registry name.
    name: ClassVar[str] = ""

    def __init__(
        self,
        bounds: Bounds,
        *,
        feasible: FeasibleFn | None = None,
        max_resamples: int = 10,
        xi: float = 1e-5,
        xi_relative: bool = False,
        max_generations: int | None = None,
        max_evaluations: int | None = None,
        seed: int | np.random.SeedSequence | None = None,
    ) -> None:
        if not isinstance(bounds, Bounds):
            raise DesignError(f"{self.name}.bounds must be a Bounds, got {type(bounds).__name__}")
        if feasible is not None and not callable(feasible):
            raise DesignError(f"{self.name}.feasible must be callable or None")
        self.bounds = bounds
        self.feasible = feasible
        self.max_resamples = _int_setting(max_resamples, f"{self.name}.max_resamples", 0)
        self.xi = _float_setting(xi, f"{self.name}.xi", low=0.0, open_low=False)
        self._empty_generations = 0
        if not isinstance(xi_relative, bool):
            raise DesignError(f"{self.name}.xi_relative must be true or false")
        self.xi_relative = xi_relative
        self.max_generations = _optional_limit(max_generations, f"{self.name}.max_generations")
        self.max_evaluations = _optional_limit(max_evaluations, f"{self.name}.max_evaluations")
        try:
            self.rng = np.random.default_rng(seed)
        except (TypeError, ValueError) as exc:
            raise DesignError(f"{self.name}.seed: {exc}") from None
        self.generation = 0
        self.evaluations = 0
        self.discarded = 0
        self._gen_discarded = 0
        self._pending: np.ndarray | None = None  # external candidates awaiting tell
        self._stop_reason = ""
        self._records: list[GenerationRecord] = []
        self._best_x: np.ndarray | None = None
        self._best_f = -math.inf

    # -- public interface ---------------------------------------------------------------

    def ask(self) -> np.ndarray:
        """Candidates to evaluate next, ``(n, dim)`` in external units (a fresh array)."""
        if self._pending is not None:
            raise DesignError(f"{self.name}: ask() called again before tell()")
        self._gen_discarded = 0
        u = self._ask_internal()
        x = self.bounds.to_external(u)
        self._pending = x
        return x.copy()

    def tell(self, x: Any, fitness: Any) -> None:
        """Report the fitness (higher is better; ``-inf``/``NaN`` = invalid) of ``ask()``'s ``x``."""
        if self._pending is None:
            raise DesignError(f"{self.name}: tell() called without a preceding ask()")
        xa = np.asarray(x, dtype=float)
        if xa.shape != self._pending.shape or not np.array_equal(xa, self._pending):
            raise DesignError(f"{self.name}: tell() x must be the population returned by ask()")
        f = _clean_fitness(fitness, xa.shape[0])
        self._pending = None
        if f.size:
            i = int(np.argmax(f))
            if f[i] > self._best_f:
                self._best_f = float(f[i])
                self._best_x = xa[i].copy()
        self.generation += 1
        self.evaluations += f.size
        self.discarded += self._gen_discarded
        self._empty_generations = 0 if f.size else self._empty_generations + 1
        parents_f, sig, sig_lo, sig_hi = self._tell_internal(f)
        self._record(parents_f, sig, sig_lo, sig_hi)
        self._check_stop(parents_f)

    def stop(self) -> bool:
        """True once a termination criterion holds; :attr:`stop_reason` says which."""
        return bool(self._stop_reason)

    @property
    def stop_reason(self) -> str:
        """Why the optimiser stopped (``""`` while running)."""
        return self._stop_reason

    def request_stop(self, reason: str) -> None:
        """Stop from outside (a driver's budget, a callback, Ctrl-C); first reason wins."""
        if not self._stop_reason:
            self._stop_reason = str(reason) or "stop requested"

    @property
    def last_record(self) -> GenerationRecord | None:
        """The latest generation's summary, or ``None`` before the first tell."""
        return self._records[-1] if self._records else None

    @property
    def result(self) -> OptimizationResult:
        """Best candidate, counters and history so far."""
        return OptimizationResult(
            x=None if self._best_x is None else self._best_x.copy(),
            fitness=self._best_f,
            generation=self.generation,
            evaluations=self.evaluations,
            discarded=self.discarded,
            stop_reason=self._stop_reason,
            history=History.from_records(self._records),
            optimizer=self.name,
        )

    # -- for subclasses -----------------------------------------------------------------

    @abc.abstractmethod
    def _ask_internal(self) -> np.ndarray:
        """Unit-box candidates ``(n, dim)``, all passing ``feasible``."""

    @abc.abstractmethod
    def _tell_internal(self, fitness: np.ndarray) -> tuple[np.ndarray, float, float, float]:
        """Update with cleaned fitness; return (parents' fitness, σ mean, σ min, σ max)."""

    def _extra_stop(self) -> str:
        """A subclass's own termination reason, ``""`` if none."""
        return ""

    def _feasible_mask(self, u: np.ndarray) -> np.ndarray:
        if self.feasible is None or u.shape[0] == 0:
            return np.ones(u.shape[0], dtype=bool)
        ok = np.asarray(self.feasible(self.bounds.to_external(u)))
        if ok.shape != (u.shape[0],):
            raise DesignError(
                f"{self.name}.feasible must return {u.shape[0]} booleans, got shape {ok.shape}"
            )
        return ok.astype(bool)

    def _fill_feasible(
        self, n: int, draw: Callable[[np.ndarray], np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Draw ``n`` slots, redrawing rejected ones; returns (points ``(n, dim)``, ok mask).

        ``draw(slots)`` returns unit-box points for the given slot indices (and may record
        per-slot state such as σ); it is called once, then once per resampling round.
        """
        u = np.empty((n, self.bounds.dim))
        ok = np.zeros(n, dtype=bool)
        slots = np.arange(n)
        for _ in range(1 + self.max_resamples):
            u[slots] = draw(slots)
            good = self._feasible_mask(u[slots])
            ok[slots[good]] = True
            slots = slots[~good]
            self._gen_discarded += int(slots.size)
            if slots.size == 0:
                break
        return u, ok

    def _record(self, pf: np.ndarray, sig: float, sig_lo: float, sig_hi: float) -> None:
        if pf.size:
            stats = (float(pf.max()), float(pf.mean()), float(np.median(pf)), float(pf.min()))
        else:
            stats = (math.nan,) * 4
        self._records.append(
            GenerationRecord(
                generation=self.generation,
                evaluations=self.evaluations,
                best=stats[0],
                mean=stats[1],
                median=stats[2],
                worst=stats[3],
                sigma=float(sig),
                sigma_min=float(sig_lo),
                sigma_max=float(sig_hi),
                discarded=self._gen_discarded,
                best_so_far=self._best_f,
            )
        )

    def _check_stop(self, pf: np.ndarray) -> None:
        if self._stop_reason:
            return
        spread = float(pf.max() - pf.min()) if pf.size and np.all(np.isfinite(pf)) else math.inf
        limit = self.xi * abs(float(pf.max())) if self.xi_relative and pf.size else self.xi
        if self._empty_generations >= MAX_EMPTY_GENERATIONS:
            # Without this a run whose distribution sits where nothing is feasible never
            # spends its evaluation budget and never ends (seen with CMA-ES).
            self._stop_reason = (
                f"no feasible candidate in {MAX_EMPTY_GENERATIONS} consecutive generations "
                f"(generation {self.generation})"
            )
        elif spread < limit:
            what = f"xi |best| = {limit:.3g}" if self.xi_relative else f"xi = {self.xi:g}"
            self._stop_reason = (
                f"fitness spread over the parents {spread:.3g} < {what} "
                f"(generation {self.generation})"
            )
        elif self.max_generations is not None and self.generation >= self.max_generations:
            self._stop_reason = f"max_generations = {self.max_generations} reached"
        elif self.max_evaluations is not None and self.evaluations >= self.max_evaluations:
            self._stop_reason = f"max_evaluations = {self.max_evaluations} reached"
        else:
            self._stop_reason = self._extra_stop()


# --------------------------------------------------------------------------- EP


def _random_subsets(rows: int, n: int, q: int, rng: np.random.Generator) -> np.ndarray:
    """``(rows, q)`` ints: per row a uniform random ``q``-subset of ``range(n)`` (no repeats)."""
    if q * q > n:
        # The q smallest of n iid uniforms index a uniform random q-subset.
        return np.argpartition(rng.random((rows, n)), q - 1, axis=1)[:, :q]
    # Few opponents from many: draw with replacement and redraw rows with a repeat —
    # uniform over subsets too (rejection sampling), and O(rows·q) instead of O(rows·n);
    # with q² <= n a row is repeat-free with probability >= e^-1/2, so few rounds.
    j = rng.integers(0, n, size=(rows, q))
    while True:
        s = np.sort(j, axis=1)
        bad = np.flatnonzero(np.any(s[:, 1:] == s[:, :-1], axis=1))
        if bad.size == 0:
            return j
        j[bad] = rng.integers(0, n, size=(bad.size, q))


def tournament_select(
    fitness: Any, n_survivors: int, n_opponents: int, rng: np.random.Generator
) -> np.ndarray:
    """EP tournament selection (the paper's steps iv–v).

    Each of the ``m`` candidates meets ``q = min(n_opponents, m − 1)`` distinct opponents
    drawn uniformly at random from the *other* candidates, and scores a win against each
    opponent whose fitness is strictly lower. The ``n_survivors`` candidates with most wins
    survive; ties in wins go to the higher fitness, then to the lower index.

    With ``q = m − 1`` every candidate meets all others, so the selection is exactly the
    ranking by fitness; with any ``q`` the best candidate wins all its bouts and survives.

    Parameters
    ----------
    fitness
        ``(m,)`` fitness, higher is better; NaN counts as ``-inf``.
    n_survivors
        Number of candidates to keep (``<= m``).
    n_opponents
        Opponents per candidate, ``q >= 1``.
    rng
        The random source.

    Returns
    -------
    ``(n_survivors,)`` indices into ``fitness``, best (most wins) first.
    """
    f = np.asarray(fitness, dtype=float).reshape(-1)
    f = np.where(np.isnan(f), -np.inf, f)
    m = f.size
    if not 0 < n_survivors <= m:
        raise DesignError(f"tournament: n_survivors must be in [1, {m}], got {n_survivors}")
    q = min(int(n_opponents), m - 1)
    wins = np.zeros(m, dtype=np.int64)
    if q > 0:
        j = _random_subsets(m, m - 1, q, rng)
        # Index j among the others: j < i is candidate j, j >= i is candidate j + 1.
        opp = j + (j >= np.arange(m)[:, None])
        wins = np.sum(f[:, None] > f[opp], axis=1)
    order = np.lexsort((-f, -wins))  # stable: primary wins desc, then fitness desc, then index
    return order[:n_survivors]


class EvolutionaryProgramming(Optimizer):
    """The paper's evolutionary programming (Section 3.3, steps i–v), self-adaptive σ.

    Each individual is ``(x, σ, Δσ)``: a point of the unit box, its own scalar step size
    and the change of that step size at its last mutation.

    (i)   ``n_parents`` parents are drawn uniformly in the unit box (uniform in log10 on
          log dimensions) with ``σ = sigma0``, ``Δσ = delta_sigma0``.
    (ii)  Each parent makes ``n_offspring`` offspring ``x' = x + σ·N(0, I)`` (Eq. 20) and
          ``σ' = σ·r^α``, ``α ~ N(0, s²)``, ``s = max(|Δσ|, alpha_std_min)``; then
          ``σ'`` is clipped to ``[sigma_min, sigma_max]`` and ``Δσ' = σ' − σ``. Points
          leaving the box are reflected (or clipped). Offspring rejected by ``feasible``
          are redrawn from the same parent up to ``max_resamples`` times, then dropped.
    (iii) The offspring are evaluated (the caller's ``tell``).
    (iv)  Tournament: every member of the pool (parents + offspring for ``"plus"``,
          offspring only for ``"comma"``) meets ``n_opponents`` random others and wins
          against each with lower fitness (:func:`tournament_select`).
    (v)   The ``n_parents`` with most wins (ties: higher fitness) become the parents.

    Stop when ``max − min`` of the parents' fitness ``< xi`` (or a budget is spent).

    Parameters
    ----------
    bounds
        Search box and scales.
    n_parents
        ``ω_p`` (paper: 100; its Case 2 used 15). At least 2.
    n_offspring
        ``l``, offspring per parent (paper: 7).
    sigma0
        Initial step size in unit-box coordinates (fraction of each range), default 0.1.
    delta_sigma0
        ``Δσ`` of the first generation (the paper's rule needs two generations);
        default ``None`` = ``sigma0`` (as if σ had just grown from 0 to ``sigma0``).
    r
        Base of the σ update, ``1 < r < 5`` (paper); default 2.
    alpha_std_min
        Floor of the standard deviation of ``α``. The literal rule ``α ~ N(0, Δσ²)``
        freezes σ for good once ``Δσ = 0`` and nearly so once ``|Δσ| ≪ 1``; the floor keeps
        the self-adaptation alive. Default ``None`` = ``1 / (ln r · sqrt(dim))``, so that
        ``ln σ`` moves by ``N(0, 1/dim)`` — the classic ``τ ∝ 1/sqrt(n)`` learning rate for
        one step size per individual (Schwefel; Bäck 1996).
    sigma_min, sigma_max
        Hard floor and ceiling of σ (unit-box units), default 1e-6 and 1.0.
    adapt_sigma
        ``False`` freezes every σ at ``sigma0`` (plain EP with fixed mutation), for
        comparisons.
    sigma_update
        ``"after"`` (default; the paper lists Eq. 20 before ``σ' = σ r^α``, as in
        classic EP): offspring moves with the parent's σ and inherits the mutated σ';
        ``"before"``: σ' is drawn first and used for the move (the ES order).
    n_opponents
        ``q``, opponents per tournament, default 10 (the common EP choice).
    selection
        ``"plus"`` (default: parents compete with their offspring, so the best is never
        lost) or ``"comma"`` (offspring only; topped up with the best parents if
        discards left fewer offspring than ``n_parents``).
    boundary
        ``"reflect"`` (default: keeps the mutation distribution's shape near a face, no
        probability mass piles up on the bound) or ``"clip"``.
    initial_population
        Optional ``(k, dim)`` external points (``k <= n_parents``, inside the bounds and
        feasible) used as the first parents; the rest are drawn uniformly.
    feasible, max_resamples, xi, max_generations, max_evaluations, seed
        See :class:`Optimizer` (defaults 10 resampling rounds, ``xi = 1e-5`` as in the paper).
    """

    name: ClassVar[str] = "ep"

    def __init__(
        self,
        bounds: Bounds,
        *,
        n_parents: int = 100,
        n_offspring: int = 7,
        sigma0: float = 0.1,
        delta_sigma0: float | None = None,
        r: float = 2.0,
        alpha_std_min: float | None = None,
        sigma_min: float = 1e-6,
        sigma_max: float = 1.0,
        adapt_sigma: bool = True,
        sigma_update: str = "after",
        n_opponents: int = 10,
        selection: str = "plus",
        boundary: str = "reflect",
        initial_population: Any = None,
        feasible: FeasibleFn | None = None,
        max_resamples: int = 10,
        xi: float = 1e-5,
        xi_relative: bool = False,
        max_generations: int | None = None,
        max_evaluations: int | None = None,
        seed: int | np.random.SeedSequence | None = None,
    ) -> None:
        super().__init__(
            bounds,
            feasible=feasible,
            max_resamples=max_resamples,
            xi=xi,
            xi_relative=xi_relative,
            max_generations=max_generations,
            max_evaluations=max_evaluations,
            seed=seed,
        )
        p = self.name
        self.n_parents = _int_setting(n_parents, f"{p}.n_parents", 2)
        self.n_offspring = _int_setting(n_offspring, f"{p}.n_offspring", 1)
        self.sigma_min = _float_setting(sigma_min, f"{p}.sigma_min", low=0.0)
        self.sigma_max = _float_setting(sigma_max, f"{p}.sigma_max", low=self.sigma_min)
        self.sigma0 = _float_setting(
            sigma0, f"{p}.sigma0", low=self.sigma_min, high=self.sigma_max, open_low=False
        )
        self.delta_sigma0 = (
            self.sigma0
            if delta_sigma0 is None
            else _float_setting(delta_sigma0, f"{p}.delta_sigma0", low=0.0, open_low=False)
        )
        self.r = _float_setting(r, f"{p}.r", low=1.0, high=5.0)
        self.alpha_std_min = (
            1.0 / (math.log(self.r) * math.sqrt(bounds.dim))
            if alpha_std_min is None
            else _float_setting(alpha_std_min, f"{p}.alpha_std_min", low=0.0, open_low=False)
        )
        if not isinstance(adapt_sigma, bool):
            raise DesignError(f"{p}.adapt_sigma must be true or false, got {adapt_sigma!r}")
        self.adapt_sigma = adapt_sigma
        if sigma_update not in ("after", "before"):
            raise DesignError(f"{p}.sigma_update must be 'after' or 'before', got {sigma_update!r}")
        self.sigma_update = sigma_update
        if selection not in ("plus", "comma"):
            raise DesignError(f"{p}.selection must be 'plus' or 'comma', got {selection!r}")
        self.selection = selection
        if boundary not in _BOUNDARY:
            raise DesignError(f"{p}.boundary must be one of {tuple(_BOUNDARY)}, got {boundary!r}")
        self.boundary = boundary
        self._repair = _BOUNDARY[boundary]
        self.n_opponents = _int_setting(n_opponents, f"{p}.n_opponents", 1)
        pool = self.n_parents * (self.n_offspring + (selection == "plus"))
        if pool < self.n_parents:
            raise DesignError(
                f"{p}.n_offspring: comma selection needs n_parents * n_offspring >= n_parents"
            )
        if self.n_opponents > pool - 1:
            raise DesignError(
                f"{p}.n_opponents must be at most the pool size - 1 = {pool - 1}, got {n_opponents}"
            )
        self._init_u = self._check_initial(initial_population)
        # Parent state (unit box); filled by the first tell.
        self._x = np.empty((0, bounds.dim))
        self._sigma = np.empty(0)
        self._dsigma = np.empty(0)
        self._f = np.empty(0)
        # Pending offspring state between ask and tell.
        self._off: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _check_initial(self, pop: Any) -> np.ndarray:
        what = f"{self.name}.initial_population"
        if pop is None:
            return np.empty((0, self.bounds.dim))
        a = np.asarray(pop, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.bounds.dim or not 0 < a.shape[0] <= self.n_parents:
            raise DesignError(
                f"{what} must have shape (k, {self.bounds.dim}) with 1 <= k <= n_parents, got {a.shape}"
            )
        if not np.all(np.isfinite(a)) or not np.all(self.bounds.contains(a)):
            raise DesignError(f"{what}: every point must be finite and inside the bounds")
        u = np.clip(self.bounds.to_internal(a), 0.0, 1.0)
        bad = np.flatnonzero(~self._feasible_mask(u))
        if bad.size:
            raise DesignError(f"{what}: row {int(bad[0])} is rejected by the feasible hook")
        return u

    @property
    def parents(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Current parents: (external points ``(ω, dim)``, fitness ``(ω,)``, σ ``(ω,)``)."""
        return self.bounds.to_external(self._x), self._f.copy(), self._sigma.copy()

    def _ask_internal(self) -> np.ndarray:
        d = self.bounds.dim
        rng = self.rng
        if self.generation == 0:  # step (i)
            k = self._init_u.shape[0]
            u, ok = self._fill_feasible(self.n_parents - k, lambda s: rng.random((s.size, d)))
            u = np.concatenate([self._init_u, u[ok]])
            if u.shape[0] == 0:
                raise DesignError(
                    f"{self.name}: no feasible initial candidate in {self.n_parents} x "
                    f"{1 + self.max_resamples} uniform draws; widen the bounds or check feasible"
                )
            n = u.shape[0]
            self._off = (u, np.full(n, self.sigma0), np.full(n, self.delta_sigma0))
            return u
        # Step (ii): l offspring per parent, parents in order.
        parent = np.repeat(np.arange(self._x.shape[0]), self.n_offspring)
        n = parent.size
        sig_new = np.empty(n)

        def draw(slots: np.ndarray) -> np.ndarray:
            p = parent[slots]
            s = self._sigma[p]
            z = rng.standard_normal((slots.size, d))
            if self.adapt_sigma:
                a_std = np.maximum(np.abs(self._dsigma[p]), self.alpha_std_min)
                alpha = a_std * rng.standard_normal(slots.size)
                s_new = np.clip(s * self.r**alpha, self.sigma_min, self.sigma_max)
            else:
                s_new = s
            sig_new[slots] = s_new
            step = s_new if self.sigma_update == "before" else s
            return self._repair(self._x[p] + step[:, None] * z)

        u, ok = self._fill_feasible(n, draw)
        sig_new = sig_new[ok]
        self._off = (u[ok], sig_new, sig_new - self._sigma[parent[ok]])
        return u[ok]

    def _tell_internal(self, fitness: np.ndarray) -> tuple[np.ndarray, float, float, float]:
        assert self._off is not None
        u, s, ds = self._off
        self._off = None
        if self.generation == 1:  # the initial population are the first parents
            self._x, self._sigma, self._dsigma, self._f = u, s, ds, fitness
        else:
            if self.selection == "plus" or u.shape[0] < self.n_parents:
                if self.selection == "comma":  # top up with the best parents
                    keep = np.argsort(-self._f, kind="stable")[: self.n_parents - u.shape[0]]
                else:
                    keep = np.arange(self._x.shape[0])
                u = np.concatenate([self._x[keep], u])
                s = np.concatenate([self._sigma[keep], s])
                ds = np.concatenate([self._dsigma[keep], ds])
                fitness = np.concatenate([self._f[keep], fitness])
            n_keep = min(self.n_parents, fitness.size)
            sel = tournament_select(fitness, n_keep, self.n_opponents, self.rng)
            self._x, self._sigma, self._dsigma, self._f = u[sel], s[sel], ds[sel], fitness[sel]
        sig = self._sigma
        return self._f, float(sig.mean()), float(sig.min()), float(sig.max())


# --------------------------------------------------------------------------- CMA-ES


class CMAES(Optimizer):
    """CMA-ES through pycma (``cma.CMAEvolutionStrategy``) in the same unit box.

    pycma minimises, so it is told ``-fitness``. The box ``[0, 1]^dim`` is handed to
    pycma's ``bounds`` option (its default ``BoundTransform``: candidates are always inside
    and the distribution is not distorted in the interior). Randomness comes from this
    optimiser's own ``Generator`` through pycma's ``randn`` option, and pycma's ``seed``
    is set to NaN so it never touches the global ``numpy.random`` state: a fitness that
    uses ``numpy.random`` cannot perturb the run, and runs interleave safely.

    Infeasible candidates are resampled from the current distribution (pycma's
    ``ask(number=k)``, as its own ``ask_and_eval`` does for NaN values) up to
    ``max_resamples`` rounds; those still infeasible are not returned for evaluation and
    are told to pycma as worse than every evaluated candidate. Candidates told
    ``-inf``/``NaN`` get the same treatment: pycma is rank-based, and a finite stand-in
    (``worst cost + 1 + cost range``) keeps its termination tests meaningful.

    Parameters
    ----------
    bounds
        Search box and scales.
    x0
        Initial mean, external units; default the centre of the unit box.
    sigma0
        Initial step size in unit-box coordinates, default 0.25 (pycma's advice: about a
        quarter of the search range).
    popsize
        Offspring per generation; default ``None`` = pycma's ``4 + floor(3 ln dim)``.
    options
        Extra pycma options (e.g. ``{"CMA_diagonal": True}``, ``{"CMA_stds": [...]}``);
        ``seed``, ``randn``, ``bounds`` and ``popsize`` are set by this class. pycma's
        absolute fitness-value stops (``tolfun``, ``tolfunhist``, ``tolflatfitness``) are
        off unless given here: a fitness like ``exp(-J)`` can be ~1e-20 over a whole first
        generation, which they read as converged (measured on the paper's problem).
    restarts, incpopsize, restart_mean
        IPOP-CMA-ES: when a run stops on its own criteria (pycma's or ``xi``) before the
        budget, start again with the population multiplied by ``incpopsize`` (default 2),
        up to ``restarts`` times (default 0: plain CMA-ES), from a mean drawn by
        ``restart_mean(rng)`` (external units; default uniform over the box). The result
        is the best over all runs.
    inject
        Optional ``(k, dim)`` external points evaluated in the first generation (pycma's
        ``inject``), e.g. the warm-start design itself, so that the result is never worse
        than a known starting point.
    feasible, max_resamples, xi, max_generations, max_evaluations, seed
        See :class:`Optimizer`. pycma's own termination criteria (``tolx``, ...) also
        apply; the reason then reads ``"pycma: {...}"``.
    """

    name: ClassVar[str] = "cmaes"

    def __init__(
        self,
        bounds: Bounds,
        *,
        x0: Any = None,
        sigma0: float = 0.25,
        popsize: int | None = None,
        options: dict[str, Any] | None = None,
        restarts: int = 0,
        incpopsize: float = 2.0,
        restart_mean: Callable[[np.random.Generator], np.ndarray] | None = None,
        inject: Any = None,
        feasible: FeasibleFn | None = None,
        max_resamples: int = 10,
        xi: float = 1e-5,
        xi_relative: bool = False,
        max_generations: int | None = None,
        max_evaluations: int | None = None,
        seed: int | np.random.SeedSequence | None = None,
    ) -> None:
        import cma  # deferred: importing pycma costs ~0.3 s

        super().__init__(
            bounds,
            feasible=feasible,
            max_resamples=max_resamples,
            xi=xi,
            xi_relative=xi_relative,
            max_generations=max_generations,
            max_evaluations=max_evaluations,
            seed=seed,
        )
        p = self.name
        self.sigma0 = _float_setting(sigma0, f"{p}.sigma0", low=0.0, high=1.0)
        if x0 is None:
            u0 = np.full(bounds.dim, 0.5)
        else:
            a = np.asarray(x0, dtype=float)
            if a.shape != (bounds.dim,) or not np.all(bounds.contains(a)):
                raise DesignError(
                    f"{p}.x0 must be a point of shape ({bounds.dim},) inside the bounds"
                )
            u0 = np.clip(bounds.to_internal(a), 0.0, 1.0)
        opts: dict[str, Any] = {
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            "maxiter": math.inf,  # budgets are ours; pycma's default maxiter is hidden otherwise
            "tolfun": 0.0,
            "tolfunhist": 0.0,
            "tolflatfitness": math.inf,
        }
        reserved = {"seed", "randn", "bounds", "popsize"}
        for k, v in (options or {}).items():
            if k in reserved:
                raise DesignError(f"{p}.options.{k} is set by the optimiser; use its own setting")
            opts[k] = v
        rng = self.rng
        opts.update(
            seed=math.nan,
            randn=lambda lam, n: rng.standard_normal((lam, n)),
            bounds=[0.0, 1.0],
        )
        if popsize is not None:
            opts["popsize"] = _int_setting(popsize, f"{p}.popsize", 2)
        self.restarts = _int_setting(restarts, f"{p}.restarts", 0)
        self.incpopsize = _float_setting(incpopsize, f"{p}.incpopsize", low=1.0, open_low=False)
        self.restarts_done = 0
        if restart_mean is not None and not callable(restart_mean):
            raise DesignError(f"{p}.restart_mean must be callable or None")
        self.restart_mean = restart_mean
        #: ``(generation, reason, new popsize)`` of each restart.
        self.restart_log: list[tuple[int, str, int]] = []
        self._cma, self._opts = cma, opts
        try:
            self._es = cma.CMAEvolutionStrategy(u0, self.sigma0, opts)
        except (ValueError, TypeError, KeyError) as exc:
            raise DesignError(f"{p}.options: pycma rejected them ({exc})") from None
        self.popsize = int(self._es.popsize)
        if inject is not None:
            pts = np.atleast_2d(np.asarray(inject, dtype=float))
            if pts.shape[1] != bounds.dim or not np.all(bounds.contains(pts)):
                raise DesignError(f"{p}.inject must be (k, {bounds.dim}) points inside the bounds")
            self._es.inject(list(np.clip(bounds.to_internal(pts), 0.0, 1.0)), force=True)
        self._batch: list[np.ndarray] = []
        self._ok = np.zeros(0, dtype=bool)

    def _ask_internal(self) -> np.ndarray:
        es = self._es
        batch: list[np.ndarray] = [np.empty(0)] * self.popsize
        first = [True]

        def draw(slots: np.ndarray) -> np.ndarray:
            new = es.ask() if first[0] else es.ask(number=slots.size)
            first[0] = False
            for s, x in zip(slots, new, strict=True):
                batch[s] = x
            return np.clip(np.array(new, dtype=float), 0.0, 1.0)

        u, ok = self._fill_feasible(self.popsize, draw)
        self._batch, self._ok = batch, ok
        return u[ok]

    def _tell_internal(self, fitness: np.ndarray) -> tuple[np.ndarray, float, float, float]:
        cost = np.empty(self.popsize)
        valid = np.zeros(self.popsize, dtype=bool)
        cost[self._ok] = -fitness
        valid[self._ok] = np.isfinite(fitness)
        if valid.any():
            c = cost[valid]
            cost[~valid] = c.max() + 1.0 + (c.max() - c.min())
        else:
            cost[:] = 0.0  # nothing valid: a flat fitness, pycma widens its search
        self._es.tell(self._batch, cost.tolist())
        stds = np.asarray(self._es.stds, dtype=float)
        return fitness, float(self._es.sigma), float(stds.min()), float(stds.max())

    def _extra_stop(self) -> str:
        reasons = self._es.stop()
        return f"pycma: {dict(reasons)}" if reasons else ""

    def _check_stop(self, pf: np.ndarray) -> None:
        super()._check_stop(pf)
        reason = self._stop_reason
        budget = reason.startswith(("max_generations", "max_evaluations"))
        if reason and not budget and self.restarts_done < self.restarts:
            self._restart(reason)

    def _restart(self, reason: str) -> None:
        """IPOP: a fresh run from a random mean with a larger population."""
        self.restarts_done += 1
        opts = dict(self._opts)
        opts["popsize"] = max(self.popsize + 1, round(self.popsize * self.incpopsize))
        if self.restart_mean is None:
            u0 = self.rng.uniform(size=self.bounds.dim)
        else:
            x = np.asarray(self.restart_mean(self.rng), dtype=float).reshape(1, -1)
            u0 = np.clip(self.bounds.to_internal(x)[0], 0.0, 1.0)
        self._es = self._cma.CMAEvolutionStrategy(u0, self.sigma0, opts)
        self.popsize = int(self._es.popsize)
        self._stop_reason = ""
        self.restart_log.append((self.generation, reason, self.popsize))


# --------------------------------------------------------------------------- registry & driver

#: Registry of optimiser names for :func:`make_optimizer` and the CLI.
OPTIMIZERS: dict[str, type[Optimizer]] = {
    "ep": EvolutionaryProgramming,
    "cmaes": CMAES,
}


def make_optimizer(name: str, bounds: Bounds, **settings: Any) -> Optimizer:
    """Build a registered optimiser by name (``"ep"`` or ``"cmaes"``).

    Unknown names and unknown settings raise :class:`DesignError` naming them (so a design
    file's typo is reported, not silently ignored).
    """
    key = str(name).strip().lower()
    if key not in OPTIMIZERS:
        raise DesignError(f"optimizer must be one of {sorted(OPTIMIZERS)}, got {name!r}")
    cls = OPTIMIZERS[key]
    allowed = [
        n
        for n, prm in inspect.signature(cls.__init__).parameters.items()
        if prm.kind is inspect.Parameter.KEYWORD_ONLY
    ]
    unknown = sorted(set(settings) - set(allowed))
    if unknown:
        raise DesignError(
            f"optimizer {key!r} has no setting {unknown[0]!r}; settings are {', '.join(allowed)}"
        )
    return cls(bounds, **settings)


def run(
    optimizer: Optimizer,
    evaluate: EvaluateFn,
    *,
    max_generations: int | None,
    callback: Callable[[GenerationRecord], bool | None] | None = None,
) -> OptimizationResult:
    """Drive an ask/tell loop until the optimiser stops or ``max_generations`` more pass.

    Parameters
    ----------
    optimizer
        A fresh or partially run optimiser.
    evaluate
        ``evaluate(x)`` with ``x`` of shape ``(n, dim)`` (external units) returns ``n``
        fitness values, higher is better (``-inf``/``NaN`` = invalid). It is not called
        for an empty population.
    max_generations
        Generations to run in this call (``None``: until the optimiser's own criteria).
    callback
        Called after every generation with its :class:`GenerationRecord` (progress
        display); returning ``True`` stops the run.

    Returns
    -------
    The optimiser's :attr:`Optimizer.result`. If this call's ``max_generations`` ran out
    first, the result's ``stop_reason`` says so but the optimiser itself is not stopped:
    another ``run`` continues it.
    """
    limit = _optional_limit(max_generations, "run.max_generations")
    done = 0
    while not optimizer.stop():
        if limit is not None and done >= limit:
            # Not a stop of the optimiser: another run() call may continue it.
            return replace(optimizer.result, stop_reason=f"run: max_generations = {limit} reached")
        x = optimizer.ask()
        f = evaluate(x) if x.shape[0] else np.empty(0)
        optimizer.tell(x, f)
        done += 1
        if callback is not None and callback(optimizer.last_record) is True:  # type: ignore[arg-type]
            optimizer.request_stop("callback requested stop")
    return optimizer.result
