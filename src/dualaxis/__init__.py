"""dualaxis: robust contour-error control design for dual-axis (X-Y) motion platforms.

The method of Jan, Lin, Huang & Hwang (2008): two PID axis loops plus a cross-coupling
compensator acting on the contour error, certified by small-gain conditions and tuned
by an evolutionary algorithm. Units are SI throughout (m, s, rad, V).
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("dualaxis")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"
