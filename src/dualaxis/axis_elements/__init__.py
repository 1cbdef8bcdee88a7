"""Axis elements: loop elements that act per axis beside the PIDs and the compensator.

Each kind lives in its own module and declares everything about itself (parameters and
bounds, design-file keys, reference and compiled updates, its place for the certificate):
see :mod:`dualaxis.axis_elements.base` and ``docs/extending.md``.

Kinds
-----
``feedforward``           (:mod:`.feedforward`)   ``FF1``/``FF2`` velocity and acceleration
``model-inverse``         (:mod:`.model_inverse`) the plant ``K/(s(s+a))`` inverted on the reference
``friction-feedforward``  (:mod:`.friction_ff`)   Coulomb/Stribeck model, smoothed sign
``friction-model-feedforward`` (:mod:`.friction_model_ff`) the axis's friction law (LuGre) on the reference
``reversal-pulse``        (:mod:`.reversal`)      pulses at the commanded reversals
``zpetc``                 (:mod:`.zpetc`)         Tomizuka's zero-phase-error tracking prefilter
``disturbance-observer``  (:mod:`.dob`)           nominal-plant inverse with a Q filter (inside the loop)
"""

from __future__ import annotations

from dualaxis.axis_elements.base import (
    AxisElement,
    CompiledElement,
    ElementContext,
    LoopPart,
    candidate_rows,
    element_rows,
)
from dualaxis.axis_elements.dob import DisturbanceObserver
from dualaxis.axis_elements.feedforward import Feedforward
from dualaxis.axis_elements.friction_ff import FrictionFeedforward
from dualaxis.axis_elements.friction_model_ff import FrictionModelFeedforward
from dualaxis.axis_elements.model_inverse import ModelInverse
from dualaxis.axis_elements.registry import ELEMENT_KINDS, element_class, register_element
from dualaxis.axis_elements.reversal import ReversalPulse
from dualaxis.axis_elements.signals import reference_signals
from dualaxis.axis_elements.zpetc import ZPETC

__all__ = [
    "ELEMENT_KINDS",
    "ZPETC",
    "AxisElement",
    "CompiledElement",
    "DisturbanceObserver",
    "ElementContext",
    "Feedforward",
    "FrictionFeedforward",
    "FrictionModelFeedforward",
    "LoopPart",
    "ModelInverse",
    "ReversalPulse",
    "candidate_rows",
    "element_class",
    "element_rows",
    "reference_signals",
    "register_element",
]
