"""Tests for gmm_grasp.book.reports: the numbers the chapters quote, and the tables built from them."""

import numpy as np
import pandas as pd
import pytest

from gmm_grasp.book.reports import (
    DETECTION_AREA_XY,
    DETECTION_MAX_YAW,
    area_success_summary,
    camera_summary,
    capture_summary,
    delta_d_comparison,
    delta_d_table,
    demonstration_summary,
    demonstration_table,
    detection_positions,
    detection_summary,
    detection_table,
    executor_comparison_summary,
    flange_summary,
    flange_table,
    grid_summary,
    image_axis_scales,
    joint_deviation_table,
    lens_sensitivity,
    nearest_neighbour_distances,
    prior_prediction_summary,
    summary_table,
    table2_joint_summary,
    trial_summary,
    uncertainty_summary,
    work_cell_summary,
    work_cell_table,
)
from gmm_grasp.cell import PIXEL_DIMS, CellSetup
from gmm_grasp.data import JOINT_NAMES, SampleSet, load_table1, load_table2
from gmm_grasp.model.gaussian import condition, fit_mle
from gmm_grasp.perception.calibration import fit_camera, position_error
from gmm_grasp.perception.camera import Camera
from gmm_grasp.robot.kinematics import flange_position

F_PX = 1818.0


@pytest.fixture(scope="module")
def tables():
    return load_table1(), load_table2()


@pytest.fixture(scope="module")
def table1_fit(tables):
    return fit_camera(tables[0], focal_px=F_PX)


def _samples(pixels, joints, delta_d_mm=None):
    n = len(pixels)
    return SampleSet(
        sample=np.arange(1, n + 1), pixels=pixels, joints=joints, delta_d_mm=delta_d_mm, source=None
    )


# ---------------------------------------------------------------------------------- any chapter


def test_summary_table_rounds_every_value_and_keeps_the_keys():
    table = summary_table({"a_mm": 1.23456, "b_px": [1.0001, 2.00049]}, name="fit", decimals=3)
    assert list(table.columns) == ["fit"] and list(table.index) == ["a_mm", "b_px"]
    assert table.loc["a_mm", "fit"] == 1.235
    np.testing.assert_array_equal(table.loc["b_px", "fit"], [1.0, 2.0])


# ----------------------------------------------------------------------------------- chapter 1


def test_nearest_neighbour_distances_of_a_grid_never_count_the_point_itself():
    grid = np.array([(x, y) for x in (0.0, 40.0, 80.0) for y in (0.0, 40.0, 80.0)])
    np.testing.assert_allclose(nearest_neighbour_distances(grid), 40.0)
    # a point at the centre of a cell is 20√2 from the cell's corners, 40 from nothing
    d = nearest_neighbour_distances(np.r_[grid, [[20.0, 20.0]]])
    assert d[-1] == pytest.approx(20 * np.sqrt(2)) and d[0] == pytest.approx(20 * np.sqrt(2))
    assert d[2] == pytest.approx(40.0)  # the corner (0, 80) is far from the added point
    # a duplicate is another point, at distance 0
    np.testing.assert_array_equal(
        nearest_neighbour_distances([[1.0, 2.0], [1.0, 2.0], [5.0, 2.0]]), [0, 0, 4]
    )
    with pytest.raises(ValueError, match="at least two points"):
        nearest_neighbour_distances([[1.0, 2.0]])


def test_flange_summary_of_table1_describes_the_grid(tables):
    s = flange_summary(*tables)
    # Table 1's flanges: one height, an 80 mm square, tool vertical (paper data, by FK)
    assert 150 < s["flange_height_mean_mm"] < 230 and s["flange_height_range_mm"] < 2
    assert s["trained_extent_x_mm"] == pytest.approx(80, abs=1.5)
    assert s["trained_extent_y_mm"] == pytest.approx(80, abs=1.5)
    assert s["tool_tilt_max_deg"] < 1
    assert s["flange_height_new_min_mm"] <= s["flange_height_new_max_mm"]


def test_nearest_neighbour_of_table1_is_half_a_cell_diagonal(tables):
    """A 3 × 3 grid of 40 mm cells plus three cell centres: 11 of the 12 demonstrations have a
    neighbour 20√2 ≈ 28.3 mm away (a centre and its corners), one only at 40 mm (the corner cell
    without a centre), so the median is 28.3 mm. Counting a point's zero distance to itself
    would give 0; taking the grid spacing would give 40."""
    s = flange_summary(tables[0])
    assert s["nearest_neighbour_mm"] == pytest.approx(20 * np.sqrt(2), abs=0.5)
    d = nearest_neighbour_distances(flange_position(tables[0].joints)[:, :2] * 1000)
    assert np.sum(np.abs(d - 20 * np.sqrt(2)) < 0.5) == 11 and np.sum(np.abs(d - 40) < 0.5) == 1


def test_flange_table_lists_each_sample_and_agrees_with_the_summary(tables):
    train, new = tables
    table = flange_table(train)
    assert list(table.index) == list(train.sample) and table.index.name == "sample"
    assert list(table.columns) == ["x (mm)", "y (mm)", "z (mm)", "tool tilt from vertical (deg)"]
    s = flange_summary(train)
    assert np.ptp(table["x (mm)"]) == pytest.approx(s["trained_extent_x_mm"], abs=0.01)
    assert table["z (mm)"].mean() == pytest.approx(s["flange_height_mean_mm"], abs=0.01)
    assert (table["tool tilt from vertical (deg)"] < 1).all()
    assert len(flange_table(new)) == len(new)


def test_image_axis_scales_of_a_synthetic_affine_map():
    xy = np.random.default_rng(0).uniform(-0.05, 0.05, size=(10, 2))
    pixels = np.c_[2.0 * xy[:, 1] * 1000 + 300, 3.0 * xy[:, 0] * 1000 + 200]
    s = image_axis_scales(np.c_[xy, np.zeros(10)], pixels)
    assert s["scale_pixel_x_px_per_mm"] == pytest.approx(2.0)
    assert s["scale_pixel_y_px_per_mm"] == pytest.approx(3.0)


def _pixel_scale(camera, centre, step_m, direction):
    """px per mm between two points ``step_m`` apart along ``direction`` around ``centre``."""
    d = np.asarray(direction, float) * step_m / 2
    a, b = camera.project(np.array([centre - d, centre + d]))
    return np.linalg.norm(b - a) / (step_m * 1000)


def test_image_scale_is_what_a_straight_down_camera_measures(tables):
    # a camera 600 mm straight above the demonstrations: 10 mm on the table is 10 · f / 600 px
    centre = flange_position(tables[0].joints).mean(axis=0)
    true = Camera.looking_at(centre + [0, 0, 0.6], centre, [1.0, 0.0, 0.0], focal_px=F_PX)
    synthetic = _samples(true.project(flange_position(tables[0].joints)), tables[0].joints)
    fit = fit_camera(synthetic, focal_px=F_PX)
    s = camera_summary(fit)
    on_plane = np.r_[centre[:2], fit.plane_z]
    for direction in ([1, 0, 0], [0, 1, 0], [np.sqrt(0.5), np.sqrt(0.5), 0]):
        measured = _pixel_scale(fit.camera, on_plane, 0.010, direction)
        assert s["image_scale_px_per_mm"] == pytest.approx(measured, rel=2e-3)
    assert s["camera_tilt_deg"] == pytest.approx(0, abs=1e-3)
    assert s["camera_height_above_plane_mm"] == pytest.approx(600, abs=0.5)


def test_image_scale_of_table1_lies_between_the_scales_measured_along_the_table_axes(table1_fit):
    s = camera_summary(table1_fit)
    centre = np.r_[table1_fit.points[:, :2].mean(axis=0), table1_fit.plane_z]
    along = [_pixel_scale(table1_fit.camera, centre, 0.010, d) for d in ([1, 0, 0], [0, 1, 0])]
    # the tilted view of a corner of the image stretches one table axis more than the other
    assert min(along) < s["image_scale_px_per_mm"] < max(along)
    assert s["image_scale_px_per_mm"] == pytest.approx(np.sqrt(along[0] * along[1]), rel=0.01)
    assert 2.5 < s["image_scale_px_per_mm"] < 2.8  # the paper's set-up, as chapter 1 reports it


def test_camera_summary_reports_the_fit(table1_fit):
    s = camera_summary(table1_fit)
    assert s["camera_rms_px"] == table1_fit.rms_px and s["camera_focal_px"] == F_PX
    assert s["camera_max_px"] >= s["camera_rms_px"] and s["camera_max_mm"] >= s["camera_rms_mm"]
    np.testing.assert_allclose(s["camera_position_mm"], table1_fit.camera.position * 1000)


def test_delta_d_comparison_counts():
    s = delta_d_comparison([5.5, 12.0, 9.0], [5.0, 3.0, 9.9], acceptance_mm=10.0)
    assert s["table2_n_within_acceptance"] == 2 and s["table2_n_agree_1mm"] == 2
    assert s["table2_check_mean_mm"] == pytest.approx(26.5 / 3) and s["table2_paper_delta_d_max_mm"] == 9.9
    assert s["table2_diff_steps"] == [0, 1, 0] and s["table2_diff_off_step_max_mm"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="equal 1-D shapes"):
        delta_d_comparison([1.0], [1.0, 2.0], acceptance_mm=10.0)


def test_delta_d_table_shows_printed_recomputed_and_their_difference(tables):
    new = tables[1]
    recomputed = new.delta_d_mm + np.arange(len(new))
    table = delta_d_table(new, recomputed)
    assert list(table.index) == list(new.sample)
    np.testing.assert_allclose(table["recomputed − printed (mm)"], np.arange(len(new)), atol=0.006)
    np.testing.assert_allclose(table["pixel x"], new.pixels[:, 0].round(2))
    with pytest.raises(ValueError, match="printed Δd"):
        delta_d_table(tables[0], np.zeros(len(tables[0])))  # Table 1 has no Δd column
    with pytest.raises(ValueError, match="one recomputed"):
        delta_d_table(new, recomputed[:-1])


def test_joint_deviation_table_is_prediction_minus_record(tables):
    new = tables[1]
    shift = np.linspace(-0.01, 0.01, 6)
    table = joint_deviation_table(new.joints + shift, new, column_format="{} (rad)", index_name="Table 2")
    assert list(table.columns) == [f"{j} (rad)" for j in JOINT_NAMES] and table.index.name == "Table 2"
    np.testing.assert_allclose(table.to_numpy(), np.broadcast_to(shift, (len(new), 6)), atol=1e-12)


def test_prior_prediction_summary_of_table2(tables, table1_fit):
    train, new = tables
    # the printed joints themselves: no deviation, and Δd as chapter 1 recomputes it
    s = prior_prediction_summary(new.joints, new, table1_fit)
    assert s["table2_vs_prior_prediction_max_rad"] == 0
    recomputed = position_error(table1_fit.camera, new.pixels, new.joints, table1_fit.plane_z)
    assert s["table2_prior_prediction_check_mean_mm"] == pytest.approx(recomputed.mean())
    # the original model's predictions are Table 2's joints, to a few units of the last decimal
    mean, cov = fit_mle(train.X)
    predicted, _ = condition(mean, cov, PIXEL_DIMS, new.pixels)
    s = prior_prediction_summary(predicted, new, table1_fit)
    assert 0 < s["table2_vs_prior_prediction_max_rad"] < 0.003
    assert s["table2_prior_prediction_check_mean_mm"] > 10  # ... which miss their targets


def test_lens_sensitivity_moves_the_camera_not_the_table_map(tables):
    rows = lens_sensitivity(*tables, [6.0, 12.0], CellSetup())
    heights = [r["camera height above plane (mm)"] for r in rows]
    assert heights[1] > 1.6 * heights[0]  # a longer lens sits further away
    dd = [r["mean Table 2 Δd recomputed (mm)"] for r in rows]
    assert abs(dd[1] - dd[0]) < 1.0


# ----------------------------------------------------------------------------------- chapter 3


def test_table2_joint_summary_of_a_known_deviation():
    printed = np.zeros((3, 6))
    predicted = printed.copy()
    predicted[:, 0] = [0.001, 0.002, 0.001]  # base: systematic, positive
    predicted[:, 2] = [-0.004, 0.0003, -0.001]  # elbow: the worst cell, mixed signs
    predicted[:, 4] = [0.0004, 0.0002, 0.0001]  # wrist 2: within rounding, positive
    s = table2_joint_summary(predicted, printed)
    assert s["table2_max_abs_deviation_rad"] == pytest.approx(0.004)
    assert s["table2_rms_deviation_rad"] == pytest.approx(np.sqrt(np.mean(predicted**2)))
    assert s["table2_cells"] == 18
    # 9 exact zeros, three wrist-2 cells and the elbow's 0.0003 are within 0.0005 rad
    assert s["table2_cells_within_rounding"] == 13
    assert s["table2_worst_joint"] == "elbow" and s["table2_worst_joint_rad"] == pytest.approx(0.004)
    # base and wrist 2 keep their sign; the zero columns (shoulder, wrist 1, wrist 3) do too
    assert s["table2_joints_same_sign"] == 5
    with pytest.raises(ValueError, match="joint arrays"):
        table2_joint_summary(np.zeros((3, 5)), np.zeros((3, 5)))


def test_table2_joint_summary_of_the_original_model(tables):
    train, new = tables
    mean, cov = fit_mle(train.X)
    predicted, _ = condition(mean, cov, PIXEL_DIMS, new.pixels)
    s = table2_joint_summary(predicted, new.joints)
    assert s["table2_max_abs_deviation_rad"] < 0.003 and s["table2_cells"] == 36
    assert s["table2_worst_joint"] in JOINT_NAMES


def test_area_success_summary_splits_by_area():
    success = [True, True, False, False, True]
    inside = [True, True, False, False, False]
    s = area_success_summary(success, inside)
    assert s["test_success_rate_pct"] == pytest.approx(60)
    assert (s["test_n_inside"], s["test_n_outside"]) == (2, 3)
    assert s["test_success_inside_pct"] == 100 and s["test_success_outside_pct"] == pytest.approx(100 / 3)
    all_inside = area_success_summary([True, False], [True, True])
    assert all_inside["test_success_inside_pct"] == 50 and all_inside["test_success_outside_pct"] == 0.0
    with pytest.raises(ValueError, match="equal, non-empty"):
        area_success_summary([True], [True, False])


def test_grid_summary_reads_reach_and_first_failure():
    dist = np.array([0.0, 0.0, 10.0, 20.0, 30.0, 40.0])
    dd = np.array([1.0, 2.0, 5.0, 12.0, 8.0, 20.0])
    s = grid_summary(dd, dist, acceptance_mm=10.0)
    assert s == {
        "grid_max_dd_inside_mm": 2.0,
        "grid_reach_px": 30.0,  # succeeds again after a failure at 20 px
        "grid_first_fail_px": 20.0,
        "grid_max_dd_mm": 20.0,
    }
    assert grid_summary(dd, dist, acceptance_mm=100.0)["grid_first_fail_px"] == 40.0  # nothing fails
    assert grid_summary(dd, dist, acceptance_mm=0.5)["grid_reach_px"] == 0.0  # nothing succeeds
    with pytest.raises(ValueError, match="inside the trained area"):
        grid_summary(dd, dist + 1, acceptance_mm=10.0)
    with pytest.raises(ValueError, match="one shape"):
        grid_summary(dd, dist[:-1], acceptance_mm=10.0)


def test_uncertainty_summary_compares_error_and_std():
    dist = np.array([[0.0, 0.0], [50.0, 100.0]])
    dd = np.array([[1.0, 2.0], [10.0, 40.0]])
    std18 = np.full((2, 2), 3.0)
    stdb = np.array([[2.0, 4.0], [5.0, 8.0]])
    s = uncertainty_summary(dd, dist, std18, stdb)
    assert s == {
        "std_eq18_median_mm": 3.0,
        "std_bayes_inside_mm": 3.0,
        "std_bayes_max_mm": 8.0,
        "dd_over_std_bayes_max": 5.0,
    }
    with pytest.raises(ValueError, match="one shape"):
        uncertainty_summary(dd, dist, std18[0], stdb)


# ----------------------------------------------------------------------------------- chapter 5


def test_detection_positions_span_the_area_with_seeded_yaws():
    xy, yaw = detection_positions(4, seed=0)
    x_min, x_max, y_min, y_max = DETECTION_AREA_XY
    assert xy.shape == (16, 2) and yaw.shape == (16,)
    np.testing.assert_allclose(xy[0], [x_min, y_min])
    np.testing.assert_allclose(xy[3], [x_min, y_max])  # y varies fastest
    np.testing.assert_allclose(xy[-1], [x_max, y_max])
    assert len({tuple(p) for p in xy.round(9)}) == 16
    assert np.all(np.abs(yaw) <= DETECTION_MAX_YAW)
    np.testing.assert_array_equal(detection_positions(4, seed=0)[1], yaw)
    assert not np.allclose(detection_positions(4, seed=1)[1], yaw)
    np.testing.assert_allclose(detection_positions(1, seed=0)[0], [[x_min, y_min]])
    with pytest.raises(ValueError, match="positive integer"):
        detection_positions(0, seed=0)


def test_detection_area_covers_the_trained_and_the_new_area(tables):
    x_min, x_max, y_min, y_max = DETECTION_AREA_XY
    xy = flange_position(np.r_[tables[0].joints, tables[1].joints])[:, :2]
    outside_x = np.maximum(np.maximum(x_min - xy[:, 0], xy[:, 0] - x_max), 0)
    outside_y = np.maximum(np.maximum(y_min - xy[:, 1], xy[:, 1] - y_max), 0)
    assert np.all(np.hypot(outside_x, outside_y) < 0.005)  # every tool point within 5 mm of it


@pytest.fixture(scope="module")
def layouts(tables):
    from gmm_grasp.sim.layout import Layout

    cell = CellSetup.from_parameters(block_edge_mm=40.0, block_friction=0.5, acceptance_mm=7.0)
    return (
        Layout.from_demonstrations(tables[0], cell),
        Layout.from_demonstrations(tables[0], CellSetup.from_parameters(focal_length_mm=12.0)),
    )


def test_work_cell_summary_reports_the_cell_it_was_built_from(tables, layouts):
    train = tables[0]
    big_block, long_lens = layouts
    s = work_cell_summary(big_block)
    assert s["block_edge_mm"] == pytest.approx(40.0) and s["block_friction"] == 0.5
    assert s["acceptance_mm"] == 7.0 and s["focal_length_mm"] == 8.0
    assert s["camera_focal_px"] == pytest.approx(8e-3 / 4.4e-6)
    # the grasp point is the block's centre: flange height minus half an edge
    flange_z_mm = flange_position(train.joints)[:, 2].mean() * 1000
    assert s["tcp_offset_mm"] == pytest.approx(flange_z_mm - 20.0)
    assert s["camera_calibration_rms_px"] < 1.5  # one rigid camera explains Table 1
    assert s["finger_open_span_mm"] > s["block_edge_mm"] > s["finger_closed_span_mm"]
    t = work_cell_summary(long_lens)
    assert t["focal_length_mm"] == 12.0 and t["camera_focal_px"] == pytest.approx(12e-3 / 4.4e-6)
    assert t["camera_height_mm"] > 1.3 * s["camera_height_mm"]  # a longer lens hangs higher


def test_work_cell_table_shows_the_summary_numbers(tables, layouts):
    s = work_cell_summary(layouts[0])
    table = work_cell_table(s, table_top_mm=0.0)["value"]
    assert table["block edge (mm)"] == s["block_edge_mm"]
    assert table["flange → TCP, gripper length (mm)"] == round(s["tcp_offset_mm"], 1)
    assert table["camera height above the table (mm)"] == round(s["camera_height_mm"], 1)
    assert table["camera calibration RMS residual (px)"] == round(s["camera_calibration_rms_px"], 2)
    assert table["finger span open / closed (mm)"] == (
        f"{s['finger_open_span_mm']:.0f} / {s['finger_closed_span_mm']:.0f}"
    )
    assert table["table top, UR base frame z (mm)"] == 0.0


def test_detection_summary_and_table():
    errors = {"error_px": np.array([0.1, 0.5, 0.3]), "error_mm": np.array([0.05, 0.2, 0.1])}
    s = detection_summary(errors, camera_noise=5)
    assert s == {
        "detection_max_px": 0.5,
        "detection_mean_px": pytest.approx(0.3),
        "detection_max_mm": 0.2,
        "detection_n": 3,
        "camera_noise": 5.0,
    }
    table = detection_table(np.array([[0.3, -0.1], [0.32, -0.1], [0.34, 0.0]]), errors)
    assert list(table.index) == ["mean", "max"]
    assert table.loc["max", "detected − projected (px)"] == 0.5
    assert table.loc["max", "block x (mm)"] == pytest.approx(340.0)
    with pytest.raises(ValueError, match="one pixel and one table error"):
        detection_summary({"error_px": np.array([]), "error_mm": np.array([])}, camera_noise=0)


def test_demonstration_summary_and_table(tables):
    train = tables[0]
    n = len(train)
    demo = {"success": np.ones(n, bool), "pixel_error": np.linspace(0, 1.2, n)}
    moved = {"success": np.r_[True, np.zeros(n - 1, bool)], "reason": np.array([None] + ["missed"] * (n - 1))}
    s = demonstration_summary(demo, moved)
    assert s == {"demos_success": n, "demos_moved_success": 1, "demos_pixel_error_max_px": 1.2}
    table = demonstration_table(train, demo, moved, offset_mm=30.0)
    assert table.index.name == "demonstration" and list(table.index) == list(train.sample)
    assert list(table.columns) == [
        "grasped",
        "observed pixel − Table 1 (px)",
        "block moved 30 mm: grasped",
        "reason",
    ]
    assert table["block moved 30 mm: grasped"].sum() == 1 and table["reason"].iloc[-1] == "missed"


def test_trial_summary_reads_the_recorded_trial():
    from gmm_grasp.sim import world
    from gmm_grasp.sim.trial import Trajectory, TrialResult

    t = np.linspace(0, 1.7, 5)
    traj = Trajectory(t, np.zeros((5, 6)), np.zeros((5, 3)), np.zeros((5, 7)), {"close": (0.5, 0.8)})
    trial = TrialResult(True, 0.0, np.zeros(2), (np.zeros(3), np.zeros(4)), None, traj, 1.7, 80.1)
    s = trial_summary(trial)
    assert s["trial_sim_time_s"] == 1.7 and s["trial_lift_mm"] == 80.1
    assert s["pregrasp_height_mm"] == pytest.approx(world.PREGRASP_HEIGHT * 1000)
    assert s["lift_height_mm"] == pytest.approx(world.LIFT_HEIGHT * 1000)
    assert s["hold_time_s"] == world.HOLD_TIME
    unrecorded = TrialResult(True, 0.0, np.zeros(2), (np.zeros(3), np.zeros(4)), None)
    with pytest.raises(ValueError, match="record=True"):
        trial_summary(unrecorded)


@pytest.mark.parametrize(
    "offsets, rates, full_up_to, zero_from",
    [
        ([0, 5, 10, 15, 20], [1, 1, 1, 0.5, 0], 10, 20),  # a clean fall-off
        ([20, 0, 15, 5, 10], [0, 1, 0.5, 1, 1], 10, 20),  # the same, unsorted
        ([0, 5, 10, 15, 20, 25], [1, 0.9, 1, 0, 0.2, 0], 0, 25),  # full again after a dip; zero again
        ([0, 5, 10], [0.9, 0.5, 0.1], 0, 10),  # never full, never zero: the limits say so
        ([0, 5, 10], [1, 1, 1], 10, 10),  # always caught within the offsets tried
        ([0, 5, 10], [0, 0, 0], 0, 0),  # never caught
    ],
)
def test_capture_summary_reads_the_curve(offsets, rates, full_up_to, zero_from):
    s = capture_summary(offsets, rates, rates)
    assert s["capture_full_up_to_mm"] == full_up_to and s["capture_zero_from_mm"] == zero_from
    assert s["capture_kinematic_max_gap"] == 0.0


def test_capture_summary_measures_the_executors_gap():
    s = capture_summary([0, 10, 20], [1.0, 0.75, 0.0], [1.0, 0.5, 0.25])
    assert s["capture_kinematic_max_gap"] == pytest.approx(0.25)
    with pytest.raises(ValueError, match="equal, non-empty 1-D"):
        capture_summary([0, 10], [1.0], [1.0])


def test_executor_comparison_summary():
    cmp = {"physical": np.array([True, False, True, True]), "agreement": 0.75}
    s = executor_comparison_summary(cmp)
    assert s == {"compare_n": 4, "compare_agreement_pct": 75.0, "compare_physical_success_pct": 75.0}
    assert isinstance(s["compare_n"], int)


def test_every_summary_is_json_ready(tables, table1_fit):
    """What a chapter records must be plain numbers, lists or strings (Results refuses NaN)."""
    from bookbuild.results import to_plain

    summaries = [
        camera_summary(table1_fit),
        flange_summary(*tables),
        image_axis_scales(table1_fit.points, table1_fit.pixels),
    ]
    for s in summaries:
        assert to_plain(s) == s
        assert all(isinstance(v, (float, int, str, list)) for v in s.values())
    assert isinstance(pd.DataFrame(lens_sensitivity(*tables, [8.0], CellSetup())), pd.DataFrame)
