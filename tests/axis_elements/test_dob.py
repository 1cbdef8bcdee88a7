"""The disturbance observer against independent references: the loop's poles with it
against python-control's (ZOH plant, delay, PID, observer assembled here from transfer
functions), a design past its stability boundary refused and diverging, a constant load
rejected with a PD (no integral), and the load-to-position response as python-control
predicts. All on the numpy reference (the kernel is checked in test_elements_loop)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from linear_loop import GAINS, N_FILTER, H, linear_system

from dualaxis.axis_elements import DisturbanceObserver
from dualaxis.core.errors import DesignError
from dualaxis.elements.loads import Load
from dualaxis.machine.platforms import get_platform
from dualaxis.references.scenarios import TrajectoryScenario
from dualaxis.simulation import simulate_reference
from dualaxis.stability.frozen import frozen_verdict, system_loop_model

PLAT = get_platform("paper-xy-rigid")


def _kp_a(plant) -> tuple[float, float]:
    num, den = np.trim_zeros(np.asarray(plant.num, float), "f"), np.asarray(plant.den, float)
    return float(num[0] / den[0]), float(den[1] / den[0])


def _observer(factor: float, delay: int, order: int) -> DisturbanceObserver:
    """An observer whose model gain is ``factor`` times the true one."""
    (kx, ax), (ky, ay) = _kp_a(PLAT.plant_x), _kp_a(PLAT.plant_y)
    return DisturbanceObserver(
        order=order, nominal=(kx * factor, ax, ky * factor, ay, delay, delay)
    )


def _loop_tf(axis: int, gains, dob: DisturbanceObserver, bw: float, g: float, delay: int):
    """``(P, K_eq, z^-delay)`` of one axis in python-control: ``u = -K_eq y``."""
    k_true, a_true = _kp_a((PLAT.plant_x, PLAT.plant_y)[axis])
    assert dob.nominal is not None
    kn, an, dn = dob.nominal[2 * axis], dob.nominal[2 * axis + 1], int(dob.nominal[4 + axis])
    z = control.tf([1.0, 0.0], [1.0], H)
    plant = control.c2d(control.tf([k_true], [1.0, a_true, 0.0]), H, "zoh")
    pn = control.c2d(control.tf([kn], [1.0, an, 0.0]), H, "zoh")
    nz, dz = np.ravel(pn.num[0][0]), np.ravel(pn.den[0][0])
    c = float(np.sum(nz))
    kp, ki, kd = gains[3 * axis : 3 * axis + 3]
    tf = 1.0 / N_FILTER
    cy = kp + ki * H * z / (z - 1) + kd * (z - 1) / ((tf + H) * z - tf)
    p = np.exp(-2 * np.pi * bw * H)
    # Q = nq / dq; u = -C_y y - g Q (D_n y - N_n z^-dn u) / (c z^2), written over one
    # denominator (tf arithmetic would leave Q's poles as cancelling pairs)
    nq = np.r_[(1.0 - p) ** dob.order, np.zeros(dob.order)]
    dq = np.poly(np.full(dob.order, p))
    ncy, dcy = np.ravel(cy.num[0][0]), np.ravel(cy.den[0][0])
    zk = np.r_[1.0, np.zeros(2 + dn)]  # z^(2 + dn)
    num = np.polyadd(
        c * np.polymul(np.polymul(ncy, dq), zk),
        g * np.polymul(dcy, np.polymul(np.polymul(nq, dz), zk[:-2])),
    )
    den = np.polymul(dcy, np.polysub(c * np.polymul(dq, zk), g * np.polymul(nq, nz)))
    keq = control.tf(num, den, H)
    return plant, keq, control.tf([1.0], [1.0] + [0.0] * delay, H)


@pytest.mark.parametrize(
    ("factor", "delay", "order", "bw", "g"), [(0.5, 1, 3, 30.0, 0.8), (1.3, 0, 2, 80.0, 1.0)]
)
def test_loop_poles_match_python_control(factor, delay, order, bw, g):
    dob = _observer(factor, delay, order)
    params = np.r_[GAINS, bw, bw, g, g]
    eig = np.linalg.eigvals(system_loop_model(linear_system((dob,), delay), params).matrix(0.3)[0])
    ref = []
    for axis in (0, 1):
        plant, keq, dm = _loop_tf(axis, GAINS, dob, bw, g, delay)
        # in state space, piece by piece (the product's polynomial loses the poles near 1)
        loop = control.ss(plant) * control.ss(dm) * control.ss(keq)
        ref.append(np.linalg.eigvals(control.feedback(loop, 1).A))
    ref_p = np.concatenate(ref)
    big = ref_p[np.abs(ref_p) > 0.05]
    assert np.max(np.abs(eig)) == pytest.approx(np.max(np.abs(ref_p)), abs=1e-6)
    for pole in big:  # every pole of the loop python-control assembles is the model's
        assert np.min(np.abs(eig - pole)) < 1e-6, pole
    assert np.sum(np.abs(eig) > 0.05) == big.size


def _still(duration: float, load_x: Load, load_y: Load | None = None) -> TrajectoryScenario:
    return TrajectoryScenario(
        lambda t: 0.0 * t, lambda t: 0.0 * t, duration, load_x=load_x, load_y=load_y
    )


def test_design_past_its_boundary_is_refused_and_diverges():
    dob = _observer(0.3, 0, 2)  # the model: a plant 3.3x weaker, no drive delay
    system = linear_system((dob,), 1)
    ok, bad = np.r_[GAINS, 50.0, 50.0, 1.0, 1.0], np.r_[GAINS, 100.0, 100.0, 1.0, 1.0]
    verdict = frozen_verdict(system, np.vstack([ok, bad]), 0.3, margins=False)
    assert verdict.stable.tolist() == [True, False]
    sc = _still(0.5, Load.step(0.1, 0.01))
    r = simulate_reference(system, np.vstack([ok, bad]), sc)
    tail = np.max(np.abs(r.x[:, -50:]), axis=1)
    assert tail[0] < 1e-5 and tail[1] > 1e3 * tail[0] and tail[1] > 1e-3
    assert "inside the loop" in dob.certificate_note()


def test_constant_load_is_rejected_with_a_pd():
    pd = GAINS.copy()
    pd[[1, 4]] = 0.0  # ki = 0
    w = 0.2  # V, from 10 ms
    sc = _still(1.5, Load.step(w, 0.01), Load.step(-w, 0.01))
    plain = simulate_reference(linear_system((), 0), pd, sc)
    # closed form without the observer: the integrating plant needs u = w, so y = -w / kp
    assert plain.x[0, -1] == pytest.approx(-w / pd[0], rel=1e-6)
    assert plain.y[0, -1] == pytest.approx(w / pd[3], rel=1e-6)
    dob = DisturbanceObserver(order=2)
    r = simulate_reference(linear_system((dob,), 0), np.r_[pd, 20.0, 20.0, 1.0, 1.0], sc)
    assert abs(r.x[0, -1]) < 1e-4 * w / pd[0] and abs(r.y[0, -1]) < 1e-4 * w / pd[3]
    assert r.u_x[0, -1] == pytest.approx(w, rel=1e-4)  # the command carries the load


def test_load_response_matches_python_control():
    delay, bw, g = 1, 40.0, 0.9
    dob = _observer(1.0, delay, 3)
    t = np.arange(0.0, 0.4 + H / 2, H)
    # three frequencies at once, 3, 17 and 61 Hz (V)
    w = 0.05 * np.sin(2 * np.pi * 3 * t) + 0.03 * np.sin(2 * np.pi * 17 * t + 0.4)
    w = w + 0.02 * np.sin(2 * np.pi * 61 * t + 1.1)
    sc = _still(0.4, Load(tuple(t), tuple(w)))
    r = simulate_reference(linear_system((dob,), delay), np.r_[GAINS, bw, bw, g, g], sc)
    plant, keq, dm = _loop_tf(0, GAINS, dob, bw, g, delay)
    twy = -control.feedback(plant, dm * keq)
    n = r.x.shape[1]
    y = control.forced_response(twy, T=t[:n], U=w[:n]).outputs
    scale = np.max(np.abs(y))
    assert scale > 1e-7
    assert np.max(np.abs(r.x[0] - y)) < 1e-6 * scale
    # far below Q's bandwidth the observer leaves (1 - gain) of the load's effect
    plain = -control.feedback(plant, dm * _loop_tf(0, GAINS, dob, bw, 0.0, delay)[1])
    zz = np.exp(2j * np.pi * np.array([0.1, 3.0]) * H)
    ratio = [abs(twy(z)) / abs(plain(z)) for z in zz]
    assert ratio[0] == pytest.approx(1.0 - g, rel=0.02)
    assert ratio[1] < 0.5


@pytest.mark.parametrize(
    ("kwargs", "params", "match"),
    [
        ({"order": 4}, None, "order must be 2 or 3"),
        ({"nominal": (0.1, 1.0, 0.1, 1.0, 5, 0)}, None, "model_delay_x"),
        ({}, [20.0, 20.0, 1.5, 1.0], "within 0..1"),
        ({}, [0.0, 20.0, 1.0, 1.0], "positive"),
        ({}, [600.0, 20.0, 1.0, 1.0], "Nyquist"),
    ],
)
def test_bad_observers_are_refused(kwargs, params, match):
    with pytest.raises(DesignError, match=match):
        dob = DisturbanceObserver(**kwargs)
        system = linear_system((dob,), 0)
        dob.rows(np.asarray(params), np.atleast_2d(GAINS), system.element_context())


def test_a_perturbed_machine_keeps_the_nominal_model():
    from dualaxis.machine.uncertainty import perturbed

    system = linear_system((DisturbanceObserver(order=2),), 0)
    f = np.array([2.0, 0.5, 1.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, np.nan])  # delay 1
    moved = perturbed(system, f)
    assert moved.drive_x.delay == 1 and moved.plant_x != system.plant_x
    (kx, ax), (ky, ay) = _kp_a(PLAT.plant_x), _kp_a(PLAT.plant_y)
    (dob,) = moved.elements
    assert dob.nominal == pytest.approx((kx, ax, ky, ay, 0, 0), rel=1e-12)
    np.testing.assert_array_equal(
        dob.settings(moved.element_context()), dob.settings(system.element_context())
    )
