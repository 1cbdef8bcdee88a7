"""Cross-coupling compensators ``d = C_c(.)`` acting on the contour error ``eps``.

Each kind lives in its own module and declares everything about itself (parameters and
bounds, design-file keys, reference and compiled updates, certificate terms): see
:mod:`dualaxis.compensators.base` and ``docs/extending.md``.

Kinds
-----
``none``    (:mod:`.none`)   ``d = 0``, the paper's Case 1.
``pid``     (:mod:`.pid`)    Koren's cross-coupling PID on ``eps``.
``neural``  (:mod:`.neural`) the paper's 2-H-1 network on ``(eps, D eps)``.
``variable-gain`` (:mod:`.variable_gain`) Koren & Lo's CCC with gains that follow the
            path's tangent and curvature.
"""

from __future__ import annotations

from dualaxis.compensators.base import Compensator, CompiledStage, DerivativeState, check_filter
from dualaxis.compensators.neural import NeuralCompensator
from dualaxis.compensators.none import NoCompensator
from dualaxis.compensators.pid import PIDCompensator
from dualaxis.compensators.registry import KINDS, compensator_class, make_compensator, register
from dualaxis.compensators.variable_gain import VariableGainCompensator

__all__ = [
    "KINDS",
    "Compensator",
    "CompiledStage",
    "DerivativeState",
    "NeuralCompensator",
    "NoCompensator",
    "PIDCompensator",
    "VariableGainCompensator",
    "check_filter",
    "compensator_class",
    "make_compensator",
    "register",
]
