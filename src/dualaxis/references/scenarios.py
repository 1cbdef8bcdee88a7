"""Reference motions: a step along a line, or any trajectory ``P_dx(t), P_dy(t), theta(t)``.

A scenario is sampled on the controller's grid ``t_k = k h``, ``k = 0..K`` with
``K = round(duration / h)``; the loop is at rest before ``t = 0``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.elements.contour import Path
from dualaxis.elements.loads import Load

__all__ = [
    "MAX_AMPLITUDE",
    "MAX_ANGLE_DEG",
    "MAX_SAMPLES",
    "Reference",
    "StepScenario",
    "TrajectoryScenario",
    "check_samples",
    "time_grid",
]

#: Most samples a scenario may have (``duration / sample_time``).
MAX_SAMPLES = 50_000_000
#: Largest step angle (deg) and step size (m or rad) accepted: beyond them the numbers
#: are typing errors, and a step of 1e308 overflows every position it touches.
MAX_ANGLE_DEG = 360.0
MAX_AMPLITUDE = 1e6


def check_samples(duration: float, sample_time: float) -> int:
    """``K = round(duration / sample_time)``, refused unless ``2 <= K <= MAX_SAMPLES``."""
    if not (math.isfinite(duration) and duration > 0):
        raise DesignError(
            f"scenario duration must be a positive number of seconds, got {duration!r}"
        )
    ratio = duration / sample_time
    if not ratio >= 2:
        raise DesignError(
            f"scenario duration {duration:.3g} s is shorter than two samples of "
            f"{sample_time:.3g} s: use a sample_time below {duration / 2:.3g} s"
        )
    if not ratio <= MAX_SAMPLES:
        count = f"{ratio:.3g}" if math.isfinite(ratio) else "more than 1e+308"
        raise DesignError(
            f"scenario of {duration:.3g} s at sample_time {sample_time:.3g} s needs "
            f"{count} samples; more than {MAX_SAMPLES:.3g} is refused"
        )
    return round(ratio)


def time_grid(duration: float, sample_time: float) -> np.ndarray:
    """Sample instants ``0, h, ..., K h`` covering ``duration`` seconds."""
    return np.arange(check_samples(duration, sample_time) + 1) * sample_time


@dataclass(frozen=True)
class Reference:
    """A sampled reference: positions (m) and tangent angle (rad) at each instant, and the
    load on each axis (V, held over each sample; ``None``: no load)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    load_x: np.ndarray | None = None
    load_y: np.ndarray | None = None
    #: Signed path curvature at each reference point (1/m, positive turning left), where
    #: the geometry knows it (a path's); ``None``: :meth:`curvature` estimates it.
    kappa: np.ndarray | None = None

    def curvature(self) -> np.ndarray:
        """``(K+1,)`` signed curvature (1/m) of the path at each reference point: ``kappa``
        if given, else the turn of the tangent angle over the arc length between the
        neighbouring samples, ``(theta[k+1] - theta[k-1]) / (|p[k+1] - p[k]| + |p[k] -
        p[k-1]|)`` (ends held; 0 where the reference does not move; turns wrapped to
        ``(-pi, pi]``)."""
        if self.kappa is not None:
            return np.asarray(self.kappa, dtype=float)
        return sampled_curvature(self.x, self.y, self.theta)

    @property
    def commanded(self) -> tuple[bool, bool]:
        """Whether each axis is commanded to move at all (used by the step metrics)."""
        return bool(np.any(self.x != 0.0)), bool(np.any(self.y != 0.0))

    def loads(self) -> np.ndarray:
        """``(2, K+1)`` loads of both axes, V (zeros without load)."""
        out = np.zeros((2, self.t.size))
        for row, w in enumerate((self.load_x, self.load_y)):
            if w is not None:
                out[row] = w
        return out


def sampled_loads(
    t: np.ndarray, load_x: Load | None, load_y: Load | None
) -> dict[str, np.ndarray | None]:
    """The ``load_x``/``load_y`` fields of a :class:`Reference` on the grid ``t``."""
    return {
        "load_x": None if load_x is None else load_x.sample(t),
        "load_y": None if load_y is None else load_y.sample(t),
    }


def _loads_dict(load_x: Load | None, load_y: Load | None) -> dict:
    out = {a: w.as_dict() for a, w in (("x", load_x), ("y", load_y)) if w is not None}
    return {"load": out} if out else {}


@dataclass(frozen=True)
class StepScenario:
    """A step of ``amplitude`` metres along the line at ``angle_deg`` to the X axis.

    ``P_dx = A cos(theta)``, ``P_dy = A sin(theta)`` for ``t >= 0``. At 0 deg or +-90 deg
    one axis is not commanded (its reference stays 0; see :mod:`dualaxis.simulation.metrics`).
    """

    angle_deg: float = 15.0
    amplitude: float = 1.0
    duration: float = 3.0
    load_x: Load | None = None
    load_y: Load | None = None
    kind = "step"

    def __post_init__(self) -> None:
        for name in ("angle_deg", "amplitude", "duration"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise DesignError(f"scenario.{name} must be a finite number, got {v!r}")
        if self.amplitude == 0:
            raise DesignError("scenario.amplitude must be non-zero")
        if abs(self.angle_deg) > MAX_ANGLE_DEG:
            raise DesignError(
                f"scenario.angle_deg must be within ±{MAX_ANGLE_DEG:g} degrees, got {self.angle_deg:.3g}"
            )
        if abs(self.amplitude) > MAX_AMPLITUDE:
            raise DesignError(
                f"scenario.amplitude must be within ±{MAX_AMPLITUDE:.0e} (m or rad), "
                f"got {self.amplitude:.3g}"
            )
        if self.duration <= 0:
            raise DesignError(f"scenario.duration must be positive, got {self.duration!r}")

    @property
    def theta(self) -> float:
        return math.radians(self.angle_deg)

    @property
    def targets(self) -> tuple[float, float]:
        """Final commanded positions ``(A cos theta, A sin theta)``, with exact zeros at
        multiples of 90 deg (so that an uncommanded axis is recognised as such)."""
        a = self.amplitude
        c, s = math.cos(self.theta), math.sin(self.theta)
        snap = lambda v: 0.0 if abs(v) < 1e-15 else v  # noqa: E731
        return a * snap(c), a * snap(s)

    def sample(self, sample_time: float) -> Reference:
        t = time_grid(self.duration, sample_time)
        tx, ty = self.targets
        return Reference(
            t=t,
            x=np.full_like(t, tx),
            y=np.full_like(t, ty),
            theta=np.full_like(t, self.theta),
            **sampled_loads(t, self.load_x, self.load_y),
        )

    def as_dict(self) -> dict:
        return {
            "kind": "step",
            "angle_deg": self.angle_deg,
            "amplitude": self.amplitude,
            "duration": self.duration,
            **_loads_dict(self.load_x, self.load_y),
        }


ArrayOrCallable = np.ndarray | Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class TrajectoryScenario:
    """A reference trajectory ``P_dx(t), P_dy(t)`` with tangent angle ``theta(t)``.

    Parameters
    ----------
    px, py
        Callables of time (s) returning metres, vectorised over an array of times.
    duration
        Length of the run in s.
    theta
        Callable giving the tangent angle in rad. If omitted, it is computed from the
        reference velocity (``atan2(dy, dx)`` by central differences), held where the
        reference is at rest.
    path
        The geometric path, for the true (nearest-point) contour error; if omitted,
        the sampled reference itself is used as a polyline.
    name
        Label for reports.
    """

    px: Callable[[np.ndarray], np.ndarray]
    py: Callable[[np.ndarray], np.ndarray]
    duration: float
    theta: Callable[[np.ndarray], np.ndarray] | None = None
    path: Path | None = None
    name: str = "trajectory"
    settings: dict = field(default_factory=dict, compare=False)
    load_x: Load | None = None
    load_y: Load | None = None
    kind = "trajectory"

    def __post_init__(self) -> None:
        if not (isinstance(self.duration, int | float) and math.isfinite(self.duration)):
            raise DesignError(f"scenario.duration must be a finite number, got {self.duration!r}")
        if self.duration <= 0:
            raise DesignError(f"scenario.duration must be positive, got {self.duration!r}")

    @classmethod
    def along_curve(
        cls,
        curve: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
        move_time: float,
        dwell: float,
        theta: Callable[[np.ndarray], np.ndarray] | None = None,
        *,
        name: str = "trajectory",
        settings: dict | None = None,
    ) -> TrajectoryScenario:
        """The point ``curve(s) -> (x, y)`` with ``s`` running linearly from 0 to 1 in
        ``move_time`` s, then at rest at ``curve(1)`` for ``dwell`` s; the path (for the
        true contour error) is the curve itself."""

        def s(t):
            return np.clip(np.asarray(t, float) / move_time, 0.0, 1.0)

        return cls(
            px=lambda t: curve(s(t))[0],
            py=lambda t: curve(s(t))[1],
            theta=theta,
            duration=move_time + dwell,
            path=Path.from_curve(curve, 0.0, 1.0),
            name=name,
            settings=dict(settings or {}),
        )

    def sample(self, sample_time: float) -> Reference:
        t = time_grid(self.duration, sample_time)
        x = np.broadcast_to(np.asarray(self.px(t), dtype=float), t.shape).copy()
        y = np.broadcast_to(np.asarray(self.py(t), dtype=float), t.shape).copy()
        if self.theta is not None:
            th = np.broadcast_to(np.asarray(self.theta(t), dtype=float), t.shape).copy()
        else:
            th = tangent_angle(x, y)
        for name, arr in (("P_dx", x), ("P_dy", y), ("theta", th)):
            if not np.all(np.isfinite(arr)):
                raise DesignError(f"trajectory {self.name!r}: {name}(t) is not finite everywhere")
        return Reference(t=t, x=x, y=y, theta=th, **sampled_loads(t, self.load_x, self.load_y))

    def as_dict(self) -> dict:
        return {"kind": self.name, **self.settings, **_loads_dict(self.load_x, self.load_y)}


def sampled_curvature(x: Any, y: Any, theta: Any) -> np.ndarray:
    """The curvature (1/m) of a sampled path from its tangent angle (rad): see
    :meth:`Reference.curvature`."""
    x, y, th = (np.asarray(a, dtype=float) for a in (x, y, theta))
    if x.size < 2:
        return np.zeros(x.size)
    ds = np.hypot(np.diff(x), np.diff(y))
    length = np.r_[ds, 0.0] + np.r_[0.0, ds]
    turn = np.r_[th[1:], th[-1]] - np.r_[th[0], th[:-1]]
    turn = (turn + math.pi) % (2.0 * math.pi) - math.pi
    with np.errstate(divide="ignore", invalid="ignore"):
        k = turn / length
    return np.where(length > 0.0, k, 0.0)


def tangent_angle(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Tangent angle (rad) of a sampled path, held through samples where it does not move."""
    dx, dy = np.gradient(x), np.gradient(y)
    moving = np.hypot(dx, dy) > 1e-15 * max(1.0, float(np.max(np.abs(np.r_[x, y]))))
    th = np.arctan2(dy, dx)
    if not np.any(moving):
        return np.zeros_like(x)
    idx = np.where(moving, np.arange(x.size), 0)
    np.maximum.accumulate(idx, out=idx)
    first = int(np.argmax(moving))
    idx[:first] = first
    return np.unwrap(th[idx])
