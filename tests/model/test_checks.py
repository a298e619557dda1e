"""Tests for gmm_grasp.model.checks, the one input validation of the model layer.

The point of one module is that the same bad input gets the same answer from every model entry
point; the last tests check exactly that across gaussian, mixture and niw.
"""

import warnings

import numpy as np
import pytest

from gmm_grasp.data import load_table1
from gmm_grasp.model import checks
from gmm_grasp.model.gaussian import condition, fit_mle
from gmm_grasp.model.mixture import GaussianMixture
from gmm_grasp.model.niw import NormalInverseWishart


# ----------------------------------------------------------------------------- scalars
@pytest.mark.parametrize("value", [1, 2.5, np.float32(3.0), np.int64(4), np.array(5.0)])
def test_real_scalar_accepts_numbers(value):
    assert checks.real_scalar("x", value) == float(value)


@pytest.mark.parametrize("value", [True, np.bool_(False), "1.0", None, [1.0], np.zeros(2), np.nan, np.inf])
def test_real_scalar_refuses_non_numbers_and_non_finite(value):
    with pytest.raises(ValueError, match="^x must be"):
        checks.real_scalar("x", value)


def test_positive_nonnegative_and_integer_scalars():
    assert checks.positive_scalar("kappa", 1e-300) == 1e-300
    with pytest.raises(ValueError, match=r"kappa must be > 0 \(why\), got 0.0"):
        checks.positive_scalar("kappa", 0.0, " (why)")
    assert checks.nonnegative_scalar("tol", 0) == 0.0
    with pytest.raises(ValueError, match="tol must be a finite number >= 0"):
        checks.nonnegative_scalar("tol", -1e-9)
    assert checks.integer_scalar("n", np.int32(3), 1) == 3
    for bad in (0, 2.0, True, "3"):
        with pytest.raises(ValueError, match="n must be an integer >= 1"):
            checks.integer_scalar("n", bad, 1)


def test_as_generator_passes_generators_through_and_refuses_the_legacy_rng():
    rng = np.random.default_rng(0)
    assert checks.as_generator(rng) is rng
    assert checks.as_generator(3).integers(100) == np.random.default_rng(3).integers(100)
    with pytest.raises(TypeError, match="RandomState"):
        checks.as_generator(np.random.RandomState(0))
    with pytest.raises(TypeError):
        checks.as_generator(1.5)


# ----------------------------------------------------------------------------- arrays
def test_float_array_and_readonly_copy():
    np.testing.assert_array_equal(checks.float_array("a", [1, 2]), [1.0, 2.0])
    with pytest.raises(ValueError, match="a contains NaN or infinity"):
        checks.float_array("a", [1.0, np.inf])
    assert np.isinf(checks.float_array("a", [np.inf], allow_inf=True)).all()
    with pytest.raises(ValueError, match="a contains NaN"):
        checks.float_array("a", [np.nan], allow_inf=True)
    with pytest.raises(ValueError, match="complex"):
        checks.float_array("a", [1j])
    with pytest.raises(TypeError, match="a must be a numeric array"):
        checks.float_array("a", [{"x": 1}])
    source = np.arange(3.0)
    frozen = checks.readonly_copy("a", source)
    assert not frozen.flags.writeable and source.flags.writeable
    source[0] = 9.0
    assert frozen[0] == 0.0


def test_samples_uses_sklearn_validation_and_names_the_argument():
    X = checks.samples("X", [[1, 2], [3, 4]])
    assert X.dtype == np.float64 and X.shape == (2, 2)
    assert checks.samples("X", np.zeros((0, 3)), min_samples=0).shape == (0, 3)
    for bad, message in [
        (np.zeros(3), "(?s)X must be a finite array of samples.*Reshape your data"),
        (np.zeros((0, 3)), r"0 sample\(s\)"),
        ([[1.0, np.nan]], "Input X contains NaN"),
    ]:
        with pytest.raises(ValueError, match=message):
            checks.samples("X", bad)
    with pytest.raises(ValueError, match=r"X must have shape \(n, 3\)"):
        checks.samples("X", np.zeros((2, 2)), n_features=3)


def test_index_list():
    g, free = checks.index_list("given", (6, 7), 8)
    np.testing.assert_array_equal(g, [6, 7])
    np.testing.assert_array_equal(free, np.arange(6))
    g, free = checks.index_list("given", np.int64(2), 3)  # a single index
    np.testing.assert_array_equal(g, [2])
    g, free = checks.index_list("given", [2, 0], 4)  # order kept, free sorted
    np.testing.assert_array_equal(g, [2, 0])
    np.testing.assert_array_equal(free, [1, 3])


def test_weight_vector_keeps_normalised_weights_bit_for_bit():
    w = np.array([0.45, 0.35, 0.20])
    assert w.sum() == 1.0
    np.testing.assert_array_equal(checks.weight_vector("w", w, 3), w)
    nearly = np.array([0.5, 0.5 + 1e-10])
    np.testing.assert_allclose(checks.weight_vector("w", nearly, 2).sum(), 1.0, rtol=0, atol=1e-15)


def test_symmetric_matrices_and_spd_matrix():
    A = np.array([[2.0, 1.0], [1.0 + 1e-14, 2.0]])  # asymmetric by rounding only
    S = checks.symmetric_matrices("A", A, (2, 2))
    np.testing.assert_array_equal(S, S.T)
    exact = np.array([[2.0, 1.0], [1.0, 2.0]])
    np.testing.assert_array_equal(checks.symmetric_matrices("A", exact, (2, 2)), exact)
    with pytest.raises(ValueError, match=r"A\[1\] is not symmetric"):
        checks.symmetric_matrices("A", np.stack([exact, [[1.0, 0.5], [0.0, 1.0]]]), (2, 2, 2))
    with pytest.raises(ValueError, match=r"A must have shape \(2, 2\)"):
        checks.symmetric_matrices("A", np.eye(3), (2, 2))
    with pytest.raises(ValueError, match="A must be positive definite"):
        checks.spd_matrix("A", np.ones((2, 2)), 2)


# ----------------------------------------------------------------------------- one answer everywhere
def _entry_points():
    """The three ways of conditioning on pixels, each a function (given, values) -> anything."""
    X = load_table1().X
    mean, cov = fit_mle(X)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mixture = GaussianMixture(1).fit(X)
    niw = NormalInverseWishart.vague(mean).posterior(X)
    return {
        "gaussian.condition": lambda g, v: condition(mean, cov, g, v),
        "GaussianMixture.regress": lambda g, v: mixture.regress(g, v),
        "GaussianMixture.condition": lambda g, v: mixture.condition(g, v),
        "NormalInverseWishart.predict": lambda g, v: niw.predict(g, v),
    }


ENTRY_POINTS = _entry_points()

BAD_QUERIES = [
    ([6.0, 7.0], [[300.0, 150.0]]),  # float indices
    ([True, False], [[300.0, 150.0]]),  # boolean mask instead of indices
    ([6, 6], [[300.0, 150.0]]),  # duplicate
    ([8], [[300.0]]),  # out of range
    ([-1], [[300.0]]),  # negative
    ([], np.zeros((1, 0))),  # empty
    (list(range(8)), np.zeros((1, 8))),  # nothing left to predict
    ([6, 7], [[300.0, np.nan]]),  # NaN query
    ([6, 7], [[np.inf, 150.0]]),  # infinite query
    ([6, 7], [[300.0, 150.0, 1.0]]),  # wrong width
    ([6, 7], 300.0),  # a scalar
]


@pytest.mark.parametrize("given_idx, values", BAD_QUERIES)
def test_every_entry_point_refuses_the_same_input_with_the_same_message(given_idx, values):
    messages = {}
    for name, call in ENTRY_POINTS.items():
        with pytest.raises(ValueError) as info:
            call(given_idx, values)
        messages[name] = str(info.value)
    assert len(set(messages.values())) == 1, messages


def test_every_entry_point_accepts_the_same_good_input():
    for call in ENTRY_POINTS.values():
        call((6, 7), np.array([[300.0, 150.0], [600.0, 200.0]]))
        call(np.array([7, 6]), [150.0, 300.0])
