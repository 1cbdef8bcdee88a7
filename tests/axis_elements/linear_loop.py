"""A linear axis pair for the elements' closed-form tests: paper-xy-rigid's plants (the
closed forms are those of a rigid K/(s(s+a))), no limit, ideal drives (or a one-sample
delay), no friction; the field notes' assumed PID."""

from __future__ import annotations

import numpy as np
from scipy.signal import cont2discrete

from dualaxis.elements.controllers import PIDStructure
from dualaxis.elements.drive import Drive
from dualaxis.machine.platforms import get_platform
from dualaxis.machine.system import DualAxisSystem
from dualaxis.references.scenarios import TrajectoryScenario

H = 1e-3
N_FILTER = 628.0
GAINS = np.array([4e4, 2e5, 300.0, 4e4, 2e5, 300.0])  # FIELD-NOTES Part 2's assumed PID


def linear_system(elements=(), delay=0) -> DualAxisSystem:
    plat = get_platform("paper-xy-rigid")
    st = PIDStructure(derivative_filter=N_FILTER)
    return DualAxisSystem(
        plat.plant_x, plat.plant_y, H, st, st,
        drive_x=Drive(delay=delay), drive_y=Drive(delay=delay), elements=tuple(elements),
    )  # fmt: skip


def circle(radius: float, omega: float, duration: float, start: float = 0.01) -> TrajectoryScenario:
    """``x = R (cos wt - 1)``, ``y = R sin wt`` from ``start`` (s), at the origin before:
    a prefilter with preview sees the start coming (its output begins before it)."""
    return TrajectoryScenario(
        lambda t: radius * (np.cos(omega * np.maximum(t - start, 0.0)) - 1.0),
        lambda t: radius * np.sin(omega * np.maximum(t - start, 0.0)),
        duration,
    )


def zoh(plant) -> tuple[np.ndarray, np.ndarray]:
    """scipy's ZOH discretisation ``(num, den)`` in z, descending (the independent one)."""
    num, den, _ = cont2discrete((plant.num, plant.den), H, method="zoh")
    return np.trim_zeros(np.ravel(num), "f"), np.ravel(den)


def pid_response(z: complex, kp: float, ki: float, kd: float, b=1.0, c=1.0) -> tuple:
    """``(C_r(z), C_y(z))``: the backward-Euler PID with the filtered derivative, written
    out here: ``kp + ki h z/(z-1) + kd (z-1)/((Tf+h) z - Tf)`` (set-point weights b, c)."""
    tf = 1.0 / N_FILTER
    integ = ki * H * z / (z - 1.0)
    der = kd * (z - 1.0) / ((tf + H) * z - tf)
    return kp * b + integ + der * c, kp + integ + der
