"""Friction feedforward against an independent model: scipy's solve_ivp of the same axis.

Open loop (PID gains zero) the rigid X axis of paper-xy-rigid (the ODE below) with a static Stribeck friction map is
driven by the model-inverse and friction feedforward of a back-and-forth reference
through one reversal. The test computes the commands itself (centred differences of the
reference, ``f (g(v) tanh(v/v_s) + s2 v)``), holds each over its sample and integrates
``x'' = -a x' + K (u - F(x'))`` with solve_ivp (Radau, rtol 1e-10); the simulator must
give the same positions. With the friction feedforward the axis follows the reference;
without it, friction holds it back.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from dualaxis.axis_elements import FrictionFeedforward, ModelInverse
from dualaxis.elements.friction import StribeckFriction
from dualaxis.machine.platforms import get_platform
from dualaxis.machine.system import DualAxisSystem
from dualaxis.references.scenarios import TrajectoryScenario
from dualaxis.simulation import simulate_reference

H = 1e-3
FC, FS, VS, S2, VE = 0.172, 0.258, 1e-3, 0.05, 1e-4  # V, V, m/s, V s/m, m/s
V_S = 2e-4  # the feedforward's smoothing velocity, m/s
AMP, OMEGA, T_END = 2e-4, 2 * np.pi, 1.0


def _system(fraction: float):
    plat = get_platform("paper-xy-rigid")
    fr = StribeckFriction(coulomb=FC, static=FS, stribeck_velocity=VS, viscous=S2,
                          smoothing_velocity=VE)  # fmt: skip
    els = (ModelInverse(), FrictionFeedforward(smoothing_velocity=V_S))
    system = DualAxisSystem(plat.plant_x, plat.plant_y, H, friction_x=fr, elements=els)
    params = np.array([0.0] * 6 + [1.0, 1.0, fraction, fraction])
    return system, params


def _scenario():
    return TrajectoryScenario(lambda t: AMP * (1.0 - np.cos(OMEGA * t)), lambda t: 0.0 * t, T_END)


def _friction(v):
    g = FC + (FS - FC) / (1.0 + (v / VS) ** 2)
    return g * v / np.sqrt(v * v + VE * VE) + S2 * v


def _solve_ivp_positions(system, ref, fraction):
    k_gain = system.plant_x.num[-1]
    a = system.plant_x.den[1]
    r = np.concatenate([ref.x[:1], ref.x, ref.x[-1:]])
    v = (r[2:] - r[:-2]) / (2 * H)
    acc = (r[2:] - 2 * r[1:-1] + r[:-2]) / H**2
    g = FC + (FS - FC) / (1.0 + (v / VS) ** 2)
    u = (a * v + acc) / k_gain + fraction * (g * np.tanh(v / V_S) + S2 * v)
    state = np.zeros(2)
    out = np.empty(ref.t.size)
    for k in range(ref.t.size):
        out[k] = state[0]
        sol = solve_ivp(
            lambda _t, s, uk=u[k]: [s[1], -a * s[1] + k_gain * (uk - _friction(s[1]))],
            (0.0, H), state, method="Radau", rtol=1e-10, atol=1e-14,
        )  # fmt: skip
        state = sol.y[:, -1]
    return out


def test_friction_feedforward_matches_solve_ivp():
    sc = _scenario()
    err = {}
    for fraction in (1.0, 0.0):
        system, params = _system(fraction)
        r = simulate_reference(system, params, sc)
        ivp = _solve_ivp_positions(system, r.reference, fraction)
        assert np.max(np.abs(r.x[0] - ivp)) < 5e-8  # the sub-step scheme's error, m
        assert np.all(r.y[0] == 0.0)  # Y: no motion commanded, nothing added
        err[fraction] = np.max(np.abs(r.x[0] - r.reference.x))
    # the feedforward cancels the friction: the open-loop axis follows the reference
    assert err[1.0] < 0.05 * err[0.0]


def test_friction_model_feedforward_is_the_exact_lugre_force_along_the_reference():
    """The bristle equation at a frozen velocity has the closed-form solution
    ``z(t) = z_ss + (z0 - z_ss) exp(-a t)``, ``a = sigma0 |v| / g(v)``, ``z_ss = v / a``:
    the element's mean force per sample must be its average, to the Pade scheme's error."""
    from dualaxis.axis_elements import FrictionModelFeedforward
    from dualaxis.axis_elements.friction_model_ff import model_forces
    from dualaxis.axis_elements.signals import reference_signals
    from dualaxis.elements.friction import LuGreFriction

    plat = get_platform("paper-xy-rigid")
    fr = plat.friction_x
    assert isinstance(fr, LuGreFriction)
    system = DualAxisSystem(plat.plant_x, plat.plant_y, H, friction_x=fr)
    el = FrictionModelFeedforward(substeps=8)
    sc = TrajectoryScenario(lambda t: AMP * (1.0 - np.cos(OMEGA * t)), lambda t: 0.0 * t, T_END)
    ref = sc.sample(H)
    sig = reference_signals(ref.t, ref.x, ref.y, H)
    got = model_forces(sig, el.settings(system.element_context()))
    fc, fs, vs, s2, _, s0, s1 = fr.coefficients()
    z, want = 0.0, np.empty(ref.t.size)
    for k, v in enumerate(sig[3]):
        g = fc + (fs - fc) / (1.0 + (v / vs) ** 2)
        a = s0 * abs(v) / g
        if a == 0.0:
            want[k] = s0 * z + s2 * v
            continue
        z_ss = v / a
        z_end = z_ss + (z - z_ss) * np.exp(-a * H)
        z_mean = z_ss + (z - z_ss) * (1.0 - np.exp(-a * H)) / (a * H)
        want[k] = s0 * z_mean + s1 * (z_end - z) / H + s2 * v
        z = z_end
    assert np.max(np.abs(got[0] - want)) < 1e-4 * fc
    assert np.all(got[1] == 0.0)  # Y has no friction here
