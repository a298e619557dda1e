"""Tests for gmm_grasp.perception.calibration: camera fit to demonstrations and the Δd of eq. 22."""

import numpy as np
import pytest

from gmm_grasp.data import SampleSet, load_table1
from gmm_grasp.perception.calibration import fit_camera, position_error
from gmm_grasp.perception.camera import Camera
from gmm_grasp.robot.kinematics import flange_position

F_PX = 1818.0


def _synthetic_samples(camera, joints):
    pixels = camera.project(flange_position(joints))
    return SampleSet(
        sample=np.arange(1, len(joints) + 1), pixels=pixels, joints=joints, delta_d_mm=None, source=None
    )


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
