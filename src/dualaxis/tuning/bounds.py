"""The default search box of a tuning problem: PID gains, neural weights, CCC gains."""

from __future__ import annotations

import numpy as np

from ..compensators import NeuralCompensator, PIDCompensator
from ..optim import Bounds
from ..system import DualAxisSystem

__all__ = ["CCC_BOUNDS", "NEURAL_BOUNDS", "PID_BOUNDS", "default_bounds"]

#: Default PID gain ranges (log scale): they contain the paper's Table 1 gains
#: (kp ~ 1e-3..1e-1, ki ~ 1e-6..1e-3, kd ~ 3e-4..5e-3) and its Case 4 gains
#: (kp ~ 50..80, ki ~ 1.6e3..2.5e3, kd ~ 0.7..1.0).
PID_BOUNDS = {"kp": (1e-4, 1e3), "ki": (1e-7, 1e4), "kd": (1e-5, 1e2)}
#: Default neural weight ranges (linear): W1 maps eps (1/m) and D eps (s/m) into the
#: activation; W2 (V) sets the output. Effective gains up to ~100 V/m on eps, the order
#: of the axis PIDs' kp: enough to matter, small enough to keep g1-g3 reachable.
NEURAL_BOUNDS = {"w1": (-100.0, 100.0), "w1d": (-1.0, 1.0), "w2": (-1.0, 1.0), "bias": (-1.0, 1.0)}
#: Default cross-coupling PID ranges (log scale), containing the paper's Case 4 values.
CCC_BOUNDS = {"kp": (1e-6, 1e2), "ki": (1e-7, 1e2), "kd": (1e-7, 1e1)}


def default_bounds(system: DualAxisSystem) -> Bounds:
    """The default search space of ``system``'s parameter vector (see the constants above)."""
    lo, hi, sc = [], [], []
    for _axis in ("x", "y"):
        for g in ("kp", "ki", "kd"):
            lo.append(PID_BOUNDS[g][0])
            hi.append(PID_BOUNDS[g][1])
            sc.append("log")
    comp = system.compensator
    if isinstance(comp, NeuralCompensator):
        for name in comp.param_names:
            # w1_i1 weighs eps (m), w1_i2 weighs its rate D eps (m/s), w2_i the output (V).
            key = (
                "bias"
                if name == "bias"
                else ("w1d" if name.startswith("w1") and name.endswith("2") else name[:2])
            )
            lo.append(NEURAL_BOUNDS[key][0])
            hi.append(NEURAL_BOUNDS[key][1])
            sc.append("linear")
    elif isinstance(comp, PIDCompensator):
        for g in ("kp", "ki", "kd"):
            lo.append(CCC_BOUNDS[g][0])
            hi.append(CCC_BOUNDS[g][1])
            sc.append("log")
    return Bounds(np.array(lo), np.array(hi), tuple(sc), names=system.param_names)
