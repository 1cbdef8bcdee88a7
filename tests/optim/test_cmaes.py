"""Tests of CMA-ES through pycma: convergence and invalid fitness."""

import subprocess
import sys

import numpy as np
from optim_problems import D, box, rosenbrock, sphere

from dualaxis.optim import CMAES, cmaes, optimize


def test_cmaes_sphere_and_rosenbrock_16d():
    centre = np.linspace(-1.5, 1.5, D)
    res = optimize(CMAES(box(), seed=1), sphere(centre), max_generations=1000)
    assert np.max(np.abs(res.x - centre)) < 1e-2 and res.fitness > -1e-4
    res = optimize(CMAES(box(), seed=1), rosenbrock, max_generations=3000)
    assert res.fitness > -1e-4
    assert np.max(np.abs(res.x - 1.0)) < 1e-2
    assert res.evaluations < 20000


def test_cmaes_all_invalid_does_not_crash():
    opt = CMAES(box(3), seed=0, max_generations=5)
    res = optimize(opt, lambda x: np.full(x.shape[0], -np.inf), max_generations=None)
    assert res.x is None and res.fitness == -np.inf and res.generation <= 5


def test_pycma_is_imported_without_pyplot_and_scipy_stats_and_they_still_import_after():
    # A fresh interpreter: in this one, other tests have loaded both long ago.
    code = """
import sys
import numpy as np
from dualaxis.optim import CMAES, Bounds, optimize
res = optimize(CMAES(Bounds(np.zeros(3), np.ones(3)), seed=0),
               lambda x: -np.sum((x - 0.3) ** 2, axis=1), max_generations=200)
assert abs(res.x - 0.3).max() < 1e-3, res.x
loaded = [m for m in ("matplotlib", "matplotlib.pyplot", "scipy.stats") if m in sys.modules]
assert not loaded, loaded
import matplotlib.pyplot, scipy.stats  # not left blocked
assert scipy.stats.kendalltau([1, 2, 3], [1, 3, 2]).statistic > 0
print("ok")
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr


def test_pycma_is_imported_the_ordinary_way_if_it_needs_a_blocked_module(monkeypatch):
    saved = {m: mod for m, mod in sys.modules.items() if m == "cma" or m.startswith("cma.")}
    try:
        for m in saved:
            del sys.modules[m]
        # pycma cannot do without cma.utilities: its import fails while it is blocked.
        monkeypatch.setattr(cmaes, "_UNUSED_BY_PYCMA", ("cma.utilities",))
        cma = cmaes._import_pycma()
        assert cma.CMAEvolutionStrategy and "cma.utilities" in sys.modules
        assert sys.modules["cma.utilities"] is not None
        assert cmaes._import_pycma() is cma  # once imported, reused
        # The bound-transform subclass is this pycma's (its own isinstance checks see it).
        assert issubclass(cmaes._bound_transform(cma), cma.BoundTransform)
    finally:
        for m in [m for m in sys.modules if m == "cma" or m.startswith("cma.")]:
            del sys.modules[m]
        sys.modules.update(saved)


def _pycma_transforms():
    from cma.transformations import BoxConstraintsLinQuadTransformation

    cma = cmaes._import_pycma()
    fast = cmaes._bound_transform(cma)
    return fast, cma.BoundTransform, BoxConstraintsLinQuadTransformation


def test_bound_shortcut_returns_what_pycmas_transformation_returns(monkeypatch):
    fast_cls, _, linquad = _pycma_transforms()
    rng = np.random.default_rng(3)
    # The shortcut fires: a candidate inside the identity region of the unit box never
    # reaches pycma's transformation.
    calls = []
    original = linquad.__call__
    monkeypatch.setattr(
        linquad, "__call__", lambda s, x, c=True: calls.append(1) or original(s, x, c)
    )
    unit = fast_cls([0.0, 1.0]).bounds_tf
    x = np.array([0.3, 0.06, 0.94])
    assert unit(x) is x and len(calls) == 1  # the first call sizes the transformation
    assert unit(np.array([0.5, 0.05, 0.95])).tolist() == [0.5, 0.05, 0.95] and len(calls) == 1
    assert unit(np.array([0.5, 0.04, 0.5]))[1] != 0.04 and len(calls) == 2  # quadratic part
    monkeypatch.undo()
    for bounds in ([0.0, 1.0], [[-1.0, 0.0, 2.0], [1.0, 5.0, 2.5]], [[0.0, None], [1.0, None]]):
        fast = fast_cls(bounds).bounds_tf
        ref = linquad(fast.bounds)
        assert type(fast).__call__ is not linquad.__call__  # the shortcut is in use
        xs = [rng.uniform(-0.5, 1.5, 3) for _ in range(300)]  # inside, near, beyond the box
        xs += [rng.uniform(0.2, 0.8, 3), rng.normal(0.0, 1e3, 3)]
        xs += [np.array([0.5, np.nan, 0.5]), np.array([np.inf, 0.5, -np.inf])]
        xs += [np.array([0.5, 0.5]), [0.5, 0.5, 0.5], np.array([1, 0, 1])]  # other shapes, types
        for x in xs:
            with np.errstate(invalid="ignore"):  # pycma's own shift of +-inf
                a = fast(np.array(x, copy=True) if isinstance(x, np.ndarray) else list(x))
                b = ref(np.array(x, copy=True) if isinstance(x, np.ndarray) else list(x))
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), (bounds, x, a, b)


def test_bound_shortcut_stays_out_where_pycma_differs():
    """A pycma whose transformation is not the one the shortcut reproduces (here: none at
    all) keeps pycma's own boundary handler."""
    from types import ModuleType

    fake = ModuleType("cma")
    assert cmaes._bound_transform(fake) is None
    fake.BoundTransform = cmaes._import_pycma().BoundTransform
    fake.transformations = ModuleType("cma.transformations")

    class Copying:  # rebuilds every candidate, as pycma 3 did
        def __init__(self, bounds):
            self._lb = self._ub = self._al = self._au = np.zeros(1)

        def __call__(self, x, copy=True):
            return np.array(x, dtype=float)

    fake.transformations.BoxConstraintsLinQuadTransformation = Copying
    assert cmaes._bound_transform(fake) is None  # remembered: the same module object
    other = ModuleType("cma")
    other.BoundTransform, other.transformations = fake.BoundTransform, fake.transformations
    assert cmaes._bound_transform(other) is None


def test_cmaes_runs_the_same_bits_as_with_pycmas_own_bound_transform():
    _, pycma_cls, _ = _pycma_transforms()

    def run(options, target):
        opt = CMAES(box(target.size), seed=5, popsize=10, options=options)
        res = optimize(opt, sphere(target), max_generations=150)
        assert type(opt._es.boundary_handler).__name__ == (
            "BoundTransform" if options else "_BoundTransform"
        )
        return res

    # Optima near a lower and an upper corner, where the late candidates lie between the
    # bound and the identity region (unit coordinates 0.025 and 0.97: the transformation's
    # quadratic parts; pycma's mean converges there, not to the mirror image beyond the
    # bound, for these seeds and sizes), and inside.
    for target in (np.full(2, -1.9), np.full(6, 1.88), np.linspace(-0.5, 0.5, 6)):
        a, b = run(None, target), run({"BoundaryHandler": pycma_cls}, target)
        assert a.x.tobytes() == b.x.tobytes() and a.fitness == b.fitness
        assert a.evaluations == b.evaluations and a.generation == b.generation
