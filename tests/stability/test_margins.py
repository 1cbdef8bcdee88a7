"""Per-axis margins on the loop as simulated, against python-control.

Independent references: the loop ``C(z) z^-d G(z)`` assembled by python-control from the
PID law written out as a transfer function (tests/stability/test_loop_as_simulated.py's
``pid_tf``) and the ZOH plant; its ``stability_margins(returnall=True)``,
``disk_margins`` on a dense grid, closed-loop poles, and the peaks of ``S``, ``T`` and
``C S`` from its own frequency response on a dense grid.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from dualaxis.core.errors import DesignError
from dualaxis.elements.controllers import PIDStructure
from dualaxis.elements.drive import Drive
from dualaxis.machine.platforms import PRESETS
from dualaxis.machine.system import DualAxisSystem
from dualaxis.stability.margins import MarginLimits, axis_margins

H = 1e-3
N = 2 * math.pi * 100.0


def pid_tf(kp, ki, kd, n):
    tf = 0.0 if math.isinf(n) else 1.0 / n
    i = ct.tf([H, 0.0], [1.0, -1.0], H)
    d = ct.tf([1.0, -1.0], [tf + H, -tf], H)
    return kp + ki * i + kd * d


def make_system(plants, delay: int, n: float) -> DualAxisSystem:
    s = PIDStructure(derivative_filter=n)
    px, py = plants
    return DualAxisSystem(
        px, py, H, s, s, drive_x=Drive(delay=delay), drive_y=Drive(delay=delay)
    )  # fmt: skip


def designs(seed: int, b: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    g = np.column_stack(
        [10 ** rng.uniform(3, 5, b), 10 ** rng.uniform(3, 6, b), 10 ** rng.uniform(1, 3, b)]
    )
    return np.hstack([g, g[::-1]])


def reference(sys_: DualAxisSystem, gains, delay: int, n: float) -> dict:
    g = sys_.discrete_x
    plant = ct.tf(g.num_z, g.den_z, H)
    c = pid_tf(*gains, n)
    loop = c * plant * ct.tf([1.0], [1.0, 0.0], H) ** delay
    stable = bool(np.all(np.abs(ct.feedback(loop, 1).poles()) < 1.0))
    gm, pm, _, _, _, _ = ct.stability_margins(loop, returnall=True)
    om = np.logspace(-1, math.log10(math.pi / H), 6000)
    resp = loop(np.exp(1j * om * H))
    cz = c(np.exp(1j * om * H))
    sens = 1.0 / (1.0 + resp)
    return {
        "stable": stable,
        "gm": float(np.min(gm[gm > 1.0])) if np.any(gm > 1.0) else math.inf,
        "pm": float(pm[np.argmin(np.abs(pm))]) if len(pm) else math.inf,
        "dm": float(ct.disk_margins(loop, om)[0]),
        "ms": float(np.max(np.abs(sens))),
        "mt": float(np.max(np.abs(resp * sens))),
        "ks": float(np.max(np.abs(cz * sens))),
    }


@pytest.mark.parametrize(
    ("preset", "delay", "n"),
    [("paper-xy-rigid", 1, N), ("paper-xy-rigid", 0, math.inf), ("paper-xy", 1, N)],
)
@pytest.mark.filterwarnings("ignore:stability_margins")
def test_margins_agree_with_python_control(preset, delay, n):
    if preset not in PRESETS:
        pytest.skip(f"no preset {preset}")
    sys_ = make_system(PRESETS[preset], delay, n)
    params = designs(7 + delay, 6)
    m = axis_margins(sys_, params).x
    checked = 0
    for i in range(params.shape[0]):
        ref = reference(sys_, params[i, 0:3], delay, n)
        assert bool(m.stable[i]) == ref["stable"]
        if not ref["stable"]:
            assert m.gain_margin[i] == 0.0 and m.ms[i] == math.inf
            continue
        checked += 1
        assert m.gain_margin[i] == pytest.approx(ref["gm"], rel=1e-6)
        assert m.phase_margin[i] == pytest.approx(ref["pm"], rel=1e-5, abs=1e-5)
        # The dense grid can only miss a peak: ours is the refined sup, at least as large.
        assert m.disk_margin[i] == pytest.approx(ref["dm"], rel=2e-3)
        assert m.disk_margin[i] <= ref["dm"] * (1 + 1e-9)
        for key in ("ms", "mt", "ks"):
            assert getattr(m, key)[i] == pytest.approx(ref[key], rel=2e-3)
            assert getattr(m, key)[i] >= ref[key] * (1 - 1e-9)
        # Disk margin's guarantees, and the classical margins it bounds (Seiler et al.).
        alpha = m.disk_margin[i]
        assert m.disk_phase_margin[i] == pytest.approx(math.degrees(2 * math.atan(alpha / 2)))
        assert m.gain_margin[i] >= m.disk_gain_margin[i] * (1 - 1e-6)
        assert abs(m.phase_margin[i]) >= m.disk_phase_margin[i] * (1 - 1e-6)
    assert checked >= 2


def test_ms_bounds_classical_margins():
    """GM >= Ms/(Ms - 1) and PM >= 2 asin(1/(2 Ms)) (FIELD-NOTES, Part 2) hold."""
    sys_ = make_system(PRESETS["paper-xy"], 1, N)
    m = axis_margins(sys_, designs(3, 20))
    for ax in (m.x, m.y):
        ok = ax.stable & np.isfinite(ax.gain_margin)
        assert np.any(ok)
        ms = ax.ms[ok]
        assert np.all(ax.gain_margin[ok] >= ms / (ms - 1) * (1 - 1e-6))
        assert np.all(np.abs(ax.phase_margin[ok]) >= np.degrees(2 * np.arcsin(1 / (2 * ms))) - 1e-6)


def test_limits_screen_population():
    sys_ = make_system(PRESETS["paper-xy"], 1, N)
    p = designs(5, 30)
    m = axis_margins(sys_, p)
    lim = MarginLimits(max_ms=1.6, min_pm=30.0)
    ok = lim.check(sys_, p)
    want = (
        m.x.stable & m.y.stable & (m.x.ms <= 1.6) & (m.y.ms <= 1.6)
        & (m.x.phase_margin >= 30) & (m.y.phase_margin >= 30)
    )  # fmt: skip
    assert np.array_equal(ok, want)
    assert 0 < ok.sum() < ok.size
    assert np.all(MarginLimits().check(sys_, p))
    d = m.to_dict(0)
    assert set(d["x"]) >= {"gain_margin", "phase_margin", "disk_margin", "ms", "mt", "ks"}


@pytest.mark.parametrize(
    "bad",
    [
        {"max_ms": 0.9},
        {"max_ms": math.nan},
        {"min_gm": 1.0},
        {"min_pm": 95.0},
        {"min_disk_margin": 2.5},
        {"max_mt": -1.0},
        {"max_ms": "big"},
    ],
)
def test_bad_limits_refused(bad):
    with pytest.raises(DesignError):
        MarginLimits(**bad)
    with pytest.raises(DesignError, match="unknown"):
        MarginLimits.from_dict({"max_sm": 1.5})


def test_certify_and_evaluate_report_the_margins():
    import json
    from pathlib import Path

    from typer.testing import CliRunner

    from dualaxis.cli import app
    from dualaxis.io.design import load_design

    stiff = Path(__file__).resolve().parents[2] / "examples" / "xy-pid-stiff.toml"
    want = axis_margins(load_design(stiff).system, load_design(stiff).params_2d).to_dict(0)
    for cmd in ("certify", "evaluate"):
        r = CliRunner().invoke(app, [cmd, str(stiff), "--json"])
        assert r.exit_code == 0, r.output
        got = json.loads(r.output)["margins"]
        for axis in ("x", "y"):
            for key in ("gain_margin", "phase_margin", "disk_margin", "ms", "mt", "ks"):
                assert got[axis][key] == pytest.approx(want[axis][key], rel=1e-12)
    text = CliRunner().invoke(app, ["certify", str(stiff)]).output
    assert "X margins: GM" in text and "Ms" in text
