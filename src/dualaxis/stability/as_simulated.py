"""The certificates of the loop as simulated, per candidate: the frozen verdict, the
any-heading LMI (linear compensators), the circle criterion (the network's tanh units),
and the local region of the drives' command limit.

:func:`loop_as_simulated` is what :func:`dualaxis.stability.certify` runs for its
``frozen_*``, ``gain_margin``, ``lmi_*``, ``sector_*`` and ``saturation_*`` fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dualaxis.machine.system import DualAxisSystem
from dualaxis.stability.frozen import frozen_verdict, system_loop_model
from dualaxis.stability.lmi import common_lyapunov_adaptive
from dualaxis.stability.lure import lure_model
from dualaxis.stability.saturation import (
    SaturationRegion,
    local_verdict,
    network_saturation_region,
    saturation_region,
)
from dualaxis.stability.sector import sector_certificate_adaptive

__all__ = ["AsSimulated", "command_limits", "command_resolution", "loop_as_simulated"]


@dataclass(frozen=True)
class AsSimulated:
    """``(B,)`` arrays; see :class:`dualaxis.stability.Certificate`."""

    spectral: np.ndarray
    stable: np.ndarray
    gain_margin: np.ndarray
    lmi_ok: np.ndarray
    lmi_why: np.ndarray
    sector_ok: np.ndarray
    sector_why: np.ndarray
    saturation_eps: np.ndarray
    saturation_position: np.ndarray
    local: bool
    local_ok: np.ndarray | None = None
    local_why: np.ndarray | None = None
    local_eps: np.ndarray | None = None
    local_position: np.ndarray | None = None


def command_limits(system: DualAxisSystem) -> tuple[float, float]:
    """The command limit of each axis, V: the PID's ``output_limit`` or the drive's DAC
    range, whichever is tighter (``inf`` if neither)."""
    out = []
    for ctrl, drive in (
        (system.controller_x, system.drive_x),
        (system.controller_y, system.drive_y),
    ):
        lim = math.inf if ctrl.output_limit is None else float(ctrl.output_limit)
        lo, hi = drive.dac_limits()
        lim = min(lim, abs(float(lo)), abs(float(hi)))
        out.append(lim)
    return out[0], out[1]


def command_resolution(system: DualAxisSystem) -> tuple[float, float]:
    """Each drive's DAC step, V (0 without a DAC): a command clipped at its limit is
    applied as the code just below it."""
    return float(system.drive_x.dac_step), float(system.drive_y.dac_step)


def loop_as_simulated(
    system: DualAxisSystem,
    p: np.ndarray,
    theta,
    nominal: np.ndarray,
    *,
    skip: bool,
    margins: bool,
    lmi: bool,
    min_decay: float,
    peaks: np.ndarray | None = None,
) -> AsSimulated:
    """The verdicts of each candidate ``p (B, P)`` over the headings ``theta``.

    ``skip`` (the screening path, or the continuous domain): NaN / the nominal verdict and
    nothing else. ``lmi``: run the LMIs of every frozen-stable candidate (seconds each):
    the common Lyapunov function for a linear compensator, with the unsaturated invariant
    ellipsoid it gives; the circle criterion for the network (``sector_*``; the LMI of its
    linearisation is never a pass). For a linear compensator ``sector_*`` equals ``lmi_*``
    (a linear map is the degenerate sector). ``peaks (B, 2)``: the largest applied command
    of each axis along the candidates' tests (V), for the ``local_*`` verdict
    (:func:`~dualaxis.stability.saturation.local_verdict`)."""
    nb = p.shape[0]
    comp = system.compensator
    nan = np.full(nb, np.nan)
    why = np.full(nb, "not computed", dtype=object)
    ok = np.zeros(nb, dtype=bool)
    if skip:
        return AsSimulated(
            nan, nominal.copy(), nan, ok, why, ok.copy(), why.copy(), nan, nan.copy(),
            not comp.linear,
        )  # fmt: skip
    model = system_loop_model(system, p)
    v = frozen_verdict(system, p, theta, min_decay=min_decay, margins=margins, model=model)
    s_ok, s_why = ok.copy(), why.copy()
    sat_eps, sat_pos = nan.copy(), nan.copy()
    l_ok, l_why = ok.copy(), why.copy()
    l_eps, l_pos = nan.copy(), nan.copy()
    if lmi:
        limits = command_limits(system)
        lure = lure_model(system, p) if comp.kind == "neural" else None
        for i in range(nb):
            if not v.stable[i] and comp.linear:
                why[i] = s_why[i] = l_why[i] = "not certified (a frozen heading is unstable)"
                continue
            if not comp.active:
                ok[i] = s_ok[i] = bool(v.stable[i])
                why[i] = s_why[i] = "certified (no compensator: the frozen verdict is exact)"
                want = np.isfinite(limits).any() or peaks is not None
                r = common_lyapunov_adaptive(model, i) if want and v.stable[i] else None
            elif comp.linear:
                r = common_lyapunov_adaptive(model, i)
                ok[i], why[i] = r.certified, r.reason
                s_ok[i], s_why[i] = r.certified, r.reason
            else:
                # The LMI would prove the linearisation only: never a pass, and not
                # solved (docs/stability.md); the network's proof is the circle criterion.
                why[i] = (
                    "not certified (nonlinear compensator: see sector_certified)"
                    if v.stable[i]
                    else "not certified (the linearisation is frozen-unstable)"
                )
                assert lure is not None
                rs = sector_certificate_adaptive(lure, i, theta)
                s_ok[i], s_why[i] = rs.certified, rs.reason
                r = None
            reg: SaturationRegion | None = None
            if r is not None and r.certified and r.lyapunov is not None:
                reg = saturation_region(model, i, r.lyapunov, limits)
            elif lure is not None and rs.certified and rs.lyapunov is not None:
                reg = network_saturation_region(lure, i, rs.lyapunov, limits)
            if reg is not None:
                sat_eps[i] = reg.extent_eps
                sat_pos[i] = max(reg.extent_x, reg.extent_y)
            pk = None if peaks is None else (float(peaks[i, 0]), float(peaks[i, 1]))
            proof = str(s_why[i]) if comp.active else str(r.reason if r is not None else why[i])
            l_ok[i], l_why[i], marg = local_verdict(reg, pk, proof, command_resolution(system))
            if marg is not None:
                l_eps[i] = marg.extent_eps
                l_pos[i] = max(marg.extent_x, marg.extent_y)
    return AsSimulated(
        v.spectral, v.stable, v.gain_margin, ok, why, s_ok, s_why, sat_eps, sat_pos, v.local,
        l_ok, l_why, l_eps, l_pos,
    )  # fmt: skip
