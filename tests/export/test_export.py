"""``dualaxis export``: the C controller compiled with the system compiler and replayed on a
simulated run's signals against the Python reference, the LinuxCNC gain mapping against
a model of LinuxCNC's ``pid``, the MAT file read back, the JSON validated by its schema.

The Python reference (:func:`dualaxis.export.replay_controller`) is itself checked
against the simulator: replayed on the encoder readings of a simulated run, its commands,
passed through the drive's DAC, are the simulator's commands bit for bit.
"""

from __future__ import annotations

import functools
import json
import math
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import scipy.io
import scipy.signal
from linuxcnc_pid import LinuxCNCPid
from typer.testing import CliRunner

import dualaxis as da
from dualaxis.cli.app import app
from dualaxis.elements.drive import applied
from dualaxis.export import controller_signals, export_design, export_files, replay_controller
from dualaxis.export.linuxcnc import linuxcnc_pid_gains
from dualaxis.export.replay import c_inputs
from dualaxis.io.design import parse_design

ROOT = Path(__file__).resolve().parents[2]
DRIVER = Path(__file__).with_name("replay_driver.c")
CC = shutil.which("cc")

NEURAL = {
    "kind": "neural",
    "w1": [[4e3, 20.0], [-2e3, 40.0], [1e3, -20.0]],
    "w2": [0.5, -0.3, 0.2],
    "bias": 0.1,
    "N": 300.0,
}
PD = {"kind": "pid", "kp": 2e3, "kd": 20.0, "N": 500.0}
PID = {"kind": "pid", "kp": 2e3, "ki": 5e3, "kd": 20.0}
#: Koren & Lo's variable gains on the arc's curvature (1/R = 100 1/m), unguarded.
VARIABLE_GAIN = {"kind": "variable-gain", "kp": 2e3, "kd": 20.0, "N": 500.0,
                 "max_correction": math.inf}  # fmt: skip


def _design(
    compensator: dict,
    form: str = "parallel",
    N: float | str = 628.0,
    u_max=10.0,
    gains=(4e4, 2e5, 300.0),
    feed=0.03,
):
    ctl = {"kp": gains[0], "ki": gains[1], "kd": gains[2], "form": form, "N": N}
    if u_max is not None:
        ctl["u_max"] = u_max
    return parse_design(
        {
            "platform": "paper-xy",
            "sample_time": 1e-3,
            "controller": {"x": dict(ctl), "y": {**ctl, "kp": 3e4}},
            "compensator": compensator,
            "scenario": {"kind": "arc", "radius": 0.01, "feed": feed, "dwell": 0.05},
        }
    )


CASES = {
    "none-parallel": _design({"kind": "none"}),
    "pd-pi-d": _design(PD, "pi-d"),
    "pid-i-pd-ideal-derivative": _design(PID, "i-pd", N="inf"),
    "neural-parallel": _design(NEURAL),
    "neural-i-pd-saturating": _design({**NEURAL, "w2": [50.0, -30.0, 20.0]}, "i-pd", u_max=0.5),
    "variable-gain-pd": _design(VARIABLE_GAIN),
    "variable-gain-pid-i-pd": _design({**VARIABLE_GAIN, "ki": 5e3, "max_correction": 0.01}, "i-pd"),
}


def _run(design):
    res = da.simulate(design.system, design.params_2d, design.scenario, engine="numpy")
    sig = controller_signals(design, res)
    return res, sig, replay_controller(design, sig)


@functools.cache
def _case(case: str):
    return _run(CASES[case])


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_replay_reproduces_the_simulators_commands(case):
    design = CASES[case]
    res, _, ref = _case(case)
    for axis, col in (("x", 0), ("y", 1)):
        drive = getattr(design.system, f"drive_{axis}")
        low, high = drive.dac_limits()
        prev, cmd = 0.0, []
        for u in ref[:, col]:
            prev = applied(
                u, prev, drive.dac_step, low, high, drive.max_step(design.system.sample_time)
            )
            cmd.append(prev)
        np.testing.assert_array_equal(np.array(cmd), getattr(res, f"u_{axis}")[0])
    np.testing.assert_array_equal(ref[:, 2], res.d[0])
    assert np.ptp(ref[:, 0]) > 0.01  # the run moves the drive


@pytest.mark.skipif(CC is None, reason="no C compiler (cc) on this machine")
@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_exported_c_matches_the_reference_at_every_sample(tmp_path, case, real):
    design = CASES[case]
    _, sig, ref = _case(case)
    export_design(design, "c", tmp_path / "c", source=case, real=real)
    c = _compile_and_replay(tmp_path / "c", c_inputs(design, sig))
    assert c.shape == ref.shape
    if real == "float":  # single precision: positions in m keep ~7 digits (docs/export.md)
        peak = np.max(np.abs(ref), axis=0)
        assert np.all(np.max(np.abs(c - ref), axis=0) <= 1e-3 * peak)
        return
    # The same operations in the same order, and the network's tanh is the kernel's own
    # (no libm in it): the same bits at every sample, for every kind.
    np.testing.assert_array_equal(c, ref)


def _compile_and_replay(tmp_path, inputs) -> np.ndarray:
    exe = tmp_path / "replay"
    build = [CC, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic",
             "-ffp-contract=off", f"-I{tmp_path}", str(DRIVER), str(tmp_path / "dax.c"),
             "-o", str(exe), "-lm"]  # fmt: skip
    p = subprocess.run(build, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    (tmp_path / "in.bin").write_bytes(np.ascontiguousarray(inputs).tobytes())
    subprocess.run([str(exe), str(tmp_path / "in.bin"), str(tmp_path / "out.bin")], check=True)
    return np.frombuffer((tmp_path / "out.bin").read_bytes()).reshape(-1, 4)


@pytest.mark.skipif(CC is None, reason="no C compiler (cc) on this machine")
def test_a_gain_schedule_is_exported_and_followed_by_angle(tmp_path):
    """The schedule's gains by tangent angle: the replay equals the simulator run with
    ``scheduled_gains``, and the C follows the replay within 1e-12 of its terms."""
    from dualaxis.tuning import GainSchedule

    design = CASES["pd-pi-d"]
    g = np.array(design.params[:6])
    table = GainSchedule(
        angles_deg=np.array([-90.0, -45.0, 0.0]),
        gains=np.vstack([g * 0.7, g, g * 1.3]),
        fitness=np.ones(3),
        spec_met=np.ones((3, 2), bool),
    )
    ref_run = design.scenario.sample(design.system.sample_time)
    res = da.simulate(design.system, design.params_2d, design.scenario, engine="numpy",
                      scheduled_gains=table.gains_at(ref_run.theta))  # fmt: skip
    sig = controller_signals(design, res)
    ref = replay_controller(design, sig, schedule=table)
    np.testing.assert_array_equal(ref[:, 2], res.d[0])
    assert not np.array_equal(ref, replay_controller(design, sig))  # the schedule acts
    export_design(design, "c", tmp_path / "c", schedule=table)
    c = _compile_and_replay(tmp_path / "c", c_inputs(design, sig))
    scale = np.maximum(np.abs(ref), np.abs(ref[:, 2:3]))
    assert np.max(np.abs(c - ref) / np.maximum(scale, 1e-300)) <= 1e-12
    doc = json.loads(export_files(design, "json", schedule=table)["dualaxis.json"])
    schema = json.loads((ROOT / "src" / "dualaxis" / "export" / "schema.json").read_text())
    jsonschema.validate(doc, schema)
    assert doc["schedule"]["angles_deg"] == [-90.0, -45.0, 0.0]


def test_exported_c_carries_its_provenance_and_the_exact_constants(tmp_path):
    design = CASES["neural-parallel"]
    files = export_files(design, "c", source="my.toml")
    assert set(files) == {"dax.h", "dax.c", "Makefile"}
    h = files["dax.h"]
    assert "design sha256 " in h and "my.toml" in h and "dualaxis " in h
    assert float.hex(4e4) in files["dax.c"]
    assert "malloc" not in files["dax.c"]


def test_linuxcnc_pid_mapping_matches_a_model_of_pid(tmp_path):
    """Positions in mm through LinuxCNC's pid with the mapped gains give the design's
    commands for an ideal derivative until the output first reaches its limit (where the
    two anti-windup rules part), for every setpoint form."""
    for form in ("parallel", "pi-d", "i-pd"):
        design = _design({"kind": "none"}, form, N="inf", gains=(2e4, 1e5, 100.0), feed=0.01)
        _, sig, ref = _run(design)
        for axis, col, pos, r in (("x", 0, sig.pos_x, sig.ref_x), ("y", 1, sig.pos_y, sig.ref_y)):
            gains = design.system.split(design.params_2d)[col][0]
            st = getattr(design.system, f"controller_{axis}")
            model = LinuxCNCPid(**linuxcnc_pid_gains(gains, st))
            h = design.system.sample_time
            out = np.array(
                [model.step(1e3 * ri, 1e3 * yi, h) for ri, yi in zip(r, pos, strict=True)]
            )
            limited = np.flatnonzero(np.abs(ref[:, col]) >= st.output_limit)
            n = limited[0] if limited.size else len(out)
            assert n > 500, f"{form} {axis}: saturated at sample {n}"
            peak = np.abs(ref[:n, col]).max()
            np.testing.assert_allclose(out[:n], ref[:n, col], rtol=1e-9, atol=1e-12 * peak)
    files = export_files(CASES["neural-parallel"], "linuxcnc")
    assert {"dualaxis.ini", "dualaxis.hal", "dualaxis_xy.comp", "dax.c", "dax.h"} <= set(files)
    notes = files["README-linuxcnc.txt"]
    assert "cannot be held by pid" in notes and "derivative filter" in notes
    assert 'include "dax.c";' in files["dualaxis_xy.comp"]
    ini = files["dualaxis.ini"]
    assert f"P = {4e4 / 1000.0!r}" in ini and "SERVO_PERIOD = 1000000" in ini


def test_mat_file_loads_back_with_the_same_numbers_and_its_tf_is_the_pid(tmp_path):
    design = CASES["pd-pi-d"]
    export_design(design, "mat", tmp_path)
    m = scipy.io.loadmat(tmp_path / "dualaxis.mat", simplify_cells=True)
    assert m["sample_time_s"] == design.system.sample_time
    cx = m["controllers"]["x"]
    assert (cx["kp"], cx["ki"], cx["kd"]) == tuple(design.params[:3])
    np.testing.assert_array_equal(m["compensator"]["parameters"], design.params[6:])
    np.testing.assert_array_equal(m["plants"]["y"]["den"], design.system.plant_y.den)
    # The z-domain parts, filtered independently, give the PID's command while unlimited.
    free = _design({"kind": "none"}, "pi-d", u_max=None)
    _, sig, ref = _run(free)
    export_design(free, "mat", tmp_path / "free")
    c = scipy.io.loadmat(tmp_path / "free" / "dualaxis.mat", simplify_cells=True)["controllers"][
        "x"
    ]
    fb_num, fb_den = c["transfer_z"]["feedback"]
    sp_num, sp_den = c["transfer_z"]["setpoint"]
    u = scipy.signal.lfilter(sp_num, sp_den, sig.ref_x) - scipy.signal.lfilter(
        fb_num, fb_den, sig.pos_x
    )
    np.testing.assert_allclose(u, ref[:, 0], rtol=1e-6, atol=1e-9 * np.abs(ref[:, 0]).max())


def test_json_export_is_valid_under_its_schema():
    schema = json.loads((ROOT / "src" / "dualaxis" / "export" / "schema.json").read_text())
    for case in ("none-parallel", "neural-parallel"):
        doc = json.loads(export_files(CASES[case], "json")["dualaxis.json"])
        jsonschema.validate(doc, schema)
        assert doc["compensator"]["kind"] == CASES[case].system.compensator.kind
    bad = json.loads(export_files(CASES["none-parallel"], "json")["dualaxis.json"])
    bad["controllers"]["x"]["kp"] = -1.0
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)


def test_export_command_and_its_errors(tmp_path):
    design = str(ROOT / "examples" / "paper-15deg.toml")
    r = CliRunner().invoke(app, ["export", design, "--format", "c", "--out", str(tmp_path / "c")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "c" / "dax.c").is_file() and "dax.c" in r.stdout
    r = CliRunner().invoke(app, ["export", design, "--format", "pdf", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "pdf" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "x").exists()
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    r = CliRunner().invoke(app, ["export", design, "--out", str(tmp_path / "mine")])
    assert r.exit_code == 2 and (tmp_path / "mine" / "notes.txt").read_text() == "keep"


def test_a_compensator_without_c_is_refused_by_name():
    from dataclasses import dataclass

    from dualaxis.compensators import PIDCompensator

    @dataclass(frozen=True)
    class Custom(PIDCompensator):
        kind = "custom-ccc"

    design = CASES["pd-pi-d"]
    custom = design.with_system(design.system.with_compensator(Custom(math.inf)))
    with pytest.raises(da.DesignError, match="'custom-ccc' compensator has no C implementation"):
        export_files(custom, "c")


def test_the_variable_gain_compensator_reads_the_curvature_in_c_and_linuxcnc():
    design = CASES["variable-gain-pd"]
    _, sig, ref = _case("variable-gain-pd")
    # The curvature is an input of its own, after the others; without it (zeros) the
    # replay is the fixed-gain CCC's and differs from the run.
    assert c_inputs(design, sig).shape[1] == sig.stacked().shape[1] + 1
    flat = replay_controller(design, replace(sig, curvature=np.zeros_like(sig.ref_x)))
    assert np.max(np.abs(flat[:, 0] - ref[:, 0])) > 1e-6
    files = export_files(design, "linuxcnc")
    assert "dax_real curvature;" in files["dax.h"]
    comp = files["dualaxis_xy.comp"]
    assert "pin in float curvature" in comp and "in.curvature = pin_curvature * 1000.0;" in comp
    assert "#undef curvature" in comp  # halcompile's pin macro would rename the member
