"""The ``frozen`` and ``lmi`` certificates as the tuner's constraint and penalty."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dualaxis.core.errors import DesignError
from dualaxis.stability.frozen import frozen_verdict
from dualaxis.tuning import TuningProblem
from dualaxis.tuning.fitness import Fitness, evaluate_fitness
from dualaxis.tuning.request import FitnessRequest

NONE_PID = np.array([5403.04, 424334.1, 1708.66, 3164.55, 248519.3, 1180.54])


def problem(certificate: str, constraint: str = "reject") -> TuningProblem:
    prob = TuningProblem.paper(15.0, "pid", platform="paper-xy", form="parallel")
    return replace(prob, fitness=Fitness(certificate=certificate, constraint=constraint))


def rows(gains) -> np.ndarray:
    return np.array([np.r_[NONE_PID, g, 0.0] for g in gains])


def test_frozen_constraint_is_the_frozen_verdict_of_the_loop_as_simulated() -> None:
    prob = problem("frozen")
    x = rows([1e3, 3e4, 1e5, 4e5, 2e6])
    expect = frozen_verdict(prob.system, x, prob.angles, margins=False).stable
    assert expect.any() and not expect.all()
    np.testing.assert_array_equal(prob.feasible(x), expect)
    # The paper's certificate refuses gains the frozen verdict admits.
    assert problem("paper").feasible(x).sum() < expect.sum()


def test_lmi_constraint_screens_then_proves_only_the_would_be_best(monkeypatch) -> None:
    import dualaxis.tuning.screening as mod

    calls: list[float] = []
    real = mod.prove

    def counting(system, row, which):
        calls.append(float(row[6]))
        return real(system, row, which)

    monkeypatch.setattr(mod, "prove", counting)
    prob = problem("lmi")
    assert prob.feasible(rows([3e4, 5e6])).tolist() == [True, False]  # frozen screen
    assert calls == []  # no LMI in the screen
    lazy = prob.lazy_proof
    assert lazy is not None
    lazy.record(rows([1e3, 3e4, 1e5]), np.array([0.2, 0.5, 0.1]))
    lazy.record(rows([2e5, 2e3]), np.array([0.9, 0.0]))  # 0: never kept
    assert calls == []  # recording proves nothing
    # The end of the tune: best first; 2e5 V/m fails its proof, 3e4 passes.
    monkeypatch.setattr(mod, "prove", lambda s_, r, w, a=None: calls.append(r[6]) or r[6] < 1e5)
    row, f = lazy.best_proven(prob.angles)
    assert calls == [2e5, 3e4] and row[6] == 3e4 and f == 0.5
    assert lazy.proofs == 2 and lazy.refused == 1
    assert problem("frozen").lazy_proof is None


def test_a_tune_under_the_lmi_returns_a_proven_design() -> None:
    from dualaxis.stability import certify
    from dualaxis.tuning import tune

    prob = problem("lmi")
    res = tune(prob, optimizer="ep", seed=0, generations=2, n_parents=6, n_offspring=2)
    cert = certify(prob.system, res.params, prob.angles, margins=False, lmi=True)
    assert cert.lmi_certified[0]
    assert prob.lazy_proof is not None and 1 <= prob.lazy_proof.proofs <= 3


def test_sector_constraint_screens_with_the_slope_box() -> None:
    from dualaxis.stability.lure import lure_model
    from dualaxis.stability.sector import sector_screen

    prob = TuningProblem.paper(15.0, "neural", platform="paper-xy", form="parallel")
    sec = replace(prob, fitness=Fitness(certificate="sector"))
    x = np.tile(np.r_[NONE_PID, np.zeros(prob.system.n_params - 6)], (3, 1))
    x[:, 6] = [1e3, 1e5, 3e6]  # w1_11: the first unit's gain on eps
    x[:, 6 + 2 * 3] = 1.0  # w2_1
    expect = sector_screen(lure_model(sec.system, x), sec.angles, vertices=False)
    assert expect.any() and not expect.all()
    np.testing.assert_array_equal(sec.feasible(x), expect)
    assert sec.lazy_proof is not None


def test_penalty_mode_scores_the_verdicts() -> None:
    prob = problem("frozen", constraint="penalty")
    x = rows([3e4, 5e6])
    res = evaluate_fitness(prob.system, x, prob.scenario, prob.fitness)
    assert res.certificate is not None
    assert res.penalty[0] == 1.0 and res.penalty[1] < 1.0


def test_the_cli_option_accepts_the_new_certificates() -> None:
    for c in ("frozen", "lmi", "sector"):
        assert FitnessRequest(False, "1.2", "2.0", 5.0, 1e-3, c).build().certificate == c
    with pytest.raises(DesignError, match="not one of paper, loop, frozen, lmi, sector"):
        FitnessRequest(False, "1.2", "2.0", 5.0, 1e-3, "exact").build()


def test_the_network_never_passes_the_lmi() -> None:
    from dualaxis.stability import certify
    from dualaxis.tuning import check_certifiable

    # the rigid table: NONE_PID's derivative (1.7e3 V s/m) was set on it; on paper-xy's
    # mode the circle criterion below has no solution for it
    prob = TuningProblem.paper(15.0, "neural", platform="paper-xy-rigid", form="parallel")
    lmi = replace(prob, fitness=Fitness(certificate="lmi"))
    with pytest.raises(DesignError, match="linearisation at the origin"):
        check_certifiable(lmi)
    # A small network: its linearisation is proven, the network itself is not.
    x = np.r_[NONE_PID, np.zeros(prob.system.n_params - 6)]
    x[6] = 1e3  # w1_11: a 1e3 V/m small-signal gain through the first unit
    x[6 + 2 * 3] = 1.0  # w2_1
    cert = certify(prob.system, x, np.linspace(0, 6.28, 60), lmi=True)
    assert cert.frozen_local and cert.frozen_stable[0]
    assert not cert.lmi_certified[0]
    assert str(cert.lmi_reason[0]) == "not certified (nonlinear compensator: see sector_certified)"
    assert cert.sector_certified[0]  # the network itself, tanh unit and all
    assert not lmi.feasible(x[None, :])[0]
