"""Tests for gmm_grasp.model.synthetic: the draws follow the mixture they were asked for."""

import numpy as np
import pytest

from gmm_grasp.model.synthetic import sample_mixture, teaching_mixture


def test_samples_follow_the_mixture():
    w, m, c = teaching_mixture()
    X, labels = sample_mixture(w, m, c, 60000, np.random.default_rng(0))
    assert X.shape == (60000, 2)
    np.testing.assert_allclose(np.bincount(labels) / len(labels), w, atol=0.01)
    for k in range(3):
        Xk = X[labels == k]
        np.testing.assert_allclose(Xk.mean(axis=0), m[k], atol=0.03)
        np.testing.assert_allclose(np.cov(Xk, rowvar=False), c[k], atol=0.04)


def test_same_seed_same_draws():
    w, m, c = teaching_mixture()
    a, _ = sample_mixture(w, m, c, 10, np.random.default_rng(5))
    b, _ = sample_mixture(w, m, c, 10, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)


def test_bad_weights_are_refused():
    _, m, c = teaching_mixture()
    with pytest.raises(ValueError, match="weights must sum to 1"):
        sample_mixture([0.5, 0.5, 0.5], m, c, 5, np.random.default_rng(0))
    with pytest.raises(ValueError, match="finite and in"):
        sample_mixture([1.5, -0.25, -0.25], m, c, 5, np.random.default_rng(0))


def test_sample_mixture_is_the_mixture_sampler():
    """One sampler: the same draws as GaussianMixture.sample of the same parameters."""
    from gmm_grasp.model.mixture import GaussianMixture

    w, m, c = teaching_mixture()
    X, labels = sample_mixture(w, m, c, 50, np.random.default_rng(3))
    Y, ylabels = GaussianMixture.from_parameters(w, m, c).sample(50, random_state=np.random.default_rng(3))
    np.testing.assert_array_equal(X, Y)
    np.testing.assert_array_equal(labels, ylabels)


def test_draws_are_those_of_the_documented_recipe():
    """Component by rng.choice, then μ + L z: the recipe chapter 2's teaching data was drawn with."""
    w, m, c = teaching_mixture()
    rng = np.random.default_rng(0)
    labels = rng.choice(3, size=400, p=w)
    z = rng.standard_normal((400, 2))
    expected = m[labels] + np.einsum("nij,nj->ni", np.linalg.cholesky(c)[labels], z)
    X, got = sample_mixture(w, m, c, 400, np.random.default_rng(0))
    np.testing.assert_array_equal(X, expected)
    np.testing.assert_array_equal(got, labels)
