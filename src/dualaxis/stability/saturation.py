"""A local certificate for the drives' command limit: an invariant ellipsoid of the loop
in which no drive saturates (issue 22, item 4b).

The limit ``|u| <= u_max`` with conditional-integration anti-windup
(:func:`dualaxis.elements.controllers.pid_law`) is a sector ``[0, 1]`` element, and a
sector that contains 0 admits the open loop with its integrators: no *global* certificate
exists. A local one: if ``V = x' P x`` decreases along the linear loop for every heading
sequence (:func:`dualaxis.stability.lmi.common_lyapunov`), every level set
``E(c) = {x' P x <= c}`` is invariant under the linear loop. Choose the largest ``c`` for
which every command stays within its limit on ``E(c)`` for every heading:

    c = min_i u_max,i^2 / max_theta U_i(theta) P^-1 U_i(theta)'

(``U_i`` the command row of axis ``i``, ``u_i = U_i x``). Inside ``E(c)`` the clip never
acts and the anti-windup never holds (it holds only while ``|u| > u_max``), so the loop as
simulated *is* the linear loop there: every state in ``E(c)`` converges, for any heading
sequence. Since ``U_i P^-1 U_i'`` is convex in the curve's point
``(sin, cos, cos 2theta, sin 2theta)`` (the rows are affine in it), its maximum over the
curve is bounded by its maximum over the vertices of the polytope that
:func:`~dualaxis.stability.lmi.curve_vertices` builds (both halves of the circle): ``c``
is sound, not a grid estimate.

Along a test (a circle, a corner) the same argument holds for deviations: if the nominal
run's commands peak at ``u_peak < u_max``, a deviation ``dx`` of the state obeys the linear
loop as long as ``|U_i dx| <= u_max - u_peak``; the ellipsoid with that margin in place of
``u_max`` is the set of perturbations the test tolerates without saturating.

The network (:mod:`~dualaxis.stability.lure`): ``u_x = u_fb,x + sin W2 w``,
``u_y = u_fb,y - cos W2 w`` with every unit's ``|w_j| <= L |C_j(theta) x|`` (the sector), so
``|u_i| <= sqrt(c) (||u_fb,i||_Q + L sum_j |W2_j| max_theta ||C_j(theta)||_Q)`` on ``E(c)``
(``Q = P^-1``, ``||r||_Q = sqrt(r Q r')``; ``||C_j||_Q`` is convex in ``(sin, cos)``, so its
vertex maximum bounds it): :func:`network_saturation_region`, with ``P`` the circle
criterion's. A deviation from a nominal run obeys the same Lur'e loop with the units'
increments ``phi_j(z_j + dz_j) - phi_j(z_j)``, which lie in the same sector (the units are
slope-restricted in ``[0, L]``), so the margin form holds for the network too.

:func:`local_verdict` is the tuner's ``local`` certificate: the any-heading proof holds,
the region is not empty, and along the design's tests the commands never reach the limit
(the nominal run is then the linear loop's, and every deviation in the margin ellipsoid
stays unsaturated and decays).

Not covered (``scope``): friction (a nonlinear force the linear loop leaves out), the
DAC's quantisation, the slew limit, encoder quantisation and noise. The region is for the
loop at rest (references held): along a path, the margin form above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dualaxis.lti.closed_loop import LoopModel
from dualaxis.stability.lmi import curve_vertices
from dualaxis.stability.lure import LureModel

__all__ = [
    "SaturationRegion",
    "command_rows",
    "local_verdict",
    "network_saturation_region",
    "saturation_region",
    "with_margin",
]

SCOPE = (
    "local: the ellipsoid x'Px <= level of the linear loop, inside which no drive command "
    "reaches its limit (so the anti-windup never acts); outside: friction, DAC and encoder "
    "quantisation, the slew limit, noise"
)


@dataclass(frozen=True)
class SaturationRegion:
    """The invariant, unsaturated ellipsoid ``{x : x' P x <= level}`` of one candidate.

    Attributes
    ----------
    level : the level ``c`` (0 if a command row is unbounded on every ellipsoid)
    lyapunov : ``P`` (loop-model coordinates)
    extent_x, extent_y : the largest ``|y_x|``, ``|y_y|`` (m) in the ellipsoid
    extent_eps : the largest contour error ``|eps|`` (m) in it over the headings (grid)
    limits : the command limits used, V
    scope : what the region covers and what lies outside
    """

    level: float
    lyapunov: np.ndarray
    extent_x: float
    extent_y: float
    extent_eps: float
    limits: tuple[float, float]
    scope: str = SCOPE


def _both_halves() -> np.ndarray:
    """Polytope vertices ``(sin, cos, cos2, sin2)`` covering the whole circle."""
    v = curve_vertices(12)
    flip = v * np.array([-1.0, -1.0, 1.0, 1.0])
    return np.vstack([v, flip])


def command_rows(model: LoopModel, index: int, points: np.ndarray) -> np.ndarray:
    """``(V, 2, n)`` the command rows ``U_x, U_y`` at the points ``(sin, cos, cos2, sin2)``:
    ``u_x = u_fb,x + sin d``, ``u_y = u_fb,y - cos d``, ``d = Ck xk + Dk eps``."""
    if model.feedback_rows is None or model.output_rows is None:
        raise ValueError("the loop model does not carry its command rows")
    fb = model.feedback_rows[index]
    yx, yy = model.output_rows[index]
    assert model.compensator_rows is not None and model.compensator_feedthrough is not None
    ck = model.compensator_rows[index]
    dk = float(model.compensator_feedthrough[index])
    s, c = points[:, 0:1], points[:, 1:2]
    eps = -s * yx[None, :] + c * yy[None, :]
    d = ck[None, :] + dk * eps
    return np.stack([fb[0][None, :] + s * d, fb[1][None, :] - c * d], axis=1)


def _quad(rows: np.ndarray, q: np.ndarray) -> np.ndarray:
    return np.einsum("...i,ij,...j->...", rows, q, rows)


def saturation_region(
    model: LoopModel,
    index: int,
    lyapunov: np.ndarray,
    limits: tuple[float, float],
) -> SaturationRegion:
    """The largest level set of ``V = x' lyapunov x`` on which no command exceeds
    ``limits`` (V, per axis) for any heading; see the module docstring. ``lyapunov`` must
    be a certified common Lyapunov matrix of ``model``'s candidate ``index`` (the region
    is invariant only then)."""
    p = 0.5 * (lyapunov + lyapunov.T)
    q = np.linalg.inv(p)
    rows = command_rows(model, index, _both_halves())  # (V, 2, n)
    worst = _quad(rows, q).max(axis=0)  # (2,)
    lim = np.asarray(limits, dtype=float)
    with np.errstate(divide="ignore"):
        level = float(np.min(np.where(worst > 0, lim**2 / worst, np.inf)))
    if not math.isfinite(level):
        level = 0.0 if not np.all(np.isfinite(worst)) else math.inf
    assert model.output_rows is not None
    return _region(level, p, q, model.output_rows[index], lim)


def _region(level: float, p: np.ndarray, q: np.ndarray, outputs, lim) -> SaturationRegion:
    """The region of level ``level`` with its extents in the positions and the contour
    error (``outputs``: the rows ``y_x``, ``y_y``)."""
    yx, yy = outputs
    th = np.linspace(0.0, 2.0 * math.pi, 721, endpoint=False)
    eps = -np.sin(th)[:, None] * yx[None, :] + np.cos(th)[:, None] * yy[None, :]

    def extent(r) -> float:
        return (
            float(math.sqrt(level * float(np.max(_quad(r, q))))) if level < math.inf else math.inf
        )

    return SaturationRegion(
        level=level,
        lyapunov=p,
        extent_x=extent(yx[None, :]),
        extent_y=extent(yy[None, :]),
        extent_eps=extent(eps),
        limits=(float(lim[0]), float(lim[1])),
    )


def with_margin(region: SaturationRegion, peaks: tuple[float, float]) -> SaturationRegion:
    """The region of deviations about a run whose commands peak at ``peaks`` (V, per axis):
    the limits become the margins ``u_max - u_peak`` (level 0 when a run saturates)."""
    m = np.maximum(0.0, np.asarray(region.limits) - np.abs(np.asarray(peaks, dtype=float)))
    scale = float(np.min(m / np.asarray(region.limits)))
    # Every command row's bound scales with its limit, so the level scales with the
    # squared smallest margin ratio and the extents with the ratio.
    return SaturationRegion(
        level=region.level * scale**2,
        lyapunov=region.lyapunov,
        extent_x=region.extent_x * scale,
        extent_y=region.extent_y * scale,
        extent_eps=region.extent_eps * scale,
        limits=(float(m[0]), float(m[1])),
    )


def network_saturation_region(
    model: LureModel,
    index: int,
    lyapunov: np.ndarray,
    limits: tuple[float, float],
) -> SaturationRegion:
    """:func:`saturation_region` of the network's Lur'e loop (module docstring): the level
    set of the circle criterion's ``V = x' lyapunov x`` on which no command exceeds
    ``limits`` (V) for any heading and any unit output in the sector."""
    if model.feedback_rows is None or model.output_rows is None or model.w2 is None:
        raise ValueError("the Lur'e model does not carry its command rows")
    p = 0.5 * (lyapunov + lyapunov.T)
    q = np.linalg.inv(p)
    pts = _both_halves()
    w = np.column_stack([np.ones(pts.shape[0]), pts])
    cm = np.einsum("vi,ihn->vhn", w, model.c_terms[:, index])  # (V, H, n)
    unit = np.sqrt(np.maximum(_quad(cm, q), 0.0)).max(axis=0)  # (H,) max_theta ||C_j||_Q
    net = model.slope * float(np.sum(np.abs(model.w2[index]) * unit))
    fb = np.sqrt(np.maximum(_quad(model.feedback_rows[index], q), 0.0))  # (2,)
    bound = fb + net  # |u_i| <= sqrt(c) bound_i on E(c)
    lim = np.asarray(limits, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        level = float(np.min(np.where(bound > 0, (lim / bound) ** 2, np.inf)))
    if math.isnan(level):
        level = 0.0
    return _region(level, p, q, model.output_rows[index], lim)


def local_verdict(
    region: SaturationRegion | None,
    peaks: tuple[float, float] | None,
    proof: str = "not certified (no any-heading proof)",
    resolution: tuple[float, float] = (0.0, 0.0),
) -> tuple[bool, str, SaturationRegion | None]:
    """The ``local`` certificate of one candidate: ``(passes, reason, margin region)``.

    ``region``: the at-rest region of a *certified* Lyapunov function (``None`` if the
    any-heading proof failed); ``peaks``: the largest applied command of each axis (V) over
    every run of the design's tests (``None``: no test given). It passes when the proof
    holds, the region is not empty and no test's command reaches its limit (to 1e-9
    relative, :func:`~dualaxis.simulation.metrics.drive_effort`'s saturation test); the
    margin region (:func:`with_margin`) is then the set of state deviations about the
    test's run that never saturate and decay. ``proof``: the any-heading proof's verdict, returned as
    the reason when it failed (``"not certified (solver: ...)"`` and the like).
    ``resolution``: each axis's DAC step (V): a clipped command is quantised to the code
    below the limit, so a run within one step of the limit counts as saturated."""
    if region is None:
        return False, proof, None
    if peaks is None:
        return False, "not computed (no test to check against the drive limit)", None
    pk = np.abs(np.asarray(peaks, dtype=float))
    lim = np.asarray(region.limits, dtype=float)
    if not np.all(np.isfinite(pk)):
        return False, "not certified (the test's run is not finite)", None
    if not np.any(np.isfinite(lim)):
        return True, "certified (no command limit: the any-heading proof alone)", region
    hit = [
        f"{a} {v:.4g} V of {m:.4g} V"
        for a, v, m, r in zip("XY", pk, lim, resolution, strict=True)
        if math.isfinite(m) and v >= m * (1.0 - 1e-9) - r
    ]
    if hit:
        return False, "not certified (the test saturates the drive: " + ", ".join(hit) + ")", None
    if not region.level > 0:
        return False, "not certified (no unsaturated ellipsoid: a command row is unbounded)", None
    finite = np.isfinite(lim)
    marg = with_margin(
        SaturationRegion(region.level, region.lyapunov, region.extent_x, region.extent_y,
                         region.extent_eps, tuple(np.where(finite, lim, 1.0))),  # type: ignore[arg-type]
        tuple(np.where(finite, pk, 0.0)),  # type: ignore[arg-type]
    )  # fmt: skip
    return True, f"certified (the test's deviations up to |eps| {marg.extent_eps:.3g} m)", marg
