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
    with pytest.raises(ValueError, match="summing to 1"):
        sample_mixture([0.5, 0.5, 0.5], m, c, 5, np.random.default_rng(0))
