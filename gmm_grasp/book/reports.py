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

from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.cell import CellSetup
from gmm_grasp.data import JOINT_NAMES, SampleSet
from gmm_grasp.perception.calibration import CameraFit, fit_camera, position_error
from gmm_grasp.robot.gripper import FINGER_CLOSED_RADIUS, FINGER_OPEN_RADIUS
from gmm_grasp.robot.kinematics import flange_position, tool_axis

if TYPE_CHECKING:  # chapters 1 and 3 need no simulator: sim/ is imported only where it is used
    from gmm_grasp.sim.layout import Layout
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


# Chapters 4, 6 and 7 (merged here when they land).
from gmm_grasp.book._reports_expansion import *  # noqa: E402, F403
from gmm_grasp.book._reports_outcomes import *  # noqa: E402, F403
