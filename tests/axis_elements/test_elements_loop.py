"""Axis elements through the whole package: design files (round trip, refusals), the
numpy reference against the compiled kernel (1e-9) with every element on (the
disturbance observer too) and Koren's
CCC, the path stage with elements, the certificate's notes, a short tune."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

import dualaxis as da
from dualaxis.axis_elements import ZPETC, Feedforward, FrictionFeedforward, ReversalPulse
from dualaxis.cli.app import app
from dualaxis.core.errors import DesignError
from dualaxis.references.paths import PathScenario, TrapezoidalProfile, standard
from dualaxis.simulation.kernel import metrics_compiled, simulate_compiled

DESIGN = """
platform = "paper-xy"
sample_time = 1e-3
[controller.x]
kp = 5000.0
ki = 50000.0
kd = 60.0
[controller.y]
kp = 3000.0
ki = 30000.0
kd = 40.0
[compensator]
kind = "pid"
kp = 800.0
ki = 0.0
kd = 0.0
[[axis_element]]
kind = "feedforward"
ff1_x = 80.0
ff1_y = 47.0
ff2_x = 5.8
ff2_y = 3.7
preview = 1
[[axis_element]]
kind = "model-inverse"
gain_x = 0.1
gain_y = 0.2
[[axis_element]]
kind = "friction-feedforward"
fraction_x = 0.9
fraction_y = 0.8
smoothing_velocity = "0.2 mm/s"
preview = 1
[[axis_element]]
kind = "friction-model-feedforward"
fraction_x = 0.3
fraction_y = 0.2
substeps = 4
[[axis_element]]
kind = "reversal-pulse"
amplitude_x = 0.2
amplitude_y = 0.1
duration = "5 ms"
lead = "2 ms"
[[axis_element]]
kind = "disturbance-observer"
order = 3
bandwidth_x = 20.0
bandwidth_y = 30.0
gain_x = 0.7
gain_y = 0.6
[[axis_element]]
kind = "zpetc"
"""


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    path = tmp_path_factory.mktemp("el") / "design.toml"
    path.write_text(DESIGN)
    return da.load_design(path)


def test_design_file_round_trip(design, tmp_path):
    els = design.system.elements
    assert [type(e) for e in els][:1] == [Feedforward] and isinstance(els[-1], ZPETC)
    assert isinstance(els[2], FrictionFeedforward) and els[2].smoothing_velocity == 2e-4
    names = design.system.param_names
    assert names[8:12] == ("e0_ff1_x", "e0_ff1_y", "e0_ff2_x", "e0_ff2_y")
    i = names.index("e4_duration")
    assert design.params[i] == 5e-3 and design.params[i + 1] == 2e-3
    da.save_design(design, tmp_path / "again.toml")
    again = da.load_design(tmp_path / "again.toml")
    assert again.system.elements == els
    np.testing.assert_array_equal(again.params, design.params)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (('kind = "zpetc"', 'kind = "zpetd"'), "zpetd"),
        (
            (
                'preview = 1\n[[axis_element]]\nkind = "model',
                'previeww = 1\n[[axis_element]]\nkind = "model',
            ),
            "previeww",
        ),
        (('duration = "5 ms"', "duration = -1.0"), "duration"),
        (
            (
                'preview = 1\n[[axis_element]]\nkind = "model',
                'preview = 1.5\n[[axis_element]]\nkind = "model',
            ),
            "preview",
        ),
        (('lead = "2 ms"', "lead = nan"), "lead"),
        (("order = 3", "order = 4"), "order must be 2 or 3"),
        (("gain_y = 0.6", "gain_y = 1.6"), "within 0..1"),
    ],
)
def test_bad_elements_are_refused(tmp_path, edit, match):
    path = tmp_path / "bad.toml"
    path.write_text(DESIGN.replace(*edit))
    with pytest.raises(DesignError, match=match):
        da.load_design(path)


def test_axis_element_must_be_tables(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(DESIGN.split("[[axis_element]]")[0] + "axis_element = 3\n")
    with pytest.raises(DesignError, match="axis_element"):
        da.load_design(path)


@pytest.fixture(scope="module")
def runs(design):
    prof = TrapezoidalProfile(2.0 / 60.0, 0.5)
    sc = PathScenario(standard.circle(0.005, overrun_deg=30.0), prof, dwell_after=0.05)
    rng = np.random.default_rng(5)
    pop = np.tile(design.params, (5, 1)) * rng.uniform(0.7, 1.3, (5, design.params.size))
    ref = da.simulate(design.system, pop, sc, engine="numpy")
    got = simulate_compiled(design.system, pop, sc)
    return sc, pop, ref, got


def test_reference_and_kernel_agree_with_every_element(runs):
    _sc, _pop, ref, got = runs
    for name in ("x", "y", "contour_error", "u_x", "u_y", "d"):
        a, b = getattr(got, name), getattr(ref, name)
        scale = np.max(np.abs(b), axis=1, keepdims=True) + 1e-300
        assert np.max(np.abs(a - b) / scale) < 1e-9, name
    # the elements act: the commands differ from the loop without them
    assert np.max(np.abs(ref.u_x)) > 0.5


def test_path_stage_with_elements(design, runs):
    sc, pop, ref, _got = runs
    m = metrics_compiled(design.system, pop, sc, path=sc.path)
    d = np.array([sc.path.signed_distance(x, y) for x, y in zip(ref.x, ref.y, strict=True)])
    np.testing.assert_allclose(m.path.max_abs, np.max(np.abs(d), axis=1), rtol=0, atol=2e-9)


def test_every_element_states_its_place_for_the_certificate(tmp_path, monkeypatch):
    import math

    from dualaxis.stability import as_simulated
    from dualaxis.stability.lmi import LMIResult

    # The notes are printed whatever the LMI says; its solve over every heading for this
    # 20-state loop (25 s) is tested elsewhere (tests/stability), so it is skipped here.
    skipped = LMIResult(False, "not certified (solver: skipped)", *([math.nan] * 4))
    monkeypatch.setattr(as_simulated, "common_lyapunov_adaptive", lambda *a, **k: skipped)
    path = tmp_path / "d.toml"
    path.write_text(DESIGN)
    out = CliRunner().invoke(app, ["certify", str(path)])
    assert out.exit_code in (0, 1), out.output
    kinds = ("feedforward", "model-inverse", "friction-feedforward", "friction-model-feedforward")
    for kind in (*kinds, "reversal-pulse"):
        assert f"axis element {kind}: added to the commands" in out.output
    assert "axis element zpetc: a prefilter" in out.output
    assert "axis element disturbance-observer: inside the loop" in out.output


def test_a_short_tune_moves_the_element_parameters(design):
    system = design.system
    bounds = da.default_bounds(system)
    assert bounds.dim == system.n_params == 6 + 2 + 4 + 2 + 2 + 2 + 4 + 4
    problem = da.TuningProblem(
        system=system, scenario=da.StepScenario(30.0, 1e-3, 0.3), bounds=bounds
    )
    result = da.tune(problem, optimizer="ep", seed=4, generations=2, n_parents=8, n_offspring=2)
    p = result.params
    assert np.all(p >= bounds.lower) and np.all(p <= bounds.upper)
    assert np.isfinite(result.fitness) and result.fitness > 0
    assert isinstance(result.design.system.elements[4], ReversalPulse)


@pytest.mark.parametrize("name", ["ff-friction-koren", "ff-friction-neural"])
def test_the_combination_examples_load_and_round_trip(name, tmp_path):
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / f"{name}.toml"
    d = da.load_design(path)
    assert [e.kind for e in d.system.elements] == ["feedforward", "friction-feedforward"]
    assert d.system.compensator.kind == name.split("-")[-1].replace("koren", "pid")
    da.save_design(d, tmp_path / "again.toml")
    again = da.load_design(tmp_path / "again.toml")
    assert again.system == d.system
    np.testing.assert_array_equal(again.params, d.params)


def test_machines_in_one_call_equal_each_machine_alone_with_elements(design):
    """B candidates on M sampled machines in one kernel call, with every axis element:
    each machine's metrics are the bits of its own single-machine run, and the elements
    of a sampled machine keep the nominal model (the controller's knowledge)."""
    from dualaxis.machine.uncertainty import preset_uncertainty
    from dualaxis.simulation.kernel.machines import metrics_on_machines

    u = preset_uncertainty("paper-xy")
    drawn = u.sample(design.system, 3, 11)
    machines = [design.system, *drawn.systems]
    nominal = design.system.element_context()
    for s in drawn.systems:
        ctx = s.element_context()
        assert ctx.plants == nominal.plants and ctx.frictions == nominal.frictions
        assert ctx.plants != (s.plant_x, s.plant_y)  # the machine itself differs
    rng = np.random.default_rng(2)
    pop = np.tile(design.params, (3, 1)) * rng.uniform(0.9, 1.1, (3, design.params.size))
    together = metrics_on_machines(machines, pop, design.scenario)
    for s, met in zip(machines, together, strict=True):
        alone = da.simulate_metrics(s, pop, design.scenario)
        np.testing.assert_array_equal(met.contour["max"], alone.contour["max"])
        np.testing.assert_array_equal(met.x.steady_state_error, alone.x.steady_state_error)


def test_the_observer_example_loads_round_trips_and_rejects_a_load(tmp_path):
    """examples/ff-friction-dob-koren.toml: feedforward, friction feedforward and the
    disturbance observer beside Koren's CCC; the observer (inside the loop, so it gets a
    linear model for the certificate; half of its estimate subtracted) cuts the
    deviation a load step causes by a quarter or more against the same design without
    it (numpy reference, the realistic table; measured 0.60)."""
    from pathlib import Path

    from dualaxis.elements.loads import Load

    path = Path(__file__).resolve().parents[2] / "examples" / "ff-friction-dob-koren.toml"
    d = da.load_design(path)
    kinds = [e.kind for e in d.system.elements]
    assert kinds == ["feedforward", "friction-feedforward", "disturbance-observer"]
    assert d.system.compensator.kind == "pid"
    da.save_design(d, tmp_path / "again.toml")
    again = da.load_design(tmp_path / "again.toml")
    assert again.system == d.system
    np.testing.assert_array_equal(again.params, d.params)
    parts = d.system.elements[2].loop_parts(d.params[-4:], d.system.element_context())
    assert [p.axis for p in parts] == [0, 1]
    quiet = da.StepScenario(15.0, 1e-3, 0.8)
    loaded = da.StepScenario(15.0, 1e-3, 0.8, load_x=Load.step(1.0, 0.4))
    without = d.system.with_elements(d.system.elements[:2])
    peaks = []
    for system, params in ((d.system, d.params), (without, d.params[:-4])):
        a = da.simulate(system, params, loaded, engine="numpy")
        b = da.simulate(system, params, quiet, engine="numpy")
        peaks.append(np.max(np.abs(a.x[0] - b.x[0])))
    assert peaks[0] < 0.75 * peaks[1], peaks


def test_a_reused_layout_gives_the_bits_of_a_fresh_one(design, runs):
    """The kernel's arguments with axis elements are laid out once per system and scenario
    (and a population's rows kept): later populations, and one run again after another,
    give the bits of a layout packed from scratch."""
    from dualaxis.simulation import kernel
    from dualaxis.simulation.kernel import element_pack

    sc, pop, _ref, _got = runs
    step = da.StepScenario(15.0, 1e-3, 0.2)
    others = pop[::-1] * 1.01
    for scenario in (sc, step):
        kernel._PACKED.clear()
        element_pack._ROWS.clear()
        fresh = simulate_compiled(design.system, others, scenario)
        simulate_compiled(design.system, pop, scenario)  # lays out, keeps pop's rows
        assert any(v[0] is design.system for v in element_pack._ROWS.values())
        for _ in range(2):  # a new population, then the same again
            again = simulate_compiled(design.system, others, scenario)
            for name in ("x", "y", "u_x", "u_y", "d"):
                np.testing.assert_array_equal(getattr(again, name), getattr(fresh, name))


@pytest.mark.parametrize("limit", [4, 12])
def test_element_results_do_not_depend_on_the_block_size(design, monkeypatch, limit):
    """The elements that read a whole block (ZPETC leaves out its taps that are zero for
    every candidate of the block; the reversal pulses skip the samples where no
    candidate's pulse acts) give each candidate the bits of any other blocking."""
    from dualaxis.simulation import kernel

    rng = np.random.default_rng(8)
    pop = np.tile(design.params, (30, 1)) * rng.uniform(0.8, 1.2, (30, design.params.size))
    pop[:, -4:] = design.params[-4:]  # the observer's gains stay within 0..1
    sc = da.StepScenario(15.0, 1e-3, 0.3)
    whole = simulate_compiled(design.system, pop, sc)
    monkeypatch.setattr(kernel, "MAX_BLOCK_ELEMENTS", limit)
    monkeypatch.setattr(kernel, "MIN_BLOCK", 1)
    assert kernel.block_size(30, 1, limit) <= limit
    cut = simulate_compiled(design.system, pop, sc)
    for name in ("x", "y", "u_x", "u_y", "d"):
        np.testing.assert_array_equal(getattr(cut, name), getattr(whole, name))
