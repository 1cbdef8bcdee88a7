"""Test problems shared by the optimiser tests (fitness is maximised)."""

import numpy as np

from dualaxis.optim import Bounds

#: Dimension of the convergence tests (that of the paper's neural problem).
D = 16


def sphere(centre):
    return lambda x: -np.sum((x - centre) ** 2, axis=1)


def rosenbrock(x):
    """Negated Rosenbrock: maximum 0 at x = (1, ..., 1)."""
    return -np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


def box(d=D, lo=-2.0, hi=2.0):
    return Bounds(np.full(d, lo), np.full(d, hi))
