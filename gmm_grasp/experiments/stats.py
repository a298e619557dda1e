"""Binomial confidence intervals for success rates, and bands over Monte Carlo seeds.

Two standard 95 % intervals, vectorised over arrays of k and n:

* :func:`wilson_interval` — the Wilson score interval (Wilson 1927): the set of p for which the
  normal-approximation score test does not reject, centred on (k + z²/2) / (n + z²); good
  coverage on average even for small n and k near 0 or n (it equals
  ``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``);
* :func:`clopper_pearson_interval` — the Clopper-Pearson "exact" interval (1934) from the beta
  quantiles of the binomial tail: never below the nominal coverage, hence conservative (it equals
  ``proportion_ci(method="exact")``).

For the paper's 60 test points, a measured 75 % (45 of 60) has a Wilson interval of about
[63 %, 84 %]: differences of a few points between success rates are within the noise.

:func:`bands` is the one summary over seeds used by every table of the experiments: per group,
the mean, the spread across seeds (standard deviation, percentiles, median) and a confidence
interval of the mean.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtri
from scipy.stats import beta

__all__ = ["bands", "clopper_pearson_interval", "wilson_interval"]


def bands(
    table: pd.DataFrame,
    columns: Iterable[str],
    by: Iterable[str] = (),
    *,
    percentiles: tuple[float, float] = (5.0, 95.0),
    confidence: float = 0.95,
) -> pd.DataFrame:
    """Bands over seeds: per group of ``by`` (rows of ``table`` are seeds) and column of ``columns``.

    Returns
    -------
    DataFrame, long, one row per group and column (groups in the order they first appear,
    columns in the order given): the ``by`` columns, ``quantity`` (the column), ``n`` (seeds with a
    value: NaN is left out, booleans count as 0 / 1), ``mean``, ``std`` (across seeds, ddof 1),
    ``p<lo>``, ``median``, ``p<hi>`` (the ``percentiles``, linear interpolation) and ``low`` /
    ``high``: the normal-approximation ``confidence`` interval of the mean, mean ± z · std / √n.
    """
    cols, keys = list(columns), list(by)
    missing = [c for c in cols + keys if c not in table.columns]
    if missing:
        raise ValueError(f"the table has no column(s) {', '.join(missing)}")
    if isinstance(confidence, bool) or not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    lo, hi = percentiles
    z = float(ndtri(0.5 + confidence / 2))
    values = table[keys + cols].astype({c: float for c in cols})
    if not keys:  # one group: the whole table
        values = values.assign(_all=0)
    grouped = values.groupby(keys or ["_all"], sort=False)
    parts = []
    for i, c in enumerate(cols):
        g = grouped[c]
        part = pd.DataFrame(
            {
                "n": g.count(),
                "mean": g.mean(),
                "std": g.std(ddof=1),
                f"p{lo:g}": g.quantile(lo / 100.0),
                "median": g.median(),
                f"p{hi:g}": g.quantile(hi / 100.0),
            }
        )
        half = z * part["std"] / np.sqrt(part["n"])
        part["low"], part["high"] = part["mean"] - half, part["mean"] + half
        part = part.reset_index()
        parts.append(part.assign(quantity=c, _group=np.arange(len(part)), _column=i))
    out = pd.concat(parts, ignore_index=True).sort_values(["_group", "_column"], kind="stable")
    head = keys + ["quantity"]
    return out[head + [c for c in out.columns if c not in head and not c.startswith("_")]].reset_index(
        drop=True
    )


def _check(k: ArrayLike, n: ArrayLike, confidence: float):
    k_arr = np.asarray(k)
    n_arr = np.asarray(n)
    for name, a in (("k", k_arr), ("n", n_arr)):
        if a.dtype == np.bool_ or not (np.issubdtype(a.dtype, np.integer) or _integral(a)):
            raise ValueError(f"{name} must be integer counts, got {a!r}")
    k_arr, n_arr = np.broadcast_arrays(k_arr.astype(float), n_arr.astype(float))
    if np.any(n_arr < 1):
        raise ValueError(f"n must be >= 1 (no interval for zero trials), got {np.asarray(n).tolist()}")
    if np.any((k_arr < 0) | (k_arr > n_arr)):
        raise ValueError(f"k must lie in [0, n], got k={np.asarray(k).tolist()}, n={np.asarray(n).tolist()}")
    if isinstance(confidence, bool) or not (0.0 < float(confidence) < 1.0):
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    return k_arr, n_arr, float(confidence)


def _integral(a: np.ndarray) -> bool:
    return np.issubdtype(a.dtype, np.floating) and bool(np.all(np.isfinite(a) & (a == np.round(a))))


def _out(lo: NDArray[np.float64], hi: NDArray[np.float64]):
    if lo.ndim == 0:
        return float(lo), float(hi)
    return lo, hi


def wilson_interval(k: ArrayLike, n: ArrayLike, confidence: float = 0.95):
    """Wilson score interval for a binomial proportion.

    ``(k + z²/2) / (n + z²) ± z / (n + z²) · sqrt(k (n − k) / n + z² / 4)`` with z the
    ``(1 + confidence) / 2`` standard-normal quantile (1.96 for 95 %).

    Parameters
    ----------
    k, n : int or integer arrays (broadcast), 0 <= k <= n, n >= 1
        Successes and trials.
    confidence : float in (0, 1), default 0.95

    Returns
    -------
    (low, high): floats for scalar input, else arrays of the broadcast shape; proportions in [0, 1].
    """
    k, n, confidence = _check(k, n, confidence)
    z = ndtri(0.5 + confidence / 2.0)
    z2 = z * z
    centre = (k + z2 / 2.0) / (n + z2)
    half = z / (n + z2) * np.sqrt(k * (n - k) / n + z2 / 4.0)
    lo = np.clip(centre - half, 0.0, 1.0)
    hi = np.clip(centre + half, 0.0, 1.0)
    lo = np.where(k == 0, 0.0, lo)
    hi = np.where(k == n, 1.0, hi)
    return _out(lo, hi)


def clopper_pearson_interval(k: ArrayLike, n: ArrayLike, confidence: float = 0.95):
    """Clopper-Pearson ("exact") interval for a binomial proportion.

    ``low = B⁻¹(α/2; k, n − k + 1)`` (0 if k = 0) and ``high = B⁻¹(1 − α/2; k + 1, n − k)``
    (1 if k = n), with α = 1 − confidence and B⁻¹ the beta quantile.

    Parameters and returns as :func:`wilson_interval`.
    """
    k, n, confidence = _check(k, n, confidence)
    alpha = 1.0 - confidence
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = np.where(k == 0, 0.0, beta.ppf(alpha / 2.0, np.maximum(k, 1e-300), n - k + 1))
        hi = np.where(k == n, 1.0, beta.ppf(1.0 - alpha / 2.0, k + 1, np.maximum(n - k, 1e-300)))
    return _out(np.asarray(lo, float), np.asarray(hi, float))
