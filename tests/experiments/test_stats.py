"""Tests for gmm_grasp.experiments.stats: Wilson and Clopper-Pearson intervals."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binomtest

from gmm_grasp.experiments.stats import clopper_pearson_interval, wilson_interval

CASES = [(k, n) for n in (1, 2, 7, 12, 60, 200) for k in sorted({0, 1, n // 3, n // 2, n - 1, n})]


@pytest.mark.parametrize("k,n", CASES)
def test_intervals_match_scipy_binomtest(k, n):
    for confidence in (0.95, 0.8):
        ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
        np.testing.assert_allclose(
            wilson_interval(k, n, confidence), (ci.low, ci.high), rtol=1e-12, atol=1e-14
        )
        ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="exact")
        np.testing.assert_allclose(
            clopper_pearson_interval(k, n, confidence), (ci.low, ci.high), rtol=1e-9, atol=1e-12
        )


def test_known_values():
    # 0 of 10: Wilson upper 0.2775, Clopper-Pearson upper 1 - 0.025^(1/10) = 0.3085
    assert wilson_interval(0, 10)[1] == pytest.approx(0.27754, abs=1e-5)
    assert clopper_pearson_interval(0, 10) == pytest.approx((0.0, 1 - 0.025**0.1))
    assert clopper_pearson_interval(10, 10) == pytest.approx((0.025**0.1, 1.0))
    # the paper's 45 of 60 (75 %)
    lo, hi = wilson_interval(45, 60)
    assert (round(lo, 3), round(hi, 3)) == (0.628, 0.842)
    lo, hi = wilson_interval(30, 60)
    assert lo + hi == pytest.approx(1.0)  # symmetric about 1/2


def test_intervals_are_vectorised_and_nested():
    k = np.array([0, 5, 30, 60])
    lo_w, hi_w = wilson_interval(k, 60)
    lo_c, hi_c = clopper_pearson_interval(k, 60)
    assert lo_w.shape == (4,) and np.all(lo_w <= k / 60) and np.all(k / 60 <= hi_w)
    inner = slice(1, 3)  # 0 < k < n: Clopper-Pearson is the wider one (not at k = 0 or n)
    assert np.all(lo_c[inner] <= lo_w[inner]) and np.all(hi_w[inner] <= hi_c[inner])
    assert isinstance(wilson_interval(3, 10)[0], float)


@pytest.mark.parametrize(
    "k,n,conf,match",
    [
        (5, 4, 0.95, "k must lie"),
        (-1, 4, 0.95, "k must lie"),
        (0, 0, 0.95, "n must be"),
        (1.5, 4, 0.95, "integer"),
        (True, 4, 0.95, "integer"),
        (1, 4, 1.0, "confidence"),
        (1, 4, 0, "confidence"),
    ],
)
def test_bad_input_is_refused(k, n, conf, match):
    for f in (wilson_interval, clopper_pearson_interval):
        with pytest.raises(ValueError, match=match):
            f(k, n, conf)
