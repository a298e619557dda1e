"""Tests for gmm_grasp.book.reports: the numbers the chapters quote."""

import numpy as np
import pytest

from gmm_grasp.book.reports import (
    camera_summary,
    delta_d_comparison,
    flange_summary,
    image_axis_scales,
    lens_sensitivity,
)
from gmm_grasp.cell import CellSetup
from gmm_grasp.data import load_table1, load_table2
from gmm_grasp.perception.calibration import fit_camera

F_PX = 1818.0


def test_flange_summary_of_table1_describes_the_grid():

    s = flange_summary(load_table1(), load_table2())
    # Table 1's flanges: one height, an 80 mm square, tool vertical (paper data, by FK)
    assert 150 < s["flange_height_mean_mm"] < 230 and s["flange_height_range_mm"] < 2
    assert s["trained_extent_x_mm"] == pytest.approx(80, abs=1.5)
    assert s["trained_extent_y_mm"] == pytest.approx(80, abs=1.5)
    assert s["tool_tilt_max_deg"] < 1
    assert s["flange_height_new_min_mm"] <= s["flange_height_new_max_mm"]


def test_image_axis_scales_of_a_synthetic_affine_map():

    xy = np.random.default_rng(0).uniform(-0.05, 0.05, size=(10, 2))
    pixels = np.c_[2.0 * xy[:, 1] * 1000 + 300, 3.0 * xy[:, 0] * 1000 + 200]
    sx, sy = image_axis_scales(np.c_[xy, np.zeros(10)], pixels)
    assert sx == pytest.approx(2.0) and sy == pytest.approx(3.0)


def test_camera_summary_matches_its_parts():
    fit = fit_camera(load_table1(), focal_px=F_PX)
    s = camera_summary(fit)
    assert s["camera_rms_px"] == fit.rms_px and s["camera_focal_px"] == F_PX
    assert s["camera_max_px"] >= s["camera_rms_px"] and s["camera_max_mm"] >= s["camera_rms_mm"]
    # image scale = f / depth is what the table plane sees: ~2.6-2.7 px/mm in the paper's set-up
    assert s["image_scale_px_per_mm"] == pytest.approx(
        F_PX / (fit.camera.to_camera(fit.points)[:, 2].mean() * 1000)
    )


def test_delta_d_comparison_counts():

    s = delta_d_comparison([5.5, 12.0, 9.0], [5.0, 3.0, 9.9], acceptance_mm=10.0)
    assert s["table2_n_within_acceptance"] == 2 and s["table2_n_agree_1mm"] == 2
    assert s["table2_check_mean_mm"] == pytest.approx(26.5 / 3) and s["table2_paper_delta_d_max_mm"] == 9.9
    assert s["table2_diff_steps"] == [0, 1, 0] and s["table2_diff_off_step_max_mm"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="equal 1-D shapes"):
        delta_d_comparison([1.0], [1.0, 2.0], acceptance_mm=10.0)


def test_lens_sensitivity_moves_the_camera_not_the_table_map():

    rows = lens_sensitivity(load_table1(), load_table2(), [6.0, 12.0], CellSetup())
    heights = [r["camera height above plane (mm)"] for r in rows]
    assert heights[1] > 1.6 * heights[0]  # a longer lens sits further away
    dd = [r["mean Table 2 Δd recomputed (mm)"] for r in rows]
    assert abs(dd[1] - dd[0]) < 1.0
