"""Contour error: Eq. 1 for a line (and the tangent-line estimate on curves), and the
true nearest-point distance to a path given as points or as a parametric curve.

Sign convention (METHOD.md §1): with tracking errors ``e = P_d - P_a`` and the path
direction ``(cos theta, sin theta)``, ``eps = sin(theta) e_x - cos(theta) e_y`` is the
signed distance of the actual point from the line through the reference point; it is
positive when the actual point lies to the *left* of the direction of travel.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .errors import DesignError

__all__ = [
    "Path",
    "contour_error",
    "contour_projections",
]


def contour_error(e_x, e_y, theta):
    """Eq. 1: ``eps = C_x e_x - C_y e_y`` with ``C_x = sin theta``, ``C_y = cos theta``.

    Parameters
    ----------
    e_x, e_y
        Tracking errors ``P_d - P_a`` (m), any broadcastable shapes.
    theta
        Angle of the line (tangent) to the X axis, rad.
    """
    return np.sin(theta) * np.asarray(e_x) - np.cos(theta) * np.asarray(e_y)


def contour_projections(e_x, e_y, theta):
    """Projections of the contour error on the axes (Section 2.2):
    ``eps_x = e_x C_x^2 - e_y C_x C_y``, ``eps_y = e_x C_x C_y - e_y C_y^2``.

    They equal ``eps * (C_x, C_y)``: the contour-error vector is normal to the line.
    """
    cx, cy = np.sin(theta), np.cos(theta)
    e_x, e_y = np.asarray(e_x), np.asarray(e_y)
    return e_x * cx**2 - e_y * cx * cy, e_x * cx * cy - e_y * cy**2


@dataclass(frozen=True)
class Path:
    """A planar path for the true contour error: a polyline of vertices, optionally
    refined against a parametric curve.

    Build with :meth:`from_points` (the polyline itself is the path) or
    :meth:`from_curve` (a callable ``s -> (x, y)`` on ``[s0, s1]``, sampled densely and
    refined to the exact nearest point by a bracketed minimisation).
    """

    vertices: np.ndarray  # (M, 2)
    params: np.ndarray | None = None  # (M,) curve parameter at each vertex
    curve: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None

    @staticmethod
    def from_points(x, y) -> Path:
        v = np.column_stack([np.asarray(x, float).ravel(), np.asarray(y, float).ravel()])
        if v.shape[0] < 2:
            raise DesignError("a path needs at least two points")
        if not np.all(np.isfinite(v)):
            raise DesignError("path points must be finite")
        return Path(vertices=v)

    @staticmethod
    def from_curve(curve, s0: float, s1: float, samples: int = 4001) -> Path:
        s = np.linspace(s0, s1, samples)
        x, y = curve(s)
        p = Path.from_points(x, y)
        return Path(vertices=p.vertices, params=s, curve=curve)

    def distance(self, x, y, *, neighbours: int = 8) -> np.ndarray:
        """Distance (m, non-negative) from each point ``(x, y)`` to the nearest point of the path."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        q = np.column_stack([x.ravel(), y.ravel()])
        v = self.vertices
        m = v.shape[0]
        k = min(neighbours, m)
        _, idx = cKDTree(v).query(q, k=k)
        idx = np.asarray(idx).reshape(q.shape[0], k)
        best = np.full(q.shape[0], np.inf)
        best_seg = np.zeros(q.shape[0], dtype=int)
        best_u = np.zeros(q.shape[0])
        # Check the segments on either side of each candidate vertex.
        for j in range(k):
            for seg in (idx[:, j] - 1, idx[:, j]):
                seg = np.clip(seg, 0, m - 2)
                a, b = v[seg], v[seg + 1]
                ab = b - a
                den = np.einsum("ij,ij->i", ab, ab)
                u = np.einsum("ij,ij->i", q - a, ab) / np.where(den > 0, den, 1.0)
                u = np.clip(u, 0.0, 1.0)
                d = np.hypot(*(a + u[:, None] * ab - q).T)
                better = d < best
                best = np.where(better, d, best)
                best_seg = np.where(better, seg, best_seg)
                best_u = np.where(better, u, best_u)
        if self.curve is not None:
            best = self._refine(q, best_seg, best_u, best)
        return best.reshape(x.shape)

    def _refine(self, q, seg, u, dist):
        """Golden-section search for the exact nearest curve parameter around the polyline hit."""
        s = self.params
        m = s.size
        lo = s[np.clip(seg - 1, 0, m - 1)]
        hi = s[np.clip(seg + 2, 0, m - 1)]
        f = lambda p: np.hypot(*(np.vstack(self.curve(p)).T - q).T)  # noqa: E731
        g = (np.sqrt(5.0) - 1.0) / 2.0
        a, b = lo.copy(), hi.copy()
        c, d = b - g * (b - a), a + g * (b - a)
        fc, fd = f(c), f(d)
        for _ in range(60):
            left = fc < fd
            b = np.where(left, d, b)
            a = np.where(left, a, c)
            c_new = b - g * (b - a)
            d_new = a + g * (b - a)
            c, d = c_new, d_new
            fc, fd = f(c), f(d)
        refined = np.minimum(fc, fd)
        return np.minimum(dist, refined)
