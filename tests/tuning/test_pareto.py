"""The Pareto objectives against independent measurements (the ISO circle analysis and
the drive effort of ``contour_test``, the step's metrics from its time series, each
sampled machine on its own), batch independence, seeded fronts, the hypervolume's
closed form, and the command's files and refusals."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dualaxis.cli import app
from dualaxis.contour_tests.run import contour_test
from dualaxis.io.design import load_design
from dualaxis.simulation import simulate
from dualaxis.simulation.metrics import response_metrics
from dualaxis.tuning.robust import percentile

pytest.importorskip(
    "pymoo", reason="pymoo is the optional extra dualaxis[pareto]; its tests need it installed"
)

from dualaxis.tuning.pareto import CAP, hypervolume, nondominated
from dualaxis.tuning.pareto_request import ParetoRequest

ROOT = Path(__file__).resolve().parents[2]
SMALL = {"radius": "10mm", "samples": 3, "pop_size": 8, "generations": 2}


@pytest.fixture(scope="module")
def request_():
    stiff = load_design(ROOT / "examples" / "xy-pid-stiff.toml")
    return ParetoRequest(design=stiff, objectives="contour,settling,peak_command,p90", **SMALL)


def _max_f(summary: dict) -> float:
    return max(abs(summary["radial_error_F_max_m"]), abs(summary["radial_error_F_min_m"]))


def test_objectives_match_independent_measurements(request_):
    ev = request_.evaluator()
    stiff = request_.design
    x = np.vstack([stiff.params, stiff.params * np.r_[0.5, 1, 1, 0.5, 1, 1]])
    f, g = ev(x)
    for i, row in enumerate(x):
        d = stiff.with_params(row)
        circ = contour_test(d, "circle", radius=0.01)
        assert f[i, 0] == pytest.approx(_max_f(circ.summary()), rel=2e-3)
        peak = max(b[a]["u_peak"] for b in circ.effort.values() for a in "xy")
        assert f[i, 2] == pytest.approx(peak, rel=1e-9)
        sc = ev.problem.scenario
        m = response_metrics(simulate(d.system, d.params_2d, sc), sc.targets)
        settle = max(float(a.settling_time[0]) for a in (m.x, m.y) if a.commanded[0])
        assert f[i, 1] == pytest.approx(min(settle, CAP["settling"]), rel=1e-6)
        drawn = ev.uncertainty.sample(d.system, ev.samples, ev.sample_seed)
        per = [
            _max_f(contour_test(replace(d, system=s), "circle", radius=0.01).summary())
            for s in drawn.systems
        ]
        assert f[i, 3] == pytest.approx(float(percentile(np.array(per), 90.0)), rel=2e-3)
    assert np.all(g == 0.0)  # stable, no compensator to certify
    alone, _ = ev(x[1:])
    assert np.array_equal(alone[0], f[1])  # a candidate's figures ignore its batch


def test_front_is_feasible_nondominated_and_seeded(request_):
    a, _ = request_.run()
    b, _ = request_.run()
    assert np.array_equal(a.values, b.values) and np.array_equal(a.params, b.params)
    assert np.all(nondominated(a.values))
    c, _ = replace(request_, seed=5).run()
    assert not np.array_equal(a.params, c.params)


def test_hypervolume_closed_form():
    pts = np.array([[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]])
    # strips x in [1,2], [2,3], [3,4] under y = 4: heights 1, 2, 3
    assert hypervolume(pts, np.array([4.0, 4.0]), np.ones(2)) == pytest.approx(6.0)
    assert hypervolume(pts, np.array([4.0, 4.0]), np.array([2.0, 1.0])) == pytest.approx(3.0)
    assert hypervolume(pts[:0], np.array([4.0, 4.0]), np.ones(2)) == 0.0
    assert list(nondominated(np.array([[1, 1], [2, 2], [0, 3]]))) == [True, False, True]


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_cli_pick_writes_a_design_that_reloads(tmp_path):
    out = tmp_path / "p"
    small = ("--radius", "10mm", "--pop-size", "8", "--generations", "2")
    r = run("pareto", "--objectives", "contour,peak_command", *small, "--pick", "0", "--out", out)
    assert r.exit_code == 0, r.output
    for f in ("front.csv", "front.json", "front.png", "design.toml"):
        assert (out / f).is_file()
    d = load_design(out / "design.toml")
    front = (out / "front.csv").read_text().splitlines()
    contour = float(front[1].split(",")[1])
    assert _max_f(contour_test(d, "circle", radius=0.01).summary()) == pytest.approx(
        contour, rel=2e-3
    )


@pytest.mark.parametrize(
    "args,words",
    [
        (("--objectives", "contour,blob"), "unknown objective"),
        (("--objectives", "contour"), "at least two"),
        (("--constraints", "spec,spec"), "twice"),
        (("--algorithm", "moead"), "--algorithm"),
        (("--pop-size", "1"), "--pop-size"),
        (("--test", "gcode"), "--test"),
        (("--pick", "-1"), "--pick"),
    ],
)
def test_bad_input_one_line(args, words, tmp_path):
    r = run("pareto", *args, "--generations", "2", "--out", tmp_path / "o")
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], r.output
    assert not (tmp_path / "o").exists()


def test_without_pymoo_one_line(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pymoo", None)  # import pymoo raises ImportError
    r = run("pareto", "--out", tmp_path / "o")
    assert r.exit_code == 2 and "pip install 'dualaxis[pareto]'" in r.output


def test_a_margin_limit_holds_on_every_point():
    from dualaxis.stability.margins import axis_margins

    req = ParetoRequest(objectives="contour,peak_command", margins={"max_ms": 1.8}, **SMALL)
    front, ev = req.run()
    assert "margins" in front.constraints
    m = axis_margins(ev.problem.system, front.params)
    assert np.all(m.x.ms <= 1.8) and np.all(m.y.ms <= 1.8)


def test_under_a_proof_certificate_every_front_point_is_proven(monkeypatch):
    """``lmi`` screens the search by the frozen verdict and proves the front: each point
    left passes the common-Lyapunov LMI on its own; a proof that always fails leaves no
    front and one clear error."""
    import dualaxis.tuning.pareto as mod
    from dualaxis.core.errors import DesignError
    from dualaxis.stability import certify
    from dualaxis.tuning.request import FitnessRequest

    fit = FitnessRequest(False, "1.2", "2.0", 5.0, 1e-3, "lmi")
    req = ParetoRequest(platform="paper-xy-rigid", compensator="pid",
                        objectives="contour,peak_command", fitness=fit,
                        **{**SMALL, "pop_size": 4})  # fmt: skip
    front, ev = req.run()
    assert front.params.shape[0] >= 1
    cert = certify(ev.problem.system, front.params, ev.problem.angles, margins=False, lmi=True)
    assert np.all(cert.lmi_certified)
    assert front.settings["refused_by_proof"] >= 0
    monkeypatch.setattr(mod, "prove", lambda *a, **k: False)
    with pytest.raises(DesignError, match="no point of the front passes the lmi"):
        req.run()
