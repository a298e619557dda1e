"""Tests for gmm_grasp.workspace: camera fit to demonstrations and the Δd of eq. 22."""

import numpy as np
import pytest

from gmm_grasp.camera import Camera
from gmm_grasp.data import SampleSet, load_table1
from gmm_grasp.kinematics import flange_position
from gmm_grasp.workspace import fit_camera, position_error

F_PX = 1818.0


def _synthetic_samples(camera, joints):
    pixels = camera.project(flange_position(joints))
    return SampleSet(sample=np.arange(1, len(joints) + 1), pixels=pixels, joints=joints, delta_d_mm=None, source=None)


@pytest.fixture(scope="module")
def true_camera():
    return Camera.looking_at([0.45, -0.05, 0.9], [0.33, -0.11, 0.19], [1.0, 0.0, 0.0], focal_px=F_PX)


def test_fit_recovers_a_camera_that_generated_table1_like_data(true_camera):
    joints = load_table1().joints
    fit = fit_camera(_synthetic_samples(true_camera, joints), focal_px=F_PX)
    assert fit.rms_px < 1e-6 and fit.rms_mm < 1e-6
    np.testing.assert_allclose(fit.camera.position, true_camera.position, atol=1e-6)
    assert fit.plane_z == pytest.approx(flange_position(joints)[:, 2].mean())


def test_position_error_is_zero_for_the_demonstrations_themselves(true_camera):
    joints = load_table1().joints
    pixels = true_camera.project(flange_position(joints))
    z = flange_position(joints)[:, 2]
    np.testing.assert_allclose(position_error(true_camera, pixels, joints, z), 0, atol=1e-9)


def test_position_error_measures_a_known_offset(true_camera):
    joints = load_table1().joints[:3]
    xyz = flange_position(joints)
    z = xyz[:, 2].mean()
    shifted = xyz.copy()
    shifted[:, 2] = z
    shifted[:, 0] += 0.006  # move the target 6 mm along x, 8 mm along y on the plane
    shifted[:, 1] -= 0.008
    pixels = true_camera.project(shifted)
    dd = position_error(true_camera, pixels, joints, z)
    np.testing.assert_allclose(dd, 10.0, atol=1e-6)


def test_real_table1_is_explained_to_about_a_pixel():
    fit = fit_camera(load_table1(), focal_px=F_PX)
    # one rigid camera + the standard UR3 explains the hand-recorded demonstrations
    assert fit.rms_px < 1.5 and fit.rms_mm < 0.6
    assert np.degrees(fit.camera.tilt) < 20  # looking down at the table, not a mirror solution


def test_flange_summary_of_table1_describes_the_grid():
    from gmm_grasp.data import load_table2
    from gmm_grasp.workspace import flange_summary

    s = flange_summary(load_table1(), load_table2())
    # Table 1's flanges: one height, an 80 mm square, tool vertical (paper data, by FK)
    assert 150 < s["flange_height_mean_mm"] < 230 and s["flange_height_range_mm"] < 2
    assert s["trained_extent_x_mm"] == pytest.approx(80, abs=1.5)
    assert s["trained_extent_y_mm"] == pytest.approx(80, abs=1.5)
    assert s["tool_tilt_max_deg"] < 1
    assert s["flange_height_new_min_mm"] <= s["flange_height_new_max_mm"]


def test_image_axis_scales_of_a_synthetic_affine_map():
    from gmm_grasp.workspace import image_axis_scales

    xy = np.random.default_rng(0).uniform(-0.05, 0.05, size=(10, 2))
    pixels = np.c_[2.0 * xy[:, 1] * 1000 + 300, 3.0 * xy[:, 0] * 1000 + 200]
    sx, sy = image_axis_scales(np.c_[xy, np.zeros(10)], pixels)
    assert sx == pytest.approx(2.0) and sy == pytest.approx(3.0)


def test_camera_fit_summary_matches_its_parts(true_camera):
    fit = fit_camera(load_table1(), focal_px=F_PX)
    s = fit.summary()
    assert s["camera_rms_px"] == fit.rms_px and s["camera_focal_px"] == F_PX
    assert s["camera_max_px"] >= s["camera_rms_px"] and s["camera_max_mm"] >= s["camera_rms_mm"]
    # image scale = f / depth is what the table plane sees: ~2.6-2.7 px/mm in the paper's set-up
    assert s["image_scale_px_per_mm"] == pytest.approx(F_PX / (fit.camera.to_camera(fit.points)[:, 2].mean() * 1000))


def test_delta_d_comparison_counts():
    from gmm_grasp.workspace import delta_d_comparison

    s = delta_d_comparison([5.5, 12.0, 9.0], [5.0, 3.0, 9.9], acceptance_mm=10.0)
    assert s["table2_n_within_acceptance"] == 2 and s["table2_n_agree_1mm"] == 2
    assert s["table2_check_mean_mm"] == pytest.approx(26.5 / 3) and s["table2_paper_delta_d_max_mm"] == 9.9
    assert s["table2_diff_steps"] == [0, 1, 0] and s["table2_diff_off_step_max_mm"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="equal 1-D shapes"):
        delta_d_comparison([1.0], [1.0, 2.0], acceptance_mm=10.0)


def test_lens_sensitivity_moves_the_camera_not_the_table_map():
    from gmm_grasp.data import load_table2
    from gmm_grasp.workspace import lens_sensitivity

    rows = lens_sensitivity(load_table1(), load_table2(), [6.0, 12.0], 4.4e-6)
    heights = [r["camera height above plane (mm)"] for r in rows]
    assert heights[1] > 1.6 * heights[0]  # a longer lens sits further away
    dd = [r["mean Table 2 Δd recomputed (mm)"] for r in rows]
    assert abs(dd[1] - dd[0]) < 1.0


def test_positional_std_matches_monte_carlo():
    from gmm_grasp.workspace import positional_std_mm

    q = load_table1().joints[4]
    cov = np.diag([1e-6, 4e-6, 4e-6, 1e-6, 1e-6, 1e-6])
    rng = np.random.default_rng(0)
    draws = rng.multivariate_normal(q, cov, size=20000)
    dxy = flange_position(draws)[:, :2] - flange_position(q)[:2]
    mc = np.sqrt(np.mean(np.sum(dxy**2, axis=1))) * 1000
    assert positional_std_mm(q, cov) == pytest.approx(mc, rel=0.03)
    # vectorised over leading shapes
    assert positional_std_mm(np.stack([q, q]), np.stack([cov, 4 * cov])) == pytest.approx(
        [mc, 2 * mc], rel=0.03)
