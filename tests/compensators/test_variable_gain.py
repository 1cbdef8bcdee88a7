"""Koren & Lo's variable-gain CCC: its estimate against the geometry of a circle, the
fixed-gain CCC on a line, the kernel against the reference, design files, the certificate."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dualaxis as da
from dualaxis.compensators import PIDCompensator, VariableGainCompensator
from dualaxis.compensators.variable_gain import contour_estimate
from dualaxis.core.errors import DesignError
from dualaxis.io.design import parse_design
from dualaxis.references.paths import PathScenario, TrapezoidalProfile, standard
from dualaxis.references.scenarios import TrajectoryScenario

R = 0.05  # m


def _circle_points(left: bool, lag: float, normal: float, n: int = 400, seed: int = 1):
    """Reference points on a circle of radius R travelled to the left (ccw) or right,
    their tangent angles, random tracking errors of about ``lag`` m along the tangent and
    ``normal`` m across it, and the exact signed distance (positive left of travel) of the
    actual points from the circle."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-np.pi, np.pi, n)
    px, py = R * np.cos(phi), R * np.sin(phi)  # centre at the origin
    theta = phi + (np.pi / 2 if left else -np.pi / 2)
    et, en = lag * rng.standard_normal(n), normal * rng.standard_normal(n)
    ex = et * np.cos(theta) + en * np.sin(theta)
    ey = et * np.sin(theta) - en * np.cos(theta)
    ax, ay = px - ex, py - ey  # e = reference - actual
    inside = R - np.hypot(ax, ay)  # geometric distance, positive inside
    exact = inside if left else -inside
    return ex, ey, theta, exact


@pytest.mark.parametrize("left", [True, False])
def test_on_a_circle_the_estimate_is_exact_but_for_the_contour_errors_square(left):
    kappa = 1.0 / R if left else -1.0 / R
    # Any errors: (R - eps)^2 = R^2 - 2 R eps_line + |e|^2 exactly, so that
    # eps_hat = eps - kappa eps^2 / 2.
    ex, ey, theta, exact = _circle_points(left, 5e-4, 5e-4)
    est = contour_estimate(ex, ey, theta, kappa)
    np.testing.assert_allclose(est, exact - 0.5 * kappa * exact**2, rtol=0, atol=1e-15)
    # A contouring loop's errors: 0.5 mm of lag along the path, 10 um across it.
    ex, ey, theta, exact = _circle_points(left, 5e-4, 1e-5)
    est = contour_estimate(ex, ey, theta, kappa)
    # Second order in the contour error alone: the residual is below |eps|^2 / (2R) ...
    assert np.all(np.abs(est - exact) <= exact**2 / (2 * R) * (1 + 1e-6) + 1e-16)
    # ... while the line estimate (Eq. 1, the fixed-gain CCC's) is off by ~e_t^2 / (2R).
    line = np.sin(theta) * ex - np.cos(theta) * ey
    et = np.cos(theta) * ex + np.sin(theta) * ey
    np.testing.assert_allclose(line - exact, 0.5 * kappa * et**2, rtol=0.1, atol=1e-9)
    assert np.median(np.abs(line - exact)) > 1000 * np.median(np.abs(est - exact))


def test_the_guard_limits_the_gains_and_zero_curvature_is_eq1():
    ex, ey, theta, _ = _circle_points(True, 5e-4, 1e-5, n=50)
    np.testing.assert_array_equal(
        contour_estimate(ex, ey, theta, 0.0), np.sin(theta) * ex - np.cos(theta) * ey
    )
    # A blend arc of 10 um: |kappa e| ~ 50; guarded, the gains move by max_correction/2.
    est = contour_estimate(ex, ey, theta, 1e5, max_correction=0.1)
    line = np.sin(theta) * ex - np.cos(theta) * ey
    assert np.all(np.abs(est - line) <= 0.05 * np.hypot(ex, ey) * (1 + 1e-12))


def _design(comp: dict, scenario: dict):
    ctl = {"kp": 4e4, "ki": 2e5, "kd": 300.0, "form": "parallel", "N": 628.0, "u_max": 10.0}
    return parse_design(
        {
            "platform": "paper-xy",
            "sample_time": 1e-3,
            "controller": {"x": dict(ctl), "y": {**ctl, "kp": 3e4}},
            "compensator": comp,
            "scenario": scenario,
        }
    )


VG = {"kind": "variable-gain", "kp": 3e3, "kd": 20.0, "N": 500.0}
KOREN = {"kind": "pid", "kp": 3e3, "kd": 20.0, "N": 500.0}
STEP = {"kind": "step", "angle_deg": 15.0, "amplitude": 1e-3, "duration": 0.2}


def _pair(system, other, params, scenario, engine="numpy"):
    a = da.simulate(system, params, scenario, engine=engine)
    b = da.simulate(other, params, scenario, engine=engine)
    return a, b


def test_on_a_line_it_is_the_fixed_gain_ccc_bit_for_bit():
    vg, koren = _design(VG, STEP), _design(KOREN, STEP)
    a, b = _pair(vg.system, koren.system, vg.params_2d, vg.scenario)
    for name in ("x", "y", "u_x", "u_y", "d"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert np.ptp(a.d) > 0.0


def _scenarios():
    profile = TrapezoidalProfile(feed=2.0 / 60.0, acceleration=0.5)
    circle = PathScenario(standard.circle(0.01, overrun_deg=30.0), profile, dwell_after=0.05)
    eight = PathScenario(standard.figure_eight(0.02, 0.01), profile, dwell_after=0.05)
    return {"circle": circle, "figure-eight": eight}


def test_references_carry_the_paths_curvature():
    sc = _scenarios()
    ref = sc["circle"].sample(1e-3)
    moving = np.flatnonzero(np.hypot(np.diff(ref.x), np.diff(ref.y)) > 0)
    np.testing.assert_allclose(ref.curvature()[moving[5:-5]], 100.0, rtol=1e-12)
    # Without a geometry: the turn of the tangent over the arc length, here within 1e-6.
    traj = TrajectoryScenario(
        px=lambda t: R * np.cos(2 * t), py=lambda t: R * np.sin(2 * t), duration=1.0
    ).sample(1e-3)
    np.testing.assert_allclose(traj.curvature()[2:-2], 1 / R, rtol=1e-6)


def test_kernel_equals_reference_on_a_circle_and_a_free_form_path():
    system = _design(VG, STEP).system
    rng = np.random.default_rng(2)
    base = _design(VG, STEP).params
    pop = base * np.exp(0.3 * rng.standard_normal((3, base.size)))
    for name, scenario in _scenarios().items():
        ref = da.simulate(system, pop, scenario, engine="numpy")
        got = da.simulate(system, pop, scenario, engine="kernel")
        for field in ("x", "y", "u_x", "u_y", "d"):
            a, b = getattr(got, field), getattr(ref, field)
            scale = np.max(np.abs(b), axis=1, keepdims=True) + 1e-300
            assert np.max(np.abs(a - b) / scale) < 1e-9, (name, field)
        # The curvature acts: the commands differ from the fixed-gain CCC's.
        koren = da.simulate(_design(KOREN, STEP).system, pop[:1], scenario, engine="numpy")
        assert np.max(np.abs(koren.u_x[0] - ref.u_x[0])) > 1e-6, name


def test_max_correction_zero_is_the_fixed_gain_ccc_on_a_circle():
    fixed = _design({**VG, "max_correction": 0.0}, STEP)
    koren = _design(KOREN, STEP)
    sc = _scenarios()["circle"]
    a, b = _pair(fixed.system, koren.system, fixed.params_2d, sc)
    np.testing.assert_array_equal(a.u_x, b.u_x)
    np.testing.assert_array_equal(a.u_y, b.u_y)


def test_design_file_keys_round_trip_and_bad_values_are_refused(tmp_path):
    d = _design({**VG, "ki": 5.0, "max_correction": math.inf}, STEP)
    comp = d.system.compensator
    assert isinstance(comp, VariableGainCompensator) and comp.integral
    assert comp.max_correction == math.inf and comp.param_names == ("kp", "ki", "kd")
    da.save_design(d, tmp_path / "vg.toml")
    again = da.load_design(tmp_path / "vg.toml")
    assert again.system.compensator == comp
    np.testing.assert_array_equal(again.params, d.params)
    for bad, match in (({"max_correction": -1.0}, "max_correction"), ({"gain": 1.0}, "gain")):
        with pytest.raises(DesignError, match=match):
            _design({**VG, **bad}, STEP)
    with pytest.raises(DesignError, match="max_correction"):
        VariableGainCompensator(max_correction=float("nan"))


def test_the_certificate_is_the_fixed_gain_ccc_s_and_says_what_it_leaves_out():
    vg, koren = _design(VG, STEP), _design(KOREN, STEP)
    pop = vg.params * np.array([[1.0] * 6 + [f, 1.0] for f in (0.1, 1.0, 30.0)])
    theta = np.linspace(0, np.pi, 7)
    a = da.certify(vg.system, pop, theta)
    b = da.certify(koren.system, pop, theta)
    for name in ("g1", "g2", "g3", "loop_gain", "frozen_spectral"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert "curvature" in a.scope and b.scope == ""
    assert isinstance(koren.system.compensator, PIDCompensator)
    assert a.to_dict()["scope"] == a.scope


def test_tune_on_a_circle_and_the_comparison_know_the_kind(tmp_path):
    from typer.testing import CliRunner

    from dualaxis.cli.app import app
    from dualaxis.tuning.comparison import COMPENSATOR_OF

    assert COMPENSATOR_OF["variable-gain"] == "variable-gain"
    out = tmp_path / "run"
    args = [
        "tune", "--test", "circle", "--radius", "10mm", "--feed", "2m/min", "--overrun", "45",
        "--compensator", "variable-gain", "--evaluations", "16", "--popsize", "8",
        "--seed", "1", "--out", str(out),
    ]  # fmt: skip
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    d = da.load_design(out / "design.toml")
    comp = d.system.compensator
    assert isinstance(comp, VariableGainCompensator) and comp.max_correction == 0.1
    assert np.all(np.isfinite(d.params[6:])) and np.all(d.params[6:] > 0)
