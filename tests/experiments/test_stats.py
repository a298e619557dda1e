"""Tests for gmm_grasp.experiments.stats: Wilson and Clopper-Pearson intervals, bands over seeds."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest

from gmm_grasp.experiments.stats import bands, clopper_pearson_interval, wilson_interval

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


# --------------------------------------------------------------------------- bands over seeds
def test_bands_per_group_and_column_in_order_of_appearance_leave_nan_out():
    rng = np.random.default_rng(0)
    t = pd.DataFrame(
        {
            "g": ["b"] * 30 + ["a"] * 20,
            "x": rng.normal(2.0, 1.0, 50),
            "ok": rng.random(50) < 0.3,
        }
    )
    t.loc[3, "x"] = np.nan
    out = bands(t, ["x", "ok"], ["g"], percentiles=(10, 90), confidence=0.9)
    assert list(zip(out.g, out.quantity)) == [("b", "x"), ("b", "ok"), ("a", "x"), ("a", "ok")]
    row = out.iloc[0]
    x = t.x[:30].dropna().to_numpy()
    assert (
        row.n == 29 and row["mean"] == pytest.approx(x.mean()) and row["std"] == pytest.approx(x.std(ddof=1))
    )
    assert row.p10 == pytest.approx(np.percentile(x, 10)) and row.p90 == pytest.approx(np.percentile(x, 90))
    assert row["median"] == pytest.approx(np.median(x))
    half = 1.6448536269514722 * x.std(ddof=1) / np.sqrt(29)  # z of a 90 % interval
    assert (row.low, row.high) == pytest.approx((x.mean() - half, x.mean() + half))
    assert out.iloc[3]["mean"] == pytest.approx(t.ok[30:].mean())  # booleans as fractions
    whole = bands(t, ["x"])
    assert list(whole.columns[:2]) == ["quantity", "n"] and whole.n.iloc[0] == 49
    with pytest.raises(ValueError, match="no column"):
        bands(t, ["y"])
    with pytest.raises(ValueError, match="confidence"):
        bands(t, ["x"], confidence=1.0)
