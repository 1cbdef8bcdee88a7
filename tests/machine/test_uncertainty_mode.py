"""Structural-mode ranges of the uncertainty set: draws, bits of the other factors, refusal."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dualaxis.core.errors import DesignError
from dualaxis.machine.platforms import get_platform
from dualaxis.machine.system import DualAxisSystem
from dualaxis.machine.uncertainty import FACTOR_NAMES, UncertaintySet, preset_uncertainty


def system(name: str) -> DualAxisSystem:
    p = get_platform(name)
    c = p.controller()
    return DualAxisSystem(p.plant_x, p.plant_y, p.sample_time, c, c, drive_x=p.drive_x,
                          drive_y=p.drive_y, friction_x=p.friction_x, friction_y=p.friction_y)  # fmt: skip


def test_mode_draws_are_in_range_and_leave_other_draws_alone():
    flex = preset_uncertainty("paper-xy")
    rigid = replace(flex, mode_frequency=0.0, mode_damping=(1.0, 1.0))
    f, g = flex.draw(50, 3), rigid.draw(50, 3)
    cols = [FACTOR_NAMES.index(n) for n in ("mode_frequency_x", "mode_frequency_y")]
    assert np.array_equal(f[:, :10], g[:, :10], equal_nan=True)
    assert np.all(np.abs(f[:, cols] - 1) <= 0.12) and np.all(g[:, cols] == 1.0)
    damp = f[:, [FACTOR_NAMES.index("mode_damping_x"), FACTOR_NAMES.index("mode_damping_y")]]
    assert np.all((damp >= 0.5) & (damp <= 1.5))
    sam = flex.sample(system("paper-xy"), 4, 3)
    nominal = get_platform("paper-xy").plant_x
    for s, row in zip(sam.systems, sam.factors, strict=True):
        mode = s.plant_x.mode
        assert mode.frequency == pytest.approx(nominal.mode.frequency * row[10])
        assert mode.damping == pytest.approx(nominal.mode.damping * row[12])
        # the rigid part is scaled as a rigid plant is
        assert s.plant_x.rigid.num[0] == pytest.approx(nominal.rigid.num[0] * row[0])
    # a rigid plant stays rigid under a set with mode ranges
    assert flex.sample(system("paper-xy-rigid"), 2, 3).systems[0].plant_x.mode is None


def test_mode_range_past_nyquist_is_refused():
    s = system("paper-xy")
    s = replace(s, sample_time=1 / 360.0)  # Nyquist 180 Hz: 160 Hz is inside
    with pytest.raises(DesignError, match="Nyquist"):
        UncertaintySet(mode_frequency=0.2).check_nominal(s)
    with pytest.raises(DesignError, match="empty range"):
        UncertaintySet(mode_frequency=-0.1)
    with pytest.raises(DesignError, match="positive"):
        UncertaintySet(mode_damping=(0.0, 1.0))
    with pytest.raises(DesignError, match="inverted"):
        UncertaintySet(mode_damping=(2.0, 1.0))
