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
    finally:
        for m in [m for m in sys.modules if m == "cma" or m.startswith("cma.")]:
            del sys.modules[m]
        sys.modules.update(saved)
