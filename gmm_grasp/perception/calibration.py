"""The camera calibrated from the demonstrations, and the positional deviation Δd it measures.

The paper never calibrates its camera, but its Table 1 pairs every pixel observation with the
joint angles that grasp the block there. Forward kinematics turns those joint angles into tool
positions, so Table 1 is also a set of 3-D ↔ pixel correspondences: enough to fit a pinhole
camera (:func:`fit_camera`, the one calibration every chapter and the simulated cell use) and to
measure, for any joint vector and pixel target, the paper's positional deviation Δd (eq. 22) on
the table plane (:func:`position_error`).

Which 3-D point a demonstration's pixel is the image of is a modelling choice, made by the
caller: chapter 1 takes the tool flange (the block lies on the flange's vertical, and the flange
stands for it); the simulated cell (:class:`gmm_grasp.sim.layout.Layout`) takes the top centre of
a block resting under the tool point, which is what its camera renders.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.data import SampleSet
from gmm_grasp.perception.camera import DEFAULT_IMAGE_SIZE, Camera
from gmm_grasp.robot.kinematics import flange_position


@dataclass(frozen=True, eq=False)
class CameraFit:
    """A camera fitted to demonstrations, with its residuals.

    Attributes
    ----------
    camera : the fitted :class:`~gmm_grasp.perception.camera.Camera`
    points : (n, 3) m, the 3-D points whose images the pixels are (default: the flanges)
    pixels : (n, 2) px, the observed pixels
    residuals_px : (n, 2) px, projected minus observed
    residuals_mm : (n,) mm, horizontal distance between each observed pixel, back-projected onto
        its own point's height, and the point itself: the residual expressed on the table
    plane_z : float, m, the mean height of the points: the plane on which pixels are read
    """

    camera: Camera
    points: NDArray[np.float64]
    pixels: NDArray[np.float64]
    residuals_px: NDArray[np.float64]
    residuals_mm: NDArray[np.float64]
    plane_z: float

    @property
    def rms_px(self) -> float:
        """Root-mean-square reprojection error (Euclidean, per point), px."""
        return float(np.sqrt(np.mean(np.sum(self.residuals_px**2, axis=1))))

    @property
    def rms_mm(self) -> float:
        """Root-mean-square residual on the table plane, mm."""
        return float(np.sqrt(np.mean(self.residuals_mm**2)))


def fit_camera(
    samples: SampleSet,
    *,
    focal_px: float,
    points: ArrayLike | None = None,
    principal_point: tuple[float, float] | None = None,
    image_size: tuple[int, int] = DEFAULT_IMAGE_SIZE,
    fit_focal: bool = False,
) -> CameraFit:
    """Fit a pinhole camera to the demonstrations: their pixels as images of 3-D points.

    Parameters
    ----------
    samples : SampleSet
        The demonstrations (Table 1): pixels (n, 2) and joint angles (n, 6).
    focal_px : float
        The assumed focal length in px (``CellSetup.focal_px``); only the 6-dof pose is fitted
        unless ``fit_focal`` (see :meth:`gmm_grasp.perception.camera.Camera.fit`).
    points : (n, 3) m, optional
        The 3-D point each pixel is the image of. Default: the flange positions of the
        demonstrations' joint angles — the tool points straight down over the block, so the block
        centre lies on the flange's vertical and the flange stands for it (chapter 1's model).
    """
    points = flange_position(samples.joints) if points is None else np.asarray(points, dtype=float)
    if points.shape != (len(samples), 3):
        raise ValueError(f"points must have shape ({len(samples)}, 3), got {points.shape}")
    camera = Camera.fit(
        points,
        samples.pixels,
        focal_px=focal_px,
        principal_point=principal_point,
        image_size=image_size,
        fit_focal=fit_focal,
    )
    residuals_px = camera.reprojection_residuals(points, samples.pixels)
    on_plane = camera.backproject(samples.pixels, points[:, 2])
    residuals_mm = np.linalg.norm(on_plane[:, :2] - points[:, :2], axis=1) * 1000
    return CameraFit(
        camera,
        points,
        np.asarray(samples.pixels, float),
        residuals_px,
        residuals_mm,
        float(points[:, 2].mean()),
    )


def position_error(
    camera: Camera, pixels: ArrayLike, joints: ArrayLike, plane_z: float
) -> NDArray[np.float64]:
    """Δd of eq. 22 in mm: target (pixel read on the plane) vs where the joints put the tool.

    Parameters
    ----------
    camera : the fitted camera
    pixels : (..., 2) px, the pixel targets (where the block was seen)
    joints : (..., 6) rad, the joint vectors executed for those targets
    plane_z : m, the height of the plane on which pixels are read (the demonstrations' flange
        height, :attr:`CameraFit.plane_z`)

    Returns
    -------
    (...,) mm: ``sqrt((x_a − x_d)² + (y_a − y_d)²)`` with (x_d, y_d) the target on the plane and
    (x_a, y_a) the tool flange's horizontal position.
    """
    target = camera.backproject(pixels, plane_z)
    actual = flange_position(joints)
    return np.linalg.norm(actual[..., :2] - target[..., :2], axis=-1) * 1000
