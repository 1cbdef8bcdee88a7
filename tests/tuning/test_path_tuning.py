"""Tuning on contour tests: the objective's runs, cost and fitness, the problem's fitness
against an independent computation from stored series, and ``dualaxis tune --test``."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from dualaxis.cli import app
from dualaxis.core.errors import DesignError
from dualaxis.io.design import load_design
from dualaxis.simulation import simulate_compiled
from dualaxis.simulation.metrics import PathContour
from dualaxis.tuning import ContourObjective, TuningProblem
from dualaxis.tuning.contour_objective import step_violation
from dualaxis.tuning.fitness import Specification

FEED = 2.0 / 60.0  # m/s
GAINS = np.array([[900.0, 400.0, 12.0, 800.0, 600.0, 10.0], [500.0, 200.0, 6.0, 500.0, 300.0, 5.0]])


def _pc(v):
    v = np.asarray(v, float)
    z = np.zeros_like(v)
    return PathContour(v, z, -v, v, v, v, np.zeros(v.shape, bool))


def test_runs_of_the_tests():
    obj = ContourObjective.from_tests(["circle", "corner"], feed=FEED, radius=0.01)
    assert [r.label for r in obj.runs] == ["circle-cw", "circle-ccw", "corner"]
    cw = obj.runs[0]
    w = cw.window(1e-3)
    s = cw.scenario.arc_length(1e-3)
    ((s0, s1),) = cw.scenario.path.span("circle")
    np.testing.assert_array_equal(w > 0, (s >= s0) & (s < s1))  # over-runs left out
    assert np.all(obj.runs[2].window(1e-3) == 1.0)  # the corner: the whole run
    assert obj.settings["circle"]["radius_m"] == 0.01
    assert obj.settings["corner"]["feed_m_per_min"] == pytest.approx(2.0)
    # The certificate covers every heading of the circle.
    th = obj.angles(1e-3)
    assert th.min() < 0.01 and th.max() > 2 * np.pi - 0.01
    for bad, msg in (
        ({"figure": "p95"}, "figure"),
        ({"aggregate": "mean"}, "aggregate"),
        ({"scale": 0.0}, "scale"),
    ):
        with pytest.raises(DesignError, match=msg):
            ContourObjective.from_tests(["corner"], feed=FEED, **bad)
    with pytest.raises(DesignError, match="tuning test"):
        ContourObjective.from_tests(["gcode"], feed=FEED)


def test_cost_and_fitness_closed_forms():
    obj = ContourObjective.from_tests(["circle"], feed=FEED, radius=0.01, scale=1e-6)
    figs = {"circle-cw": _pc([3e-6, 1e-6]), "circle-ccw": _pc([2e-6, 4e-6])}
    np.testing.assert_allclose(obj.cost(figs), [3.0, 4.0])
    summed = ContourObjective(obj.runs, aggregate="sum", scale=1e-6)
    np.testing.assert_allclose(summed.cost(figs), [5.0, 5.0])
    rng = ContourObjective(obj.runs, figure="range", scale=1e-6)
    np.testing.assert_allclose(rng.cost(figs), [6.0, 8.0])  # max - min = 2 v
    figs["circle-cw"] = _pc([np.nan, 1e-6])
    j = obj.cost(figs)
    assert np.isnan(j[0]) and j[1] == pytest.approx(4.0)
    np.testing.assert_allclose(obj.fitness(np.array([0.0, 4.0, np.nan])), [1.0, 0.2, 0.0])
    # With a constraint every feasible candidate ranks above every infeasible one.
    f = obj.fitness(np.array([100.0, 0.0, 0.0]), np.array([0.0, 0.01, 5.0]))
    assert f[0] > 0.5 > f[1] > f[2] > 0


def test_step_violation_is_zero_exactly_when_the_specification_is_met():
    from dualaxis.machine.platforms import get_platform

    prob = TuningProblem.paper(15.0, "none", platform="paper-xy")
    m = prob.evaluate(GAINS).metrics
    spec = Specification()
    v = step_violation(m, spec, prob.scenario.amplitude, prob.scenario.duration)
    met = spec.verdicts(m, prob.scenario.amplitude)
    both = met["x"]["met"] & met["y"]["met"]
    np.testing.assert_array_equal(v == 0.0, both)
    assert get_platform("paper-xy").step == prob.scenario.amplitude


@pytest.fixture(scope="module")
def problem():
    base = TuningProblem.paper(15.0, "none", platform="paper-xy")
    obj = ContourObjective.from_tests(["circle"], feed=FEED, radius=0.01, overrun_deg=45.0)
    return TuningProblem(base.system, base.scenario, base.bounds, base.fitness, objective=obj)


def test_problem_fitness_against_stored_series(problem):
    """O = 1 / (1 + J) with J the worst run's max |d| / 10 um, d computed here from the
    kernel's time series (not the path stage) with Path.signed_distance."""
    obj = problem.objective
    worst = np.zeros(GAINS.shape[0])
    for run in obj.runs:
        res = simulate_compiled(problem.system, GAINS, run.scenario)
        d = run.scenario.path.signed_distance(res.x, res.y)
        w = run.window(problem.system.sample_time) > 0
        worst = np.maximum(worst, np.max(np.abs(d[:, w]), axis=1))
    ev = problem.evaluate(GAINS)
    # The path stage is exact to its 1 nm chords: 1e-4 units of J at a 10 um scale.
    np.testing.assert_allclose(ev.indices["J"], worst / 1e-5, rtol=0, atol=1e-4)
    np.testing.assert_allclose(ev.fitness, 1.0 / (1.0 + ev.indices["J"]), rtol=1e-15)
    np.testing.assert_array_equal(problem(GAINS), ev.fitness)
    assert set(ev.path) == {"circle-cw", "circle-ccw"}
    assert ev.certificate is not None  # certified over every heading of the circle
    # An unstable candidate scores 0.
    bad = GAINS[:1].copy()
    bad[0, 2] = 0.0
    bad[0, 0] = 1e7
    assert problem(bad)[0] == 0.0


def test_the_step_problem_is_unchanged_by_the_objective_field():
    prob = TuningProblem.paper(15.0, "pid", platform="paper-xy")
    from dualaxis.tuning.fitness import evaluate_fitness

    x = np.hstack([GAINS, np.full((2, prob.system.compensator.n_params), 1e-3)])
    direct = evaluate_fitness(prob.system, x, prob.scenario, prob.fitness)
    np.testing.assert_array_equal(prob.evaluate(x).fitness, direct.fitness)
    assert prob.evaluate(x).path is None
    assert prob.angles == prob.scenario.theta


def test_tune_on_a_circle_records_what_it_was_tuned_on(tmp_path):
    out = tmp_path / "run"
    args = [
        "tune", "--test", "circle", "--radius", "10mm", "--feed", "2m/min", "--overrun", "45",
        "--compensator", "none", "--evaluations", "24", "--popsize", "8", "--seed", "1",
        "--out", str(out), "--json",
    ]  # fmt: skip
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    on = res["tuned_on"]
    assert on["tests"] == ["circle"] and on["figure"] == "max_abs" and on["aggregate"] == "worst"
    assert on["settings"]["circle"]["radius_m"] == pytest.approx(0.01)
    assert on["settings"]["circle"]["feed_m_per_min"] == pytest.approx(2.0)
    assert res["conditions"]["tuned_on_tests"]["circle"]["radius_m"] == pytest.approx(0.01)
    cw = on["result"]["circle-cw"]["max_abs_m"]
    ccw = on["result"]["circle-ccw"]["max_abs_m"]
    assert on["result"]["J"] == pytest.approx(max(cw, ccw) / 1e-5, rel=1e-9)
    assert res["fitness"]["O_bar"] == pytest.approx(1.0 / (1.0 + on["result"]["J"]), rel=1e-9)
    toml = tomllib.loads((out / "design.toml").read_text())
    assert toml["tuned_on"]["settings"]["circle"]["radius_m"] == pytest.approx(0.01)
    d = load_design(out / "design.toml")  # the record reads back
    assert d.tuned_on is not None and d.tuned_on["result"]["J"] == pytest.approx(on["result"]["J"])
    assert "tuned on: circle R 10 mm at 2 m/min" in " ".join(r.stderr.split())
    # The test itself is the design's scenario: contour and evaluate run it again.
    sc = toml["scenario"]
    assert sc["kind"] == "path" and sc["test"] == "circle" and sc["radius"] == pytest.approx(0.01)
    assert sc["feed"] == pytest.approx(2 / 60) and sc["overrun_deg"] == 45.0
    assert d.scenario.settings["scenario_table"] == sc


@pytest.mark.parametrize("step_constraints", [False, True])
def test_a_contour_tune_reports_the_test_it_was_tuned_on(tmp_path, step_constraints):
    """Issue 20.4: the polar plot of the circle (baseline and tuned design), a verdict led
    by the test, a comparison titled by it; the step's figures and specification only
    with --step-constraints."""
    out = tmp_path / "run"
    args = [
        "tune", "--test", "circle", "--radius", "10mm", "--feed", "2m/min", "--overrun", "45",
        "--compensator", "pid", "--baseline", "--evaluations", "16", "--popsize", "8",
        "--out", str(out), *(["--step-constraints"] if step_constraints else []),
    ]  # fmt: skip
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    text = " ".join(r.output.split())
    assert (out / "circle_polar.png").stat().st_size > 10_000
    assert (out / "step_x.png").exists() == step_constraints
    assert (out / "contour_error.png").exists() == step_constraints
    files = json.loads((out / "result.json").read_text())["files"]
    assert "circle_polar.png" in files and ("step_x.png" in files) == step_constraints
    assert f"wrote {out}/design.toml, result.json, circle_polar.png" in text
    verdict = text[text.index("verdict (pid):") :]
    assert verdict.split("note ")[1].startswith("tuned on: circle R 10 mm at 2 m/min")
    assert ("specification" in verdict) == step_constraints
    assert "1 mm step" not in verdict  # the step is at most a constraint
    title = "same circle test and step constraints" if step_constraints else "same circle test,"
    assert f"Tuned designs compared ({title}" in text
    assert ("X rise time" in text) == step_constraints


def test_tune_refuses_bad_contour_options(tmp_path):
    for extra, msg in (
        (["--test", "circle", "--feed", "-1"], "--feed"),
        (["--test", "helix"], "tuning test"),
        (["--test", "circle", "--figure", "p95"], "figure"),
        (["--step-constraints"], "--test"),
        (["--kv-max", "67"], "--test"),
        (["--test", "circle", "--kv-max", "fast"], "--kv-max"),
    ):
        r = CliRunner().invoke(app, ["tune", *extra, "--out", str(tmp_path / "x")])
        assert r.exit_code == 2, r.output
        assert msg in r.stderr.strip().splitlines()[-1]


def test_contour_bounds_closed_forms():
    import math

    from dualaxis.tuning import contour_bounds, default_bounds

    # the closed forms are the rigid plant's (the bounds read the plant the design has)
    prob = TuningProblem.paper(15.0, "pid", platform="paper-xy-rigid")
    w = 2 * math.pi / (20 * 1e-3)  # the fastest loop 1 kHz supports
    b = contour_bounds(prob.system)
    for i, (k, a) in ((0, (0.1712, 13.82)), (3, (0.26615, 12.571))):
        kp_max = w * math.hypot(w, a) / k  # 1 / |K / (jw (jw + a))|
        assert b.upper[i] == pytest.approx(kp_max, rel=1e-12)
        assert b.upper[i + 2] == pytest.approx(kp_max / w, rel=1e-12)
    base = default_bounds(prob.system)
    np.testing.assert_array_equal(b.lower[:6], base.lower[:6])  # Ti and kp floors kept
    factor = b.upper[0] / 1e3
    np.testing.assert_allclose(b.upper[6:], base.upper[6:] * factor, rtol=1e-12)
    capped = contour_bounds(prob.system, kv_max=67.0)
    assert capped.upper[0] == pytest.approx(67.0 * 13.82 / 0.1712, rel=1e-12)  # Kv = kp K/a
    assert capped.upper[3] == pytest.approx(67.0 * 12.571 / 0.26615, rel=1e-12)
    np.testing.assert_array_equal(capped.upper[6:], b.upper[6:])  # the certificate binds
    with pytest.raises(DesignError, match="floor"):
        contour_bounds(prob.system, kv_max=1.0)
    ideal = TuningProblem.paper(15.0, "neural")  # idealised: the paper's box as it is
    np.testing.assert_array_equal(
        contour_bounds(ideal.system).upper, default_bounds(ideal.system).upper
    )


def test_an_objective_from_a_design_files_path_test(tmp_path):
    from dualaxis.contour_tests.plans import plan_test

    table = {"kind": "path", "test": "circle", "radius": 0.01, "feed": 0.02, "overrun_deg": 45.0}
    obj = ContourObjective.from_table(table)
    assert [r.label for r in obj.runs] == ["circle-cw", "circle-ccw"]
    ref = plan_test("circle", feed=0.02, accel=0.5, radius=0.01, overrun_deg=45.0)
    # The same runs as the test planned from its options: same durations and paths.
    for r, sc in zip(obj.runs, ref.runs.values(), strict=True):
        assert r.scenario.duration == sc.duration
        assert r.scenario.path.length == sc.path.length
    assert obj.tables[0]["test"] == "circle" and obj.tables[0]["radius"] == 0.01
    prog = tmp_path / "sq.nc"
    prog.write_text("G1 X5 F600\nY5\nX0\nY0\n")
    g = ContourObjective.from_table({"kind": "gcode", "file": str(prog)})
    assert [r.label for r in g.runs] == ["gcode"] and g.runs[0].tags is None


def test_tune_without_test_takes_the_design_files_own_path_test(tmp_path):
    """A design naming its test ([scenario] kind = "path") is tuned on it without --test:
    the same objective as --test with the same options, recorded in the tuned design."""
    from dualaxis.tuning.request import ContourRequest, TuneRequest

    f = tmp_path / "circ.toml"
    f.write_text(
        'platform = "paper-xy"\n'
        '[controller.x]\nkp = 8000.0\nki = 1e5\nkd = 200.0\nform = "parallel"\n'
        '[controller.y]\nkp = 8000.0\nki = 1e5\nkd = 200.0\nform = "parallel"\n'
        '[scenario]\nkind = "path"\ntest = "circle"\nfeed = "2m/min"\nradius = "20mm"\n'
    )
    design = load_design(f)
    own = TuneRequest(design=design, compensator="none").problem().objective
    asked = (
        TuneRequest(
            design=design,
            compensator="none",
            contour=ContourRequest(tests=("circle",), feed="2m/min", radius="20mm"),
        )
        .problem()
        .objective
    )
    assert own is not None and asked is not None
    assert (
        [r.label for r in own.runs] == [r.label for r in asked.runs] == ["circle-cw", "circle-ccw"]
    )
    assert own.settings == asked.settings
    r = CliRunner().invoke(app, ["tune", str(f), "--compensator", "none", "--evaluations", "30",
                                 "--out", str(tmp_path / "t")])  # fmt: skip
    assert r.exit_code == 0, r.output
    tuned = tomllib.loads((tmp_path / "t" / "design.toml").read_text())
    assert tuned["scenario"]["kind"] == "path" and tuned["scenario"]["radius"] == 0.02
    assert "tuned on: circle R 20 mm at 2 m/min" in " ".join(r.stdout.split())
