"""The axis-element interface: everything a loop element beside the PIDs declares about itself.

An *axis element* adds to the axis commands (feedforward from the reference, friction
compensation, reversal pulses), or replaces the set-point the PIDs see (a prefilter such
as ZPETC), per axis, every sample. A subclass is a small frozen description of the
element's *structure* (what is not tuned) and declares, in its own module:

* its parameters: :attr:`param_names` and :meth:`parameter_bounds` (the tuner's box, which
  may depend on the loop through an :class:`ElementContext`);
* its design-file keys: :meth:`from_table` (read) and :meth:`as_dict` (write), under
  ``[[axis_element]]`` with ``kind = ...`` (:mod:`dualaxis.io.design`);
* its constants and per-candidate rows: :meth:`settings` (from the loop: plant,
  friction, delay) and :meth:`rows` (its parameters, or quantities derived from them and
  the candidate's PID gains, e.g. ZPETC's filter coefficients);
* its reference update (numpy, batched over candidates): :meth:`reference_init`,
  :meth:`reference_step`, used by :func:`dualaxis.simulation.reference.simulate_reference`;
* its compiled update (numba): :meth:`compiled` returns a :class:`CompiledElement` that
  :mod:`dualaxis.simulation.kernel.build` chains into the generated loop;
* what the certificate needs: :attr:`placement` (``"outside"``: acts on the commands from
  the reference alone, so the loop the certificate checks is unchanged;
  ``"prefilter"``: shapes the set-point, likewise outside the loop; ``"inside"``: feeds
  back the measurement, so it declares its linear part, :meth:`loop_parts`, which
  :func:`dualaxis.stability.frozen.system_loop_model` adds to the loop the certificate
  checks), :meth:`certificate_note`, the sentence ``certify``/``scope`` prints for it,
  and :meth:`with_nominal` (a model-based element keeps the nominal model when an
  uncertainty set moves the machine under it).

Both updates see, every sample ``k``: the reference signals of the scenario
(:mod:`.signals`, computed once per scenario), the measured positions ``mx, my`` (m), the
commands applied at the previous sample ``ux, uy`` (V), and write into the accumulators
``add_x, add_y`` (V, added to the PID output before its limit, like LinuxCNC's ``FF1``)
and the PID set-points ``rp_x, rp_y`` (m; the reference unless a prefilter changes them).
They must compute the same expressions in the same order, so that the kernel agrees with
the reference to rounding. ``docs/extending.md`` describes the pattern.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from dualaxis.core.errors import DesignError

__all__ = [
    "AxisElement",
    "CompiledElement",
    "ElementCCode",
    "ElementContext",
    "LoopPart",
    "candidate_rows",
    "check_nonneg",
    "element_rows",
    "plant_inverse",
]


class ElementContext(NamedTuple):
    """What an element may read of the loop it is part of (built by
    :meth:`dualaxis.machine.system.DualAxisSystem.element_context`).

    ``plants``, ``discrete`` (ZOH at ``sample_time``), ``controllers`` (PID structures),
    ``frictions`` (models, in V), ``delays`` (drive computation delays, samples): one per
    axis, X first.
    """

    sample_time: float
    plants: tuple[Any, Any]
    discrete: tuple[Any, Any]
    controllers: tuple[Any, Any]
    frictions: tuple[Any, Any]
    delays: tuple[int, int]


class CompiledElement(NamedTuple):
    """The element's part of the compiled loop: two numba ``njit`` functions
    (``inline="always"`` recommended) working on a *block* of ``n`` candidates.

    ``init(ep, es, sig, n) -> ws``
        The workspace (any numba value; allocate here, never in ``update``). ``ep`` is
        ``(Q, n)``: the element's rows (:meth:`AxisElement.rows`), one column per
        candidate; ``es`` its settings; ``sig`` the ``(R, K+1)`` reference signals.
    ``update(ws, ep, es, k, sig, mx, my, ux, uy, add_x, add_y, rp_x, rp_y, n, h)``
        Sample ``k``: read ``mx, my`` (measured, m), ``ux, uy`` (applied at ``k - 1``, V),
        add to ``add_x, add_y`` (V), or overwrite ``rp_x, rp_y`` (set-points, m). It must
        not allocate: it runs inside loops compiled without reference counting.
    """

    init: Any
    update: Any


class ElementCCode(NamedTuple):
    """The element in C99, for :mod:`dualaxis.export` (one design's rows and settings).

    ``state``
        Member declarations of the element's own state struct (``"dax_real z_x;"``),
        zeroed at init.
    ``step``
        Statements run once per sample, in the element's place in the chain, in the same
        order of operations as :meth:`AxisElement.reference_step`. They read ``e`` (a
        pointer to the element's state), ``first`` (1 at the first sample), ``t`` (s,
        ``k h``), ``REF_X(j)`` / ``REF_Y(j)`` (the reference ``j`` samples from now, m,
        ``-history <= j <= preview``; held before the start and after the end) and the
        inputs ``in``; they update ``add_x``, ``add_y`` (V) and ``rp_x``, ``rp_y`` (m).
    ``constants``
        File-scope ``static`` definitions, every name starting with the ``name`` given to
        :meth:`AxisElement.c_code` (upper case for constants).
    ``preview``, ``history``
        How many samples ahead and behind of the reference ``step`` reads.
    ``inputs``
        Extra ``dax_inputs`` members it reads (``"dax_real rev_next_x;"``), documented
        in ``docs/export.md``.
    """

    state: tuple[str, ...]
    step: str
    constants: str = ""
    preview: int = 0
    history: int = 0
    inputs: tuple[str, ...] = ()


class LoopPart(NamedTuple):
    """An element's linear part inside the loop on one axis, ``B`` candidates, ``m`` states:
    ``x+ = A x + b_y y + b_u u`` and the command gains ``c x + d_y y`` (V), with ``y`` the
    axis's measured position (m) and ``u`` its total command (V, before the drive's delay).
    ``u`` must not feed through to the output (it enters the states only), so the loop
    has no algebraic cycle."""

    axis: int
    a: np.ndarray  # (B, m, m)
    b_y: np.ndarray  # (B, m)
    b_u: np.ndarray  # (B, m)
    c: np.ndarray  # (B, m)
    d_y: np.ndarray  # (B,)


def check_nonneg(value: Any, what: str, *, positive: bool = False) -> float:
    """A finite, non-negative (or positive) number, else a :class:`DesignError`."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise DesignError(f"{what} must be a finite number, got {value!r}")
    if value < 0 or (positive and value == 0):
        raise DesignError(
            f"{what} must be {'positive' if positive else 'non-negative'}, got {value!r}"
        )
    return float(value)


def plant_inverse(plant: Any) -> tuple[float, float]:
    """``(a/K, 1/K)`` of a plant ``K / (s (s + a))`` (V s/m, V s^2/m): the voltage that
    moves it at unit velocity and at unit acceleration, the ideal ``FF1`` and ``FF2``
    (FIELD-NOTES). A plant with a first structural mode gives its rigid body's: the mode
    keeps the rigid plant's low-frequency behaviour, so the rigid-body feedforward is the
    inverse below the resonance (inverting the mode would excite it). A plant of another
    form is refused, naming it."""
    if getattr(plant, "mode", None) is not None:
        plant = plant.with_mode(None)
    num = np.trim_zeros(np.asarray(plant.num, float), "f")
    den = np.trim_zeros(np.asarray(plant.den, float), "f")
    if num.size != 1 or den.size != 3 or den[-1] != 0.0 or num[0] == 0.0:
        raise DesignError(
            f"the {plant.name} axis plant is not K/(s(s+a)): a model-inverse element "
            "needs that form"
        )
    k = float(num[0] / den[0])
    return float(den[1] / den[0]) / k, 1.0 / k


@dataclass(frozen=True)
class AxisElement:
    """Base class of axis elements; subclasses set :attr:`kind` and register."""

    #: Name in design files (``[[axis_element]] kind = ...``).
    kind: ClassVar[str] = ""
    #: ``"outside"`` (adds to the commands from the reference: the certified loop is
    #: unchanged), ``"prefilter"`` (replaces the PIDs' set-point: likewise outside) or
    #: ``"inside"`` (feeds back the measurement: :meth:`loop_parts` enters the loop).
    placement: ClassVar[str] = "outside"

    # ------------------------------------------------------------------ parameters
    @property
    def param_names(self) -> tuple[str, ...]:
        """Names of the tuned parameters, in the order of a parameter row."""
        return ()

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    def parameter_bounds(self, context: ElementContext) -> list[tuple[float, float, str]]:
        """The tuner's default box: ``(lower, upper, "log" | "linear")`` per parameter."""
        return []

    def check_params(self, params: Any, what: str = "") -> np.ndarray:
        """Validate and return a ``(B, P)`` float array (finite)."""
        p = np.asarray(params, dtype=float)
        p = p[None, :] if p.ndim == 1 else p
        what = what or f"{self.kind} element parameters"
        if p.ndim != 2 or p.shape[1] != self.n_params:
            raise DesignError(
                f"{what}: the {self.kind!r} element takes {self.n_params} parameters "
                f"({', '.join(self.param_names) or 'none'}), got shape {p.shape}"
            )
        if not np.all(np.isfinite(p)):
            raise DesignError(f"{what} contain a non-finite value (NaN or inf)")
        return p

    # ------------------------------------------------------------------ design files
    @classmethod
    def from_table(cls, table: Any) -> tuple[AxisElement, list[float]]:
        """Read one ``[[axis_element]]`` table (``kind`` already consumed): the structure
        and the parameter row; ``table.finish()`` refuses unknown keys."""
        table.finish()
        return cls(), []

    def as_dict(self, params: np.ndarray | None = None) -> dict:
        """The ``[[axis_element]]`` table: ``kind``, the structure, the parameters of
        ``params (P,)`` if given (inverse of :meth:`from_table`)."""
        out: dict = {"kind": self.kind}
        if params is not None:
            out.update(zip(self.param_names, (float(v) for v in np.ravel(params)), strict=True))
        return out

    def _params_from(self, table: Any, names: tuple[str, ...], default: float = 0.0) -> list[float]:
        return [table.number(n, default) for n in names]

    # ------------------------------------------------------------------ the loop
    def settings(self, context: ElementContext) -> np.ndarray:
        """The float64 constants both updates read (from the structure and the loop)."""
        return np.zeros(1)

    def rows(self, params: np.ndarray, gains: np.ndarray, context: ElementContext) -> np.ndarray:
        """``(B, Q)`` per-candidate rows for the updates: by default the parameters; an
        element derived from the closed loop computes them from the PID ``gains (B, 6)``."""
        p = self.check_params(params)
        return p if p.shape[1] else np.zeros((p.shape[0], 1))

    def reference_init(self, rows: np.ndarray, settings: np.ndarray, sig: np.ndarray) -> Any:
        """The state of the numpy reference update for the ``B`` rows of ``rows``."""
        return None

    def reference_step(
        self,
        state: Any,
        rows: np.ndarray,
        settings: np.ndarray,
        k: int,
        sig: np.ndarray,
        mx: np.ndarray,
        my: np.ndarray,
        ux: np.ndarray,
        uy: np.ndarray,
        add_x: np.ndarray,
        add_y: np.ndarray,
        rp_x: np.ndarray,
        rp_y: np.ndarray,
    ) -> None:
        """One sample of the reference update (in place on ``add_*`` / ``rp_*``)."""
        raise NotImplementedError

    def compiled(self) -> CompiledElement:
        """The compiled update chained into the kernel (see :class:`CompiledElement`)."""
        raise NotImplementedError(f"axis element {self.kind!r} has no compiled update")

    # ------------------------------------------------------------------ C export
    def c_code(self, rows: np.ndarray, settings: np.ndarray, name: str) -> ElementCCode:
        """The element in C (:class:`ElementCCode`) for one design's ``rows (Q,)`` and
        ``settings``; ``name`` prefixes its file-scope names. A kind without one is refused
        by name: an export never silently drops an element."""
        raise DesignError(
            f"the {self.kind!r} axis element has no C implementation: it cannot be exported"
        )

    def exported_c(self, rows: np.ndarray, settings: np.ndarray, name: str) -> ElementCCode:
        """:meth:`c_code`, where this very class declares it: a subclass with a law of its
        own must not export its parent's C silently."""
        if "c_code" not in type(self).__dict__:
            return AxisElement.c_code(self, rows, settings, name)
        return self.c_code(rows, settings, name)

    def pid_feedforward(self, rows: np.ndarray, settings: np.ndarray) -> tuple | None:
        """``(FF1_x, FF1_y, FF2_x, FF2_y)`` (V s/m, V s^2/m) if the element is a velocity
        and acceleration feedforward that LinuxCNC's ``pid`` holds, else ``None``."""
        return None

    # ------------------------------------------------------------------ certificate
    def loop_parts(self, params: np.ndarray, context: ElementContext) -> tuple[LoopPart, ...]:
        """The element's linear parts inside the loop for a population ``params (B, P)``
        (:class:`LoopPart`, one per axis it feeds back on); none for an element outside."""
        return ()

    def with_nominal(self, context: ElementContext) -> AxisElement:
        """This element with the model it reads of ``context`` fixed, so that a perturbed
        machine (:func:`dualaxis.machine.uncertainty.perturbed`) leaves it nominal."""
        return self

    def certificate_note(self) -> str:
        """What the stability certificate says about this element, in one sentence."""
        if self.placement == "inside":
            return (
                f"{self.kind}: inside the loop: its linear model is part of the loop the "
                "certificate checks"
            )
        if self.placement == "prefilter":
            return (
                f"{self.kind}: a prefilter of the set-point, outside the loop: the "
                "certified loop is unchanged (it covers this element)"
            )
        return (
            f"{self.kind}: added to the commands from the reference alone, outside the "
            "loop: the certified loop is unchanged; the drive limit still clips the sum"
        )


def element_rows(
    elements: tuple[AxisElement, ...], params: list[np.ndarray], gains: np.ndarray, context: Any
) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int]], list[tuple[int, int]]]:
    """All elements' rows side by side ``(B, sum Q)``, settings concatenated, and each
    element's column and settings ranges (the layout the kernel and the reference use)."""
    nb = gains.shape[0]
    blocks = _row_blocks(elements, params, gains, context)
    sets, cols, sranges = [], [], []
    c0 = s0 = 0
    for el, r in zip(elements, blocks, strict=True):
        s = np.asarray(el.settings(context), dtype=float).ravel()
        sets.append(s)
        cols.append((c0, c0 + r.shape[1]))
        sranges.append((s0, s0 + s.size))
        c0 += r.shape[1]
        s0 += s.size
    rows = np.hstack(blocks) if blocks else np.zeros((nb, 0))
    settings = np.concatenate(sets) if sets else np.zeros(0)
    return np.ascontiguousarray(rows), np.ascontiguousarray(settings), cols, sranges


def candidate_rows(
    elements: tuple[AxisElement, ...], params: list[np.ndarray], gains: np.ndarray, context: Any
) -> np.ndarray:
    """The rows of :func:`element_rows` alone (what changes from candidate to candidate:
    the settings and the layout follow from the structure and the loop)."""
    blocks = _row_blocks(elements, params, gains, context)
    rows = np.hstack(blocks) if blocks else np.zeros((gains.shape[0], 0))
    return np.ascontiguousarray(rows)


def _row_blocks(
    elements: tuple[AxisElement, ...], params: list[np.ndarray], gains: np.ndarray, context: Any
) -> list[np.ndarray]:
    nb = gains.shape[0]
    blocks = []
    for el, p in zip(elements, params, strict=True):
        r = np.asarray(el.rows(p, gains, context), dtype=float)
        if r.ndim != 2 or r.shape[0] != nb:
            raise DesignError(f"the {el.kind!r} element's rows must be (B, Q), got {r.shape}")
        blocks.append(r)
    return blocks
