"""The work space reconstructed from the demonstrations: where the tool was, what the camera saw.

The paper never calibrates its camera, but its Table 1 pairs every pixel observation with the
joint angles that grasp the block there. Forward kinematics turns those joint angles into tool
positions, so Table 1 is also a set of 3-D ↔ pixel correspondences: enough to fit a pinhole
camera (:func:`fit_camera`) and to measure, for any joint vector and pixel target, the paper's
positional deviation Δd (eq. 22) on the table plane (:func:`position_error`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.camera import DEFAULT_IMAGE_SIZE, Camera
from gmm_grasp.data import SampleSet
from gmm_grasp.kinematics import flange_position, tool_axis


@dataclass(frozen=True, eq=False)
class CameraFit:
    """A camera fitted to demonstrations, with its residuals.

    Attributes
    ----------
    camera : the fitted :class:`~gmm_grasp.camera.Camera`
    points : (n, 3) m, the flange positions used as 3-D points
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

    def summary(self) -> dict[str, float | list[float]]:
        """Headline numbers of the fit (px, mm, deg), keyed as the book quotes them."""
        cam = self.camera
        depth_mm = cam.to_camera(self.points)[:, 2].mean() * 1000
        return {
            "camera_rms_px": self.rms_px,
            "camera_max_px": float(np.linalg.norm(self.residuals_px, axis=1).max()),
            "camera_rms_mm": self.rms_mm,
            "camera_max_mm": float(self.residuals_mm.max()),
            "camera_focal_px": cam.focal_px,
            "camera_height_above_plane_mm": float((cam.position[2] - self.plane_z) * 1000),
            "camera_tilt_deg": float(np.degrees(cam.tilt)),
            "camera_position_mm": (cam.position * 1000).tolist(),
            "image_scale_px_per_mm": float(cam.focal_px / depth_mm),
        }


def fit_camera(
    samples: SampleSet,
    *,
    focal_px: float,
    principal_point: tuple[float, float] | None = None,
    image_size: tuple[int, int] = DEFAULT_IMAGE_SIZE,
    fit_focal: bool = False,
) -> CameraFit:
    """Fit a pinhole camera to the flange positions of ``samples`` and their pixels.

    The flange stands for the block: in the demonstrations the tool points straight down over
    the block, so the block's centre lies on the flange's vertical, and the camera's view of the
    block centre is modelled as the view of the flange point. The constrained camera model
    (known focal length, principal point, square pixels; 6-dof pose) is explained in
    :meth:`gmm_grasp.camera.Camera.fit`.
    """
    points = flange_position(samples.joints)
    camera = Camera.fit(points, samples.pixels, focal_px=focal_px, principal_point=principal_point,
                        image_size=image_size, fit_focal=fit_focal)
    residuals_px = camera.reprojection_residuals(points, samples.pixels)
    on_plane = camera.backproject(samples.pixels, points[:, 2])
    residuals_mm = np.linalg.norm(on_plane[:, :2] - points[:, :2], axis=1) * 1000
    return CameraFit(camera, points, np.asarray(samples.pixels, float), residuals_px, residuals_mm,
                     float(points[:, 2].mean()))


def position_error(camera: Camera, pixels: ArrayLike, joints: ArrayLike, plane_z: float) -> NDArray[np.float64]:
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


def flange_summary(train: SampleSet, new: SampleSet | None = None) -> dict[str, float]:
    """Headline geometry of the demonstrations (and optionally the new samples), in mm and deg.

    Keys: ``flange_height_mean_mm``, ``flange_height_range_mm`` (peak to peak),
    ``trained_extent_x_mm`` / ``_y_mm`` (peak-to-peak flange x / y), ``nearest_neighbour_mm``
    (median distance from a demonstration to its nearest neighbour), ``tool_tilt_max_deg``
    (largest angle between the tool axis and straight down, over all samples given) and, with
    ``new``, ``flange_height_new_min_mm`` / ``_max_mm``.
    """
    xyz = flange_position(train.joints)
    gaps = np.linalg.norm(xyz[:, None, :2] - xyz[None, :, :2], axis=-1)
    np.fill_diagonal(gaps, np.inf)
    joints = train.joints if new is None else np.r_[train.joints, new.joints]
    axis_z = tool_axis(joints)[:, 2]
    summary = {
        "flange_height_mean_mm": xyz[:, 2].mean() * 1000,
        "flange_height_range_mm": np.ptp(xyz[:, 2]) * 1000,
        "trained_extent_x_mm": np.ptp(xyz[:, 0]) * 1000,
        "trained_extent_y_mm": np.ptp(xyz[:, 1]) * 1000,
        "nearest_neighbour_mm": np.median(gaps.min(axis=1)) * 1000,
        "tool_tilt_max_deg": np.degrees(np.arccos(np.clip(-axis_z, -1, 1))).max(),
    }
    if new is not None:
        z_new = flange_position(new.joints)[:, 2] * 1000
        summary |= {"flange_height_new_min_mm": z_new.min(), "flange_height_new_max_mm": z_new.max()}
    return {k: float(v) for k, v in summary.items()}


def image_axis_scales(points: ArrayLike, pixels: ArrayLike) -> tuple[float, float]:
    """Scale (px/mm) along pixel x and pixel y of the affine least-squares map xy -> pixels.

    Under square pixels and a camera looking straight down the two are equal; their ratio
    measures how much perspective (tilt) the view has.
    """
    xy_mm = np.asarray(points, float)[:, :2] * 1000
    A, *_ = np.linalg.lstsq(np.c_[xy_mm, np.ones(len(xy_mm))], np.asarray(pixels, float), rcond=None)
    return float(np.linalg.norm(A[:2, 0])), float(np.linalg.norm(A[:2, 1]))


def delta_d_comparison(recomputed_mm: ArrayLike, printed_mm: ArrayLike, *, acceptance_mm: float,
                       agree_mm: float = 1.0) -> dict[str, float | int | list[float]]:
    """Summarise recomputed Δd (mm) against the paper's printed Δd (mm) for the same rows.

    ``table2_n_within_acceptance`` counts recomputed Δd < ``acceptance_mm`` (the paper's
    10 mm rule); ``table2_n_agree_1mm`` counts rows whose two values differ by < ``agree_mm``.
    ``table2_diff_steps`` is each difference (recomputed − printed) in whole multiples of
    ``acceptance_mm``, and ``table2_diff_off_step_max_mm`` how far the worst difference lies from
    its multiple: a small value means the printed column equals ours reduced modulo the
    threshold, a pattern worth reporting because chance rarely produces it.
    """
    rec = np.asarray(recomputed_mm, float)
    printed = np.asarray(printed_mm, float)
    if rec.shape != printed.shape or rec.ndim != 1:
        raise ValueError(f"recomputed {rec.shape} and printed {printed.shape} must be equal 1-D shapes")
    steps = np.round((rec - printed) / acceptance_mm)
    off_step = np.abs(rec - printed - steps * acceptance_mm)
    return {
        "table2_diff_steps": steps.astype(int).tolist(),
        "table2_diff_off_step_max_mm": float(off_step.max()),
        "table2_check_mm": rec.tolist(),
        "table2_check_mean_mm": float(rec.mean()),
        "table2_check_min_mm": float(rec.min()),
        "table2_check_max_mm": float(rec.max()),
        "table2_paper_delta_d_mean_mm": float(printed.mean()),
        "table2_paper_delta_d_max_mm": float(printed.max()),
        "table2_n_within_acceptance": int(np.sum(rec < acceptance_mm)),
        "table2_n_agree_1mm": int(np.sum(np.abs(rec - printed) < agree_mm)),
        "table2_agree_mm": float(agree_mm),
    }


def lens_sensitivity(train: SampleSet, new: SampleSet, focal_lengths_mm: ArrayLike,
                     pixel_pitch_m: float) -> list[dict[str, float]]:
    """Refit the camera for each assumed lens; report the geometry and Table 2's mean Δd.

    Only the ratio focal length / distance is observed in Table 1, so the camera moves with the
    assumed lens while what it predicts on the table plane should barely change.
    """
    rows = []
    for f_mm in np.asarray(focal_lengths_mm, float):
        fit = fit_camera(train, focal_px=f_mm * 1e-3 / pixel_pitch_m)
        dd = position_error(fit.camera, new.pixels, new.joints, fit.plane_z)
        rows.append({
            "focal length (mm)": float(f_mm),
            "camera height above plane (mm)": float((fit.camera.position[2] - fit.plane_z) * 1000),
            "tilt (deg)": float(np.degrees(fit.camera.tilt)),
            "RMS residual (px)": fit.rms_px,
            "RMS residual (mm)": fit.rms_mm,
            "mean Table 2 Δd recomputed (mm)": float(dd.mean()),
        })
    return rows


def positional_std_mm(joints: ArrayLike, joint_cov: ArrayLike) -> NDArray[np.float64]:
    """Horizontal positional uncertainty (mm) of the tool implied by a joint-space covariance.

    Linearises the forward kinematics at ``joints`` (..., 6): ``Σ_pos = J Σ_a Jᵀ`` with the
    position Jacobian ``J`` (..., 3, 6), and returns ``sqrt(Σ_xx + Σ_yy)``, the root of the
    expected squared horizontal deviation — the same quantity as Δd (eq. 22), so the two can be
    compared directly. ``joint_cov`` is (..., 6, 6) rad².
    """
    from gmm_grasp.kinematics import position_jacobian

    J = position_jacobian(joints)[..., :2, :]
    cov = np.asarray(joint_cov, float)
    pos_cov = J @ cov @ np.swapaxes(J, -1, -2)
    return np.sqrt(np.trace(pos_cov, axis1=-2, axis2=-1)) * 1000
