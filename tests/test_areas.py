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


# ----------------------------------------------------------------- overlap, centroid, bounds


def test_overlap_area_of_rectangles_against_closed_forms():
    a = ConvexArea.rectangle(0, 10, 0, 5)
    assert a.overlap_area(ConvexArea.rectangle(5, 15, 2, 4)) == pytest.approx(10.0)
    assert a.overlap_area(ConvexArea.rectangle(2, 3, 1, 2)) == pytest.approx(1.0)  # contained
    assert a.overlap_area(ConvexArea.rectangle(-5, 20, -5, 20)) == pytest.approx(50.0)  # containing
    assert a.overlap_area(ConvexArea.rectangle(10, 12, 0, 5)) == 0.0  # sharing an edge
    assert a.overlap_area(ConvexArea.rectangle(10, 12, 5, 7)) == 0.0  # sharing a vertex
    assert a.overlap_area(ConvexArea.rectangle(20, 30, 0, 5)) == 0.0  # disjoint
    assert a.overlaps(ConvexArea.rectangle(5, 15, 2, 4))
    assert not a.overlaps(ConvexArea.rectangle(10, 12, 0, 5))
    tri = ConvexArea(np.array([[0, 0], [10, 0], [0, 10]], float))
    assert tri.overlap_area(ConvexArea.rectangle(0, 5, 0, 5)) == pytest.approx(25.0)
    assert tri.overlap_area(ConvexArea.rectangle(5, 10, 5, 10)) == 0.0  # touches at (5, 5)


@settings(max_examples=50, deadline=None)
@given(
    st.floats(-20, 20),
    st.floats(-20, 20),
    st.floats(1, 30),
    st.floats(1, 30),
)
def test_overlap_area_is_symmetric_and_bounded(x, y, w, h):
    a = ConvexArea.hull(np.c_[np.cos(np.linspace(0, 6, 9)), np.sin(np.linspace(0, 6, 9))] * 10)
    b = ConvexArea.rectangle(x, x + w, y, y + h)
    ab, ba = a.overlap_area(b), b.overlap_area(a)
    assert ab == pytest.approx(ba, abs=1e-9)
    assert 0.0 <= ab <= min(a.area, b.area) + 1e-9
    # Monte Carlo check of the area
    pts = b.sample(4000, np.random.default_rng(0))
    assert ab == pytest.approx(b.area * a.contains(pts).mean(), abs=0.05 * b.area + 1e-6)


def test_default_new_area_touches_but_does_not_overlap_the_trained_area():
    from gmm_grasp.cell import NEW_AREA_PX

    trained = ConvexArea.hull(load_table1().pixels)
    new = ConvexArea.from_bounds(NEW_AREA_PX)
    assert new.overlap_area(trained) == 0.0 and not new.overlaps(trained)
    assert new.distance(trained.vertices).min() == 0.0  # adjacent
    shifted = ConvexArea.from_bounds((400.0, 725.0, 87.0, 297.0))
    assert shifted.overlaps(trained)


def test_centroid_bounds_and_image():
    tri = ConvexArea(np.array([[0, 0], [6, 0], [0, 3]], float))
    np.testing.assert_allclose(tri.centroid, [2.0, 1.0])
    np.testing.assert_allclose(ConvexArea.rectangle(1, 3, 2, 6).centroid, [2.0, 4.0])
    assert ConvexArea.rectangle(1, 3, 2, 6).bounds == (1.0, 3.0, 2.0, 6.0)
    assert ConvexArea.rectangle(0, 1599, 0, 1199).within_image((1600, 1200))
    assert not ConvexArea.rectangle(0, 1600, 0, 10).within_image((1600, 1200))
    assert not ConvexArea.rectangle(-1, 10, 0, 10).within_image((1600, 1200))


def test_from_bounds_refuses_bad_bounds():
    assert ConvexArea.from_bounds([0, 2, 0, 1]).area == 2.0
    for bad in ((0, 1, 0), (0, 1, 0, "a"), (0, float("nan"), 0, 1), None):
        with pytest.raises(ValueError, match="bounds"):
            ConvexArea.from_bounds(bad)
    with pytest.raises(ValueError, match="empty rectangle"):
        ConvexArea.from_bounds((5, 5, 0, 1))
