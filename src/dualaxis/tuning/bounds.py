"""The default search box of a tuning problem: the PID gains, then the compensator's own."""

from __future__ import annotations

import numpy as np

from ..optim import Bounds
from ..system import DualAxisSystem

__all__ = ["PID_BOUNDS", "default_bounds"]

#: Default PID gain ranges (log scale): they contain the paper's Table 1 gains
#: (kp ~ 1e-3..1e-1, ki ~ 1e-6..1e-3, kd ~ 3e-4..5e-3) and its Case 4 gains
#: (kp ~ 50..80, ki ~ 1.6e3..2.5e3, kd ~ 0.7..1.0).
PID_BOUNDS = {"kp": (1e-4, 1e3), "ki": (1e-7, 1e4), "kd": (1e-5, 1e2)}


def default_bounds(system: DualAxisSystem) -> Bounds:
    """The default search space of ``system``'s parameter vector: :data:`PID_BOUNDS` for
    both axes, then the compensator's
    :meth:`~dualaxis.compensators.Compensator.parameter_bounds`."""
    rows = [(*PID_BOUNDS[g], "log") for _axis in ("x", "y") for g in ("kp", "ki", "kd")]
    rows += system.compensator.parameter_bounds()
    lo = np.array([r[0] for r in rows], dtype=float)
    hi = np.array([r[1] for r in rows], dtype=float)
    return Bounds(lo, hi, tuple(r[2] for r in rows), names=system.param_names)
