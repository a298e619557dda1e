"""Block-centre detection with OpenCV: the mean of the block's edge points (paper, sec. 4.1).

The paper finds "the pixel coordinates x and y in the centre of the object" "by determining the
mean of the coordinates of edge points of the block". This module does the same on an RGB image:

1. **Segment the block by colour** (:func:`block_mask`). The block is a saturated colour (default:
   the red of :class:`gmm_grasp.cell.BlockSpec`) on a grey, unsaturated table. A pixel
   belongs to the block when its hue is within ``hue_tol_deg`` of the reference hue (circular
   distance, so both ends of the red hue range are caught), its HSV saturation is at least
   ``min_saturation`` and its value (brightness) at least ``min_value``. Shading changes value,
   hardly hue or saturation, so every face of the cube passes. The largest 8-connected component,
   holes filled, is the block (speckle and smaller distractors are ignored). There is no
   morphological opening: it would cut the silhouette's sharp corners, which are corners of the
   top face too, and unevenly (the silhouette is not point-symmetric).
2. **Choose the region whose edges count** (``target``):

   * ``"top"`` (default): only the cube's *top face* (:func:`top_face_mask`). TinyRenderer shades
     each face of the cube flat, so inside the block the faces are distinct brightness levels
     (pybullet's default lighting: top 202, sides 129-157 in the red channel). The levels are
     found by recursive Otsu splitting of the block's brightness histogram; the top face is the
     level with the most pixels (the camera looks nearly straight down, so the top is by far the
     largest visible face). Its pixels are majority-filtered (3x3), reduced to the largest
     component and replaced by their convex hull (a face is convex; this undoes notches that
     pixel noise cuts into the boundary).
   * ``"silhouette"``: the whole block outline -- the paper's literal method.

3. **Edge points** (:func:`edge_points`): ``cv2.Canny`` on the binary region mask. On a step,
   Canny marks the pixel on the lower-index side (a half-pixel shift along the gradient), so it
   is run on the mask and on the mask rotated by 180 degrees and the union is kept: a two-pixel
   band straddling the boundary, whose centre line is the boundary. The edge set of a
   point-symmetric region is then point-symmetric itself, so its mean is the region's centre
   exactly (tested on drawn rectangles).
4. **Centre** = mean of the edge points' pixel coordinates.

Why ``"top"`` is the default: the perspective bias of the silhouette
---------------------------------------------------------------------
The grasp target, and the point the camera of :class:`gmm_grasp.sim.layout.Layout` is calibrated
on, is the centre of the block's *top face*. The calibrated camera is 0.67 m above the blocks but
its nadir (the table point straight below it, pixel ~(734, 720)) lies ~0.2 m from the work area,
so it also sees the one or two side faces that face it; they appear between the top face and the
nadir, and the silhouette's edge points, spread over them too, have their mean pulled towards the
nadir. Measured at 1600 x 1200 with TinyRenderer in the scene of ``tests/perception/test_vision.py``
(210 blocks on 60 mm grids over x in [0.275, 0.40] m, y in [-0.16, 0.03] m -- Tables 1 and 2 lie
inside -- at yaws 0-75 deg; the tests check 108 of them; error = distance from
``camera.project(top centre)``):

* ``"top"``: mean 0.20 px, max 0.60 px;
* ``"silhouette"``: mean 11.0 px, max 16.7 px, min 5.4 px, always within 12 deg of the direction
  towards the nadir.

Gaussian pixel noise of sigma = 5 grey levels leaves the ``"top"`` numbers unchanged (max 0.60 px);
at sigma = 10, thin side faces start to leak into the top face's band: mean 0.24 px, max 1.0-2.0 px
depending on the noise draw. The residual of ``"top"`` is rasterisation: without
anti-aliasing each edge is only known to within a pixel (a drawn square at a random sub-pixel pose
gives up to ~0.73 px). For the same reason, at ``camera.scaled(0.5)`` the ``"top"`` error is up to
0.51 (mean 0.20) *half-resolution* pixels.

The paper's real camera may well have had the silhouette bias; it would have been absorbed into its
demonstrations, since the same detector produced the training and the test pixels. Here the camera
is calibrated on the top centre, so the bias would be an error of ~4 mm on the table.

Limitation of ``"top"``: it needs the top face to be lit differently from the visible sides (by
at least ``min_level_gap`` = 12 grey levels). That holds for pybullet's default lighting, which
:class:`gmm_grasp.sim.world.GraspWorld` uses; with e.g. ``lightDirection=(1, 1, 1)`` the faces come
out at 173-189 and ``"top"`` degrades to the silhouette. A block cut by the image border gives a
biased centre; :attr:`BlockDetection.touches_border` flags it.

Conventions
-----------
* Images are ``(H, W, 3)`` uint8 RGB (an ``(H, W, 4)`` RGBA image is accepted; alpha is dropped),
  as returned by ``pybullet.getCameraImage`` (``rgba[..., :3]``).
* Pixel coordinates are ``(u, v)`` = (column, row), ``(0, 0)`` = the *centre* of the top-left
  pixel -- the convention of :mod:`gmm_grasp.perception.camera`. A pixel ``img[j, i]`` is the point
  ``(i, j)``.
* Everything is vectorised numpy/OpenCV; there are no Python loops over pixels.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from numpy.typing import NDArray

from gmm_grasp.cell import BlockSpec

__all__ = [
    "BlockDetection",
    "BlockNotFoundError",
    "DEFAULT_COLOR",
    "TARGETS",
    "as_rgb",
    "block_mask",
    "detect_block",
    "detect_block_center",
    "edge_points",
    "top_face_mask",
]

#: Reference block colour, RGB in [0, 1]: the red of :class:`gmm_grasp.cell.BlockSpec`.
DEFAULT_COLOR: tuple[float, float, float] = BlockSpec().color
#: Accepted values of ``target``.
TARGETS: tuple[str, ...] = ("top", "silhouette")

Target = Literal["top", "silhouette"]

_MARGIN = 4  # px around the block's bounding box in which detect_block works


class BlockNotFoundError(ValueError):
    """No block (or no top face of one) large enough is visible in the image."""


@dataclass(frozen=True, eq=False)
class BlockDetection:
    """The result of :func:`detect_block`: every intermediate step, for display and checks.

    Attributes
    ----------
    center : (float, float)
        ``(u, v)`` in pixels, ``(0, 0)`` = centre of the top-left pixel: mean of ``edge_points``.
    edge_points : ndarray, shape (n, 2), float
        ``(u, v)`` of every edge pixel of ``mask``.
    edges : ndarray, shape (H, W), bool
        The edge pixels (symmetrised Canny of ``mask``).
    mask : ndarray, shape (H, W), bool
        The region whose edges are used: the top face (``target="top"``) or the whole block
        (``target="silhouette"``).
    block_mask : ndarray, shape (H, W), bool
        The whole block (largest colour component), whatever the target.
    area_px : int
        Number of pixels in ``mask``.
    target : str
        ``"top"`` or ``"silhouette"``.
    touches_border : bool
        The block reaches the image border, so part of it may be cut off and ``center`` biased.
    """

    center: tuple[float, float]
    edge_points: NDArray[np.float64]
    edges: NDArray[np.bool_]
    mask: NDArray[np.bool_]
    block_mask: NDArray[np.bool_]
    area_px: int
    target: str
    touches_border: bool


# ---------------------------------------------------------------------- input
def as_rgb(image) -> NDArray[np.uint8]:
    """Validate an image and return it as a C-contiguous ``(H, W, 3)`` uint8 RGB array.

    Accepts ``(H, W, 3)`` RGB or ``(H, W, 4)`` RGBA (alpha dropped) uint8 arrays; anything else
    (other dtypes, greyscale, wrong channel count, empty or non-array input) raises ValueError.
    """
    if not isinstance(image, np.ndarray):
        raise ValueError(f"image must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise ValueError(f"image must have dtype uint8, got {image.dtype}")
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise ValueError(f"image must have shape (H, W, 3) RGB or (H, W, 4) RGBA, got {image.shape}")
    if image.shape[0] < 3 or image.shape[1] < 3:
        raise ValueError(f"image must be at least 3 x 3 pixels, got {image.shape[:2]}")
    return np.ascontiguousarray(image[..., :3])


def _reference_hue_deg(color: Sequence[float] | None, min_saturation: float) -> float:
    c = np.asarray(DEFAULT_COLOR if color is None else color, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)) or np.any(c < 0) or np.any(c > 1):
        raise ValueError(f"color must be three RGB values in [0, 1], got {color!r}")
    hsv = cv2.cvtColor(c.astype(np.float32).reshape(1, 1, 3), cv2.COLOR_RGB2HSV)[0, 0]
    if hsv[1] < min_saturation or hsv[2] <= 0:
        raise ValueError(
            f"color {tuple(c)} is not saturated enough to segment by hue "
            f"(saturation {hsv[1]:.2f} < min_saturation {min_saturation})"
        )
    return float(hsv[0])


# ---------------------------------------------------------------------- segmentation
def block_mask(
    rgb,
    *,
    color: Sequence[float] | None = None,
    hue_tol_deg: float = 20.0,
    min_saturation: float = 0.4,
    min_value: float = 0.15,
    min_area_px: int = 30,
) -> NDArray[np.bool_]:
    """The block's pixels: ``(H, W)`` bool, the largest colour-matching 8-connected component,
    holes filled.

    Parameters
    ----------
    rgb : (H, W, 3) or (H, W, 4) uint8 image.
    color : RGB in [0, 1] of the block (default :data:`DEFAULT_COLOR`); only its hue is used.
    hue_tol_deg : accepted circular hue distance from ``color``'s hue, degrees.
    min_saturation, min_value : HSV saturation and value thresholds, in [0, 1].
    min_area_px : the component must have at least this many pixels, else
        :class:`BlockNotFoundError`.
    """
    img = as_rgb(rgb)
    h0 = _reference_hue_deg(color, min_saturation)
    hsv = cv2.cvtColor(img.astype(np.float32) * np.float32(1 / 255), cv2.COLOR_RGB2HSV)
    dh = np.abs((hsv[..., 0] - h0 + 180.0) % 360.0 - 180.0)
    raw = (dh <= hue_tol_deg) & (hsv[..., 1] >= min_saturation) & (hsv[..., 2] >= min_value)
    comp = _largest_component(raw.astype(np.uint8))
    area = int(comp.sum()) if comp is not None else 0
    if area < min_area_px:
        raise BlockNotFoundError(
            f"no block found: the largest region of the block colour has {area} px "
            f"(< min_area_px = {min_area_px}; colour-matching pixels before clean-up: "
            f"{int(raw.sum())}; hue within {hue_tol_deg} deg of {h0:.1f} deg, "
            f"saturation >= {min_saturation}, value >= {min_value})"
        )
    return _fill_holes(comp)


def top_face_mask(
    rgb,
    block: NDArray[np.bool_],
    *,
    min_area_px: int = 30,
    min_level_gap: float = 12.0,
    min_separation: float = 4.0,
    min_face_px: int = 10,
    band_sd: float = 3.0,
    sd_floor: float = 3.0,
    majority: int = 3,
) -> NDArray[np.bool_]:
    """The top face of the block: ``(H, W)`` bool (pixels of the convex hull of a subset of ``block``).

    A flat-shaded cube shows each face at one brightness level. The brightness (HSV value,
    ``max(R, G, B)``, 0-255) of the block's pixels is split into levels by recursive Otsu
    thresholding of its histogram: a class is split at its Otsu threshold while the two halves are
    distinct levels -- means at least ``min_level_gap`` grey levels and ``min_separation`` pooled
    within-class standard deviations apart (one Gaussian-noisy level splits at 2.65 SD), each with
    at least ``min_face_px`` pixels. The top face is the level with the most pixels (the camera
    looks nearly straight down, so the top is by far the largest visible face). Its pixels are
    those of ``block`` nearer to its mean than to the neighbouring levels' means and within
    ``band_sd`` robust standard deviations (1.4826 MAD, at least ``sd_floor``) of its median --
    which keeps out a small side face too close in brightness to be split off as a level of its
    own. Then a ``majority`` x ``majority`` majority filter (3x3 by default; 0 or 1: none) removes
    isolated pixels and one-pixel spurs (and the tip pixel of each corner),
    the largest 8-connected component is kept, and it is replaced by the pixels inside its convex
    hull (fills holes and notches cut by noise; a face is convex).

    Parameters
    ----------
    rgb : (H, W, 3) or (H, W, 4) uint8 image.
    block : (H, W) bool, the block's pixels (:func:`block_mask`).
    min_area_px : fewer pixels than this raises :class:`BlockNotFoundError`.
    min_level_gap, min_separation, min_face_px : when two brightness levels count as two faces.
    band_sd, sd_floor : width of the top face's brightness band.
    majority : odd window size of the majority filter (5 is more robust at sigma = 10 pixel
        noise, but cuts corners enough to raise the noise-free error to 0.75 px max).
    """
    img = as_rgb(rgb)
    block = np.asarray(block, dtype=bool)
    if block.shape != img.shape[:2]:
        raise ValueError(f"block mask shape {block.shape} does not match image {img.shape[:2]}")
    value = img.max(axis=2)
    hist = np.bincount(value[block], minlength=256).astype(float)
    if hist.sum() == 0:
        raise BlockNotFoundError("top face not found: the block mask is empty")
    levels = _brightness_levels(hist, min_level_gap, min_separation, min_face_px)
    counts = np.array([c for c, _, _ in levels])
    means = np.array([m for _, m, _ in levels])
    i = int(np.argmax(counts))
    lo = 0.5 * (means[i - 1] + means[i]) if i > 0 else -np.inf
    hi = 0.5 * (means[i] + means[i + 1]) if i + 1 < len(levels) else np.inf
    # ...and within band_sd robust standard deviations of the level's median, which keeps out
    # a small face too close in brightness to have been split off as a level of its own
    med, sd = _robust_level(hist, lo, hi, sd_floor)
    lo, hi = max(lo, med - band_sd * sd), min(hi, med + band_sd * sd)
    band = block & (value > lo) & (value < hi)
    band8 = band.astype(np.uint8) * 255
    if majority > 1:
        band8 = cv2.medianBlur(band8, int(majority))
    comp = _largest_component(band8)
    area = 0 if comp is None else int(comp.sum())
    if area < min_area_px:
        raise BlockNotFoundError(
            f"top face not found: the largest uniformly lit region of the block has {area} px "
            f"(< min_area_px = {min_area_px}; brightness band {lo:.1f}-{hi:.1f})"
        )
    return _convex_fill(comp)


def _robust_level(hist: NDArray[np.float64], lo: float, hi: float, sd_floor: float) -> tuple[float, float]:
    """Median and robust SD (1.4826 MAD, >= sd_floor) of the histogram's values in (lo, hi)."""
    x = np.arange(hist.size, dtype=float)
    h = np.where((x > lo) & (x < hi), hist, 0.0)
    c = np.cumsum(h)
    med = float(np.searchsorted(c, 0.5 * c[-1]))
    dev = np.abs(x - med)
    order = np.argsort(dev, kind="stable")
    cd = np.cumsum(h[order])
    mad = float(dev[order][np.searchsorted(cd, 0.5 * cd[-1])])
    return med, max(1.4826 * mad, sd_floor)


def _brightness_levels(
    hist: NDArray[np.float64], min_gap: float, min_sep: float, min_count: int
) -> list[tuple[float, float, float]]:
    """Recursive Otsu split of a 256-bin histogram: sorted ``[(count, mean, var), ...]`` levels.

    Loops run over histogram classes (a handful), never over pixels.
    """
    x = np.arange(hist.size, dtype=float)
    done, todo = [], [(0, hist.size)]
    while todo:
        a, b = todo.pop()
        h, xs = hist[a:b], x[a:b]
        w0 = np.cumsum(h)[:-1]
        s0 = np.cumsum(h * xs)[:-1]
        q0 = np.cumsum(h * xs * xs)[:-1]
        n, s, q = h.sum(), (h * xs).sum(), (h * xs * xs).sum()
        w1, s1, q1 = n - w0, s - s0, q - q0
        ok = (w0 >= min_count) & (w1 >= min_count)
        if ok.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                m0, m1 = s0 / w0, s1 / w1
                between = np.where(ok, w0 * w1 * (m1 - m0) ** 2, -1.0)
            t = int(np.argmax(between))
            var_w = (q0[t] - s0[t] * m0[t] + q1[t] - s1[t] * m1[t]) / n  # pooled within-class
            gap = m1[t] - m0[t]
            if gap >= min_gap and gap >= min_sep * np.sqrt(max(var_w, 0.0)):
                todo += [(a, a + t + 1), (a + t + 1, b)]
                continue
        if n > 0:
            mean = s / n
            done.append((float(n), float(mean), float(q / n - mean * mean)))
    return sorted(done, key=lambda c: c[1])


def _largest_component(m: NDArray[np.uint8]) -> NDArray[np.bool_] | None:
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n <= 1:
        return None
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == best


def _touches_border(m: NDArray[np.bool_]) -> bool:
    return bool(m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any())


def _fill_holes(m: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``m`` with every hole filled (its outer contours, filled), ``(H, W)`` bool."""
    contours, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = np.zeros(m.shape, np.uint8)
    cv2.drawContours(out, contours, -1, 1, thickness=cv2.FILLED)
    return out.astype(bool) | m


def _convex_fill(m: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """The pixels whose centres lie in the convex hull of ``m``'s pixel centres, ``(H, W)`` bool.

    A cube face and a cube's silhouette are convex: this removes notches and holes left by noise
    (each stray edge pixel would pull the edge-point mean by ~radius / n_edges, ~0.15 px), and
    returns a rasterised convex region unchanged. (``cv2.fillConvexPoly`` would also paint every
    pixel the outline touches, a partial one-pixel ring; instead each row of the hull's bounding
    box is filled between the hull's exact left and right crossings, vectorised over rows x edges.)
    """
    hull = cv2.convexHull(cv2.findNonZero(m.astype(np.uint8)))[:, 0, :].astype(float)  # (k, 2)
    out = m.copy()
    if len(hull) < 3:
        return out
    (u0, v0), (u1, v1) = hull.min(axis=0).astype(int), hull.max(axis=0).astype(int)
    rows = np.arange(v0, v1 + 1, dtype=float)[:, None]  # (R, 1)
    pa, pb = hull, np.roll(hull, -1, axis=0)  # edges pa -> pb, (k, 2)
    lo_v, hi_v = np.minimum(pa[:, 1], pb[:, 1]), np.maximum(pa[:, 1], pb[:, 1])
    dv = pb[:, 1] - pa[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dv != 0, (rows - pa[:, 1]) / dv, 0.0)
    cross = pa[:, 0] + t * (pb[:, 0] - pa[:, 0])  # (R, k) u where each edge meets each row
    hit = (rows >= lo_v) & (rows <= hi_v)
    # a horizontal edge meets its row along its whole length: both end points count
    left = np.where(hit, np.where(dv != 0, cross, np.minimum(pa[:, 0], pb[:, 0])), np.inf).min(axis=1)
    right = np.where(hit, np.where(dv != 0, cross, np.maximum(pa[:, 0], pb[:, 0])), -np.inf).max(axis=1)
    cols = np.arange(u0, u1 + 1, dtype=float)
    out[v0 : v1 + 1, u0 : u1 + 1] |= (cols >= left[:, None] - 1e-9) & (cols <= right[:, None] + 1e-9)
    return out


# ---------------------------------------------------------------------- edges
def edge_points(mask) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Edges of a binary region: ``(edges (H, W) bool, points (n, 2) float (u, v))``.

    ``cv2.Canny`` of the 0/255 mask, united with the Canny of the mask rotated by 180 degrees
    (rotated back): Canny alone marks the lower-index pixel of every step, a systematic half-pixel
    shift; the union is a two-pixel band centred on the boundary, and is point-symmetric whenever
    the region is, so the mean of the points is the region's centre of symmetry.
    """
    m = np.asarray(mask, dtype=bool)
    if m.ndim != 2:
        raise ValueError(f"mask must be 2-D, got shape {m.shape}")
    m8 = np.ascontiguousarray(m.astype(np.uint8) * 255)
    e = cv2.Canny(m8, 100, 200, L2gradient=True) > 0
    e |= (cv2.Canny(np.ascontiguousarray(m8[::-1, ::-1]), 100, 200, L2gradient=True) > 0)[::-1, ::-1]
    rows, cols = np.nonzero(e)
    return e, np.column_stack([cols, rows]).astype(float)


# ---------------------------------------------------------------------- detection
def detect_block(
    rgb,
    *,
    target: Target = "top",
    color: Sequence[float] | None = None,
    hue_tol_deg: float = 20.0,
    min_saturation: float = 0.4,
    min_value: float = 0.15,
    min_area_px: int = 30,
) -> BlockDetection:
    """Detect the block and return every step of the pipeline (see the module docstring).

    Parameters
    ----------
    rgb : (H, W, 3) RGB or (H, W, 4) RGBA uint8 image.
    target : ``"top"`` (default: edges of the top face only; max 0.60 px, mean 0.20 px from the
        projected top centre in the 1600 x 1200 renders of the tests) or ``"silhouette"`` (edges
        of the whole outline, the paper's literal method; biased 5-17 px, mean 11 px, towards the
        camera's nadir -- see the module docstring).
    color, hue_tol_deg, min_saturation, min_value, min_area_px : see :func:`block_mask`
        (``min_area_px`` also applies to the top face).

    Raises
    ------
    BlockNotFoundError (a ValueError) if no block of at least ``min_area_px`` pixels is visible;
    ValueError for a malformed image, colour or target.
    """
    if target not in TARGETS:
        raise ValueError(f"target must be one of {TARGETS}, got {target!r}")
    img = as_rgb(rgb)
    block = block_mask(
        img,
        color=color,
        hue_tol_deg=hue_tol_deg,
        min_saturation=min_saturation,
        min_value=min_value,
        min_area_px=min_area_px,
    )
    # work in the block's bounding box (+ a margin that keeps Canny and the 3x3 filters exact)
    rows, cols = np.flatnonzero(block.any(axis=1)), np.flatnonzero(block.any(axis=0))
    v0, v1 = max(rows[0] - _MARGIN, 0), min(rows[-1] + _MARGIN + 1, block.shape[0])
    u0, u1 = max(cols[0] - _MARGIN, 0), min(cols[-1] + _MARGIN + 1, block.shape[1])
    box = np.s_[v0:v1, u0:u1]
    sub = top_face_mask(img[box], block[box], min_area_px=min_area_px) if target == "top" else block[box]
    sub_edges, pts = edge_points(sub)
    if len(pts) == 0:  # a region filling the whole image has no edges
        raise BlockNotFoundError("the block region has no edge points (does it fill the image?)")
    pts += (u0, v0)
    region, edges = np.zeros_like(block), np.zeros_like(block)
    region[box], edges[box] = sub, sub_edges
    c = pts.mean(axis=0)
    return BlockDetection(
        center=(float(c[0]), float(c[1])),
        edge_points=pts,
        edges=edges,
        mask=region,
        block_mask=block,
        area_px=int(region.sum()),
        target=target,
        touches_border=_touches_border(block),
    )


def detect_block_center(
    rgb,
    *,
    target: Target = "top",
    color: Sequence[float] | None = None,
    **kwargs,
) -> tuple[float, float]:
    """Pixel ``(u, v)`` of the block centre: mean of its edge points (paper, sec. 4.1).

    ``(0, 0)`` is the centre of the top-left pixel, ``u`` the column, ``v`` the row. Keyword
    arguments as :func:`detect_block`; ``target="top"`` (default) measures the top face, which
    :class:`gmm_grasp.sim.layout.Layout`'s camera is calibrated on; ``"silhouette"`` is the paper's
    literal method, biased by 5-17 px under the calibrated camera's perspective (module docstring).
    """
    return detect_block(rgb, target=target, color=color, **kwargs).center
