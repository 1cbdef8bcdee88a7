import json
import math
import os
from typing import ClassVar

import control as ct
import numpy as np
import pytest

from dualaxis.core.errors import DesignError
from dualaxis.io.design import load_design, save_design
from dualaxis.stability import nominal_stable
from dualaxis.tuning import (
    GainSchedule,
    TuningProblem,
    default_bounds,
    parse_angles,
    tune,
    tune_schedule,
)
from dualaxis.tuning.fitness import Fitness

TABLE1_15 = np.array([2.221e-3, 1.808e-6, 8.251e-4, 9.025e-2, 1.687e-5, 1.637e-3])
CASE4 = np.array([78.9624, 2522.41, 1.0407, 50.7922, 1622.53, 0.6741])


def continuous_step_info(gains, plant):
    """python-control reference: the continuous parallel-PID loop's step metrics."""
    kp, ki, kd = gains
    k, a = plant
    g = ct.tf([k], [1, a, 0])
    c = ct.tf([kd, kp, ki], [1, 0])
    return ct.step_info(ct.feedback(g * c, 1), T=np.linspace(0, 10, 200001))


def test_default_bounds_contain_the_papers_gains():
    p = TuningProblem.paper(15.0, "none")
    b = default_bounds(p.system)
    for gains in (TABLE1_15, CASE4):
        assert np.all(b.contains(gains[None, :]))
    assert b.scale[:6] == ("log",) * 6


@pytest.mark.parametrize(
    "kw",
    [
        {"optimizer": "ep", "generations": 3, "n_parents": 8, "n_offspring": 3},
        {"optimizer": "cmaes", "evaluations": 150},
    ],
)
def test_same_seed_same_run_bit_for_bit(kw):
    p = TuningProblem.paper(15.0, "neural", duration=1.0)
    a = tune(p, seed=5, **kw)
    b = tune(p, seed=5, **kw)
    c = tune(p, seed=6, **kw)
    assert np.array_equal(a.params, b.params)
    assert np.array_equal(a.optimization.history.best, b.optimization.history.best)
    assert not np.array_equal(a.params, c.params)


def test_cmaes_default_budget_and_warm_start_is_never_worse():
    """CMA-ES gets the paper's EP budget by default, and a warm-started run evaluates its
    start, so it can only improve on the design it starts from."""
    p = TuningProblem.paper(15.0, "none", duration=1.0)
    short = tune(p, seed=2, evaluations=300)
    assert 300 <= short.optimization.evaluations < 300 + 3 * short.settings.get("popsize", 100)
    start = short.params[:6]
    warm = tune(
        TuningProblem.paper(15.0, "neural", duration=1.0), seed=2, evaluations=200, warm_start=start
    )
    assert warm.fitness >= short.fitness * (1 - 1e-12)


@pytest.fixture(scope="module")
def tuned_15():
    """The paper's method, paper-sized (EP, 100 parents x 7 offspring, 25 generations) at
    15 deg: without compensator, then the neural one warm-started from it (the pipeline
    of `dualaxis tune --baseline --optimizer ep`)."""
    base = tune(TuningProblem.paper(15.0, "none"), optimizer="ep", seed=1)
    neural = tune(
        TuningProblem.paper(15.0, "neural"), optimizer="ep", seed=1, warm_start=base.params
    )
    return base, neural


def test_tuned_gains_meet_the_spec_on_the_continuous_loop(tuned_15):
    base, _ = tuned_15
    assert base.spec_met()
    g = base.params
    for gains, plant in ((g[:3], (171.2, 13.82)), (g[3:6], (266.15, 12.571))):
        info = continuous_step_info(gains, plant)
        assert info["RiseTime"] < 1.2
        assert info["SettlingTime"] < 2.0
        assert info["Overshoot"] < 5.0
        assert abs(info["SteadyStateValue"] - 1.0) < 1e-9


def test_neural_design_is_certified_and_reduces_contour_error(tuned_15):
    base, neural = tuned_15
    assert neural.certified()
    c = neural.evaluation.certificate
    assert c.g1[0] < 1 and c.g2[0] < 1 and c.g3[0] < 1
    nb, nn = base.evaluation.metrics.contour, neural.evaluation.metrics.contour
    assert nn["max"][0] < nb["max"][0]
    assert nn["iae"][0] < nb["iae"][0]


def test_result_json_and_design_roundtrip(tuned_15, tmp_path):
    _, neural = tuned_15
    d = neural.to_dict()
    text = json.dumps(d, allow_nan=False)  # strict JSON
    back = json.loads(text)
    assert back["seed"] == 1 and back["compensator"] == "neural"
    assert len(back["history"]["best"]) == back["generations"]
    assert set(back["spec"]["x"]) >= {"rise_time", "settling_time", "overshoot", "met"}
    assert back["versions"]["numpy"]
    f = tmp_path / "design.toml"
    save_design(neural.design, f)
    again = load_design(f)
    np.testing.assert_array_equal(again.params, neural.params)


def test_reject_mode_never_returns_an_uncertified_candidate():
    p = TuningProblem.paper(15.0, "neural", duration=1.0)
    rng = np.random.default_rng(0)
    x = p.bounds.to_external(rng.uniform(size=(200, p.bounds.dim)))
    ok = p.feasible(x)
    from dualaxis.stability import certify

    cert = certify(p.system, x, p.scenario.theta)
    assert not np.any(ok & ~cert.paper_certified)
    loose = TuningProblem.paper(15.0, "neural", fitness=Fitness(constraint="penalty"))
    assert np.sum(loose.feasible(x)) >= np.sum(ok)


def test_gain_schedule_interpolates_log_linearly(tmp_path):
    g0 = np.array([1.0, 1e-3, 0.1, 2.0, 1e-2, 0.2])
    g1 = np.array([4.0, 1e-1, 0.4, 8.0, 1e-4, 0.8])
    s = GainSchedule(np.array([0.0, 30.0]), np.vstack([g0, g1]), np.ones(2), np.ones((2, 2), bool))
    mid = s.gains_at(math.radians(15.0))
    np.testing.assert_allclose(mid, np.sqrt(g0 * g1), rtol=1e-12)  # geometric mean
    np.testing.assert_allclose(s.gains_at(math.radians(-10.0)), g0)  # clamped
    f = tmp_path / "schedule.json"
    s.to_json(f)
    back = GainSchedule.from_json(f)
    np.testing.assert_allclose(back.gains_at(math.radians(7.0)), s.gains_at(math.radians(7.0)))
    s.to_csv(tmp_path / "t.csv")
    rows = (tmp_path / "t.csv").read_text().splitlines()
    assert rows[0].startswith("angle_deg,kp_x") and len(rows) == 3
    with pytest.raises(DesignError, match="increase"):
        GainSchedule(np.array([0.0, 0.0]), np.vstack([g0, g1]), np.ones(2), np.ones((2, 2), bool))


def test_schedule_is_the_same_with_one_or_two_workers():
    kw = {"optimizer": "ep", "generations": 2, "n_parents": 6, "n_offspring": 2}
    kw |= {"duration": 1.0, "seed": 3}
    s1, r1 = tune_schedule([0.0, 45.0], workers=1, **kw)
    s2, r2 = tune_schedule([0.0, 45.0], workers=2, **kw)
    np.testing.assert_array_equal(s1.gains, s2.gains)
    # The per-angle results: fields agree with their dict (results.json) and the table.
    assert [r.angle_deg for r in r1] == [0.0, 45.0] == [r.angle_deg for r in r2]
    for a, b, gains in zip(r1, r2, s1.gains, strict=True):
        d = a.to_dict()
        assert d["angle_deg"] == a.angle_deg and d["seed"] == a.seed
        assert list(d["params"].values()) == a.params.tolist()
        np.testing.assert_array_equal(a.params[:6], gains)
        np.testing.assert_array_equal(a.params, b.params)
        assert d["fitness"]["O_bar"] == a.fitness
        assert (d["spec"]["x"]["met"], d["spec"]["y"]["met"]) == (a.spec_met_x, a.spec_met_y)
        assert d["spec"]["met"] == a.spec_met and d["certified"] == a.certified
        assert d["run_time"] == a.run_time > 0
    np.testing.assert_array_equal(s1.fitness, [r.fitness for r in r1])
    np.testing.assert_array_equal(s1.spec_met, [[r.spec_met_x, r.spec_met_y] for r in r1])


class InProcessPool:
    """A stand-in for ``ProcessPoolExecutor``: runs each job at once in this process and
    records the order of submission and the initializer with its arguments."""

    submitted: ClassVar[list[float]] = []
    made: ClassVar[dict] = {}

    def __init__(self, *args, initializer=None, initargs=(), **kwargs):
        InProcessPool.made.update(initializer=initializer, initargs=initargs)

    def submit(self, fn, job):
        from concurrent.futures import Future

        InProcessPool.submitted.append(job["angle_deg"])
        fut: Future = Future()
        fut.set_result(fn(job))
        return fut

    def shutdown(self, wait=True, cancel_futures=False):
        pass


def test_schedule_hands_out_the_costliest_angles_first_and_returns_them_in_order(monkeypatch):
    """Angles with an uncommanded axis (scored on a step of its own: one more simulation
    per candidate) go to the workers first; the results come back in angle order, equal
    to the one-worker run."""
    from dualaxis.tuning import schedule as sched_mod

    submitted = InProcessPool.submitted
    submitted.clear()
    kw = {"optimizer": "ep", "generations": 1, "n_parents": 4, "n_offspring": 2}
    kw |= {"duration": 0.5, "seed": 5}
    angles = [-90.0, -30.0, 0.0, 45.0, 90.0]
    s1, _ = tune_schedule(angles, workers=1, **kw)
    monkeypatch.setattr(sched_mod, "ProcessPoolExecutor", InProcessPool)
    s2, r2 = tune_schedule(angles, workers=2, **kw)
    assert submitted == [-90.0, 0.0, 90.0, -30.0, 45.0]
    assert [r.angle_deg for r in r2] == angles
    np.testing.assert_array_equal(s1.gains, s2.gains)
    submitted.clear()
    tune_schedule(angles, workers=2, fitness=Fitness(uncommanded="hold"), **kw)
    assert submitted == angles  # no extra simulation: angle order


def test_idle_workers_cpus_are_lent_to_the_angles_still_running():
    """Once fewer angles are left than the schedule's CPUs (its workers), each running
    angle gets the idle CPUs' kernel threads (at most the cap); before that, one each."""
    from concurrent.futures import Future
    from types import SimpleNamespace

    from dualaxis.tuning.schedule import _lend_idle_cpus

    def futures(done: int, left: int) -> list[Future]:
        out = [Future() for _ in range(done + left)]
        for f in out[:done]:
            f.set_result(None)
        return out

    for cpus, done, left, cap, want in [
        (2, 10, 3, 8, 1),  # more left than CPUs: one each
        (2, 11, 2, 8, 1),  # as many
        (2, 12, 1, 8, 2),
        (2, 12, 1, 1, 1),  # the cap: DUALAXIS_THREADS=1 in the main process
        (4, 5, 3, 8, 1),
        (4, 6, 2, 8, 2),
        (4, 7, 1, 8, 4),
        (4, 7, 1, 3, 3),
        (4, 0, 2, 8, 2),  # fewer angles than workers from the start
        (3, 13, 0, 8, 5),  # nothing left: unchanged
    ]:
        share = SimpleNamespace(value=5)
        _lend_idle_cpus(share, futures(done, left), cpus, cap)
        assert share.value == want, (cpus, done, left, cap)


def test_a_worker_follows_the_threads_lent_to_it_and_gets_the_same_result(monkeypatch):
    """The worker's tune callback sets the kernel's thread count from the shared value
    each generation; the tuned parameters are the same bits on one thread or two."""
    from types import SimpleNamespace

    import dualaxis.simulation.kernel as kernel_mod
    from dualaxis.simulation.kernel.threads import get_threads, set_threads
    from dualaxis.tuning import schedule as sched_mod

    job = {
        "angle_deg": 30.0,
        "seed": 4,
        "problem": {"compensator": "none", "duration": 0.5, "fitness": Fitness()},
        # 80 offspring a generation: two kernel blocks on two threads.
        "tune": {"optimizer": "ep", "generations": 3, "n_parents": 40, "n_offspring": 2},
    }
    launches: list[tuple[int, int]] = []
    run_blocks = kernel_mod.run_blocks

    def spy(call, n_blocks, threads):
        launches.append((n_blocks, threads))
        return run_blocks(call, n_blocks, threads)

    monkeypatch.setattr(kernel_mod, "run_blocks", spy)
    saved = get_threads()
    try:
        set_threads(1)
        alone = sched_mod._tune_one(job)  # the main process: no share, threads untouched
        assert get_threads() == 1 and all(t == 1 for _, t in launches)
        launches.clear()
        monkeypatch.setattr(sched_mod, "_THREAD_SHARE", SimpleNamespace(value=2))
        lent = sched_mod._tune_one(job)
        assert get_threads() == 2
    finally:
        set_threads(saved)
    assert any(n > 1 and t == 2 for n, t in launches), launches  # on both threads
    np.testing.assert_array_equal(alone.params, lent.params)
    assert alone.fitness == lent.fitness


def test_schedule_workers_get_the_share_and_the_main_process_lends_it(monkeypatch):
    """The pool's initializer hands each worker the shared thread count (starting at the
    schedule's CPUs per angle) and registers the quick exit; the main process revisits
    the share after every finished angle, with its own thread count as the cap."""
    import atexit
    import gc

    from dualaxis.core import exit_freeze
    from dualaxis.simulation.kernel import threads as threads_mod
    from dualaxis.tuning import schedule as sched_mod

    made = InProcessPool.made
    lent: list = []
    registered: list = []
    monkeypatch.setattr(atexit, "register", registered.append)
    monkeypatch.setattr(exit_freeze, "_REGISTERED", [])
    monkeypatch.setattr(sched_mod.signal, "signal", lambda *args: None)  # keep pytest's Ctrl-C
    monkeypatch.setattr(sched_mod, "ProcessPoolExecutor", InProcessPool)
    monkeypatch.setattr(
        sched_mod, "_lend_idle_cpus", lambda share, futs, w, cap: lent.append((share, w, cap))
    )
    monkeypatch.setattr(sched_mod, "_THREAD_SHARE", None)
    # The cap is the main process's own thread count, read before the workers'
    # single-thread environment is set.
    monkeypatch.setattr(threads_mod, "_THREADS", None)
    monkeypatch.setenv("DUALAXIS_THREADS", "3")
    kw = {"optimizer": "ep", "generations": 1, "n_parents": 4, "n_offspring": 2}
    tune_schedule([0.0, 30.0, 60.0], workers=2, duration=0.5, seed=1, **kw)
    share, parent, counts = made["initargs"]
    assert parent == os.getpid()  # the workers watch this process (issue 20.10)
    assert len(counts) == 3  # one evaluation counter per angle (progress, issue 20.8)
    assert share.value == 1  # 3 angles on 2 CPUs: one thread each to start with
    assert lent == [(share, 2, 3)] * 3
    made["initializer"](share)
    assert sched_mod._THREAD_SHARE is share and registered == [gc.freeze]
    lent.clear()
    tune_schedule([0.0, 30.0], workers=4, duration=0.5, seed=1, **kw)
    assert made["initargs"][0].value == 2  # 2 angles on 4 CPUs: two threads each
    assert [(w, cap) for _, w, cap in lent] == [(4, 3)] * 2


def test_the_filter_without_a_certificate_is_nominal_stability():
    """TuningProblem.feasible of a problem without compensator parameters (no
    certificate to check) keeps exactly the nominally stable, finite candidates."""
    problem = TuningProblem.paper(15.0, "none")
    rng = np.random.default_rng(8)
    lo, hi = problem.bounds.lower, problem.bounds.upper
    x = np.exp(rng.uniform(np.log(lo), np.log(hi), (800, lo.size)))
    x[:3] = np.nan
    with np.errstate(all="ignore"):
        ref = np.all(nominal_stable(problem.system, np.nan_to_num(x)), axis=1)
    ref[:3] = False
    got = problem.feasible(x)
    assert np.array_equal(got, ref) and 0 < np.sum(got) < x.shape[0]


@pytest.mark.parametrize("certificate", ["paper", "loop"])
def test_the_screen_switched_off_gives_the_same_verdicts_and_the_same_tune(certificate):
    """``TuningProblem(screen=False)`` filters with plain nominal_stable and certify: the
    same feasible rows as the screen on random candidates, and the same tuned bits."""
    from dataclasses import replace

    on = TuningProblem.paper(15.0, "neural", duration=0.5)
    on = replace(on, fitness=replace(on.fitness, certificate=certificate))
    off = replace(on, screen=False)
    rng = np.random.default_rng(3)
    lo, hi = on.bounds.lower, on.bounds.upper
    x = rng.uniform(lo, hi, (300, lo.size)) * 10.0 ** rng.uniform(-6, 0, (300, 1))
    x[:, :6] = np.exp(rng.uniform(np.log(lo[:6]), np.log(hi[:6]), (300, 6)))  # gains: log
    with np.errstate(all="ignore"):
        verdicts = on.feasible(x)
        assert np.array_equal(verdicts, off.feasible(x))
    assert 10 < verdicts.sum() < 290  # both outcomes are exercised
    a = tune(on, seed=4, evaluations=120)
    b = tune(off, seed=4, evaluations=120)
    assert np.array_equal(a.params, b.params)


def test_schedule_refuses_options_tune_does_not_take():
    """An option outside TuneOptions is one clear error, not a TypeError in a worker."""
    with pytest.raises(DesignError, match=r"unknown option.*callback"):
        tune_schedule([0.0], callback=print)  # type: ignore[call-arg]


def test_parse_angles():
    np.testing.assert_allclose(parse_angles("-90:90:15"), np.arange(-90, 91, 15))
    np.testing.assert_allclose(parse_angles("30,0,15"), [0, 15, 30])
    for bad in ("a:b:c", "0:90:0", "0,0", "0:400:100"):
        with pytest.raises(DesignError):
            parse_angles(bad)


def test_bad_tune_options():
    p = TuningProblem.paper(15.0, "none")
    with pytest.raises(DesignError, match="seed"):
        tune(p, seed=-1)
    with pytest.raises(DesignError, match="generations"):
        tune(p, generations=0)
    with pytest.raises(DesignError, match="popsize"):
        tune(p, optimizer="ep", popsize=10)
    with pytest.raises(DesignError, match="evaluations"):
        tune(p, evaluations=0)
    with pytest.raises(DesignError, match="optimizer"):
        tune(p, optimizer="nelder-mead")


# ----------------------------------------------------------------------------- integral time


def test_idealised_bounds_are_exactly_as_before():
    """The paper's reproduction searches the same box as ever: three independent log
    ranges per axis, no integral-time coupling."""
    from dualaxis.optim import Bounds
    from dualaxis.tuning import IntegralTimeBounds

    for platform in ("paper-xy-ideal", "watch-polisher"):
        b = TuningProblem.paper(15.0, "none", platform=platform).bounds
        assert type(b) is Bounds and not isinstance(b, IntegralTimeBounds)
        np.testing.assert_array_equal(b.lower, [1e-4, 1e-7, 1e-5] * 2)
        np.testing.assert_array_equal(b.upper, [1e3, 1e4, 1e2] * 2)


def test_the_default_form_follows_the_platform():
    from dualaxis.tuning import default_form

    assert default_form("paper-xy") == "i-pd"  # bounded Ti: no PI zero on the reference
    assert default_form("paper-xy-ideal") == default_form("watch-polisher") == "parallel"
    assert TuningProblem.paper(15.0, "none", platform="paper-xy").system.controller_x.form == "i-pd"
    assert TuningProblem.paper(15.0, "none").system.controller_x.form == "parallel"
    p = TuningProblem.paper(15.0, "none", platform="paper-xy", form="parallel")
    assert p.system.controller_y.form == "parallel"  # an explicit form is kept


def test_realistic_bounds_search_the_integral_time():
    from dualaxis.tuning import IntegralTimeBounds, integral_time_range

    # the kp floor's closed form is the rigid plant's |G| (the bounds read the design's)
    b = TuningProblem.paper(15.0, "none", platform="paper-xy-rigid").bounds
    assert isinstance(b, IntegralTimeBounds)
    # by hand: 4 / (2 pi / (20 h)) = 40 h / pi at h = 1 ms; 3 s run / 3
    assert b.ti_lower == pytest.approx(0.04 / math.pi, rel=1e-15)
    assert b.ti_upper == 1.0
    assert integral_time_range(2e-3, 6.0) == pytest.approx((0.08 / math.pi, 2.0), rel=1e-15)
    # kp floor 1 / |G(j 4/Ti_max)| = 4 |4j + a| / K by hand: 336 V/m (X), 198 V/m (Y)
    assert b.lower[0] == pytest.approx(4 * math.hypot(4, 13.82) / 0.1712, rel=1e-12)
    assert b.lower[3] == pytest.approx(4 * math.hypot(4, 12.571) / 0.26615, rel=1e-12)
    assert b.upper[0] == 1e3 and b.lower[2] == 1e-5 and b.upper[2] == 1e2  # kd as before
    u = np.random.default_rng(1).uniform(size=(500, 6))
    x = b.to_external(u)
    ti = x[:, [0, 3]] / x[:, [1, 4]]
    assert np.all((ti >= b.ti_lower * (1 - 1e-12)) & (ti <= b.ti_upper * (1 + 1e-12)))
    assert np.all(b.contains(x))
    np.testing.assert_allclose(b.to_internal(x), u, atol=1e-12)
    # the unit-box corners are the Ti bounds themselves
    corner = b.to_external(np.array([[0.5, 0.0, 0.5, 0.5, 1.0, 0.5]]))[0]
    assert corner[0] / corner[1] == pytest.approx(b.ti_lower, rel=1e-12)
    assert corner[3] / corner[4] == pytest.approx(b.ti_upper, rel=1e-12)
    # today's tuned ratio ki/kp = 1.5e-6 1/s (Ti = 6.7e5 s: PD in all but name) is outside
    inside = np.array([[400.0, 800.0, 20.0, 400.0, 800.0, 20.0]])  # Ti = 0.5 s
    assert b.contains(inside)[0]
    pd_like = inside.copy()
    pd_like[0, 1] = 400.0 * 1.5e-6
    assert not b.contains(pd_like)[0]
    slow = inside / 100.0  # kp = 4 V/m, Ti still 0.5 s: an integral-dominated loop
    assert not b.contains(slow)[0]
    with pytest.raises(DesignError, match="no meaningful integral action"):
        integral_time_range(0.1, 3.0)  # 40 h / pi = 1.27 s > 1 s


def test_an_integral_time_in_the_box_rejects_a_drive_offset_within_the_run():
    """paper-xy's X axis, a PID inside the box (kp = 400 V/m, kd = 20 V s/m), a 10 mV
    constant offset at the drive input: with Ti inside the box the error it leaves is
    under 5 % of the PD's d / kp (25 um) at the end of the 3 s run; with today's PD-like
    Ti it is all still there. Continuous loop, python-control."""
    b = TuningProblem.paper(15.0, "none", platform="paper-xy").bounds
    g = ct.tf([0.1712], [1.0, 13.82, 0.0])  # m/V
    kp, kd, d = 400.0, 20.0, 0.01
    t = np.linspace(0.0, 3.0, 30001)
    pd_error = d / kp

    def offset_error(ti):
        c = ct.tf([kd, kp, kp / ti], [1.0, 0.0])
        assert np.all(np.real(ct.poles(ct.feedback(g * c, 1))) < 0)
        # position error caused by the offset: y = G/(1 + G C) d (reference at rest)
        return ct.forced_response(ct.feedback(g, c), T=t, U=np.full_like(t, d)).outputs

    for ti in (0.2, 0.5, 0.99 * b.ti_upper):
        assert b.contains(np.array([[kp, kp / ti, kd] * 2]))[0]
        e = offset_error(ti)
        assert abs(e[-1]) < 0.05 * pd_error, ti
        assert np.max(np.abs(e)) < pd_error  # and its peak stays below the PD's error
    assert offset_error(1.0 / 1.5e-6)[-1] > 0.9 * pd_error


@pytest.mark.parametrize("workers", [1, 2])
def test_schedule_reports_evaluations_while_the_angles_run(workers):
    """Progress within an angle (issue 20.8): ``on_evaluations`` sees the evaluations
    done so far, never decreasing, up to what the angles spent; the workers report theirs
    through shared counters. The results are those of a run without it."""
    seen: list[int] = []
    kw = {"compensator": "none", "evaluations": 60, "seed": 2, "workers": workers}
    sched, results = tune_schedule([0.0, 30.0], on_evaluations=seen.append, **kw)
    spent = sum(int(r.summary["evaluations"]) for r in results)
    assert seen and seen == sorted(seen) and 0 < seen[-1] <= spent
    if workers == 1:  # every generation, in this process
        assert seen[-1] == spent and len(seen) >= 4
    plain, _ = tune_schedule([0.0, 30.0], **kw)
    assert np.array_equal(plain.gains, sched.gains)
