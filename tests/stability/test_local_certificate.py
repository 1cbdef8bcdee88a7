"""The drive limit's local certificate (``local``): the unsaturated invariant ellipsoid of
Koren's loop and of the network's (the circle criterion's Lyapunov function), and the
verdict along a design's test.

Independent references: iterations of the state-space loop *with the drive limit* (the
command clipped and the difference fed back into the state where the drive reads it), the
network's tanh units as they are, under random heading jumps, from initial states just
inside the ellipsoid's boundary (none may saturate, leave the ellipsoid or grow), and just
outside it (some must saturate: the region is not vacuous); forced solver failures.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualaxis.compensators import NeuralCompensator, PIDCompensator
from dualaxis.elements.controllers import PIDStructure
from dualaxis.elements.drive import Drive
from dualaxis.machine.platforms import PRESETS
from dualaxis.machine.system import DualAxisSystem
from dualaxis.stability import certify
from dualaxis.stability import lmi as lmi_mod
from dualaxis.stability import sector as sector_mod
from dualaxis.stability.frozen import system_loop_model
from dualaxis.stability.lmi import common_lyapunov
from dualaxis.stability.lure import lure_model
from dualaxis.stability.saturation import (
    command_rows,
    local_verdict,
    network_saturation_region,
    saturation_region,
)
from dualaxis.stability.sector import sector_certificate

H = 1e-3
LIMIT = 10.0
PX, PY = PRESETS["paper-xy-rigid"]  # the gains below were tuned on the rigid table
NONE_PID = (5403.04, 424334.1, 1708.66, 3164.55, 248519.3, 1180.54)
#: A 2-2-1 network the circle criterion passes (effective gain ~1.8e4 V/m on eps).
NET = (6199.255, 412053.7, 1328.502, 3521.360, 170402.6, 1362.081,
       1705.878, 3.416876, 217989.6, -5.945107, 0.7372709, 0.07741097, -0.009421417)  # fmt: skip
HEADS = np.linspace(0, 2 * math.pi, 91)


def system(comp) -> DualAxisSystem:
    s = PIDStructure(derivative_filter=2 * math.pi * 100.0, output_limit=LIMIT)
    return DualAxisSystem(
        PX, PY, H, s, s, comp, drive_x=Drive(delay=1), drive_y=Drive(delay=1)
    )  # fmt: skip


def _point(th: float) -> np.ndarray:
    return np.array([[math.sin(th), math.cos(th), math.cos(2 * th), math.sin(2 * th)]])


@pytest.fixture(scope="module")
def koren():
    sys_ = system(PIDCompensator())
    row = np.r_[NONE_PID, 3e4, 0.0]
    model = system_loop_model(sys_, row)
    r = common_lyapunov(model, arcs=6)
    assert r.certified and r.lyapunov is not None
    reg = saturation_region(model, 0, r.lyapunov, (LIMIT, LIMIT))
    e = model.input_columns[0]

    def step(x, th):
        u = command_rows(model, 0, _point(th))[0] @ x  # before the limit
        sat = np.clip(u, -LIMIT, LIMIT)
        return model.matrix(th)[0] @ x + e @ (sat - u), u

    return sys_, row, reg, step


@pytest.fixture(scope="module")
def network():
    sys_ = system(NeuralCompensator(hidden=2))
    row = np.asarray(NET)
    lm = lure_model(sys_, row)
    r = sector_certificate(lm, 0)
    assert r.certified and r.lyapunov is not None
    reg = network_saturation_region(lm, 0, r.lyapunov, (LIMIT, LIMIT))
    comp = sys_.compensator
    _, w2, b = comp.unpack(row[None, 6:])
    psi0 = comp.lam * np.tanh(0.5 * comp.beta * b[0])
    e, fb = lm.input_columns[0], lm.feedback_rows[0]

    def step(x, th):
        w = np.array([1.0, math.sin(th), math.cos(th), math.cos(2 * th), math.sin(2 * th)])
        a = np.einsum("i,ijk->jk", w, lm.a_terms[:, 0])
        bm = np.einsum("i,ijk->jk", w, lm.b_terms[:, 0])
        cm = np.einsum("i,ijk->jk", w, lm.c_terms[:, 0])
        phi = comp.lam * np.tanh(0.5 * comp.beta * (cm @ x + b[0])) - psi0  # the units
        d = float(w2[0] @ phi)
        u = fb @ x + np.array([math.sin(th) * d, -math.cos(th) * d])
        sat = np.clip(u, -LIMIT, LIMIT)
        return a @ x + bm @ phi + e @ (sat - u), u

    return sys_, row, reg, step


def _boundary(reg, n: int, scale: float, rng) -> np.ndarray:
    """``n`` states with ``x' P x = scale * level``."""
    low = np.linalg.cholesky(np.linalg.inv(reg.lyapunov) * reg.level * scale)
    u = rng.normal(size=(n, reg.lyapunov.shape[0]))
    return (low @ (u / np.linalg.norm(u, axis=1, keepdims=True)).T).T


@pytest.mark.parametrize("which", ["koren", "network"])
def test_near_the_boundary_nothing_saturates_or_diverges(which, request) -> None:
    _, _, reg, step = request.getfixturevalue(which)
    assert 0 < reg.level < math.inf and 0 < reg.extent_eps < math.inf
    p = reg.lyapunov
    rng = np.random.default_rng(5)
    for x in _boundary(reg, 8, 0.999, rng):
        v0 = x @ p @ x
        for th in rng.uniform(0, 2 * math.pi, 400):  # jumps: any heading sequence
            x, u = step(x, th)
            assert np.all(np.abs(u) <= LIMIT)  # the limit never acts ...
            assert x @ p @ x <= v0 * (1 + 1e-9)  # ... so V never grows
        assert np.all(np.isfinite(x)) and x @ p @ x < v0
    # Not vacuous: at twice the radius some state at some heading does saturate (measured:
    # 15.6 V for Koren, 13.5 V for the network; on the boundary 8.3 V and 6.1 V).
    worst = 0.0
    for x in _boundary(reg, 40, 2.0**2, rng):
        for th in np.linspace(0, 2 * math.pi, 24, endpoint=False):
            worst = max(worst, float(np.abs(step(x, th)[1]).max()))
    assert worst > LIMIT


@pytest.mark.parametrize("which", ["koren", "network"])
def test_the_verdict_refuses_a_test_that_saturates(which, request) -> None:
    sys_, row, reg, _ = request.getfixturevalue(which)
    ok, why, marg = local_verdict(reg, (3.0, 2.0))
    assert ok and why.startswith("certified") and marg is not None
    # The margin region: the tolerated deviation shrinks with the commands' headroom.
    assert marg.extent_eps == pytest.approx(reg.extent_eps * 0.7, rel=1e-12)
    for peaks in ((LIMIT, 1.0), (0.5, 12.0), (math.inf, 0.0)):
        ok, why, marg = local_verdict(reg, peaks)
        assert not ok and marg is None and why.startswith("not certified (the test")
    two = np.vstack([row, row])
    cert = certify(sys_, two, HEADS, margins=False, lmi=True, peaks=[(3.0, 2.0), (9.9, 10.0)])
    assert cert.local_certified.tolist() == [True, False]
    assert "saturates the drive: Y 10 V of 10 V" in str(cert.local_reason[1])
    assert cert.local_eps[0] == pytest.approx(0.7 * cert.saturation_eps[0], rel=1e-9)
    assert np.isnan(cert.local_eps[1])
    # Without a test nothing is claimed.
    bare = certify(sys_, row[None, :], HEADS, margins=False, lmi=True)
    assert not bare.local_certified[0] and str(bare.local_reason[0]).startswith("not computed")


def test_a_solver_failure_reads_not_certified(koren, network, monkeypatch) -> None:
    monkeypatch.setattr(
        lmi_mod, "_solve", lambda *a, **k: (None, "not certified (solver: numerical error)")
    )
    sys_, row, _, _ = koren
    cert = certify(sys_, row, HEADS, margins=False, lmi=True, peaks=(1.0, 1.0))
    assert not cert.local_certified[0]
    assert str(cert.local_reason[0]) == "not certified (solver: numerical error)"
    import cvxpy as cp

    def boom(self, *a, **k):
        raise cp.error.SolverError("boom")

    monkeypatch.setattr(cp.Problem, "solve", boom)
    monkeypatch.setattr(sector_mod, "_RECENT", {})
    sys_, row, _, _ = network
    cert = certify(sys_, row, HEADS, margins=False, lmi=True, peaks=(1.0, 1.0))
    assert not cert.local_certified[0]
    assert str(cert.local_reason[0]) == "not certified (solver: SolverError)"
