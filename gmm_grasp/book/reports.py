"""Chapter reports: the numbers a chapter quotes, computed from the library, keyed by glue name.

The algorithms live in the science layers (``model``, ``robot``, ``perception``, ``sim``); what
is here only arranges their outputs the way a chapter's prose and tables use them. Every function
returns a plain ``dict`` (or a list of row dicts for a table) whose keys are the glue keys of
:class:`gmm_grasp.book.results.Results`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from gmm_grasp.cell import CellSetup
from gmm_grasp.data import SampleSet
from gmm_grasp.perception.calibration import CameraFit, fit_camera, position_error
from gmm_grasp.robot.kinematics import flange_position, tool_axis

# ------------------------------------------------------------------- chapter 1: data, robot, camera


def camera_summary(fit: CameraFit) -> dict[str, float | list[float]]:
    """Headline numbers of a camera fit (px, mm, deg), keyed as chapter 1 quotes them."""
    cam = fit.camera
    depth_mm = cam.to_camera(fit.points)[:, 2].mean() * 1000
    return {
        "camera_rms_px": fit.rms_px,
        "camera_max_px": float(np.linalg.norm(fit.residuals_px, axis=1).max()),
        "camera_rms_mm": fit.rms_mm,
        "camera_max_mm": float(fit.residuals_mm.max()),
        "camera_focal_px": cam.focal_px,
        "camera_height_above_plane_mm": float((cam.position[2] - fit.plane_z) * 1000),
        "camera_tilt_deg": float(np.degrees(cam.tilt)),
        "camera_position_mm": (cam.position * 1000).tolist(),
        "image_scale_px_per_mm": float(cam.focal_px / depth_mm),
    }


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


def delta_d_comparison(
    recomputed_mm: ArrayLike, printed_mm: ArrayLike, *, acceptance_mm: float, agree_mm: float = 1.0
) -> dict[str, float | int | list[float]]:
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


def lens_sensitivity(
    train: SampleSet, new: SampleSet, focal_lengths_mm: ArrayLike, cell: CellSetup
) -> list[dict[str, float]]:
    """Refit the camera for each assumed lens; report the geometry and Table 2's mean Δd.

    Only the ratio focal length / distance is observed in Table 1, so the camera moves with the
    assumed lens while what it predicts on the table plane should barely change.
    """
    rows = []
    for f_mm in np.asarray(focal_lengths_mm, float):
        fit = fit_camera(train, focal_px=replace(cell, focal_length_mm=float(f_mm)).focal_px)
        dd = position_error(fit.camera, new.pixels, new.joints, fit.plane_z)
        rows.append(
            {
                "focal length (mm)": float(f_mm),
                "camera height above plane (mm)": float((fit.camera.position[2] - fit.plane_z) * 1000),
                "tilt (deg)": float(np.degrees(fit.camera.tilt)),
                "RMS residual (px)": fit.rms_px,
                "RMS residual (mm)": fit.rms_mm,
                "mean Table 2 Δd recomputed (mm)": float(dd.mean()),
            }
        )
    return rows
