"""The shared style and helpers (gmm_grasp.chapters.style): the joint-deviation table, the names of
the (model, platform) combinations and the success maps of Figs. 10-12, drawn from a real draw."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure
from plot_checks import area_kwargs, new_area_outlines, point_offsets, render

from gmm_grasp.chapters.paper import PAPER_GAP, PAPER_RATES
from gmm_grasp.chapters.style import (
    COMBO_KEYS,
    COMBO_LABELS,
    draw_areas,
    finish_pixel_axes,
    joint_deviation_table,
    scatter_outcomes,
    success_maps,
    sweep_panels,
)
from gmm_grasp.data import JOINT_NAMES, load_table1, load_table2
from gmm_grasp.experiments.success import COMBINATIONS


@pytest.fixture(scope="module")
def tables():
    return load_table1(), load_table2()


def test_joint_deviation_table_is_prediction_minus_record(tables):
    new = tables[1]
    shift = np.linspace(-0.01, 0.01, 6)
    table = joint_deviation_table(new.joints + shift, new, column_format="{} (rad)", index_name="Table 2")
    assert list(table.columns) == [f"{j} (rad)" for j in JOINT_NAMES] and table.index.name == "Table 2"
    np.testing.assert_allclose(table.to_numpy(), np.broadcast_to(shift, (len(new), 6)), atol=1e-12)


#: the keys later tooling reads from results/06_success_rates.json
CONTRACT_06 = [
    "success_rate_original",
    "success_rate_original_perturbed",
    "success_rate_improved_sim",
    "success_rate_improved_perturbed",
]


def test_every_combination_has_a_key_a_label_and_a_paper_value():
    assert set(COMBO_KEYS) == set(COMBINATIONS) == set(COMBO_LABELS) == set(PAPER_RATES)
    assert [COMBO_KEYS[c] for c in COMBINATIONS] == [k.removeprefix("success_rate_") for k in CONTRACT_06]
    assert PAPER_RATES[("improved", "plain")] == 0.817 and PAPER_RATES[("original", "plain")] is None
    assert PAPER_GAP == pytest.approx(0.067)


TRAIN = load_table1()


def test_success_maps_draw_every_combination_with_areas_and_one_legend(draw):
    success = {COMBO_LABELS[c]: draw.evaluations[c].outcomes.success for c in COMBO_KEYS}
    fig = success_maps(draw.test_pixels, success, **area_kwargs(draw, TRAIN.pixels))
    render(fig)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 4
    for ax, ok in zip(axes, success.values()):
        drawn = np.concatenate(point_offsets(ax))
        expected = np.r_[TRAIN.pixels, draw.test_pixels[ok], draw.test_pixels[~ok]]
        np.testing.assert_allclose(drawn, expected)
        assert f"{ok.sum()} of {len(ok)} grasped" in ax.get_title()
        assert ax.get_ylim()[0] > ax.get_ylim()[1]  # image rows grow downwards
        # the new area's outline
        assert len(new_area_outlines(ax, draw.new_area.bounds)) == 1
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("red solid" in t for t in labels) and any("hollow" in t for t in labels)
    assert any("trained area" in t for t in labels) and "new area" in labels
    with pytest.raises(ValueError, match="outcomes"):
        success_maps(draw.test_pixels, {"x": np.ones(3, bool)})


def test_draw_areas_outlines_the_new_area_from_bounds_or_vertices():
    bounds = (455.0, 725.0, 87.0, 297.0)
    x0, x1, y0, y1 = bounds
    for new_area in (bounds, [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]):
        ax = Figure().subplots()
        draw_areas(ax, new_area, TRAIN.pixels[[0, 3, 11, 8]], train_pixels=TRAIN.pixels)
        assert len(new_area_outlines(ax, bounds)) == 1
        hull, outline = ax.patches
        assert hull.get_fill() and not outline.get_fill()
        np.testing.assert_allclose(ax.collections[0].get_offsets(), TRAIN.pixels)  # the demonstrations
        labels = [h.get_label() for h in ax.patches] + [ax.collections[0].get_label()]
        assert labels == ["trained area (hull of Table 1)", "new area", "demonstration"]
    ax = Figure().subplots()
    draw_areas(ax, None, label=False)
    assert not ax.patches and not ax.collections


def test_finish_pixel_axes_puts_image_rows_downwards_on_square_pixels():
    ax = Figure().subplots()
    scatter_outcomes(ax, [[0, 0], [10, 20]], [True, False], size=9, grasped="ok", missed="missed")
    finish_pixel_axes(ax, "title")
    assert ax.get_ylim()[0] > ax.get_ylim()[1] and ax.get_aspect() == 1.0
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == ("pixel x", "pixel y", "title")
    grasped, missed = ax.collections
    np.testing.assert_allclose(grasped.get_offsets(), [[0, 0]])
    np.testing.assert_allclose(missed.get_offsets(), [[10, 20]])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["ok", "missed"]


def test_sweep_panels_share_one_success_scale_and_draw_each_sweep():
    def sweep(x, shift):
        x = np.asarray(x, float)
        return {
            "x": x,
            "xlabel": f"p{shift}",
            "samples": (x + 1, x, x + 2),
            "success": (50 + shift + x, 40 + shift + x, 60 + shift + x),
            "markers": {"default": float(x[1])},
            "success_refs": {"paper": 81.7},
        }

    fig = sweep_panels([sweep([1, 2, 3], 0), sweep([1, 10, 100], 30)], success_ylim=(0, 100), title="t")
    (n0, n1), (s0, s1) = np.asarray(fig.axes[:4]).reshape(2, 2)
    assert s0.get_ylim() == s1.get_ylim() == (0.0, 100.0)  # one scale, so the sweeps compare
    np.testing.assert_allclose(s1.get_lines()[0].get_ydata(), [81.0, 90.0, 180.0])  # the mean curve
    assert [ax.get_xlabel() for ax in (s0, s1)] == ["p0", "p30"]
    assert any(line.get_label() == "paper" for line in s0.get_lines())
    assert fig.get_suptitle() == "t"


def test_capture_radius_summary_quotes_the_measured_table():
    from gmm_grasp.chapters.style import capture_radius_summary
    from gmm_grasp.sim.executor import KinematicExecutor

    radius = KinematicExecutor().capture_radius_mm
    out = capture_radius_summary(radius)
    assert out["capture_radius_min_mm"] == radius.min() and out["capture_radius_max_mm"] == radius.max()
    assert out["capture_radius_min_mm"] <= out["capture_radius_median_mm"] <= out["capture_radius_max_mm"]
    # the measured gripper is wider than the paper's 10 mm acceptance radius in every direction
    assert out["capture_radius_min_mm"] > 10.0
    assert capture_radius_summary([12.0, 20.0, 14.0])["capture_radius_median_mm"] == 14.0
    assert "capture_vs_acceptance" not in out
    words = {a: capture_radius_summary([12.0, 20.0], a)["capture_vs_acceptance"] for a in (10.0, 15.0, 25.0)}
    assert words == {
        10.0: "everywhere wider than",
        15.0: "in some directions narrower than",
        25.0: "everywhere narrower than",
    }
    for bad in ([], [1.0, float("nan")]):
        with pytest.raises(ValueError, match="capture radii"):
            capture_radius_summary(bad)
