"""Tests of CMA-ES through pycma: convergence and invalid fitness."""

import numpy as np
from optim_problems import D, box, rosenbrock, sphere

from dualaxis.optim import CMAES, optimize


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
