"""Every chapter 4 figure (in gmm_grasp.book.plots) is produced from
real data — a self-taught run on the fast platform, its models' maps, a real Monte Carlo sweep —
with the data actually drawn and the new area on every pixel-plane figure."""

import numpy as np
import pytest
from matplotlib.collections import QuadMesh
from matplotlib.figure import Figure
from plot_checks import new_area_outlines

from gmm_grasp.areas import ConvexArea, pixel_grid
from gmm_grasp.book import plots
from gmm_grasp.book.reports import (
    delta_d_grid,
    map_bounds,
    monte_carlo_sweep,
    predict_grid,
    sweep_panel,
    sweep_table,
)
from gmm_grasp.cell import NEW_AREA_PX, CellSetup
from gmm_grasp.data import load_table1, load_table2
from gmm_grasp.experiments import ExperimentConfig, evaluate_grasps, self_taught
from gmm_grasp.model.improved import ImprovedModel
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.platform import FastPlatform


@pytest.fixture(scope="module")
def setup():
    train, t2 = load_table1(), load_table2()
    layout = Layout.from_demonstrations(train, CellSetup())
    fast = FastPlatform(layout)
    model = ImprovedModel().fit(train.pixels, train.joints)
    run = self_taught(model, fast, rng=np.random.default_rng(1))
    trained = ConvexArea.hull(train.pixels)
    xx, yy = pixel_grid(*map_bounds(trained, ConvexArea.from_bounds(NEW_AREA_PX)), 20.0)
    return dict(
        train=train, t2=t2, layout=layout, fast=fast, model=model, run=run, trained=trained, xx=xx, yy=yy
    )


def _render(fig: Figure) -> None:
    fig.canvas.draw()  # a figure that cannot be drawn is no figure
    assert fig.canvas.get_width_height()[0] > 100


def _offsets(ax) -> np.ndarray:
    parts = [c.get_offsets() for c in ax.collections if hasattr(c, "get_offsets") and len(c.get_offsets())]
    return np.concatenate(parts) if parts else np.empty((0, 2))


def _new_area_rectangles(ax) -> list:
    return new_area_outlines(ax, NEW_AREA_PX)


def _contains_rows(haystack: np.ndarray, rows: np.ndarray) -> bool:
    return all(np.any(np.all(np.isclose(haystack, r), axis=1)) for r in rows)


def test_expansion_tries_draws_every_try_the_areas_and_the_contour(setup):
    run, s = setup["run"], setup
    dd = delta_d_grid(s["model"], s["fast"], s["xx"], s["yy"])
    fig = plots.expansion_tries(
        s["train"].pixels,
        run.block_pixel,
        run.accepted,
        new_area_px=NEW_AREA_PX,
        trained_vertices=s["trained"].vertices,
        sample_pixels=run.sample_pixel,
        table2_pixels=s["t2"].pixels,
        contour=(s["xx"], s["yy"], dd),
        acceptance_mm=10.0,
    )
    _render(fig)
    ax = fig.axes[0]
    pts = _offsets(ax)
    assert _contains_rows(pts, run.block_pixel)  # accepted and rejected tries
    assert _contains_rows(pts, run.sample_pixel[run.accepted])  # where each sample was recorded
    assert _contains_rows(pts, s["t2"].pixels)
    assert len(_new_area_rectangles(ax)) == 1
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"try accepted ({run.n_new_samples})" in labels
    assert f"try rejected ({run.n_tries - run.n_new_samples})" in labels
    assert any("Δd = 10 mm" in label for label in labels)
    with pytest.raises(ValueError, match="one entry per try"):
        plots.expansion_tries(s["train"].pixels, run.block_pixel, run.accepted[:-1], new_area_px=NEW_AREA_PX)


def test_reward_curve_steps_through_R_and_marks_kappa(setup):
    run = setup["run"]
    table2_R = np.cumsum(run.reward_parameters.reward(setup["t2"].delta_d_mm))
    fig = plots.reward_curve(
        run.cumulative_reward,
        run.accepted,
        3.0,
        references={"Table 2": table2_R},
        other_kappas={"paper-matching reading": 2.5},
    )
    _render(fig)
    ax_t, ax_n = fig.axes
    step = ax_t.get_lines()[0]
    np.testing.assert_allclose(step.get_ydata(), np.r_[0.0, run.cumulative_reward])
    per_sample = ax_n.get_lines()[0]
    np.testing.assert_allclose(per_sample.get_ydata(), np.r_[0.0, run.cumulative_reward[run.accepted]])
    np.testing.assert_allclose(ax_n.get_lines()[1].get_ydata(), np.r_[0.0, table2_R])
    for ax in (ax_t, ax_n):
        levels = [line.get_ydata()[0] for line in ax.get_lines() if len(set(line.get_ydata())) == 1]
        assert 3.0 in levels and 2.5 in levels


def test_fig8_shares_one_colour_scale_per_joint_and_maps_the_change(setup):
    s = setup
    before = predict_grid(s["model"], s["xx"], s["yy"])
    after = predict_grid(s["run"].model, s["xx"], s["yy"])
    fig = plots.fig8_joint_maps(
        s["xx"],
        s["yy"],
        before,
        after,
        new_area_px=NEW_AREA_PX,
        trained_vertices=s["trained"].vertices,
        train_pixels=s["train"].pixels,
        sample_pixels=s["run"].new_samples().pixels,
    )
    _render(fig)
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(panels) == 18
    grid = np.array(panels).reshape(3, 6)
    for j in range(6):
        m0, m1, m2 = (next(c for c in grid[r, j].collections if isinstance(c, QuadMesh)) for r in range(3))
        assert m0.get_clim() == m1.get_clim()  # one scale for before and after
        np.testing.assert_allclose(np.asarray(m0.get_array()).ravel(), before[..., j].ravel())
        np.testing.assert_allclose(np.asarray(m1.get_array()).ravel(), after[..., j].ravel())
        lo, hi = m2.get_clim()
        assert lo == pytest.approx(-hi)  # symmetric change scale
        np.testing.assert_allclose(
            np.asarray(m2.get_array()).ravel(), 1000 * (after[..., j] - before[..., j]).ravel()
        )
    assert all(len(_new_area_rectangles(ax)) == 1 for ax in panels)
    two_rows = plots.fig8_joint_maps(
        s["xx"], s["yy"], before, after, new_area_px=NEW_AREA_PX, difference=False
    )
    assert sum(ax.get_label() != "<colorbar>" for ax in two_rows.axes) == 12
    with pytest.raises(ValueError, match="grids of shape"):
        plots.fig8_joint_maps(s["xx"], s["yy"], before[:, :, :5], after, new_area_px=NEW_AREA_PX)


def test_delta_d_maps_one_panel_per_model_on_one_scale(setup):
    s = setup
    maps = {
        "original": delta_d_grid(s["model"], s["fast"], s["xx"], s["yy"]),
        "improved": delta_d_grid(s["run"].model, s["fast"], s["xx"], s["yy"]),
    }
    fig = plots.delta_d_maps(
        s["xx"],
        s["yy"],
        maps,
        acceptance_mm=10.0,
        new_area_px=NEW_AREA_PX,
        trained_vertices=s["trained"].vertices,
        sample_pixels={"improved": s["run"].new_samples().pixels},
    )
    _render(fig)
    panels = [ax for ax in fig.axes if ax.get_title() in maps]
    assert [ax.get_title() for ax in panels] == ["original", "improved"]
    for ax, dd in zip(panels, maps.values()):
        mesh = next(c for c in ax.collections if isinstance(c, QuadMesh))
        assert mesh.get_clim() == (0.0, 30.0)
        np.testing.assert_allclose(np.asarray(mesh.get_array()).ravel(), dd.ravel())
        assert len(_new_area_rectangles(ax)) == 1
    assert _contains_rows(_offsets(panels[1]), s["run"].new_samples().pixels)


def test_new_area_tests_show_both_models_on_the_same_points(setup):
    s = setup
    px = ConvexArea.from_bounds(NEW_AREA_PX).sample(30, np.random.default_rng(2))
    ev = evaluate_grasps({"original": s["model"], "improved": s["run"].model}, s["fast"], px, 0)
    success = {name: e.outcomes.success for name, e in ev.items()}
    fig = plots.new_area_tests(
        s["train"].pixels, px, success, new_area_px=NEW_AREA_PX, trained_vertices=s["trained"].vertices
    )
    _render(fig)
    assert [ax.get_title() for ax in fig.axes] == ["original", "improved"]
    for ax, ok in zip(fig.axes, success.values()):
        assert _contains_rows(_offsets(ax), px)
        assert f"grasped ({ok.sum()} of 30)" in [t.get_text() for t in ax.get_legend().get_texts()]
        assert len(_new_area_rectangles(ax)) == 1
        assert ax.yaxis_inverted()  # image rows grow downwards, in every panel
    with pytest.raises(ValueError, match="entries for 30 test points"):
        plots.new_area_tests(s["train"].pixels, px, {"x": np.ones(3, bool)}, new_area_px=NEW_AREA_PX)


def test_sweep_panels_from_a_real_sweep(setup):
    sweep = monte_carlo_sweep(
        "kappa",
        [1.0, 2.0, 4.0],
        ExperimentConfig(n_test=20),
        seeds=range(3),
        layout=setup["layout"],
        demos=setup["train"],
    )
    table = sweep_table(sweep)
    fig = plots.sweep_panels(
        [
            sweep_panel(table, "κ", markers={"default": 3.0}),
            sweep_panel(table, "κ (log)", log_x=True, paper=False),
        ],
        title="sweep",
        success_ylim=(10.0, 100.0),
    )
    _render(fig)
    (n0, n1), (s0, s1) = np.array(fig.axes).reshape(2, 2)  # samples on top, success below
    np.testing.assert_allclose(n0.get_lines()[0].get_ydata(), table["samples median"])
    np.testing.assert_allclose(s0.get_lines()[0].get_ydata(), table["success improved (%)"])
    assert s0.get_shared_y_axes().joined(s0, s1)  # the success panels share one scale
    assert s1.get_ylim() == (10.0, 100.0)
    assert n1.get_xscale() == "log"
    assert any(np.allclose(line.get_xdata(), 3.0) for line in n0.get_lines())  # the default marker
    assert any(np.allclose(line.get_ydata(), 6) for line in n0.get_lines())  # the paper's six
    assert not any(np.allclose(line.get_ydata(), 6) for line in n1.get_lines())


def test_samples_distribution_bars_sum_to_one_hundred():
    n = np.array([5, 6, 6, 7, 7, 7, 8])
    fig = plots.samples_distribution(n, paper_samples=6, shown=7)
    _render(fig)
    ax = fig.axes[0]
    heights = [p.get_height() for p in ax.patches]
    assert sum(heights) == pytest.approx(100.0) and len(heights) == 4
    assert {line.get_xdata()[0] for line in ax.get_lines()} == {6, 7}
