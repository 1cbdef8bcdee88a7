"""The tuner's certificate constraint: cheap necessary screens first, an LMI only where it
can change the outcome.

``"frozen"``: the exact frozen-heading verdict of the loop as simulated (one eigenvalue
pass per heading). ``"lmi"`` and ``"sector"`` are proofs for every heading sequence that
cost seconds per candidate (cvxpy + Clarabel), so :func:`screen_rows` applies only their
necessary conditions -- the frozen verdict for ``"lmi"``; for ``"sector"`` the frozen loops
with the units' slopes at the origin and at ``L`` (:func:`~dualaxis.stability.sector.sector_screen`)
-- and :class:`LazyProof` keeps the best screened candidates and, when the search ends,
proves them best first: the LMI runs only on the candidate the tune would return (and on
the next best if that proof fails). The returned design is proven; the others only guided
the search.

``"local"`` (the drive limit, locally: :func:`~dualaxis.stability.saturation.local_verdict`)
screens like ``"lmi"`` (linear compensators) or ``"sector"`` (the network); its proof first
simulates the candidate's tests (one run each, :func:`command_peaks`) and refuses one whose
command reaches the drive limit, then runs the LMI and builds the unsaturated ellipsoid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dualaxis.machine.system import DualAxisSystem
from dualaxis.simulation import simulate
from dualaxis.stability import certify
from dualaxis.stability.as_simulated import command_limits, command_resolution
from dualaxis.stability.frozen import frozen_verdict, system_loop_model
from dualaxis.stability.lmi import common_lyapunov_adaptive
from dualaxis.stability.lure import lure_model
from dualaxis.stability.saturation import (
    SaturationRegion,
    local_verdict,
    network_saturation_region,
    saturation_region,
)
from dualaxis.stability.sector import sector_certificate_adaptive, sector_screen

__all__ = ["LAZY", "LazyProof", "command_peaks", "prove", "screen_rows"]

#: The certificates proven lazily (an LMI per candidate).
LAZY = ("lmi", "sector", "local")


def command_peaks(system: DualAxisSystem, x: np.ndarray, tests: Any) -> np.ndarray:
    """``(B, 2)`` the largest applied command of each axis (V) of rows ``x`` over every
    scenario in ``tests`` (the design's tests as simulated: drives, friction, limits;
    ``inf`` where a run is not finite)."""
    p = system.check_params(x)
    out = np.zeros((p.shape[0], 2))
    with np.errstate(all="ignore"):
        for sc in tests:
            res = simulate(system, p, sc)
            for j, u in enumerate((res.u_x, res.u_y)):
                u = np.abs(np.atleast_2d(u))
                peak = np.where(np.all(np.isfinite(u), axis=1), u.max(axis=1), np.inf)
                out[:, j] = np.maximum(out[:, j], peak)
    return out


def screen_rows(system: DualAxisSystem, x: np.ndarray, angles, which: str) -> np.ndarray:
    """``(n,)`` bool for nominally stable rows ``x``: the certificate ``which`` passes
    (``"paper"``, ``"loop"``, ``"frozen"``), or its necessary screen passes (``"lmi"``,
    ``"sector"``)."""
    comp = system.compensator
    if which == "local":
        which = "lmi" if comp.linear else "sector"
    if which in ("frozen", "lmi") or (which == "sector" and comp.linear):
        model = system_loop_model(system, x)
        ok = frozen_verdict(system, x, angles, margins=False, model=model).stable
        if which == "lmi" and not comp.linear:
            return np.zeros(x.shape[0], dtype=bool)  # local only: never a pass
        return ok
    if which == "sector":
        return sector_screen(lure_model(system, x), angles, vertices=False)
    cert = certify(system, x, angles, paper_only=which == "paper")
    if which == "paper":
        return np.asarray(cert.paper_certified, bool)
    return np.asarray(cert.loop_certified, bool)


def prove(
    system: DualAxisSystem, row: np.ndarray, which: str, angles=None, tests: Any = ()
) -> bool:
    """The LMI proof of one candidate ``row (P,)``: the common Lyapunov function over every
    heading sequence (a linear compensator), or the circle criterion over ``angles``
    (the network; one angle: at that heading). ``"local"``: that proof, and ``tests`` (the
    scenarios the design is judged on) never saturate a drive
    (:func:`~dualaxis.stability.saturation.local_verdict`)."""
    x = system.check_params(row)
    comp = system.compensator
    if which == "local":
        return _prove_local(system, x, angles, tests)
    if not comp.active:
        return True  # the frozen screen is exact without a compensator
    if comp.linear:
        return common_lyapunov_adaptive(system_loop_model(system, x), 0).certified
    if which != "sector":
        return False
    return sector_certificate_adaptive(lure_model(system, x), 0, angles).certified


def _prove_local(system: DualAxisSystem, x: np.ndarray, angles, tests: Any) -> bool:
    """:func:`prove`'s ``"local"``: the cheap simulation first, the LMI only if it passes."""
    peaks = command_peaks(system, x, tests)[0]
    limits = command_limits(system)
    res = command_resolution(system)
    pk = (float(peaks[0]), float(peaks[1]))
    # The saturation check alone (a region that bounds nothing), before any LMI.
    probe = SaturationRegion(math.inf, np.eye(1), math.inf, math.inf, math.inf, limits)
    if not local_verdict(probe, pk, resolution=res)[0]:
        return False  # the test saturates: no LMI needed
    comp = system.compensator
    if comp.linear:
        model = system_loop_model(system, x)
        r = common_lyapunov_adaptive(model, 0)
        if not (r.certified and r.lyapunov is not None):
            return False
        region = saturation_region(model, 0, r.lyapunov, limits)
    else:
        lure = lure_model(system, x)
        rs = sector_certificate_adaptive(lure, 0, angles)
        if not (rs.certified and rs.lyapunov is not None):
            return False
        region = network_saturation_region(lure, 0, rs.lyapunov, limits)
    return local_verdict(region, pk, resolution=res)[0]


@dataclass
class LazyProof:
    """Keeps the best screened candidates of a tune and proves them, best first, at its
    end: only the candidate the tune would return is ever proven (and, if its proof
    fails, the next best).

    Attributes
    ----------
    keep : how many of the best distinct candidates are kept
    max_proofs : at most this many proofs per tune: the kept candidates are near one
        another, so once several fail the next ones rarely pass, and a failing circle
        criterion costs tens of seconds
    proofs, refused : LMIs run and refused by :meth:`best_proven`
    """

    system: DualAxisSystem
    which: str
    keep: int = 32
    max_proofs: int = 8
    #: The scenarios the ``"local"`` certificate checks against the drive limit.
    tests: tuple = ()
    proofs: int = 0
    refused: int = 0
    _best: dict[bytes, tuple[float, np.ndarray]] = field(default_factory=dict, repr=False)

    def record(self, x: np.ndarray, fitness: np.ndarray) -> None:
        """Remember the best rows of ``x`` by ``fitness`` (the optimiser's hot path: one
        partial sort per generation)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        f = np.asarray(fitness, dtype=float)
        good = np.flatnonzero(np.isfinite(f) & (f > 0))
        if not good.size:
            return
        top = good[np.argsort(-f[good], kind="stable")[: self.keep]]
        for i in top:
            self._best[x[i].tobytes()] = (float(f[i]), x[i].copy())
        if len(self._best) > 4 * self.keep:
            self._trim()

    def _trim(self) -> None:
        items = sorted(self._best.items(), key=lambda kv: -kv[1][0])[: self.keep]
        self._best = dict(items)

    def best_proven(self, angles=None) -> tuple[np.ndarray, float] | None:
        """The best kept candidate whose proof passes and its fitness (``None`` if none)."""
        self._trim()
        for _, (f, row) in sorted(self._best.items(), key=lambda kv: -kv[1][0]):
            if self.proofs >= self.max_proofs:
                break
            self.proofs += 1
            extra = {"tests": self.tests} if self.which == "local" else {}
            if prove(self.system, row, self.which, angles, **extra):
                return row, f
            self.refused += 1
        return None
