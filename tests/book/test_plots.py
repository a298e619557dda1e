"""Every figure function produces a figure from the real tables, with the data actually drawn."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from gmm_grasp.book import plots
from gmm_grasp.data import load_table1, load_table2
from gmm_grasp.perception.calibration import fit_camera, position_error
from gmm_grasp.robot.kinematics import flange_position


@pytest.fixture(scope="module")
def tables():
    return load_table1(), load_table2()


def _scatter_offsets(ax):
    return np.concatenate([c.get_offsets() for c in ax.collections if hasattr(c, "get_offsets")])


def _render(fig: Figure) -> None:
    fig.canvas.draw()  # a figure that cannot be drawn is no figure
    assert fig.canvas.get_width_height()[0] > 100


def test_fig6_has_one_row_per_joint_wrist3_on_top(tables):
    train, new = tables
    fig = plots.fig6_joint_angles(train, new)
    _render(fig)
    axes = np.array(fig.axes).reshape(6, 2)
    assert axes[0, 0].get_ylabel().startswith("wrist 3") and axes[-1, 0].get_ylabel().startswith("base")
    # the bottom-left panel plots the base angle against pixel x, both tables
    pts = _scatter_offsets(axes[-1, 0])
    expected = np.r_[np.c_[train.pixels[:, 0], train.joints[:, 0]], np.c_[new.pixels[:, 0], new.joints[:, 0]]]
    np.testing.assert_allclose(pts, expected)
    # the top-right panel plots wrist 3 against pixel y
    np.testing.assert_allclose(
        _scatter_offsets(axes[0, 1])[: len(train)], np.c_[train.pixels[:, 1], train.joints[:, 5]]
    )


def test_flange_plan_view_draws_flange_mm_and_pixels(tables):
    train, new = tables
    xyz1, xyz2 = flange_position(train.joints), flange_position(new.joints)
    fig = plots.flange_plan_view(
        xyz1, train.pixels, xyz2, new.pixels, sample_numbers=(train.sample, new.sample)
    )
    _render(fig)
    ax_xy, ax_px = fig.axes[:2]
    np.testing.assert_allclose(_scatter_offsets(ax_xy)[:12], xyz1[:, :2] * 1000)
    np.testing.assert_allclose(_scatter_offsets(ax_px)[:12], train.pixels)
    assert ax_px.get_ylim()[0] > ax_px.get_ylim()[1]  # image rows grow downwards
    assert len(ax_xy.texts) == 18


def test_camera_residuals_and_table2_check(tables):
    train, new = tables
    fit = fit_camera(train, focal_px=1818.0)
    fig = plots.camera_residuals(fit.pixels, fit.residuals_px)
    _render(fig)
    quiver = [c for c in fig.axes[0].collections if c.__class__.__name__ == "Quiver"][0]
    np.testing.assert_allclose(quiver.U, fit.residuals_px[:, 0])
    dd = position_error(fit.camera, new.pixels, new.joints, fit.plane_z)
    fig2 = plots.table2_check(new.sample, dd, new.delta_d_mm, acceptance_mm=10.0)
    _render(fig2)
    heights = [p.get_height() for p in fig2.axes[0].patches]
    np.testing.assert_allclose(heights, np.r_[new.delta_d_mm, dd])


@pytest.fixture(scope="module")
def prior_predictions(tables):
    from gmm_grasp.areas import ConvexArea, pixel_grid
    from gmm_grasp.model.gaussian import condition, fit_mle

    train, new = tables
    fit = fit_camera(train, focal_px=1818.0)
    mean, cov = fit_mle(train.X)
    xx, yy = pixel_grid(150, 800, 30, 360, 25)
    grid = np.stack([xx, yy], axis=-1)
    joints, _ = condition(mean, cov, [6, 7], grid)
    dd = position_error(fit.camera, grid, joints, fit.plane_z)
    return xx, yy, grid, dd, ConvexArea.hull(train.pixels)


def test_fig7_marks_successes_and_failures(tables, prior_predictions):
    train, _ = tables
    _, _, grid, dd, hull = prior_predictions
    test_px, ok = grid.reshape(-1, 2), (dd < 10).ravel()
    fig = plots.fig7_pixel_plane(train.pixels, test_px, ok, trained_vertices=hull.vertices)
    _render(fig)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"test point, grasped ({ok.sum()})" in labels and f"test point, missed ({(~ok).sum()})" in labels
    assert 0 < ok.sum() < ok.size  # the real model both succeeds and fails on this grid


def test_error_map_and_error_vs_distance(tables, prior_predictions):
    train, new = tables
    xx, yy, grid, dd, hull = prior_predictions
    fig = plots.error_map(xx, yy, dd, train.pixels, acceptance_mm=10.0, new_pixels=new.pixels)
    _render(fig)
    assert len(fig.axes) == 2  # map + colour bar
    dist = hull.distance(grid)
    fig2 = plots.error_vs_distance(
        dist.ravel(),
        dd.ravel(),
        acceptance_mm=10.0,
        std_curves_mm={"flat": (dist.ravel(), np.ones(dist.size))},
    )
    _render(fig2)
    pts = _scatter_offsets(fig2.axes[0])
    assert len(pts) == dd.size
    line = fig2.axes[0].get_lines()[-1]
    assert line.get_label() == "flat"
    np.testing.assert_allclose(line.get_ydata(), 1.0)  # the binned median of a flat curve is flat
    assert np.all(np.diff(line.get_xdata()) > 0)


def test_em_figures_from_a_real_fit(tables):
    from gmm_grasp.model.mixture import GaussianMixture
    from gmm_grasp.model.synthetic import sample_mixture, teaching_mixture

    true = teaching_mixture()
    X2, _ = sample_mixture(*true, 300, np.random.default_rng(0))
    em2 = GaussianMixture(3, random_state=0).fit(X2, record_history=True)
    fig = plots.em_iterations(X2, em2.history_, [0, 1, 3, 10, len(em2.history_) - 1], true_params=true)
    _render(fig)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == len({0, 1, 3, 10, len(em2.history_) - 1} & set(range(len(em2.history_))))
    assert visible[0].get_title() == "initialisation"
    assert len(visible[-1].patches) == 6  # 3 fitted + 3 true ellipses

    train, new = tables
    X = np.vstack([train.X, new.X])
    em = GaussianMixture(2, random_state=0).fit(X)
    fig2 = plots.convergence({"2-D": em2.log_likelihood_, "tables": em.log_likelihood_})
    _render(fig2)
    np.testing.assert_allclose(fig2.axes[1].get_lines()[0].get_ydata(), em.log_likelihood_)
    resp = em.predict_proba(X)
    fig3 = plots.components_on_pixel_plane(X[:, 6:8], resp, em.means_[:, 6:8], em.covariances_[:, 6:8, 6:8])
    _render(fig3)
    assert len(fig3.axes[0].patches) == 2
    assert len(_scatter_offsets(fig3.axes[0])) == len(X)


def test_information_criteria_plot(tables):
    from gmm_grasp.model.mixture import GaussianMixture

    train, _ = tables
    fits = [GaussianMixture(k, random_state=0).fit(train.X) for k in (1, 2)]
    bic = [f.bic(train.X) for f in fits]
    fig = plots.information_criteria(
        [1, 2], bic, [f.aic(train.X) for f in fits], n_parameters=[44, 89], n_samples=12
    )
    _render(fig)
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), bic)


@pytest.fixture(scope="module")
def sim_trial():
    from gmm_grasp.sim import GraspWorld

    with GraspWorld(record=True) as world:
        q = load_table1().joints[9]
        world.place_cube(world.layout.tcp_position(q)[:2])
        rgb = world.render()
        trial = world.grasp(q)
        yield world, rgb, trial


def test_fig9_and_vision_pipeline_from_a_real_render(sim_trial):
    from gmm_grasp.perception.camera import Camera
    from gmm_grasp.perception.vision import detect_block

    world, rgb, _ = sim_trial
    ext = Camera.looking_at(
        [0.9, -0.7, 0.6], [0.25, -0.05, 0.1], [0, 0, 1], focal_px=300, image_size=(320, 240)
    )
    fig = plots.fig9_platform(rgb, world.render_view(ext))
    _render(fig)
    assert fig.axes[0].get_images()[0].get_array().shape == rgb.shape
    det = detect_block(rgb)
    fig2 = plots.vision_pipeline(rgb, det.mask, det.edges, det.center, expected=det.center)
    _render(fig2)
    marker = fig2.axes[-1].get_lines()[0]
    assert (marker.get_xdata()[0], marker.get_ydata()[0]) == pytest.approx(det.center)


def test_trial_anatomy_and_capture_curve(sim_trial):
    _, _, trial = sim_trial
    traj = trial.trajectory
    z = traj.block_pose[:, 2] * 1000
    fig = plots.trial_anatomy(
        traj.t, traj.arm_q, traj.gripper_q, z, phases={k: v[0] for k, v in traj.phases.items()}
    )
    _render(fig)
    np.testing.assert_allclose(fig.axes[2].get_lines()[0].get_ydata(), z)
    assert z[-1] - z[0] > 50  # the real trial lifted the block
    fig2 = plots.capture_curve([0, 10, 20], [1.0, 0.9, 0.2], kinematic_rate=[1.0, 1.0, 0.1], acceptance_mm=10)
    _render(fig2)
    np.testing.assert_allclose(fig2.axes[0].get_lines()[0].get_ydata(), [100, 90, 20])
