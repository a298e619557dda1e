"""Areas of the pixel plane: the trained area, the test areas around it, and points inside them.

The paper calls the region covered by the demonstrations the *trained area* and the region the
improved model expands into the *new* (untrained) area, but never gives their boundaries. Here
an area is a convex polygon in pixel coordinates: the trained area is the convex hull of the
demonstrations' pixels, and test areas are rectangles given by their corners. Distances are in
pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull


@dataclass(frozen=True, eq=False)
class ConvexArea:
    """A convex polygon in the pixel plane, vertices (m, 2) in counter-clockwise order."""

    vertices: NDArray[np.float64]

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
            raise ValueError(f"vertices must have shape (m >= 3, 2), got {v.shape}")
        # orient counter-clockwise (in x-right, y-up terms) so "inside" is left of every edge
        if _signed_area(v) < 0:
            v = v[::-1]
        if abs(_signed_area(v)) < 1e-12:
            raise ValueError("the polygon has no area (its vertices are collinear)")
        v.setflags(write=False)
        object.__setattr__(self, "vertices", v)

    @classmethod
    def hull(cls, points: ArrayLike) -> ConvexArea:
        """The convex hull of ``points`` (n, 2), e.g. the demonstrations' pixels."""
        pts = np.asarray(points, dtype=float)
        return cls(pts[ConvexHull(pts).vertices])

    @classmethod
    def rectangle(cls, x_min: float, x_max: float, y_min: float, y_max: float) -> ConvexArea:
        """An axis-aligned rectangle; refuses empty or inverted bounds."""
        if not (x_max > x_min and y_max > y_min):
            raise ValueError(f"empty rectangle x [{x_min}, {x_max}], y [{y_min}, {y_max}]")
        return cls(np.array([[x_min, y_min], [x_max, y_min], [x_max, y_max], [x_min, y_max]], float))

    @property
    def area(self) -> float:
        """Area in px²."""
        return abs(_signed_area(self.vertices))

    def _edge_terms(self, points: ArrayLike):
        p = np.asarray(points, dtype=float)
        a = self.vertices
        b = np.roll(a, -1, axis=0)
        edge = b - a  # (m, 2)
        rel = p[..., None, :] - a  # (..., m, 2)
        cross = edge[:, 0] * rel[..., 1] - edge[:, 1] * rel[..., 0]
        return p, a, edge, rel, cross

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True for points (..., 2) inside or on the boundary."""
        *_, cross = self._edge_terms(points)
        return np.all(cross >= -1e-9, axis=-1)

    def distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Euclidean distance (px) from points (..., 2) to the area; 0 inside."""
        p, a, edge, rel, _ = self._edge_terms(points)
        t = np.clip(np.sum(rel * edge, axis=-1) / np.sum(edge**2, axis=-1), 0.0, 1.0)
        nearest = a + t[..., None] * edge
        d = np.min(np.linalg.norm(p[..., None, :] - nearest, axis=-1), axis=-1)
        return np.where(self.contains(p), 0.0, d)

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """``n`` points drawn uniformly inside the area (rejection from the bounding box)."""
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n}")
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        out = np.empty((0, 2))
        while len(out) < n:
            batch = rng.uniform(lo, hi, size=(max(2 * (n - len(out)), 16), 2))
            out = np.vstack([out, batch[self.contains(batch)]])
        return out[:n]


def _signed_area(v: NDArray[np.float64]) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def pixel_grid(
    x_min: float, x_max: float, y_min: float, y_max: float, step: float
) -> tuple[NDArray, NDArray]:
    """A regular grid of pixel coordinates: ``(xx, yy)`` each (ny, nx), ends included."""
    if step <= 0:
        raise ValueError(f"step must be positive, got {step}")
    xs = np.arange(x_min, x_max + step / 2, step)
    ys = np.arange(y_min, y_max + step / 2, step)
    return np.meshgrid(xs, ys)
