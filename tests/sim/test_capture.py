"""Tests for gmm_grasp.sim.capture: physical measurements of the gripper's tolerances."""

from __future__ import annotations

import numpy as np
import pytest

from gmm_grasp.sim import executor as K
from gmm_grasp.sim.capture import measure_capture_curve, measure_capture_radius
from gmm_grasp.sim.world import GraspWorld


@pytest.fixture(scope="module")
def world():
    with GraspWorld() as w:
        yield w


def test_capture_curve_is_measured_from_physical_trials(world):
    out = measure_capture_curve(world, [0.0, 6.0, 30.0], [0.0, 90.0, 270.0])
    assert out["success"].shape == (3, 3)
    np.testing.assert_allclose(out["success_rate"], [1.0, 1.0, 0.0])
    assert set(out["reasons"][2]) <= {"collision", "missed"}


def test_default_capture_table_matches_a_fresh_measurement(world):
    dirs = np.array([0.0, 120.0, 240.0])
    fresh = measure_capture_radius(world, dirs, tol_mm=0.5)
    np.testing.assert_allclose(
        fresh, np.interp(dirs, K.DEFAULT_CAPTURE_DIRECTIONS_DEG, K.DEFAULT_CAPTURE_RADIUS_MM), atol=1.0
    )
