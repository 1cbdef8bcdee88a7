""":class:`PathScenario`: a path traversed with a feed profile, as a simulation scenario.

It is duck-compatible with :class:`~dualaxis.references.scenarios.TrajectoryScenario` wherever the
package takes a scenario: ``duration`` (s), ``sample(h) -> Reference``, ``path`` (with
``distance(x, y)``, for the true contour error), ``name`` and ``as_dict()``.

The simulators start both axes at rest at ``(0, 0)``. So that a run does not begin with
a step to the path's first point, the scenario by default moves the path so that it
starts there (``origin="start"``: ``offset = -start``); ``.path`` is always the geometry
*as run*, so contour errors against it are consistent with the reference.
``origin="absolute"`` keeps the given coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dualaxis.core.errors import DesignError
from dualaxis.elements.contour import contour_error
from dualaxis.references.paths.feed import Motion, SCurveProfile, TrapezoidalProfile
from dualaxis.references.paths.gcode import GcodeProgram, read_gcode
from dualaxis.references.paths.path import Path
from dualaxis.references.scenarios import Reference, time_grid

__all__ = ["ContourErrors", "PathScenario", "contour_errors"]

Profile = TrapezoidalProfile | SCurveProfile
ORIGINS = ("start", "absolute")


@dataclass(frozen=True)
class ContourErrors:
    """Contour errors of actual positions against a path (m, arrays of their shape).

    Attributes
    ----------
    distance
        Exact distance to the nearest point of the path (non-negative).
    signed
        The same with Eq. 1's sign: positive left of the direction of travel.
    eq1
        Eq. 1, ``sin(theta) e_x - cos(theta) e_y`` with ``e = reference - actual`` (the
        distance from the line through the *reference point*), or ``None`` without a
        reference. It differs from ``signed`` where the reference point is not the
        nearest path point (lag along a curve, corners).
    s
        Arc length (m) of the nearest path point.
    """

    distance: np.ndarray
    signed: np.ndarray
    eq1: np.ndarray | None
    s: np.ndarray


def contour_errors(path: Path, x: Any, y: Any, reference: Reference | None = None) -> ContourErrors:
    """Nearest-point contour errors of ``(x, y)`` (m) against ``path``, and Eq. 1 next to
    them when the sampled ``reference`` is given (``x, y`` of shape ``(..., K)``)."""
    near = path.nearest(x, y)
    eq1 = None
    if reference is not None:
        x, y = np.asarray(x, float), np.asarray(y, float)
        if x.shape[-1] != reference.t.size:
            raise DesignError(
                f"positions have {x.shape[-1]} samples, the reference {reference.t.size}"
            )
        eq1 = contour_error(reference.x - x, reference.y - y, reference.theta)
    return ContourErrors(near.distance, near.signed, eq1, near.s)


def _merged_dwells(prog: GcodeProgram) -> dict[int, float] | None:
    out: dict[int, float] = {}
    for joint, seconds, _line in prog.dwells:
        out[joint] = out.get(joint, 0.0) + seconds
    return out or None


def gcode_junctions(prog: GcodeProgram) -> np.ndarray | None:
    """The planner's code of each joint of a program (see
    :meth:`~dualaxis.references.paths.TrapezoidalProfile.plan`): the path mode of the
    move ending there (G64 P: the tolerance, m, as junction deviation; G61: 0; G61.1: -1;
    G64 alone: NaN, the profile's rule), and a free joint (inf) where G64 Q is set, both
    moves are G1 lines at one feed, and the joint lies within Q of the chord from the
    first's start to the second's end (the naive-CAM merge of near-collinear moves)."""
    n = prog.lines.size
    if n < 2:
        return None
    codes = prog.tolerance[:-1].copy()
    q = prog.merge[:-1]
    if np.any(q > 0):
        segs = prog.path.segments
        for i in np.flatnonzero(q > 0):
            a, b = segs[i], segs[i + 1]
            if not (prog.kinds[i] == 1 == prog.kinds[i + 1] and prog.feed[i] == prog.feed[i + 1]):
                continue
            if type(a).__name__ != "Line" or type(b).__name__ != "Line":
                continue
            chord = b.end - a.start
            c = float(np.hypot(*chord))
            d = a.end - a.start
            dev = abs(chord[0] * d[1] - chord[1] * d[0]) / c if c > 0 else float(np.hypot(*d))
            if dev <= q[i]:
                codes[i] = math.inf
    return None if np.all(np.isnan(codes)) else codes


def _non_negative(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
        raise DesignError(f"{what} must be a non-negative number of seconds, got {v!r}")
    return float(v)


@dataclass(frozen=True, eq=False)
class PathScenario:
    """A path, a feed profile, rest before and after.

    Parameters
    ----------
    path
        The geometry (:class:`~dualaxis.references.paths.Path`).
    profile
        :class:`~dualaxis.references.paths.TrapezoidalProfile` or :class:`~dualaxis.references.paths.SCurveProfile`.
    feeds
        Optional programmed feed per segment (m/s), capped by the profile's feed (G-code).
    dwell_before, dwell_after
        Rest (s) at the start point before the motion and at the end point after it.
    name
        Label for reports.
    origin
        ``"start"`` (default): run the path moved to start at ``(0, 0)``, where the
        simulated axes rest; ``"absolute"``: as given.
    settings
        Extra items for :meth:`as_dict` (for example the G-code source).
    junctions, dwells
        A program's path-control code per joint and its dwells (see
        :meth:`~dualaxis.references.paths.TrapezoidalProfile.plan`).

    Attributes
    ----------
    path
        The geometry as run (moved by ``offset``).
    offset
        ``(dx, dy)`` (m) added to the given path.
    motion
        The planned traversal (:class:`~dualaxis.references.paths.Motion`).
    duration
        ``dwell_before + motion.duration + dwell_after`` (s).
    """

    path: Path
    profile: Profile
    feeds: Sequence[float] | None = None
    dwell_before: float = 0.05
    dwell_after: float = 0.5
    name: str = "path"
    origin: str = "start"
    settings: dict = field(default_factory=dict, compare=False)
    junctions: Sequence[float] | None = None
    dwells: dict | None = None
    _memo: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    offset: tuple[float, float] = field(init=False)
    motion: Motion = field(init=False, repr=False)
    duration: float = field(init=False)
    kind = "path"

    def __post_init__(self) -> None:
        if not isinstance(self.path, Path):
            raise DesignError(f"PathScenario needs a Path, got {type(self.path).__name__}")
        if not isinstance(self.profile, TrapezoidalProfile | SCurveProfile):
            raise DesignError(
                "PathScenario profile must be a TrapezoidalProfile or an SCurveProfile, "
                f"got {type(self.profile).__name__}"
            )
        before = _non_negative(self.dwell_before, "dwell_before")
        after = _non_negative(self.dwell_after, "dwell_after")
        if self.origin not in ORIGINS:
            raise DesignError(f"origin must be one of {', '.join(ORIGINS)}, got {self.origin!r}")
        path = self.path
        off = (0.0, 0.0)
        if self.origin == "start":
            # (+ 0.0: a path starting at the origin reports 0.0, not -0.0)
            off = (0.0 - float(path.start[0]) + 0.0, 0.0 - float(path.start[1]) + 0.0)
            if off != (0.0, 0.0):
                path = path.translated(*off)
        feeds = None if self.feeds is None else tuple(float(f) for f in self.feeds)
        motion = self.profile.plan(path, feeds, self.junctions, self.dwells)
        for k, v in (
            ("path", path),
            ("feeds", feeds),
            ("offset", off),
            ("motion", motion),
            ("dwell_before", before),
            ("dwell_after", after),
            ("duration", before + motion.duration + after),
        ):
            object.__setattr__(self, k, v)

    @classmethod
    def from_gcode(
        cls,
        source: Any,
        profile: Profile,
        *,
        rapid_feed: float | None = None,
        feed_override: float = 1.0,
        ignore_z: bool = False,
        dwell_before: float = 0.05,
        dwell_after: float = 0.5,
        name: str | None = None,
        origin: str = "start",
    ) -> PathScenario:
        """A G-code program (text, a file or a read :class:`GcodeProgram`: see
        :func:`~dualaxis.references.paths.read_gcode`) run as a controller runs it: each
        segment at its programmed feed times ``feed_override`` (a fraction, 1.0 = 100 %),
        capped by ``profile.feed`` (the machine's maximum feed); rapids (G0) at
        ``rapid_feed`` (m/s, default the profile's feed); the program's path-control
        modes (G61, G61.1, G64 P Q) at its joints and its G4 dwells as rests."""

        prog = source if isinstance(source, GcodeProgram) else read_gcode(source, ignore_z=ignore_z)
        if isinstance(feed_override, bool) or not (
            isinstance(feed_override, int | float) and 0 < feed_override <= 10
        ):
            raise DesignError(
                f"the feed override must be within (0, 1000] %, got {feed_override!r}"
            )
        settings = {"gcode": prog.as_dict(), "feed_override": float(feed_override)}
        codes = gcode_junctions(prog)
        return cls(
            prog.path,
            profile,
            feeds=prog.feeds(
                rapid_feed if rapid_feed is not None else profile.feed, feed_override
            ).tolist(),
            dwell_before=dwell_before,
            dwell_after=dwell_after,
            name=name or prog.name,
            origin=origin,
            settings=settings,
            junctions=None if codes is None else codes.tolist(),
            dwells=_merged_dwells(prog),
        )

    def arc_length(self, sample_time: float) -> np.ndarray:
        """Arc length ``s`` (m) of the reference at each sample ``t_k = k h``."""
        return self._sampled(sample_time)[0].copy()

    def _sampled(self, sample_time: float) -> tuple[np.ndarray, Reference]:
        """``(s, reference)`` at ``sample_time``, computed once per sample time (a tuner
        samples the same scenario every generation); callers get copies."""
        key = float(sample_time)
        if key not in self._memo:
            t = time_grid(self.duration, key)
            # Evaluating the phase polynomials can step back by a rounding error where
            # the speed passes through 0; s(t) is monotone.
            s = np.maximum.accumulate(self.motion.s(t - self.dwell_before))
            x, y = self.path.point(s)
            theta = self.path.heading(s)
            kappa = np.asarray(self.path.curvature(s), dtype=float)
            if len(self._memo) >= 4:
                self._memo.clear()
            self._memo[key] = (s, Reference(t=t, x=x, y=y, theta=theta, kappa=kappa))
        return self._memo[key]

    def sample(self, sample_time: float) -> Reference:
        """The reference on ``t_k = k h``: position on the path at ``s(t)`` and the tangent
        angle there (unwrapped along the path; held at the start and end while at rest)."""
        ref = self._sampled(sample_time)[1]
        assert ref.kappa is not None  # set by _sampled
        return Reference(
            t=ref.t.copy(), x=ref.x.copy(), y=ref.y.copy(), theta=ref.theta.copy(),
            kappa=ref.kappa.copy(),
        )  # fmt: skip

    def window(self, sample_time: float, tags: str | Sequence[str] | None = None) -> np.ndarray:
        """Evaluation weights ``(K+1,)`` for the path metrics of
        :func:`~dualaxis.simulation.simulate_metrics`: 1 at the samples whose *reference*
        lies on a segment tagged with one of ``tags`` (``s0 <= s < s1`` of each
        :meth:`~dualaxis.references.paths.Path.span`), 0 elsewhere; every sample without ``tags``.

        The window follows the commanded position, so it is the same for every
        candidate: ``window(h, "circle")`` leaves out a circle test's over-run arcs
        (the evaluated turn of the actual point lags it by the tracking error).
        """
        s = self.arc_length(sample_time)
        if tags is None:
            return np.ones(s.size)
        names = (tags,) if isinstance(tags, str) else tuple(tags)
        w = np.zeros(s.size)
        for tag in names:
            spans = self.path.span(tag)
            if not spans:
                have = ", ".join(sorted({t for t in self.path.tags if t})) or "none"
                raise DesignError(f"no segment of the path is tagged {tag!r} (tags: {have})")
            for s0, s1 in spans:
                w[(s >= s0) & (s < s1)] = 1.0
        return w

    def contour_errors(self, result: Any) -> ContourErrors:
        """:func:`contour_errors` of a simulation result (``x, y`` and its ``reference``)."""
        return contour_errors(self.path, result.x, result.y, result.reference)

    def as_dict(self) -> dict:
        """What was run, JSON/TOML-ready: the path as run, the limits, the timing."""
        out: dict = {
            "kind": "path",
            "name": self.name,
            "duration": self.duration,
            "motion_time": self.motion.duration,
            "dwell_before": self.dwell_before,
            "dwell_after": self.dwell_after,
            "origin": self.origin,
            "offset": list(self.offset),
            "profile": self.profile.as_dict(),
            "path": self.path.as_dict(),
        }
        if self.feeds is not None:
            out["feeds"] = list(self.feeds)
        out.update(self.settings)
        return out
