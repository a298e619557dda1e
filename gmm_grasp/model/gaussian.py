"""A single multivariate Gaussian: maximum-likelihood fit (eqs. 13-14) and conditioning (eqs. 15-18).

The paper's "Gaussian process model" is, in the form it actually uses, one joint Gaussian over
the sample vector ``x = [a, o]`` (six joint angles, then pixel x, pixel y; eq. 15). Fitting it is
the sample mean and covariance (eqs. 13-14); predicting joint angles for a new observation
``o*`` is Gaussian conditioning (eqs. 16-18), whose mean is affine in ``o*``.

The paper writes the covariance as ``K + σ_n² I``; since eq. 14 sets that whole sum equal to the
sample covariance, the two terms are never separated and this module works with the sum
``Σ = K + σ_n² I`` directly.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import cho_factor, cho_solve


def fit_mle(X: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Maximum-likelihood mean and covariance of the rows of ``X`` (eqs. 13-14).

    Parameters
    ----------
    X : array (n, d)
        One sample per row, e.g. ``SampleSet.X`` with d = 8.

    Returns
    -------
    mean : (d,)
    cov : (d, d)
        Divided by ``n``, not ``n - 1``: eq. 14 is derived by setting the likelihood's
        derivatives to zero, which gives the biased ML estimate. (The choice does not change the
        conditional mean of eq. 17, which is invariant to scaling the covariance.)
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[0] < 1:
        raise ValueError(f"X must have shape (n, d) with n >= 1, got {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("X contains NaN or infinity")
    mean = X.mean(axis=0)
    centred = X - mean
    cov = centred.T @ centred / X.shape[0]
    return mean, cov


def condition(
    mean: ArrayLike, cov: ArrayLike, given: ArrayLike, values: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Distribution of the unobserved dimensions given observed ones (eqs. 16-18).

    With the observed block ``o`` = ``given`` and the rest ``a``::

        μ*_a = μ_a + Σ_ao Σ_oo⁻¹ (o* − μ_o)          (eq. 17)
        Σ*_aa = Σ_aa − Σ_ao Σ_oo⁻¹ Σ_oa              (eq. 18)

    ``Σ_oo⁻¹`` is never formed: a Cholesky factorisation of ``Σ_oo`` is solved against both
    right-hand sides.

    Parameters
    ----------
    mean : (d,)
    cov : (d, d), symmetric positive definite on the ``given`` block
    given : (k,) int
        Indices of the observed dimensions (e.g. ``[6, 7]`` for the pixels of eq. 15's order).
    values : (..., k)
        Observed values; any leading shape (one query per row).

    Returns
    -------
    mean_out : (..., d − k)
        Conditional means of the remaining dimensions, in increasing index order.
    cov_out : (d − k, d − k)
        Conditional covariance; the same for every query (it does not depend on ``o*``).
    """
    mean = np.asarray(mean, dtype=float)
    cov = np.asarray(cov, dtype=float)
    d = mean.shape[0]
    if mean.ndim != 1 or cov.shape != (d, d):
        raise ValueError(f"mean (d,) and cov (d, d) must agree, got {mean.shape} and {cov.shape}")
    given = np.asarray(given, dtype=int).ravel()
    if given.size == 0 or len(set(given.tolist())) != given.size or given.min() < 0 or given.max() >= d:
        raise ValueError(f"given must be distinct indices in [0, {d}), got {given.tolist()}")
    free = np.setdiff1d(np.arange(d), given)
    values = np.asarray(values, dtype=float)
    if values.shape[-1:] != (given.size,):
        raise ValueError(f"values must have shape (..., {given.size}), got {values.shape}")
    try:
        factor = cho_factor(cov[np.ix_(given, given)], lower=True)
    except np.linalg.LinAlgError:
        raise ValueError("the covariance of the observed dimensions is not positive definite") from None
    cross = cov[np.ix_(free, given)]  # Σ_ao
    gain = cho_solve(factor, cross.T).T  # Σ_ao Σ_oo⁻¹, shape (d-k, k)
    mean_out = mean[free] + (values - mean[given]) @ gain.T
    cov_out = cov[np.ix_(free, free)] - gain @ cross.T
    return mean_out, (cov_out + cov_out.T) / 2


def log_pdf(X: ArrayLike, mean: ArrayLike, cov: ArrayLike) -> NDArray[np.float64]:
    """Log-density of a multivariate normal at the rows of ``X`` (eqs. 8-9 with the normaliser fixed).

    ``log N(x; μ, Σ) = −½ [D log 2π + log|Σ| + (x − μ)ᵀ Σ⁻¹ (x − μ)]``, computed from the Cholesky
    factor ``Σ = L Lᵀ``: ``log|Σ| = 2 Σ log L_ii`` and the quadratic form is ``‖L⁻¹(x − μ)‖²``
    (one triangular solve, no inverse). The paper's eq. 8 prints the one-dimensional normaliser
    ``1/√(2π|Σ|)``; the D-dimensional one is ``1/√((2π)^D |Σ|)`` (see the errata).

    Parameters
    ----------
    X : (..., D)
    mean : (D,)
    cov : (D, D) symmetric positive definite

    Returns
    -------
    (...,) log-densities
    """
    from scipy.linalg import solve_triangular

    X = np.asarray(X, dtype=float)
    mean = np.asarray(mean, dtype=float)
    cov = np.asarray(cov, dtype=float)
    D = mean.shape[0]
    if X.shape[-1:] != (D,) or cov.shape != (D, D):
        raise ValueError(
            f"X (..., {D}), mean ({D},) and cov ({D}, {D}) must agree; got {X.shape}, {cov.shape}"
        )
    try:
        L = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        raise ValueError("cov is not positive definite") from None
    centred = (X - mean).reshape(-1, D)
    z = solve_triangular(L, centred.T, lower=True)
    quad = np.sum(z**2, axis=0).reshape(X.shape[:-1])
    log_det = 2.0 * np.sum(np.log(np.diag(L)))
    return -0.5 * (D * np.log(2 * np.pi) + log_det + quad)
