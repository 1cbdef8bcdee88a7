"""The axis elements in every export: the Python reference (``replay_controller``) equals
the simulator's commands bit for bit with each element and with all of them (Koren's CCC,
the network), and the disturbance observer under each PID form; the exported C, compiled
with ``cc``, replays the run within 1e-12 (in fact bitwise) of it; JSON, MAT and LinuxCNC
carry the elements or refuse them by name."""

from __future__ import annotations

import functools
import json
import shutil
import subprocess
from dataclasses import dataclass, replace
from pathlib import Path

import halcompile_stub
import jsonschema
import numpy as np
import pytest
import scipy.io
from linuxcnc_pid import LinuxCNCPid
from typer.testing import CliRunner

import dualaxis as da
from dualaxis.axis_elements import ELEMENT_KINDS, Feedforward
from dualaxis.cli.app import app
from dualaxis.elements.drive import applied
from dualaxis.export import controller_signals, export_design, export_files, replay_controller
from dualaxis.export.elements_c import elements_c
from dualaxis.export.linuxcnc import element_pins, linuxcnc_pid_gains
from dualaxis.export.replay import c_inputs
from dualaxis.io.design import parse_design

ROOT = Path(__file__).resolve().parents[2]
DRIVER = Path(__file__).with_name("replay_driver.c")
CC = shutil.which("cc")

ELEMENTS = {
    "feedforward": {"kind": "feedforward", "ff1_x": 80.0, "ff1_y": 47.0, "ff2_x": 5.8,
                    "ff2_y": 3.7, "preview": 1},
    "model-inverse": {"kind": "model-inverse", "gain_x": 0.5, "gain_y": 0.7},
    "friction-feedforward": {"kind": "friction-feedforward", "fraction_x": 0.9,
                             "fraction_y": 0.8, "smoothing_velocity": 2e-4, "preview": 1},
    "friction-model-feedforward": {"kind": "friction-model-feedforward", "fraction_x": 0.5,
                                   "fraction_y": 0.4, "substeps": 4, "preview": 2},
    "reversal-pulse": {"kind": "reversal-pulse", "amplitude_x": 0.3, "amplitude_y": 0.2,
                       "duration": 5e-3, "lead": 2e-3},
    "zpetc": {"kind": "zpetc"},
    "disturbance-observer": {"kind": "disturbance-observer", "order": 2, "bandwidth_x": 30.0,
                             "bandwidth_y": 25.0, "gain_x": 0.9, "gain_y": 0.8},
}  # fmt: skip
#: The observer with a model of its own (another gain, a two-sample delay, Q of order 3).
DOB_OWN_MODEL = {**ELEMENTS["disturbance-observer"], "order": 3, "plant_gain_x": 0.15,
                 "model_delay_x": 2, "model_delay_y": 0}  # fmt: skip
KOREN = {"kind": "pid", "kp": 800.0, "ki": 0.0, "kd": 0.0}
NEURAL = {"kind": "neural", "w1": [[4e3, 20.0], [-2e3, 40.0], [1e3, -20.0]],
          "w2": [0.5, -0.3, 0.2], "bias": 0.1, "N": 300.0}  # fmt: skip


def _design(kinds, compensator=KOREN, feed=0.03, form="parallel", extra=None):
    ctl = {"kp": 5000.0, "ki": 5e4, "kd": 60.0, "form": form}
    return parse_design(
        {
            "platform": "paper-xy",
            "sample_time": 1e-3,
            "controller": {"x": ctl, "y": {**ctl, "kp": 3000.0}},
            "compensator": compensator,
            "axis_element": [dict(ELEMENTS[k]) for k in kinds],
            **(extra or {}),
            # Both axes reverse on this arc (x at -90 deg, y at 0 deg); it ends at rest.
            "scenario": {"kind": "arc", "radius": 0.01, "feed": feed, "dwell": 0.05,
                         "start_tangent_deg": -135.0, "end_tangent_deg": 45.0},
        }
    )  # fmt: skip


CASES = {k: (k,) for k in ELEMENTS} | {"all-koren": tuple(ELEMENTS), "all-neural": tuple(ELEMENTS)}
#: The observer under the other PID forms; on I-PD (ideal derivative) with a model of its
#: own, a low limit and a slew-limited X drive: the applied commands it reads then differ
#: from the PID's by more than the DAC's rounding.
VARIANTS = {
    "dob-pi-d": {"form": "pi-d"},
    "dob-i-pd-slew": {
        "extra": {
            "controller": {
                a: {"kp": kp, "ki": 5e4, "kd": 60.0, "form": "i-pd", "N": "inf", "u_max": 1.5}
                for a, kp in (("x", 5000.0), ("y", 3000.0))
            },
            "axis_element": [DOB_OWN_MODEL],
            "drive": {"x": {"slew_rate": 50.0}},
        },
    },
}
CASES |= {k: ("disturbance-observer",) for k in VARIANTS}


@functools.cache
def _case(case: str):
    design = _design(
        CASES[case], NEURAL if case == "all-neural" else KOREN, **VARIANTS.get(case, {})
    )
    res = da.simulate(design.system, design.params_2d, design.scenario, engine="numpy")
    sig = controller_signals(design, res)
    return design, res, sig, replay_controller(design, sig)


def _applied(design, u, axis):
    drive = getattr(design.system, f"drive_{axis}")
    low, high = drive.dac_limits()
    prev, out = 0.0, []
    for v in u:
        prev = applied(v, prev, drive.dac_step, low, high, drive.max_step(1e-3))
        out.append(prev)
    return np.array(out)


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_replay_with_elements_reproduces_the_simulators_commands(case):
    design, res, sig, ref = _case(case)
    for axis, col in (("x", 0), ("y", 1)):
        np.testing.assert_array_equal(
            _applied(design, ref[:, col], axis), getattr(res, f"u_{axis}")[0]
        )
    np.testing.assert_array_equal(ref[:, 2], res.d[0])
    # The element acts: without it the same signals give other commands.
    nc = 6 + design.system.compensator.n_params
    bare = replace(design, system=design.system.with_elements(()), params=design.params[:nc])
    assert np.max(np.abs(replay_controller(bare, sig)[:, :2] - ref[:, :2])) > 1e-3


@pytest.mark.skipif(CC is None, reason="no C compiler (cc) on this machine")
@pytest.mark.parametrize("case", sorted(CASES))
def test_exported_c_with_elements_matches_the_reference(tmp_path, case):
    design, _, sig, ref = _case(case)
    export_design(design, "c", tmp_path, source=case)
    exe = tmp_path / "replay"
    build = [CC, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic",
             "-ffp-contract=off", f"-I{tmp_path}", str(DRIVER), str(tmp_path / "dax.c"),
             "-o", str(exe), "-lm"]  # fmt: skip
    p = subprocess.run(build, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    (tmp_path / "in.bin").write_bytes(c_inputs(design, sig).tobytes())
    subprocess.run([str(exe), str(tmp_path / "in.bin"), str(tmp_path / "out.bin")], check=True)
    c = np.frombuffer((tmp_path / "out.bin").read_bytes()).reshape(-1, 4)
    assert c.shape == ref.shape
    scale = np.maximum(np.abs(ref), np.max(np.abs(ref), axis=0) * 1e-300)
    assert np.all(np.abs(c - ref) <= 1e-12 * np.maximum(scale, 1e-300))
    # The elements' C follows the reference's order of operations: the same bits (libm's
    # tanh and exp are the ones Python calls on this machine).
    np.testing.assert_array_equal(c, ref)


def test_the_observer_reads_the_applied_commands_of_the_previous_sample():
    """The replay feeds the observer the drives' applied commands of the run (recorded),
    the same bits as the drives' laws on its own commands; the C gets them, one sample
    late, as the inputs applied_x, applied_y; they matter (the PID's own commands give
    other results under the slew limit), and the C refuses signals without them."""
    design, res, sig, ref = _case("dob-i-pd-slew")
    bare = replace(sig, applied_x=None, applied_y=None)
    np.testing.assert_array_equal(replay_controller(design, bare), ref)
    cmd = replace(sig, applied_x=ref[:, 0], applied_y=ref[:, 1])
    assert np.max(np.abs(replay_controller(design, cmd)[:, :2] - ref[:, :2])) > 1e-3
    cols = c_inputs(design, sig)
    assert cols.shape == (ref.shape[0], 9)  # the seven signals, applied_x, applied_y
    np.testing.assert_array_equal(cols[1:, 7], res.u_x[0][:-1])
    np.testing.assert_array_equal(cols[0, 7:], [0.0, 0.0])
    with pytest.raises(da.DesignError, match="applied_x"):
        c_inputs(design, bare)
    with pytest.raises(da.DesignError, match="applied commands must be finite"):
        replay_controller(design, replace(sig, applied_x=np.full(ref.shape[0], np.nan)))


def test_json_and_mat_carry_the_elements():
    design = _case("all-koren")[0]
    doc = json.loads(export_files(design, "json")["dualaxis.json"])
    schema = json.loads((ROOT / "src" / "dualaxis" / "export" / "schema.json").read_text())
    jsonschema.validate(doc, schema)
    kinds = [e["kind"] for e in doc["axis_elements"]]
    assert kinds == [ELEMENTS[k]["kind"] for k in ELEMENTS]
    ff = doc["axis_elements"][0]
    assert ff["parameters"] == [80.0, 47.0, 5.8, 3.7] and ff["settings"]["preview"] == 1
    assert doc["c_interface"]["preview_samples"] >= 1
    # The observer: inside the loop, its tuned bandwidths and gains, its model written out
    # (the rigid body K / (s (s + a)) of the loop's own plant, whose structural mode it
    # leaves out, and the drive delay), its rows the Q poles.
    dob = doc["axis_elements"][-1]
    assert dob["placement"] == "inside" and dob["parameters"] == [30.0, 25.0, 0.9, 0.8]
    assert design.system.plant_x.mode is not None
    plant = design.system.plant_x.with_mode(None)
    assert dob["settings"]["plant_gain_x"] == pytest.approx(plant.num[-1] / plant.den[0])
    assert dob["settings"]["plant_pole_x"] == pytest.approx(plant.den[1] / plant.den[0])
    assert dob["settings"]["model_delay_x"] == design.system.drive_x.delay == 1
    np.testing.assert_allclose(dob["rows"], [np.exp(-2e-3 * np.pi * 30.0),
                                             np.exp(-2e-3 * np.pi * 25.0), 0.9, 0.8])  # fmt: skip
    assert "dax_real applied_x, applied_y;" in doc["c_interface"]["extra_inputs"]
    bad = json.loads(json.dumps(doc))
    del bad["axis_elements"][0]["kind"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)
    import io

    m = scipy.io.loadmat(io.BytesIO(export_files(design, "mat")["dualaxis.mat"]),
                         simplify_cells=True)  # fmt: skip
    els = m["axis_elements"]
    assert [e["kind"] for e in els] == kinds
    for e, j in zip(els, doc["axis_elements"], strict=True):
        np.testing.assert_array_equal(np.atleast_1d(e["parameters"]), j["parameters"])
        np.testing.assert_array_equal(np.atleast_1d(e["rows"]), j["rows"])
        assert json.loads(e["settings"]) == j["settings"]


def test_linuxcnc_maps_ff1_ff2_and_states_the_rest():
    """FF1/FF2 onto pid's (mm units): pid's backward-difference FF1 cmd' + FF2 cmd'' with
    the mapped values equals the design's FF1 v + FF2 a taken half a sample later (on
    backward differences); the other elements go into the .comp, stated as such."""
    design = _design(("feedforward",), {"kind": "none"}, feed=0.01)
    structure = design.system.controller_x
    files = export_files(design, "linuxcnc")
    ini = files["dualaxis.ini"]
    assert f"FF1 = {80.0 / 1000.0!r}" in ini and f"FF2 = {5.8 / 1000.0!r}" in ini
    gains = linuxcnc_pid_gains(design.params[:3], structure, (80.0, 5.8))
    model = LinuxCNCPid(**{**gains, "P": 0.0, "I": 0.0, "D": 0.0, "FF0": 0.0})
    r = 1e-3 * np.sin(np.linspace(0.0, 3.0, 400)) ** 2  # m
    h = 1e-3
    out = np.array([model.step(1e3 * ri, 0.0, h) for ri in r])
    v = np.diff(r, prepend=r[0]) / h
    a = np.diff(v, prepend=v[0]) / h
    np.testing.assert_allclose(out[2:], (80.0 * v + 5.8 * a)[2:], rtol=1e-9, atol=1e-12)
    notes = files["README-linuxcnc.txt"]
    assert "FF1" in notes and "feedforward" in notes
    full = export_files(_case("all-koren")[0], "linuxcnc")
    for kind in ("zpetc", "reversal-pulse", "friction-model-feedforward"):
        assert kind in full["README-linuxcnc.txt"]
    comp = full["dualaxis_xy.comp"]
    assert "x_ahead-#[" in comp and "in.rev_next_x = pin_rev_next_x;" in comp
    # The observer: the component takes the applied commands as pins, the README says so.
    assert "disturbance-observer" in full["README-linuxcnc.txt"]
    for a in "xy":
        assert f'pin in float applied_{a} "{a.upper()}: V: the command' in comp
        assert f"in.applied_{a} = pin_applied_{a};" in comp
        assert f"net {a}-out dualaxis-xy.0.applied-{a}" in full["README-linuxcnc.txt"]


def test_an_element_without_c_is_refused_by_name(tmp_path, monkeypatch):
    @dataclass(frozen=True)
    class Custom(Feedforward):
        kind = "custom-ff"

    design = _case("feedforward")[0]
    custom = design.with_system(design.system.with_elements((Custom(preview=1),)))
    for fmt in ("c", "linuxcnc"):
        with pytest.raises(da.DesignError, match="'custom-ff' axis element has no C"):
            export_files(custom, fmt)
    path = tmp_path / "d.toml"
    path.write_text(
        (ROOT / "examples" / "ff-friction-koren.toml").read_text()
        + '\n[[axis_element]]\nkind = "zpetc"\n'
    )
    r = CliRunner().invoke(
        app, ["export", str(path), "--format", "c", "--out", str(tmp_path / "c")]
    )
    assert r.exit_code == 0, r.output
    assert "dax_PREVIEW" in (tmp_path / "c" / "dax.h").read_text()
    # The command: one line naming the element, exit 2, nothing written.
    monkeypatch.setitem(ELEMENT_KINDS, "custom-ff", Custom)
    path.write_text(path.read_text().replace('kind = "zpetc"', 'kind = "custom-ff"'))
    out = tmp_path / "e"
    r = CliRunner().invoke(app, ["export", str(path), "--format", "c", "--out", str(out)])
    assert r.exit_code == 2 and "'custom-ff' axis element has no C" in r.output
    assert "Traceback" not in r.output and not out.exists()
    assert len(r.output.strip().splitlines()) == 1


@pytest.mark.skipif(CC is None, reason="no C compiler (cc) on this machine")
@pytest.mark.parametrize("variant", ["all-elements", "no-element", "variable-gain"])
def test_the_linuxcnc_component_compiles_and_runs_the_controller(tmp_path, variant):
    """The ``.comp``'s C, laid out as halcompile lays it out (``halcompile_stub``), with
    warnings as errors, driven pin by pin with a run's signals in HAL units (mm): its
    outputs are the reference's commands (within the mm round trip's rounding). The
    variable-gain CCC adds its curvature pin (1/mm) to every element's pins."""
    design, _, sig, ref = _case("all-koren")
    if variant == "no-element":
        nc = 6 + design.system.compensator.n_params
        design = replace(design, system=design.system.with_elements(()), params=design.params[:nc])
        ref = replay_controller(design, sig)
    if variant == "variable-gain":
        design = _design(CASES["all-koren"], {**KOREN, "kind": "variable-gain"})
        res = da.simulate(design.system, design.params_2d, design.scenario, engine="numpy")
        sig = controller_signals(design, res)
        ref = replay_controller(design, sig)
    files = export_files(design, "linuxcnc")
    for name in ("dax.h", "dax.c", "dualaxis_xy.comp"):
        (tmp_path / name).write_text(files[name])
    el = elements_c(design.system, design.params_2d)
    cols = ["ref_x", "ref_y", "pos_x", "pos_y", "sin_theta", "cos_theta", "theta"]
    cols += [f"ahead_{a}[{j}]" for a in "xy" for j in range(el.preview)]
    cols += [name for name, _ in element_pins(el)]
    if variant == "variable-gain":
        cols.append("curvature")
    inputs = c_inputs(design, sig)
    assert inputs.shape[1] == len(cols)
    hal = {"x_cmd": "ref_x", "y_cmd": "ref_y", "x_fb": "pos_x", "y_fb": "pos_y"}
    pins = halcompile_stub.parse(files["dualaxis_xy.comp"])[0]
    setup, feed, used = [], [], set()
    nf = 0
    for name, kind, n, d, _ in pins:
        if kind == "bit":
            assert name == "enable"
            setup.append(f"    inst.{name} = &enable;")
            continue
        for j in range(n) if n else [None]:
            ref_name = f"{name}[{j}]" if n else name
            setup.append(f"    inst.{ref_name} = &f[{nf}];")
            if d == "in":
                col = f"ahead_{name[0]}[{j}]" if n else hal.get(name, name)
                scale = " * 1e3" if col in hal.values() or n else ""
                scale = " * 1e-3" if col == "curvature" else scale  # 1/m to 1/mm
                feed.append(f"        f[{nf}] = row[{cols.index(col)}]{scale};")
                used.add(col)
            nf += 1
    assert used == set(cols)  # every input reaches a pin
    driver = f"""
#include <stdio.h>
int main(int argc, char **argv)
{{
    static hal_float_t f[{nf}];
    static hal_bit_t enable = 1;
    static double row[{len(cols)}];
    struct __comp_state inst;
    FILE *in, *out;
    memset(&inst, 0, sizeof inst);
{chr(10).join(setup)}
    if (argc != 3 || !(in = fopen(argv[1], "rb")) || !(out = fopen(argv[2], "wb"))) return 2;
    while (fread(row, sizeof(double), {len(cols)}, in) == {len(cols)}) {{
        double res[2];
{chr(10).join(feed)}
        _(&inst, 1000000L);
        res[0] = *inst.x_out;
        res[1] = *inst.y_out;
        fwrite(res, sizeof(double), 2, out);
    }}
    fclose(in);
    fclose(out);
    return 0;
}}
"""
    src = tmp_path / "dualaxis_xy.c"
    src.write_text(halcompile_stub.translation_unit(files["dualaxis_xy.comp"], driver))
    build = [CC, "-std=gnu99", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off",
             f"-I{tmp_path}", str(src), "-o", str(tmp_path / "comp"), "-lm"]  # fmt: skip
    p = subprocess.run(build, capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    (tmp_path / "in.bin").write_bytes(inputs.tobytes())
    subprocess.run([str(tmp_path / "comp"), "in.bin", "out.bin"], check=True, cwd=tmp_path)
    out = np.frombuffer((tmp_path / "out.bin").read_bytes()).reshape(-1, 2)
    assert out.shape == (ref.shape[0], 2)
    peak = np.max(np.abs(ref[:, :2]), axis=0)
    assert np.all(np.max(np.abs(out - ref[:, :2]), axis=0) <= 1e-9 * peak)
