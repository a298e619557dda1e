"""Tests for gmm_grasp.experiments.baselines: the pixel → joint baselines against independent
references (scikit-learn's own estimators, the camera calibration)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Matern, WhiteKernel
from sklearn.neighbors import KNeighborsRegressor

from gmm_grasp.data import load_table1
from gmm_grasp.experiments.baselines import (
    DEFAULT_KNN_NEIGHBOURS,
    GMRBaseline,
    GPRBaseline,
    KNNBaseline,
    OracleIK,
    default_gpr_kernels,
    fit_on_samples,
)
from gmm_grasp.experiments.models import MODELS
from gmm_grasp.experiments.success import experiment_lanes
from gmm_grasp.model.improved import ImprovedModel
from gmm_grasp.model.mixture import GaussianMixtureRegressor
from gmm_grasp.perception.calibration import position_error
from gmm_grasp.robot.kinematics import tool_axis, tool_yaw
from gmm_grasp.scenario import Scenario

SEEDS = [3, 0, 7]


@pytest.fixture(scope="module")
def demos():
    return load_table1()


def _work_area_pixels(n: int, seed: int = 0) -> np.ndarray:
    """Pixels over the trained and the new area (x 239-725, y 87-297) and a margin around them."""
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(200, 760, n), rng.uniform(60, 320, n)]


# --------------------------------------------------------------------------- the oracle
def test_oracle_puts_the_flange_on_the_calibrated_cameras_ray_everywhere(layout, demos):
    oracle = OracleIK(layout).fit(demos.pixels, demos.joints)
    pix = _work_area_pixels(300)
    q = oracle.predict(pix)
    assert q.shape == (300, 6) and np.all(np.isfinite(q))
    # Δd of eq. 22 on the calibration's plane: the oracle's flange over the back-projected pixel
    dd = position_error(layout.camera, pix, q, layout.calibration.plane_z)
    assert dd.max() < 1e-6
    # the grasp of a demonstration: tool vertical, TCP at the block centre, the demonstrations' yaw
    assert np.abs(tool_axis(q) - [0.0, 0.0, -1.0]).max() < 1e-9
    assert np.abs(layout.tcp_position(q)[:, 2] - layout.block_centre_z).max() < 1e-9
    yaw = tool_yaw(demos.joints)
    assert np.abs(tool_yaw(q) - oracle.tool_yaw_).max() < 1e-9
    assert abs(np.degrees(oracle.tool_yaw_ - yaw.mean())) < 0.01


def test_oracle_reproduces_the_demonstrations_to_within_the_camera_fits_residual(layout, demos):
    q = OracleIK(layout).fit(demos.pixels, demos.joints).predict(demos.pixels)
    # the calibration's residual on the table IS the horizontal distance between the demonstration's
    # TCP and the point where the calibrated camera sees its pixel: the oracle's TCP
    apart = np.linalg.norm(layout.tcp_position(q)[:, :2] - layout.tcp_position(demos.joints)[:, :2], axis=1)
    np.testing.assert_allclose(apart * 1000, layout.calibration.residuals_mm, atol=1e-6)
    # and the joints: the demonstrations' tool tilt (0.2-0.3 deg) and 1 mrad rounding, nothing more
    assert np.abs(q - demos.joints).max() < 0.01


def test_oracle_reference_and_yaw_come_from_the_samples_or_the_parameters(layout, demos):
    o = OracleIK(layout).fit(demos.pixels, demos.joints)
    np.testing.assert_allclose(o.reference_, demos.joints.mean(axis=0))
    o2 = OracleIK(layout, tool_yaw=0.3, reference=demos.joints[0]).fit(demos.pixels, demos.joints)
    assert o2.tool_yaw_ == 0.3 and np.array_equal(o2.reference_, demos.joints[0])
    assert np.abs(tool_yaw(o2.predict(demos.pixels)) - 0.3).max() < 1e-9
    with pytest.raises(ValueError, match="reference must be 6"):
        OracleIK(layout, reference=[0.0] * 5).fit(demos.pixels, demos.joints)
    with pytest.raises(ValueError, match="6 joints"):
        OracleIK(layout).fit(demos.pixels, demos.joints[:, :5])


def test_oracle_gives_nan_where_the_arm_cannot_reach(layout, demos):
    o = OracleIK(layout).fit(demos.pixels, demos.joints)
    q = o.predict([[347.0, 192.0], [-20000.0, -20000.0]])
    assert np.all(np.isfinite(q[0])) and np.all(np.isnan(q[1]))


# --------------------------------------------------------------------------- GPR
def test_gpr_with_a_fixed_kernel_equals_scikit_learns_own(demos):
    kernel = ConstantKernel(2.0) * RBF(1.5) + WhiteKernel(1e-3)
    X, y = demos.pixels, demos.joints
    ours = GPRBaseline(kernels=[kernel], optimizer=None).fit(X, y)
    Xs = (X - X.mean(axis=0)) / X.std(axis=0)
    ref = GaussianProcessRegressor(kernel, optimizer=None, normalize_y=True, alpha=1e-10).fit(Xs, y)
    pix = _work_area_pixels(50)
    np.testing.assert_allclose(
        ours.predict(pix), ref.predict((pix - X.mean(axis=0)) / X.std(axis=0)), rtol=1e-12, atol=1e-12
    )
    assert ours.log_marginal_likelihood_ == pytest.approx(ref.log_marginal_likelihood_value_, rel=1e-12)


def test_gpr_with_one_optimised_kernel_equals_scikit_learns_optimised_gp(demos):
    X, y = demos.pixels, demos.joints
    kernel = ConstantKernel() * Matern(nu=2.5) + WhiteKernel()
    ours = GPRBaseline(kernels={"m52": kernel}).fit(X, y)
    Xs = (X - X.mean(axis=0)) / X.std(axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = GaussianProcessRegressor(kernel, normalize_y=True, alpha=1e-10, random_state=0).fit(Xs, y)
    assert ours.kernel_name_ == "m52"
    np.testing.assert_allclose(ours.kernel_.theta, ref.kernel_.theta, rtol=1e-9)
    assert ours.log_marginal_likelihood_ == pytest.approx(ref.log_marginal_likelihood_value_, rel=1e-9)


def test_gpr_keeps_the_candidate_of_largest_marginal_likelihood_and_is_deterministic(demos):
    X, y = demos.pixels, demos.joints
    gpr = GPRBaseline().fit(X, y)
    c = gpr.candidates_
    assert list(c["name"]) == list(default_gpr_kernels())
    assert c["chosen"].sum() == 1
    best = c.loc[c["log_marginal_likelihood"].idxmax()]
    assert best["chosen"] and best["name"] == gpr.kernel_name_
    assert gpr.log_marginal_likelihood_ == pytest.approx(gpr.gp_.log_marginal_likelihood(gpr.kernel_.theta))
    again = GPRBaseline().fit(X, y)
    pix = _work_area_pixels(20)
    assert np.array_equal(gpr.predict(pix), again.predict(pix))
    # the chosen model interpolates the demonstrations to their 1 mrad rounding
    assert np.abs(gpr.predict(X) - y).max() < 2e-3


def test_gpr_refuses_bad_kernels(demos):
    with pytest.raises(ValueError, match="kernels must be"):
        GPRBaseline(kernels=["rbf"]).fit(demos.pixels, demos.joints)
    with pytest.raises(ValueError, match="kernels must be"):
        GPRBaseline(kernels={}).fit(demos.pixels, demos.joints)


# --------------------------------------------------------------------------- GMR
def test_gmr_with_table1_and_a_runs_samples_chooses_one_component(demos, layout):
    ex = experiment_lanes([0], Scenario(), layout)
    new = ex.stack.added_samples(0)
    assert len(new) == 6
    X = np.vstack([demos.pixels, new[:, 6:]])
    y = np.vstack([demos.joints, new[:, :6]])
    gmr = GMRBaseline().fit(X, y)
    assert gmr.k_max_ == 2 and set(gmr.bic_) == {1, 2}  # 18 samples // 9 per component
    assert gmr.n_components_ == 1
    Z = np.hstack([y, X])
    for K, bic in gmr.bic_.items():
        ref = GaussianMixtureRegressor(K, max_iter=200, random_state=0).fit(X, y)
        loglik = ref.mixture_.score_samples(Z).sum()
        assert bic == pytest.approx(-2 * loglik + (K - 1 + 44 * K) * np.log(18), rel=1e-9)
    ref1 = GaussianMixtureRegressor(1, max_iter=200, random_state=0).fit(X, y)
    pix = _work_area_pixels(20)
    np.testing.assert_allclose(gmr.predict(pix), ref1.predict(pix), rtol=1e-12)


def test_gmr_finds_two_components_where_there_are_two_maps():
    rng = np.random.default_rng(4)
    pix = np.r_[rng.uniform(0, 100, (150, 2)), rng.uniform(900, 1000, (150, 2))]
    A = rng.normal(0, 0.01, (2, 6))
    joints = np.where(pix[:, :1] < 500, pix @ A, 3.0 - pix @ (2 * A)) + rng.normal(0, 1e-3, (300, 6))
    gmr = GMRBaseline(max_components=3).fit(pix, joints)
    assert gmr.k_max_ == 3 and gmr.n_components_ == 2
    assert min(gmr.bic_, key=gmr.bic_.get) == 2


def test_gmr_component_limit_follows_the_sample_count(demos):
    assert GMRBaseline().fit(demos.pixels, demos.joints).k_max_ == 1  # 12 // 9
    assert GMRBaseline(min_samples_per_component=4).fit(demos.pixels, demos.joints).k_max_ == 3
    with pytest.raises(ValueError, match="max_components"):
        GMRBaseline(max_components=0).fit(demos.pixels, demos.joints)


# --------------------------------------------------------------------------- k-NN
def test_knn_equals_scikit_learns_distance_weighted_neighbours(demos):
    knn = KNNBaseline().fit(demos.pixels, demos.joints)
    assert knn.n_neighbors == DEFAULT_KNN_NEIGHBOURS == 3
    ref = KNeighborsRegressor(3, weights="distance").fit(demos.pixels, demos.joints)
    pix = _work_area_pixels(40)
    np.testing.assert_allclose(knn.predict(pix), ref.predict(pix), rtol=1e-12)
    np.testing.assert_allclose(knn.predict(demos.pixels), demos.joints)  # on a sample: its joints
    few = KNNBaseline(n_neighbors=50).fit(demos.pixels[:2], demos.joints[:2])
    assert few.knn_.n_neighbors == 2


# --------------------------------------------------------------------------- the estimator API
@pytest.mark.parametrize("name", list(MODELS))
def test_every_model_clones_fits_and_predicts_joint_shapes(name, layout, demos):
    model = MODELS[name].build(layout=layout)
    twin = clone(model)
    assert type(twin) is type(model) and twin.get_params().keys() == model.get_params().keys()
    assert not any(k.endswith("_") and not k.startswith("_") for k in vars(twin))  # unfitted
    fitted = twin.fit(demos.pixels, demos.joints)
    assert fitted is twin
    pix = _work_area_pixels(7)
    assert fitted.predict(pix).shape == (7, 6)
    np.testing.assert_array_equal(
        fitted.predict(pix), clone(model).fit(demos.pixels, demos.joints).predict(pix)
    )
    with pytest.raises(ValueError):
        fitted.predict(np.zeros((3, 3)))


def test_one_dimensional_targets_predict_one_dimensional(demos):
    for model in (
        GPRBaseline(kernels=[ConstantKernel() * RBF() + WhiteKernel()]),
        GMRBaseline(),
        KNNBaseline(),
    ):
        assert model.fit(demos.pixels, demos.joints[:, 0]).predict(demos.pixels[:4]).shape == (4,)


def test_fit_on_samples_keeps_the_two_areas_apart_for_the_improved_model_only(demos, layout):
    new_pix = np.c_[np.linspace(480, 700, 5), np.linspace(100, 280, 5)]
    new_q = OracleIK(layout).fit(demos.pixels, demos.joints).predict(new_pix)
    model = ImprovedModel()
    imp = fit_on_samples(model, demos.pixels, demos.joints, new_pix, new_q)
    assert imp.n_trained_ == 12 and imp.n_new_samples_ == 5
    assert not hasattr(model, "prior_")  # the given estimator is untouched
    knn = fit_on_samples(KNNBaseline(), demos.pixels, demos.joints, new_pix, new_q)
    np.testing.assert_allclose(knn.predict(new_pix), new_q)  # fitted on all 17
    with pytest.raises(ValueError, match="pair up"):
        fit_on_samples(KNNBaseline(), demos.pixels, demos.joints, new_pix, new_q[:3])
