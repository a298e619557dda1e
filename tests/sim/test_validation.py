"""Tests for gmm_grasp.sim.validation: the platform checks shown in chapter 5."""

import numpy as np
import pytest

from gmm_grasp.data import load_table1
from gmm_grasp.sim import GraspWorld
from gmm_grasp.sim.validation import demonstration_trials, detection_errors


@pytest.fixture(scope="module")
def world():
    with GraspWorld() as w:
        yield w


def test_demonstration_trials_grasp_in_place_and_miss_when_moved(world):
    demos = load_table1()
    subset = type(demos)(
        sample=demos.sample[:3],
        pixels=demos.pixels[:3],
        joints=demos.joints[:3],
        delta_d_mm=None,
        source=None,
    )
    ok = demonstration_trials(world, subset)
    assert ok["success"].all() and (ok["pixel_error"] < 3).all()
    np.testing.assert_allclose(ok["delta_d_mm"], 0.0, atol=0.02)  # the reached TCP
    moved = demonstration_trials(world, subset, offset_mm=(30.0, 0.0))
    assert not moved["success"].any()
    np.testing.assert_allclose(moved["delta_d_mm"], 30.0, atol=1.5)  # where the arm stopped


def test_detection_errors_are_subpixel_and_noise_is_applied(world):
    xy = np.array([[0.30, -0.10], [0.34, 0.0]])
    clean = detection_errors(world, xy)
    assert clean["error_px"].max() < 1.0 and clean["error_mm"].max() < 0.5
    noisy = detection_errors(world, xy, noise_sigma=30.0, rng=np.random.default_rng(1))
    assert not np.allclose(noisy["detected"], clean["detected"])  # the noise reached the detector
    np.testing.assert_allclose(noisy["expected"], clean["expected"])


def test_detection_is_measured_against_the_world_camera(world):
    """A world rendering through another camera (a perturbed cell's true camera) is measured
    against that camera's projection."""
    from gmm_grasp.sim.perturbation import CellErrors

    moved = CellErrors(np.zeros(6), np.array([0.003, 0.002, -0.002]), np.radians([0.2, 0.1, -0.3]))
    with GraspWorld(layout=world.layout, camera=moved.true_camera(world.layout.camera)) as other:
        out = detection_errors(other, [[0.32, -0.08]])
    assert out["error_px"].max() < 1.0
    np.testing.assert_allclose(
        out["expected"], other.camera.project([[0.32, -0.08, world.layout.block_top_z]])
    )
