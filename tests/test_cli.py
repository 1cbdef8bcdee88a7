"""End-to-end checks of the ``dualaxis`` command as a user meets it (a real subprocess)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "dualaxis.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_evaluate_json_has_the_documented_keys():
    p = run("evaluate", EXAMPLES / "paper-15deg.toml", "--json")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)  # strict JSON: no NaN / Infinity tokens
    for axis in ("x", "y"):
        for key in ("rise_time", "settling_time", "overshoot", "steady_state_error"):
            assert key in res["axes"][axis]
    assert set(res["contour_error"]) >= {"max", "rms", "iae"}
    assert "cross_covariance" in res
    assert set(res["stability"]) >= {
        "nominal_stable",
        "hinf_x",
        "hinf_y",
        "gamma_c",
        "g1",
        "g2",
        "g3",
        "loop_gain",
    }
    # the printed Table 1 gains are far too slow for a 3 s step: the axis does not
    # reach 90 % and the report says so with null, not with a made-up number
    assert res["axes"]["x"]["rise_time"] is None
    assert res["axes"]["x"]["steady_state_error"] > 0.5


def test_evaluate_table_output_and_certify():
    p = run("evaluate", EXAMPLES / "polisher-case4-pid.toml")
    assert p.returncode == 0, p.stderr
    assert "Axis step metrics" in p.stdout and "Stability certificate" in p.stdout
    p = run("certify", EXAMPLES / "polisher-case4-pid.toml", "--json")
    assert p.returncode == 0, p.stderr
    st = json.loads(p.stdout)["stability"]
    assert st["nominal_stable"] is True


def test_evaluate_arc_reports_true_contour_error():
    p = run("evaluate", EXAMPLES / "neural-arc.toml", "--json")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    true, eq1 = res["true_contour_error"], res["contour_error"]
    assert 0 < true["rms"] <= true["max"] and 0 < eq1["rms"] <= eq1["max"]
    # The two measure different things: past the end of an open arc the axes overshoot
    # along the tangent, which is off the path (true error) but on the tangent line (Eq. 1).


def _variant(tmp_path, old, new):
    text = (EXAMPLES / "paper-15deg.toml").read_text().replace(old, new, 1)
    f = tmp_path / "d.toml"
    f.write_text(text)
    return f


@pytest.mark.parametrize(
    "old,new,msg",
    [
        ("kp = 2.221e-3", "kp = nan", "controller.x.kp must be finite"),
        ("sample_time = 1e-4", "sample_time = 0.0", "sample_time must be positive"),
        ('kind = "none"', 'kind = "magic"', "compensator.kind"),
        ("angle_deg = 15.0", "angel_deg = 15.0", "unknown key"),
        ('platform = "paper-xy"', 'platform = "paper-xyz"', "not a preset"),
        ("[controller.x]", "[controller.x]\nwat = 1", "controller.x.wat"),
        ("platform = ", "platform = [", "not valid TOML"),
    ],
)
def test_bad_input_gives_one_clear_line(tmp_path, old, new, msg):
    f = _variant(tmp_path, old, new)
    for cmd in ("evaluate", "certify"):
        p = run(cmd, f, "--json")
        assert p.returncode == 2
        assert p.stdout == ""
        assert "Traceback" not in p.stderr
        assert msg in " ".join(p.stderr.split())
        assert len(p.stderr.strip().splitlines()) <= 3  # one message (rich may wrap it)


def test_improper_plant_and_missing_file(tmp_path):
    text = (
        (EXAMPLES / "neural-arc.toml").read_text().replace("num = [171.2]", "num = [1.0, 2.0, 3.0]")
    )
    f = tmp_path / "improper.toml"
    f.write_text(text)
    p = run("evaluate", f)
    assert p.returncode == 2 and "not strictly proper" in p.stderr and "Traceback" not in p.stderr
    p = run("evaluate", tmp_path / "missing.toml")
    assert p.returncode == 2 and "does not exist" in p.stderr


def test_unstable_gains_are_refused_clearly(tmp_path):
    # ki far above what kp and kd can hold: Routh-Hurwitz fails for the X loop
    f = _variant(tmp_path, "ki = 1.808e-6", "ki = 10.0")
    p = run("evaluate", f)
    assert p.returncode == 2
    assert "do not stabilise" in p.stderr and "Traceback" not in p.stderr
    p = run("certify", f, "--json")
    assert p.returncode == 0
    assert json.loads(p.stdout)["stability"]["nominal_stable"] is False


def test_tune_writes_a_complete_run_directory(tmp_path):
    out = tmp_path / "run"
    args = ["--compensator", "neural", "--baseline", "--evaluations", "120", "--seed", "2"]
    p = run("tune", *args, "--out", out, "--json")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    for f in (
        "design.toml",
        "result.json",
        "step_x.png",
        "step_y.png",
        "contour_error.png",
        "fitness.png",
        "baseline/design.toml",
        "baseline/result.json",
    ):
        assert (out / f).is_file(), f
    saved = json.loads((out / "result.json").read_text())
    assert saved == res
    assert res["seed"] == 2 and res["compensator"] == "neural"
    assert {
        "params",
        "fitness",
        "axes",
        "contour_error",
        "spec",
        "stability",
        "history",
        "settings",
        "versions",
        "run_time",
    } <= set(res)
    assert "Tuned designs compared" in p.stderr
    # the tuned design is accepted by evaluate as it is
    p2 = run("evaluate", out / "design.toml", "--json")
    assert p2.returncode == 0, p2.stderr
    ev = json.loads(p2.stdout)
    assert ev["contour_error"]["max"] == pytest.approx(res["contour_error"]["max"], rel=1e-9)


def test_tune_refuses_impossible_options_without_writing(tmp_path):
    out = tmp_path / "never"
    for args, msg in (
        (("--optimizer", "simplex"), "optimizer"),
        (("--compensator", "fuzzy"), "compensator"),
        (("--generations", "0"), "generations"),
        (("--optimizer", "ep", "--popsize", "9"), "popsize"),
        (("--compensator", "none", "--baseline"), "--baseline"),
        (("--seed", "-3"), "seed"),
    ):
        p = run("tune", *args, "--out", out)
        assert p.returncode == 2, (args, p.stderr)
        assert msg in p.stderr and "Traceback" not in p.stderr
        assert not out.exists()


def test_schedule_writes_table1_and_schedule(tmp_path):
    out = tmp_path / "sched"
    args = ["--angles", "0,45,90", "--optimizer", "ep", "--generations", "2", "--parents", "6"]
    p = run("schedule", *args, "--offspring", "2", "--workers", "2", "--out", out, "--json")
    assert p.returncode == 0, p.stderr
    rows = (out / "table1.csv").read_text().splitlines()
    assert rows[0].split(",")[:7] == ["angle_deg", "kp_x", "ki_x", "kd_x", "kp_y", "ki_y", "kd_y"]
    assert len(rows) == 4
    sched = json.loads((out / "schedule.json").read_text())
    assert sched["angles_deg"] == [0.0, 45.0, 90.0] and len(sched["gains"]) == 3
    assert (out / "schedule.png").is_file() and (out / "results.json").is_file()
    p = run("schedule", "--angles", "0:90:0", "--out", out)
    assert p.returncode == 2 and "angles" in p.stderr


def test_tune_specification_options(tmp_path):
    out = tmp_path / "strict"
    args = ["--compensator", "none", "--evaluations", "60", "--spec-rise-time", "1e-6"]
    p = run("tune", *args, "--out", out, "--json")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["spec"]["limits"]["rise_time"] == 1e-6
    assert res["spec"]["x"]["rise_time"] is False and res["spec"]["met"] is False
    p = run("tune", "--spec-overshoot", "-1", "--out", tmp_path / "never")
    assert p.returncode == 2 and "overshoot" in p.stderr and "Traceback" not in p.stderr


def test_out_directory_rules(tmp_path):
    """A previous result is replaced whole (never merged); anything else is refused
    before any work is done."""
    out = tmp_path / "run"
    base = ["--compensator", "none", "--evaluations", "30", "--out", out]
    assert run("tune", *base).returncode == 0
    (out / "stale.txt").write_text("old")
    assert run("tune", *base).returncode == 0
    assert not (out / "stale.txt").exists() and (out / "result.json").is_file()
    other = tmp_path / "mine"
    other.mkdir()
    (other / "thesis.tex").write_text("precious")
    p = run("tune", "--compensator", "none", "--evaluations", "30", "--out", other)
    assert p.returncode == 2 and "refusing to replace" in p.stderr
    assert (other / "thesis.tex").read_text() == "precious"
    for cmd in (("tune",), ("schedule",), ("reproduce", "--quick")):
        p = run(*cmd, "--out", "/proc/dualaxis-cannot-write")
        assert p.returncode == 2 and "cannot write" in p.stderr, (cmd, p.stderr)


def test_tune_paper_fitness_form_sample_time_and_angle(tmp_path):
    import tomllib

    out = tmp_path / "opts"
    args = ["--compensator", "none", "--evaluations", "40", "--paper-fitness"]
    args += ["--form", "i-pd", "--sample-time", "2e-3", "--angle", "30"]
    p = run("tune", *args, "--out", out, "--json")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    fit = res["settings"]["fitness"]
    assert fit["contour_weight"] == 0.0 and fit["constraint"] == "penalty"
    assert res["angle_deg"] == 30.0
    design = tomllib.loads((out / "design.toml").read_text())
    assert design["sample_time"] == 2e-3
    assert design["controller"]["x"]["form"] == "i-pd"
    assert design["scenario"]["angle_deg"] == 30.0
    for bad, msg in ((["--sample-time", "0"], "sample_time"), (["--form", "pd"], "form")):
        p = run("tune", *bad, "--out", tmp_path / "never")
        assert p.returncode == 2 and msg in p.stderr and "Traceback" not in p.stderr
