"""The figures of chapters 6 and 7 (in gmm_grasp.book.plots), each drawn
from a real experiment on the fast platform, with the data actually drawn."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure
from plot_checks import new_area_outlines

from gmm_grasp.book import plots
from gmm_grasp.book.reports import COMBO_KEYS, COMBO_LABELS, PAPER_RATES, failure_profile, sensitivity_curves
from gmm_grasp.data import JOINT_NAMES, load_table1
from gmm_grasp.experiments.monte_carlo import perturbation_sweep
from gmm_grasp.experiments.success import PAPER_METHODS, failed_points, failure_table
from gmm_grasp.sim.perturbation import Perturbation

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
    fig = plots.success_maps(draw.test_pixels, success, **_area_kw(draw))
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
        plots.success_maps(draw.test_pixels, {"x": np.ones(3, bool)})


def test_rate_distributions_and_sample_counts(mc, draw):
    rates = {COMBO_LABELS[c]: mc.table[f"success_{c[0]}_{c[1]}"] for c in COMBO_KEYS}
    fig = plots.rate_distributions(
        rates,
        n_test=60,
        paper={COMBO_LABELS[c]: PAPER_RATES[c] for c in COMBO_KEYS},
        single={COMBO_LABELS[c]: draw.evaluations[c].success_rate for c in COMBO_KEYS},
    )
    _render(fig)
    ax = fig.axes[2]  # improved, plain
    assert sum(p.get_height() for p in ax.patches) == len(mc.table)
    xs = sorted(ln.get_xdata()[0] for ln in ax.get_lines())
    assert xs == pytest.approx(sorted([81.7, draw.evaluations[("improved", "plain")].success_rate * 100]))
    assert len(fig.axes[0].get_lines()) == 1  # no paper value for the original model in simulation
    fig2 = plots.sample_count_distribution(
        mc.table.n_new_samples, paper_value=6, single=draw.run.n_new_samples
    )
    _render(fig2)
    assert sum(p.get_height() for p in fig2.axes[0].patches) == len(mc.table)


def test_perturbation_sensitivity(layout):
    factors = [0.0, 1.0, 30.0]
    sweep = perturbation_sweep({f: Perturbation().scaled(f) for f in factors}, range(4), layout=layout)
    f, curves, gap = sensitivity_curves(sweep.table)
    np.testing.assert_array_equal(f, factors)
    fig = plots.perturbation_sensitivity(
        f, curves, gap, paper={k: 0.5 for k in curves}, paper_gap=0.067, unvalidated=[False, False, True]
    )
    _render(fig)
    ax_r, ax_g = fig.axes
    mean_line = [ln for ln in ax_g.get_lines() if ln.get_label() == "mean over seeds"][0]
    np.testing.assert_allclose(mean_line.get_ydata(), gap[0] * 100)
    assert ax_g.get_xscale() == "symlog"
    assert len([ln for ln in ax_r.get_lines() if ln.get_label() in curves]) == 3


def test_fig13_and_the_failure_map(layout, draw):
    failures = failure_table(draw.points(), layout)
    chosen = failed_points(failures, "fig11")
    assert len(chosen) > 0
    dd = {COMBO_LABELS[c]: chosen[f"delta_d_mm_{c[0]}_{c[1]}"] for c in PAPER_METHODS}
    fig = plots.fig13_failure_deviation(np.arange(1, len(chosen) + 1), dd, acceptance_mm=10.0)
    _render(fig)
    heights = np.array([p.get_height() for p in fig.axes[0].patches])
    np.testing.assert_allclose(heights, np.concatenate([np.asarray(v) for v in dd.values()]))
    with pytest.raises(ValueError, match="values"):
        plots.fig13_failure_deviation([1, 2], {"a": [1.0]})
    by_point = failures.set_index("point")
    n_failed = sum(
        (~by_point[f"success_{m}_{p}"]).reindex(range(60), fill_value=False).astype(int)
        for m, p in PAPER_METHODS
    ).to_numpy()
    fig2 = plots.failure_map(draw.test_pixels, n_failed, labels={0: "1"}, **_area_kw(draw))
    _render(fig2)
    ax = fig2.axes[0]
    assert sum(len(o) for o in _offsets(ax)) == 12 + 60 and len(ax.texts) == 1


def test_failure_rate_maps_and_profiles(mc, draw):
    pts = mc.points
    sel = {COMBO_LABELS[c]: pts[(pts.model == c[0]) & (pts.platform == c[1])] for c in PAPER_METHODS}
    fig = plots.failure_rate_maps(
        {k: v[["pixel_x", "pixel_y"]] for k, v in sel.items()},
        {k: ~v.success for k, v in sel.items()},
        trained_vertices=draw.trained_area.vertices,
        new_area_vertices=draw.new_area.vertices,
    )
    _render(fig)
    mesh = fig.axes[0].collections[0]
    rates = np.asarray(mesh.get_array())
    assert np.nanmin(rates) >= 0 and np.nanmax(rates) <= 100
    centres, curves, table = failure_profile(pts, "distance_px", np.arange(0, 301, 50))
    fig2 = plots.failure_profiles({"distance (px)": (centres, curves)})
    _render(fig2)
    line = fig2.axes[0].get_lines()[0]
    np.testing.assert_allclose(line.get_xdata(), centres)
    np.testing.assert_allclose(line.get_ydata(), next(iter(curves.values())) * 100)


def test_worst_joint_counts_and_deviation_differences(layout, mc):
    from gmm_grasp.book.reports import worst_joint_summary
    from gmm_grasp.experiments.success import deviation_ordering

    counts, _ = worst_joint_summary(failure_table(mc.points, layout))
    fig = plots.worst_joint_counts(counts)
    _render(fig)
    heights = [p.get_height() for p in fig.axes[0].patches]
    assert heights == [c[j] for c in counts.values() for j in JOINT_NAMES]
    order = deviation_ordering(mc.points)
    diff = order.mean_delta_d_mm_improved_perturbed - order.mean_delta_d_mm_improved_plain
    fig2 = plots.deviation_differences({"perturbed − plain": diff})
    _render(fig2)
    assert sum(p.get_height() for p in fig2.axes[0].patches) == np.isfinite(diff).sum()
