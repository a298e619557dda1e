"""The shared style and helpers (gmm_grasp.chapters.style): the joint-deviation table, the names of
the (model, platform) combinations and the success maps of Figs. 10-12, drawn from a real draw."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure
from plot_checks import new_area_outlines

from gmm_grasp.chapters.paper import PAPER_GAP, PAPER_RATES
from gmm_grasp.chapters.style import COMBO_KEYS, COMBO_LABELS, joint_deviation_table, success_maps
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


def _render(fig: Figure) -> None:
    assert isinstance(fig, Figure)
    fig.canvas.draw()
    assert fig.canvas.get_width_height()[0] > 100


def _offsets(ax):
    return [c.get_offsets() for c in ax.collections if hasattr(c, "get_offsets") and len(c.get_offsets())]


def _area_kw(draw):
    return dict(
        trained_vertices=draw.trained_area.vertices,
        new_area_vertices=draw.new_area.vertices,
        train_pixels=TRAIN.pixels,
    )


def test_success_maps_draw_every_combination_with_areas_and_one_legend(draw):
    success = {COMBO_LABELS[c]: draw.evaluations[c].outcomes.success for c in COMBO_KEYS}
    fig = success_maps(draw.test_pixels, success, **_area_kw(draw))
    _render(fig)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 4
    for ax, ok in zip(axes, success.values()):
        drawn = np.concatenate(_offsets(ax))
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
