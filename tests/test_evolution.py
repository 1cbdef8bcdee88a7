"""Tests of the ask/tell optimisers (EP after the paper, CMA-ES through pycma).

References are closed forms (sphere and Rosenbrock optima, log10 maps), brute-force
re-implementations (tournament wins) and properties that a broken feature violates
(feasibility of every evaluated candidate, bit-for-bit reproducibility).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dualaxis.errors import DesignError
from dualaxis.evolution import (
    CMAES,
    OPTIMIZERS,
    Bounds,
    EvolutionaryProgramming,
    make_optimizer,
    reflect_unit,
    run,
    tournament_select,
)

D = 16


def sphere(centre):
    return lambda x: -np.sum((x - centre) ** 2, axis=1)


def rosenbrock(x):
    """Negated Rosenbrock: maximum 0 at x = (1, ..., 1)."""
    return -np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


def box(d=D, lo=-2.0, hi=2.0):
    return Bounds(np.full(d, lo), np.full(d, hi))


# --------------------------------------------------------------------------- Bounds


def test_log_and_linear_maps_closed_form():
    b = Bounds([1e-7, -1.0], [1e-1, 3.0], scale=("log", "linear"))
    # log10(1e-5) is 2 of the 6 decades above 1e-7; -1 + 0.25 * 4 = 0.
    np.testing.assert_allclose(b.to_internal([1e-5, 0.0]), [1 / 3, 0.25], rtol=1e-14)
    np.testing.assert_allclose(b.to_external([0.5, 0.5]), [1e-4, 1.0], rtol=1e-14)
    # The faces map exactly onto the bounds.
    assert np.array_equal(b.to_external([[0.0, 0.0], [1.0, 1.0]]), [[1e-7, -1.0], [1e-1, 3.0]])


@settings(max_examples=50, deadline=None)
@given(
    lo=st.floats(1e-9, 1e3),
    decades=st.floats(0.1, 12),
    u=st.lists(st.floats(-0.5, 1.5), min_size=2, max_size=2),
)
def test_roundtrip(lo, decades, u):
    b = Bounds([lo, -lo], [lo * 10**decades, lo * 10**decades], scale=["log", "linear"])
    ua = np.array(u)
    x = b.to_external(ua)
    np.testing.assert_allclose(b.to_internal(x), ua, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.to_external(b.to_internal(x)), x, rtol=1e-9)
    if np.all((ua > 1e-9) & (ua < 1 - 1e-9)) or np.any((ua < -1e-9) | (ua > 1 + 1e-9)):
        assert bool(b.contains(x)) == bool(np.all((ua >= 0) & (ua <= 1)))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lower": [1.0], "upper": [1.0]}, "lower < upper"),
        ({"lower": [0.0], "upper": [1.0], "scale": "log"}, "lower > 0"),
        ({"lower": [0.0], "upper": [1.0], "scale": "ln"}, "scale"),
        ({"lower": [0.0, 0.0], "upper": [1.0]}, "equal length"),
        ({"lower": [0.0], "upper": [math.inf]}, "finite"),
        ({"lower": [0.0], "upper": [1.0], "names": ["kp", "ki"]}, "names"),
    ],
)
def test_bounds_validation(kwargs, match):
    with pytest.raises(DesignError, match=match):
        Bounds(**kwargs)


def test_bounds_error_names_dimension():
    with pytest.raises(DesignError, match=r"bounds\.ki_x"):
        Bounds([1.0, 0.0], [2.0, 1.0], scale="log", names=["kp_x", "ki_x"])


def test_reflect_unit():
    u = np.array([0.3, 1.2, -0.3, 2.5, -1.7, 1.0, 0.0, 7.25])
    np.testing.assert_allclose(reflect_unit(u), [0.3, 0.8, 0.3, 0.5, 0.3, 1.0, 0.0, 0.75])


def test_initial_parents_uniform_in_log10():
    """Step (i) draws uniformly in the internal box: half the parents below the geometric mean."""
    b = Bounds([1e-7, 0.0], [1e-1, 1.0], scale=("log", "linear"))
    opt = EvolutionaryProgramming(b, n_parents=2000, n_opponents=5, seed=3)
    x = opt.ask()
    assert x.shape == (2000, 2) and np.all(b.contains(x))
    frac_low = np.mean(x[:, 0] < 1e-4)
    assert abs(frac_low - 0.5) < 0.05  # linear sampling would give 0.001
    assert abs(np.mean(x[:, 1] < 0.5) - 0.5) < 0.05


# --------------------------------------------------------------------------- convergence


def test_ep_sphere_16d():
    centre = np.linspace(-1.5, 1.5, D)
    res = run(
        EvolutionaryProgramming(box(), n_parents=20, seed=1), sphere(centre), max_generations=500
    )
    assert res.stop_reason.startswith("fitness spread")
    assert np.max(np.abs(res.x - centre)) < 1e-2
    assert res.fitness > -1e-4
    assert res.generation < 200


def test_ep_rosenbrock_16d():
    """EP with one isotropic σ crawls along the valley, but gets there (paper-sized settings)."""
    opt = EvolutionaryProgramming(box(), n_parents=20, xi=0.0, seed=1)
    res = run(opt, rosenbrock, max_generations=4000)
    assert res.history.best[0] < -100.0
    assert res.fitness > -1.0  # below the local minimum near x0 = -1 (f ≈ 3.99)
    assert np.all(np.abs(res.x - 1.0) < 1.0)


def test_cmaes_sphere_and_rosenbrock_16d():
    centre = np.linspace(-1.5, 1.5, D)
    res = run(CMAES(box(), seed=1), sphere(centre), max_generations=1000)
    assert np.max(np.abs(res.x - centre)) < 1e-2 and res.fitness > -1e-4
    res = run(CMAES(box(), seed=1), rosenbrock, max_generations=3000)
    assert res.fitness > -1e-4
    assert np.max(np.abs(res.x - 1.0)) < 1e-2
    assert res.evaluations < 20000


def test_comma_selection_converges_and_differs_from_plus():
    centre = np.full(D, 0.5)
    plus = run(
        EvolutionaryProgramming(box(), n_parents=20, seed=4), sphere(centre), max_generations=400
    )
    comma = run(
        EvolutionaryProgramming(box(), n_parents=20, selection="comma", seed=4),
        sphere(centre),
        max_generations=400,
    )
    assert comma.fitness > -1e-3
    assert not np.array_equal(plus.history.best, comma.history.best)
    # Plus selection is elitist: the parents' best never gets worse; comma's may.
    assert np.all(np.diff(plus.history.best) >= 0)
    assert np.all(plus.history.best == plus.history.best_so_far)


# --------------------------------------------------------------------------- stopping


@pytest.mark.parametrize("name", ["ep", "cmaes"])
def test_constant_fitness_stops_at_generation_1(name):
    opt = make_optimizer(name, box(4), seed=0)
    res = run(opt, lambda x: np.full(x.shape[0], 0.7), max_generations=50)
    assert res.generation == 1
    assert opt.stop() and "xi" in res.stop_reason


def test_spread_fitness_does_not_stop_and_xi_is_the_threshold():
    opt = EvolutionaryProgramming(box(4), n_parents=10, seed=0)
    x = opt.ask()
    f = sphere(np.zeros(4))(x)
    opt.tell(x, f)
    assert not opt.stop()
    assert np.ptp(f) > 1e-5
    # Spread just under xi stops, just over does not.
    for spread, stops in ((0.9e-5, True), (1.1e-5, False)):
        o = EvolutionaryProgramming(box(4), n_parents=10, seed=0)
        x = o.ask()
        o.tell(x, 0.5 + np.linspace(0.0, spread, x.shape[0]))
        assert o.stop() is stops


def test_budgets():
    opt = EvolutionaryProgramming(box(4), n_parents=10, max_evaluations=500, xi=0, seed=0)
    res = run(opt, sphere(np.zeros(4)), max_generations=None)
    # 10 initial + 70 per generation: the budget is crossed in generation 8.
    assert res.generation == 8 and res.evaluations == 500 and "max_evaluations" in res.stop_reason
    opt = EvolutionaryProgramming(box(4), n_parents=10, max_generations=3, xi=0, seed=0)
    assert run(opt, sphere(np.zeros(4)), max_generations=None).generation == 3


def test_run_limit_is_resumable_and_callback():
    seen = []
    opt = EvolutionaryProgramming(box(4), n_parents=10, xi=0, seed=0)
    res = run(opt, sphere(np.zeros(4)), max_generations=5, callback=seen.append)
    assert res.generation == 5 and "run: max_generations" in res.stop_reason
    assert [r.generation for r in seen] == [1, 2, 3, 4, 5]
    assert not opt.stop()
    res = run(opt, sphere(np.zeros(4)), max_generations=None, callback=lambda r: r.generation >= 7)
    assert res.generation == 7 and res.stop_reason == "callback requested stop"


# --------------------------------------------------------------------------- feasibility


@pytest.mark.parametrize("name", ["ep", "cmaes"])
def test_infeasible_offspring_never_evaluated(name):
    """A hook rejecting half of the box (x0 + x1 < 0): nothing evaluated is infeasible."""
    calls = {"rejected": 0}

    def feasible(x):
        ok = x[:, 0] + x[:, 1] >= 0.0
        calls["rejected"] += int(np.sum(~ok))
        return ok

    evaluated = []

    def fitness(x):
        evaluated.append(x.copy())
        return sphere(np.full(D, -0.5))(x)  # the optimum is infeasible: pressure on the face

    settings_ = {"n_parents": 20} if name == "ep" else {}
    opt = make_optimizer(name, box(), feasible=feasible, seed=2, **settings_)
    res = run(opt, fitness, max_generations=60)
    allx = np.concatenate(evaluated)
    assert np.all(allx[:, 0] + allx[:, 1] >= 0.0)
    assert res.discarded == calls["rejected"] > 100
    assert res.history.discarded.sum() == res.discarded
    # Resampling keeps the population (almost) full.
    nominal = 20 * 7 if name == "ep" else opt.popsize
    sizes = np.array([x.shape[0] for x in evaluated[1:]])
    assert sizes.mean() > 0.99 * nominal
    # The constrained optimum is on the face x0 + x1 = 0.
    assert abs(res.x[0] + res.x[1]) < 0.05


def test_no_feasible_initial_candidate_is_an_error():
    opt = EvolutionaryProgramming(box(3), feasible=lambda x: np.zeros(x.shape[0], bool), seed=0)
    with pytest.raises(DesignError, match="no feasible initial candidate"):
        opt.ask()


def test_feasible_hook_shape_checked():
    opt = EvolutionaryProgramming(box(3), feasible=lambda x: True, seed=0)
    with pytest.raises(DesignError, match="feasible must return"):
        opt.ask()


# --------------------------------------------------------------------------- tournament


def brute_force_wins(f, opponents):
    return np.array([sum(f[i] > f[j] for j in opp) for i, opp in enumerate(opponents)])


def test_tournament_full_round_robin_is_ranking():
    rng = np.random.default_rng(0)
    for _ in range(20):
        f = rng.standard_normal(30)
        sel = tournament_select(f, 10, 29, rng)
        assert np.array_equal(sel, np.argsort(-f)[:10])


def test_tournament_hand_made_ties_and_nan():
    rng = np.random.default_rng(0)
    # Round robin: wins = number strictly lower -> [0, 0, 2, 3, 3]; ties by fitness, then index.
    assert np.array_equal(tournament_select([1, 1, 2, 3, 3], 3, 4, rng), [3, 4, 2])
    # NaN is -inf: it beats nothing and loses to everything finite.
    assert np.array_equal(tournament_select([np.nan, 0.0, -5.0], 3, 2, rng), [1, 2, 0])
    assert np.array_equal(tournament_select([-np.inf, np.nan, 1.0], 1, 2, rng), [2])


@settings(max_examples=40, deadline=None)
@given(
    m=st.integers(2, 60),
    q=st.integers(1, 12),
    seed=st.integers(0, 2**31),
)
def test_tournament_best_always_survives(m, q, seed):
    rng = np.random.default_rng(seed)
    f = rng.standard_normal(m)
    sel = tournament_select(f, max(1, m // 7), q, rng)
    assert sel[0] == np.argmax(f)
    assert len(set(sel.tolist())) == sel.size


def test_tournament_wins_match_brute_force():
    """Reproduce the opponents from the same stream and count wins independently."""
    m, q = 50, 6
    # Many ties (and invalid -inf members): a tie is not a win.
    f = np.random.default_rng(1).integers(0, 4, m).astype(float)
    f[::9] = -np.inf
    sel = tournament_select(f, m, q, np.random.default_rng(7))
    # Re-draw the opponents exactly as the implementation documents (others, no repeats).
    from dualaxis.evolution import _random_subsets

    j = _random_subsets(m, m - 1, q, np.random.default_rng(7))
    opp = j + (j >= np.arange(m)[:, None])
    assert all(i not in row and len(set(row)) == q for i, row in enumerate(opp.tolist()))
    wins = brute_force_wins(f, opp)
    order = sorted(range(m), key=lambda i: (-wins[i], -f[i], i))
    assert np.array_equal(sel, order)


def test_opponents_are_uniform():
    from dualaxis.evolution import _random_subsets

    rng = np.random.default_rng(5)
    for n, q in ((40, 3), (6, 4)):  # rejection path and argpartition path
        j = _random_subsets(40000, n, q, rng)
        counts = np.bincount(j.ravel(), minlength=n) / j.size
        assert np.all(np.abs(counts - 1 / n) < 0.01)
        assert np.all(np.sort(j, axis=1)[:, 1:] != np.sort(j, axis=1)[:, :-1])


# --------------------------------------------------------------------------- σ adaptation


def _far_start(adapt_sigma, seed):
    b = Bounds(np.zeros(D), np.ones(D))
    init = 0.1 + 0.01 * np.random.default_rng(123).random((20, D))
    opt = EvolutionaryProgramming(
        b,
        n_parents=20,
        sigma0=0.01,
        adapt_sigma=adapt_sigma,
        initial_population=init,
        xi=0.0,
        seed=seed,
    )
    return run(opt, sphere(np.full(D, 0.9)), max_generations=400)


def test_sigma_grows_then_shrinks_and_beats_fixed_sigma():
    for seed in (0, 1):
        ada = _far_start(True, seed).history
        fixed = _far_start(False, seed).history
        # Far from the optimum σ grows well beyond sigma0, near it it collapses below.
        assert ada.sigma[:40].max() > 10 * 0.01
        assert ada.sigma[-1] < 1e-4
        assert np.all(fixed.sigma == fixed.sigma[0]) and abs(fixed.sigma[0] - 0.01) < 1e-15
        target = -1e-3
        g_ada = np.flatnonzero(ada.best > target)[0] + 1
        hit = np.flatnonzero(fixed.best > target)
        g_fixed = hit[0] + 1 if hit.size else math.inf
        assert 3 * g_ada < g_fixed
        assert ada.best[-1] > -1e-9 > fixed.best[-1]


def test_sigma_floors_and_ceiling():
    b = box(4)
    opt = EvolutionaryProgramming(b, n_parents=10, sigma_min=1e-3, sigma_max=0.2, xi=0.0, seed=0)
    h = run(opt, sphere(np.zeros(4)), max_generations=300).history
    assert np.all(h.sigma_min >= 1e-3) and np.all(h.sigma_max <= 0.2)
    assert h.sigma_min[-1] == 1e-3  # converged: the floor is what holds σ up


def test_alpha_floor_prevents_the_literal_freeze():
    """α ~ N(0, Δσ²) with Δσ = 0 freezes σ forever; the floor keeps it adapting."""
    b = box(4)
    frozen = EvolutionaryProgramming(b, n_parents=10, delta_sigma0=0.0, alpha_std_min=0.0, seed=0)
    h = run(frozen, sphere(np.zeros(4)), max_generations=30).history
    assert np.all(h.sigma_min == 0.1) and np.all(h.sigma_max == 0.1)
    alive = EvolutionaryProgramming(b, n_parents=10, delta_sigma0=0.0, seed=0)
    h = run(alive, sphere(np.zeros(4)), max_generations=30).history
    assert h.sigma[-1] < 0.01


# --------------------------------------------------------------------------- reproducibility


def _history_arrays(res):
    h = res.history
    return [getattr(h, k) for k in h.__dataclass_fields__] + [res.x]


@pytest.mark.parametrize("name", ["ep", "cmaes"])
def test_same_seed_same_run_bit_for_bit(name):
    def go(seed, disturb):
        def fitness(x):
            if disturb:  # a fitness that uses the global numpy RNG must not matter
                np.random.seed(int(disturb))  # noqa: NPY002
                np.random.rand(10)  # noqa: NPY002
            return rosenbrock(x)

        kw = {"n_parents": 15} if name == "ep" else {}
        feasible = lambda x: x[:, 2] < 1.5  # noqa: E731 - exercises resampling draws too
        opt = make_optimizer(name, box(6), seed=seed, feasible=feasible, xi=0, **kw)
        return run(opt, fitness, max_generations=40)

    a, b, c = go(11, 0), go(11, 5), go(12, 0)
    assert all(
        np.array_equal(u, v) for u, v in zip(_history_arrays(a), _history_arrays(b), strict=True)
    )
    assert not np.array_equal(a.history.best, c.history.best)
    assert not np.array_equal(a.x, c.x)


# --------------------------------------------------------------------------- log scale


@pytest.mark.parametrize("name", ["ep", "cmaes"])
def test_log_dimension_optimum_at_1e_minus_5(name):
    b = Bounds([1e-7, -1.0, -1.0], [1e-1, 1.0, 1.0], scale=("log", "linear", "linear"))

    def fitness(x):  # relative error: as sharp in the 1e-5 decade as anywhere
        return -(((x[:, 0] - 1e-5) / 1e-5) ** 2 + np.sum((x[:, 1:] - 0.3) ** 2, axis=1))

    kw = {"n_parents": 20} if name == "ep" else {}
    res = run(make_optimizer(name, b, seed=0, **kw), fitness, max_generations=200)
    assert abs(res.x[0] / 1e-5 - 1.0) < 1e-2
    assert res.stop_reason.startswith("fitness spread")


# --------------------------------------------------------------------------- interface


def test_registry_and_settings():
    assert set(OPTIMIZERS) == {"ep", "cmaes"}
    assert isinstance(make_optimizer("EP", box(3)), EvolutionaryProgramming)
    assert isinstance(make_optimizer("cmaes", box(3), popsize=9), CMAES)
    assert make_optimizer("cmaes", box(3), popsize=9).ask().shape == (9, 3)
    assert make_optimizer("ep", box(3), n_parents=7).ask().shape == (7, 3)
    with pytest.raises(DesignError, match="optimizer must be one of"):
        make_optimizer("ga", box(3))
    with pytest.raises(DesignError, match="no setting 'parents'"):
        make_optimizer("ep", box(3), parents=5)
    with pytest.raises(DesignError, match=r"cmaes\.options\.seed"):
        make_optimizer("cmaes", box(3), options={"seed": 3})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_parents": 1}, "ep.n_parents"),
        ({"r": 1.0}, "ep.r"),
        ({"r": 5.5}, "ep.r"),
        ({"sigma0": 0.0}, "ep.sigma0"),
        ({"selection": "best"}, "ep.selection"),
        ({"boundary": "wrap"}, "ep.boundary"),
        ({"n_parents": 3, "n_offspring": 1, "n_opponents": 6}, "ep.n_opponents"),
        ({"sigma_update": "never"}, "ep.sigma_update"),
        ({"initial_population": np.full((2, 3), 9.0)}, "inside the bounds"),
        ({"xi": -1.0}, "ep.xi"),
    ],
)
def test_ep_setting_validation(kwargs, match):
    with pytest.raises(DesignError, match=match):
        EvolutionaryProgramming(box(3), **kwargs)


def test_ask_tell_protocol_and_nan_fitness():
    opt = EvolutionaryProgramming(box(3), n_parents=5, seed=0)
    with pytest.raises(DesignError, match="without a preceding ask"):
        opt.tell(np.zeros((5, 3)), np.zeros(5))
    x = opt.ask()
    with pytest.raises(DesignError, match="again before tell"):
        opt.ask()
    with pytest.raises(DesignError, match="returned by ask"):
        opt.tell(x + 1.0, np.zeros(5))
    with pytest.raises(DesignError, match="fitness values"):
        opt.tell(x, np.zeros(4))
    opt.tell(x, [np.nan, 0.25, -np.inf, np.nan, 0.1])
    res = opt.result
    assert res.fitness == 0.25 and np.array_equal(res.x, x[1])
    assert res.history.worst[0] == -np.inf and res.history.best[0] == 0.25
    assert not opt.stop()  # invalid parents make the spread infinite, not converged


def test_initial_population_is_used():
    init = np.array([[0.1, 0.2, 0.3], [-1.0, 1.0, 0.0]])
    opt = EvolutionaryProgramming(box(3), n_parents=6, initial_population=init, seed=0)
    x = opt.ask()
    np.testing.assert_allclose(x[:2], init, rtol=1e-12, atol=1e-15)
    assert x.shape == (6, 3)


def test_cmaes_all_invalid_does_not_crash():
    opt = CMAES(box(3), seed=0, max_generations=5)
    res = run(opt, lambda x: np.full(x.shape[0], -np.inf), max_generations=None)
    assert res.x is None and res.fitness == -np.inf and res.generation <= 5


def test_relative_xi_does_not_stop_a_population_that_has_not_started():
    """exp(-J) fitness that is ~1e-30 everywhere: the paper's absolute test stops at once,
    the relative one keeps going and finds the optimum."""
    from dualaxis.evolution import Bounds, EvolutionaryProgramming, run

    b = Bounds(np.full(2, -10.0), np.full(2, 10.0))

    def f(x):
        return np.exp(-(70.0 + np.sum(x**2, axis=1)))

    absolute = EvolutionaryProgramming(b, n_parents=10, n_offspring=3, seed=3, max_generations=60)
    res = run(absolute, f, max_generations=60)
    assert res.generation == 1 and "xi" in res.stop_reason
    rel = EvolutionaryProgramming(
        b, n_parents=10, n_offspring=3, seed=3, max_generations=60, xi_relative=True
    )
    res = run(rel, f, max_generations=60)
    assert res.generation > 1
    assert np.max(np.abs(res.x)) < 0.5


def test_cmaes_ipop_restarts_use_the_budget_and_escape_a_local_optimum():
    """A bimodal fitness whose wide basin holds the worse optimum: plain CMA-ES from the
    wrong side converges there and stops; IPOP restarts find the better one."""
    from dualaxis.evolution import CMAES, Bounds, run

    b = Bounds(np.array([-1.0, -1.0]), np.array([1.0, 1.0]))

    def f(x):
        a, c = x[:, 0], x[:, 1]
        return np.maximum(0.5 - (a + 0.5) ** 2, 1.0 - 50 * (a - 0.7) ** 2) - c**2

    x0 = np.array([-0.5, 0.3])
    plain = CMAES(b, x0=x0, sigma0=0.1, seed=3, max_evaluations=3000)
    r0 = run(plain, f, max_generations=None)
    assert r0.x[0] == pytest.approx(-0.5, abs=1e-3) and r0.evaluations < 3000
    ipop = CMAES(b, x0=x0, sigma0=0.1, seed=3, max_evaluations=3000, restarts=8)
    r1 = run(ipop, f, max_generations=None)
    assert r1.x[0] == pytest.approx(0.7, abs=1e-2)
    assert ipop.restarts_done >= 1
    sizes = [p for _, _, p in ipop.restart_log]
    assert sizes == sorted(sizes) and sizes[0] > plain.popsize


@pytest.mark.parametrize("name", ["ep", "cmaes"])
def test_a_run_where_nothing_is_feasible_ends(name):
    """If every candidate is rejected for many generations the run must end (not spin
    forever without spending its evaluation budget)."""
    from dualaxis.evolution import MAX_EMPTY_GENERATIONS, Bounds, make_optimizer, run

    b = Bounds(np.zeros(3), np.ones(3))
    calls = {"n": 0}

    def feasible(x):
        calls["n"] += 1
        # the first draws are feasible, then nothing is
        return np.full(x.shape[0], calls["n"] <= 1)

    opt = make_optimizer(name, b, seed=0, feasible=feasible, max_evaluations=10_000)
    res = run(opt, lambda x: -np.sum(x**2, axis=1), max_generations=10_000)
    assert "no feasible candidate" in res.stop_reason
    assert res.generation <= 1 + MAX_EMPTY_GENERATIONS + 1
