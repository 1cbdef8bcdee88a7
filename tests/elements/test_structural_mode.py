"""The first structural mode: the two-mass model, friction on the motor side, the loop with
the mode in both simulators and in the certificate's linear model, its design keys.

Independent references: the two-mass equations of motion written as mass, damping and
stiffness matrices and turned into transfer functions by python-control; python-control's
poles of the closed loop assembled with ``interconnect`` (ZOH plant with the mode, the
delay, the PID law); the growth rate of the numpy reference simulator's own response;
the numpy reference against the compiled kernel.
"""

from __future__ import annotations

import math
from dataclasses import replace

import control as ct
import numpy as np
import pytest
from scipy import signal
from typer.testing import CliRunner

from dualaxis.cli import app
from dualaxis.compensators import PIDCompensator
from dualaxis.core.errors import DesignError
from dualaxis.elements.controllers import PIDStructure
from dualaxis.elements.drive import Drive
from dualaxis.elements.mechanics import _friction_row
from dualaxis.elements.plants import Plant, realization
from dualaxis.elements.structural_mode import StructuralMode, motor_numerator
from dualaxis.io.design import design_to_dict, parse_design
from dualaxis.machine.platforms import PAPER_XY_MODE, PLATFORMS, get_platform
from dualaxis.machine.system import DualAxisSystem
from dualaxis.references.scenarios import StepScenario
from dualaxis.simulation import simulate, simulate_reference
from dualaxis.stability.frozen import system_loop_model

H = 1e-3
RIGID = Plant((0.1712,), (1.0, 13.82, 0.0), name="X")
MODE = StructuralMode(160.0, 0.05, 0.4)


def two_mass(k_gain: float, a: float, mode: StructuralMode):
    """Load and motor positions per volt from the equations of motion (masses m1, m2 of a
    unit total, viscous ``a`` on the motor, spring and damper between)."""
    mu = mode.load_fraction
    m1, m2 = 1.0 - mu, mu
    w = mode.omega
    k = w * w * m1 * m2
    c = 2.0 * mode.damping * w * m1 * m2
    mm = np.diag([m1, m2])
    cc = np.array([[a + c, -c], [-c, c]])
    kk = np.array([[k, -k], [-k, k]])
    minv = np.linalg.inv(mm)
    a_ss = np.block([[np.zeros((2, 2)), np.eye(2)], [-minv @ kk, -minv @ cc]])
    b_ss = np.r_[0.0, 0.0, minv @ np.array([k_gain, 0.0])][:, None]
    load = ct.ss(a_ss, b_ss, [[0, 1, 0, 0]], 0)
    motor_v = ct.ss(a_ss, b_ss, [[0, 0, 1, 0]], 0)
    return ct.tf(load), ct.tf(ct.ss(a_ss, b_ss, [[1, 0, 0, 0]], 0)), motor_v


def test_the_realistic_preset_carries_the_mode_and_a_rigid_twin():
    flex, rigid = get_platform("paper-xy"), get_platform("paper-xy-rigid")
    for axis in "xy":
        plant = getattr(flex, f"plant_{axis}")
        assert plant.mode == PAPER_XY_MODE and plant.order == 4
        # the rigid twin is the same table without the mode, friction at the plant input
        assert getattr(rigid, f"plant_{axis}") == plant.with_mode(None)
        assert getattr(rigid, f"drive_{axis}") == getattr(flex, f"drive_{axis}")
        # the whole table's Coulomb level on either side of the compliance
        assert getattr(rigid, f"friction_{axis}").coulomb == pytest.approx(
            getattr(flex, f"friction_{axis}").coulomb, rel=1e-12
        )
    # the name the flexible table first shipped under is the same table
    assert replace(get_platform("paper-xy-flex"), name="paper-xy") == flex


def test_two_mass_transfer_functions_match_the_equations_of_motion():
    flex = RIGID.with_mode(MODE)
    load, motor, _ = two_mass(0.1712, 13.82, MODE)
    om = np.logspace(0, 4, 50)
    for ours, ref in ((ct.tf(flex.num, flex.den), load),
                      (ct.tf(motor_numerator(RIGID.num, RIGID.den, MODE), flex.den), motor)):  # fmt: skip
        np.testing.assert_allclose(ours(1j * om), ref(1j * om), rtol=1e-5)
    # the rigid plant is the limit of a stiff mode; the DC behaviour is the rigid one
    stiff = RIGID.with_mode(StructuralMode(1e5, 0.05))
    np.testing.assert_allclose(
        stiff.evaluate(1j * om[:20]), RIGID.evaluate(1j * om[:20]), rtol=2e-3
    )
    assert flex.order == 4 and flex.with_mode(None) == RIGID
    poles = np.sort_complex(flex.poles)
    wn = np.abs(poles[np.abs(poles.imag) > 0][0])
    assert 2 * math.pi * 150 < wn < 2 * math.pi * 170


def test_friction_reads_the_motor_velocity():
    flex = RIGID.with_mode(MODE)
    a, b, c, _ = realization(flex)
    row = _friction_row(flex, a, np.ravel(c)) @ a  # the velocity friction reads
    _, _, motor_v = two_mass(0.1712, 13.82, MODE)
    t = np.linspace(0, 0.05, 501)
    u = np.sin(300 * t) + 0.5
    _, _, x = signal.lsim((a, b, np.eye(4), np.zeros((4, 1))), u, t)
    ref = ct.forced_response(motor_v, t, u).outputs
    np.testing.assert_allclose(x @ row, ref, rtol=1e-6, atol=1e-9 * np.abs(ref).max())
    # rigid plants keep their output's velocity
    ar, _, cr, _ = realization(RIGID)
    assert np.array_equal(_friction_row(RIGID, ar, np.ravel(cr)), np.ravel(cr))


def flex_system(comp=None, delay=1, friction=False) -> DualAxisSystem:
    p = get_platform("paper-xy")
    s = PIDStructure(derivative_filter=p.derivative_filter)
    kw = {"friction_x": p.friction_x, "friction_y": p.friction_y} if friction else {}
    return DualAxisSystem(
        p.plant_x, p.plant_y, H, s, s, comp if comp is not None else PIDCompensator(),
        drive_x=Drive(delay=delay), drive_y=Drive(delay=delay), **kw,
    )  # fmt: skip


def pid_tf(kp, ki, kd, n):
    tf = 0.0 if math.isinf(n) else 1.0 / n
    return kp + ki * ct.tf([H, 0.0], [1.0, -1.0], H) + kd * ct.tf([1.0, -1.0], [tf + H, -tf], H)


def control_poles(sys_: DualAxisSystem, row, theta: float) -> np.ndarray:
    s, c = math.sin(theta), math.cos(theta)
    blocks = []
    for axis, plant, drive, g in (
        ("x", sys_.plant_x, sys_.drive_x, row[0:3]),
        ("y", sys_.plant_y, sys_.drive_y, row[3:6]),
    ):
        gz = ct.c2d(ct.ss(ct.tf(plant.num, plant.den)), H, "zoh")
        if drive.delay:
            gz = ct.series(ct.ss(ct.tf([1.0], [1.0, 0.0], H)), gz)
        gz.input_labels, gz.output_labels = [f"u{axis}"], [f"y{axis}"]
        cz = ct.ss(pid_tf(*g, sys_.controller_x.derivative_filter))
        cz.input_labels, cz.output_labels = [f"e{axis}"], [f"v{axis}"]
        blocks += [gz, cz]
    cc = ct.ss(pid_tf(row[6], 0.0, row[7], math.inf))
    cc.input_labels, cc.output_labels = ["eps"], ["d"]
    sums = ct.ss(
        [], [], [],
        np.array([[-1, 0, 0, 0, 0], [0, -1, 0, 0, 0], [-s, c, 0, 0, 0],
                  [0, 0, 1, 0, s], [0, 0, 0, 1, -c]], dtype=float),
        dt=H, inputs=["yx", "yy", "vx", "vy", "d"], outputs=["ex", "ey", "eps", "ux", "uy"],
    )  # fmt: skip
    loop = ct.interconnect(
        [*blocks, cc, sums], inplist=["d"], outlist=["yx"], add_unused=True, check_unused=False
    )
    return ct.poles(loop)


@pytest.mark.parametrize("seed", range(3))
def test_loop_with_mode_poles_match_python_control(seed):
    rng = np.random.default_rng(seed)
    sys_ = flex_system(delay=seed % 2)
    row = np.r_[rng.uniform(2e3, 2e4, 2), rng.uniform(0, 2e5), rng.uniform(20, 400),
                rng.uniform(2e3, 2e4), rng.uniform(0, 2e5), rng.uniform(20, 400),
                10 ** rng.uniform(2, 4), 0.0]  # fmt: skip
    row = row[[0, 2, 3, 1, 4, 5, 6, 7, 8]][:8]
    model = system_loop_model(sys_, row)
    for theta in rng.uniform(0, math.pi, 2):
        ref = control_poles(sys_, row, theta)
        got = np.linalg.eigvals(model.matrix(theta)[0])
        # the model's extra roots sit at the origin (the stored derivative input)
        got = got[np.abs(got) > 1e-9]
        ref = ref[np.abs(ref) > 1e-9]
        assert got.size == ref.size
        np.testing.assert_allclose(np.sort(np.abs(got)), np.sort(np.abs(ref)), rtol=1e-7, atol=1e-9)


def test_simulated_loop_with_mode_grows_at_its_spectral_radius():
    # A derivative gain that excites the mode: the reference simulator's linear loop
    # (no friction, no quantisation) grows at the model's spectral radius.
    sys_ = flex_system()
    row = np.array([8000.0, 1e5, 2200.0, 8000.0, 1e5, 2200.0, 0.0, 0.0])
    rho = float(system_loop_model(sys_, row).spectral_radius(0.3)[0])
    assert 1.0 < rho < 1.05
    res = simulate_reference(sys_, row, StepScenario(30.0, 1e-3, 0.6))
    e = np.abs(res.contour_error[0])
    rate = math.log(e[500:600].max() / e[200:300].max()) / 300.0
    assert rate == pytest.approx(math.log(rho), rel=0.05)
    # the same gains on the rigid plant are stable: the mode bounds them
    rigid = get_platform("paper-xy-rigid")
    s = PIDStructure(derivative_filter=rigid.derivative_filter)
    sr = DualAxisSystem(rigid.plant_x, rigid.plant_y, H, s, s, PIDCompensator(),
                        drive_x=Drive(delay=1), drive_y=Drive(delay=1))  # fmt: skip
    assert float(system_loop_model(sr, row).spectral_radius(0.3)[0]) < 1.0


def test_kernel_matches_reference_with_mode_and_friction():
    p = get_platform("paper-xy")
    c = p.controller()
    sys_ = DualAxisSystem(p.plant_x, p.plant_y, H, c, c, PIDCompensator(), p.drive_x, p.drive_y,
                          p.friction_x, p.friction_y)  # fmt: skip
    rows = np.array([[4000.0, 2e4, 60.0, 3000.0, 2e4, 40.0, 1e3, 0.0],
                     [9000.0, 5e4, 150.0, 7000.0, 5e4, 100.0, 0.0, 0.0]])  # fmt: skip
    sc = StepScenario(15.0, 1e-3, 0.3)
    ref = simulate(sys_, rows, sc, engine="numpy")
    got = simulate(sys_, rows, sc, engine="kernel")
    for name in ("x", "y", "u_x", "u_y", "contour_error"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=1e-9, atol=1e-15)


def test_mode_above_nyquist_is_refused():
    p = get_platform("paper-xy")
    with pytest.raises(DesignError, match="Nyquist"):
        DualAxisSystem(p.plant_x, p.plant_y, 1 / 250.0)  # Nyquist 125 Hz < 160 Hz
    for bad in ({"mode_hz": 0.0}, {"mode_hz": 100.0, "mode_damping": 1.5},
                {"mode_hz": 100.0, "mode_load_fraction": 1.0}, {"mode_damping": -0.1}):  # fmt: skip
        with pytest.raises(DesignError, match="mode"):
            parse_design(_design(mode={"x": bad}))


def _design(**extra) -> dict:
    d = {
        "platform": "paper-xy",
        "controller": {a: {"kp": 4000.0, "ki": 2e4, "kd": 60.0} for a in "xy"},
        "scenario": {"kind": "step", "angle_deg": 15.0, "amplitude": 1e-3, "duration": 0.2},
    }
    d.update(extra)
    return d


def test_design_keys_round_trip(tmp_path):
    d = parse_design(_design(mode={"x": {"mode_hz": "120 Hz", "mode_damping": 0.02}}))
    assert d.system.plant_x.mode.frequency == pytest.approx(120.0, rel=1e-12)
    assert d.system.plant_x.mode.damping == 0.02
    assert d.system.plant_y.mode == PAPER_XY_MODE
    again = parse_design(design_to_dict(d))
    assert again.system.plant_x == d.system.plant_x
    own = {
        "platform": {
            a: {"num": [0.1712], "den": [1.0, 13.82, 0.0], "mode_hz": 90.0, "mode_damping": 0.03}
            for a in "xy"
        },
        "controller": {a: {"kp": 4000.0, "ki": 2e4, "kd": 60.0} for a in "xy"},
    }
    d2 = parse_design(own)
    assert d2.system.plant_x.mode == StructuralMode(90.0, 0.03)
    assert parse_design(design_to_dict(d2)).system.plant_y == d2.system.plant_y
    # the paper's idealisation stays the paper's: no mode
    assert PLATFORMS["paper-xy-ideal"].plant_x.mode is None
    path = tmp_path / "bad.toml"
    path.write_text('platform = "paper-xy"\nsample_time = 0.004\n[mode.x]\nmode_hz = 160\n'
                    '[controller.x]\nkp = 1.0\nki = 0.0\nkd = 0.0\n'
                    '[controller.y]\nkp = 1.0\nki = 0.0\nkd = 0.0\n')  # fmt: skip
    r = CliRunner().invoke(app, ["evaluate", str(path)])
    assert r.exit_code == 2
    assert "Nyquist" in r.output and "Traceback" not in r.output


def test_certificate_of_a_paper_xy_design_carries_the_mode():
    # Through a design file: the certificate's frozen loop on paper-xy is python-control's
    # closed loop of the 4th-order plant, on paper-xy-rigid that of the rigid one; a
    # derivative that excites the mode is unstable on paper-xy only.
    from dualaxis.stability.certificate import certify

    found = {}
    for name, kd in (("paper-xy", 2200.0), ("paper-xy", 200.0), ("paper-xy-rigid", 200.0)):
        row = np.array([8000.0, 1e5, kd, 8000.0, 1e5, kd, 0.0, 0.0])
        gains = {a: {"kp": 8000.0, "ki": 1e5, "kd": kd} for a in "xy"}
        d = parse_design(_design(platform=name, controller=gains))
        cert = certify(d.system, row[None, :6], [0.3])  # no compensator: six gains
        ref = float(np.abs(control_poles(d.system, row, 0.3)).max())
        assert float(cert.frozen_spectral[0]) == pytest.approx(ref, rel=1e-7)
        assert bool(cert.frozen_stable[0]) is (ref < 1.0)
        found[name, kd] = ref
    assert found["paper-xy", 2200.0] > 1.0 and found["paper-xy", 200.0] < 1.0
    assert found["paper-xy", 200.0] != pytest.approx(found["paper-xy-rigid", 200.0], rel=1e-6)
