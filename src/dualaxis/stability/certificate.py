"""The small-gain stability certificate of a population (Eqs. 14-19, docs/method.md §5).

:func:`certify` combines the nominal stability of the two PID axis loops
(:mod:`~dualaxis.stability.nominal`), their H-infinity norms (:mod:`~dualaxis.lti.hinf`)
and the compensator's own terms (its ``gain_bound``, ``linear_map``, ``eps_gain`` and
``loop_gain`` methods; :mod:`~dualaxis.lti.coupling`) into the paper's conditions ``g1, g2, g3``
(:mod:`~dualaxis.lti.small_gain`), the direct loop gain and the stability of the
coupled loop. See ``docs/stability.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from dualaxis.core.jsonio import finite_or_none
from dualaxis.lti.axis_loop import coupled_polynomials
from dualaxis.lti.coupling import LoopContext
from dualaxis.lti.domains import MIN_DECAY, check_domain
from dualaxis.lti.hinf import hinf_in_variable
from dualaxis.lti.loop_roots import loop_summary, summarise_roots
from dualaxis.lti.polynomials import degree, polyadd
from dualaxis.lti.small_gain import angle_weights, frozen_angles, paper_conditions, safe_mul
from dualaxis.machine.system import DualAxisSystem
from dualaxis.stability.as_simulated import loop_as_simulated
from dualaxis.stability.nominal import axis_loops

__all__ = ["Certificate", "certify"]


@dataclass(frozen=True)
class Certificate:
    """Stability certificate of a population; every array field is ``(B,)``.

    Attributes
    ----------
    domain : ``"discrete"`` or ``"continuous"``
    nominal_stable_x, nominal_stable_y, nominal_stable : PID loops without compensator
    spectral_x, spectral_y : ``max |z|`` (discrete) or ``max Re s`` (rad/s, continuous)
    hinf_x, hinf_y : ``||H_x||_inf``, ``||H_y||_inf`` (m/V); inf when unstable
    peak_freq_x, peak_freq_y : frequency of those peaks, rad/s
    gamma_c : the compensator's static gain bound (``compensator.gain_bound``)
    gamma_eps : L2 gain bound of the operator ``eps -> d`` (V/m)
    g1, g2, g3 : the paper's Eqs. 15, 17, 19
    loop_gain : the direct small-gain loop gain (docs/method.md §5)
    paper_certified : nominal and ``g1, g2, g3 < 1``
    loop_certified : nominal and ``loop_gain < 1``
    coupled_stable : stability of the coupled linear(ised) loop without the drives' delay
        (see :func:`certify`)
    frozen_spectral : ``max |eig|`` of the loop as simulated (delay, filters) over the
        frozen headings (:mod:`~dualaxis.stability.frozen`); NaN on the screening path
    frozen_stable : ``frozen_spectral < exp(-min_decay h)``: exact at each frozen heading
    gain_margin : largest factor on the compensator's output keeping ``frozen_stable``
        (``inf``: none up to 1e4; NaN: not computed or no compensator)
    lmi_certified : a common quadratic Lyapunov function proves the loop as simulated
        stable for every heading sequence (:mod:`~dualaxis.stability.lmi`); never for a
        nonlinear compensator (``lmi_reason`` then points to ``sector_certified``)
    lmi_reason : ``"certified"``, ``"not computed"`` or why not (per candidate)
    sector_certified : the circle criterion proves the loop with the network's tanh units
        as they are (sector ``[0, L]``), for every heading sequence
        (:mod:`~dualaxis.stability.sector`); for a linear compensator it is ``lmi_certified``
    sector_reason : its verdict, like ``lmi_reason``
    saturation_eps, saturation_position : the largest contour error and axis position
        error (m) in the invariant ellipsoid of the LMI's Lyapunov function inside which no
        drive command reaches its limit (:mod:`~dualaxis.stability.saturation`: a local
        certificate of the +-10 V limit); NaN when not computed or not certified
        (for the network: the circle criterion's Lyapunov function, the units anywhere in
        their sector)
    local_certified : the any-heading proof (``lmi`` / ``sector``) holds, its unsaturated
        ellipsoid is not empty and the design's tests (``certify(peaks=...)``) never drive
        a command to its limit: along each test the loop as simulated is the linear loop,
        and every deviation of the state inside the margin ellipsoid stays unsaturated and
        decays (:func:`~dualaxis.stability.saturation.local_verdict`)
    local_reason : its verdict (``"not computed"`` without ``lmi`` or without a test)
    local_eps, local_position : the largest contour error and axis position deviation (m)
        about the test's run inside the margin ellipsoid; NaN unless ``local_certified``
    frozen_local : the compensator is nonlinear: ``frozen_*``, ``gain_margin`` and
        ``lmi_*`` are statements about its linearisation at the origin (local only)
    scope : what the compensator's certificate terms leave out of its law as simulated
        (``Compensator.certificate_scope``; "": nothing): the variable-gain CCC's
        curvature terms
    """

    domain: str
    nominal_stable_x: np.ndarray
    nominal_stable_y: np.ndarray
    nominal_stable: np.ndarray
    spectral_x: np.ndarray
    spectral_y: np.ndarray
    hinf_x: np.ndarray
    hinf_y: np.ndarray
    peak_freq_x: np.ndarray
    peak_freq_y: np.ndarray
    gamma_c: np.ndarray
    gamma_eps: np.ndarray
    g1: np.ndarray
    g2: np.ndarray
    g3: np.ndarray
    loop_gain: np.ndarray
    paper_certified: np.ndarray
    loop_certified: np.ndarray
    coupled_stable: np.ndarray
    frozen_spectral: np.ndarray
    frozen_stable: np.ndarray
    gain_margin: np.ndarray
    lmi_certified: np.ndarray
    lmi_reason: np.ndarray
    sector_certified: np.ndarray
    sector_reason: np.ndarray
    saturation_eps: np.ndarray
    saturation_position: np.ndarray
    frozen_local: bool = False
    scope: str = ""
    local_certified: np.ndarray | None = None
    local_reason: np.ndarray | None = None
    local_eps: np.ndarray | None = None
    local_position: np.ndarray | None = None

    def __post_init__(self) -> None:
        # Built without the local fields (older callers): "not computed", never a pass.
        nb = int(np.shape(self.nominal_stable)[0])
        for name, fill in (
            ("local_certified", np.zeros(nb, dtype=bool)),
            ("local_reason", np.full(nb, "not computed", dtype=object)),
            ("local_eps", np.full(nb, np.nan)),
            ("local_position", np.full(nb, np.nan)),
        ):
            if getattr(self, name) is None:
                object.__setattr__(self, name, fill)

    @property
    def certified(self) -> np.ndarray:
        """``(B,)`` bool: either certificate holds."""
        return self.paper_certified | self.loop_certified

    def __len__(self) -> int:
        return int(self.nominal_stable.shape[0])

    def to_dict(self, i: int = 0) -> dict:
        """Candidate ``i`` as JSON-ready values (bools, floats; non-finite -> ``None``)."""
        out: dict = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, str | bool):
                out[f.name] = v
                continue
            arr = np.asarray(v)
            if arr.dtype.kind in "UO":
                out[f.name] = str(arr[i])
                continue
            x = arr[i]
            if x.dtype == bool:
                out[f.name] = bool(x)
            else:
                out[f.name] = finite_or_none(x)
        return out


def certify(
    system: DualAxisSystem,
    params: np.ndarray,
    theta,
    *,
    domain: str = "discrete",
    min_decay: float = MIN_DECAY,
    paper_only: bool = False,
    margins: bool = True,
    lmi: bool = False,
    peaks: np.ndarray | None = None,
) -> Certificate:
    """Small-gain stability certificate of each candidate (Section 3.1, docs/method.md §5).

    Parameters
    ----------
    system
        Plants, sample time, PID structures and compensator structure.
    params
        ``(P,)`` or ``(B, P)`` parameter vectors.
    theta
        Contour angle in rad, or an array of angles (a trajectory's tangent angles).
    domain
        ``"discrete"`` (the sampled-data loop that is simulated) or ``"continuous"``
        (the paper's analysis).
    min_decay
        Stability margin (1/s) of the nominal roots.
    paper_only
        Compute only what the paper's conditions need (nominal stability, the H-infinity
        norms, ``gamma_c``, ``gamma_eps``, ``g1..g3``) — the tuner's fast screening path.
        ``loop_gain`` is then NaN (``loop_certified`` false) and ``coupled_stable`` is
        the nominal stability; ``frozen_*`` are NaN / the nominal verdict, no LMI runs.
    margins
        Compute ``gain_margin`` (a bisection, about a hundred eigenvalue passes).
    lmi
        Search the common quadratic Lyapunov function of every frozen-stable candidate
        (cvxpy + Clarabel, seconds per candidate), the circle criterion of a network and
        the unsaturated invariant ellipsoid (:mod:`~dualaxis.stability.as_simulated`);
        otherwise ``lmi_certified`` and ``sector_certified`` are false with
        ``"not computed"``.
    peaks
        ``(B, 2)`` the largest applied command of each axis (V) over every run of the
        candidates' tests, for ``local_certified`` (with ``lmi``); ``None``: not computed.

    Returns
    -------
    Certificate
        With ``C_x = sin theta``, ``C_y = cos theta``, ``gamma_eps`` the gain of
        ``eps -> d`` (``gamma_c sqrt(1 + max|D|^2)`` for ``neural``, ``||C_c||_inf`` for
        ``pid`` — infinite with integral action — and 0 for ``none``):

        * ``g1 = gamma_eps C_x^2 ||H_x||``, ``g2 = gamma_eps C_y^2 ||H_y||``,
          ``g3 = a2x a2y`` with ``a2x = gamma_eps |C_x C_y| ||H_x|| / (1 - g1)``,
          ``a2y = gamma_eps |C_x C_y| ||H_y|| / (1 - g2)`` (``inf`` if ``g1`` or ``g2 >= 1``);
        * ``loop_gain``: with ``M = C_x^2 H_x + C_y^2 H_y``, ``gamma_c ||[1; D] M||`` for
          ``neural``, ``||C_c M||`` for ``pid``, 0 for ``none``;
        * ``coupled_stable``: roots of ``Dcc Dx Dy + Ncc (C_x^2 Nx Dy + C_y^2 Ny Dx)``
          (``H_x = Nx/Dx``, ``C_c = Ncc/Dcc``). Exact for ``pid`` — except that the mode at
          ``z = 1`` (``s = 0``) where the compensator's integrator cancels against the zero
          of ``M`` (both axes integrating) is removed: it is a neutral mode of the integrator
          states, invisible from the references to the errors. For ``neural`` it is the loop
          linearised at the origin (:meth:`NeuralCompensator.slopes_at_origin`), a local statement only;
          for ``none`` it equals ``nominal_stable``.

        For an *array* of angles the bounds are the sound ones for a time-varying angle:
        ``C_x^2 -> max sin^2``, ``C_y^2 -> max cos^2``, ``|C_x C_y| -> max|sin| max|cos|``, and
        ``loop_gain = gamma_eps min(max sin^2 ||H_x|| + max cos^2 ||H_y||,
        max(||H_x||, ||H_y||))`` (the operator ``d -> eps`` has gain at most either whatever
        the angle does; the second factors through the isometry ``d -> (sin d, cos d)``). ``coupled_stable`` is
        then checked at frozen angles (up to 17 values of ``sin^2`` across the range), which
        is not a proof for a varying angle. An array of equal angles is treated as one angle.

        Nominally unstable candidates get infinite norms and fail both certificates.
        The certificate assumes no actuator saturation (``output_limit`` is ignored).

        ``g1..g3``, ``loop_gain`` and ``coupled_stable`` use the axis loops without the
        drives' computation delay (the paper's loop, and the compiled screen's);
        ``frozen_*``, ``gain_margin`` and ``lmi_*`` use the loop the simulators run
        (:mod:`~dualaxis.lti.closed_loop`: delay and derivative filters included).
    """
    check_domain(domain)
    p = system.check_params(params)
    nb = p.shape[0]
    comp = system.compensator
    h = system.sample_time
    sx2, sy2, cross, constant = angle_weights(theta)
    lx, ly = axis_loops(system, p, domain)
    sumx, sumy = loop_summary(lx, min_decay), loop_summary(ly, min_decay)
    stx, sty = sumx[0].stable, sumy[0].stable
    nominal = stx & sty
    var = lx.variable

    # What depends on the compensator kind comes from the compensator itself.
    pc = p[:, 6 : 6 + comp.n_params]
    gamma_c = comp.gain_bound(pc) if comp.n_params else np.zeros(nb)
    ncc, dcc = comp.linear_map(pc, domain, h)
    gamma_eps = comp.eps_gain(pc, (ncc, dcc), domain, h, min_decay)

    if paper_only and comp.screens_with_lower_bounds:
        # Screening: a coarse sweep gives lower bounds of the norms, hence of g1-g3 (each
        # increases with ||H_x||, ||H_y||); refine only the candidates they cannot reject.
        # A rejected candidate reports these lower bounds (all >= 1 where it matters).
        hx, fx = hinf_in_variable(
            lx.h_num, lx.char, var, h, min_decay, den_summary=sumx, n_grid=24, refine=False
        )
        hy, fy = hinf_in_variable(
            ly.h_num, ly.char, var, h, min_decay, den_summary=sumy, n_grid=24, refine=False
        )
        lb1, lb2, lb3 = paper_conditions(gamma_eps, sx2, sy2, cross, hx, hy)
        live = nominal & (lb1 < 1) & (lb2 < 1) & (lb3 < 1)
        if np.any(live):
            hx[live], fx[live] = hinf_in_variable(lx.h_num[live], lx.char[live], var, h, min_decay)
            hy[live], fy[live] = hinf_in_variable(ly.h_num[live], ly.char[live], var, h, min_decay)
    else:
        hx, fx = hinf_in_variable(lx.h_num, lx.char, var, h, min_decay, den_summary=sumx)
        hy, fy = hinf_in_variable(ly.h_num, ly.char, var, h, min_decay, den_summary=sumy)

    g1, g2, g3 = paper_conditions(gamma_eps, sx2, sy2, cross, hx, hy)

    if not comp.active:
        loop_gain = np.zeros(nb)
    elif paper_only:
        loop_gain = np.full(nb, np.nan)
    elif not constant:
        # Two valid bounds of the time-varying d -> eps: the weights' maxima, and the
        # isometry d -> (sin d, cos d) through diag(H_x, H_y) and back by (a, b) ->
        # sin a + cos b (gain <= 1 by Cauchy-Schwarz): max(||H_x||, ||H_y||).
        loop_gain = np.minimum(
            safe_mul(gamma_eps, sx2, hx) + safe_mul(gamma_eps, sy2, hy),
            safe_mul(gamma_eps, 1.0, np.maximum(hx, hy)),
        )
    else:
        context = LoopContext(
            loops=(lx, ly),
            nominal=nominal,
            poles=(sumx[1], sumy[1]),
            weights=(sx2, sy2),
            gamma_c=gamma_c,
            gamma_eps=gamma_eps,
            norms=(hx, hy),
            linear_map=(ncc, dcc),
            domain=domain,
            min_decay=min_decay,
        )
        loop_gain = comp.loop_gain(pc, context)

    coupled = nominal.copy()
    if comp.active and not paper_only:
        # The coupled loop can be stable even when an axis alone is not.
        coupled[:] = True
        angles = [sx2] if constant else frozen_angles(theta, sx2)
        for s2 in angles:
            s2 = float(s2)
            c2 = sy2 if constant else 1.0 - s2
            cnum, cden = coupled_polynomials(lx, ly, ncc, dcc, s2, c2, domain)
            char = polyadd(cnum, cden)
            well = degree(char) == degree(cden)
            coupled &= summarise_roots(char, var, h, min_decay, well)[0].stable

    sim = loop_as_simulated(
        system, p, theta, nominal, skip=paper_only or domain != "discrete", margins=margins,
        lmi=lmi, min_decay=min_decay, peaks=_peaks(peaks, nb),
    )  # fmt: skip

    inf = np.inf
    bad = ~nominal
    hx = np.where(stx, hx, inf)
    hy = np.where(sty, hy, inf)
    g1, g2, g3 = (np.where(bad, inf, g) for g in (g1, g2, g3))
    loop_gain = np.where(bad, inf, loop_gain)
    return Certificate(
        domain=domain,
        nominal_stable_x=stx,
        nominal_stable_y=sty,
        nominal_stable=nominal,
        spectral_x=sumx[0].spectral,
        spectral_y=sumy[0].spectral,
        hinf_x=hx,
        hinf_y=hy,
        peak_freq_x=np.where(stx, fx, np.nan),
        peak_freq_y=np.where(sty, fy, np.nan),
        gamma_c=np.asarray(gamma_c, dtype=float),
        gamma_eps=np.asarray(gamma_eps, dtype=float),
        g1=g1,
        g2=g2,
        g3=g3,
        loop_gain=loop_gain,
        paper_certified=nominal & (g1 < 1) & (g2 < 1) & (g3 < 1),
        loop_certified=nominal & (loop_gain < 1),
        coupled_stable=coupled,
        frozen_spectral=sim.spectral,
        frozen_stable=sim.stable,
        gain_margin=sim.gain_margin,
        lmi_certified=sim.lmi_ok,
        lmi_reason=sim.lmi_why,
        sector_certified=sim.sector_ok,
        sector_reason=sim.sector_why,
        saturation_eps=sim.saturation_eps,
        saturation_position=sim.saturation_position,
        frozen_local=sim.local,
        scope=system.compensator.certificate_scope,
        local_certified=sim.local_ok,
        local_reason=sim.local_why,
        local_eps=sim.local_eps,
        local_position=sim.local_position,
    )


def _peaks(peaks, nb: int) -> np.ndarray | None:
    """``peaks`` as ``(B, 2)`` floats (one row broadcast), or ``None``."""
    if peaks is None:
        return None
    pk = np.asarray(peaks, dtype=float)
    pk = np.broadcast_to(pk.reshape(-1, 2) if pk.ndim < 2 else pk, (nb, 2))
    return np.array(pk)
