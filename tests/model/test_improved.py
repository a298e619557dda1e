"""Tests for gmm_grasp.model.improved: the improved model (one component per area, eq. 20) and the
stack of improved models the experiments batch over."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from gmm_grasp.data import load_table1, load_table2
from gmm_grasp.model.gaussian import conditional, fit_mle
from gmm_grasp.model.improved import ImprovedModel, ImprovedModelStack
from gmm_grasp.model.mixture import GaussianMixture
from gmm_grasp.model.niw import NormalInverseWishart

DEMOS = load_table1()
NEW = load_table2()
PIXELS = [6, 7]
D = 8


@pytest.fixture(scope="module")
def queries():
    rng = np.random.default_rng(0)
    return np.vstack(
        [rng.uniform([455, 87], [725, 297], (40, 2)), rng.uniform([239, 87], [455, 297], (20, 2))]
    )


def fitted(**params) -> ImprovedModel:
    return ImprovedModel(**params).fit(DEMOS.pixels, DEMOS.joints)


# ----------------------------------------------------------------- before any new sample


@pytest.mark.parametrize("mode", ["max", "mean"])
def test_without_new_samples_the_prediction_is_eq_17_exactly(mode, queries):
    mean, cov = fit_mle(DEMOS.X)
    eq17 = conditional(mean, cov, PIXELS, queries).mean
    model = fitted(mode=mode)
    np.testing.assert_array_equal(model.predict(queries), eq17)
    np.testing.assert_array_equal(model.predict(NEW.pixels), conditional(mean, cov, PIXELS, NEW.pixels).mean)
    assert model.n_new_samples_ == 0
    np.testing.assert_array_equal(model.weights_, [1.0, 0.0])
    np.testing.assert_array_equal(model.component_proba(queries)[:, 1], 0.0)


def test_fit_sets_the_trained_component_and_the_prior():
    model = fitted(prior_mean_strength=2.0, prior_cov_strength=5.0)
    mean, cov = fit_mle(DEMOS.X)
    np.testing.assert_allclose(model.trained_mean_, mean)
    np.testing.assert_allclose(model.trained_cov_, cov)
    assert model.n_trained_ == 12 and model.n_features_in_ == 2 and model.n_targets_ == 6
    assert model.prior_.kappa == 2.0 and model.prior_.dof == 5.0 + D + 1
    np.testing.assert_allclose(model.prior_.expected_cov(), cov, rtol=1e-12)
    np.testing.assert_allclose(model.prior_.mean, mean)
    assert isinstance(model.mixture_, GaussianMixture) and model.mixture_.n_components == 2


# ----------------------------------------------------------------- updating (eq. 20)


def test_new_component_is_the_niw_posterior_and_weights_are_sample_counts():
    model = fitted().partial_fit(NEW.pixels, NEW.joints)
    mean, cov = fit_mle(DEMOS.X)
    post = NormalInverseWishart.from_gaussian(mean, cov, kappa=1.0, dof=12.0 + D + 1).posterior(NEW.X)
    np.testing.assert_allclose(model.means_[1], post.mean, rtol=1e-12)
    np.testing.assert_allclose(model.covariances_[1], post.expected_cov(), rtol=1e-10)
    np.testing.assert_allclose(model.means_[0], mean)
    np.testing.assert_allclose(model.weights_, [12 / 18, 6 / 18])
    assert model.n_new_samples_ == 6
    np.testing.assert_array_equal(model.new_samples_, NEW.X)
    # κ₀ = 1: the new mean sits 6/7 of the way from the trained mean to the new samples' mean
    np.testing.assert_allclose(model.means_[1], (mean + 6 * NEW.X.mean(axis=0)) / 7)


def test_partial_fit_twice_equals_once_with_both(queries):
    once = fitted().partial_fit(NEW.pixels, NEW.joints)
    twice = fitted().partial_fit(NEW.pixels[:2], NEW.joints[:2]).partial_fit(NEW.pixels[2:], NEW.joints[2:])
    np.testing.assert_array_equal(once.new_samples_, twice.new_samples_)
    np.testing.assert_array_equal(once.means_, twice.means_)
    np.testing.assert_array_equal(once.covariances_, twice.covariances_)
    np.testing.assert_array_equal(once.predict(queries), twice.predict(queries))


def test_fit_resets_the_new_area(queries):
    model = fitted().partial_fit(NEW.pixels, NEW.joints)
    model.fit(DEMOS.pixels, DEMOS.joints)
    assert model.n_new_samples_ == 0
    np.testing.assert_array_equal(model.predict(queries), fitted().predict(queries))


def test_clone_gives_an_unfitted_twin_with_the_same_parameters(queries):
    model = fitted(prior_mean_strength=3.0, prior_cov_strength=7.0, mode="mean").partial_fit(
        NEW.pixels, NEW.joints
    )
    twin = clone(model)
    assert twin.get_params() == {"prior_mean_strength": 3.0, "prior_cov_strength": 7.0, "mode": "mean"}
    assert not hasattr(twin, "mixture_")
    twin.fit(DEMOS.pixels, DEMOS.joints).partial_fit(NEW.pixels, NEW.joints)
    np.testing.assert_array_equal(twin.predict(queries), model.predict(queries))
    assert twin.set_params(mode="max").mode == "max"


def test_own_predictions_as_samples_change_nothing_in_eq_17(queries):
    """relabel='target' on a model's own regression: the samples lie on eq. 17's plane, so the
    posterior's mean is on it and its gain Σ_ao Σ_oo⁻¹ is unchanged — the prediction stays the
    original's (the docstring's argument, checked numerically)."""
    original = fitted()
    rng = np.random.default_rng(1)
    for mode in ("max", "mean"):
        model = fitted(mode=mode)
        for _ in range(8):  # one at a time, each on the current model's own prediction
            px = rng.uniform([455, 87], [725, 297], (1, 2))
            model.partial_fit(px, model.predict(px))
        np.testing.assert_allclose(model.predict(queries), original.predict(queries), atol=1e-12, rtol=0)
        g_new = conditional(model.means_[1], model.covariances_[1], PIXELS, queries).gain
        g_old = conditional(model.means_[0], model.covariances_[0], PIXELS, queries).gain
        np.testing.assert_allclose(g_new, g_old, rtol=1e-9, atol=1e-15)
        # the new component does take over the new area; it just predicts the same thing
        assert np.mean(model.component_proba(queries[:40])[:, 1] > 0.5) > 0.9
    # Table 2's joints are the original model's predictions rounded to 1 mrad: almost no change
    t2 = fitted().partial_fit(NEW.pixels, NEW.joints)
    assert np.abs(t2.predict(queries) - original.predict(queries)).max() < 5e-3


def test_samples_of_a_different_map_pull_the_new_area_towards_it():
    """New-area samples from another affine map: with many of them the prediction in the new
    area tends to that map, and the trained area keeps the trained model (mode 'max')."""
    rng = np.random.default_rng(2)
    original = fitted()
    px = rng.uniform([500, 100], [700, 280], (400, 2))
    shift = np.array([0.02, -0.01, 0.015, 0.0, 0.0, 0.03])  # rad
    slope = np.zeros((6, 2))
    slope[0, 0] = 2e-4  # a steeper base rotation per pixel
    truth = original.predict(px) + shift + (px - px.mean(axis=0)) @ slope.T
    noisy = truth + rng.normal(0, 1e-4, truth.shape)
    model = fitted().partial_fit(px, noisy)
    test = rng.uniform([520, 120], [680, 260], (50, 2))
    target = original.predict(test) + shift + (test - px.mean(axis=0)) @ slope.T
    err_new = np.abs(model.predict(test) - target).max()
    err_old = np.abs(original.predict(test) - target).max()
    assert err_new < 0.1 * err_old and err_new < 2e-3
    inner = DEMOS.pixels[:, 0] < 400  # away from the trained area's edge with the new one
    np.testing.assert_array_equal(model.predict(DEMOS.pixels[inner]), original.predict(DEMOS.pixels[inner]))


def test_mode_max_picks_a_component_and_mode_mean_blends(queries):
    kw = dict(prior_mean_strength=1.0, prior_cov_strength=12.0)
    maxm = fitted(mode="max", **kw).partial_fit(NEW.pixels, NEW.joints + 0.05)
    mean_m = fitted(mode="mean", **kw).partial_fit(NEW.pixels, NEW.joints + 0.05)
    post = maxm.component_proba(queries)
    np.testing.assert_allclose(post.sum(axis=1), 1.0)
    given = np.arange(6, 8)
    per_component = maxm.mixture_.condition(given, queries).means  # (n, 2, 6)
    pick = post.argmax(axis=1)
    np.testing.assert_allclose(maxm.predict(queries), per_component[np.arange(len(queries)), pick])
    np.testing.assert_allclose(
        mean_m.predict(queries), np.einsum("nk,nka->na", post, per_component), atol=1e-14
    )
    # the trained area keeps the trained component, the new area goes to the new one
    assert post[40:, 0].mean() > 0.9 and post[:40, 1].mean() > 0.5


def test_one_dimensional_targets():
    model = ImprovedModel().fit(DEMOS.pixels, DEMOS.joints[:, 0])
    model.partial_fit(NEW.pixels, NEW.joints[:, 0])
    assert model.predict(NEW.pixels).shape == (6,)


def test_bad_input_is_refused():
    for params, match in (
        (dict(prior_mean_strength=0.0), "prior_mean_strength"),
        (dict(prior_mean_strength=float("nan")), "prior_mean_strength"),
        (dict(prior_cov_strength=-1.0), "prior_cov_strength"),
        (dict(mode="median"), "mode"),
    ):
        with pytest.raises(ValueError, match=match):
            ImprovedModel(**params).fit(DEMOS.pixels, DEMOS.joints)
    with pytest.raises(NotFittedError):
        ImprovedModel().partial_fit(NEW.pixels, NEW.joints)
    with pytest.raises(NotFittedError):
        ImprovedModel().predict(NEW.pixels)
    model = fitted()
    with pytest.raises(ValueError, match="target column"):
        model.partial_fit(NEW.pixels, NEW.joints[:, :5])
    with pytest.raises(ValueError):
        model.predict(np.ones((3, 3)))
    with pytest.raises(ValueError):
        model.partial_fit(NEW.pixels, np.full((6, 6), np.nan))
    with pytest.raises(ValueError, match="positive definite"):
        ImprovedModel().fit(DEMOS.pixels[:5], DEMOS.joints[:5])  # n <= d: no covariance


# ----------------------------------------------------------------- the stack


@pytest.mark.parametrize("mode", ["max", "mean"])
def test_stack_predicts_what_each_model_predicts(mode, queries):
    template = fitted(mode=mode)
    stack = ImprovedModelStack(template, 4)
    rng = np.random.default_rng(3)
    for _ in range(5):
        idx = np.flatnonzero(rng.random(4) < 0.6)
        stack.add(idx, NEW.X[rng.integers(0, 6, len(idx))] + rng.normal(0, 1e-3, (len(idx), D)))
    pred = stack.predict(queries)
    assert pred.shape == (4, len(queries), 6)
    for i in range(4):
        model = stack.model(i)
        assert model.n_new_samples_ == stack.n_new_samples[i]
        np.testing.assert_allclose(pred[i], model.predict(queries), atol=1e-12, rtol=0)
        mean, cov = stack.posterior()
        np.testing.assert_allclose(mean[i], model.posterior_.mean, rtol=1e-12)
        np.testing.assert_allclose(cov[i], model.posterior_.expected_cov(), rtol=1e-9, atol=1e-15)
    # a subset of models, each with its own queries
    sub = stack.predict(np.stack([queries[:5], queries[5:10]]), index=[2, 0])
    np.testing.assert_allclose(sub[0], pred[2, :5], atol=1e-15)
    np.testing.assert_allclose(sub[1], pred[0, 5:10], atol=1e-15)


def test_stack_starts_from_the_template_and_checks_its_input(queries):
    template = fitted().partial_fit(NEW.pixels[:2], NEW.joints[:2])
    stack = ImprovedModelStack(template, 2)
    np.testing.assert_array_equal(stack.n_new_samples, [2, 2])
    np.testing.assert_allclose(stack.predict(queries)[1], template.predict(queries), atol=1e-12)
    stack.add([1], NEW.X[2:3])
    np.testing.assert_array_equal(stack.added_samples(1), NEW.X[2:3])
    assert stack.added_samples(0).shape == (0, D)
    np.testing.assert_array_equal(stack.model(1).new_samples_, NEW.X[:3])
    with pytest.raises(ValueError, match="one sample per model"):
        stack.add([0, 0], NEW.X[:2])
    with pytest.raises(ValueError, match="NaN"):
        stack.add([0], np.full((1, D), np.nan))
    with pytest.raises(ValueError, match="pixels must have shape"):
        stack.predict(np.ones((3, 4, 2)))
    with pytest.raises(NotFittedError):
        ImprovedModelStack(ImprovedModel(), 2)
    with pytest.raises(ValueError, match="n_models"):
        ImprovedModelStack(template, 0)
