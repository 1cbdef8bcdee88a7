"""The settling band in encoder counts on a quantised realistic plant (issue 23, item 3).

References: the settling time against its definition evaluated directly on the stored
positions (the last sample outside the band), the numpy metrics against the compiled
pass, and the band against the preset's encoder resolution.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from dualaxis.cli import app
from dualaxis.core.errors import DesignError
from dualaxis.io.design import design_to_dict, parse_design
from dualaxis.machine.platforms import get_platform
from dualaxis.simulation import simulate, simulate_metrics
from dualaxis.simulation.kernel.machines import metrics_on_machines
from dualaxis.simulation.metrics import axis_step_metrics, response_metrics
from dualaxis.tuning.fitness import Specification
from dualaxis.tuning.problem import TuningProblem
from dualaxis.tuning.request import TuneRequest

# Stiff hand-set gains (examples/xy-pid-stiff.toml) on both axes.
STIFF = np.array([[8000.0, 1e5, 200.0, 8000.0, 1e5, 200.0]])


@pytest.fixture(scope="module")
def small_step():
    """A 50 um step at 15 deg on the quantised (1 um encoder), rubbing paper-xy-rigid:
    Y's target is 12.9 um, 2 % of it 0.26 um, a quarter of one encoder count."""
    return TuningProblem.paper(
        15.0, "none", platform="paper-xy-rigid", amplitude=50e-6, duration=3.0
    )


def test_realistic_band_is_five_counts_and_paper_keeps_two_percent():
    enc = get_platform("paper-xy-rigid").drive_x.encoder_resolution
    spec = TuningProblem.paper(15.0, "none", platform="paper-xy-rigid").fitness.spec
    assert spec.settling_band == pytest.approx(5 * enc)
    # the band of an axis is max(2 % of its target, 5 counts)
    # (None where 2 % wins: the metrics' own 2 %, the same bits)
    assert spec.band((1e-3, 50e-6)) == (None, pytest.approx(5e-6))
    assert spec.band((-0.1e-3, 0.0)) == (pytest.approx(5e-6), pytest.approx(5e-6))
    for name in ("paper-xy-ideal", "watch-polisher", "watch-polisher-ideal"):
        ideal = TuningProblem.paper(15.0, "none", platform=name).fitness.spec
        assert ideal.settling_band is None and ideal.band((1.0, 0.3)) is None
    assert TuneRequest(compensator="none").problem().fitness.spec.settling_band == pytest.approx(
        5e-6
    )
    with pytest.raises(DesignError, match="settling_band"):
        Specification(settling_band=-1e-6)


def test_kernel_equals_numpy_and_the_definition_with_the_band(small_step):
    p = small_step
    band = p.fitness.spec.band(p.scenario.targets)
    assert band == pytest.approx((5e-6, 5e-6))
    mk = simulate_metrics(p.system, STIFF, p.scenario, band=band)
    mn = simulate_metrics(p.system, STIFF, p.scenario, band=band, engine="numpy")
    res = simulate(p.system, STIFF, p.scenario, engine="numpy")
    batched = metrics_on_machines([p.system, p.system], STIFF, p.scenario, band=band)
    assert np.array_equal(batched[1].y.settling_time, mk.y.settling_time)
    for ax, tgt, y in (
        ("x", p.scenario.targets[0], res.x[0]),
        ("y", p.scenario.targets[1], res.y[0]),
    ):
        ts_k = float(getattr(mk, ax).settling_time[0])
        ts_n = float(getattr(mn, ax).settling_time[0])
        assert ts_k == pytest.approx(ts_n, rel=1e-12, abs=1e-12)
        # the definition: the last exit from |y - target| < band lies between the last
        # sample outside and the next one, and the axis stays inside afterwards
        outside = np.flatnonzero(~(np.abs(y - tgt) < 5e-6))
        last = int(outside[-1])
        assert last < y.size - 1
        assert res.t[last] <= ts_n <= res.t[last + 1]
        assert np.all(np.abs(y[last + 1 :] - tgt) < 5e-6)
        assert ts_n < p.fitness.spec.settling_time


def test_two_percent_of_a_small_step_lies_in_the_quantisation(small_step):
    """Y dithers by counts around a 12.9 um target: inside 2 % (0.26 um) it never stays,
    inside 5 counts it does."""
    p = small_step
    old = simulate_metrics(p.system, STIFF, p.scenario)
    new = simulate_metrics(
        p.system, STIFF, p.scenario, band=p.fitness.spec.band(p.scenario.targets)
    )
    assert math.isinf(float(old.y.settling_time[0]))
    assert math.isfinite(float(new.y.settling_time[0]))
    assert not p.fitness.spec.verdicts(old, p.scenario.amplitude)["y"]["settling_time"][0]
    assert p.fitness.spec.verdicts(new, p.scenario.amplitude)["y"]["settling_time"][0]
    # the tuner scores the candidate with the specification's band
    ev = p.evaluate(STIFF)
    assert float(ev.metrics.y.settling_time[0]) == float(new.y.settling_time[0])
    assert ev.verdicts["y"]["settling_time"][0]


def test_numpy_band_arguments():
    t = np.linspace(0.0, 1.0, 101)
    y = 1.0 - np.exp(-t / 0.1)
    # band 0.05 m on a 1 m target: the 5 % settling time, t = -0.1 ln 0.05
    m = axis_step_metrics(t, y, 1.0, band=0.05)
    assert float(m.settling_time[0]) == pytest.approx(-0.1 * math.log(0.05), rel=1e-3)
    # a band wider than the step: settled from the start
    assert float(axis_step_metrics(t, y, 1.0, band=2.0).settling_time[0]) == 0.0
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(DesignError, match="settling band"):
            axis_step_metrics(t, y, 1.0, band=bad)

    class R:
        pass

    r = R()
    r.t, r.x, r.y, r.contour_error = t, y[None], y[None], np.zeros((1, t.size))
    with pytest.raises(DesignError, match="settling band"):
        response_metrics(r, (1.0, 1.0), band=(0.1, 0.1, 0.1))


def _design(spec: dict) -> dict:
    return {
        "platform": "paper-xy",
        "controller": {a: {"kp": 8000.0, "ki": 1e5, "kd": 200.0} for a in "xy"},
        "spec": spec,
    }


def test_design_file_settling_band_counts(tmp_path):
    d = parse_design(_design({"settling_band_counts": 8}))
    assert parse_design(design_to_dict(d)).settling_band_counts == 8
    assert TuneRequest(design=d).problem().fitness.spec.settling_band == pytest.approx(8e-6)
    for bad in (-1, 0, "5 um", float("nan")):
        with pytest.raises(DesignError, match="settling_band_counts"):
            parse_design(_design({"settling_band_counts": bad}))
    path = tmp_path / "bad.toml"
    path.write_text(
        'platform = "paper-xy"\n[controller.x]\nkp = 8000.0\nki = 1e5\nkd = 200.0\n'
        "[controller.y]\nkp = 8000.0\nki = 1e5\nkd = 200.0\n[spec]\nsettling_band_counts = -3\n"
    )
    out = CliRunner().invoke(app, ["evaluate", str(path)])
    assert out.exit_code == 2
    assert "settling_band_counts" in out.output and "Traceback" not in out.output
