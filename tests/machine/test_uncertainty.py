"""Uncertainty sets: ranges checked, seeded draws, perturbed machines as the draws say."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from dualaxis.core.errors import DesignError
from dualaxis.elements.plants import Plant
from dualaxis.io.design import design_to_dict, parse_design
from dualaxis.machine.platforms import PLATFORMS
from dualaxis.machine.system import DualAxisSystem
from dualaxis.machine.uncertainty import (
    FACTOR_NAMES,
    PRESET_SETS,
    UncertaintySet,
    preset_uncertainty,
)


def realistic(name: str = "paper-xy") -> DualAxisSystem:
    p = PLATFORMS[name]
    return DualAxisSystem(
        p.plant_x, p.plant_y, p.sample_time, p.controller(), p.controller(),
        drive_x=p.drive_x, drive_y=p.drive_y, friction_x=p.friction_x, friction_y=p.friction_y,
    )  # fmt: skip


def test_every_preset_has_a_set_and_the_realistic_one_varies_friction_and_delay():
    assert set(PRESET_SETS) == set(PLATFORMS)
    s = preset_uncertainty("paper-xy")
    assert (s.gain, s.pole, s.coulomb, s.delay) == (0.10, 0.20, (0.5, 2.0), (0, 2))
    assert preset_uncertainty("paper-xy-ideal").coulomb == (1.0, 1.0)


def test_same_seed_same_bits_prefix_stable_and_seeds_differ():
    s, sys = preset_uncertainty("paper-xy"), realistic()
    a, b = s.sample(sys, 6, seed=3), s.sample(sys, 6, seed=3)
    assert a.factors.tobytes() == b.factors.tobytes()
    assert a.systems == b.systems
    longer = s.sample(sys, 9, seed=3)
    assert longer.factors[:6].tobytes() == a.factors.tobytes()
    assert not np.array_equal(s.sample(sys, 6, seed=4).factors, a.factors)


def test_draws_fill_their_ranges_with_the_stated_distributions():
    """4,000 draws: gain and pole within (1 +- r)(1 +- mismatch), mean 1 (a uniform's
    standard error here is ~0.001); friction log-uniform on [0.5, 2]: the log's mean 0
    and its spread (hi - lo) / sqrt(12); delay 0, 1, 2 each about a third."""
    s = preset_uncertainty("paper-xy")
    f = s.draw(4000, seed=11)
    assert f[:3].tobytes() == s.sample(realistic(), 3, seed=11).factors.tobytes()
    col = {n: f[:, i] for i, n in enumerate(FACTOR_NAMES)}
    for name, r in (("gain_x", 0.10), ("gain_y", 0.10), ("pole_x", 0.20), ("pole_y", 0.20)):
        v = col[name]
        assert (1 - r) * 0.95 <= v.min() and v.max() <= (1 + r) * 1.05
        assert abs(v.mean() - 1.0) < 0.01
        assert v.max() - v.min() > 1.8 * r  # the range is used, not a corner of it
    # The common factor moves both axes together: strongly correlated, not equal.
    assert np.corrcoef(col["pole_x"], col["pole_y"])[0, 1] > 0.8
    assert not np.allclose(col["pole_x"], col["pole_y"])
    for name in ("coulomb_x", "coulomb_y", "stribeck_x", "stribeck_y"):
        lv = np.log(col[name])
        assert abs(lv.mean()) < 0.03
        assert abs(lv.std() - 2 * math.log(2) / math.sqrt(12)) < 0.02
        assert 0.5 <= col[name].min() and col[name].max() <= 2.0
    assert np.corrcoef(col["coulomb_x"], col["coulomb_y"])[0, 1] < 0.1  # independent
    counts = np.bincount(col["delay"].astype(int), minlength=3)
    assert counts.size == 3 and np.all(np.abs(counts / 4000 - 1 / 3) < 0.03)
    assert np.all(np.isnan(col["encoder_resolution"]))  # the nominal encoder


def test_a_sample_is_the_machine_its_factors_describe():
    """Poles (from numpy's roots, an independent computation) scale by the pole factor,
    the gain by the gain factor, the friction levels as stated, the drives take the delay."""
    s = UncertaintySet(
        gain=0.1, pole=0.2, mismatch=0.05, coulomb=(0.5, 2.0), stribeck=(0.5, 2.0),
        delay=(0, 2), encoder_resolution=(1e-6, 4e-6),
    )  # fmt: skip
    # every pole scales: a rigid plant's (a mode's poles: tests/machine/test_uncertainty_mode.py)
    nominal = realistic("paper-xy-rigid")
    samples = s.sample(nominal, 5, seed=0)
    for i, sys in enumerate(samples.systems):
        f = samples.factor_dict(i)
        for axis in "xy":
            p0, p1 = getattr(nominal, f"plant_{axis}"), getattr(sys, f"plant_{axis}")
            np.testing.assert_allclose(
                np.sort_complex(np.roots(p1.den)),
                np.sort_complex(np.roots(p0.den) * f[f"pole_{axis}"]),
                rtol=1e-12, atol=1e-12,
            )  # fmt: skip
            assert p1.num[-1] == pytest.approx(p0.num[-1] * f[f"gain_{axis}"], rel=1e-14)
            fr0, fr1 = getattr(nominal, f"friction_{axis}"), getattr(sys, f"friction_{axis}")
            assert fr1.coulomb == pytest.approx(fr0.coulomb * f[f"coulomb_{axis}"], rel=1e-14)
            assert fr1.static - fr1.coulomb == pytest.approx(
                (fr0.static - fr0.coulomb) * f[f"stribeck_{axis}"], rel=1e-12
            )
            d = getattr(sys, f"drive_{axis}")
            assert d.delay == f["delay"] and d.encoder_resolution == f["encoder_resolution"]
        assert sys.controller_x == nominal.controller_x and sys.sample_time == nominal.sample_time


def test_a_mechanical_plant_moves_its_force_constant_and_damping():
    plant = Plant.mechanical(12.0, 30.0, 40.0, force_limit=300.0, name="X")
    sys = DualAxisSystem(plant, plant)
    samples = UncertaintySet(gain=0.1, pole=0.2).sample(sys, 3, seed=1)
    for i, s in enumerate(samples.systems):
        f = samples.factor_dict(i)
        m = s.plant_x.mechanics
        assert m.mass == 12.0 and m.force_limit == 300.0
        assert m.force_constant == pytest.approx(30.0 * f["gain_x"])
        assert m.damping == pytest.approx(40.0 * f["pole_x"])


@pytest.mark.parametrize(
    ("kwargs", "msg"),
    [
        ({"gain": -0.1}, "empty range"),
        ({"pole": 1.2}, "unstable plants"),
        ({"mismatch": float("nan")}, "finite"),
        ({"coulomb": (2.0, 0.5)}, "inverted"),
        ({"coulomb": (-0.5, 2.0)}, "must be positive"),
        ({"stribeck": (0.0, 2.0)}, "must be positive"),
        ({"delay": (0, 3)}, "within 0 .. 2"),
        ({"delay": (0.5, 1)}, "whole samples"),
        ({"encoder_resolution": (0.0, 1e-6)}, "must be positive"),
        ({"coulomb": (1.0,)}, "range [low, high]"),
    ],
)
def test_bad_ranges_are_refused_by_name(kwargs, msg):
    with pytest.raises(DesignError, match=msg.replace("[", r"\[").replace(".", r"\.")):
        UncertaintySet(**kwargs)


def test_an_unstable_nominal_plant_is_refused():
    unstable = Plant((1.0,), (1.0, -2.0, 0.0), name="X")
    with pytest.raises(DesignError, match="unstable pole"):
        UncertaintySet(gain=0.1).sample(DualAxisSystem(unstable, unstable), 2, seed=0)


def test_sample_count_and_seed_are_checked():
    s = UncertaintySet(gain=0.1)
    for m in (0, -1, 2.5, True):
        with pytest.raises(DesignError, match="number of samples"):
            s.sample(realistic(), m, seed=0)  # type: ignore[arg-type]
    with pytest.raises(DesignError, match="seed"):
        s.sample(realistic(), 2, seed=-1)


DESIGN = """
platform = "paper-xy"
[controller.x]
kp = 4e4
ki = 2e5
kd = 300.0
[controller.y]
kp = 4e4
ki = 2e5
kd = 300.0
[scenario]
kind = "step"
angle_deg = 15.0
amplitude = 1e-3
duration = 0.5
"""


def test_the_design_file_table_overrides_the_preset_and_round_trips():
    import tomllib

    data = tomllib.loads(DESIGN + "[uncertainty]\npole = 0.3\ndelay = [1, 2]\n")
    d = parse_design(data)
    u = d.uncertainty_set()
    assert u.pole == 0.3 and u.delay == (1, 2)
    assert u.gain == PRESET_SETS["paper-xy"].gain  # not given: the preset's
    again = parse_design(tomllib.loads(__import__("tomli_w").dumps(design_to_dict(d))))
    assert again.uncertainty == d.uncertainty
    assert parse_design(tomllib.loads(DESIGN)).uncertainty_set() == PRESET_SETS["paper-xy"]


@pytest.mark.parametrize(
    ("table", "msg"),
    [
        ("coulomb = [2.0, 0.5]", "inverted"),
        ("coulomb = [-1.0, 2.0]", "must be positive"),
        ("pole = 1.5", "unstable plants"),
        ("delay = [0, 1, 2]", "range [low, high]"),
        ("gian = 0.1", "unknown key"),
    ],
)
def test_bad_uncertainty_tables_are_one_line_and_exit_2(tmp_path, table, msg):
    from dualaxis.cli import app

    path = tmp_path / "d.toml"
    path.write_text(DESIGN + "[uncertainty]\n" + table + "\n")
    r = CliRunner().invoke(app, ["evaluate", str(path)])
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and msg in lines[0], r.stderr
    assert "Traceback" not in r.output


def test_the_perturbed_systems_are_frozen_dataclasses_of_the_same_layout():
    samples = preset_uncertainty("paper-xy").sample(realistic(), 2, seed=0)
    for s in samples.systems:
        assert dataclasses.is_dataclass(s) and s.param_names == realistic().param_names
