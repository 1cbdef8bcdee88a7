"""The compensator interface: everything a cross-coupling compensator declares about itself.

A compensator ``d = C_c(eps, ...)`` acts on the contour error ``eps`` (m) and its output
``d`` (V) enters the drives as ``+sin(theta) d`` (X) and ``-cos(theta) d`` (Y) (Eq. 3). A
subclass is a small frozen description of the compensator's *structure* (settings that
are not tuned, e.g. a filter or the hidden-layer size) and declares, in its own module:

* its parameters: :attr:`param_names` and :meth:`parameter_bounds` (the tuner's box);
* its design-file keys: :meth:`from_table` (read) and :meth:`as_dict` (write);
* its reference update (numpy, batched over candidates): :meth:`reference_init` and
  :meth:`reference_step`, used by :func:`dualaxis.simulation.reference.simulate_reference`;
* its compiled update (numba): :meth:`compiled` returns a :class:`CompiledStage` of two
  functions that the kernel generator (:mod:`dualaxis.simulation.kernel.build`) splices
  into the compiled loop, plus the settings they read;
* what the certificate needs: :meth:`gain_bound`, :meth:`linear_map`, :meth:`eps_gain` and
  :meth:`loop_gain` (see :mod:`dualaxis.stability.certificate`), and in
  :attr:`certificate_scope` what they leave out of the law;
* optionally its own coupling (:meth:`reference_couple`, ``CompiledStage.couple``,
  ``CCode.coupling``): a compensator that reads the axis errors and the path's curvature
  and sets its gains on the axes itself (:mod:`.variable_gain`); by default Eq. 3.

Register a subclass with :func:`dualaxis.compensators.register` to make its ``kind``
usable in design files, the CLI and the tuner. ``docs/extending.md`` walks through a
complete example.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.elements.controllers import filtered_derivative
from dualaxis.lti.coupling import exact_loop_gain
from dualaxis.lti.small_gain import safe_mul

if TYPE_CHECKING:  # pragma: no cover - typing only
    from dualaxis.lti.coupling import LoopContext

__all__ = [
    "CCode",
    "Compensator",
    "CompiledStage",
    "DerivativeState",
    "c_derivative_step",
    "c_double",
    "check_filter",
    "parameter_rows",
]


def check_filter(n: Any, what: str = "compensator derivative filter N") -> None:
    """Refuse a derivative-filter bandwidth that is not positive (rad/s) or ``inf``."""
    if isinstance(n, bool) or not isinstance(n, int | float) or math.isnan(n) or n <= 0:
        raise DesignError(f"{what} must be positive (rad/s) or inf, got {n!r}")


def parameter_rows(params: Any) -> np.ndarray:
    """``params`` as a float array of candidate rows: a vector is one candidate (``(1, P)``);
    other shapes are returned as they are, for the caller to check."""
    p = np.asarray(params, dtype=float)
    return p[None, :] if p.ndim == 1 else p


class DerivativeState:
    """Reference-update state of a compensator with a filtered derivative of ``eps``
    (:func:`dualaxis.elements.controllers.filtered_derivative`) among its inputs, for ``nb``
    candidates; a subclass adds the compensator's other state.

    ``filter_time`` is ``Tf = 1/N`` (s; 0 for the backward difference), ``h`` the sample
    time (s).
    """

    def __init__(self, nb: int, filter_time: float, h: float):
        self.deriv = np.zeros(nb)
        self.prev = np.zeros(nb)
        self.filter_time, self.h = filter_time, h

    def derivative(self, eps: np.ndarray) -> np.ndarray:
        """Advance the filter by one sample of ``eps`` (m); returns ``D eps`` (m/s)."""
        self.deriv = filtered_derivative(self.deriv, eps, self.prev, self.filter_time, self.h)
        self.prev = eps
        return self.deriv


class CompiledStage(NamedTuple):
    """The compensator's part of the compiled loop.

    Both functions are numba ``njit`` functions (``inline="always"`` is recommended: they
    run once per sample inside the kernel's time loop), called on a *block* of ``n``
    candidates advanced together:

    ``init(cp, cs, n) -> ws``
        Allocate and initialise the compensator's workspace for the block (any numba
        value: an array or a tuple of arrays). ``cp`` is ``(P, n)``: one row per
        parameter, one column per candidate; ``cs`` the float64 ``settings``.
    ``update(ws, cp, cs, eps, d, n, h)``
        One sample: read the contour errors ``eps`` (``(n,)``, m), write the outputs
        ``d`` (``(n,)``, V); ``h`` is the sample time (s). It must not allocate: the
        time loops that inline it are compiled without numba's reference counting
        (``_nrt=False``), where an allocation does not compile ("No implementation of
        function empty"); keep every array it needs in the workspace ``ws``.

    ``settings`` is a 1-D float64 array of the structure's constants (filter time
    constants, sizes), passed to both functions as ``cs``.
    """

    init: Any
    update: Any
    settings: np.ndarray
    #: Optional: ``couple(ws, cp, cs, ex, ey, eps, sin, cos, kappa, d, dx, dy, n, h)``, a
    #: compensator that reads the axis errors ``ex, ey`` (m) and the path's direction and
    #: curvature (1/m) of the sample and sets the corrections ``dx, dy`` (V) of the two
    #: axes itself (:meth:`Compensator.reference_couple`); ``update`` is then not called.
    #: Without it the loop calls ``update`` and distributes ``d`` by Eq. 3.
    couple: Any = None


class CCode(NamedTuple):
    """The compensator in C99, for :mod:`dualaxis.export` (one design's parameters).

    ``state`` are member declarations of its state struct (``"dax_real deriv;"``; the
    struct is zeroed at init); ``step`` are statements that set ``d`` (V) from ``eps``
    (m), reading and writing the state through the pointer ``c``, in the same order of
    operations as :meth:`Compensator.reference_step` so that the C agrees with the
    reference to rounding; ``constants`` are file-scope ``static const`` definitions.
    Every name in ``constants`` starts with ``DAX_C_``.
    """

    state: tuple[str, ...]
    step: str
    constants: str
    #: Optional statements run in ``dax_step`` before the compensator's step, which may set
    #: its input ``eps_c`` (m; Eq. 1's ``eps`` by default) and the gains ``gain_x``,
    #: ``gain_y`` of its output on the axes (``+gain_x d``, ``-gain_y d``; by default
    #: ``in->sin_theta``, ``in->cos_theta``), reading ``in``.
    coupling: str = ""
    #: Member declarations of ``dax_inputs`` the compensator reads (``"dax_real curvature;"``):
    #: only names of :data:`dualaxis.export.replay.COMPENSATOR_INPUTS`.
    inputs: tuple[str, ...] = ()


def c_double(value: float) -> str:
    """A C99 literal of ``value``, exact: the hexadecimal float, NaN/inf by macros."""
    v = float(value)
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    return v.hex()


def c_derivative_step(filter_time: float) -> str:
    """The filtered derivative of ``eps`` in C (:func:`filtered_derivative`'s order)."""
    tf = c_double(filter_time)
    return f"c->deriv = ({tf} * c->deriv + (eps - c->prev)) / ({tf} + DAX_H);\nc->prev = eps;\n"


@dataclass(frozen=True)
class Compensator:
    """Base class of compensator structures; subclasses set :attr:`kind`.

    A population of candidates carries the compensator's parameters as a ``(B, P)``
    array, one row per candidate, columns in :attr:`param_names` order.
    """

    #: Name in design files (``[compensator] kind = ...``) and on the CLI.
    kind: ClassVar[str] = ""
    #: Whether ``d`` is a linear time-invariant function of ``eps`` (the certificate
    #: then uses the exact H-infinity norm of the coupled loop).
    linear: ClassVar[bool] = True
    #: Whether the compensator can act at all (``False`` only for "no compensator").
    active: ClassVar[bool] = True
    #: Whether ``certify(..., paper_only=True)`` may screen with coarse lower bounds of
    #: the axis norms and refine only the candidates they cannot reject (a speed policy;
    #: rejected candidates then report those lower bounds).
    screens_with_lower_bounds: ClassVar[bool] = False
    #: What the certificate's terms (:meth:`linear_map`, :meth:`eps_gain`, ...) leave out
    #: of the law as simulated, in words ("": nothing); carried by ``Certificate.scope``.
    certificate_scope: ClassVar[str] = ""

    # ------------------------------------------------------------------ parameters
    @property
    def param_names(self) -> tuple[str, ...]:
        """Names of the tuned parameters, in the order of a parameter row."""
        return ()

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    def parameter_bounds(self) -> list[tuple[float, float, str]]:
        """The tuner's default box: ``(lower, upper, "log" | "linear")`` per parameter."""
        return []

    def scaled_parameter_bounds(self, gain_scale: float) -> list[tuple[float, float, str]]:
        """The box for axis loops whose gain box is ``gain_scale`` times the default's
        (the contour tuner's stiffer loops, :func:`dualaxis.tuning.contour_bounds`): a
        compensator whose parameters are gains relative to the axes' scales them; by
        default the box is :meth:`parameter_bounds` as it is."""
        return self.parameter_bounds()

    def check_params(self, params: Any, what: str = "compensator parameters") -> np.ndarray:
        """Validate and return a ``(B, P)`` float array."""
        p = parameter_rows(params)
        if p.ndim != 2 or p.shape[1] != self.n_params:
            raise DesignError(
                f"{what}: a {self.kind!r} compensator takes {self.n_params} parameters "
                f"({', '.join(self.param_names) or 'none'}), got shape {p.shape}"
            )
        if not np.all(np.isfinite(p)):
            raise DesignError(f"{what} contain a non-finite value (NaN or inf)")
        return p

    def certificate_obstacle(self, certificate: str) -> str | None:
        """Why no parameter vector of this structure can pass ``certificate`` (``"paper"``:
        g1, g2, g3 < 1; ``"loop"``: the direct loop gain), or ``None`` if some can. The
        tuner asks before any work is spent (:func:`dualaxis.tuning.check_certifiable`)."""
        return None

    # ------------------------------------------------------------------ design files
    @classmethod
    def from_table(cls, table: Any) -> tuple[Compensator, list[float]]:
        """Read the ``[compensator]`` table (``kind`` already consumed).

        ``table`` offers ``number``, ``quantity`` (a physical value with a unit, e.g.
        ``table.quantity("N", "frequency", 100.0)``: :mod:`dualaxis.core.units`), ``numbers``,
        ``matrix``, ``string``, ``has`` and ``finish`` (:class:`dualaxis.io.table.Table`);
        return the structure and the parameter row. Unknown keys are refused by
        ``table.finish()``.
        """
        table.finish()
        return cls(), []

    def as_dict(self, params: np.ndarray | None = None) -> dict:
        """The ``[compensator]`` table: ``kind``, the structure, and the parameters of
        the first row of ``params`` if given (inverse of :meth:`from_table`)."""
        return {"kind": self.kind}

    # ------------------------------------------------------------------ simulation
    def reference_init(self, params: np.ndarray, sample_time: float) -> Any:
        """The state of the numpy reference update for ``B`` candidates."""
        return None

    def reference_step(self, state: Any, params: np.ndarray, eps: np.ndarray) -> np.ndarray:
        """One sample of the reference update: ``(B,)`` contour errors (m) -> ``d`` (V)."""
        raise NotImplementedError

    def reference_couple(
        self,
        state: Any,
        params: np.ndarray,
        eps: np.ndarray,
        e_x: np.ndarray,
        e_y: np.ndarray,
        sin_t: float,
        cos_t: float,
        kappa: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One sample of the compensator in the loop: ``(d, dx, dy)`` (V), its output and the
        corrections it adds to the X and Y commands, from the Eq. 1 contour error ``eps``,
        the axis errors ``e_x, e_y`` (m, ``(B,)``), the path direction and its curvature
        ``kappa`` (1/m) at the reference point.

        Default: :meth:`reference_step` on ``eps``, distributed by Eq. 3
        (``+sin(theta) d``, ``-cos(theta) d``). A compensator that couples otherwise (the
        variable-gain CCC) overrides this and gives its compiled stage a ``couple``."""
        d = self.reference_step(state, params, eps)
        return d, sin_t * d, -cos_t * d

    @classmethod
    def declares_compiled(cls) -> bool:
        """Whether this very class declares :meth:`compiled`.

        A subclass may change the law (say, the activation) without touching the compiled
        update it inherits, so the kernel uses a compiled update only for the class that
        declares it; a subclass that keeps its parent's law says so by declaring
        ``compiled`` again (``return super().compiled()``)."""
        return "compiled" in cls.__dict__

    def compiled(self) -> CompiledStage:
        """The compiled update spliced into the kernel (see :class:`CompiledStage`)."""
        raise NotImplementedError(
            f"compensator {self.kind!r} has no compiled update; use engine='numpy'"
        )

    def c_code(self, params: np.ndarray) -> CCode:
        """The compensator with one design's ``params (P,)`` in C (:class:`CCode`), for
        ``dualaxis export``. A kind without it cannot be exported, and says so."""
        raise DesignError(
            f"the {self.kind!r} compensator has no C implementation: it cannot be exported"
        )

    def exported_c(self, params: np.ndarray) -> CCode:
        """:meth:`c_code`, where this very class declares it: a subclass with a law of its
        own must not export its parent's C silently."""
        if "c_code" not in type(self).__dict__:
            return Compensator.c_code(self, params)
        return self.c_code(params)

    @property
    def filter_time(self) -> float:
        """Time constant ``1/N`` (s) of a derivative input; 0 for an ideal derivative."""
        n = getattr(self, "derivative_filter", math.inf)
        return 0.0 if math.isinf(n) else 1.0 / n

    # ------------------------------------------------------------------ certificate
    def gain_bound(self, params: np.ndarray) -> np.ndarray:
        """``gamma_c`` per candidate: ``|d| <= gamma_c ||v||`` for the static map from the
        compensator's input vector ``v`` to ``d`` (``(B,)``)."""
        return np.zeros(self.check_params(params).shape[0])

    def linear_map(
        self, params: np.ndarray, domain: str, sample_time: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(num, den)`` (``(B, n)`` polynomials, highest power first, in ``w = z - 1``
        for ``domain="discrete"`` or ``s``) of the map ``eps -> d``: exact for a linear
        compensator, its linearisation at ``eps = 0`` otherwise."""
        nb = self.check_params(params).shape[0]
        return np.zeros((nb, 1)), np.ones((nb, 1))

    def eps_gain(
        self,
        params: np.ndarray,
        linear_map: tuple[np.ndarray, np.ndarray],
        domain: str,
        sample_time: float,
        min_decay: float,
    ) -> np.ndarray:
        """``gamma_eps``: a bound on the L2 gain from ``eps`` to ``d`` (V/m), ``(B,)``;
        ``linear_map`` is what :meth:`linear_map` returned."""
        return np.zeros(self.check_params(params).shape[0])

    def loop_gain(self, params: np.ndarray, context: LoopContext) -> np.ndarray:
        """A bound on the gain around the coupling loop at a *constant* angle, ``(B,)``.

        Default: for a linear compensator the exact ``||C_c M||_inf``
        (:func:`~dualaxis.lti.coupling.exact_loop_gain`); otherwise the bound
        ``gamma_eps (sin^2 ||H_x|| + cos^2 ||H_y||)``, valid for any ``gamma_eps``."""

        if self.linear:
            return exact_loop_gain(context)
        (sx2, sy2), (hx, hy) = context.weights, context.norms
        return safe_mul(context.gamma_eps, sx2, hx) + safe_mul(context.gamma_eps, sy2, hy)
