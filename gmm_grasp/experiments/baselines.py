"""Baselines for the pixel → joint map, and how they fare on chapter 6's test (chapter 8).

The paper compares its improved model only with its original one. This module adds the obvious
alternatives, each a scikit-learn regressor from pixels (n, 2) px to joint angles (n, 6) rad
(``fit(pixels, joints)`` returns self, ``predict(pixels)``; ``sklearn.base.clone`` works):

* :class:`GPRBaseline` — Gaussian-process regression, the kernel chosen by marginal likelihood;
* :class:`GMRBaseline` — Gaussian mixture regression with our EM, the number of components by BIC;
* :class:`KNNBaseline` — distance-weighted k-nearest-neighbour interpolation;
* :class:`OracleIK` — no learning at all: the calibrated camera's back-projection of the pixel and
  the UR3's analytic inverse kinematics (:func:`gmm_grasp.robot.ik.ur3_ik`), the best any
  pixel → joint learner could do with this camera;
* and the paper's :class:`~gmm_grasp.model.improved.ImprovedModel` itself.

Every model gets the same samples: the demonstrations (Table 1) and the self-taught samples a seed's
run accepted (:func:`fit_on_samples`: the improved model keeps the two apart — its trained
component from the demonstrations, its new-area posterior from the rest — every other model is
fitted on all of them together).

The registry of models (labels, colours, factories) is :mod:`gmm_grasp.experiments.models`; how
they fare on chapter 6's test is :mod:`gmm_grasp.experiments.comparison`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.exceptions import ConvergenceWarning as SklearnConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import (
    RBF,
    ConstantKernel,
    Kernel,
    Matern,
    RationalQuadratic,
    WhiteKernel,
)
from sklearn.neighbors import KNeighborsRegressor
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

from gmm_grasp.model import checks
from gmm_grasp.model.improved import ImprovedModel
from gmm_grasp.model.mixture import GaussianMixtureRegressor
from gmm_grasp.robot.ik import ur3_ik
from gmm_grasp.robot.kinematics import tool_yaw
from gmm_grasp.sim.layout import Layout

__all__ = [
    "DEFAULT_KNN_NEIGHBOURS",
    "GMRBaseline",
    "GPRBaseline",
    "KNNBaseline",
    "OracleIK",
    "default_gpr_kernels",
    "fit_on_samples",
]

#: Default k of :class:`KNNBaseline`: three neighbours span a triangle of the pixel plane, the
#: fewest that interpolate in both pixel directions.
DEFAULT_KNN_NEIGHBOURS: int = 3


class _Regressor(RegressorMixin, BaseEstimator):
    """Shared plumbing: multi-output tags and the (n, p) / (n, q) validation of ImprovedModel."""

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags

    def _validate_fit(self, X: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        self._y_ndim = y.ndim
        Y = y.reshape(len(y), -1)
        self.n_targets_ = Y.shape[1]
        return X, Y

    def _validate_predict(self, X: ArrayLike) -> NDArray[np.float64]:
        check_is_fitted(self, "n_targets_")
        return validate_data(self, X, reset=False, dtype=np.float64)

    def _output(self, pred: NDArray[np.float64]) -> NDArray[np.float64]:
        return pred[:, 0] if self._y_ndim == 1 else pred


# --------------------------------------------------------------------------- Gaussian process
def default_gpr_kernels() -> dict[str, Kernel]:
    """The candidate kernels of :class:`GPRBaseline`, each ``C · k + White`` on standardised pixels:
    ``"rbf"`` (squared exponential), ``"matern32"``, ``"matern52"`` and ``"rational_quadratic"``,
    every hyperparameter starting at 1 with scikit-learn's default bounds."""
    return {
        "rbf": ConstantKernel() * RBF() + WhiteKernel(),
        "matern32": ConstantKernel() * Matern(nu=1.5) + WhiteKernel(),
        "matern52": ConstantKernel() * Matern(nu=2.5) + WhiteKernel(),
        "rational_quadratic": ConstantKernel() * RationalQuadratic() + WhiteKernel(),
    }


class GPRBaseline(_Regressor):
    """Gaussian-process regression from pixels to joint angles, the kernel chosen by marginal likelihood.

    The pixels are standardised (each coordinate to mean 0, standard deviation 1 over the fitted
    samples), the joint angles normalised per joint by scikit-learn (``normalize_y``); one
    :class:`~sklearn.gaussian_process.GaussianProcessRegressor` per candidate kernel is fitted
    (hyperparameters by maximising the log marginal likelihood, summed over the six joints, which
    share the kernel), and the candidate with the largest optimised log marginal likelihood is kept.

    Parameters
    ----------
    kernels : mapping name -> Kernel, sequence of Kernel, or None
        Candidates; default :func:`default_gpr_kernels` (RBF, Matérn 3/2, Matérn 5/2, rational
        quadratic, each × a constant + a white-noise kernel). A single kernel with
        ``optimizer=None`` reproduces scikit-learn's GP with that kernel fixed.
    n_restarts_optimizer : int >= 0, default 0
        Extra optimiser starts per candidate, drawn from the hyperparameters' bounds with
        ``random_state``. 0: one deterministic start from each kernel's initial hyperparameters
        (on chapter 6's seeds 0-9, 1 or 2 restarts found the same optimum of every candidate).
    optimizer : "fmin_l_bfgs_b" or None
        None keeps the kernels' hyperparameters as given (then every candidate is evaluated at them).
    alpha : float, default 1e-10
        Added to the kernel matrix's diagonal (scikit-learn's jitter; the white kernel models the
        joints' noise).
    random_state : int, default 0
        Seeds the restarts, so fits are deterministic.

    Attributes
    ----------
    x_mean_, x_scale_ : (2,) px
        The standardisation of the pixels.
    gp_ : GaussianProcessRegressor
        The chosen, fitted GP (on standardised pixels).
    kernel_ : Kernel
        Its fitted kernel.
    kernel_name_ : str
        Its name (a key of ``kernels``, or ``"kernel<i>"`` for a sequence).
    log_marginal_likelihood_ : float
        Its log marginal likelihood at the fitted hyperparameters.
    candidates_ : DataFrame
        One row per candidate: name, kernel (fitted, as text), log_marginal_likelihood, chosen.
    convergence_warnings_ : list of str
        scikit-learn's ConvergenceWarnings raised while fitting (a hyperparameter at its bound —
        e.g. the white noise at its 1e-5 floor); caught, not re-issued, because every candidate
        is fitted on every call and the marginal likelihood, not the optimiser, decides.
    """

    def __init__(
        self,
        kernels: Mapping[str, Kernel] | Sequence[Kernel] | None = None,
        *,
        n_restarts_optimizer: int = 0,
        optimizer: str | None = "fmin_l_bfgs_b",
        alpha: float = 1e-10,
        random_state: int = 0,
    ) -> None:
        self.kernels = kernels
        self.n_restarts_optimizer = n_restarts_optimizer
        self.optimizer = optimizer
        self.alpha = alpha
        self.random_state = random_state

    def _candidates(self) -> dict[str, Kernel]:
        if self.kernels is None:
            return default_gpr_kernels()
        if isinstance(self.kernels, Kernel):
            return {"kernel0": self.kernels}
        if isinstance(self.kernels, Mapping):
            cands = dict(self.kernels)
        else:
            cands = {f"kernel{i}": k for i, k in enumerate(self.kernels)}
        if not cands or not all(isinstance(k, Kernel) for k in cands.values()):
            raise ValueError(
                "kernels must be None, a Kernel, or a non-empty mapping / sequence of "
                f"sklearn.gaussian_process.kernels.Kernel, got {self.kernels!r}"
            )
        return cands

    def fit(self, X: ArrayLike, y: ArrayLike) -> GPRBaseline:
        """Fit every candidate to pixels X (n, 2) px and joints y (n, 6) rad; keep the best."""
        checks.integer_scalar("n_restarts_optimizer", self.n_restarts_optimizer, 0)
        cands = self._candidates()
        X, Y = self._validate_fit(X, y)
        self.x_mean_ = X.mean(axis=0)
        scale = X.std(axis=0)
        self.x_scale_ = np.where(scale > 0, scale, 1.0)
        Xs = (X - self.x_mean_) / self.x_scale_
        rows, fitted, caught_all = [], [], []
        for name, kernel in cands.items():
            gp = GaussianProcessRegressor(
                kernel=clone(kernel),
                alpha=self.alpha,
                optimizer=self.optimizer,
                n_restarts_optimizer=self.n_restarts_optimizer,
                normalize_y=True,
                random_state=self.random_state,
            )
            # One BLAS thread: the matrices are tiny (n ~ 20-50) and L-BFGS-B's many small BLAS
            # calls spent most of their time waking threads — 6x slower with OpenBLAS's 2 threads
            # on a loaded 2-core machine (0.4-0.6 s instead of 0.07 s per fit of 4 candidates).
            with warnings.catch_warnings(record=True) as caught, threadpool_limits(1, user_api="blas"):
                warnings.simplefilter("always", SklearnConvergenceWarning)
                gp.fit(Xs, Y)
            for w in caught:
                if issubclass(w.category, SklearnConvergenceWarning):
                    caught_all.append(f"{name}: {w.message}")
                else:
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            lml = float(gp.log_marginal_likelihood_value_)
            rows.append({"name": name, "kernel": str(gp.kernel_), "log_marginal_likelihood": lml})
            fitted.append(gp)
        lmls = np.array([r["log_marginal_likelihood"] for r in rows])
        if not np.any(np.isfinite(lmls)):
            raise ValueError("no candidate kernel gave a finite log marginal likelihood")
        best = int(np.nanargmax(np.where(np.isfinite(lmls), lmls, -np.inf)))
        self.gp_ = fitted[best]
        self.kernel_ = self.gp_.kernel_
        self.kernel_name_ = rows[best]["name"]
        self.log_marginal_likelihood_ = float(lmls[best])
        self.candidates_ = pd.DataFrame(rows).assign(chosen=lambda d: d.index == best)
        self.convergence_warnings_ = caught_all
        return self

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        """Posterior mean joints (n, 6) rad for pixels X (n, 2) px."""
        X = self._validate_predict(X)
        pred = self.gp_.predict((X - self.x_mean_) / self.x_scale_)
        return self._output(np.asarray(pred, dtype=float).reshape(len(X), -1))


# --------------------------------------------------------------------------- Gaussian mixture regression
class GMRBaseline(_Regressor):
    """Gaussian mixture regression on all samples, K chosen by BIC among 1 ... K_max.

    Each candidate is :class:`~gmm_grasp.model.mixture.GaussianMixtureRegressor` (our EM on the
    joint samples x = [a, o], full covariances, prediction by conditioning on the pixels, eqs.
    17-18); the K with the lowest BIC of the joint samples wins.

    K_max is limited by the sample count: a component needs at least ``min_samples_per_component``
    samples (default d + 1 = 9 for the 8-D sample vector: the fewest for which its covariance can
    be non-singular without the ridge), so ``K_max = min(max_components, n // that)``. An 8-D
    full-covariance component has 8 + 36 = 44 free parameters, so BIC's penalty is 44 · ln n per
    component; with Table 1's 12 samples and a run's ~6 self-taught ones (n ≈ 18, K_max = 2) a
    second component costs ~130 in BIC and **K = 1 wins**: a single Gaussian fitted to both areas
    together (the affine least-squares map over both). More components need far more samples.

    Parameters
    ----------
    max_components : int >= 1, default 4
    min_samples_per_component : int >= 1 or None
        Default d + 1.
    mode : {"max", "mean"}, default "max"
        The mixture's prediction rule (:meth:`GaussianMixture.regress`).
    reg_covar, max_iter : passed to the mixture.
    random_state : int, default 0
        Seeds EM's k-means++ initialisation: fits are deterministic.

    Attributes
    ----------
    n_components_ : int
        The chosen K.
    k_max_ : int
    bic_ : dict K -> float
        BIC of every candidate.
    regressor_ : GaussianMixtureRegressor
        The chosen, fitted model.
    fit_warnings_ : list of str
        Warnings from EM (degenerate components, non-convergence) of any candidate; caught and
        kept here, not re-issued, since the candidates that do not win are exploratory.
    """

    def __init__(
        self,
        max_components: int = 4,
        *,
        min_samples_per_component: int | None = None,
        mode: str = "max",
        reg_covar: float = 1e-6,
        max_iter: int = 200,
        random_state: int = 0,
    ) -> None:
        self.max_components = max_components
        self.min_samples_per_component = min_samples_per_component
        self.mode = mode
        self.reg_covar = reg_covar
        self.max_iter = max_iter
        self.random_state = random_state

    def fit(self, X: ArrayLike, y: ArrayLike) -> GMRBaseline:
        """Fit K = 1 ... K_max mixtures to [y, X] (joints rad, pixels px) and keep the lowest BIC."""
        kmax = checks.integer_scalar("max_components", self.max_components, 1)
        X, Y = self._validate_fit(X, y)
        n, d = len(X), X.shape[1] + Y.shape[1]
        per = d + 1 if self.min_samples_per_component is None else self.min_samples_per_component
        per = checks.integer_scalar("min_samples_per_component", per, 1)
        self.k_max_ = max(1, min(kmax, n // per))
        Z = np.hstack([Y, X])
        self.bic_, fits, self.fit_warnings_ = {}, {}, []
        for K in range(1, self.k_max_ + 1):
            reg = GaussianMixtureRegressor(
                K,
                mode=self.mode,
                reg_covar=self.reg_covar,
                max_iter=self.max_iter,
                random_state=self.random_state,
            )
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                reg.fit(X, Y)
            self.fit_warnings_ += [f"K={K}: {w.message}" for w in caught]
            self.bic_[K] = float(reg.mixture_.bic(Z))
            fits[K] = reg
        self.n_components_ = min(self.bic_, key=self.bic_.get)
        self.regressor_ = fits[self.n_components_]
        return self

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        """Joints (n, 6) rad for pixels X (n, 2) px, from the chosen mixture."""
        X = self._validate_predict(X)
        return self._output(self.regressor_.predict(X).reshape(len(X), -1))


# --------------------------------------------------------------------------- nearest neighbours
class KNNBaseline(_Regressor):
    """Distance-weighted k-nearest-neighbour interpolation in the pixel plane.

    :class:`~sklearn.neighbors.KNeighborsRegressor` with ``weights="distance"``: the joints of the
    k nearest samples (Euclidean distance in px, both pixel axes share one unit, so no
    standardisation), weighted by 1 / distance (a query on a sample returns that sample's joints).

    Parameters
    ----------
    n_neighbors : int >= 1, default :data:`DEFAULT_KNN_NEIGHBOURS` (3)
        Capped at the number of samples.

    Attributes
    ----------
    knn_ : KNeighborsRegressor
    """

    def __init__(self, n_neighbors: int = DEFAULT_KNN_NEIGHBOURS) -> None:
        self.n_neighbors = n_neighbors

    def fit(self, X: ArrayLike, y: ArrayLike) -> KNNBaseline:
        k = checks.integer_scalar("n_neighbors", self.n_neighbors, 1)
        X, Y = self._validate_fit(X, y)
        self.knn_ = KNeighborsRegressor(n_neighbors=min(k, len(X)), weights="distance").fit(X, Y)
        return self

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        """Joints (n, 6) rad for pixels X (n, 2) px."""
        X = self._validate_predict(X)
        return self._output(np.asarray(self.knn_.predict(X), dtype=float).reshape(len(X), -1))


# --------------------------------------------------------------------------- the oracle
class OracleIK(_Regressor):
    """The best any pixel → joint learner could do with this camera: back-projection + analytic IK.

    For a pixel, the grasp a demonstration would make if the camera were exact: the block centre
    is where the **calibrated** camera (``layout.camera``) sees the pixel on the block-top plane
    (``layout.block_top_z``: the camera is calibrated to, and renders, the block's top centre),
    lowered by half an edge to ``layout.block_centre_z``; the tool point (TCP,
    ``layout.tcp_offset`` along the tool axis) is put there with the tool **vertical** (tool axis
    (0, 0, −1), as every demonstration within 0.3°) and the tool's **yaw** — tool0's x axis, finger
    0, projected on the table — at the demonstrations' yaw (Table 1 keeps it constant in the base
    frame: −98.1° with a spread below 0.1°, i.e. wrist 3 ≈ base + 8.1°; the kinematic executor's
    capture table was measured at that yaw). :func:`gmm_grasp.robot.ik.ur3_ik` then gives the
    joints of that flange pose on the branch nearest the reference configuration. The flange's
    height is therefore ``block_centre_z + tcp_offset`` = the demonstrations' mean flange height,
    and the flange lies exactly above the TCP.

    ``fit`` ignores the pairing of the samples: it only reads their joints for the reference
    branch (their mean, unless ``reference`` is given) and the yaw (their circular mean tool yaw,
    unless ``tool_yaw`` is given). Unreachable poses give NaN joints (the platforms report
    ``"physics error"``); none occur in the work area.

    Parameters
    ----------
    layout : Layout, optional
        The cell (camera, heights, gripper length); default ``Layout.from_demonstrations()``.
    reference : (6,) rad, optional
    tool_yaw : float rad, optional

    Attributes
    ----------
    layout_ : Layout
    reference_ : (6,) rad
    tool_yaw_ : float, rad
    """

    def __init__(
        self,
        layout: Layout | None = None,
        *,
        reference: ArrayLike | None = None,
        tool_yaw: float | None = None,
    ) -> None:
        self.layout = layout
        self.reference = reference
        self.tool_yaw = tool_yaw

    def fit(self, X: ArrayLike, y: ArrayLike) -> OracleIK:
        """Read the reference branch and the tool yaw from the joints y (n, 6) rad (module docstring)."""
        X, Y = self._validate_fit(X, y)
        if Y.shape[1] != 6:
            raise ValueError(f"OracleIK predicts the UR3's 6 joints; y has {Y.shape[1]} column(s)")
        self.layout_ = Layout.from_demonstrations() if self.layout is None else self.layout
        if self.reference is None:
            self.reference_ = Y.mean(axis=0)
        else:
            ref = checks.float_array("reference", self.reference)
            if ref.shape != (6,):
                raise ValueError(f"reference must be 6 joint angles (rad), got shape {ref.shape}")
            self.reference_ = ref
        if self.tool_yaw is None:
            yaw = tool_yaw(Y)
            self.tool_yaw_ = float(np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean()))
        else:
            self.tool_yaw_ = checks.real_scalar("tool_yaw", self.tool_yaw)
        return self

    def grasp_poses(self, X: ArrayLike) -> NDArray[np.float64]:
        """Flange poses (n, 4, 4) (UR base frame, m) of the centred vertical grasp of pixels X (n, 2)."""
        check_is_fitted(self, "layout_")
        X = np.atleast_2d(np.asarray(X, dtype=float))
        L = self.layout_
        xy = L.camera.backproject(X, L.block_top_z)[:, :2]
        c, s = math.cos(self.tool_yaw_), math.sin(self.tool_yaw_)
        T = np.zeros((len(X), 4, 4))
        # columns: x = (c, s, 0) at the yaw, z = (0, 0, -1) down, y = z × x = (s, -c, 0)
        T[:, :3, :3] = [[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]]
        T[:, :2, 3] = xy
        T[:, 2, 3] = L.block_centre_z + L.tcp_offset
        T[:, 3, 3] = 1.0
        return T

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        """Joints (n, 6) rad of the centred vertical grasp of pixels X (n, 2) px (NaN if unreachable)."""
        X = self._validate_predict(X)
        return self._output(ur3_ik(self.grasp_poses(X), self.reference_))


# --------------------------------------------------------------------------- fitting on a seed's samples
def fit_on_samples(
    model: Any,
    demo_pixels: ArrayLike,
    demo_joints: ArrayLike,
    new_pixels: ArrayLike | None = None,
    new_joints: ArrayLike | None = None,
) -> Any:
    """A fitted clone of ``model`` given the demonstrations and the self-taught samples.

    An :class:`ImprovedModel` is ``fit`` to the demonstrations (its trained component) and
    ``partial_fit`` with the new samples (its new-area posterior, eq. 20) — exactly the model a
    self-taught run ends with. Any other estimator is ``fit`` to all samples stacked
    (demonstrations first). ``model`` itself is not modified.
    """
    est = clone(model)
    dp, dj = np.asarray(demo_pixels, float), np.asarray(demo_joints, float)
    npx = np.empty((0, 2)) if new_pixels is None else np.asarray(new_pixels, float).reshape(-1, dp.shape[1])
    nj = (
        np.empty((0, dj.shape[1]))
        if new_joints is None
        else np.asarray(new_joints, float).reshape(-1, dj.shape[1])
    )
    if len(npx) != len(nj):
        raise ValueError(f"new_pixels ({len(npx)} rows) and new_joints ({len(nj)} rows) must pair up")
    if isinstance(est, ImprovedModel):
        est.fit(dp, dj)
        return est.partial_fit(npx, nj) if len(npx) else est
    return est.fit(np.vstack([dp, npx]), np.vstack([dj, nj]))
