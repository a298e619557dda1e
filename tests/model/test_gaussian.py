"""Tests for gmm_grasp.model.gaussian against closed forms and independent references."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import multivariate_normal

from gmm_grasp.data import load_table1
from gmm_grasp.model.gaussian import condition, fit_mle


def _spd(rng, d):
    A = rng.normal(size=(d, d))
    return A @ A.T + d * np.eye(d)


def test_fit_mle_matches_numpy_biased_estimate():
    X = np.random.default_rng(0).normal(size=(50, 4))
    mean, cov = fit_mle(X)
    np.testing.assert_allclose(mean, X.mean(axis=0))
    np.testing.assert_allclose(cov, np.cov(X, rowvar=False, bias=True))


def test_fit_mle_maximises_the_likelihood():
    X = np.random.default_rng(1).normal(size=(40, 3)) @ np.diag([1.0, 2.0, 0.5])
    mean, cov = fit_mle(X)
    best = multivariate_normal(mean, cov).logpdf(X).sum()
    for scale in (0.9, 1.1):
        assert multivariate_normal(mean, cov * scale).logpdf(X).sum() < best
    assert multivariate_normal(mean + 0.05, cov).logpdf(X).sum() < best


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), d=st.integers(2, 8), data=st.data())
def test_condition_equals_the_closed_form(seed, d, data):
    rng = np.random.default_rng(seed)
    k = data.draw(st.integers(1, d - 1))
    given_idx = rng.permutation(d)[:k]
    mean, cov = rng.normal(size=d), _spd(rng, d)
    values = rng.normal(size=(5, k))
    mu, sigma = condition(mean, cov, given_idx, values)
    free = np.setdiff1d(np.arange(d), given_idx)
    S_ao = cov[np.ix_(free, given_idx)]
    S_oo_inv = np.linalg.inv(cov[np.ix_(given_idx, given_idx)])
    expected_mu = mean[free] + (values - mean[given_idx]) @ (S_ao @ S_oo_inv).T
    expected_sigma = cov[np.ix_(free, free)] - S_ao @ S_oo_inv @ S_ao.T
    np.testing.assert_allclose(mu, expected_mu, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(sigma, expected_sigma, rtol=1e-9, atol=1e-9)


def test_condition_matches_density_ratio():
    """p(a | o) = p(a, o) / p(o): check the conditional density at random points."""
    rng = np.random.default_rng(3)
    mean, cov = rng.normal(size=4), _spd(rng, 4)
    o = np.array([0.3, -0.2])
    mu, sigma = condition(mean, cov, [2, 3], o)
    for a in rng.normal(size=(5, 2)):
        joint = multivariate_normal(mean, cov).logpdf(np.r_[a, o])
        marginal = multivariate_normal(mean[2:], cov[2:, 2:]).logpdf(o)
        assert np.isclose(multivariate_normal(mu, sigma).logpdf(a), joint - marginal)


def test_condition_is_vectorised_over_leading_shape():
    rng = np.random.default_rng(4)
    mean, cov = rng.normal(size=5), _spd(rng, 5)
    values = rng.normal(size=(2, 3, 2))
    mu, _ = condition(mean, cov, [3, 4], values)
    assert mu.shape == (2, 3, 3)
    np.testing.assert_allclose(mu[1, 2], condition(mean, cov, [3, 4], values[1, 2])[0])


def test_conditional_mean_of_table1_is_least_squares_regression():
    """For one Gaussian, eq. 17 is the affine least-squares map from pixels to joints."""
    t1 = load_table1()
    mean, cov = fit_mle(t1.X)
    queries = np.array([[300.0, 150.0], [600.0, 200.0]])
    mu, _ = condition(mean, cov, [6, 7], queries)
    A = np.c_[t1.pixels, np.ones(len(t1))]
    coef, *_ = np.linalg.lstsq(A, t1.joints, rcond=None)
    np.testing.assert_allclose(mu, np.c_[queries, np.ones(2)] @ coef, atol=1e-10)


@pytest.mark.parametrize(
    "args, message",
    [
        ((np.zeros(3), np.eye(3), [3], [0.0]), "distinct indices"),
        ((np.zeros(3), np.eye(3), [0, 0], [0.0, 0.0]), "distinct indices"),
        ((np.zeros(3), np.eye(2), [0], [0.0]), "must agree"),
        ((np.zeros(3), np.eye(3), [0, 1], [0.0]), r"shape \(\.\.\., 2\)"),
        ((np.zeros(2), np.diag([0.0, 1.0]), [0], [0.0]), "not positive definite"),
    ],
)
def test_condition_refuses_bad_input(args, message):
    with pytest.raises(ValueError, match=message):
        condition(*args)


@pytest.mark.parametrize("X", [np.zeros((0, 3)), np.zeros(3), np.array([[1.0, np.nan]])])
def test_fit_mle_refuses_bad_input(X):
    with pytest.raises(ValueError):
        fit_mle(X)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), d=st.integers(1, 8))
def test_log_pdf_equals_scipy(seed, d):
    from gmm_grasp.model.gaussian import log_pdf

    rng = np.random.default_rng(seed)
    mean, cov = rng.normal(size=d), _spd(rng, d)
    X = rng.normal(size=(3, 4, d))
    np.testing.assert_allclose(
        log_pdf(X, mean, cov), multivariate_normal(mean, cov).logpdf(X), rtol=1e-10, atol=1e-10
    )


def test_log_pdf_refuses_non_spd():
    from gmm_grasp.model.gaussian import log_pdf

    with pytest.raises(ValueError, match="not positive definite"):
        log_pdf(np.zeros((1, 2)), np.zeros(2), np.array([[1.0, 2.0], [2.0, 1.0]]))
