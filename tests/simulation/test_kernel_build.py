"""The generated loops' cache key: the sources it hashes are derived from the calls."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from dualaxis.compensators import (
    NeuralCompensator,
    NoCompensator,
    PIDCompensator,
    VariableGainCompensator,
)
from dualaxis.simulation.kernel.build import dependencies, loop_sources

PACKAGE = Path(__file__).resolve().parents[2] / "src" / "dualaxis"


def _write(root: Path, name: str, text: str) -> Path:
    path = root / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def test_dependencies_follow_calls_module_attributes_and_constants(tmp_path, monkeypatch):
    """A jitted ``f`` calls a plain law ``g`` of another module (as ``register_jitable``
    laws are), which reads a constant imported from a third and calls through a module
    attribute into a fourth; a fifth module is imported by ``f``'s file but never used by
    ``f``, and numpy/math are outside the root: exactly the four files are found."""
    pkg = tmp_path / "walkpkg"
    pkg.mkdir()
    _write(pkg, "__init__.py", "")
    a = _write(
        pkg,
        "a.py",
        """
        from numba import njit
        from walkpkg.b import g
        from walkpkg.unused import spare

        @njit(cache=False)
        def f(x):
            return g(x) + 1.0

        def other():
            return spare()
        """,
    )
    b = _write(
        pkg,
        "b.py",
        """
        import math

        from numba.extending import register_jitable

        import walkpkg.d as d
        from walkpkg.c import SCALE

        @register_jitable
        def g(x):
            return math.sqrt(x) * SCALE + d.k(x)
        """,
    )
    c = _write(pkg, "c.py", "SCALE = 2.0\n")
    d = _write(
        pkg,
        "d.py",
        """
        from numba.extending import register_jitable

        @register_jitable
        def k(x):
            return -x
        """,
    )
    _write(pkg, "unused.py", "def spare():\n    return 0.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import walkpkg.a as mod

    try:
        assert mod.f(4.0) == 1.0  # sqrt(4) * 2 - 4 + 1: the walked code compiles and runs
        assert dependencies([mod.f], root=pkg) == {p.resolve() for p in (a, b, c, d)}
    finally:
        for name in [m for m in sys.modules if m.startswith("walkpkg")]:
            del sys.modules[name]


# The modules the compiled loop is known to call into (read from the stages' imports):
# the derivation must find at least these for every compensator.
CALLED = [
    "simulation/kernel/loop_template.py",
    "simulation/kernel/layout.py",
    "simulation/kernel/stages.py",
    "simulation/kernel/metrics_pass.py",
    "simulation/kernel/path_stage.py",
    "elements/controllers.py",
    "elements/contour.py",
    "elements/drive.py",
    "elements/friction/law.py",
    "compensators/none.py",
]


@pytest.mark.parametrize(
    ("comp", "own"),
    [
        (NoCompensator(), []),
        (PIDCompensator(), ["compensators/pid.py"]),
        (NeuralCompensator(), ["compensators/neural.py", "compensators/fast_tanh.py"]),
        (VariableGainCompensator(), ["compensators/variable_gain.py"]),  # its couple
    ],
)
def test_loop_sources_cover_the_stages_laws_and_the_compensator(comp, own):
    got = {p.relative_to(PACKAGE).as_posix() for p in loop_sources(comp.compiled())}
    assert set(CALLED) | set(own) <= got
    # Nothing outside the loop's reach: no CLI, tuning, I/O or reference simulator.
    assert not any(p.split("/")[0] in {"cli", "tuning", "io", "paper"} for p in got)
    assert "simulation/reference.py" not in got


def test_the_template_is_never_imported_as_a_package_module():
    """The package runs only the generated copies of the template."""
    from dualaxis.machine.platforms import PRESETS
    from dualaxis.machine.system import DualAxisSystem
    from dualaxis.references.scenarios import StepScenario
    from dualaxis.simulation import metrics_compiled

    system = DualAxisSystem(*PRESETS["paper-xy-ideal"], compensator=NoCompensator())
    m = metrics_compiled(system, np.array([[78.96, 2522.4, 1.04, 50.79, 1622.5, 0.674]]),
                         StepScenario(15.0, 0.01, 0.05))  # fmt: skip
    assert np.isfinite(m.contour["max"][0])
    assert "dualaxis.simulation.kernel.loop_template" not in sys.modules
    assert any(name.startswith("dualaxis_loop_none_") for name in sys.modules)
