"""The network's absolute-stability certificate, the drive limit's local region, the
isometry-tightened time-varying loop gain.

Independent references: the loop-model spectra (checked against python-control in
test_loop_as_simulated) of the network linearised at arbitrary slopes; iterations of the
state-space loop with the tanh units as they are (and another sector nonlinearity) under
random heading jumps; the lifted finite-horizon operator of a heading sequence (its
largest singular value); forced solver failures.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualaxis.compensators import NeuralCompensator, PIDCompensator
from dualaxis.elements.controllers import PIDStructure
from dualaxis.elements.drive import Drive
from dualaxis.lti.axis_loop import controller_polynomials
from dualaxis.lti.closed_loop import loop_model
from dualaxis.lti.coupling import derivative_polynomials
from dualaxis.lti.polynomials import polyadd
from dualaxis.machine.platforms import PRESETS
from dualaxis.machine.system import DualAxisSystem
from dualaxis.stability import certify
from dualaxis.stability import sector as sector_mod
from dualaxis.stability.frozen import frozen_verdict, system_loop_model
from dualaxis.stability.lmi import common_lyapunov
from dualaxis.stability.lure import lure_model
from dualaxis.stability.saturation import command_rows, saturation_region
from dualaxis.stability.sector import sector_certificate, sector_screen

H = 1e-3
PX, PY = PRESETS["paper-xy-rigid"]  # the rigid plants NONE_PID and NET were found on
NONE_PID = (5403.04, 424334.1, 1708.66, 3164.55, 248519.3, 1180.54)
#: A 2-2-1 network the circle criterion passes (effective gain ~1.8e4 V/m on eps).
NET = (6199.255, 412053.7, 1328.502, 3521.360, 170402.6, 1362.081,
       1705.878, 3.416876, 217989.6, -5.945107, 0.7372709, 0.07741097, -0.009421417)  # fmt: skip


def system(comp) -> DualAxisSystem:
    s = PIDStructure(derivative_filter=2 * math.pi * 100.0)
    return DualAxisSystem(
        PX, PY, H, s, s, comp, drive_x=Drive(delay=1), drive_y=Drive(delay=1)
    )  # fmt: skip


@pytest.fixture(scope="module")
def net():
    sys_ = system(NeuralCompensator(hidden=2))
    row = np.asarray(NET)
    lm = lure_model(sys_, row)
    return sys_, row, lm, sector_certificate(lm, 0)


def test_lure_model_is_the_linearised_loop_at_any_slopes(net) -> None:
    sys_, row, lm, _ = net
    comp = sys_.compensator
    w1, w2, _ = comp.unpack(row[None, 6:])
    rng = np.random.default_rng(0)
    gx, gy, _ = sys_.split(row[None, :])
    polys = (
        controller_polynomials(gx, sys_.controller_x.derivative_filter, "discrete", H),
        controller_polynomials(gy, sys_.controller_y.derivative_filter, "discrete", H),
    )
    for _ in range(4):
        # The network with every unit replaced by a linear one of slope k: a linear
        # compensator k1 + k2 D, assembled by the loop model's own path.
        k = rng.uniform(0, lm.slope, (1, 2))
        k12 = np.einsum("bh,bhi->bi", w2 * k, w1)
        dn, dd = derivative_polynomials(comp.filter_time, "discrete", H)
        lin = (polyadd(k12[:, 0:1] * dd, k12[:, 1:2] * dn), dd.copy())
        m = loop_model((sys_.discrete_x, sys_.discrete_y), polys, lin, (1, 1), H)
        for th in (0.0, 0.4, 1.3, 2.9):
            a = np.sort(np.abs(np.linalg.eigvals(m.matrix(th)[0])))
            b = np.sort(np.abs(np.linalg.eigvals(lm.closed(th, k)[0])))
            assert np.allclose(a, b, atol=1e-9)


def test_sector_certificate_holds_for_the_tanh_loop_under_heading_jumps(net) -> None:
    sys_, row, lm, r = net
    assert r.certified, r.reason
    assert r.lyapunov is not None
    comp = sys_.compensator
    _, _, b = comp.unpack(row[None, 6:])
    rng = np.random.default_rng(3)

    def run(phi) -> float:
        x = rng.normal(size=lm.a_terms.shape[-1]) * 1e-3
        v0 = x @ r.lyapunov @ x
        for th in rng.uniform(0, 2 * math.pi, 6000):
            w = np.array([1.0, math.sin(th), math.cos(th), math.cos(2 * th), math.sin(2 * th)])
            a = np.einsum("i,ijk->jk", w, lm.a_terms[:, 0])
            bm = np.einsum("i,ijk->jk", w, lm.b_terms[:, 0])
            cm = np.einsum("i,ijk->jk", w, lm.c_terms[:, 0])
            x = a @ x + bm @ phi(cm @ x)
        return float(x @ r.lyapunov @ x / v0)

    psi = comp.lam * np.tanh(0.5 * comp.beta * (np.zeros(2) + b[0]))
    assert run(lambda z: comp.lam * np.tanh(0.5 * comp.beta * (z + b[0])) - psi) < 1e-6
    # Any other element of the sector too (a hard saturation at a tiny level).
    assert run(lambda z: np.clip(lm.slope * z, -1e-4, 1e-4)) < 1e-6


def test_sector_refuses_where_a_slope_vertex_is_unstable(net) -> None:
    sys_, row, _, _ = net
    big = row.copy()
    big[10:12] *= 40.0  # the output layer 40x: a linear loop in the sector goes unstable
    lm = lure_model(sys_, big)
    assert not sector_screen(lm, np.linspace(0, 2 * math.pi, 91))[0]
    r = sector_certificate(lm, 0)
    assert not r.certified and "frozen loop" in r.reason
    cert = certify(sys_, big, np.linspace(0, 2 * math.pi, 91), margins=False, lmi=True)
    assert not cert.sector_certified[0] and not cert.lmi_certified[0]


@pytest.mark.parametrize(
    "fake, why",
    [
        ("raise", "not certified (solver: SolverError)"),
        ("status", "not certified (solver: infeasible)"),
        ("nan", "not certified (solver: non-finite P)"),
        ("ill", "not certified (solver: ill-conditioned P"),
        ("wrong", "not certified (re-check"),
    ],
)
def test_sector_solver_failures_read_not_certified(net, monkeypatch, fake, why) -> None:
    import cvxpy as cp

    _, _, lm, _ = net
    n = lm.a_terms.shape[-1]

    def solve(self, *a, **k):
        if fake == "raise":
            raise cp.error.SolverError("boom")
        self._status = "infeasible"

    if fake in ("raise", "status"):
        monkeypatch.setattr(cp.Problem, "solve", solve)
        monkeypatch.setattr(cp.Problem, "status", property(lambda self: self._status))
    else:
        p = {
            "nan": np.full((n, n), np.nan),
            "ill": np.diag(np.r_[1e12, np.ones(n - 1)]),
            "wrong": np.diag(np.r_[1.0, np.full(n - 1, 1e-6)]),
        }[fake]
        monkeypatch.setattr(sector_mod, "_solve", lambda *a, **k: ((p, np.ones(2)), "solved"))
    r = sector_certificate(lm, 0)
    assert not r.certified
    assert r.reason.startswith(why)


@pytest.fixture(scope="module")
def koren():
    sys_ = system(PIDCompensator())
    row = np.r_[NONE_PID, 3e4, 0.0]
    model = system_loop_model(sys_, row)
    r = common_lyapunov(model, arcs=6)
    assert r.certified and r.lyapunov is not None
    return model, r.lyapunov, saturation_region(model, 0, r.lyapunov, (10.0, 10.0))


def test_saturation_region_is_invariant_and_unsaturated(koren) -> None:
    model, p, reg = koren
    assert 0 < reg.level < math.inf and 0 < reg.extent_eps < math.inf
    rng = np.random.default_rng(4)
    low = np.linalg.cholesky(np.linalg.inv(p) * reg.level)
    worst = 0.0
    for _ in range(20):
        u = rng.normal(size=model.order)
        x = low @ (u / np.linalg.norm(u))  # on the boundary x'Px = level
        assert abs(x @ p @ x / reg.level - 1) < 1e-6
        for th in rng.uniform(0, 2 * math.pi, 400):
            pt = np.array([[math.sin(th), math.cos(th), math.cos(2 * th), math.sin(2 * th)]])
            cmd = command_rows(model, 0, pt)[0] @ x
            worst = max(worst, float(np.abs(cmd).max()))
            assert np.all(np.abs(cmd) <= 10.0 * (1 + 1e-9))
            x = model.matrix(th)[0] @ x
            assert x @ p @ x <= reg.level * (1 + 1e-9)
    # Not vacuous: the boundary's worst direction reaches the limit at some heading.
    th = np.linspace(0, 2 * math.pi, 721)
    pts = np.column_stack([np.sin(th), np.cos(th), np.cos(2 * th), np.sin(2 * th)])
    rows = command_rows(model, 0, pts)
    q = np.linalg.inv(p)
    reach = np.sqrt(reg.level * np.einsum("vai,ij,vaj->va", rows, q, rows)).max()
    assert 9.0 < reach <= 10.0 * (1 + 1e-9)


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")
def test_time_varying_loop_gain_bounds_the_lifted_operator() -> None:
    """The isometry bound max(||H_x||, ||H_y||) against the largest singular value of the
    finite-horizon operator d -> sin H_x[sin d] + cos H_y[cos d] of random heading paths."""
    sys_ = system(PIDCompensator())
    row = np.r_[NONE_PID, 1e3, 0.0]
    heads = np.linspace(0, 2 * math.pi, 181)
    cert = certify(sys_, row, heads, margins=False)
    hx, hy = float(cert.hinf_x[0]), float(cert.hinf_y[0])
    assert cert.loop_gain[0] == pytest.approx(1e3 * max(hx, hy), rel=1e-12)
    # Impulse responses of H = G/(1 + G C) per axis (no delay: the certificate's loop).
    from dualaxis.stability import axis_loops

    lx, ly = axis_loops(sys_, row[None, :], "discrete")
    n = 600
    imp = []
    for lp in (lx, ly):
        from scipy.signal import dimpulse, dlti

        z_num = _w_to_z(lp.h_num[0])
        z_den = _w_to_z(lp.char[0])
        _, (y,) = dimpulse(dlti(z_num, z_den, dt=H), n=n)
        imp.append(y.ravel())
    tx = _toeplitz(imp[0])
    ty = _toeplitz(imp[1])
    rng = np.random.default_rng(9)
    for _ in range(3):
        th = np.cumsum(rng.normal(0, 0.3, n))
        s, c = np.diag(np.sin(th)), np.diag(np.cos(th))
        op = s @ tx @ s + c @ ty @ c
        sv = np.linalg.norm(op, 2)
        assert sv <= max(hx, hy) * (1 + 1e-6)
        assert sv > 0.3 * min(hx, hy)  # and the lifted operator is not trivial


def _toeplitz(h: np.ndarray) -> np.ndarray:
    from scipy.linalg import toeplitz

    return toeplitz(h, np.zeros_like(h))


def _w_to_z(coeffs: np.ndarray) -> np.ndarray:
    """Polynomial in ``w = z - 1`` (descending) as one in ``z``."""
    from dualaxis.lti.polynomials import taylor_shift

    return taylor_shift(np.atleast_2d(coeffs), -1.0)[0]


def test_frozen_screen_is_necessary_for_the_sector(net) -> None:
    sys_, row, lm, _ = net
    # The network's linearisation at its biases is in the sector: the screen includes it.
    v = frozen_verdict(sys_, row, np.linspace(0, math.pi, 33), margins=False)
    assert sector_screen(lm, np.linspace(0, math.pi, 33))[0] <= v.stable[0]


def test_vertex_lipschitz_is_the_networks_worst_slope_and_below_gamma_c() -> None:
    from dualaxis.stability.lipschitz import vertex_lipschitz

    comp = NeuralCompensator(hidden=3)
    rng = np.random.default_rng(11)
    p = np.column_stack([rng.normal(0, 1e3, (40, 6)), rng.normal(0, 1, (40, 3)),
                         rng.normal(0, 0.5, 40)])  # fmt: skip
    w1, w2, b = comp.unpack(p)
    lip = vertex_lipschitz(w1, w2, comp.slope)
    gamma = comp.gain_bound(p)
    assert np.all(lip <= gamma * (1 + 1e-12)) and np.any(lip < 0.9 * gamma)

    # Brute force: the largest directional slope |d(v + h u) - d(v)| / h of the network
    # itself over random points and directions never exceeds it, and comes close.
    def net(v):  # v (B, 2) -> (B,)
        z = np.einsum("bhi,bi->bh", w1, v) + b[:, None]
        return np.sum(w2 * (np.tanh(z) - np.tanh(b)[:, None]), axis=1)

    worst = np.zeros(40)
    for _ in range(400):
        v = rng.normal(0, 2e-3, (40, 2))
        u = rng.normal(size=(40, 2))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        h = 1e-7
        worst = np.maximum(worst, np.abs(net(v + h * u) - net(v)) / h)
    assert np.all(worst <= lip * (1 + 1e-5))
    assert np.median(worst / lip) > 0.5
