"""``dualaxis compare``: the report's files, tuned methods with their seeds and the
network's verdict, no output left by an interruption, bad input refused in one line."""

from __future__ import annotations

import base64
import csv
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dualaxis.cli import app
from dualaxis.io.design import load_design

ROOT = Path(__file__).resolve().parents[2]
STIFF = ROOT / "examples" / "xy-pid-stiff.toml"
SOFT = ROOT / "examples" / "xy-pid-step-tuned.toml"
SMALL = ("--radius", "10mm", "--samples", "2")


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_given_designs_one_report(tmp_path):
    out = tmp_path / "cmp"
    r = run("compare", STIFF, SOFT, "--tests", "circle,step", *SMALL, "--out", out)
    assert r.exit_code == 0, r.output
    for f in ("report.md", "report.html", "results.csv", "result.json", "compare.png"):
        assert (out / f).is_file(), f
    md = (out / "report.md").read_text()
    assert md.count("## Common conditions") == 1 and "paper-xy" in md
    assert "1. xy-pid-stiff" in md  # the stiff design holds the circle far better
    html = (out / "report.html").read_text()
    png = html.split("data:image/png;base64,")[1].split('"')[0]
    assert base64.b64decode(png) == (out / "compare.png").read_bytes()  # self-contained
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert {(r["method"], r["test"]) for r in rows} == {
        (m, t) for m in ("xy-pid-stiff", "xy-pid-step-tuned") for t in ("circle", "step")
    }
    assert all(float(r["p90_max_contour_error_m"]) > 0 for r in rows)


@pytest.mark.slow
def test_tuned_methods_seeds_and_the_network_verdict(tmp_path):
    out = tmp_path / "cmp"
    budget = ("--evaluations", "4", "--popsize", "4", "--seeds", "1,2")
    small = ("--radius", "5mm", "--samples", "0")
    r = run("compare", "--tune", "none,neural", *budget, *small, "--out", out)
    assert r.exit_code == 0, r.output
    md = (out / "report.md").read_text()
    assert "## What the network buys" in md and "best of the others" in md
    assert "seeds 1, 2" in md
    for m in ("none", "neural"):
        for s in (1, 2):
            d = load_design(out / "designs" / f"{m}-seed{s}.toml")
            assert d.system.compensator.kind == m
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert len(rows) == 4 and all(float(r["tuning_time_s"]) > 0 for r in rows)


def test_an_interrupted_report_leaves_nothing(tmp_path, monkeypatch):
    import dualaxis.io.compare_report as report

    def stop(*_a, **_k):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "_figure", stop)
    out = tmp_path / "cmp"
    r = run("compare", STIFF, *SMALL, "--samples", "0", "--out", out)
    assert r.exit_code == 130 and "interrupted" in r.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "args,words",
    [
        ((), "give design files"),
        (("--tune", "blob"), "not a method"),
        ((STIFF, "--seeds", "1,x"), "--seeds"),
        ((STIFF, "--tests", "circle,blob"), "unknown test"),
        ((STIFF, "--samples", "-1"), "--samples"),
        ((STIFF, ROOT / "examples" / "paper-15deg.toml"), "same platform"),
        ((STIFF, "--tune-on", "corner"), "--tune-on"),
        ((STIFF, "--workers", "0"), "--workers must be an integer from 1"),
        ((STIFF, "--executor", "spark"), "--executor 'spark' is not one of local, dask"),
        ((STIFF, "--scheduler", "tcp://127.0.0.1:1"), "use it with --executor dask"),
    ],
)
def test_bad_input_one_line(args, words, tmp_path):
    r = (
        run("compare", *args, "--samples", "0", "--out", tmp_path / "o")
        if "--samples" not in args
        else run("compare", *args, "--out", tmp_path / "o")
    )
    assert r.exit_code == 2, r.output
    err = r.output.strip().splitlines()
    assert len(err) == 1 and words in err[0], r.output
    assert not (tmp_path / "o").exists()
