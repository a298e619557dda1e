"""Areas of the pixel plane: the trained area, the test areas around it, and points inside them.

The paper calls the region covered by the demonstrations the *trained area* and the region the
improved model expands into the *new* (untrained) area, but never gives their boundaries. Here
an area is a convex polygon in pixel coordinates: the trained area is the convex hull of the
demonstrations' pixels, and test areas are rectangles given by their corners. Distances are in
pixels.

Two areas *overlap* when their intersection has a positive area (:meth:`ConvexArea.overlap_area`);
sharing an edge or a vertex is touching, not overlapping — the new area of the self-taught
expansion (``CellSetup.new_area_px``) starts exactly at the trained area's right edge.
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

    @classmethod
    def from_bounds(cls, bounds) -> ConvexArea:
        """The rectangle ``(x_min, x_max, y_min, y_max)`` (the layout of ``CellSetup.new_area_px``)."""
        try:
            values = [float(v) for v in bounds]
        except (TypeError, ValueError):
            raise ValueError(
                f"bounds must be four numbers (x_min, x_max, y_min, y_max), got {bounds!r}"
            ) from None
        if len(values) != 4 or not np.all(np.isfinite(values)):
            raise ValueError(
                f"bounds must be four finite numbers (x_min, x_max, y_min, y_max), got {bounds!r}"
            )
        return cls.rectangle(*values)

    @property
    def area(self) -> float:
        """Area in px²."""
        return abs(_signed_area(self.vertices))

    @property
    def centroid(self) -> NDArray[np.float64]:
        """(2,) the polygon's centre of area, px."""
        v = self.vertices
        w = np.roll(v, -1, axis=0)
        cross = v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]
        return ((v + w) * cross[:, None]).sum(axis=0) / (3.0 * cross.sum())

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the vertices, px."""
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])

    def intersection(self, other: ConvexArea) -> NDArray[np.float64]:
        """Vertices (k, 2) of the intersection polygon with ``other`` (Sutherland-Hodgman clipping
        of this polygon by each edge of ``other``); k < 3 when they only touch or are disjoint."""
        poly = self.vertices
        clip = other.vertices
        for a, b in zip(clip, np.roll(clip, -1, axis=0)):
            if len(poly) == 0:
                break
            edge = b - a
            side = edge[0] * (poly[:, 1] - a[1]) - edge[1] * (poly[:, 0] - a[0])  # >= 0: inside
            nxt = np.roll(poly, -1, axis=0)
            side_n = np.roll(side, -1)
            out = []
            for p, q, sp, sq in zip(poly, nxt, side, side_n):
                if sp >= 0:
                    out.append(p)
                if (sp >= 0) != (sq >= 0):
                    out.append(p + (q - p) * (sp / (sp - sq)))
            poly = np.array(out, dtype=float).reshape(-1, 2)
        return poly

    def overlap_area(self, other: ConvexArea) -> float:
        """Area (px²) of the intersection with ``other``: 0 if they are disjoint or only touch."""
        poly = self.intersection(other)
        return abs(_signed_area(poly)) if len(poly) >= 3 else 0.0

    def overlaps(self, other: ConvexArea, *, tol: float = 1e-9) -> bool:
        """True if the intersection with ``other`` has an area above ``tol`` times the smaller of
        the two areas (touching along an edge or at a vertex is not overlapping)."""
        return self.overlap_area(other) > tol * min(self.area, other.area)

    def within_image(self, size: tuple[int, int]) -> bool:
        """True if every vertex lies in the image ``size`` = (width, height) px, i.e. in
        [0, width − 1] x [0, height − 1]."""
        w, h = size
        v = self.vertices
        return bool(np.all((v >= 0) & (v <= np.array([w - 1, h - 1], dtype=float))))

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
