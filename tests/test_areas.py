"""Tests for gmm_grasp.areas: containment, distance and sampling against closed forms."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gmm_grasp.areas import ConvexArea, pixel_grid
from gmm_grasp.data import load_table1


def test_rectangle_contains_and_distance():
    r = ConvexArea.rectangle(0, 10, 0, 5)
    pts = np.array([[5, 2], [0, 0], [13, 2], [13, 9], [-1, 2.5]])
    np.testing.assert_array_equal(r.contains(pts), [True, True, False, False, False])
    np.testing.assert_allclose(r.distance(pts), [0, 0, 3, 5, 1])
    assert r.area == 50


def test_vertex_order_does_not_matter():
    cw = ConvexArea(np.array([[0, 0], [0, 1], [1, 1], [1, 0]], float))
    assert cw.contains([0.5, 0.5]) and cw.distance([2.0, 0.5]) == pytest.approx(1.0)


@settings(max_examples=50, deadline=None)
@given(st.floats(-50, 50), st.floats(-50, 50))
def test_distance_to_a_disc_like_hull_approximates_circle(x, y):
    angles = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    hull = ConvexArea.hull(np.c_[np.cos(angles), np.sin(angles)] * 10)
    r = np.hypot(x, y)
    assert hull.distance([x, y]) == pytest.approx(max(r - 10, 0), abs=2e-3)


def test_hull_of_table1_holds_every_demonstration():
    px = load_table1().pixels
    hull = ConvexArea.hull(px)
    assert hull.contains(px).all()
    assert hull.distance([[560.0, 88.0]]) == pytest.approx(560 - 455, abs=2)  # Table 2 sample 1


def test_sample_is_uniform_inside():
    area = ConvexArea(np.array([[0, 0], [4, 0], [0, 4]], float))
    pts = area.sample(20000, np.random.default_rng(0))
    assert pts.shape == (20000, 2) and area.contains(pts).all()
    # centroid of a uniform triangle is the mean of its vertices
    np.testing.assert_allclose(pts.mean(axis=0), [4 / 3, 4 / 3], atol=0.03)


def test_bad_areas_are_refused():
    with pytest.raises(ValueError, match="no area"):
        ConvexArea(np.array([[0, 0], [1, 1], [2, 2]], float))
    with pytest.raises(ValueError, match="empty rectangle"):
        ConvexArea.rectangle(1, 0, 0, 1)


def test_pixel_grid_includes_ends():
    xx, yy = pixel_grid(0, 100, 0, 50, 25)
    assert xx.shape == (3, 5) and xx.max() == 100 and yy.max() == 50
