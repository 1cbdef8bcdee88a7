"""The ``local`` certificate (the drive limit, locally) as the tuner's constraint: screened
like ``lmi`` / ``sector``, proven lazily, and refused where the design's test saturates."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dualaxis.core.errors import DesignError
from dualaxis.stability.frozen import frozen_verdict
from dualaxis.tuning import TuningProblem
from dualaxis.tuning.request import FitnessRequest
from dualaxis.tuning.screening import command_peaks

NONE_PID = np.array([5403.04, 424334.1, 1708.66, 3164.55, 248519.3, 1180.54])


def problem(form: str, compensator: str = "pid") -> TuningProblem:
    prob = TuningProblem.paper(15.0, compensator, platform="paper-xy-rigid", form=form)
    return replace(prob, fitness=replace(prob.fitness, certificate="local"))


def rows(gains) -> np.ndarray:
    return np.array([np.r_[NONE_PID, g, 0.0] for g in gains])


def test_local_screens_like_the_lmi_and_keeps_the_tests() -> None:
    prob = problem("i-pd")
    x = rows([3e4, 5e6])
    expect = frozen_verdict(prob.system, x, prob.angles, margins=False).stable
    assert expect.tolist() == [True, False]
    np.testing.assert_array_equal(prob.feasible(x), expect)
    lazy = prob.lazy_proof
    assert lazy is not None and lazy.which == "local" and lazy.tests == (prob.scenario,)
    assert FitnessRequest(False, "1.2", "2.0", 5.0, 1e-3, "local").build().certificate == "local"


def test_a_design_whose_step_saturates_is_refused_before_any_lmi(monkeypatch) -> None:
    import dualaxis.tuning.screening as mod

    # The parallel form's derivative kick drives both commands to the 10 V DAC limit on
    # the 1 mm step; the i-pd form feeds the reference through the integral only.
    sat, soft = problem("parallel"), problem("i-pd")
    x = rows([3e4])
    peaks = command_peaks(sat.system, x, sat.tests)[0]
    assert np.all(peaks >= 9.9996)
    assert np.all(command_peaks(soft.system, x, soft.tests)[0] < 3.0)

    def no_lmi(*a, **k):
        raise AssertionError("the LMI ran on a saturating design")

    with monkeypatch.context() as m:
        m.setattr(mod, "common_lyapunov_adaptive", no_lmi)
        assert not mod.prove(sat.system, x[0], "local", sat.angles, tests=sat.tests)
    assert mod.prove(soft.system, x[0], "local", soft.angles, tests=soft.tests)
    # The full evaluation says why.
    cert = sat.evaluate(x).certificate
    assert not sat.fitness.certified(cert)[0]
    assert "saturates the drive" in str(cert.local_reason[0])


def test_the_contour_tests_are_what_local_checks() -> None:
    from dualaxis.tuning import ContourObjective

    prob = problem("parallel")
    obj = ContourObjective.from_tests(["circle"], radius=0.05, feed=2.0 / 60.0)
    tuned = replace(prob, objective=obj)
    assert tuned.tests == tuple(r.scenario for r in obj.runs)
    with_step = replace(tuned, objective=replace(obj, step_constraints=True))
    assert with_step.tests[-1] is prob.scenario


def test_an_unknown_certificate_lists_local() -> None:
    with pytest.raises(DesignError, match="sector, local"):
        FitnessRequest(False, "1.2", "2.0", 5.0, 1e-3, "exactish").build()


WEAK = """platform = "paper-xy-rigid"
sample_time = 1e-3

[controller.x]
kp = 8000.0
ki = 100000.0
kd = 200.0
u_max = 0.25

[controller.y]
kp = 8000.0
ki = 100000.0
kd = 200.0
u_max = 0.25

[compensator]
kind = "pid"
kp = 1000.0
kd = 0.0

[scenario]
kind = "step"
angle_deg = 15.0
amplitude = 1e-3
duration = 3.0
"""


def test_the_cli_refuses_in_one_line_where_every_test_saturates(tmp_path) -> None:
    """A 0.25 V command limit (below what the 1 mm step needs against friction): every
    candidate saturates, so ``tune --certificate local`` ends with exit status 2 and one
    line, and ``certify`` says why (in-process)."""
    from typer.testing import CliRunner

    from dualaxis.cli import app

    design = tmp_path / "weak.toml"
    design.write_text(WEAK)
    run = CliRunner().invoke
    r = run(app, ["tune", str(design), "--certificate", "local", "--evaluations", "24",
                  "--seed", "1", "--out", str(tmp_path / "t")])  # fmt: skip
    assert r.exit_code == 2, r.output
    err = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert len(err) == 1 and "passes the local certificate" in err[0]
    assert "saturates a drive" in err[0] and "Traceback" not in r.output
    assert not (tmp_path / "t" / "design.toml").exists()
    r = run(app, ["certify", str(design)])
    text = " ".join(r.output.split())
    assert "the drive limit along the test: not certified (the test saturates the drive" in text


def test_a_tune_under_local_returns_a_design_proven_along_its_step() -> None:
    from dualaxis.stability import certify
    from dualaxis.tuning import tune
    from dualaxis.tuning.screening import prove

    prob = problem("i-pd")
    res = tune(prob, optimizer="ep", seed=0, generations=2, n_parents=6, n_offspring=2)
    peaks = command_peaks(prob.system, res.params[None, :], prob.tests)
    cert = certify(prob.system, res.params, prob.angles, margins=False, lmi=True, peaks=peaks)
    assert cert.local_certified[0] and res.certified()
    assert np.all(peaks < 10.0) and cert.local_eps[0] > 0
    # The network, through the circle criterion's Lyapunov function.
    net = problem("i-pd", "neural")
    x = np.r_[NONE_PID, np.zeros(net.system.n_params - 6)]
    x[6], x[6 + 2 * 3] = 1e3, 1.0  # one unit: a 1e3 V/m small-signal gain
    assert prove(net.system, x, "local", net.angles, tests=net.tests)


def test_the_lazy_proof_stops_after_max_proofs(monkeypatch) -> None:
    import dualaxis.tuning.screening as mod

    calls: list[float] = []
    monkeypatch.setattr(mod, "prove", lambda s_, r, w, a=None, tests=(): calls.append(r[6]))
    lazy = problem("i-pd").lazy_proof
    assert lazy is not None
    lazy.record(rows(np.linspace(1e3, 2e4, 20)), np.linspace(0.1, 0.9, 20))
    assert lazy.best_proven() is None
    assert len(calls) == lazy.proofs == lazy.max_proofs == 8 and lazy.refused == 8
    assert calls[0] == 2e4  # best first


def test_a_robustness_study_does_not_claim_local_per_sample() -> None:
    from dualaxis.tuning.montecarlo import check_certificates

    assert "local" not in check_certificates(("all",))
    assert "sector" in check_certificates(("all",))
    with pytest.raises(DesignError, match="not checked per sample"):
        check_certificates(("paper", "local"))
