"""The ``dualaxis`` commands in-process (typer's ``CliRunner``): options, outputs, files,
and every error path as the user meets it — exit status 2 and one line naming the
problem. The console entry point as a real subprocess: ``tests/cli/test_entry_point.py``."""

import gc
import json
import sys
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dualaxis.cli import app, main
from dualaxis.core.errors import DesignError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def strict_json(text: str):
    """Parse ``text``, refusing the NaN / Infinity tokens plain ``json.loads`` accepts."""

    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def flat(text: str) -> str:
    """Text of a rich table or help panel with the frame and line breaks taken out."""
    return " ".join(text.replace("│", " ").replace("┃", " ").split())


def ok(r):
    assert r.exit_code == 0, r.output
    assert r.exception is None
    return r


def refused(r, msg: str) -> str:
    """The command stopped on bad input as documented: status 2, nothing on stdout, and
    stderr ending in one ``error: ...`` line that names the problem (after the progress
    bar's last state, if the problem showed while tuning); no exception escaped."""
    assert r.exit_code == 2, r.output
    assert isinstance(r.exception, SystemExit), r.exception  # typer.Exit, not a crash
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert [ln for ln in lines if "error:" in ln] == lines[-1:], r.stderr
    assert lines[-1].startswith("error: ") and msg in lines[-1], r.stderr
    return lines[-1]


# ----------------------------------------------------------------------------- evaluate


def test_evaluate_json_has_the_documented_keys():
    res = strict_json(ok(run("evaluate", EXAMPLES / "paper-15deg.toml", "--json")).stdout)
    assert res["design"] == str(EXAMPLES / "paper-15deg.toml")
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
    r = ok(run("evaluate", EXAMPLES / "polisher-case4-pid.toml"))
    assert "Axis step metrics" in r.stdout and "Stability certificate" in r.stdout
    assert " rad " in r.stdout  # the polisher's phi axis in its own unit
    assert "contour error (Eq. 1)" in r.stdout
    r = ok(run("certify", EXAMPLES / "polisher-case4-pid.toml", "--json"))
    st = strict_json(r.stdout)["stability"]
    assert st["nominal_stable"] is True
    r = ok(run("certify", EXAMPLES / "polisher-case4-pid.toml"))
    assert "Stability certificate" in r.stdout and "Axis step metrics" not in r.stdout


def test_evaluate_arc_reports_true_contour_error():
    res = strict_json(ok(run("evaluate", EXAMPLES / "neural-arc.toml", "--json")).stdout)
    true, eq1 = res["true_contour_error"], res["contour_error"]
    assert 0 < true["rms"] <= true["max"] and 0 < eq1["rms"] <= eq1["max"]
    # The two measure different things: past the end of an open arc the axes overshoot
    # along the tangent, which is off the path (true error) but on the tangent line (Eq. 1).
    assert (
        "true (nearest-point) contour error"
        in ok(run("evaluate", EXAMPLES / "neural-arc.toml")).stdout
    )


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
        ('platform = "paper-xy-ideal"', 'platform = "paper-xyz"', "not a preset"),
        ("[controller.x]", "[controller.x]\nwat = 1", "controller.x.wat"),
        ("platform = ", "platform = [", "not valid TOML"),
    ],
)
@pytest.mark.parametrize("cmd", ["evaluate", "certify"])
def test_bad_design_gives_one_clear_line(tmp_path, cmd, old, new, msg):
    refused(run(cmd, _variant(tmp_path, old, new), "--json"), msg)


def test_improper_plant_and_missing_file(tmp_path):
    text = (
        (EXAMPLES / "neural-arc.toml").read_text().replace("num = [171.2]", "num = [1.0, 2.0, 3.0]")
    )
    f = tmp_path / "improper.toml"
    f.write_text(text)
    refused(run("evaluate", f), "not strictly proper")
    refused(run("evaluate", tmp_path / "missing.toml"), "does not exist")
    refused(run("certify", tmp_path / "missing.toml"), "does not exist")


def test_unstable_gains_are_refused_clearly(tmp_path):
    # ki far above what kp and kd can hold: Routh-Hurwitz fails for the X loop
    f = _variant(tmp_path, "ki = 1.808e-6", "ki = 10.0")
    refused(run("evaluate", f), "do not stabilise")
    # certify reports it (a result, not an error) and exits 1: not certified
    r = run("certify", f, "--json")
    assert r.exit_code == 1 and isinstance(r.exception, SystemExit), r.output
    st = strict_json(r.stdout)["stability"]
    assert st["nominal_stable"] is False
    assert st["g1"] is None and "not nominally stable" in st["infinite"]["g1"]
    r = run("certify", f)
    assert r.exit_code == 1 and "NOT certified by either certificate (exit status 1)" in r.stdout
    assert "inf: the X loop is unstable" in flat(r.stdout)


@pytest.mark.parametrize(
    "args,msg",
    [
        (("evaluate",), "Missing argument"),
        (("tune", "--evaluations", "many"), "Invalid value for '--evaluations'"),
        (("tune", "--no-such"), "No such option"),
        (("frobnicate",), "No such command"),
    ],
)
def test_usage_errors_exit_2_with_one_line(args, msg):
    """A missing argument, a mistyped value or option: status 2 and one error line that
    points to --help (not a framed usage panel)."""
    line = refused(run(*args), msg)
    assert "--help" in line


def test_version_and_help():
    from dualaxis import __version__

    r = ok(run("--version"))
    assert r.stdout.strip() == f"dualaxis {__version__}"
    r = ok(run("tune", "--help"))
    assert "<bool>" not in r.stdout  # flags take no value
    for flag in ("--baseline", "--json", "--paper-fitness", "--certificate", "--platform"):
        assert flag in r.stdout
    assert "default: the design's, else neural" in flat(r.stdout)
    r = ok(run("certify", "--help"))
    assert "Exit status: 0 if the design is certified" in flat(r.stdout)
    # The extras' install lines keep their brackets through rich's help markup.
    assert "pip install 'dualaxis[dask]'" in flat(ok(run("compare", "--help")).stdout)
    assert "pip install 'dualaxis[pareto]'" in flat(ok(run("pareto", "--help")).stdout)


def test_user_text_is_printed_literally(tmp_path):
    """Names in brackets, emoji codes and closing tags are shown as typed, in errors and
    in normal output alike (rich markup is off everywhere)."""
    d = tmp_path / "[v2]" / ":thumbs_up:[/bold]"
    d.mkdir(parents=True)
    f = d / "design[1].toml"
    f.write_text((EXAMPLES / "paper-15deg.toml").read_text())
    r = ok(run("evaluate", f))
    assert str(f) in r.stdout
    r = ok(run("tune", "--compensator", "none", "--evaluations", "30", "--out", d / "run[x]"))
    assert f"wrote {d / 'run[x]'}/design.toml" in " ".join(r.stdout.split())
    assert "👍" not in r.stdout + r.stderr


def test_bom_is_accepted(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + (EXAMPLES / "paper-15deg.toml").read_bytes())
    a = strict_json(ok(run("evaluate", f, "--json")).stdout)
    b = strict_json(ok(run("evaluate", EXAMPLES / "paper-15deg.toml", "--json")).stdout)
    assert a["contour_error"] == b["contour_error"]


def test_evaluate_ends_with_a_verdict_and_json_has_it():
    r = ok(run("evaluate", EXAMPLES / "paper-15deg.toml"))
    text = " ".join(r.stdout.split())
    assert "verdict:" in text
    assert "specification NOT met on X: never rises to 90 % of the step" in text
    assert "steady-state error 883 mm (88.3 % of the step)" in text
    assert "specification met on Y" in text
    res = strict_json(ok(run("evaluate", EXAMPLES / "paper-15deg.toml", "--json")).stdout)
    assert res["spec"]["x"]["met"] is False and res["spec"]["y"]["met"] is True
    assert res["stability"]["infinite"] == {}


def test_certify_prints_inf_with_the_reason():
    r = ok(run("certify", EXAMPLES / "polisher-case4-pid.toml"))
    text = " ".join(r.stdout.split())
    assert "│ g1 │ inf │" in text.replace("  ", " ") or "g1 │ inf" in text
    assert "integral action" in text and "certified (exit status 0)" in text
    st = strict_json(ok(run("certify", EXAMPLES / "polisher-case4-pid.toml", "--json")).stdout)
    assert st["stability"]["g1"] is None  # strict JSON has no inf ...
    assert "γ_ε is infinite" in st["stability"]["infinite"]["g1"]  # ... and says why


# ----------------------------------------------------------------------------- tune


def test_tune_writes_a_complete_run_directory(tmp_path):
    out = tmp_path / "run"
    args = ["--compensator", "neural", "--baseline", "--evaluations", "120", "--seed", "2"]
    r = ok(run("tune", *args, "--out", out, "--json"))
    res = strict_json(r.stdout)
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
    assert not list(tmp_path.glob(".run.*"))  # no staging folder left behind
    saved = strict_json((out / "result.json").read_text())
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
    base = strict_json((out / "baseline" / "result.json").read_text())
    assert base["compensator"] == "none"
    assert res["compared_with"] == {
        "baseline": {"dir": "baseline", "contour_error": base["contour_error"]}
    }
    # warm-started from the baseline's PID gains
    assert res["settings"]["warm_start"] == list(base["params"].values())
    assert "Tuned designs compared" in r.stderr and "contour error max (µm)" in r.stderr
    assert f"wrote {out}/design.toml" in " ".join(r.stderr.split())
    # the tuned design is accepted by evaluate as it is
    ev = strict_json(ok(run("evaluate", out / "design.toml", "--json")).stdout)
    assert ev["contour_error"]["max"] == pytest.approx(res["contour_error"]["max"], rel=1e-9)


@pytest.mark.parametrize(
    "args,msg",
    [
        (("--optimizer", "simplex"), "optimizer"),
        (("--compensator", "fuzzy"), "compensator"),
        (("--generations", "0"), "generations"),
        (("--optimizer", "ep", "--popsize", "9"), "popsize"),
        (("--compensator", "none", "--baseline"), "--baseline"),
        (("--seed", "-3"), "seed"),
        (("--spec-overshoot", "-1"), "overshoot"),
        (("--sample-time", "0"), "--sample-time must be a positive"),
        (("--form", "pd"), "form"),
        ((EXAMPLES / "neural-arc.toml",), "kind = 'step'"),
        ((EXAMPLES / "paper-15deg.toml", "--form", "i-pd"), "--sample-time and --form"),
    ],
)
def test_tune_refuses_impossible_options_without_writing(tmp_path, args, msg):
    out = tmp_path / "never"
    refused(run("tune", *args, "--out", out), msg)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # nothing staged either


def test_tune_specification_options(tmp_path):
    out = tmp_path / "strict"
    args = ["--compensator", "none", "--evaluations", "60", "--spec-rise-time", "1e-6"]
    res = strict_json(ok(run("tune", *args, "--out", out, "--json")).stdout)
    assert res["spec"]["limits"]["rise_time"] == 1e-6
    assert res["spec"]["x"]["rise_time"] is False and res["spec"]["met"] is False


def test_tune_paper_fitness_form_sample_time_and_angle(tmp_path):
    out = tmp_path / "opts"
    args = ["--compensator", "none", "--evaluations", "40", "--paper-fitness"]
    args += ["--form", "i-pd", "--sample-time", "2e-3", "--angle", "30"]
    res = strict_json(ok(run("tune", *args, "--out", out, "--json")).stdout)
    fit = res["settings"]["fitness"]
    assert fit["contour_weight"] == 0.0 and fit["constraint"] == "penalty"
    assert res["angle_deg"] == 30.0
    design = tomllib.loads((out / "design.toml").read_text())
    assert design["sample_time"] == 2e-3
    assert design["controller"]["x"]["form"] == "i-pd"
    assert design["scenario"]["angle_deg"] == 30.0


def test_tune_from_a_design_file_keeps_its_structure(tmp_path):
    out = tmp_path / "from-design"
    args = [EXAMPLES / "polisher-case4-pid.toml", "--compensator", "none", "--evaluations", "30"]
    res = strict_json(ok(run("tune", *args, "--angle", "20", "--out", out, "--json")).stdout)
    assert res["angle_deg"] == 20.0 and res["compensator"] == "none"
    design = tomllib.loads((out / "design.toml").read_text())
    assert design["platform"] == "watch-polisher"


def test_out_directory_rules(tmp_path):
    """A previous result of the same command is replaced whole; anything else — a file
    put beside it, a foreign directory, a file — is refused before any work is done."""
    out = tmp_path / "run"
    base = ["--compensator", "none", "--evaluations", "30", "--out", out]
    ok(run("tune", *base))
    marker = strict_json((out / ".dualaxis-run.json").read_text())
    assert marker["command"] == "tune" and "result.json" in marker["files"]
    ok(run("tune", *base))  # our own previous result: replaced
    (out / "stale.txt").write_text("old")
    refused(run("tune", *base), "holds files dualaxis did not write (stale.txt)")
    assert (out / "stale.txt").read_text() == "old" and (out / "result.json").is_file()
    other = tmp_path / "mine"
    other.mkdir()
    (other / "thesis.tex").write_text("precious")
    refused(
        run("tune", "--compensator", "none", "--evaluations", "30", "--out", other),
        "refusing to replace",
    )
    assert (other / "thesis.tex").read_text() == "precious"
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    refused(run("tune", "--out", a_file), "is not a directory")
    for cmd in (("tune",), ("schedule",), ("reproduce", "--quick")):
        refused(run(*cmd, "--out", "/proc/dualaxis-cannot-write"), "cannot write")


def test_stale_staging_of_a_killed_run_is_cleaned(tmp_path):
    """SIGKILL during the write leaves .NAME.tmp-* behind; the next run removes it."""
    out = tmp_path / "run"
    stale = tmp_path / ".run.tmp-dead1234"
    stale.mkdir()
    (stale / "result.json").write_text("half")
    (tmp_path / ".run.tmp-dead1234.lock").write_text("")
    ok(run("tune", "--compensator", "none", "--evaluations", "30", "--out", out))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_tune_ends_with_a_verdict(tmp_path):
    """Every tune says whether the spec was met, per axis, the certificate and the
    contour error, with its conditions — also without --baseline, and when it failed."""
    r = ok(run("tune", "--compensator", "none", "--evaluations", "40", "--out", tmp_path / "a"))
    text = " ".join(r.stdout.split())  # on stdout: `> log` keeps it (issue 20.8)
    assert "verdict" not in r.stderr and "wrote" not in r.stderr
    assert "verdict (none):" in text
    assert "specification" in text and "on X" in text and "on Y" in text
    assert "no compensator: the certificate is nominal stability" in text
    assert "contour error (Eq. 1): max" in text
    assert "conditions: a 1 mm step along 15°, 3 s at a sample time of 1 ms" in text
    assert "cmaes" in text and "seed 0" in text
    # the realistic default: the i-pd form, with integral action that means something
    design = tomllib.loads((tmp_path / "a" / "design.toml").read_text())
    for axis in ("x", "y"):
        c = design["controller"][axis]
        assert c["form"] == "i-pd"
        assert 0.04 / 3.1416 <= c["kp"] / c["ki"] <= 1.0 + 1e-9  # Ti in [40 h / pi, 3 s / 3]
        assert c["kp"] >= 198.0  # the loop is faster than its integral (docs/tuning.md)


def test_tune_pid_is_the_certifiable_pd_compensator(tmp_path):
    """--compensator pid tunes Koren's controller without integral action, which can pass
    the paper's certificate (with ki it never can, see test_bad_input)."""
    out = tmp_path / "pid"
    args = ["--compensator", "pid", "--evaluations", "60", "--seed", "1"]
    r = ok(run("tune", *args, "--out", out, "--json"))
    res = strict_json(r.stdout)
    assert set(res["params"]) >= {"c_kp", "c_kd"} and "c_ki" not in res["params"]
    assert res["certified"] is True
    assert "the paper's certificate passes" in " ".join(r.stderr.split())
    design = tomllib.loads((out / "design.toml").read_text())
    assert design["compensator"]["kind"] == "pid" and "ki" not in design["compensator"]


# ----------------------------------------------------------------------------- schedule


def test_schedule_writes_table1_and_schedule(tmp_path):
    out = tmp_path / "sched"
    args = ["--angles", "0,45,90", "--compensator", "none", "--optimizer", "ep"]
    args += ["--generations", "2", "--parents", "6"]
    r = ok(run("schedule", *args, "--offspring", "2", "--workers", "1", "--out", out, "--json"))
    rows = (out / "table1.csv").read_text().splitlines()
    assert rows[0].split(",")[:7] == ["angle_deg", "kp_x", "ki_x", "kd_x", "kp_y", "ki_y", "kd_y"]
    assert len(rows) == 4
    sched = strict_json((out / "schedule.json").read_text())
    assert sched["angles_deg"] == [0.0, 45.0, 90.0] and len(sched["gains"]) == 3
    assert strict_json(r.stdout) == sched
    assert (out / "schedule.png").is_file() and len(
        strict_json((out / "results.json").read_text())
    ) == 3
    assert "Gain schedule (Table 1)" in r.stderr


@pytest.mark.parametrize(
    "args,msg",
    [
        (("--angles", "0:90:0"), "angles"),
        (("--angles", "0,0"), "repeat"),
        (("--angles", "200"), "±180"),
        (("--workers", "0"), "workers"),
        (("--compensator", "fuzzy", "--workers", "1"), "compensator"),
    ],
)
def test_schedule_refuses_bad_options(tmp_path, args, msg):
    out = tmp_path / "never"
    refused(run("schedule", *args, "--out", out), msg)
    assert not out.exists()


# ----------------------------------------------------------------------------- main()


def _interrupted_in_numba() -> SystemError:
    """What Ctrl-C landing as a compiled function returns raises: a SystemError whose
    cause is the KeyboardInterrupt."""
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise SystemError("CPUDispatcher returned a result with an exception set") from ki
    except SystemError as exc:
        return exc


def test_an_interrupt_inside_a_compiled_call_exits_130(monkeypatch):
    """The command group maps that SystemError to Ctrl-C (130, "interrupted"), not to an
    internal error; a SystemError of its own still propagates."""
    import dualaxis.io.design as io_design

    def boom(*a, **k):
        raise _interrupted_in_numba()

    monkeypatch.setattr(io_design, "load_design", boom)
    r = run("evaluate", EXAMPLES / "paper-15deg.toml")
    assert r.exit_code == 130 and "interrupted" in r.stderr and "internal error" not in r.output


@pytest.mark.parametrize(
    "exc,code,msg",
    [
        (DesignError("bad thing"), 2, "error: bad thing"),
        (KeyboardInterrupt(), 130, "interrupted"),
        (RuntimeError("oops"), 70, "internal error: RuntimeError: oops"),
        (_interrupted_in_numba(), 130, "interrupted"),
    ],
)
def test_main_never_shows_a_traceback(monkeypatch, capsys, exc, code, msg):
    """The console script's wrapper: whatever escapes a command becomes one line and a
    status (2 for bad input, 130 for Ctrl-C, 70 for a bug)."""

    def boom():
        raise exc

    monkeypatch.setattr(sys.modules["dualaxis.cli.app"], "app", boom)
    with pytest.raises(SystemExit) as e:
        main()
    assert e.value.code == code
    out, err = capsys.readouterr()
    assert out == "" and msg in err and "Traceback" not in err


def test_main_freezes_the_heap_when_the_interpreter_exits(monkeypatch):
    """``main`` registers ``gc.freeze`` to run at exit, once per process, whatever the
    command's outcome, so that the interpreter's final garbage collections (0.2 s with
    numba loaded) skip the heap; it does not freeze a caller's heap before then."""
    import atexit

    app_mod = sys.modules["dualaxis.cli.app"]
    registered: list = []
    monkeypatch.setattr(atexit, "register", registered.append)
    monkeypatch.setattr(sys.modules["dualaxis.core.exit_freeze"], "_REGISTERED", [])
    monkeypatch.setattr(gc, "freeze", lambda: pytest.fail("froze before exit"))
    for outcome in (None, DesignError("bad thing")):

        def command(outcome=outcome):
            if outcome is not None:
                raise outcome
            sys.exit(0)

        monkeypatch.setattr(app_mod, "app", command)
        with pytest.raises(SystemExit):
            main()
    assert registered == [gc.freeze]  # the (stand-in) freeze, once


def test_a_value_beyond_its_limit_never_prints_as_the_limit():
    """Issue 20.8: a settling time of 2.0017 s against 2 s reads 2.002, not '2 s ≥ 2 s'."""
    from dualaxis.cli.verdict import beyond

    assert beyond(2.0017, 2.0) == "2.002"
    assert beyond(2.0000004, 2.0) == "2.0000004"
    assert beyond(2.5, 2.0) == "2.5" and beyond(5.04, 5.0) == "5.04"


def test_schedule_prints_its_table_on_stdout(tmp_path):
    """Issue 20.8: `dualaxis schedule > log` keeps the table and the summary."""
    args = ["--angles", "0", "--compensator", "none", "--evaluations", "20", "--workers", "1"]
    r = ok(run("schedule", *args, "--out", tmp_path / "s"))
    assert "Gain schedule (Table 1)" in r.stdout and "specification met at" in r.stdout
    assert "Gain schedule" not in r.stderr


def test_evaluate_json_reports_the_loop_as_simulated(tmp_path):
    # Koren's P at 3e4 V/m on paper-xy's loop with its delay: frozen-stable with a margin,
    # and proven for any heading by the LMI; the numbers are certify(..., lmi=True)'s.
    f = tmp_path / "koren.toml"
    f.write_text(
        'platform = "paper-xy"\n'
        '[controller.x]\nkp = 5403.04\nki = 424334.1\nkd = 1708.66\nform = "parallel"\n'
        '[controller.y]\nkp = 3164.55\nki = 248519.3\nkd = 1180.54\nform = "parallel"\n'
        '[compensator]\nkind = "pid"\nkp = 3e4\nkd = 0.0\n'
    )
    st = strict_json(ok(run("evaluate", f, "--json")).stdout)["stability"]
    assert st["frozen_stable"] is True and st["frozen_local"] is False
    assert 2.0 < st["gain_margin"] < 20.0 and st["frozen_spectral"] < 1.0
    assert st["lmi_certified"] is True and st["lmi_reason"] == "certified"
    assert st["paper_certified"] is False  # the paper's conditions refuse this gain


def test_a_margin_not_computed_is_not_printed_as_nan(tmp_path):
    """A tuner's certificate skips the gain-margin bisection: the verdict then states the
    frozen verdict without a margin, never 'gain margin nan'."""
    r = ok(run("tune", "--compensator", "pid", "--evaluations", "30", "--out", tmp_path / "p"))
    text = " ".join(r.stdout.split())
    assert "the frozen-heading verdict (delay included)" in text
    assert "gain margin nan" not in text
