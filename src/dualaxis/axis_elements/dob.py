"""A disturbance observer per axis: the nominal plant's inverse with a binomial Q filter.

Each axis's nominal plant ``K / (s (s + a))``, sampled with a zero-order hold at ``h``, is
``y[k] + a1 y[k-1] + a2 y[k-2] = b1 v[k-1] + b0 v[k-2]`` with ``v`` the plant's input
(``a1 = -(1 + p_a)``, ``a2 = p_a = exp(-a h)``, ``b1``, ``b0`` the ZOH numerator in closed
form). A disturbance ``w`` at the plant's input adds ``b1 w[k-1] + b0 w[k-2]`` to the
right-hand side, so the residual

    ``r[k] = (y[k] + a1 y[k-1] + a2 y[k-2] - b1 v[k-1] - b0 v[k-2]) / (b1 + b0)``

is, on the nominal plant, ``w`` filtered by ``(b1 z^-1 + b0 z^-2) / (b1 + b0)`` (unit DC
gain, about 1.5 samples late). This is the nominal inverse ``P_n^-1`` with its ZOH zero
(near ``-1``, not invertible) replaced by its DC value, and is causal: it needs no
future sample, whatever the order of ``Q``. The estimate is ``r`` through the binomial
low-pass ``Q(z) = ((1 - p) / (1 - p z^-1))^n`` of order ``n`` = 2 or 3 (``order``) with
``p = exp(-2 pi f_Q h)``, ``f_Q`` the tuned ``bandwidth`` (Hz), and the element subtracts
``gain`` (0..1) times it from the command, before the drive limit.

``v`` is the command the drive applies, ``delay`` samples before it reaches the plant
(the drive's computation delay, as the simulators model it): ``v[k-1] = u[k-1-delay]``,
with ``u`` the applied command (after the DAC and the slew limit, so a clipped command
does not wind the estimate up). The update keeps the last ``delay + 2`` applied commands.

Under an uncertainty set the observer keeps the nominal plant and delay
(:meth:`DisturbanceObserver.with_nominal`), as a drive's observer does: the sampled
machine differs from the model. The observer feeds the measurement back, so it is
*inside* the loop: :meth:`DisturbanceObserver.loop_parts` gives its state-space model,
which the frozen-heading certificate and its relatives include.

Design file::

    [[axis_element]]
    kind = "disturbance-observer"
    order = 2            # of Q: 2 or 3
    bandwidth_x = 20.0   # Hz
    bandwidth_y = 20.0
    gain_x = 1.0         # 0..1
    gain_y = 1.0
    # optional: the model, if it is not the loop's own plant and drive delay
    plant_gain_x = 0.1712   # K, m/(V s^2)
    plant_pole_x = 13.82    # a, 1/s
    plant_gain_y = 0.26615
    plant_pole_y = 12.571
    model_delay_x = 0       # samples
    model_delay_y = 0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from dualaxis.axis_elements.base import (
    AxisElement,
    CompiledElement,
    ElementCCode,
    ElementContext,
    LoopPart,
    check_nonneg,
    plant_inverse,
)
from dualaxis.axis_elements.c_export import c_literal
from dualaxis.axis_elements.registry import register_element
from dualaxis.core.errors import DesignError
from dualaxis.elements.drive import MAX_DELAY

__all__ = ["DisturbanceObserver", "zoh_double_pole"]

#: The optional model keys, in the order of :attr:`DisturbanceObserver.nominal`.
MODEL_KEYS = (
    "plant_gain_x", "plant_pole_x", "plant_gain_y", "plant_pole_y", "model_delay_x",
    "model_delay_y",
)  # fmt: skip

_inline = njit(cache=True, inline="always", fastmath=False, error_model="numpy")


def zoh_double_pole(gain: float, pole: float, h: float) -> tuple[float, float, float, float]:
    """``(b1, b0, a1, a2)``: the ZOH sampling at ``h`` (s) of ``gain / (s (s + pole))``
    (m/(V s^2), 1/s), ``(b1 z + b0) / (z^2 + a1 z + a2)``, in closed form."""
    if pole == 0.0:
        b = gain * h * h / 2.0
        return b, b, -2.0, 1.0
    pa = math.exp(-pole * h)
    q = (1.0 - pa) / pole
    return gain / pole * (h - q), gain / pole * (q - h * pa), -(1.0 + pa), pa


@_inline
def _axis(k, y, u, hu, yh, q, ep, pr, gr, es, o, d, order, add, n):
    """One axis's observer for the block at sample ``k``, in one unit-stride pass over the
    candidates (vectorised by LLVM), the expressions of
    :meth:`DisturbanceObserver.reference_step` in its order. ``hu`` is a ring of the
    last ``d + 2`` applied commands: ``u[k-1-i]`` in row ``(k - i) mod (d + 2)`` (the
    values of a shifted history, without the shift)."""
    b1, b0, a1, a2 = es[o], es[o + 1], es[o + 2], es[o + 3]
    c = b1 + b0
    if k == 0:
        for j in range(n):
            yh[0, j] = y[j]
            yh[1, j] = y[j]
    ring = d + 2
    w, rd, rd1 = k % ring, (k - d) % ring, (k - d - 1) % ring
    if order == 2:
        for j in range(n):
            hd, hd1 = hu[rd, j], hu[rd1, j]
            hu[w, j] = u[j]
            if d == 0:
                hd = u[j]
            x = (y[j] + a1 * yh[0, j] + a2 * yh[1, j] - b1 * hd - b0 * hd1) / c
            yh[1, j] = yh[0, j]
            yh[0, j] = y[j]
            p = ep[pr, j]
            x = p * q[0, j] + (1.0 - p) * x
            q[0, j] = x
            x = p * q[1, j] + (1.0 - p) * x
            q[1, j] = x
            add[j] = add[j] - ep[gr, j] * x
    else:  # order 3 (the only other)
        for j in range(n):
            hd, hd1 = hu[rd, j], hu[rd1, j]
            hu[w, j] = u[j]
            if d == 0:
                hd = u[j]
            x = (y[j] + a1 * yh[0, j] + a2 * yh[1, j] - b1 * hd - b0 * hd1) / c
            yh[1, j] = yh[0, j]
            yh[0, j] = y[j]
            p = ep[pr, j]
            x = p * q[0, j] + (1.0 - p) * x
            q[0, j] = x
            x = p * q[1, j] + (1.0 - p) * x
            q[1, j] = x
            x = p * q[2, j] + (1.0 - p) * x
            q[2, j] = x
            add[j] = add[j] - ep[gr, j] * x


@_inline
def _init(ep, es, sig, n):
    order, dx, dy = int(es[0]), int(es[1]), int(es[2])
    return (
        np.zeros((dx + 2, n)), np.zeros((dy + 2, n)), np.zeros((2, n)), np.zeros((2, n)),
        np.zeros((order, n)), np.zeros((order, n)),
    )  # fmt: skip


@_inline
def _update(ws, ep, es, k, sig, mx, my, ux, uy, add_x, add_y, rp_x, rp_y, n, h):
    hux, huy, yhx, yhy, qx, qy = ws
    order, dx, dy = int(es[0]), int(es[1]), int(es[2])
    _axis(k, mx, ux, hux, yhx, qx, ep, 0, 2, es, 3, dx, order, add_x, n)
    _axis(k, my, uy, huy, yhy, qy, ep, 1, 3, es, 7, dy, order, add_y, n)


@register_element
@dataclass(frozen=True)
class DisturbanceObserver(AxisElement):
    """Disturbance observer on both axes (see the module docstring).

    ``nominal``: ``(K_x, a_x, K_y, a_y, delay_x, delay_y)`` of the model, fixed by
    :meth:`with_nominal`; ``None`` (or a ``None`` entry) reads the loop's own plants and
    delays."""

    order: int = 2
    nominal: tuple[float | None, ...] | None = None
    kind = "disturbance-observer"
    placement = "inside"

    def __post_init__(self) -> None:
        o = self.order
        if isinstance(o, bool) or not isinstance(o, int | float) or o not in (2, 3):
            raise DesignError(f"disturbance-observer order must be 2 or 3, got {o!r}")
        object.__setattr__(self, "order", int(o))
        if self.nominal is not None:
            nom = tuple(self.nominal)
            if len(nom) != 6:
                raise DesignError("disturbance-observer nominal needs 6 entries (K, a, K, a, d, d)")
            for name, v in zip(MODEL_KEYS, nom, strict=True):
                if v is None:
                    continue
                check_nonneg(v, f"disturbance-observer {name}", positive=name.startswith("plant_g"))
                if name.startswith("model_delay") and (v != int(v) or v > MAX_DELAY):
                    raise DesignError(
                        f"disturbance-observer {name} must be a whole number 0-{MAX_DELAY}, "
                        f"got {v!r}"
                    )
            object.__setattr__(self, "nominal", nom)

    @property
    def param_names(self) -> tuple[str, ...]:
        return ("bandwidth_x", "bandwidth_y", "gain_x", "gain_y")

    def parameter_bounds(self, context: ElementContext) -> list[tuple[float, float, str]]:
        self.settings(context)  # refuses another plant form here, before any tuning
        top = 0.1 / context.sample_time
        return [(1.0, top, "log"), (1.0, top, "log"), (0.0, 1.0, "linear"), (0.0, 1.0, "linear")]

    def check_params(self, params: Any, what: str = "") -> np.ndarray:
        p = super().check_params(params, what)
        if np.any(p[:, :2] <= 0.0):
            raise DesignError("disturbance-observer bandwidths must be positive (Hz)")
        if np.any((p[:, 2:] < 0.0) | (p[:, 2:] > 1.0)):
            raise DesignError("disturbance-observer gains must be within 0..1")
        return p

    @classmethod
    def from_table(cls, table: Any) -> tuple[AxisElement, list[float]]:
        model = tuple(table.number(n, None) for n in MODEL_KEYS)
        el = cls(order=table.number("order", 2), nominal=None if set(model) == {None} else model)
        params = [
            table.number(n, d) for n, d in zip(el.param_names, (20.0, 20.0, 1.0, 1.0), strict=True)
        ]
        table.finish()
        el.check_params(params, "disturbance-observer parameters")
        return el, params

    def as_dict(self, params: np.ndarray | None = None) -> dict:
        out = {**super().as_dict(params), "order": self.order}
        for name, v in zip(MODEL_KEYS, self.nominal or (), strict=False):
            if v is not None:
                out[name] = v
        return out

    def with_nominal(self, context: ElementContext) -> AxisElement:
        if self.nominal is not None and None not in self.nominal:
            return self
        (ax, ix), (ay, iy) = (plant_inverse(p) for p in context.plants)
        own = (1.0 / ix, ax / ix, 1.0 / iy, ay / iy, int(context.delays[0]), int(context.delays[1]))
        given = self.nominal or (None,) * 6
        nom = tuple(o if g is None else g for g, o in zip(given, own, strict=True))
        return DisturbanceObserver(order=self.order, nominal=nom)

    def settings(self, context: ElementContext) -> np.ndarray:
        bound = self.with_nominal(context)
        assert isinstance(bound, DisturbanceObserver) and bound.nominal is not None
        kx, ax, ky, ay, dx, dy = (float(v) for v in bound.nominal)  # type: ignore[arg-type]
        h = context.sample_time
        return np.array(
            [float(self.order), float(dx), float(dy),
             *zoh_double_pole(kx, ax, h), *zoh_double_pole(ky, ay, h)]
        )  # fmt: skip

    def rows(self, params: np.ndarray, gains: np.ndarray, context: ElementContext) -> np.ndarray:
        p = self.check_params(params)
        h = context.sample_time
        if np.any(p[:, :2] >= 0.5 / h):
            raise DesignError(
                f"disturbance-observer bandwidths must be below the Nyquist frequency "
                f"{0.5 / h:g} Hz"
            )
        return np.hstack([np.exp(-2.0 * np.pi * p[:, :2] * h), p[:, 2:]])

    def reference_init(self, rows: np.ndarray, settings: np.ndarray, sig: np.ndarray) -> Any:
        nb = rows.shape[0]
        order, dx, dy = (int(v) for v in settings[:3])
        return [(np.zeros((d + 2, nb)), np.zeros((2, nb)), np.zeros((order, nb))) for d in (dx, dy)]

    def reference_step(
        self, state, rows, settings, k, sig, mx, my, ux, uy, add_x, add_y, rp_x, rp_y
    ):
        order = int(settings[0])
        for a, (y, u, add) in enumerate(((mx, ux, add_x), (my, uy, add_y))):
            hu, yh, q = state[a]
            d = int(settings[1 + a])
            b1, b0, a1, a2 = settings[3 + 4 * a : 7 + 4 * a]
            if k == 0:
                yh[:] = y
            hu[1:] = hu[:-1].copy()
            hu[0] = u
            r = (y + a1 * yh[0] + a2 * yh[1] - b1 * hu[d] - b0 * hu[d + 1]) / (b1 + b0)
            yh[1] = yh[0]
            yh[0] = y
            p = rows[:, a]
            x = r
            for i in range(order):
                x = p * q[i] + (1.0 - p) * x
                q[i] = x
            add -= rows[:, 2 + a] * x

    def compiled(self) -> CompiledElement:
        return CompiledElement(_init, _update)

    def c_code(self, rows: np.ndarray, settings: np.ndarray, name: str) -> ElementCCode:
        """The observer per axis with this design's model and filter, in
        :meth:`reference_step`'s order. It reads the measured position and the command the
        drive applied at the previous sample (``applied_x``, ``applied_y``: after its DAC,
        range and slew limit, as the simulators feed it; 0 at the first sample), which the
        C cannot know itself: the DAC and the slew limit are the drive's. The state holds
        the last ``delay + 2`` applied commands, the last two positions and ``Q``'s
        stages."""
        order = int(settings[0])
        lines, state = [], []
        for a, axis in enumerate("xy"):
            d = int(settings[1 + a])
            b1, b0, a1, a2 = (float(v) for v in settings[3 + 4 * a : 7 + 4 * a])
            p, g = float(rows[a]), float(rows[2 + a])
            lit = {k: c_literal(v) for k, v in
                   (("b1", b1), ("b0", b0), ("a1", a1), ("a2", a2), ("c", b1 + b0), ("p", p),
                    ("q", 1.0 - p), ("g", g))}  # fmt: skip
            hu, yh, q, y = f"e->hu_{axis}", f"e->yh_{axis}", f"e->q_{axis}", f"in->pos_{axis}"
            state += [f"dax_real hu_{axis}[{d + 2}];", f"dax_real yh_{axis}[2];",
                      f"dax_real q_{axis}[{order}];"]  # fmt: skip
            lines.append(
                f"{{\n    dax_real r, x;\n    int i;\n"
                f"    if (first) {{\n        {yh}[0] = {y};\n        {yh}[1] = {y};\n    }}\n"
                f"    for (i = {d + 1}; i > 0; --i) {hu}[i] = {hu}[i - 1];\n"
                f"    {hu}[0] = in->applied_{axis};\n"
                f"    r = ({y} + {lit['a1']} * {yh}[0] + {lit['a2']} * {yh}[1] "
                f"- {lit['b1']} * {hu}[{d}] - {lit['b0']} * {hu}[{d + 1}]) / {lit['c']};\n"
                f"    {yh}[1] = {yh}[0];\n    {yh}[0] = {y};\n    x = r;\n"
                f"    for (i = 0; i < {order}; ++i) {{\n"
                f"        x = {lit['p']} * {q}[i] + {lit['q']} * x;\n        {q}[i] = x;\n    }}\n"
                f"    add_{axis} = add_{axis} - {lit['g']} * x;\n}}\n"
            )
        inputs = (
            "dax_real applied_x, applied_y; /* V: the command each drive applied at the "
            "previous sample, after its DAC and slew limit (its read-back, or the previous "
            "u_x, u_y where it applies them unchanged); 0 at the first */",
        )
        return ElementCCode(tuple(state), "".join(lines), inputs=inputs)

    def loop_parts(self, params: np.ndarray, context: ElementContext) -> tuple[LoopPart, ...]:
        """Per axis, states ``[y[k-1], y[k-2], u[k-1] .. u[k-2-delay], q_1 .. q_n]``."""
        rows = self.rows(params, np.zeros((np.atleast_2d(params).shape[0], 6)), context)
        es = self.settings(context)
        nb, order = rows.shape[0], self.order
        parts = []
        for a in range(2):
            d = int(es[1 + a])
            b1, b0, a1, a2 = es[3 + 4 * a : 7 + 4 * a]
            c = b1 + b0
            m = 2 + (d + 2) + order
            hu0, q0 = 2, 2 + d + 2
            amat = np.zeros((nb, m, m))
            b_y, b_u = np.zeros((nb, m)), np.zeros((nb, m))
            b_y[:, 0] = 1.0
            amat[:, 1, 0] = 1.0
            b_u[:, hu0] = 1.0
            for i in range(1, d + 2):
                amat[:, hu0 + i, hu0 + i - 1] = 1.0
            row = np.zeros((nb, m))
            row[:, 0], row[:, 1] = a1 / c, a2 / c
            row[:, hu0 + d], row[:, hu0 + d + 1] = -b1 / c, -b0 / c
            ry = np.full(nb, 1.0 / c)
            p = rows[:, a]
            for i in range(order):
                row = (1.0 - p)[:, None] * row
                row[:, q0 + i] += p
                ry = (1.0 - p) * ry
                amat[:, q0 + i, :] = row
                b_y[:, q0 + i] = ry
            g = rows[:, 2 + a]
            parts.append(LoopPart(a, amat, b_y, b_u, -g[:, None] * row, -g * ry))
        return tuple(parts)
