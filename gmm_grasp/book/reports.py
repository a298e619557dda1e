"""Chapter reports: the numbers a chapter quotes, computed from the library, keyed by glue name.

The algorithms live in the science layers (``model``, ``robot``, ``perception``, ``sim``); what
is here only arranges their outputs the way a chapter's prose and tables use them, so that a
chapter's code cells read as a sequence of calls. A ``*_summary`` function returns a plain
``dict`` whose keys are the glue keys of :class:`gmm_grasp.book.results.Results` (a chapter
records it with ``res.record_many``); a ``*_table`` function returns the
:class:`pandas.DataFrame` a chapter displays, built from the same numbers, never from a second
computation of them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.cell import NEW_AREA_PX, PIXEL_DIMS, CellSetup
from gmm_grasp.data import JOINT_NAMES, SampleSet
from gmm_grasp.model.reward import RewardParameters
from gmm_grasp.perception.calibration import CameraFit, fit_camera, position_error
from gmm_grasp.robot.gripper import FINGER_CLOSED_RADIUS, FINGER_OPEN_RADIUS
from gmm_grasp.robot.kinematics import flange_position, tool_axis

if TYPE_CHECKING:  # chapters 1 and 3 need no simulator: sim/ is imported only where it is used
    from gmm_grasp.areas import ConvexArea
    from gmm_grasp.experiments.monte_carlo import MonteCarloResult
    from gmm_grasp.experiments.self_taught import SelfTaughtRun
    from gmm_grasp.experiments.success import ExperimentConfig, GraspEvaluation
    from gmm_grasp.model.improved import ImprovedModel
    from gmm_grasp.sim.layout import Layout
    from gmm_grasp.sim.platform import Platform
    from gmm_grasp.sim.trial import TrialResult

# ------------------------------------------------------------------------------------ any chapter


def summary_table(values: Mapping[str, Any], *, name: str, decimals: int) -> pd.DataFrame:
    """A one-column table of a summary's values (rounded to ``decimals``), indexed by glue key."""
    return pd.Series({k: np.round(v, decimals) for k, v in values.items()}, name=name).to_frame()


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
    joints = train.joints if new is None else np.r_[train.joints, new.joints]
    summary = {
        "flange_height_mean_mm": xyz[:, 2].mean() * 1000,
        "flange_height_range_mm": np.ptp(xyz[:, 2]) * 1000,
        "trained_extent_x_mm": np.ptp(xyz[:, 0]) * 1000,
        "trained_extent_y_mm": np.ptp(xyz[:, 1]) * 1000,
        "nearest_neighbour_mm": np.median(nearest_neighbour_distances(xyz[:, :2])) * 1000,
        "tool_tilt_max_deg": _tool_tilt_deg(joints).max(),
    }
    if new is not None:
        z_new = flange_position(new.joints)[:, 2] * 1000
        summary |= {"flange_height_new_min_mm": z_new.min(), "flange_height_new_max_mm": z_new.max()}
    return {k: float(v) for k, v in summary.items()}


def nearest_neighbour_distances(points: ArrayLike) -> NDArray[np.float64]:
    """For each of the points (n, d), the distance to the nearest *other* point (n,), same units.

    A point's zero distance to itself is never counted; duplicates of a point are other points.
    """
    p = np.asarray(points, float)
    if p.ndim != 2 or len(p) < 2:
        raise ValueError(f"need at least two points of shape (n, d), got shape {p.shape}")
    gaps = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
    np.fill_diagonal(gaps, np.inf)
    return gaps.min(axis=1)


def _tool_tilt_deg(joints: ArrayLike) -> NDArray[np.float64]:
    """Angle (deg) between the tool axis and straight down, per joint vector."""
    return np.degrees(np.arccos(np.clip(-tool_axis(joints)[..., 2], -1, 1)))


def flange_table(samples: SampleSet) -> pd.DataFrame:
    """Where each sample put the tool flange (x, y, z in mm, UR base frame) and how far the tool
    axis tilts from vertical (deg), indexed by sample number, rounded to 0.01."""
    frame = pd.DataFrame(
        flange_position(samples.joints) * 1000,
        columns=["x (mm)", "y (mm)", "z (mm)"],
        index=pd.Index(samples.sample, name="sample"),
    )
    frame["tool tilt from vertical (deg)"] = _tool_tilt_deg(samples.joints)
    return frame.round(2)


def image_axis_scales(points: ArrayLike, pixels: ArrayLike) -> dict[str, float]:
    """Scale (px/mm) along pixel x and pixel y of the affine least-squares map xy -> pixels.

    Keys ``scale_pixel_x_px_per_mm`` and ``scale_pixel_y_px_per_mm``. Under square pixels and a
    camera looking straight down the two are equal; their ratio measures how much perspective
    (tilt) the view has.
    """
    xy_mm = np.asarray(points, float)[:, :2] * 1000
    A, *_ = np.linalg.lstsq(np.c_[xy_mm, np.ones(len(xy_mm))], np.asarray(pixels, float), rcond=None)
    return {
        "scale_pixel_x_px_per_mm": float(np.linalg.norm(A[:2, 0])),
        "scale_pixel_y_px_per_mm": float(np.linalg.norm(A[:2, 1])),
    }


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


def delta_d_table(samples: SampleSet, recomputed_mm: ArrayLike) -> pd.DataFrame:
    """Table 2's rows: pixel target, printed Δd, recomputed Δd and their difference (mm, 0.01)."""
    rec = np.asarray(recomputed_mm, float)
    if samples.delta_d_mm is None or rec.shape != samples.delta_d_mm.shape:
        raise ValueError("need samples with a printed Δd column and one recomputed Δd per sample")
    return pd.DataFrame(
        {
            "pixel x": samples.pixels[:, 0],
            "pixel y": samples.pixels[:, 1],
            "Δd printed (mm)": samples.delta_d_mm,
            "Δd recomputed (mm)": rec,
            "recomputed − printed (mm)": rec - samples.delta_d_mm,
        },
        index=pd.Index(samples.sample, name="sample"),
    ).round(2)


def joint_deviation_table(
    predicted: ArrayLike, samples: SampleSet, *, column_format: str = "{}", index_name: str = "sample"
) -> pd.DataFrame:
    """Predicted minus recorded joint angles (rad), one column per joint, one row per sample.

    ``column_format`` turns a joint name into a column label (e.g. ``"{} (rad)"``).
    """
    return pd.DataFrame(
        np.asarray(predicted, float) - samples.joints,
        columns=[column_format.format(j) for j in JOINT_NAMES],
        index=pd.Index(samples.sample, name=index_name),
    )


def prior_prediction_summary(predicted: ArrayLike, samples: SampleSet, fit: CameraFit) -> dict[str, float]:
    """How Table 2's joints compare with a model's predictions for its pixels (chapter 1).

    ``table2_vs_prior_prediction_max_rad``: the largest |predicted − printed| over all joint
    cells; ``table2_prior_prediction_check_mean_mm``: the mean Δd (eq. 22, measured with
    ``fit``) of the predictions themselves.
    """
    predicted = np.asarray(predicted, float)
    dd = position_error(fit.camera, samples.pixels, predicted, fit.plane_z)
    return {
        "table2_vs_prior_prediction_max_rad": float(np.abs(predicted - samples.joints).max()),
        "table2_prior_prediction_check_mean_mm": float(dd.mean()),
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


# ----------------------------------------------------------------------- chapter 3: conditioning

#: Tables 1 and 2 print joint angles to four decimals: a recomputed value within half a unit of
#: the last decimal agrees "to the printed rounding".
PRINTED_ROUNDING_RAD: float = 0.0005


def table2_joint_summary(
    predicted: ArrayLike, printed: ArrayLike, *, rounding_rad: float = PRINTED_ROUNDING_RAD
) -> dict[str, float | int | str]:
    """How a model's predicted joint angles (n, 6) reproduce the printed ones (n, 6), rad.

    ``table2_max_abs_deviation_rad`` / ``table2_rms_deviation_rad`` over all cells;
    ``table2_cells_within_rounding`` counts cells within ``rounding_rad`` of the printed value,
    out of ``table2_cells``; ``table2_worst_joint`` names the joint with the largest deviation,
    ``table2_worst_joint_rad``; ``table2_joints_same_sign`` counts joints whose deviation has
    the same sign in every row (a systematic offset, not rounding noise).
    """
    diff = np.asarray(predicted, float) - np.asarray(printed, float)
    if diff.ndim != 2 or diff.shape[1] != len(JOINT_NAMES):
        raise ValueError(
            f"predicted and printed must be (n, {len(JOINT_NAMES)}) joint arrays, got {diff.shape}"
        )
    per_joint = np.abs(diff).max(axis=0)
    signs = np.sign(diff)
    return {
        "table2_max_abs_deviation_rad": float(np.abs(diff).max()),
        "table2_rms_deviation_rad": float(np.sqrt(np.mean(diff**2))),
        "table2_cells_within_rounding": int(np.sum(np.abs(diff) <= rounding_rad)),
        "table2_cells": int(diff.size),
        "table2_worst_joint": JOINT_NAMES[int(per_joint.argmax())],
        "table2_worst_joint_rad": float(per_joint.max()),
        "table2_joints_same_sign": int(np.sum(np.all(signs == signs[0], axis=0))),
    }


def area_success_summary(success: ArrayLike, inside: ArrayLike) -> dict[str, float | int]:
    """Success of random test points, overall and split by whether they lie in the trained area.

    ``success`` and ``inside`` are boolean arrays of one shape. Rates are in %; the rate of an
    empty group (no test point inside, or none outside) is reported as 0.
    """
    ok = np.asarray(success, bool)
    ins = np.asarray(inside, bool)
    if ok.shape != ins.shape or ok.size == 0:
        raise ValueError(f"success {ok.shape} and inside {ins.shape} must be equal, non-empty shapes")

    def rate(mask: NDArray[np.bool_]) -> float:
        return float(100 * ok[mask].mean()) if mask.any() else 0.0

    return {
        "test_success_rate_pct": float(100 * ok.mean()),
        "test_n_inside": int(ins.sum()),
        "test_n_outside": int((~ins).sum()),
        "test_success_inside_pct": rate(ins),
        "test_success_outside_pct": rate(~ins),
    }


def grid_summary(delta_d_mm: ArrayLike, distance_px: ArrayLike, *, acceptance_mm: float) -> dict[str, float]:
    """Where over a pixel grid a model's Δd stays within ``acceptance_mm``.

    ``delta_d_mm`` and ``distance_px`` (distance of each grid point from the trained area, 0
    inside) have one shape. ``grid_max_dd_inside_mm``: the worst Δd inside the trained area;
    ``grid_reach_px``: the distance of the farthest grid point that succeeds (0 if none does);
    ``grid_first_fail_px``: the distance of the nearest grid point that fails (the largest
    distance on the grid if none fails); ``grid_max_dd_mm``: the worst Δd on the grid.
    """
    dd = np.asarray(delta_d_mm, float)
    dist = np.asarray(distance_px, float)
    if dd.shape != dist.shape:
        raise ValueError(f"delta_d_mm {dd.shape} and distance_px {dist.shape} must have one shape")
    inside = dist == 0
    if not inside.any():
        raise ValueError("no grid point lies inside the trained area")
    ok = dd < acceptance_mm
    return {
        "grid_max_dd_inside_mm": float(dd[inside].max()),
        "grid_reach_px": float(dist[ok].max()) if ok.any() else 0.0,
        "grid_first_fail_px": float(dist[~ok].min()) if (~ok).any() else float(dist.max()),
        "grid_max_dd_mm": float(dd.max()),
    }


def uncertainty_summary(
    delta_d_mm: ArrayLike, distance_px: ArrayLike, std_eq18_mm: ArrayLike, std_bayes_mm: ArrayLike
) -> dict[str, float]:
    """The model's own positional uncertainty over a grid, against its actual error (mm).

    ``std_eq18_median_mm``: median positional std of eq. 18's covariance; ``std_bayes_inside_mm``
    / ``std_bayes_max_mm``: the Bayesian predictive's median inside the trained area
    (``distance_px == 0``) and maximum; ``dd_over_std_bayes_max``: how many of its standard
    deviations the actual Δd reaches at worst.
    """
    dd, dist = np.asarray(delta_d_mm, float), np.asarray(distance_px, float)
    std18, stdb = np.asarray(std_eq18_mm, float), np.asarray(std_bayes_mm, float)
    if not dd.shape == dist.shape == std18.shape == stdb.shape:
        raise ValueError("delta_d_mm, distance_px and both std arrays must have one shape")
    return {
        "std_eq18_median_mm": float(np.median(std18)),
        "std_bayes_inside_mm": float(np.median(stdb[dist == 0])),
        "std_bayes_max_mm": float(stdb.max()),
        "dd_over_std_bayes_max": float((dd / stdb).max()),
    }


# ------------------------------------------------------------------- chapter 5: the simulation

#: Where chapter 5 validates block detection: x_min, x_max, y_min, y_max (m, UR base frame), a
#: rectangle on the table around the tool points of Tables 1 and 2 (x 273-361 mm, y -151-24 mm),
#: i.e. over the trained and the new area.
DETECTION_AREA_XY: tuple[float, float, float, float] = (0.27, 0.37, -0.15, 0.02)
#: The block's yaw in those trials is uniform in ±this (rad, about 23°): the vision must not rely
#: on the block being square to the image.
DETECTION_MAX_YAW: float = 0.4


def detection_positions(
    n_per_side: int,
    seed: int,
    *,
    area: tuple[float, float, float, float] = DETECTION_AREA_XY,
    max_yaw: float = DETECTION_MAX_YAW,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Block positions (n², 2) m on an n × n grid over ``area``, and a random yaw (n²,) rad for each.

    The grid runs along x in the outer and y in the inner order; the yaws are uniform in
    [−max_yaw, max_yaw), drawn from ``numpy.random.default_rng(seed)``.
    """
    if isinstance(n_per_side, bool) or not isinstance(n_per_side, (int, np.integer)) or n_per_side < 1:
        raise ValueError(f"n_per_side must be a positive integer, got {n_per_side!r}")
    x_min, x_max, y_min, y_max = area
    xs = np.linspace(x_min, x_max, n_per_side)
    ys = np.linspace(y_min, y_max, n_per_side)
    xy = np.array([(x, y) for x in xs for y in ys])
    yaw = np.random.default_rng(seed).uniform(-max_yaw, max_yaw, len(xy))
    return xy, yaw


def work_cell_summary(layout: Layout) -> dict[str, float]:
    """The simulated cell's dimensions and its camera's calibration to the demonstrations.

    Block (``block_edge_mm``, ``block_mass_g``, ``block_friction``), gripper length
    (``tcp_offset_mm``), lens and acceptance radius of the cell's assumptions
    (``focal_length_mm``, ``acceptance_mm``), the calibrated camera (``camera_focal_px``,
    ``camera_height_mm`` above the table, ``camera_tilt_deg``), the RMS distance (px) between
    each demonstration's pixel and the projection of the top centre of a block resting under its
    tool point (``camera_calibration_rms_px``, the layout's own calibration), and the finger span
    open / closed (mm).
    """
    cam = layout.camera
    return {
        "block_edge_mm": float(layout.block.edge * 1000),
        "block_mass_g": float(layout.block.mass * 1000),
        "block_friction": float(layout.block.friction),
        "tcp_offset_mm": float(layout.tcp_offset * 1000),
        "focal_length_mm": float(layout.setup.focal_length_mm),
        "camera_focal_px": float(cam.focal_px),
        "acceptance_mm": float(layout.setup.acceptance_mm),
        "camera_height_mm": float((cam.position[2] - layout.table_top_z) * 1000),
        "camera_tilt_deg": float(np.degrees(cam.tilt)),
        "camera_calibration_rms_px": layout.calibration.rms_px,
        "finger_open_span_mm": float(2 * FINGER_OPEN_RADIUS * 1000),
        "finger_closed_span_mm": float(2 * FINGER_CLOSED_RADIUS * 1000),
    }


def work_cell_table(summary: Mapping[str, float], *, table_top_mm: float) -> pd.DataFrame:
    """The work cell as chapter 5 shows it, from :func:`work_cell_summary`'s numbers."""
    s = summary
    return pd.Series(
        {
            "block edge (mm)": s["block_edge_mm"],
            "block mass (g)": s["block_mass_g"],
            "block friction": s["block_friction"],
            "table top, UR base frame z (mm)": table_top_mm,
            "flange → TCP, gripper length (mm)": round(s["tcp_offset_mm"], 1),
            "camera height above the table (mm)": round(s["camera_height_mm"], 1),
            "camera tilt from vertical (deg)": round(s["camera_tilt_deg"], 2),
            "camera calibration RMS residual (px)": round(s["camera_calibration_rms_px"], 2),
            "finger span open / closed (mm)": f"{s['finger_open_span_mm']:.0f} / {s['finger_closed_span_mm']:.0f}",
        },
        name="value",
    ).to_frame()


def detection_summary(errors: Mapping[str, ArrayLike], *, camera_noise: float) -> dict[str, float | int]:
    """Detected vs projected block centres (``sim.validation.detection_errors``'s output).

    ``detection_max_px`` / ``detection_mean_px`` over the blocks, ``detection_max_mm`` on the
    block-top plane, ``detection_n`` blocks, at pixel noise ``camera_noise`` (grey levels).
    """
    px, mm = np.asarray(errors["error_px"], float), np.asarray(errors["error_mm"], float)
    if px.size == 0 or px.shape != mm.shape:
        raise ValueError("need one pixel and one table error per block, at least one block")
    return {
        "detection_max_px": float(px.max()),
        "detection_mean_px": float(px.mean()),
        "detection_max_mm": float(mm.max()),
        "detection_n": int(px.size),
        "camera_noise": float(camera_noise),
    }


def detection_table(block_xy: ArrayLike, errors: Mapping[str, ArrayLike]) -> pd.DataFrame:
    """Mean and maximum of the block positions (mm) and detection errors (px, mm), rounded to 0.01."""
    xy = np.asarray(block_xy, float)
    return (
        pd.DataFrame(
            {
                "block x (mm)": xy[:, 0] * 1000,
                "block y (mm)": xy[:, 1] * 1000,
                "detected − projected (px)": errors["error_px"],
                "on the table (mm)": errors["error_mm"],
            }
        )
        .round(2)
        .describe()
        .loc[["mean", "max"]]
    )


def demonstration_summary(
    demo: Mapping[str, ArrayLike], moved: Mapping[str, ArrayLike]
) -> dict[str, float | int]:
    """The demonstrations replayed (``sim.validation.demonstration_trials``), in place and moved.

    ``demos_success`` / ``demos_moved_success``: how many grasped their block;
    ``demos_pixel_error_max_px``: the worst distance between where the camera saw the tool point
    and the demonstration's own pixel.
    """
    return {
        "demos_success": int(np.sum(demo["success"])),
        "demos_moved_success": int(np.sum(moved["success"])),
        "demos_pixel_error_max_px": float(np.max(demo["pixel_error"])),
    }


def demonstration_table(
    samples: SampleSet, demo: Mapping[str, ArrayLike], moved: Mapping[str, ArrayLike], *, offset_mm: float
) -> pd.DataFrame:
    """Per demonstration: grasped in place, pixel error (px, 0.01), grasped with the block moved
    ``offset_mm`` and why not."""
    return pd.DataFrame(
        {
            "grasped": demo["success"],
            "observed pixel − Table 1 (px)": np.asarray(demo["pixel_error"], float).round(2),
            f"block moved {offset_mm:g} mm: grasped": moved["success"],
            "reason": moved["reason"],
        },
        index=pd.Index(samples.sample, name="demonstration"),
    )


def trial_summary(trial: TrialResult) -> dict[str, float]:
    """One recorded physical trial: its duration (s of robot time) and lift (mm), with the motion
    it was made of (pre-grasp height, lift height in mm, hold time in s)."""
    from gmm_grasp.sim import world as sim_world

    if trial.trajectory is None:
        raise ValueError("the trial has no trajectory: run it in a GraspWorld(record=True)")
    return {
        "trial_sim_time_s": float(trial.trajectory.t[-1]),
        "trial_lift_mm": float(trial.lift_mm),
        "pregrasp_height_mm": float(sim_world.PREGRASP_HEIGHT * 1000),
        "lift_height_mm": float(sim_world.LIFT_HEIGHT * 1000),
        "hold_time_s": float(sim_world.HOLD_TIME),
    }


def capture_summary(
    offsets_mm: ArrayLike, success_rate: ArrayLike, kinematic_rate: ArrayLike
) -> dict[str, float]:
    """Read a capture curve: success rate (0-1) of grasps against the block's offset (mm).

    ``capture_full_up_to_mm``: the largest offset up to which *every* offset tried was always
    grasped (0 if even the smallest was not); ``capture_zero_from_mm``: the smallest offset from
    which every offset tried was never grasped (the largest offset tried if even that one was
    sometimes grasped); ``capture_kinematic_max_gap``: the largest difference in success rate
    between ``kinematic_rate`` (the fast executor) and ``success_rate`` (physical trials).
    Offsets need not be sorted.
    """
    offsets = np.asarray(offsets_mm, float)
    rate = np.asarray(success_rate, float)
    kin = np.asarray(kinematic_rate, float)
    if offsets.ndim != 1 or offsets.size == 0 or not offsets.shape == rate.shape == kin.shape:
        raise ValueError("offsets, success rates and kinematic rates must be equal, non-empty 1-D arrays")
    order = np.argsort(offsets, kind="stable")
    offsets, sorted_rate = offsets[order], rate[order]
    full = sorted_rate == 1.0
    n_full = len(full) if full.all() else int(np.argmin(full))  # length of the leading run
    zero = sorted_rate == 0.0
    n_zero = len(zero) if zero.all() else int(np.argmin(zero[::-1]))  # length of the trailing run
    return {
        "capture_full_up_to_mm": float(offsets[n_full - 1]) if n_full else 0.0,
        "capture_zero_from_mm": float(offsets[-n_zero]) if n_zero else float(offsets.max()),
        "capture_kinematic_max_gap": float(np.abs(kin - rate).max()),
    }


def executor_comparison_summary(comparison: Mapping[str, Any]) -> dict[str, float | int]:
    """Physical vs kinematic decisions of the same trials (``sim.validation.compare_executors``).

    ``compare_n`` trials, ``compare_agreement_pct`` with equal outcomes,
    ``compare_physical_success_pct`` that succeeded physically.
    """
    physical = np.asarray(comparison["physical"], bool)
    return {
        "compare_n": int(physical.size),
        "compare_agreement_pct": float(100 * comparison["agreement"]),
        "compare_physical_success_pct": float(100 * physical.mean()),
    }


# --------------------------------------------------------- the paper's numbers (section 4.2)

#: Short names of the (model, platform) combinations in glue keys (module docstring).
COMBO_KEYS: dict[tuple[str, str], str] = {
    ("original", "plain"): "original",
    ("original", "perturbed"): "original_perturbed",
    ("improved", "plain"): "improved_sim",
    ("improved", "perturbed"): "improved_perturbed",
}
#: How tables and figures name them.
COMBO_LABELS: dict[tuple[str, str], str] = {
    ("original", "plain"): "original model, plain sim.",
    ("original", "perturbed"): "original model, perturbed sim. (Fig. 10)",
    ("improved", "plain"): "improved model, plain sim. (Fig. 11)",
    ("improved", "perturbed"): "improved model, perturbed sim. (Fig. 12)",
}
#: The paper's success rates (section 4.2): Fig. 10 18.3 %, Fig. 11 81.7 %, Fig. 12 75 % (of 60).
PAPER_RATES: dict[tuple[str, str], float | None] = {
    ("original", "plain"): None,
    ("original", "perturbed"): 0.183,
    ("improved", "plain"): 0.817,
    ("improved", "perturbed"): 0.75,
}
#: The paper's gap between its simulation and its real robot for the improved model (81.7 − 75 %).
PAPER_GAP: float = 0.817 - 0.75
#: "only six new data were needed" (section 4.2).
PAPER_NEW_SAMPLES: int = 6
#: The paper's percentages are given to 0.1 %: "at or above 81.7 %" means a rate >= 0.8165.
_ROUNDING = 0.0005
#: The same in %, as chapter 4 quotes them.
PAPER_SUCCESS_ORIGINAL_PCT: float = 100 * PAPER_RATES[("original", "perturbed")]
PAPER_SUCCESS_IMPROVED_SIM_PCT: float = 100 * PAPER_RATES[("improved", "plain")]


# ------------------------------------------------------------------- chapter 4: the expansion

#: Parameters of :func:`monte_carlo_sweep` that live in ``ExperimentConfig.reward``.
REWARD_FIELDS: tuple[str, ...] = ("s_r", "lam", "s_r_prime", "kappa")


def _none_if_empty(values: NDArray[np.float64], fn) -> float | None:
    """``fn(values)`` as a float, or None for no values (a results JSON refuses NaN)."""
    return float(fn(values)) if len(values) else None


# ------------------------------------------------------------------------------ the new area


def lattice_steps(values: ArrayLike, *, merge_px: float = 5.0) -> tuple[NDArray[np.float64], float]:
    """The lattice lines of one pixel coordinate and their spacing.

    Values closer than ``merge_px`` to the previous one (sorted) belong to the same line (Table 1's
    column at x = 454/455); each line sits at its values' mean. Returns ``(lines, step)`` with
    ``step`` the median gap between neighbouring lines, px.
    """
    v = np.sort(np.asarray(values, float).ravel())
    if v.size < 2:
        raise ValueError("need at least two values to find a lattice spacing")
    breaks = np.flatnonzero(np.diff(v) > merge_px) + 1
    lines = np.array([g.mean() for g in np.split(v, breaks)])
    if lines.size < 2:
        raise ValueError(f"all values lie within {merge_px} px of each other: no lattice")
    return lines, float(np.median(np.diff(lines)))


def new_area_summary(
    train_pixels: ArrayLike,
    new_area_px: Sequence[float],
    table2_pixels: ArrayLike,
    *,
    default_new_area_px: Sequence[float] = NEW_AREA_PX,
) -> dict[str, float | int]:
    """The lattice argument for the new area (``gmm_grasp.cell.NEW_AREA_PX``), in numbers.

    Keys: ``trained_x_min_px`` ... ``trained_y_max_px`` (bounds of Table 1's pixels),
    ``lattice_column_step_px`` / ``lattice_row_step_px`` (spacing of Table 1's columns and rows),
    ``new_area_x_min_px`` ... ``new_area_y_max_px``, ``new_area_lattice_columns`` (the new area's
    width in lattice columns), ``table2_n`` and ``table2_in_new_area`` (Table 2's points inside the
    new area), ``table2_column_offset_max_px`` (largest distance of a Table 2 pixel x from the
    trained lattice's columns continued to the right of the trained area).
    """
    train = np.asarray(train_pixels, float)
    t2 = np.asarray(table2_pixels, float)
    x0, x1, y0, y1 = (float(v) for v in new_area_px)
    columns, col_step = lattice_steps(train[:, 0])
    _, row_step = lattice_steps(train[:, 1])
    right = columns.max()
    k = np.round((t2[:, 0] - right) / col_step)
    offset = np.abs(t2[:, 0] - (right + k * col_step))
    inside = (t2[:, 0] >= x0) & (t2[:, 0] <= x1) & (t2[:, 1] >= y0) & (t2[:, 1] <= y1)
    return {
        "trained_x_min_px": float(train[:, 0].min()),
        "trained_x_max_px": float(train[:, 0].max()),
        "trained_y_min_px": float(train[:, 1].min()),
        "trained_y_max_px": float(train[:, 1].max()),
        "lattice_column_step_px": col_step,
        "lattice_row_step_px": row_step,
        "new_area_x_min_px": x0,
        "new_area_x_max_px": x1,
        "new_area_y_min_px": y0,
        "new_area_y_max_px": y1,
        "new_area_lattice_columns": (x1 - x0) / col_step,
        "table2_n": int(len(t2)),
        "table2_in_new_area": int(inside.sum()),
        "table2_column_offset_max_px": float(offset.max()),
        "default_new_area_lattice_columns": (float(default_new_area_px[1]) - float(default_new_area_px[0]))
        / col_step,
    }


def map_bounds(*areas: ConvexArea, pad_px: float = 20.0) -> tuple[float, float, float, float]:
    """``(x_min, x_max, y_min, y_max)`` px of the box around ``areas``, padded by ``pad_px``."""
    v = np.vstack([a.vertices for a in areas])
    lo, hi = v.min(axis=0) - pad_px, v.max(axis=0) + pad_px
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


# ------------------------------------------------------------------------------ eqs. 22-23


def _termination_bounds(reward: RewardParameters, acceptance_mm: float) -> tuple[int | None, int | None]:
    """Fewest and most accepted samples after which eq. 23 fires, whatever their Δd < acceptance.

    Every accepted sample earns r in (r(acceptance), S_r + S_r′]: the fewest is the smallest n with
    n (S_r + S_r′) > κ, the most the smallest n with n r(acceptance) >= κ (then R > κ strictly).
    None where no such n exists (a reward that can be <= 0), 0 for κ < 0 (R = 0 > κ already).
    """
    if reward.kappa < 0:
        return 0, 0
    top, low = reward.max_reward, float(reward.reward(acceptance_mm))
    fewest = math.floor(reward.kappa / top) + 1 if top > 0 else None
    most = max(math.ceil(reward.kappa / low), 1) if low > 0 else None
    return fewest, most


def reward_summary(
    reward: RewardParameters,
    *,
    acceptance_mm: float,
    table2_delta_d_mm: ArrayLike,
    default: RewardParameters | None = None,
    paper_reading: RewardParameters | None = None,
    paper_samples: int = PAPER_NEW_SAMPLES,
) -> dict[str, Any]:
    """The chapter's reward (eqs. 22-23), the library's default and the paper-matching reading,
    and what each makes of Table 2's six printed Δd.

    Keys: ``s_r``, ``lam_per_mm``, ``lam_half_mm`` (ln 2 / λ: the Δd over which the reward
    halves), ``s_r_prime``, ``kappa``; ``reward_at_acceptance`` (r at Δd = acceptance radius);
    ``samples_to_terminate_min`` / ``_max`` (only when defined) and ``termination_bounds_text``;
    ``table2_cumulative_reward`` (R after each Table 2 sample), ``table2_R_final``,
    ``table2_terminates`` (eq. 23 fires within Table 2), ``table2_samples_to_termination`` (0 if
    it does not), ``table2_verdict`` (a sentence); ``default_*`` (s_r, lam_half_mm, s_r_prime,
    kappa, table2_terminates) and ``paper_reading_kappa`` / ``paper_reading_table2_samples``;
    ``table2_delta_d_mean_mm``; ``paper_samples_delta_d_mm`` (only when defined): the Δd at which
    ``paper_samples`` equal samples reach exactly κ — below it on average (in reward), that many
    samples terminate.
    """
    default = RewardParameters.default() if default is None else default
    paper_reading = RewardParameters.paper_reading() if paper_reading is None else paper_reading
    dd = np.asarray(table2_delta_d_mm, float)
    R = np.cumsum(np.atleast_1d(reward.reward(dd)))
    at = reward.samples_to_termination(dd)
    fewest, most = _termination_bounds(reward, acceptance_mm)
    if fewest is None:
        bounds = "never: no sample can earn a positive reward"
    elif most is None:
        bounds = (
            f"after at least {fewest} accepted samples, with no upper bound "
            "(a sample near the acceptance radius earns r ≤ 0)"
        )
    elif fewest == most:
        bounds = f"after exactly {fewest} accepted samples"
    else:
        bounds = f"after at least {fewest} and at most {most} accepted samples"
    if at is None:
        verdict = f"R stays at {R[-1]:.3f}, not above κ = {reward.kappa:g}: eq. 23 does not fire"
    else:
        verdict = f"R first exceeds κ = {reward.kappa:g} at sample {at} (R = {R[at - 1]:.3f})"
    out: dict[str, Any] = {
        "s_r": reward.s_r,
        "lam_per_mm": reward.lam,
        "lam_half_mm": math.log(2.0) / reward.lam,
        "s_r_prime": reward.s_r_prime,
        "kappa": reward.kappa,
        "reward_at_acceptance": float(reward.reward(acceptance_mm)),
        "termination_bounds_text": bounds,
        "table2_cumulative_reward": R.tolist(),
        "table2_R_final": float(R[-1]),
        "table2_terminates": at is not None,
        "table2_samples_to_termination": 0 if at is None else int(at),
        "table2_verdict": verdict,
        "default_s_r": default.s_r,
        "default_lam_half_mm": math.log(2.0) / default.lam,
        "default_s_r_prime": default.s_r_prime,
        "default_kappa": default.kappa,
        "default_table2_R_final": float(np.sum(default.reward(dd))),
        "default_table2_terminates": default.samples_to_termination(dd) is not None,
        "paper_reading_kappa": paper_reading.kappa,
        "paper_reading_table2_samples": int(paper_reading.samples_to_termination(dd) or 0),
    }
    out["table2_delta_d_mean_mm"] = float(dd.mean())
    level = (reward.kappa / paper_samples - reward.s_r_prime) / reward.s_r
    if 0.0 < level < 1.0:
        out["paper_samples_delta_d_mm"] = -math.log(level) / reward.lam
    if fewest is not None:
        out["samples_to_terminate_min"] = fewest
    if most is not None:
        out["samples_to_terminate_max"] = most
    return out


def reward_parameters_table(
    chosen: RewardParameters, default: RewardParameters, paper_reading: RewardParameters
) -> pd.DataFrame:
    """Eqs. 22-23's four numbers (and the halving distance ln 2 / λ) for this chapter's run, the
    library's default and the paper-matching reading, one column each."""
    rows = ["S_r", "λ (mm⁻¹)", "ln 2 / λ (mm)", "S_r′", "κ"]

    def column(p: RewardParameters) -> list[float]:
        return [p.s_r, p.lam, math.log(2.0) / p.lam, p.s_r_prime, p.kappa]

    return pd.DataFrame(
        {
            "this chapter": column(chosen),
            "default (argued)": column(default),
            "paper-matching reading": column(paper_reading),
        },
        index=pd.Index(rows, name="eqs. 22-23"),
    ).round(4)


# ------------------------------------------------------------------------------ one run


def expansion_run_summary(run: SelfTaughtRun, trained_area: ConvexArea) -> dict[str, Any]:
    """How one self-taught run went, keyed as chapter 4 quotes it.

    Keys: ``n_tries``, ``n_new_samples``, ``terminated``, ``budget_exhausted``, ``stop_reason``,
    ``stop_text`` (a sentence), ``relabel``, ``total_reward``, ``acceptance_rate_pct`` (accepted / tries), ``accepted_tries``
    (1-based try numbers), ``accepted_delta_d_mean_mm`` / ``_max_mm``, ``accepted_distance_median_px``
    / ``_max_px`` and ``rejected_distance_median_px`` (distance of the seen block pixel from the
    trained area), ``tries_grasped`` (tries whose grasp held the block). Values over an empty set
    are None.
    """
    d = trained_area.distance(run.block_pixel)
    acc = run.accepted
    dd = run.delta_d_mm
    kappa = run.reward_parameters.kappa
    stop_text = {
        "terminated": f"eq. 23 fired: R = {run.total_reward:.3f} > κ = {kappa:g}",
        "budget_exhausted": f"the budget of {run.max_tries} tries ran out at R = {run.total_reward:.3f} ≤ κ = {kappa:g}",
        "unreachable": f"κ = {kappa:g} cannot be exceeded within {run.max_tries} tries, so none was made",
    }[run.stop_reason]
    return {
        "n_tries": run.n_tries,
        "n_new_samples": run.n_new_samples,
        "terminated": bool(run.terminated),
        "budget_exhausted": bool(run.budget_exhausted),
        "stop_reason": run.stop_reason,
        "stop_text": stop_text,
        "relabel": run.relabel,
        "total_reward": run.total_reward,
        "acceptance_rate_pct": 100.0 * run.n_new_samples / run.n_tries if run.n_tries else None,
        "accepted_tries": (np.flatnonzero(acc) + 1).tolist(),
        "accepted_delta_d_mean_mm": _none_if_empty(dd[acc], np.mean),
        "accepted_delta_d_max_mm": _none_if_empty(dd[acc], np.max),
        "accepted_distance_median_px": _none_if_empty(d[acc], np.median),
        "accepted_distance_max_px": _none_if_empty(d[acc], np.max),
        "rejected_distance_median_px": _none_if_empty(d[~acc], np.median),
        "tries_grasped": int(np.sum(run.success)),
    }


def expansion_samples_table(run: SelfTaughtRun, table2: SampleSet, reward: RewardParameters) -> pd.DataFrame:
    """The run's accepted samples above Table 2's, laid out like Table 2, with eq. 22's reward r and
    eq. 23's running sum R under ``reward`` for both (Table 2's from its printed Δd).

    Index (source, No.); columns: try (the run's try number; empty for Table 2), pixel x, pixel y,
    Δd (mm), r, R, and the six joint angles (rad).
    """
    new = run.new_samples()
    parts = []
    for source, samples, tries in (
        ("this run", new, new.sample),
        ("paper, Table 2", table2, np.full(len(table2), np.nan)),
    ):
        r = np.atleast_1d(reward.reward(samples.delta_d_mm)) if len(samples) else np.empty(0)
        frame = pd.DataFrame(
            {
                "try": tries,
                "pixel x": samples.pixels[:, 0],
                "pixel y": samples.pixels[:, 1],
                "Δd (mm)": samples.delta_d_mm,
                "r": r,
                "R": np.cumsum(r),
                **{f"{j} (rad)": samples.joints[:, k] for k, j in enumerate(JOINT_NAMES)},
            },
            index=pd.MultiIndex.from_product([[source], np.arange(1, len(samples) + 1)], names=["", "No."]),
        )
        parts.append(frame)
    out = pd.concat(parts)
    out["try"] = out["try"].astype("Int64")
    return out.round({"pixel x": 1, "pixel y": 1, "Δd (mm)": 2, "r": 3, "R": 3} | _joint_rounding())


def _joint_rounding() -> dict[str, int]:
    return {f"{j} (rad)": 3 for j in JOINT_NAMES}


def grasp_test_summary(before: GraspEvaluation, after: GraspEvaluation) -> dict[str, float | int]:
    """Success of the original (``before``) and the improved model (``after``) on the same test
    points, in percent, with Wilson 95 % intervals; and the share of tries with Δd below the
    acceptance radius. Keys ``n_test``, ``success_before_pct``, ``success_before_low_pct``,
    ``success_before_high_pct``, ``within_before_pct`` and the same with ``after``."""
    if before.n != after.n:
        raise ValueError(f"before and after must test the same points, got {before.n} and {after.n}")
    out: dict[str, float | int] = {"n_test": before.n}
    for name, ev in (("before", before), ("after", after)):
        s = ev.summary()
        out[f"success_{name}_pct"] = 100.0 * s["success_rate"]
        out[f"success_{name}_low_pct"] = 100.0 * s["success_wilson_low"]
        out[f"success_{name}_high_pct"] = 100.0 * s["success_wilson_high"]
        out[f"within_{name}_pct"] = 100.0 * s["within_rate"]
    return out


# ------------------------------------------------------------------------------ maps


def _grid_pixels(xx: ArrayLike, yy: ArrayLike) -> NDArray[np.float64]:
    xx, yy = np.asarray(xx, float), np.asarray(yy, float)
    if xx.shape != yy.shape:
        raise ValueError(f"xx {xx.shape} and yy {yy.shape} must have the same shape")
    return np.stack([xx, yy], axis=-1).reshape(-1, 2)


def predict_grid(model: ImprovedModel, xx: ArrayLike, yy: ArrayLike) -> NDArray[np.float64]:
    """The model's joint angles (rad) at every grid pixel: shape ``xx.shape + (6,)``."""
    return np.asarray(model.predict(_grid_pixels(xx, yy))).reshape(np.shape(xx) + (-1,))


def delta_d_grid(
    model: ImprovedModel, platform: Platform, xx: ArrayLike, yy: ArrayLike
) -> NDArray[np.float64]:
    """Δd (mm, eq. 22 from the observed pixels) of the model's grasp for a block at every grid
    pixel on ``platform`` (a deterministic one, e.g. the plain fast platform): shape ``xx.shape``.
    NaN where the pose could not be executed."""
    from gmm_grasp.experiments.success import evaluate_grasps

    ev = evaluate_grasps({"model": model}, platform, _grid_pixels(xx, yy), np.random.default_rng(0))
    return ev["model"].outcomes.delta_d_mm.reshape(np.shape(xx))


def acceptance_region_summary(
    delta_d_mm: ArrayLike,
    distance_px: ArrayLike,
    in_new_area: ArrayLike,
    *,
    acceptance_mm: float,
    prefix: str,
) -> dict[str, float | None]:
    """Where on a pixel grid a model's grasp lands within the acceptance radius.

    ``delta_d_mm``, ``distance_px`` (from the trained area) and ``in_new_area`` (bool) are grids of
    one shape. Keys, prefixed ``<prefix>_``: ``within_new_area_pct`` (share of the new area's grid
    points with Δd < acceptance), ``reach_px`` (the largest distance from the trained area of a
    grid point with Δd < acceptance; None if there is none outside it) and ``max_delta_d_new_mm``
    (worst Δd in the new area).
    """
    dd = np.asarray(delta_d_mm, float).ravel()
    dist = np.asarray(distance_px, float).ravel()
    new = np.asarray(in_new_area, bool).ravel()
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(dd) & (dd < acceptance_mm)
    outside_ok = dist[ok & (dist > 0)]
    return {
        f"{prefix}_within_new_area_pct": 100.0 * float(ok[new].mean()) if new.any() else None,
        f"{prefix}_reach_px": float(outside_ok.max()) if outside_ok.size else None,
        f"{prefix}_max_delta_d_new_mm": float(np.nanmax(dd[new])) if np.isfinite(dd[new]).any() else None,
    }


def joint_change_summary(
    before: ArrayLike, after: ArrayLike, in_new_area: ArrayLike
) -> dict[str, float | str]:
    """How much the update changed each predicted joint angle in the new area (Fig. 8).

    ``before``, ``after``: (..., 6) rad on a grid; ``in_new_area``: (...) bool. Keys
    ``change_max_mrad_<joint>`` (largest |after − before| in the new area), ``range_mrad_<joint>``
    (the joint's range over the new area before the update), ``change_largest_joint`` (label of
    the joint with the largest change), ``change_largest_mrad`` and ``change_text`` (a sentence
    fragment: which joint changed most, or that none changed beyond rounding).
    """
    from gmm_grasp.book.plots import JOINT_LABELS

    a0, a1 = np.asarray(before, float), np.asarray(after, float)
    new = np.asarray(in_new_area, bool)
    if a0.shape != a1.shape or a0.shape[:-1] != new.shape:
        raise ValueError(f"before {a0.shape}, after {a1.shape} and in_new_area {new.shape} do not match")
    if not new.any():
        raise ValueError("no grid point lies in the new area")
    change = np.abs(a1 - a0)[new].max(axis=0) * 1000
    span = np.ptp(a0[new], axis=0) * 1000
    k = int(np.argmax(change))
    out: dict[str, float | str] = {}
    for j, name in enumerate(JOINT_NAMES):
        out[f"change_max_mrad_{name}"] = float(change[j])
        out[f"range_mrad_{name}"] = float(span[j])
    out["change_largest_joint"] = JOINT_LABELS[JOINT_NAMES[k]]
    out["change_largest_mrad"] = float(change[k])
    if change[k] < _NO_CHANGE_MRAD:
        out["change_text"] = f"changes no joint angle beyond rounding (at most {change[k]:.0e} mrad)"
    else:
        out["change_text"] = f"changes the {out['change_largest_joint']} most, by up to {change[k]:.1f} mrad"
    return out


#: A change of a predicted joint angle below this (mrad) is rounding, not an update.
_NO_CHANGE_MRAD = 1e-6


#: The executors a chapter can run the self-taught loop on.
EXECUTORS: tuple[str, str] = ("physical", "kinematic")


def expansion_platform(executor: str, layout: Layout) -> Platform:
    """The plain platform (no perturbation) of the named executor: ``"physical"`` — pybullet
    trials and rendered images (:class:`~gmm_grasp.sim.physical_platform.PhysicalPlatform`; it
    owns a world: call its ``close()``) — or ``"kinematic"`` — the fast executor
    (:class:`~gmm_grasp.sim.platform.FastPlatform`)."""
    if executor == "physical":
        from gmm_grasp.sim.physical_platform import PhysicalPlatform

        return PhysicalPlatform(layout)
    if executor == "kinematic":
        from gmm_grasp.sim.platform import FastPlatform

        return FastPlatform(layout)
    raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")


# ------------------------------------------------------------------------------ relabelling


def prediction_change_max_mrad(before: ImprovedModel, after: ImprovedModel, pixels: ArrayLike) -> float:
    """The largest |after − before| of the predicted joint angles over ``pixels`` (n, 2), mrad."""
    pix = np.asarray(pixels, float).reshape(-1, 2)
    return float(np.abs(np.asarray(after.predict(pix)) - np.asarray(before.predict(pix))).max() * 1000)


def eq17_gain(mean: ArrayLike, cov: ArrayLike, given: Sequence[int] = PIXEL_DIMS) -> NDArray[np.float64]:
    """The slope G = Σ_ao Σ_oo⁻¹ of eq. 17 (joints per pixel, (6, 2)) of a Gaussian (mean, cov)."""
    cov = np.asarray(cov, float)
    g = np.asarray(given)
    f = np.setdiff1d(np.arange(cov.shape[0]), g)
    return np.linalg.solve(cov[np.ix_(g, g)], cov[np.ix_(g, f)]).T


def relabel_summary(
    runs: Mapping[str, SelfTaughtRun],
    grid_pixels: ArrayLike,
    monte_carlo_results: Mapping[str, MonteCarloResult] | None = None,
) -> dict[str, float | int | None]:
    """What each reading of an accepted sample (``relabel``) gives, and why.

    For each relabel ``r`` of ``runs`` (one run each, same seed): ``relabel_<r>_n_new_samples``,
    ``_n_tries``; ``_plane_residual_max_mrad`` — the largest |sample joints − the *original*
    model's eq. 17 at the sample pixel| over the accepted samples (0 to rounding: the sample lies
    on eq. 17's plane); ``_gain_change_rel`` — ‖G_new − G_trained‖ / ‖G_trained‖ for the new
    component's eq. 17 slope; ``_prediction_change_max_mrad`` — the largest change of the
    predicted joints over ``grid_pixels`` (n, 2). With ``monte_carlo_results`` (relabel -> result):
    ``_mc_n_seeds``, ``_mc_samples_median``, ``_mc_success_original_pct``,
    ``_mc_success_improved_pct`` (means over seeds) and ``_mc_success_improved_std_pct``.
    """
    grid = np.asarray(grid_pixels, float).reshape(-1, 2)
    out: dict[str, float | int | None] = {}
    for r, run in runs.items():
        orig, new = run.original_model, run.model
        acc = run.accepted
        if acc.any():
            plane = orig.predict(run.sample_pixel[acc])
            resid = float(np.abs(run.sample_joints[acc] - plane).max() * 1000)
            g_new = eq17_gain(new.means_[1], new.covariances_[1])
            g_old = eq17_gain(orig.trained_mean_, orig.trained_cov_)
            gain = float(np.linalg.norm(g_new - g_old) / np.linalg.norm(g_old))
        else:
            resid = gain = None
        change = prediction_change_max_mrad(orig, new, grid)
        out |= {
            f"relabel_{r}_n_new_samples": run.n_new_samples,
            f"relabel_{r}_n_tries": run.n_tries,
            f"relabel_{r}_plane_residual_max_mrad": resid,
            f"relabel_{r}_gain_change_rel": gain,
            f"relabel_{r}_prediction_change_max_mrad": change,
        }
    for r, mc in (monte_carlo_results or {}).items():
        t = mc.table
        out |= {
            f"relabel_{r}_mc_n_seeds": int(len(t)),
            f"relabel_{r}_mc_samples_median": float(t["n_new_samples"].median()),
            f"relabel_{r}_mc_success_original_pct": 100.0 * float(t["success_original_plain"].mean()),
            f"relabel_{r}_mc_success_improved_pct": 100.0 * float(t["success_improved_plain"].mean()),
            f"relabel_{r}_mc_success_improved_std_pct": 100.0 * float(t["success_improved_plain"].std(ddof=1))
            if len(t) > 1
            else 0.0,
        }
    return out


_RELABEL_ROWS = {
    "n_new_samples": "accepted samples (this seed)",
    "n_tries": "tries (this seed)",
    "plane_residual_max_mrad": "max |sample − eq. 17 of the original| (mrad)",
    "gain_change_rel": "relative change of eq. 17's slope G",
    "prediction_change_max_mrad": "max change of the prediction in the new area (mrad)",
    "mc_samples_median": "accepted samples, median over seeds",
    "mc_success_original_pct": "success of the original model (%), mean over seeds",
    "mc_success_improved_pct": "success of the improved model (%), mean over seeds",
    "mc_success_improved_std_pct": "… its standard deviation across seeds (points)",
}


def relabel_table(summary: Mapping[str, Any], relabels: Iterable[str]) -> pd.DataFrame:
    """:func:`relabel_summary` as a table: one column per relabel, one row per quantity (counts as
    integers, other numbers as text with three significant digits)."""
    relabels = list(relabels)
    keys = [k for k in _RELABEL_ROWS if f"relabel_{relabels[0]}_{k}" in summary]
    data = {r: [_significant(summary.get(f"relabel_{r}_{k}")) for k in keys] for r in relabels}
    index = pd.Index([_RELABEL_ROWS[k] for k in keys], name="relabel =")
    return pd.DataFrame(data, index=index, dtype=object)


def _significant(v: Any, digits: int = 3) -> Any:
    """A float as text with ``digits`` significant digits (so that 2e-13 does not show as 0.0 in a
    column of larger numbers); anything else unchanged."""
    return f"{v:.{digits}g}" if isinstance(v, float) else v


# ------------------------------------------------------------------------------ sweeps

#: Per-seed columns of the Monte Carlo table a sweep keeps.
SWEEP_COLUMNS: tuple[str, ...] = (
    "seed",
    "n_tries",
    "n_new_samples",
    "terminated",
    "success_original_plain",
    "success_improved_plain",
    "within_improved_plain",
)


def monte_carlo_sweep(
    parameter: str,
    values: Iterable[float],
    config: ExperimentConfig,
    *,
    seeds: Iterable[int],
    layout: Layout | None = None,
    demos: SampleSet | None = None,
) -> pd.DataFrame:
    """The Monte Carlo (fast platform) of the whole experiment, once per value of one parameter.

    ``parameter`` is one of :data:`REWARD_FIELDS` (replaced in ``config.reward``) or a field of
    :class:`~gmm_grasp.experiments.success.ExperimentConfig` (e.g. ``prior_cov_strength``); every
    other setting is ``config``'s. Returns one row per (value, seed): ``value`` and the columns
    :data:`SWEEP_COLUMNS` of :attr:`MonteCarloResult.table`.
    """
    from gmm_grasp.experiments.monte_carlo import monte_carlo

    config_fields = {f.name for f in fields(config)}
    if parameter not in REWARD_FIELDS and parameter not in config_fields:
        raise ValueError(f"cannot sweep {parameter!r}: not a reward parameter nor an ExperimentConfig field")
    seeds = list(seeds)
    frames = []
    for value in values:
        if parameter in REWARD_FIELDS:
            cfg = replace(config, reward=replace(config.reward, **{parameter: float(value)}))
        else:
            cfg = replace(config, **{parameter: value})
        table = monte_carlo(seeds, cfg, layout=layout, demos=demos, keep_points=False).table
        frame = table[list(SWEEP_COLUMNS)].copy()
        frame.insert(0, "value", float(value))
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def sweep_table(sweep: pd.DataFrame, percentiles: tuple[float, float] = (5.0, 95.0)) -> pd.DataFrame:
    """One row per swept value: accepted samples (median, low / high percentile), tries (median),
    runs terminated by eq. 23 (%), success of the original and the improved model in the new area
    (%, mean over seeds, and the improved model's low / high percentile), Δd below the acceptance
    radius for the improved model (%, mean)."""
    lo, hi = (p / 100.0 for p in percentiles)
    g = sweep.groupby("value", sort=True)
    out = pd.DataFrame(
        {
            "samples median": g["n_new_samples"].median(),
            f"samples p{percentiles[0]:g}": g["n_new_samples"].quantile(lo),
            f"samples p{percentiles[1]:g}": g["n_new_samples"].quantile(hi),
            "tries median": g["n_tries"].median(),
            "terminated (%)": 100.0 * g["terminated"].mean(),
            "success original (%)": 100.0 * g["success_original_plain"].mean(),
            "success improved (%)": 100.0 * g["success_improved_plain"].mean(),
            f"success improved p{percentiles[0]:g} (%)": 100.0 * g["success_improved_plain"].quantile(lo),
            f"success improved p{percentiles[1]:g} (%)": 100.0 * g["success_improved_plain"].quantile(hi),
            "Δd < acceptance, improved (%)": 100.0 * g["within_improved_plain"].mean(),
            "seeds": g["seed"].count(),
        }
    )
    out.index.name = "value"
    return out


def sweep_summary(table: pd.DataFrame, name: str) -> dict[str, float]:
    """Glue keys for one sweep table (:func:`sweep_table`), prefixed ``<name>_sweep_``:
    ``first`` / ``last`` (the swept values at the ends), ``samples_first`` / ``samples_last``
    (median accepted samples there), ``success_first_pct`` / ``success_last_pct`` (mean success of
    the improved model there), ``success_min_pct`` / ``success_max_pct`` / ``success_range_pct``
    over the whole grid, ``samples_min`` / ``samples_max`` (range of the medians) and
    ``terminated_min_pct`` (the smallest share of runs that terminated)."""
    p = f"{name}_sweep_"
    s = table["success improved (%)"]
    n = table["samples median"]
    return {
        p + "first": float(table.index[0]),
        p + "last": float(table.index[-1]),
        p + "samples_first": float(n.iloc[0]),
        p + "samples_last": float(n.iloc[-1]),
        p + "samples_min": float(n.min()),
        p + "samples_max": float(n.max()),
        p + "success_first_pct": float(s.iloc[0]),
        p + "success_last_pct": float(s.iloc[-1]),
        p + "success_min_pct": float(s.min()),
        p + "success_max_pct": float(s.max()),
        p + "success_range_pct": float(s.max() - s.min()),
        p + "terminated_min_pct": float(table["terminated (%)"].min()),
    }


def sweep_success_limits(tables: Iterable[pd.DataFrame], *, pad: float = 2.0) -> tuple[float, float]:
    """One success scale (%) for several :func:`sweep_table` s: from the lowest 5 % band or
    original-model mean to the highest 95 % band, padded by ``pad`` points."""
    tables = list(tables)
    lo = min(min(t["success improved p5 (%)"].min(), t["success original (%)"].min()) for t in tables)
    hi = max(t["success improved p95 (%)"].max() for t in tables)
    return float(lo - pad), float(hi + pad)


def sweep_panel(
    table: pd.DataFrame,
    xlabel: str,
    *,
    markers: Mapping[str, float] | None = None,
    log_x: bool = False,
    paper: bool = True,
) -> dict[str, Any]:
    """One column of :func:`gmm_grasp.book.plots.sweep_panels` from a :func:`sweep_table`: the
    swept values, accepted samples (median, 5 %, 95 %), the improved model's success (mean, 5 %,
    95 %), the original model's mean success as baseline, ``markers`` (label -> swept value) and,
    with ``paper``, the paper's six samples and its 81.7 % (V-REP) as reference lines."""
    return {
        "x": table.index.to_numpy(float),
        "xlabel": xlabel,
        "samples": (table["samples median"], table["samples p5"], table["samples p95"]),
        "success": (
            table["success improved (%)"],
            table["success improved p5 (%)"],
            table["success improved p95 (%)"],
        ),
        "baseline": table["success original (%)"],
        "markers": dict(markers or {}),
        "samples_refs": {f"paper: {PAPER_NEW_SAMPLES} samples": PAPER_NEW_SAMPLES} if paper else {},
        "success_refs": (
            {f"paper, V-REP: {PAPER_SUCCESS_IMPROVED_SIM_PCT:g} %": PAPER_SUCCESS_IMPROVED_SIM_PCT}
            if paper
            else {}
        ),
        "log_x": log_x,
    }


def samples_distribution_summary(
    mc: MonteCarloResult, *, paper_samples: int = PAPER_NEW_SAMPLES, prefix: str = "mc"
) -> dict[str, float | int]:
    """Accepted samples to termination over the Monte Carlo seeds at the chapter's settings.

    Keys (with ``prefix`` in place of ``mc``) ``mc_n_seeds``, ``mc_samples_median``, ``mc_samples_p5`` / ``_p95``, ``mc_tries_median``,
    ``mc_terminated_pct``, ``mc_samples_paper_pct`` (share of seeds that needed exactly the
    paper's ``paper_samples``), ``mc_success_original_pct`` / ``mc_success_improved_pct`` (means),
    ``mc_success_improved_p5_pct`` / ``_p95_pct``, ``mc_within_original_pct`` /
    ``mc_within_improved_pct`` (Δd below the acceptance radius, means).
    """
    t = mc.table
    n = t["n_new_samples"]
    s = t["success_improved_plain"]
    out = {
        "mc_n_seeds": int(len(t)),
        "mc_samples_median": float(n.median()),
        "mc_samples_p5": float(n.quantile(0.05)),
        "mc_samples_p95": float(n.quantile(0.95)),
        "mc_tries_median": float(t["n_tries"].median()),
        "mc_terminated_pct": 100.0 * float(t["terminated"].mean()),
        "mc_samples_paper_pct": 100.0 * float((n == paper_samples).mean()),
        "mc_success_original_pct": 100.0 * float(t["success_original_plain"].mean()),
        "mc_success_improved_pct": 100.0 * float(s.mean()),
        "mc_success_improved_p5_pct": 100.0 * float(s.quantile(0.05)),
        "mc_success_improved_p95_pct": 100.0 * float(s.quantile(0.95)),
        "mc_within_original_pct": 100.0 * float(t["within_original_plain"].mean()),
        "mc_within_improved_pct": 100.0 * float(t["within_improved_plain"].mean()),
    }
    return {prefix + k[2:]: v for k, v in out.items()}


# ------------------------------------------------------- chapters 6 and 7: success and failures


# ------------------------------------------------------------------------------ chapter 6
def _interval(k: int, n: int) -> tuple[list[float], list[float]]:
    from gmm_grasp.experiments.stats import clopper_pearson_interval, wilson_interval

    return list(wilson_interval(k, n)), list(clopper_pearson_interval(k, n))


def single_draw_summary(
    summary: pd.DataFrame, *, seed: int, n_tries: int, n_new_samples: int
) -> dict[str, Any]:
    """Glue keys of one draw from :meth:`ExperimentResult.summary` (one row per combination):
    ``success_rate_<K>`` with ``_ci95`` (Wilson) and ``_ci95_exact`` (Clopper-Pearson) as
    [low, high] and ``_ci95_low`` / ``_ci95_high``, ``successes_<K>``, ``within_rate_<K>`` (Δd
    below the acceptance radius) with ``_ci95``, ``mean_delta_d_mm_<K>``, ``paper_success_rate_<K>``
    where the paper has one and ``paper_in_ci95_<K>`` ("inside" / "outside" our Wilson interval);
    plus n_test, seed, n_tries, n_new_samples and the single draw's gap ``gap_improved_sim_perturbed``."""
    out: dict[str, Any] = {"seed": int(seed), "n_test": int(summary["n"].iloc[0])}
    out["n_tries"] = int(n_tries)
    out["n_new_samples"] = int(n_new_samples)
    rates = {}
    for row in summary.itertuples(index=False):
        key = COMBO_KEYS[(row.model, row.platform)]
        wilson, exact = _interval(int(row.successes), int(row.n))
        w_wilson, _ = _interval(int(row.n_within), int(row.n))
        rates[key] = row.success_rate
        out[f"successes_{key}"] = int(row.successes)
        out[f"success_rate_{key}"] = float(row.success_rate)
        out[f"success_rate_{key}_ci95"] = wilson
        out[f"success_rate_{key}_ci95_low"], out[f"success_rate_{key}_ci95_high"] = wilson
        out[f"success_rate_{key}_ci95_exact"] = exact
        out[f"n_within_{key}"] = int(row.n_within)
        out[f"within_rate_{key}"] = float(row.within_rate)
        out[f"within_rate_{key}_ci95"] = w_wilson
        out[f"mean_delta_d_mm_{key}"] = float(row.mean_delta_d_mm)
        paper = PAPER_RATES[(row.model, row.platform)]
        if paper is not None:
            out[f"paper_success_rate_{key}"] = paper
            out[f"paper_in_ci95_{key}"] = "inside" if wilson[0] <= paper <= wilson[1] else "outside"
    out["gap_improved_sim_perturbed"] = float(rates["improved_sim"] - rates["improved_perturbed"])
    return out


def _pct(x: float) -> str:
    return f"{x * 100:.1f} %"


def _ci(ci: Sequence[float]) -> str:
    return f"[{ci[0] * 100:.1f}, {ci[1] * 100:.1f}] %"


def single_draw_table(values: Mapping[str, Any]) -> pd.DataFrame:
    """The chapter's table of one draw: per combination the paper's figure and value, our grasp
    success (k / n, rate, Wilson and Clopper-Pearson 95 % intervals) and our Δd-within rate."""
    n = values["n_test"]
    rows = []
    for combo, key in COMBO_KEYS.items():
        paper = PAPER_RATES[combo]
        rows.append(
            {
                "model × platform": COMBO_LABELS[combo],
                "paper": "—" if paper is None else _pct(paper),
                "grasped": f"{values[f'successes_{key}']} / {n}",
                "success rate": _pct(values[f"success_rate_{key}"]),
                "95 % Wilson": _ci(values[f"success_rate_{key}_ci95"]),
                "95 % Clopper-Pearson": _ci(values[f"success_rate_{key}_ci95_exact"]),
                "Δd < acceptance": _pct(values[f"within_rate_{key}"]),
                "Δd < acc., 95 % Wilson": _ci(values[f"within_rate_{key}_ci95"]),
            }
        )
    return pd.DataFrame(rows).set_index("model × platform")


def _stats(values: ArrayLike) -> dict[str, float]:
    v = np.asarray(values, float)
    return {
        "mean": float(v.mean()),
        "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
        "p5": float(np.percentile(v, 5)),
        "median": float(np.median(v)),
        "p95": float(np.percentile(v, 95)),
    }


def monte_carlo_summary(table: pd.DataFrame, *, n_test: int) -> dict[str, Any]:
    """Glue keys of a Monte Carlo (:attr:`MonteCarloResult.table`): a nested ``monte_carlo`` dict
    (n_seeds, n_test, and mean / std / p5 / median / p95 of every success rate, Δd-within rate,
    the number of new samples and of tries) and the same numbers flat for the prose
    (``mc_success_rate_<K>_mean``, ...), plus ``mc_share_new_samples_eq_paper`` (runs that needed
    exactly the paper's six samples)."""
    nested: dict[str, Any] = {"n_seeds": len(table), "n_test": int(n_test), "executor": "kinematic"}
    for combo, key in COMBO_KEYS.items():
        m, p = combo
        nested[f"success_rate_{key}"] = _stats(table[f"success_{m}_{p}"])
        nested[f"within_rate_{key}"] = _stats(table[f"within_{m}_{p}"])
    nested["n_new_samples"] = _stats(table["n_new_samples"])
    nested["n_tries"] = _stats(table["n_tries"])
    out: dict[str, Any] = {"monte_carlo": nested, "mc_n_seeds": len(table)}
    for name, stats in nested.items():
        if isinstance(stats, dict):
            for stat, value in stats.items():
                out[f"mc_{name}_{stat}"] = value
    out["mc_share_new_samples_eq_paper"] = float(np.mean(table["n_new_samples"] == PAPER_NEW_SAMPLES))
    out["mc_share_terminated"] = float(np.mean(table["terminated"]))
    return out


def monte_carlo_table(values: Mapping[str, Any], single: Mapping[str, Any] | None = None) -> pd.DataFrame:
    """Per combination: the paper's value, the single draw's, and the Monte Carlo mean and 5-95 %
    range of the grasp success rate and of the Δd-within rate."""
    mc = values["monte_carlo"]
    rows = []
    for combo, key in COMBO_KEYS.items():
        s, w = mc[f"success_rate_{key}"], mc[f"within_rate_{key}"]
        paper = PAPER_RATES[combo]
        row = {"model × platform": COMBO_LABELS[combo], "paper": "—" if paper is None else _pct(paper)}
        if single is not None:
            row["single draw"] = _pct(single[f"success_rate_{key}"])
        row.update(
            {
                "MC mean": _pct(s["mean"]),
                "MC 5-95 %": _ci([s["p5"], s["p95"]]),
                "MC std": f"{s['std'] * 100:.1f} points",
                "Δd < acc., MC mean": _pct(w["mean"]),
                "Δd < acc., MC 5-95 %": _ci([w["p5"], w["p95"]]),
            }
        )
        rows.append(row)
    return pd.DataFrame(rows).set_index("model × platform")


def paper_odds_summary(table: pd.DataFrame, *, n_test: int) -> dict[str, Any]:
    """How a single draw of the Monte Carlo compares with the paper's numbers.

    ``mc_share_<K>_ge_81_7`` / ``_le_18_3`` / ``_le_75``: share of seeds whose success rate is at or
    above 81.7 % / at or below 18.3 % / at or below 75 % (the paper's percentages, read to their
    0.1 % rounding); the per-seed gap ``improved_sim − improved_perturbed``: ``mc_gap_mean``,
    ``mc_gap_std``, ``mc_gap_p5``, ``mc_gap_p95``, ``mc_share_gap_ge_paper`` (a gap at least the
    paper's 6.7 points) and ``mc_share_abs_gap_ge_paper`` (either sign); ``paper_gap_points``;
    ``paper_gap_fisher_p``: two-sided Fisher exact test of the paper's 49 / 60 against 45 / 60
    (its counts, n_test = 60); ``binomial_sd_difference_points``: the standard deviation of the
    difference of two independent rates of n_test trials at the paper's 78 % (normal approx.)."""
    from scipy.stats import fisher_exact

    out: dict[str, Any] = {}
    for combo, key in COMBO_KEYS.items():
        r = table[f"success_{combo[0]}_{combo[1]}"].to_numpy(float)
        out[f"mc_share_{key}_ge_81_7"] = float(np.mean(r >= 0.817 - _ROUNDING))
        out[f"mc_share_{key}_le_18_3"] = float(np.mean(r <= 0.183 + _ROUNDING))
        out[f"mc_share_{key}_le_75"] = float(np.mean(r <= 0.75 + _ROUNDING))
    gap = (table["success_improved_plain"] - table["success_improved_perturbed"]).to_numpy(float)
    out["paper_gap_points"] = PAPER_GAP * 100
    out["mc_gap_mean"] = float(gap.mean())
    out["mc_gap_std"] = float(gap.std(ddof=1)) if len(gap) > 1 else 0.0
    out["mc_gap_p5"] = float(np.percentile(gap, 5))
    out["mc_gap_p95"] = float(np.percentile(gap, 95))
    out["mc_share_gap_ge_paper"] = float(np.mean(gap >= PAPER_GAP - 2 * _ROUNDING))
    out["mc_share_abs_gap_ge_paper"] = float(np.mean(np.abs(gap) >= PAPER_GAP - 2 * _ROUNDING))
    out["paper_gap_fisher_p"] = float(fisher_exact([[49, 11], [45, 15]])[1])
    p = (0.817 + 0.75) / 2
    out["binomial_sd_difference_points"] = float(np.sqrt(2 * p * (1 - p) / n_test) * 100)
    return out


def draw_rank_summary(table: pd.DataFrame, single: Mapping[str, Any]) -> dict[str, float]:
    """Where one draw's success rates (``single``: ``success_rate_<K>``) fall in a Monte Carlo
    (:attr:`MonteCarloResult.table`): ``draw_rank_<K>``, the share of seeds at or below it."""
    out = {}
    for combo, key in COMBO_KEYS.items():
        r = table[f"success_{combo[0]}_{combo[1]}"].to_numpy(float)
        out[f"draw_rank_{key}"] = float(np.mean(r <= single[f"success_rate_{key}"] + 1e-12))
    return out


def agreement_summary(agreement: pd.DataFrame, *, boundary_mm: tuple[float, float]) -> dict[str, Any]:
    """Glue keys of :func:`gmm_grasp.experiments.monte_carlo.executor_agreement`: ``agreement_n``,
    ``agreement_n_agree``, ``agreement_rate`` with ``agreement_ci95`` (Wilson) and its low / high,
    the success rates under each executor, and the same for the trials whose kinematic Δd lies in
    ``boundary_mm`` (the range of the capture radius, where a decision can flip):
    ``agreement_boundary_n``, ``agreement_boundary_rate``; and for the others
    ``agreement_outside_n``, ``agreement_outside_rate``."""
    from gmm_grasp.experiments.stats import wilson_interval

    n, k = len(agreement), int(agreement["agree"].sum())
    ci = list(wilson_interval(k, n))
    dd = agreement["true_delta_d_mm"].to_numpy(float)
    with np.errstate(invalid="ignore"):
        near = (dd >= boundary_mm[0]) & (dd <= boundary_mm[1])
    out = {
        "agreement_n": n,
        "agreement_n_agree": k,
        "agreement_n_disagree": n - k,
        "agreement_rate": k / n,
        "agreement_ci95": ci,
        "agreement_ci95_low": ci[0],
        "agreement_ci95_high": ci[1],
        "agreement_kinematic_success_rate": float(agreement["kinematic_success"].mean()),
        "agreement_physical_success_rate": float(agreement["physical_success"].mean()),
        "agreement_boundary_low_mm": float(boundary_mm[0]),
        "agreement_boundary_high_mm": float(boundary_mm[1]),
        "agreement_boundary_n": int(near.sum()),
        "agreement_boundary_n_agree": int(agreement["agree"].to_numpy()[near].sum()),
    }
    out["agreement_boundary_rate"] = out["agreement_boundary_n_agree"] / near.sum() if near.any() else 1.0
    out["agreement_outside_n"] = int((~near).sum())
    outside = agreement["agree"].to_numpy()[~near]
    out["agreement_outside_rate"] = float(outside.mean()) if len(outside) else 1.0
    return out


def executor_comparison_table(
    physical: pd.DataFrame, kinematic: pd.DataFrame
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The same draw (same seed, same configuration) decided by both executors, from the two
    :meth:`ExperimentResult.points` tables: per combination both success rates and the share of
    test points with the same outcome. Returns (table, glue keys ``e2e_kinematic_success_rate_<K>``,
    ``e2e_same_outcome_<K>``, ``e2e_same_outcome_min``)."""
    rows, values = [], {}
    keys = ["point", "model", "platform"]
    merged = physical.merge(kinematic, on=keys, suffixes=("_ph", "_kin"))
    for combo, key in COMBO_KEYS.items():
        sel = merged[(merged.model == combo[0]) & (merged.platform == combo[1])]
        same = float((sel.success_ph == sel.success_kin).mean())
        values[f"e2e_kinematic_success_rate_{key}"] = float(sel.success_kin.mean())
        values[f"e2e_same_outcome_{key}"] = same
        rows.append(
            {
                "model × platform": COMBO_LABELS[combo],
                "physical": _pct(sel.success_ph.mean()),
                "kinematic": _pct(sel.success_kin.mean()),
                "same outcome": _pct(same),
            }
        )
    values["e2e_same_outcome_min"] = min(v for k, v in values.items() if k.startswith("e2e_same_outcome_"))
    return pd.DataFrame(rows).set_index("model × platform"), values


def _gap(table: pd.DataFrame) -> np.ndarray:
    return (table["success_improved_plain"] - table["success_improved_perturbed"]).to_numpy(float)


def sensitivity_table(table: pd.DataFrame, unvalidated: Mapping[Any, int]) -> pd.DataFrame:
    """One row per label of a :class:`~gmm_grasp.experiments.monte_carlo.SweepResult` table: the
    mean success rate of each combination, the gap plain − perturbed of the improved model (mean,
    5th and 95th percentile over seeds, share of seeds at or above the paper's gap), and whether the
    kinematic rule warned (fractions, not percent)."""
    rows = []
    for label, group in table.groupby("label", sort=False):
        gap = _gap(group)
        row: dict[str, Any] = {"label": label}
        for combo, key in COMBO_KEYS.items():
            row[key] = float(group[f"success_{combo[0]}_{combo[1]}"].mean())
        row.update(
            gap_mean=float(gap.mean()),
            gap_p5=float(np.percentile(gap, 5)),
            gap_p95=float(np.percentile(gap, 95)),
            share_gap_ge_paper=float(np.mean(gap >= PAPER_GAP - 2 * _ROUNDING)),
            unvalidated=bool(unvalidated.get(label, 0) > 0),
        )
        rows.append(row)
    return pd.DataFrame(rows).set_index("label")


def sensitivity_summary(sens: pd.DataFrame) -> dict[str, Any]:
    """Glue keys of :func:`sensitivity_table` over scale factors: the factors, the mean gap per
    factor, the gap at the stated magnitudes (factor 1, if swept), the smallest swept factor whose
    mean gap reaches the paper's (``sens_factor_reaching_paper_gap``; None if none does), the
    improved model's perturbed success rate there, and the smallest factor at which the kinematic
    rule warned (``sens_first_unvalidated_factor``; None if none)."""
    factors = [float(f) for f in sens.index]
    out: dict[str, Any] = {
        "sens_factors": factors,
        "sens_gap_mean": [float(g) for g in sens["gap_mean"]],
        "sens_improved_perturbed_mean": [float(g) for g in sens["improved_perturbed"]],
    }
    if 1.0 in factors:
        out["sens_gap_at_stated"] = float(sens.loc[sens.index[factors.index(1.0)], "gap_mean"])
    reach = [f for f, g in zip(factors, sens["gap_mean"]) if g >= PAPER_GAP - 2 * _ROUNDING]
    out["sens_factor_reaching_paper_gap"] = min(reach) if reach else None
    out["sens_factor_reaching_paper_gap_text"] = f"{min(reach):g}×" if reach else "none of the swept factors"
    if reach:
        row = sens.loc[sens.index[factors.index(min(reach))]]
        out["sens_improved_perturbed_at_paper_gap"] = float(row["improved_perturbed"])
        out["sens_improved_sim_at_paper_gap"] = float(row["improved_sim"])
    unval = [f for f, u in zip(factors, sens["unvalidated"]) if u]
    out["sens_first_unvalidated_factor"] = min(unval) if unval else None
    out["sens_first_unvalidated_factor_text"] = f"{min(unval):g}×" if unval else "none of the swept factors"
    return out


def sensitivity_curves(
    table: pd.DataFrame,
    combos: Sequence[tuple[str, str]] = (
        ("original", "perturbed"),
        ("improved", "plain"),
        ("improved", "perturbed"),
    ),
) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]], tuple[np.ndarray, ...]]:
    """The curves of :func:`gmm_grasp.book.plots.perturbation_sensitivity` from a sweep table over
    scale factors: (factors, {label: (mean, p5, p95) of its success rate}, (mean, p5, p95) of the
    improved model's gap plain − perturbed), per factor, over seeds."""
    groups = list(table.groupby("label", sort=False))
    factors = np.array([float(label) for label, _ in groups])
    rates = {}
    for combo in combos:
        col = f"success_{combo[0]}_{combo[1]}"
        rates[COMBO_LABELS[combo]] = tuple(
            np.array([f(g[col].to_numpy(float)) for _, g in groups])
            for f in (np.mean, lambda v: np.percentile(v, 5), lambda v: np.percentile(v, 95))
        )
    gaps = [_gap(g) for _, g in groups]
    gap = tuple(
        np.array([f(v) for v in gaps])
        for f in (np.mean, lambda v: np.percentile(v, 5), lambda v: np.percentile(v, 95))
    )
    return factors, rates, gap


def breakdown_summary(sens: pd.DataFrame, *, factor: float) -> dict[str, Any]:
    """Glue keys of a one-error-at-a-time :func:`sensitivity_table`: the factor, the mean gap per
    error (``breakdown_gap_<error>``) and the error with the largest mean gap."""
    out: dict[str, Any] = {"breakdown_factor": float(factor)}
    for label, gap in sens["gap_mean"].items():
        out[f"breakdown_gap_{label}"] = float(gap)
    out["breakdown_dominant_error"] = str(sens["gap_mean"].idxmax())
    out["breakdown_dominant_gap"] = float(sens["gap_mean"].max())
    return out


# ------------------------------------------------------------------------------ chapter 7
def failure_readings_summary(failures: pd.DataFrame) -> dict[str, Any]:
    """How many test points each reading of "the 11 points where the grasping failed in any of
    the three methods" selects in one draw (a :func:`failure_table`): ``n_failed_fig11`` (the
    improved model failed in the plain simulation, Fig. 11), ``n_failed_all`` (all three failed),
    ``n_failed_any`` (at least one failed), the failures of each method alone
    (``n_failed_<K>``), and ``fig11_nested_share``: the share of the Fig. 11 failures where the
    two other methods failed too (1 means the failure sets nest, and "fig11" = "all")."""
    from gmm_grasp.experiments.success import failed_points

    out: dict[str, Any] = {f"n_failed_{r}": len(failed_points(failures, r)) for r in ("fig11", "all", "any")}
    for combo, key in COMBO_KEYS.items():
        col = f"success_{combo[0]}_{combo[1]}"
        out[f"n_failed_{key}"] = int((~failures[col].astype(bool)).sum()) if len(failures) else 0
    out["fig11_nested_share"] = out["n_failed_all"] / out["n_failed_fig11"] if out["n_failed_fig11"] else 1.0
    return out


_METHODS = (("original", "perturbed"), ("improved", "plain"), ("improved", "perturbed"))


def fig13_table(failed: pd.DataFrame) -> pd.DataFrame:
    """Fig. 13 as a table: one row per failed point (numbered from 1 in the order of the test
    points), its pixel, distance from the trained area, and per method Δd (mm) and outcome."""
    rows = []
    for i, r in enumerate(failed.itertuples(index=False), start=1):
        row = {
            "Fig. 13 point": i,
            "test point": int(r.point) + 1,
            "pixel x": round(float(r.pixel_x), 1),
            "pixel y": round(float(r.pixel_y), 1),
            "distance (px)": round(float(r.distance_px), 1),
        }
        for combo in _METHODS:
            key = COMBO_KEYS[combo]
            ok = bool(getattr(r, f"success_{combo[0]}_{combo[1]}"))
            row[f"Δd {key} (mm)"] = round(float(getattr(r, f"delta_d_mm_{combo[0]}_{combo[1]}")), 1)
            row[f"{key} grasped"] = "yes" if ok else "no"
        rows.append(row)
    return pd.DataFrame(rows).set_index("Fig. 13 point")


def fig13_summary(failed: pd.DataFrame, *, prefix: str = "") -> dict[str, Any]:
    """The chosen reading's Fig. 13 numbers in one draw: ``n_failed_points``, the mean Δd (mm) of
    each method at those points (``mean_delta_d_mm_<K>``), whether the paper's ordering holds
    (``ordering_holds``: original > improved perturbed > improved plain, and each part; each also as
    ``..._text``, "holds" / "does not hold"), and the
    ratio of the original model's mean Δd to the improved model's on the perturbed platform.
    ``prefix`` is prepended to every key (for the other readings)."""
    out: dict[str, Any] = {f"{prefix}n_failed_points": len(failed)}
    means = {}
    for combo in _METHODS:
        key = COMBO_KEYS[combo]
        dd = failed[f"delta_d_mm_{combo[0]}_{combo[1]}"].to_numpy(float)
        means[key] = float(np.nanmean(dd)) if np.isfinite(dd).any() else float("nan")
    if all(np.isfinite(v) for v in means.values()):
        for key, v in means.items():
            out[f"{prefix}mean_delta_d_mm_{key}"] = v
        a, b = (
            means["original_perturbed"] > means["improved_perturbed"],
            means["improved_perturbed"] > means["improved_sim"],
        )
        out[f"{prefix}ordering_original_gt_perturbed"] = bool(a)
        out[f"{prefix}ordering_perturbed_gt_sim"] = bool(b)
        out[f"{prefix}ordering_holds"] = bool(a and b)
        for name in ("original_gt_perturbed", "perturbed_gt_sim", "holds"):
            out[f"{prefix}ordering_{name}_text"] = (
                "holds" if out[f"{prefix}ordering_{name}"] else "does not hold"
            )
        out[f"{prefix}ratio_original_to_perturbed"] = (
            means["original_perturbed"] / means["improved_perturbed"]
        )
    return out


def ordering_summary(ordering: pd.DataFrame, *, prefix: str = "mc_") -> dict[str, Any]:
    """Across seeds (:func:`deviation_ordering`): the number of seeds with at least one failed point
    (``<prefix>n_seeds_defined``), the mean number of failed points, and the shares of those seeds in
    which the paper's ordering holds, in full and in each part; plus the mean of each method's mean Δd."""
    defined = ordering[ordering["n_failed"] > 0]
    out: dict[str, Any] = {
        f"{prefix}n_seeds": len(ordering),
        f"{prefix}n_seeds_defined": len(defined),
        f"{prefix}n_failed_mean": float(ordering["n_failed"].mean()),
        f"{prefix}n_failed_p5": float(np.percentile(ordering["n_failed"], 5)),
        f"{prefix}n_failed_p95": float(np.percentile(ordering["n_failed"], 95)),
    }
    if len(defined):
        out[f"{prefix}share_ordered"] = float(defined["ordered"].mean())
        out[f"{prefix}share_original_gt_perturbed"] = float(defined["original_gt_perturbed"].mean())
        out[f"{prefix}share_perturbed_gt_sim"] = float(defined["perturbed_gt_plain"].mean())
        for combo in _METHODS:
            col = f"mean_delta_d_mm_{combo[0]}_{combo[1]}"
            out[f"{prefix}mean_delta_d_mm_{COMBO_KEYS[combo]}"] = float(defined[col].mean())
    return out


def failure_profile(
    points: pd.DataFrame, column: str, edges: ArrayLike, combos: Sequence[tuple[str, str]] = _METHODS
) -> tuple[np.ndarray, dict[str, np.ndarray], pd.DataFrame]:
    """Failure rate per bin of ``column`` (e.g. ``distance_px``, ``direction_deg``) for each
    combination, pooled over all rows of ``points`` (per-point records). Returns (bin centres,
    {label: rate per bin}, a table with the counts). Empty bins give NaN."""
    e = np.asarray(edges, float)
    centres = (e[:-1] + e[1:]) / 2
    curves, rows = {}, []
    for combo in combos:
        sel = points[(points.model == combo[0]) & (points.platform == combo[1])]
        idx = np.digitize(sel[column].to_numpy(float), e) - 1
        failed = ~sel["success"].to_numpy(bool)
        rate = np.full(len(centres), np.nan)
        for b in range(len(centres)):
            in_bin = idx == b
            if in_bin.any():
                rate[b] = failed[in_bin].mean()
            rows.append(
                {
                    "method": COMBO_KEYS[combo],
                    "bin": f"[{e[b]:g}, {e[b + 1]:g})",
                    "n": int(in_bin.sum()),
                    "failure rate": rate[b],
                }
            )
        curves[COMBO_LABELS[combo]] = rate
    return centres, curves, pd.DataFrame(rows)


def commonality_summary(
    points: pd.DataFrame,
    *,
    combo: tuple[str, str] = ("improved", "plain"),
    prefix: str = "mc_",
    far_px: float = 200.0,
    central_deg: float = 10.0,
) -> dict[str, Any]:
    """What the failures of one combination have in common, pooled over all rows of ``points``:
    the median distance from the trained area of failed and of grasped points, the smallest
    distance at which any failure occurred, the failure rate in the nearest and in the farthest
    third of the test points (by distance), the range of directions (from the trained area's
    centroid; 0° = +x, positive = image down) that the test points span, and among the points
    farther than ``far_px`` the failure rate within ``central_deg`` of the +x axis and outside it
    (direction at a given distance)."""
    sel = points[(points.model == combo[0]) & (points.platform == combo[1])]
    d = sel["distance_px"].to_numpy(float)
    direction = sel["direction_deg"].to_numpy(float)
    failed = ~sel["success"].to_numpy(bool)
    lo, hi = np.percentile(d, [100 / 3, 200 / 3])
    key = f"{prefix}{COMBO_KEYS[combo]}"
    far = d > far_px
    central = np.abs(direction) < central_deg

    def rate(mask) -> float | None:
        return float(failed[mask].mean()) if mask.any() else None

    return {
        f"{key}_median_distance_failed_px": float(np.median(d[failed])) if failed.any() else float("nan"),
        f"{key}_median_distance_grasped_px": float(np.median(d[~failed]))
        if (~failed).any()
        else float("nan"),
        f"{key}_min_distance_failed_px": float(d[failed].min()) if failed.any() else float("nan"),
        f"{key}_failure_rate_near": rate(d <= lo),
        f"{key}_failure_rate_far": rate(d >= hi),
        f"{key}_direction_min_deg": float(direction.min()),
        f"{key}_direction_max_deg": float(direction.max()),
        f"{key}_far_px": float(far_px),
        f"{key}_central_deg": float(central_deg),
        f"{key}_far_failure_rate_central": rate(far & central),
        f"{key}_far_failure_rate_outer": rate(far & ~central),
    }


def tool_offset_summary(
    points: pd.DataFrame, layout: Any, *, combo: tuple[str, str] = ("improved", "plain"), prefix: str = "mc_"
) -> dict[str, Any]:
    """Where the tool lands relative to the block at the failed trials of one combination: the
    reached TCP's block-top-plane point and the block's centre, both projected through the
    calibrated camera, and the mean and median of their difference in pixels (x, y) and the mean
    distance, px (``<prefix><K>_tool_offset_x_px``, ``..._y_px``, ``..._px``)."""
    sel = points[(points.model == combo[0]) & (points.platform == combo[1]) & ~points["success"].astype(bool)]
    key = f"{prefix}{COMBO_KEYS[combo]}"
    if not len(sel):
        return {}
    reached = sel[[f"reached_{j}" for j in JOINT_NAMES]].to_numpy(float)
    ok = np.all(np.isfinite(reached), axis=1)
    tcp = layout.tcp_position(reached[ok])
    z = np.full(ok.sum(), layout.block_top_z)
    tool = layout.camera.project(np.c_[tcp[:, :2], z])
    block = layout.camera.project(np.c_[sel[["block_x_m", "block_y_m"]].to_numpy(float)[ok], z])
    off = tool - block
    return {
        f"{key}_tool_offset_x_px": float(off[:, 0].mean()),
        f"{key}_tool_offset_y_px": float(off[:, 1].mean()),
        f"{key}_tool_offset_px": float(np.linalg.norm(off, axis=1).mean()),
    }


def worst_joint_summary(
    failures: pd.DataFrame, *, prefix: str = ""
) -> tuple[dict[str, dict[str, int]], dict[str, Any]]:
    """Which joint deviates most from the oracle at the failed trials of each method (a
    :func:`failure_table` computed with a layout). Returns ({method label: {joint: count}}, glue keys
    ``<prefix>worst_joint_<K>`` (the most frequent joint) and ``<prefix>worst_joint_share_<K>``)."""
    counts, out = {}, {}
    for combo in _METHODS:
        c = f"{combo[0]}_{combo[1]}"
        rows = failures[~failures[f"success_{c}"].astype(bool)]
        tally = rows[f"worst_joint_{c}"].value_counts()
        counts[COMBO_LABELS[combo]] = {j: int(tally.get(j, 0)) for j in JOINT_NAMES}
        key = COMBO_KEYS[combo]
        if len(rows):
            joint = str(tally.idxmax())
            dev = rows.loc[rows[f"worst_joint_{c}"] == joint, f"worst_joint_dev_mrad_{c}"].to_numpy(float)
            out[f"{prefix}worst_joint_{key}"] = joint
            out[f"{prefix}worst_joint_share_{key}"] = float(tally.max() / len(rows))
            out[f"{prefix}worst_joint_median_dev_mrad_{key}"] = float(np.median(dev))
    return counts, out


# ------------------------------------------------------------------- chapter 8: beyond the paper

#: Display names of chapter 8's models (:func:`gmm_grasp.experiments.baselines.default_models`).
MODEL_LABELS: dict[str, str] = {
    "improved": "improved model (the paper's)",
    "gpr": "Gaussian process",
    "gmr": "GMR, K by BIC",
    "knn": "k nearest neighbours",
    "oracle": "oracle: camera + analytic IK",
}
#: The self-taught sample counts whose success chapter 8 quotes.
QUOTED_COUNTS: tuple[int, ...] = (0, 3, 6, 10, 20, 30)


def baseline_summary(table: pd.DataFrame, *, n_test: int) -> dict[str, Any]:
    """Per model and platform of a baseline sweep table (one row per seed, model and platform:
    :func:`~gmm_grasp.experiments.baselines.baseline_task`): mean success and its 5–95 % over the
    seeds, the Wilson interval of all trials pooled, the Δd-within rate, mean Δd and samples."""
    from gmm_grasp.experiments.comparison import summarize_rates

    s = summarize_rates(table, ["model", "platform"], n_test)
    out: dict[str, Any] = {"baseline_n_seeds": int(table["seed"].nunique()), "baseline_n_test": n_test}
    for r in s.itertuples(index=False):
        key = f"{r.model}_{r.platform}"
        out |= {
            f"success_{key}_pct": 100 * r.success_mean,
            f"success_{key}_p5_pct": 100 * r.success_p5,
            f"success_{key}_p95_pct": 100 * r.success_p95,
            f"success_{key}_ci95_pct": [
                100 * r.success_pooled_wilson_low,
                100 * r.success_pooled_wilson_high,
            ],
            f"within_{key}_pct": 100 * r.within_mean,
            f"mean_delta_d_{key}_mm": r.mean_delta_d_mm,
            f"n_samples_{key}": r.n_samples_mean,
        }
    best = s[s["platform"] == "plain"].sort_values("success_mean", ascending=False, kind="stable")
    learners = best[best["model"] != "oracle"]
    out["best_learner"] = str(learners["model"].iloc[0])
    out["best_learner_label"] = MODEL_LABELS.get(out["best_learner"], out["best_learner"])
    return out


def baseline_table(summary: Mapping[str, Any], models: Sequence[str]) -> pd.DataFrame:
    """The baseline table chapter 8 displays, from :func:`baseline_summary`'s numbers: per model
    and platform the mean success, its 5–95 % over seeds and the mean Δd; the pooled Wilson
    intervals stay in the results (they are narrow: thousands of trials, but not independent of
    the seeds' shared samples)."""
    rows = []
    for m in models:
        row: dict[str, Any] = {"model": MODEL_LABELS.get(m, m)}
        for platform in ("plain", "perturbed"):
            key = f"{m}_{platform}"
            row[f"success, {platform} (%)"] = round(summary[f"success_{key}_pct"], 1)
            row[f"{platform}: 5–95 % of seeds"] = (
                f"{summary[f'success_{key}_p5_pct']:.0f}–{summary[f'success_{key}_p95_pct']:.0f}"
            )
            row[f"Δd, {platform} (mm)"] = round(summary[f"mean_delta_d_{key}_mm"], 1)
        row["samples used"] = round(summary[f"n_samples_{m}_plain"], 1)
        rows.append(row)
    return pd.DataFrame(rows).set_index("model")


def sample_efficiency_curves(table: pd.DataFrame, *, n_test: int) -> dict[str, tuple[np.ndarray, ...]]:
    """Per model of a sample-efficiency sweep table (one row per seed, model and count k:
    :func:`~gmm_grasp.experiments.baselines.sample_efficiency_task`): k and the success rate in %
    (mean, 5 %, 95 % of the seeds that had k samples)."""
    from gmm_grasp.experiments.comparison import summarize_rates

    s = summarize_rates(table.assign(platform="plain"), ["model", "k"], n_test)
    curves = {}
    for model, g in s.groupby("model", sort=False):
        g = g.sort_values("k")
        curves[str(model)] = (
            g["k"].to_numpy(int),
            100 * g["success_mean"].to_numpy(float),
            100 * g["success_p5"].to_numpy(float),
            100 * g["success_p95"].to_numpy(float),
        )
    return curves


def sample_efficiency_summary(
    curves: Mapping[str, tuple[np.ndarray, ...]],
    table: pd.DataFrame,
    *,
    target_pct: float = PAPER_SUCCESS_IMPROVED_SIM_PCT,
    counts: Iterable[int] = QUOTED_COUNTS,
) -> dict[str, Any]:
    """The numbers chapter 8 quotes from the curves: each model's mean success at the quoted
    counts, and the fewest samples after which its mean success reaches ``target_pct`` (the
    paper's 81.7 %; None if it never does on the grid)."""
    out: dict[str, Any] = {
        "efficiency_n_seeds": int(table["seed"].nunique()),
        "efficiency_k_max": int(table["k"].max()),
        "efficiency_collected_min": int(table.groupby("seed")["n_collected"].first().min()),
    }
    for model, (k, mean, _, _) in curves.items():
        for c in counts:
            hit = np.flatnonzero(k == c)
            if hit.size:
                out[f"efficiency_{model}_k{c}_pct"] = float(mean[hit[0]])
        reach = np.flatnonzero(mean >= target_pct)
        out[f"efficiency_{model}_k_to_target"] = int(k[reach[0]]) if reach.size else None
        out[f"efficiency_{model}_k_to_target_text"] = (
            str(int(k[reach[0]])) if reach.size else f"more than {int(k.max())}"
        )
    out["efficiency_target_pct"] = target_pct
    return out


#: How chapter 8 labels each sensitivity sweep's x axis, and how a sweep value is shown.
SENSITIVITY_LABELS: dict[str, tuple[str, Any]] = {
    "kappa": ("κ (eq. 23)", lambda v: v),
    "lam": ("reward half-distance ln 2 / λ (mm)", lambda v: math.log(2.0) / v),
    "acceptance_mm": ("acceptance radius (mm)", lambda v: v),
    "prior_mean_strength": ("prior on the mean (pseudo-demonstrations)", lambda v: v),
    "prior_cov_strength": ("prior on the covariance (pseudo-demonstrations)", lambda v: v),
    "perturbation_scale": ("perturbation (× the stated magnitudes)", lambda v: v),
    "new_area_shift_px": ("new area moved right by (px)", lambda v: v),
    "n_demos": ("demonstrations (subset of Table 1)", lambda v: v),
}


def _quantity(summary: pd.DataFrame, sweep: str, quantity: str) -> pd.DataFrame:
    return summary[(summary["sweep"] == sweep) & (summary["quantity"] == quantity)]


def sensitivity_panels(summary: pd.DataFrame, sweeps: Sequence[str]) -> list[dict[str, Any]]:
    """Columns of :func:`gmm_grasp.book.plots.sweep_panels` from a
    :func:`~gmm_grasp.experiments.sweep.sensitivity_summary`: per sweep, accepted samples at the
    end of the run and the improved model's success (mean and the 95 % interval of the mean),
    the original model's success; the perturbation sweep shows the perturbed platform (the one
    it perturbs), the others the plain one. The default value of each parameter is marked."""
    from gmm_grasp.experiments.sweep import SENSITIVITY_DEFAULTS

    panels = []
    for sweep in sweeps:
        if sweep not in SENSITIVITY_LABELS:
            raise ValueError(f"no label for sweep {sweep!r}; known: {', '.join(SENSITIVITY_LABELS)}")
        label, show = SENSITIVITY_LABELS[sweep]
        platform = "perturbed" if sweep == "perturbation_scale" else "plain"
        samples = _quantity(summary, sweep, "n_new_samples")
        improved = _quantity(summary, sweep, f"success_improved_{platform}")
        original = _quantity(summary, sweep, f"success_original_{platform}")
        if samples.empty:
            raise ValueError(f"the summary has no sweep {sweep!r}")
        x = np.array([show(v) for v in samples[sweep]], float)
        panels.append(
            {
                "x": x,
                "xlabel": label,
                "samples": (samples["mean"], samples["low"], samples["high"]),
                "success": tuple(100 * improved[c].to_numpy(float) for c in ("mean", "low", "high")),
                "baseline": 100 * original["mean"].to_numpy(float),
                "markers": {"default": float(show(SENSITIVITY_DEFAULTS[sweep]))},
                "log_x": sweep in ("lam", "prior_mean_strength", "prior_cov_strength"),
                "success_label": f"improved, {platform}",
                "band_label": "95 % CI of the mean",
                "samples_label": "mean",
            }
        )
    return panels


#: The sweeps over constants the paper chose (eqs. 22-23, the acceptance rule, the prior), as
#: opposed to the cell's errors, the new area's position and the number of demonstrations.
PAPER_CONSTANTS: tuple[str, ...] = (
    "kappa",
    "lam",
    "acceptance_mm",
    "prior_mean_strength",
    "prior_cov_strength",
)


def sensitivity_readings(summary: pd.DataFrame, sweeps: Sequence[str]) -> dict[str, Any]:
    """Per sweep, the improved model's success at the grid's two ends (%), the samples at the
    ends, and how far the success moves over the grid; keyed ``sens_<sweep>_*``. Also the sweeps
    that move it most and least (``sens_largest_lever``, ``sens_smallest_lever``) and the same
    among the paper's constants (:data:`PAPER_CONSTANTS`: ``sens_largest_constant``, ...)."""
    out: dict[str, Any] = {}
    for sweep in sweeps:
        platform = "perturbed" if sweep == "perturbation_scale" else "plain"
        s = _quantity(summary, sweep, f"success_improved_{platform}")
        o = _quantity(summary, sweep, f"success_original_{platform}")
        n = _quantity(summary, sweep, "n_new_samples")
        _, show = SENSITIVITY_LABELS[sweep]
        x = [float(show(v)) for v in s[sweep]]
        m = 100 * s["mean"].to_numpy(float)
        out |= {
            f"sens_{sweep}_first": x[0],
            f"sens_{sweep}_last": x[-1],
            f"sens_{sweep}_success_first_pct": m[0],
            f"sens_{sweep}_success_last_pct": m[-1],
            f"sens_{sweep}_success_range_pct": float(m.max() - m.min()),
            f"sens_{sweep}_original_first_pct": 100 * float(o["mean"].iloc[0]),
            f"sens_{sweep}_original_last_pct": 100 * float(o["mean"].iloc[-1]),
            f"sens_{sweep}_samples_first": float(n["mean"].iloc[0]),
            f"sens_{sweep}_samples_last": float(n["mean"].iloc[-1]),
        }
    ranges = {sw: out[f"sens_{sw}_success_range_pct"] for sw in sweeps}
    constants = {sw: r for sw, r in ranges.items() if sw in PAPER_CONSTANTS}
    for name, pool in (("lever", ranges), ("constant", constants)):
        if not pool:
            continue
        for end, pick in (("largest", max), ("smallest", min)):
            sweep = pick(pool, key=pool.get)
            out[f"sens_{end}_{name}"] = sweep
            out[f"sens_{end}_{name}_label"] = SENSITIVITY_LABELS[sweep][0]
            out[f"sens_{end}_{name}_range_pct"] = pool[sweep]
    return out


def sweep_run_summary(result: Any, name: str) -> dict[str, Any]:
    """What a sweep ran (never how long: timings differ from build to build and live on the
    reproducing page): tasks, failures, rows, workers and mode, keyed ``<name>_*``."""
    return {
        f"{name}_n_tasks": int(len(result.tasks)),
        f"{name}_n_failed": int(len(result.failures)),
        f"{name}_n_rows": int(len(result.table)),
    }
