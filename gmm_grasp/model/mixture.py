"""Gaussian mixture model fitted by EM (eqs. 2-4) and conditional prediction (GMR, eqs. 17-18).

The paper models the joint density of the sample vector ``x = [a, o]`` (six joint angles in rad,
then pixel x, pixel y in px; eq. 15's order) as a mixture of ``K`` Gaussians (eq. 2)::

    p(x) = Σ_k α_k N(x; μ_k, Σ_k)                                            (eq. 2)

fits it by expectation-maximisation — the E-step computes the responsibilities (eq. 3)::

    r_ik = α_k N(x_i; μ_k, Σ_k) / Σ_j α_j N(x_i; μ_j, Σ_j)                   (eq. 3)

and the M-step re-estimates every component from them (eq. 4)::

    n_k = Σ_i r_ik,   α_k = n_k / n,   μ_k = Σ_i r_ik x_i / n_k,
    Σ_k = Σ_i r_ik (x_i − μ_k)(x_i − μ_k)ᵀ / n_k                             (eq. 4)

— and predicts the joint angles for an observed pixel position ``o`` from the component of
maximum posterior ``p(k | o)`` (end of section 2), each component's prediction being the
Gaussian conditional mean of eq. 17.

**Erratum.** Eq. 4 as printed gives ``μ_k = Σ_i r_ik x_i`` without the ``1/n_k``; that is not a
mean (it scales with the number of samples) and is not the maximiser of the expected
log-likelihood. This module implements ``μ_k = Σ_i r_ik x_i / n_k``.

Numerics — the same formulas as scikit-learn's ``GaussianMixture(covariance_type="full")``, so
that the two agree to rounding from the same start (the test-suite checks 1e-6 after 30
iterations):

* each covariance is factored once per iteration, ``Σ_k = L_k L_kᵀ``; the fitted
  ``precisions_cholesky_[k] = L_k⁻ᵀ`` (upper triangular, ``Σ_k⁻¹ = P_k P_kᵀ``) comes from
  forward substitution on the triangular factor, never from inverting a covariance;
* log-densities are ``−½ (d log 2π + ‖(x − μ_k) P_k‖²) + Σ log diag P_k``, and the E-step
  normalises them with log-sum-exp, so far-away samples do not underflow to 0/0;
* ``reg_covar`` is added to the diagonal of every covariance in every M-step;
* ``n_k`` gets ``10·eps`` added before dividing, so an empty component gives no 0/0;
* ``log_likelihood_[t]`` is the mean log-likelihood of the parameters *entering* iteration t
  (computed in its E-step), which is sklearn's ``lower_bounds_``.

Where this module deliberately differs from scikit-learn:

* ``init="k-means++"`` hard-assigns every sample to its nearest k-means++ seed before the first
  M-step. (sklearn's ``init_params="k-means++"`` gives responsibility only to the K seed points
  themselves, so its initial covariances are ``reg_covar·I``.)
* Degenerate fits warn and carry on (see :class:`DegenerateDataWarning`) where sklearn raises:
  a component left with no responsibility keeps its previous mean and covariance; a covariance
  that is singular to rounding gets a ridge relative to its own diagonal.
* Samples are stored along the last axis and processed in blocks; with K and d small this makes
  an EM iteration several times faster than sklearn's (``benchmarks/bench_gmm.py``).
"""

from __future__ import annotations

import math
import numbers
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_triangular

from gmm_grasp.model.gaussian import condition

__all__ = [
    "ConvergenceWarning",
    "DegenerateDataWarning",
    "GaussianMixture",
    "NotFittedError",
]

_LOG_2PI = math.log(2.0 * math.pi)
_EPS = np.finfo(np.float64).eps
# A component whose summed responsibility n_k falls below this many samples' worth has lost all
# its data (typically every r_ik underflowed to exactly 0). Its M-step estimate would be noise
# divided by ~1e-15, so it keeps its previous mean and covariance instead.
_MIN_NK = 1e-8
# Relative eigenvalue threshold (on the correlation matrix of X) below which X counts as not
# spanning all its dimensions.
_RANK_RTOL = 1e-10
# Relative conditional variance (see _well_factored) below which a covariance counts as
# numerically singular: at 1e-12 about 4 significant digits of it survive rounding. The paper's
# Tables 1 + 2 fitted with 2 components and reg_covar = 1e-6 stay above ~5e-5.
_SINGULAR_RTOL = 1e-12


class ConvergenceWarning(UserWarning):
    """EM stopped at ``max_iter`` before the log-likelihood gain fell below ``tol``."""


class DegenerateDataWarning(UserWarning):
    """The data or the fit is degenerate (duplicate points, n ≤ d, an emptied component, ...).

    The model is still valid (finite, SPD covariances); the warning says which part of it is
    determined by ``reg_covar`` or by the initialisation rather than by the data.
    """


class NotFittedError(ValueError, AttributeError):
    """A method that needs fitted parameters was called before :meth:`GaussianMixture.fit`."""


def _as_rng(random_state) -> np.random.Generator:
    # default_rng passes a Generator through unchanged and seeds a new one from None / int /
    # SeedSequence, so every source of randomness is explicit (no global RNG).
    if isinstance(random_state, np.random.RandomState):
        raise TypeError("random_state must be None, an int or a numpy.random.Generator, not RandomState")
    return np.random.default_rng(random_state)


def _check_X(X: ArrayLike, name: str = "X", n_features: int | None = None) -> NDArray[np.float64]:
    try:
        X = np.asarray(X, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array of shape (n, d): {exc}") from None
    if X.ndim != 2:
        raise ValueError(f"{name} must be 2-D with shape (n, d), got shape {X.shape}")
    if X.shape[0] < 1 or X.shape[1] < 1:
        raise ValueError(f"{name} must have at least one sample and one feature, got shape {X.shape}")
    if n_features is not None and X.shape[1] != n_features:
        raise ValueError(f"{name} has {X.shape[1]} features, but the model was fitted with {n_features}")
    if not np.all(np.isfinite(X)):
        raise ValueError(f"{name} contains NaN or infinity")
    return X


def _cholesky_lower(cov: NDArray[np.float64]) -> NDArray[np.float64] | None:
    try:
        return np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        return None


def _inverse_lower(L: NDArray[np.float64]) -> NDArray[np.float64]:
    """``L⁻¹`` for a stack (K, d, d) of lower-triangular factors, by forward substitution.

    Row i of ``Z = L⁻¹`` solves ``L[i, :i] Z[:i] + L[i, i] Z[i] = e_i``; vectorised over the K
    factors, one step per row. This is what LAPACK's trsm does for ``L Z = I``, written with
    numpy so that the EM loop never calls into scipy's separate BLAS, whose idle threads compete
    with numpy's on a small machine. The result is exactly lower triangular.
    """
    K, d, _ = L.shape
    Z = np.zeros_like(L)
    for i in range(d):
        row = -np.matmul(L[:, i : i + 1, :i], Z[:, :i, :])[:, 0, :]
        row[:, i] += 1.0
        Z[:, i, :] = row / L[:, i, i, None]
    return Z


def _well_factored(L: NDArray[np.float64], cov: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether each Cholesky factor describes a numerically non-singular covariance, shape (K,).

    ``L_jj² / Σ_jj`` is the variance of dimension j left after regressing it on dimensions
    0..j−1, relative to its own variance (1 − R²). It is scale-free, so pixels (px²) and joint
    angles (rad²) are judged alike; below 1e-12 dimension j is numerically a linear function of
    the others and log-densities computed from the factor would be dominated by rounding, even
    though the factorisation itself succeeded.
    """
    var = np.diagonal(cov, axis1=-2, axis2=-1)
    cond_var = np.diagonal(L, axis1=-2, axis2=-1) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = (var > 0) & (cond_var >= _SINGULAR_RTOL * var)
    return ok.all(axis=-1)


def _precision_cholesky(
    covariances: NDArray[np.float64],
) -> tuple[NDArray[np.float64], list[tuple[int, float]]]:
    """Upper-triangular ``P_k = L_k⁻ᵀ`` with ``Σ_k = L_k L_kᵀ``, i.e. ``Σ_k⁻¹ = P_k P_kᵀ``.

    This is scikit-learn's ``precisions_cholesky_`` convention. A covariance that is not
    positive definite, or numerically singular (see :func:`_well_factored`), gets a ridge
    ``t · diag(Σ_k)`` — relative to each dimension's own variance, so mixed units stay balanced
    — with t = 1e-12, 1e-11, ... until it factors well. ``covariances`` is updated in place so
    that it stays consistent with the returned factor. Returns the factors (K, d, d) and the list
    of (component, t) for the components that needed a ridge.
    """
    K, d, _ = covariances.shape
    bumped: list[tuple[int, float]] = []
    # One batched factorisation in the common case; per component only if one of them fails.
    chols = _cholesky_lower(covariances)
    ok = _well_factored(chols, covariances) if chols is not None else np.zeros(K, dtype=bool)
    if not ok.all():
        if chols is None:
            chols = np.empty_like(covariances)
        for k in np.flatnonzero(~ok):
            C = covariances[k]
            L = _cholesky_lower(C)
            if L is not None and _well_factored(L, C):
                chols[k] = L
                continue
            diag = np.diagonal(C).copy()
            # A dimension with zero variance (e.g. duplicate points and reg_covar = 0) borrows
            # the largest variance, or 1 if every dimension is constant.
            base = np.where(diag > 0, diag, diag.max() if diag.max() > 0 else 1.0)
            t = _SINGULAR_RTOL
            while True:
                trial = C + np.diag(t * base)
                L = _cholesky_lower(trial)
                if L is not None and _well_factored(L, trial):
                    break
                t *= 10.0
            covariances[k] = trial
            chols[k] = L
            bumped.append((int(k), t))
    return _inverse_lower(chols).transpose(0, 2, 1), bumped


# Samples are processed in blocks of this many so that the (K·d, block) temporaries of the
# E-step and the (d, block) ones of the M-step stay in cache instead of streaming through memory.
_BLOCK = 8192


def _log_gaussian(
    XT: NDArray[np.float64], means: NDArray[np.float64], prec_chol: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``log N(x_i; μ_k, Σ_k)`` for all components and samples, shape (K, n).

    ``XT`` is the data transposed, (d, n) C-contiguous: with samples along the last axis every
    reduction over d or over K is a sum of contiguous rows, which numpy vectorises, instead of a
    reduction along a short inner axis. All components share one matrix product:
    ``[P_1 … P_K]ᵀ X ᵀ`` is (K·d, n), and ``y_ki = P_kᵀ (x_i − μ_k)`` is the whitened residual, so
    ‖y_ki‖² is the Mahalanobis distance; ``log|Σ_k|^{-1/2} = Σ_j log (P_k)_jj``.
    """
    d, n = XT.shape
    K = means.shape[0]
    PT = prec_chol.transpose(0, 2, 1).reshape(K * d, d)  # rows of P_1ᵀ, ..., P_Kᵀ
    offset = np.einsum("ki,kij->kj", means, prec_chol).reshape(K * d, 1)
    out = np.empty((K, n))
    for s in range(0, n, _BLOCK):
        Y = PT @ XT[:, s : s + _BLOCK]
        Y -= offset
        np.square(Y, out=Y)
        np.sum(Y.reshape(K, d, -1), axis=1, out=out[:, s : s + _BLOCK])
    log_det = np.log(np.diagonal(prec_chol, axis1=1, axis2=2)).sum(axis=1)
    out *= -0.5
    out += (log_det - 0.5 * d * _LOG_2PI)[:, None]
    return out


def _normalise_log(
    weighted: NDArray[np.float64], axis: int = 0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Log-sum-exp over components (``axis``): returns (log Σ_k e^{w_k}, normalised e^{w}).

    ``weighted`` is overwritten with the normalised probabilities. Subtracting the maximum over
    components before exponentiating keeps every exponent ≤ 0, so a sample far from every
    component still gets well-defined responsibilities (eq. 3 computed in log space).
    """
    top = weighted.max(axis=axis, keepdims=True)
    weighted -= top
    np.exp(weighted, out=weighted)
    total = weighted.sum(axis=axis, keepdims=True)
    weighted /= total
    return (top + np.log(total)).reshape(-1), weighted


def _m_step(
    X: NDArray[np.float64],
    XT: NDArray[np.float64],
    resp: NDArray[np.float64],
    reg_covar: float,
    prev_means: NDArray[np.float64] | None,
    prev_covs: NDArray[np.float64] | None,
) -> tuple[NDArray, NDArray, NDArray, NDArray[np.bool_]]:
    """M-step, eq. 4 — erratum: eq. 4's mean lacks 1/n_k; here μ_k = Σ_i r_ik x_i / n_k.

    ``reg_covar`` is added to every covariance's diagonal, as scikit-learn does.

    ``resp`` is (K, n), ``X`` (n, d) and ``XT`` its (d, n) contiguous transpose. Returns weights
    (K,), means (K, d), covariances (K, d, d) and the mask of components that received no
    responsibility (n_k < 1e-8): those keep ``prev_means`` / ``prev_covs``.
    """
    n, d = X.shape
    K = resp.shape[0]
    nk_raw = resp.sum(axis=1)
    nk = nk_raw + 10.0 * _EPS  # as scikit-learn: no 0/0
    means = (resp @ X) / nk[:, None]
    covs = np.zeros((K, d, d))
    diff = np.empty((d, min(n, _BLOCK)))
    weighted = np.empty_like(diff)
    for s in range(0, n, _BLOCK):
        xs = XT[:, s : s + _BLOCK]
        m = xs.shape[1]
        dv, wv = diff[:, :m], weighted[:, :m]
        for k in range(K):
            # Centred form (x − μ_k), not E[xxᵀ] − μμᵀ: pixel coordinates are ~10² px from the
            # origin while some joint-angle variances are ~1e-6 rad², and the uncentred form
            # would lose those to cancellation.
            np.subtract(xs, means[k][:, None], out=dv)
            np.multiply(dv, resp[k, s : s + _BLOCK], out=wv)
            covs[k] += wv @ dv.T
    covs /= nk[:, None, None]
    covs[:, np.arange(d), np.arange(d)] += reg_covar
    collapsed = nk_raw < _MIN_NK
    if collapsed.any() and prev_means is not None:
        means[collapsed] = prev_means[collapsed]
        covs[collapsed] = prev_covs[collapsed]
    # Symmetrise away the last-bit asymmetry between the two operands of the product.
    covs = 0.5 * (covs + covs.transpose(0, 2, 1))
    weights = nk / nk.sum()
    return weights, means, covs, collapsed


def _kmeans_plusplus(
    X: NDArray[np.float64], n_clusters: int, rng: np.random.Generator
) -> tuple[NDArray[np.intp], bool]:
    """Greedy k-means++ seeding (Arthur & Vassilvitskii 2007; 2 + ⌊ln K⌋ trials per centre).

    Returns the indices of the seeds and whether X had fewer distinct points than seeds (the
    remaining seeds are then drawn uniformly and duplicate an earlier one).
    """
    n = X.shape[0]
    trials = 2 + int(math.log(n_clusters))
    seeds = np.empty(n_clusters, dtype=np.intp)
    seeds[0] = rng.integers(n)
    # Exact squared distances (not ‖x‖² + ‖c‖² − 2x·c), so duplicates are at distance 0 exactly
    # and "fewer distinct points than clusters" is detected reliably.
    closest = ((X - X[seeds[0]]) ** 2).sum(axis=1)
    potential = closest.sum()
    short = False
    for c in range(1, n_clusters):
        if potential <= 0.0:
            short = True
            seeds[c] = rng.integers(n)
            continue
        targets = rng.random(trials) * potential
        cand = np.minimum(np.searchsorted(np.cumsum(closest), targets), n - 1)
        dist = ((X[None, :, :] - X[cand][:, None, :]) ** 2).sum(axis=2)
        np.minimum(dist, closest, out=dist)
        pots = dist.sum(axis=1)
        best = int(np.argmin(pots))
        seeds[c] = cand[best]
        closest = dist[best]
        potential = pots[best]
    return seeds, short


def _hard_assignment(X: NDArray[np.float64], centres: NDArray[np.float64]) -> NDArray[np.float64]:
    """One-hot responsibilities (K, n) assigning each sample to its nearest centre (ties: lowest k)."""
    n = X.shape[0]
    K = centres.shape[0]
    dist = np.empty((K, n))
    for k in range(K):
        dist[k] = ((X - centres[k]) ** 2).sum(axis=1)
    resp = np.zeros((K, n))
    resp[dist.argmin(axis=0), np.arange(n)] = 1.0
    return resp


class GaussianMixture:
    """Gaussian mixture with full covariances, fitted by EM (eqs. 2-4), with GMR prediction.

    The M-step is eq. 4 with one correction — erratum: eq. 4's mean lacks 1/n_k; here
    ``μ_k = Σ_i r_ik x_i / n_k``.

    Parameters
    ----------
    n_components : int, default 1
        Number K of Gaussian components ("m" in eq. 2). 1 ≤ K ≤ n.
    max_iter : int, default 100
        Maximum number of EM iterations; one iteration is one E-step (eq. 3) then one M-step
        (eq. 4). 0 keeps the initialisation.
    tol : float, default 1e-6
        EM stops when the gain in mean log-likelihood per sample between two iterations
        satisfies ``abs(gain) < tol`` (scikit-learn's rule). ``tol=0`` runs exactly
        ``max_iter`` iterations.
    reg_covar : float, default 1e-6
        Added to the diagonal of every covariance in every M-step (units: squared units of
        the data, i.e. rad² on the joint dimensions and px² on the pixel dimensions), so that
        every covariance is positive definite even for duplicate points or n ≤ d.
    init : {"k-means++", "random"}, default "k-means++"
        How to compute the starting parameters that are not given explicitly.
        ``"k-means++"``: k-means++ seeds, each sample hard-assigned to its nearest seed, then one
        M-step on that assignment. ``"random"``: uniformly random responsibilities normalised
        per sample, then one M-step.
    weights_init : array (K,), optional
        Starting mixing weights α_k: non-negative, summing to 1.
    means_init : array (K, d), optional
        Starting means. With ``init="k-means++"`` they also serve as the centres of the hard
        assignment from which missing weights / covariances are computed.
    covariances_init : array (K, d, d), optional
        Starting covariances, symmetric positive definite (used as given, without
        ``reg_covar``).
    random_state : None, int or numpy.random.Generator
        Seed for the initialisation; unused when all three ``*_init`` are given.

    Attributes
    ----------
    weights_ : (K,)
    means_ : (K, d)
    covariances_ : (K, d, d)
    precisions_cholesky_ : (K, d, d)
        Upper-triangular ``P_k`` with ``Σ_k⁻¹ = P_k P_kᵀ`` (scikit-learn's convention).
    converged_ : bool
        True if EM stopped because of ``tol``.
    n_iter_ : int
        Number of EM iterations run.
    log_likelihood_ : ndarray (n_iter_,)
        Mean log-likelihood per sample (eq. 2), recorded in each iteration's E-step, i.e. of the
        parameters *before* that iteration's M-step — scikit-learn's ``lower_bounds_``
        convention: ``log_likelihood_[-1]`` equals sklearn's ``lower_bound_``. ``score(X)`` of the
        fitted model is one M-step further and so ≥ ``log_likelihood_[-1]`` (guaranteed by EM's
        monotonicity for ``reg_covar = 0``; the ridge can in principle cost ~reg_covar).
    init_params_ : tuple (weights, means, covariances)
        The starting parameters EM ran from.
    history_ : list of tuples (weights, means, covariances)
        Only with ``fit(X, record_history=True)``: ``history_[0]`` is the initialisation and
        ``history_[t]`` the parameters after iteration t, so ``len(history_) == n_iter_ + 1`` and
        ``history_[-1]`` equals the fitted parameters (the layout ``plots.em_iterations`` expects).
    n_features_in_ : int
        d.

    Notes
    -----
    Degenerate inputs (duplicate points, fewer samples than dimensions, a component that loses
    all its samples) issue a :class:`DegenerateDataWarning` and still give a valid model: a
    component with no responsibility keeps its previous mean and covariance and a weight of
    ~1e-15; a covariance that is singular to rounding despite ``reg_covar`` gets a ridge
    relative to its own diagonal. Not converging within ``max_iter`` (with ``tol > 0``) issues a
    :class:`ConvergenceWarning`.
    """

    def __init__(
        self,
        n_components: int = 1,
        *,
        max_iter: int = 100,
        tol: float = 1e-6,
        reg_covar: float = 1e-6,
        init: str = "k-means++",
        weights_init: ArrayLike | None = None,
        means_init: ArrayLike | None = None,
        covariances_init: ArrayLike | None = None,
        random_state=None,
    ) -> None:
        self.n_components = n_components
        self.max_iter = max_iter
        self.tol = tol
        self.reg_covar = reg_covar
        self.init = init
        self.weights_init = weights_init
        self.means_init = means_init
        self.covariances_init = covariances_init
        self.random_state = random_state

    def __repr__(self) -> str:
        return (
            f"GaussianMixture(n_components={self.n_components}, max_iter={self.max_iter}, "
            f"tol={self.tol}, reg_covar={self.reg_covar}, init={self.init!r})"
        )

    # ------------------------------------------------------------------ validation
    def _check_hyperparameters(self) -> None:
        K = self.n_components
        if isinstance(K, bool) or not isinstance(K, numbers.Integral) or K < 1:
            raise ValueError(f"n_components must be an integer >= 1, got {K!r}")
        m = self.max_iter
        if isinstance(m, bool) or not isinstance(m, numbers.Integral) or m < 0:
            raise ValueError(f"max_iter must be an integer >= 0, got {m!r}")
        for name in ("tol", "reg_covar"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (v >= 0) or not math.isfinite(v):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.init not in ("k-means++", "random"):
            raise ValueError(f"init must be 'k-means++' or 'random', got {self.init!r}")

    def _check_inits(self, d: int):
        K = int(self.n_components)
        weights = means = covs = None
        if self.weights_init is not None:
            weights = np.array(self.weights_init, dtype=np.float64)
            if weights.shape != (K,):
                raise ValueError(f"weights_init must have shape ({K},), got {weights.shape}")
            if not np.all(np.isfinite(weights)) or np.any(weights < 0) or np.any(weights > 1):
                raise ValueError("weights_init must be finite and in [0, 1]")
            if abs(weights.sum() - 1.0) > 1e-8:
                raise ValueError(f"weights_init must sum to 1, got sum {weights.sum()!r}")
            weights /= weights.sum()
        if self.means_init is not None:
            means = np.array(self.means_init, dtype=np.float64)
            if means.shape != (K, d):
                raise ValueError(f"means_init must have shape ({K}, {d}), got {means.shape}")
            if not np.all(np.isfinite(means)):
                raise ValueError("means_init contains NaN or infinity")
        if self.covariances_init is not None:
            covs = np.array(self.covariances_init, dtype=np.float64)
            if covs.shape != (K, d, d):
                raise ValueError(f"covariances_init must have shape ({K}, {d}, {d}), got {covs.shape}")
            if not np.all(np.isfinite(covs)):
                raise ValueError("covariances_init contains NaN or infinity")
            for k in range(K):
                C = covs[k]
                if not np.allclose(C, C.T, rtol=1e-10, atol=1e-12 * max(np.abs(C).max(), 1e-300)):
                    raise ValueError(f"covariances_init[{k}] is not symmetric")
                if _cholesky_lower(C) is None:
                    raise ValueError(f"covariances_init[{k}] is not positive definite")
            covs = 0.5 * (covs + covs.transpose(0, 2, 1))
        return weights, means, covs

    def _check_fitted(self) -> None:
        if not hasattr(self, "precisions_cholesky_"):
            raise NotFittedError(
                "This GaussianMixture instance is not fitted yet; call fit(X) before using it."
            )

    # ------------------------------------------------------------------ fitting
    def _warn_if_rank_deficient(self, X: NDArray[np.float64]) -> None:
        n, d = X.shape
        if n <= d:
            warnings.warn(
                f"X has n = {n} samples in d = {d} dimensions (n <= d): every covariance is singular "
                f"and only reg_covar = {self.reg_covar:g} keeps it positive definite",
                DegenerateDataWarning,
                stacklevel=3,
            )
            return
        centred = X - X.mean(axis=0)
        C = centred.T @ centred / n
        s = np.sqrt(np.diag(C))
        scale = np.abs(X).max(axis=0)
        varying = s > 1e-12 * np.maximum(scale, 1e-300)
        rank = 0
        if varying.any():
            R = C[np.ix_(varying, varying)] / np.outer(s[varying], s[varying])
            rank = int((np.linalg.eigvalsh(R) > _RANK_RTOL * varying.sum()).sum())
        if rank < d:
            what = "all samples are identical" if rank == 0 else "duplicate or collinear samples"
            warnings.warn(
                f"X spans only {rank} of its {d} dimensions ({what}): the covariances are singular "
                f"and only reg_covar = {self.reg_covar:g} keeps them positive definite",
                DegenerateDataWarning,
                stacklevel=3,
            )

    def _initialise(self, X: NDArray[np.float64], rng_source) -> tuple[NDArray, NDArray, NDArray]:
        n, d = X.shape
        K = int(self.n_components)
        weights, means, covs = self._check_inits(d)
        if weights is not None and means is not None and covs is not None:
            return weights, means, covs
        rng = _as_rng(rng_source)
        if self.init == "random":
            resp = rng.uniform(size=(n, K))
            resp /= resp.sum(axis=1, keepdims=True)
            resp = np.ascontiguousarray(resp.T)
            centres = None
        else:
            if means is not None:
                centres = means
            else:
                seeds, short = _kmeans_plusplus(X, K, rng)
                centres = X[seeds]
                if short:
                    warnings.warn(
                        f"X has fewer distinct samples than n_components = {K}: some initial "
                        "components duplicate others",
                        DegenerateDataWarning,
                        stacklevel=3,
                    )
            resp = _hard_assignment(X, centres)
        # A component that received no sample in the assignment starts at its centre with the
        # covariance of the whole data set (+ reg_covar): a neutral, positive-definite guess.
        centred = X - X.mean(axis=0)
        global_cov = centred.T @ centred / n
        global_cov.flat[:: d + 1] += self.reg_covar
        fallback_means = centres if centres is not None else np.broadcast_to(X.mean(axis=0), (K, d))
        fallback_covs = np.broadcast_to(global_cov, (K, d, d))
        w0, m0, c0, empty = _m_step(
            X, np.ascontiguousarray(X.T), resp, self.reg_covar, fallback_means, fallback_covs
        )
        if empty.any():
            warnings.warn(
                f"initial component(s) {np.flatnonzero(empty).tolist()} received no samples; they start "
                "at their centre with the data's overall covariance and a tiny weight",
                DegenerateDataWarning,
                stacklevel=3,
            )
        return (
            w0 if weights is None else weights,
            m0 if means is None else means,
            c0 if covs is None else covs,
        )

    def fit(self, X: ArrayLike, y=None, *, record_history: bool = False) -> GaussianMixture:
        """Fit the mixture to the rows of ``X`` by EM (eqs. 2-4).

        Parameters
        ----------
        X : array (n, d)
            One sample per row, e.g. ``SampleSet.X`` (n, 8) = [joint angles rad, pixel x, y px].
        y : ignored
            For scikit-learn API compatibility.
        record_history : bool, default False
            Store ``history_``: (weights, means, covariances) of the initialisation and after
            every iteration, e.g. to draw the ellipses of each EM step.

        Returns
        -------
        self

        Raises
        ------
        ValueError
            X is not a finite 2-D array with n ≥ 1, n < n_components, a hyperparameter is out of
            range, or an ``*_init`` has the wrong shape / is not SPD / does not sum to 1.
        """
        self._check_hyperparameters()
        X = _check_X(X)
        n, d = X.shape
        K = int(self.n_components)
        if n < K:
            raise ValueError(f"n_components = {K} exceeds the number of samples n = {n}")
        self._warn_if_rank_deficient(X)

        weights, means, covs = self._initialise(X, self.random_state)
        covs = np.array(covs, dtype=np.float64)
        prec_chol, bumped = _precision_cholesky(covs)
        if bumped:
            self._warn_bumped(bumped, stacklevel=2)
        self.init_params_ = (weights.copy(), means.copy(), covs.copy())
        all_bumped: dict[int, float] = {}
        ever_collapsed = np.zeros(K, dtype=bool)

        history = [self.init_params_] if record_history else None
        lls: list[float] = []
        converged = False
        with np.errstate(divide="ignore"):  # a weights_init entry may be exactly 0
            log_w = np.log(weights)
        prev = -np.inf
        XT = np.ascontiguousarray(X.T)  # samples along the last axis, see _log_gaussian
        for _ in range(self.max_iter):
            # E-step (eq. 3) in log space; the mean log-likelihood is that of the current
            # parameters, before the M-step (scikit-learn's lower_bound_ convention).
            weighted = _log_gaussian(XT, means, prec_chol)
            weighted += log_w[:, None]
            log_norm, resp = _normalise_log(weighted)
            ll = float(log_norm.mean())
            # M-step (eq. 4, with 1/n_k in the mean).
            weights, means, covs, collapsed = _m_step(X, XT, resp, self.reg_covar, means, covs)
            ever_collapsed |= collapsed
            prec_chol, bumped = _precision_cholesky(covs)
            for k, r in bumped:
                all_bumped[k] = max(all_bumped.get(k, 0.0), r)
            log_w = np.log(weights)
            lls.append(ll)
            if history is not None:
                history.append((weights.copy(), means.copy(), covs.copy()))
            if abs(ll - prev) < self.tol:
                converged = True
                break
            prev = ll

        self.weights_ = weights
        self.means_ = means
        self.covariances_ = covs
        self.precisions_cholesky_ = prec_chol
        self.converged_ = converged
        self.n_iter_ = len(lls)
        self.log_likelihood_ = np.array(lls)
        self.n_features_in_ = d
        if history is not None:
            self.history_ = history
        elif hasattr(self, "history_"):
            del self.history_

        if ever_collapsed.any():
            warnings.warn(
                f"component(s) {np.flatnonzero(ever_collapsed).tolist()} received (almost) no "
                f"responsibility (n_k < {_MIN_NK:g}) during EM; they kept their previous mean and "
                "covariance and have a weight of ~1e-15. Consider fewer components or another init.",
                DegenerateDataWarning,
                stacklevel=2,
            )
        if all_bumped:
            self._warn_bumped(sorted(all_bumped.items()), stacklevel=2)
        if not converged and self.tol > 0 and self.max_iter > 0:
            warnings.warn(
                f"EM did not converge within max_iter = {self.max_iter} iterations (last gain in mean "
                f"log-likelihood {lls[-1] - (lls[-2] if len(lls) > 1 else -np.inf):.3g} >= tol = "
                f"{self.tol:g}); increase max_iter or tol",
                ConvergenceWarning,
                stacklevel=2,
            )
        return self

    @staticmethod
    def _warn_bumped(bumped, stacklevel: int) -> None:
        detail = ", ".join(f"component {k}: +{r:.0e} x its diagonal" for k, r in bumped)
        warnings.warn(
            "covariance singular or not numerically positive definite despite reg_covar (a "
            f"component resting on <= d points?); a ridge was added to its diagonal ({detail})",
            DegenerateDataWarning,
            stacklevel=stacklevel + 1,
        )

    # ------------------------------------------------------------------ densities
    def _weighted_log_prob(self, X: ArrayLike) -> NDArray[np.float64]:
        """``log α_k + log N(x_i; μ_k, Σ_k)``, shape (K, n)."""
        self._check_fitted()
        X = _check_X(X, n_features=self.means_.shape[1])
        out = _log_gaussian(np.ascontiguousarray(X.T), self.means_, self.precisions_cholesky_)
        with np.errstate(divide="ignore"):
            out += np.log(self.weights_)[:, None]
        return out

    def score_samples(self, X: ArrayLike) -> NDArray[np.float64]:
        """Log-density ``log p(x_i)`` of the mixture (eq. 2) at each row of ``X``, shape (n,)."""
        log_norm, _ = _normalise_log(self._weighted_log_prob(X))
        return log_norm

    def predict_proba(self, X: ArrayLike) -> NDArray[np.float64]:
        """Responsibilities ``r_ik = p(k | x_i)`` (eq. 3), shape (n, K); rows sum to 1."""
        _, resp = _normalise_log(self._weighted_log_prob(X))
        return np.ascontiguousarray(resp.T)

    def score(self, X: ArrayLike, y=None) -> float:
        """Mean log-likelihood per sample, ``mean_i log p(x_i)`` (eq. 2)."""
        return float(self.score_samples(X).mean())

    def _n_parameters(self) -> int:
        """Free parameters: K − 1 weights, K·d means, K·d(d+1)/2 covariance entries."""
        K, d = self.means_.shape
        return int(K - 1 + K * d + K * d * (d + 1) // 2)

    def bic(self, X: ArrayLike) -> float:
        """Bayesian information criterion ``−2 log L + p log n`` (lower is better)."""
        X = _check_X(X)
        return -2.0 * self.score(X) * X.shape[0] + self._n_parameters() * math.log(X.shape[0])

    def aic(self, X: ArrayLike) -> float:
        """Akaike information criterion ``−2 log L + 2p`` (lower is better)."""
        X = _check_X(X)
        return -2.0 * self.score(X) * X.shape[0] + 2 * self._n_parameters()

    # ------------------------------------------------------------------ prediction (GMR)
    def _check_given(self, given: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        d = self.means_.shape[1]
        g = np.asarray(given)
        if g.ndim == 0:
            g = g.reshape(1)
        if g.ndim != 1 or g.size == 0 or not (np.issubdtype(g.dtype, np.integer)):
            raise ValueError(f"given must be a non-empty 1-D sequence of integer indices, got {given!r}")
        g = g.astype(np.intp)
        if g.min() < 0 or g.max() >= d or len(np.unique(g)) != g.size:
            raise ValueError(f"given must be distinct indices in [0, {d}), got {g.tolist()}")
        if g.size == d:
            raise ValueError(f"given lists all {d} dimensions: nothing is left to predict")
        return g, np.setdiff1d(np.arange(d), g)

    def _conditionals(self, given: ArrayLike, values: ArrayLike):
        """Per-component conditional means (K, m, d−k), covariances (K, d−k, d−k) and the log
        posterior ``log w_k N(o; μ_k,o, Σ_k,oo)`` up to a constant (m, K), with the leading shape.
        """
        self._check_fitted()
        g, free = self._check_given(given)
        values = np.asarray(values, dtype=np.float64)
        if values.ndim < 1 or values.shape[-1] != g.size:
            raise ValueError(
                f"values must have shape (..., {g.size}) for {g.size} given dimension(s), got {values.shape}"
            )
        if not np.all(np.isfinite(values)):
            raise ValueError("values contains NaN or infinity")
        lead = values.shape[:-1]
        V = values.reshape(-1, g.size)
        K = self.means_.shape[0]
        m = V.shape[0]
        means = np.empty((K, m, free.size))
        covs = np.empty((K, free.size, free.size))
        log_post = np.empty((m, K))
        with np.errstate(divide="ignore"):
            log_w = np.log(self.weights_)
        for k in range(K):
            mu, S = self.means_[k], self.covariances_[k]
            means[k], covs[k] = condition(mu, S, g, V)  # eqs. 17-18
            # Marginal of the observed block, N(o; μ_o, Σ_oo), via its Cholesky factor.
            L = np.linalg.cholesky(S[np.ix_(g, g)])
            z = solve_triangular(L, (V - mu[g]).T, lower=True, check_finite=False)
            log_post[:, k] = (
                log_w[k]
                - 0.5 * np.einsum("ij,ij->j", z, z)
                - np.log(np.diag(L)).sum()
                - 0.5 * g.size * _LOG_2PI
            )
        return means, covs, log_post, lead

    def conditional_responsibilities(self, given: ArrayLike, values: ArrayLike) -> NDArray[np.float64]:
        """Posterior ``p(k | o) ∝ w_k N(o; μ_k,o, Σ_k,oo)`` of each component given observed
        values ``o`` of the dimensions ``given``.

        Parameters
        ----------
        given : (k,) int
            Indices of the observed dimensions (e.g. ``[6, 7]``: pixel x, pixel y).
        values : (..., k)
            Observed values (px for the pixels); any leading shape.

        Returns
        -------
        (..., K), non-negative, summing to 1 over the last axis.
        """
        _, _, log_post, lead = self._conditionals(given, values)
        _, post = _normalise_log(log_post, axis=1)
        return post.reshape(*lead, -1)

    def predict(
        self,
        given: ArrayLike,
        values: ArrayLike,
        mode: str = "max",
        return_cov: bool = False,
    ):
        """Predict the unobserved dimensions from observed ones (GMR; eqs. 17-18 per component).

        Parameters
        ----------
        given : (k,) int
            Indices of the observed dimensions, e.g. ``[6, 7]`` for the pixels in eq. 15's order.
        values : (..., k)
            Observed values, any leading shape (one query per row); e.g. pixel coordinates in px.
        mode : {"max", "mean"}, default "max"
            ``"max"``: the conditional mean of the component with the highest posterior
            ``p(k | o)`` — the paper's rule (end of section 2). ``"mean"``: the posterior-weighted
            mean ``Σ_k p(k | o) μ*_k`` — standard Gaussian mixture regression.
        return_cov : bool, default False
            Also return covariances. ``"max"``: the chosen component's conditional covariance
            (eq. 18). ``"mean"``: the covariance of the conditional mixture,
            ``Σ_k p_k (C_k + m_k m_kᵀ) − m mᵀ``.

        Returns
        -------
        mean : (..., d − k)
            Conditional means of the remaining dimensions, in increasing index order (the joint
            angles in rad for ``given=[6, 7]``).
        cov : (..., d − k, d − k)
            Only with ``return_cov=True``.
        """
        if mode not in ("max", "mean"):
            raise ValueError(f"mode must be 'max' or 'mean', got {mode!r}")
        means, covs, log_post, lead = self._conditionals(given, values)
        K, m, a = means.shape
        if mode == "max":
            best = np.argmax(log_post, axis=1)
            mean = means[best, np.arange(m)]
            cov = covs[best] if return_cov else None
        else:
            _, post = _normalise_log(log_post, axis=1)
            mean = np.einsum("qk,kqa->qa", post, means)
            cov = None
            if return_cov:
                # Σ_k p_k C_k + Σ_k p_k (m_k − m)(m_k − m)ᵀ: the same as Σ_k p_k (C_k + m_k m_kᵀ)
                # − m mᵀ, without the cancellation between two large terms.
                dev = means - mean[None]
                cov = np.einsum("qk,kab->qab", post, covs)
                cov += np.einsum("qk,kqa,kqb->qab", post, dev, dev)
        mean = mean.reshape(*lead, a)
        if return_cov:
            return mean, cov.reshape(*lead, a, a)
        return mean


def assignment_agreement(responsibilities: ArrayLike, labels: ArrayLike) -> float:
    """Fraction of samples whose most responsible component matches their known label, under the
    best one-to-one matching of components to labels (component numbers are arbitrary).

    ``responsibilities`` (n, K), ``labels`` (n,) integers in [0, K). Exhaustive over the K!
    matchings, which is fine for the handful of components this project uses (K ≤ 6).
    """
    from itertools import permutations

    resp = np.asarray(responsibilities, dtype=float)
    labels = np.asarray(labels)
    K = resp.shape[1]
    if resp.ndim != 2 or labels.shape != (resp.shape[0],) or K > 6:
        raise ValueError(
            f"need responsibilities (n, K <= 6) and labels (n,), got {resp.shape}, {labels.shape}"
        )
    best = resp.argmax(axis=1)
    return max(float(np.mean(np.asarray(perm)[best] == labels)) for perm in permutations(range(K)))
