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

:func:`baseline_experiment` tests them on **the same 60 points and the same Monte Carlo seeds as
chapter 6** (it runs :func:`gmm_grasp.experiments.success.experiment_lanes` and reuses its test
points, observed pixels, blocks and cells), so its ``"improved"`` rows equal chapter 6's.
:func:`sample_efficiency` runs the self-taught loop with termination disabled and refits every
model on Table 1 + the first k accepted samples, k = 0 ... 30.

Randomness of the test trials
-----------------------------
On the plain platform a trial has no randomness. On the perturbed one, execution draws joint
noise and the tool pixel's detection noise. Every model here draws them from **the same state of
the seed's stream**: the state in which chapter 6's improved model executed its test grasps (the
seed's :class:`~numpy.random.SeedSequence` spawned as in ``experiment_lanes``; the perturbed
platform's test stream, after the placement, the observation and the original model's trials).
So the result is deterministic, the ``"improved"`` rows reproduce chapter 6's, and all models face
identical noise (common random numbers: differences between models are the models' doing). The
replay is checked against the blocks and pixels ``experiment_lanes`` stored.
"""

from __future__ import annotations

import copy
import math
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields, replace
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

from gmm_grasp.data import SampleSet, load_table1
from gmm_grasp.experiments.stats import wilson_interval
from gmm_grasp.experiments.success import (
    PLATFORMS,
    ExperimentConfig,
    _config,
    _outcome_arrays,
    _points_frame,
    _within,
    experiment_lanes,
)
from gmm_grasp.model import _checks
from gmm_grasp.model.improved import ImprovedModel, ImprovedModelStack
from gmm_grasp.model.mixture import GaussianMixtureRegressor
from gmm_grasp.robot.ik import ur3_ik
from gmm_grasp.robot.kinematics import tool_yaw
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.platform import Outcomes

__all__ = [
    "DEFAULT_KNN_NEIGHBOURS",
    "BaselineResult",
    "GMRBaseline",
    "GPRBaseline",
    "KNNBaseline",
    "OracleIK",
    "SampleEfficiencyResult",
    "baseline_experiment",
    "default_gpr_kernels",
    "default_models",
    "fit_on_samples",
    "sample_efficiency",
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
        _checks.integer_scalar("n_restarts_optimizer", self.n_restarts_optimizer, 0)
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
        kmax = _checks.integer_scalar("max_components", self.max_components, 1)
        X, Y = self._validate_fit(X, y)
        n, d = len(X), X.shape[1] + Y.shape[1]
        per = d + 1 if self.min_samples_per_component is None else self.min_samples_per_component
        per = _checks.integer_scalar("min_samples_per_component", per, 1)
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
        k = _checks.integer_scalar("n_neighbors", self.n_neighbors, 1)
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
            ref = _checks.float_array("reference", self.reference)
            if ref.shape != (6,):
                raise ValueError(f"reference must be 6 joint angles (rad), got shape {ref.shape}")
            self.reference_ = ref
        if self.tool_yaw is None:
            yaw = tool_yaw(Y)
            self.tool_yaw_ = float(np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean()))
        else:
            self.tool_yaw_ = _checks.real_scalar("tool_yaw", self.tool_yaw)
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


def default_models(config: ExperimentConfig | None = None, layout: Layout | None = None) -> dict[str, Any]:
    """The models of chapter 8: ``"improved"`` (with ``config``'s prior strengths and mode, as in
    chapter 6), ``"gpr"``, ``"gmr"``, ``"knn"`` and ``"oracle"`` (on ``layout``)."""
    c = ExperimentConfig() if config is None else config
    return {
        "improved": ImprovedModel(c.prior_mean_strength, c.prior_cov_strength, c.mode),
        "gpr": GPRBaseline(),
        "gmr": GMRBaseline(),
        "knn": KNNBaseline(),
        "oracle": OracleIK(layout),
    }


# --------------------------------------------------------------------------- executing on a seed's platforms
def _setup(config, overrides, platforms, demos, layout, models):
    """What :func:`baseline_experiment` and :func:`sample_efficiency` both start from: the
    configuration, the checked platforms, the demonstrations, the cell and the checked models."""
    config = _config(config, overrides)
    names = _check_platforms(platforms)
    demos = load_table1() if demos is None else demos
    layout = Layout.from_demonstrations(demos) if layout is None else layout
    models = _check_models(default_models(config, layout) if models is None else models)
    return config, names, demos, layout, models


def _check_platforms(platforms: Iterable[str]) -> tuple[str, ...]:
    names = (platforms,) if isinstance(platforms, str) else tuple(platforms)
    if not names or any(p not in PLATFORMS for p in names) or len(set(names)) != len(names):
        raise ValueError(f"platforms must be distinct names among {PLATFORMS}, got {platforms!r}")
    return names


def _check_models(models: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(models, Mapping) or not models:
        raise ValueError("models must be a non-empty mapping name -> estimator")
    for name, m in models.items():
        if not isinstance(name, str) or not hasattr(m, "fit") or not hasattr(m, "predict"):
            raise ValueError(f"models[{name!r}] must be an estimator with fit and predict, got {m!r}")
    return dict(models)


class _TestTrials:
    """Execute arbitrary joints at the test points of every seed of an ``experiment_lanes`` run, on
    one platform, each seed from the stream state its improved model's tests drew from."""

    def __init__(self, ex, platform: str) -> None:
        self.ex, self.name = ex, platform
        k = PLATFORMS.index(platform)
        plats = ex.platforms[platform]
        t = ex.tests[("original", platform)]
        self.block_xy, self.seen = t["block_xy"], t["block_pixel"]  # (S, n, 2)
        self.shared = bool(getattr(plats[0], "is_deterministic", False)) and all(p is plats[0] for p in plats)
        self.states: list[Any] = []
        if self.shared:
            return
        for i, seed in enumerate(ex.seeds.tolist()):
            # the stream layout of experiment_lanes: 5 per seed, test trials of platform k at 3 + k
            gen = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(5)[3 + k])
            xy = plats[i].place_blocks(ex.test_pixels[i], gen)
            seen = plats[i].observe_blocks(xy, gen)
            if not (np.array_equal(xy, self.block_xy[i]) and np.array_equal(seen, self.seen[i])):
                raise RuntimeError(
                    f"replaying seed {seed}'s {platform} test stream did not reproduce its blocks: "
                    "experiment_lanes' stream layout changed; update baselines._TestTrials"
                )
            plats[i].execute(t["predicted"][i], xy, seen, gen)
            self.states.append(copy.deepcopy(gen.bit_generator.state))

    def _gen(self, i: int) -> np.random.Generator:
        gen = np.random.default_rng()
        gen.bit_generator.state = copy.deepcopy(self.states[i])
        return gen

    def execute(self, joints: NDArray[np.float64], index: NDArray[np.intp]) -> dict[str, NDArray]:
        """Execute ``joints`` (m, n, 6) at the test points of seeds ``index`` (m,) -> outcome arrays (m, n, ...)."""
        m, n = joints.shape[:2]
        plats = self.ex.platforms[self.name]
        xy, seen = self.block_xy[index], self.seen[index]
        if self.shared:
            # a deterministic platform draws nothing from its generator (Platform protocol)
            out = plats[0].execute(
                joints.reshape(-1, 6), xy.reshape(-1, 2), seen.reshape(-1, 2), np.random.default_rng(0)
            )
        else:
            parts = [
                plats[i].execute(joints[j], xy[j], seen[j], self._gen(i))
                for j, i in enumerate(index.tolist())
            ]
            out = Outcomes(
                **{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Outcomes)}
            )
        return _outcome_arrays(out, joints, m, n)


_RATE_COLUMNS = ("success_rate", "within_rate", "mean_delta_d_mm", "mean_true_delta_d_mm", "n_unreachable")


def _rates(t: dict[str, NDArray], acceptance_mm: float) -> dict[str, NDArray]:
    """Per-row (leading axis) success rate, Δd-within rate, mean observed and true Δd."""
    dd, tdd = t["delta_d"], t["true_delta_d"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows (every pose unreachable)
        return {
            "success_rate": t["success"].mean(axis=1),
            "within_rate": _within(dd, acceptance_mm).mean(axis=1),
            "mean_delta_d_mm": np.nanmean(dd, axis=1),
            "mean_true_delta_d_mm": np.nanmean(tdd, axis=1),
            "n_unreachable": np.sum(~np.all(np.isfinite(t["predicted"]), axis=-1), axis=1),
        }


def summarize_rates(
    table: pd.DataFrame,
    by: list[str],
    n_test: int,
    confidence: float = 0.95,
    pct: tuple[float, float] = (5.0, 95.0),
) -> pd.DataFrame:
    """Mean, percentiles over seeds and a pooled Wilson interval of the success rate per group
    (e.g. ``by=["model", "platform"]``) of a table with ``success_rate``, ``within_rate``,
    ``mean_delta_d_mm`` and ``n_samples`` per seed; seeds with a NaN rate are left out."""
    lo, hi = pct
    rows = []
    for key, g in table.groupby(by, sort=False):
        g = g[np.isfinite(g["success_rate"])]
        if g.empty:
            continue
        k = int(round(float((g["success_rate"] * n_test).sum())))
        n = n_test * len(g)
        w = wilson_interval(k, n, confidence)
        rows.append(
            dict(zip(by, key if isinstance(key, tuple) else (key,)))
            | {
                "n_seeds": len(g),
                "success_mean": g["success_rate"].mean(),
                f"success_p{lo:g}": g["success_rate"].quantile(lo / 100),
                f"success_p{hi:g}": g["success_rate"].quantile(hi / 100),
                "success_pooled_wilson_low": float(w[0]),
                "success_pooled_wilson_high": float(w[1]),
                "within_mean": g["within_rate"].mean(),
                "mean_delta_d_mm": g["mean_delta_d_mm"].mean(),
                "n_samples_mean": g["n_samples"].mean(),
            }
        )
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- the baseline table
@dataclass(frozen=True, eq=False)
class BaselineResult:
    """Every model on chapter 6's test, seed by seed.

    Attributes
    ----------
    table : DataFrame
        One row per (seed, model, platform): seed, model, platform, n_samples (demonstrations +
        the seed's self-taught samples the model was given), n_new_samples, success_rate,
        within_rate (Δd < acceptance radius), mean_delta_d_mm (observed, eq. 22),
        mean_true_delta_d_mm (simulator truth), n_unreachable (test points with NaN joints).
    points : DataFrame or None
        Per-point records (columns of :meth:`ExperimentResult.points`) for the success maps.
    fit_seconds : dict model -> float
        Wall time fitting and predicting each model over all seeds.
    n_test : int
    config : ExperimentConfig
    elapsed_s : float
    """

    table: pd.DataFrame
    points: pd.DataFrame | None
    fit_seconds: dict[str, float]
    n_test: int
    config: ExperimentConfig
    elapsed_s: float

    def summary(
        self, confidence: float = 0.95, percentiles: tuple[float, float] = (5.0, 95.0)
    ) -> pd.DataFrame:
        """Per (model, platform): seeds, mean success and its percentiles over seeds, the Wilson
        interval of all seeds' test trials pooled, mean Δd-within rate, mean Δd, mean samples."""
        return summarize_rates(self.table, ["model", "platform"], self.n_test, confidence, percentiles)


def baseline_experiment(
    seeds: int | Iterable[int],
    config: ExperimentConfig | None = None,
    *,
    layout: Layout | None = None,
    demos: SampleSet | None = None,
    models: Mapping[str, Any] | None = None,
    platforms: Iterable[str] = PLATFORMS,
    keep_points: bool = True,
    **overrides: Any,
) -> BaselineResult:
    """Every model on the same test points, seeds and samples as chapter 6 (module docstring).

    Parameters
    ----------
    seeds : int or iterable of int
        An int n means seeds 0 ... n − 1, as :func:`~gmm_grasp.experiments.monte_carlo.monte_carlo`.
    config : ExperimentConfig, optional
        As chapter 6 (keyword ``overrides`` replace fields).
    layout, demos : optional
        The cell and the demonstrations (default: derived from Table 1).
    models : mapping name -> estimator, optional
        Default :func:`default_models` (``config``'s improved model, GPR, GMR, k-NN, the oracle).
        Each is fitted per seed by :func:`fit_on_samples` on the demonstrations + that seed's
        accepted self-taught samples, and predicts from the observed block pixels.
    platforms : names among ("plain", "perturbed")
    keep_points : bool
        Keep the per-point records.

    Returns
    -------
    BaselineResult
    """
    t0 = time.perf_counter()
    config, names, demos, layout, models = _setup(config, overrides, platforms, demos, layout, models)
    ex = experiment_lanes(seeds, config, layout, demos)
    S, n = ex.test_pixels.shape[:2]
    trials = {p: _TestTrials(ex, p) for p in names}
    q = ex.stack.n_targets
    new = [ex.stack.added_samples(i) for i in range(S)]
    n_new = np.array([len(x) for x in new])
    fit_seconds, tables, points = {}, [], []
    every = np.arange(S)
    for mname, model in models.items():
        tm = time.perf_counter()
        pred = {p: np.empty((S, n, 6)) for p in names}
        with threadpool_limits(1, user_api="blas"):  # tiny matrices: see GPRBaseline.fit
            for i in range(S):
                est = fit_on_samples(model, demos.pixels, demos.joints, new[i][:, q:], new[i][:, :q])
                for p in names:
                    pred[p][i] = est.predict(trials[p].seen[i])
        fit_seconds[mname] = time.perf_counter() - tm
        for p in names:
            t = trials[p].execute(pred[p], every)
            tables.append(
                pd.DataFrame(
                    {"seed": ex.seeds, "model": mname, "platform": p, "n_samples": len(demos) + n_new}
                    | {"n_new_samples": n_new}
                    | _rates(t, ex.acceptance_mm)
                )
            )
            if keep_points:
                points.append(
                    _points_frame(
                        mname,
                        p,
                        ex.test_pixels,
                        t,
                        ex.acceptance_mm,
                        seeds=ex.seeds,
                        trained_area=ex.trained_area,
                    )
                )
    table = pd.concat(tables, ignore_index=True)
    return BaselineResult(
        table=table,
        points=pd.concat(points, ignore_index=True) if keep_points else None,
        fit_seconds=fit_seconds,
        n_test=n,
        config=config,
        elapsed_s=time.perf_counter() - t0,
    )


# --------------------------------------------------------------------------- sample efficiency
@dataclass(frozen=True, eq=False)
class SampleEfficiencyResult:
    """Success against the number of self-taught samples, per seed and model.

    Attributes
    ----------
    table : DataFrame
        One row per (seed, model, platform, k): seed, model, platform, k (self-taught samples
        given), n_samples (k + demonstrations), n_collected (accepted samples the seed's run
        collected), available (k <= n_collected; otherwise the rates are NaN), success_rate,
        within_rate, mean_delta_d_mm, mean_true_delta_d_mm, n_unreachable.
    runs : DataFrame
        One row per seed: seed, n_tries, n_collected, chapter6_n_new (the samples after which
        chapter 6's run, with its κ, terminated: the first k of both runs are the same samples).
    timings : DataFrame
        One row per model: n_calls (fits, each followed by its predictions on every platform; 1
        for the improved model's batched stack), seconds (total), ms_per_call; and a row
        ``"execute"``: the trials of one (seed, k, model, platform) each.
    max_tries : int
    n_test : int
    config : ExperimentConfig
        The configuration as given (chapter 6's); the run used ``max_tries`` and an unreachable κ.
    elapsed_s : float
    """

    table: pd.DataFrame
    runs: pd.DataFrame
    timings: pd.DataFrame
    max_tries: int
    n_test: int
    config: ExperimentConfig
    elapsed_s: float

    def summary(
        self, confidence: float = 0.95, percentiles: tuple[float, float] = (5.0, 95.0)
    ) -> pd.DataFrame:
        """Per (model, platform, k): as :meth:`BaselineResult.summary`, over the seeds that had k samples."""
        return summarize_rates(self.table, ["model", "platform", "k"], self.n_test, confidence, percentiles)


def _no_termination(config: ExperimentConfig, max_tries: int) -> ExperimentConfig:
    """``config`` with a try budget of ``max_tries`` and a κ no run can exceed before its last try.

    R after t tries is at most t · (S_r + S_r'); with κ = (max_tries − ½)(S_r + S_r') eq. 23 can
    fire only on try max_tries — where the budget ends the run anyway — so termination is disabled
    while ``run_lanes`` still sees a reachable κ (it refuses to start with an unreachable one).
    """
    r = config.reward
    if not r.max_reward > 0:
        raise ValueError(f"the reward's S_r + S_r' must be > 0 to collect samples, got {r.max_reward}")
    return replace(config, max_tries=max_tries, reward=replace(r, kappa=(max_tries - 0.5) * r.max_reward))


def _chapter6_samples(ex, config: ExperimentConfig) -> NDArray[np.intp]:
    """(S,) accepted samples after which chapter 6's run (``config``'s κ and try budget) stopped,
    read off the non-terminating run ``ex``: both runs draw the same tries until chapter 6's stops."""
    r, T = config.reward, config.max_tries
    out = np.zeros(len(ex.seeds), dtype=np.intp)
    if r.kappa < 0 or T == 0 or not r.can_terminate(T):
        return out  # terminated before the first try, no budget, or refused as unreachable
    for i in range(len(ex.seeds)):
        m = min(int(ex.lanes.n_tries[i]), T)
        hit = np.flatnonzero(ex.lanes.cumulative[i, :m] > r.kappa)
        stop = hit[0] + 1 if hit.size else m
        out[i] = int(ex.lanes.accepted[i, :stop].sum())
    return out


def sample_efficiency(
    seeds: int | Iterable[int],
    n_samples: Iterable[int] = range(0, 31),
    models: Mapping[str, Any] | None = None,
    config: ExperimentConfig | None = None,
    *,
    layout: Layout | None = None,
    demos: SampleSet | None = None,
    max_tries: int = 100,
    platforms: Iterable[str] = ("plain",),
    **overrides: Any,
) -> SampleEfficiencyResult:
    """Success in the new area against the number k of self-taught samples, for every model.

    Each seed's self-taught run (chapter 6's streams: same targets, same test points) is run with
    termination disabled (:func:`_no_termination`) for ``max_tries`` tries, so that it keeps
    collecting accepted samples; its first k accepted samples are the ones chapter 6's run
    collected up to k (the runs are identical until chapter 6's stops). For each k of
    ``n_samples`` every model is fitted on the demonstrations + the first k accepted samples
    (:func:`fit_on_samples`) and tested on the seed's test points. A seed that collected fewer
    than k samples gets NaN rates for that k (``available`` False) and a warning.

    The improved model is batched: all (seed, k) models in one
    :class:`~gmm_grasp.model.improved.ImprovedModelStack` (the same predictions as refitting, to
    rounding); the others are refitted per (seed, k). On the plain platform all trials of a model
    run in one call; on the perturbed one, each (seed, k) from the seed's replayed stream state
    (module docstring).

    Parameters
    ----------
    seeds : int or iterable of int
    n_samples : iterable of int >= 0
        The k values (default 0 ... 30).
    models : mapping name -> estimator, optional
        Default :func:`default_models`.
    config : ExperimentConfig, optional
        Chapter 6's configuration (its κ and try budget are replaced; keyword ``overrides``
        replace other fields).
    layout, demos : optional
    max_tries : int >= 1
        Try budget of the non-terminating run (default 100, chapter 6's: about 5 tries in 6 are
        accepted in the default new area — 64 to 89 of 100 over seeds 0-19 — so 30 samples take
        ~40 tries; what each seed collected is reported in ``runs``).
    platforms : names among ("plain", "perturbed"), default ("plain",)

    Returns
    -------
    SampleEfficiencyResult
    """
    t0 = time.perf_counter()
    ks = sorted({_checks.integer_scalar("n_samples", k, 0) for k in n_samples})
    if not ks:
        raise ValueError("n_samples must hold at least one k >= 0")
    _checks.integer_scalar("max_tries", max_tries, 1)
    config, names, demos, layout, models = _setup(config, overrides, platforms, demos, layout, models)
    ex = experiment_lanes(seeds, _no_termination(config, max_tries), layout, demos)
    S, n = ex.test_pixels.shape[:2]
    q = ex.stack.n_targets
    new = [ex.stack.added_samples(i) for i in range(S)]
    collected = np.array([len(x) for x in new])
    if collected.min() < ks[-1]:
        short = ex.seeds[collected < ks[-1]].tolist()
        warnings.warn(
            f"{len(short)} seed(s) collected fewer than k = {ks[-1]} samples in {max_tries} tries "
            f"(seeds {short[:10]}{'...' if len(short) > 10 else ''}; fewest {int(collected.min())}): their "
            "rates are NaN beyond; raise max_tries",
            UserWarning,
            stacklevel=2,
        )
    # the (seed, k) pairs that exist, and their rows in the seed-major (seed, k) grid of the table
    grid_k = np.tile(ks, S)
    grid_s = np.repeat(np.arange(S), len(ks))
    have = grid_k <= collected[grid_s]
    pair_s, pair_k, rows_of_pairs = grid_s[have], grid_k[have], np.flatnonzero(have)
    trials = {p: _TestTrials(ex, p) for p in names}
    frames, timings = [], []
    t_exec, n_exec = 0.0, 0
    for mname, model in models.items():
        tm = time.perf_counter()
        pred = {p: np.empty((len(pair_s), n, 6)) for p in names}
        if not len(pair_s):
            n_fits = 0
        elif isinstance(model, ImprovedModel):
            template = fit_on_samples(model, demos.pixels, demos.joints)
            stack = ImprovedModelStack(template, len(pair_s))
            for j in range(max(ks)):  # sample j goes to every (seed, k) model with k > j
                idx = np.flatnonzero(pair_k > j)
                if idx.size:
                    stack.add(idx, np.stack([new[s][j] for s in pair_s[idx]]))
            for p in names:
                pred[p][:] = stack.predict(trials[p].seen[pair_s])
            n_fits = 1
        else:
            with threadpool_limits(1, user_api="blas"):  # tiny matrices: see GPRBaseline.fit
                for j, (s, k) in enumerate(zip(pair_s.tolist(), pair_k.tolist())):
                    est = fit_on_samples(model, demos.pixels, demos.joints, new[s][:k, q:], new[s][:k, :q])
                    for p in names:
                        pred[p][j] = est.predict(trials[p].seen[s])
            n_fits = len(pair_s)
        dt = time.perf_counter() - tm
        timings.append(
            {"model": mname, "n_calls": n_fits, "seconds": dt, "ms_per_call": 1e3 * dt / max(n_fits, 1)}
        )
        for p in names:
            table = pd.DataFrame(
                {
                    "seed": ex.seeds[grid_s],
                    "model": mname,
                    "platform": p,
                    "k": grid_k,
                    "n_samples": grid_k + len(demos),
                    "n_collected": collected[grid_s],
                    "available": have,
                }
            )
            rates = {key: np.full(len(table), np.nan) for key in _RATE_COLUMNS}
            if len(pair_s):
                te = time.perf_counter()
                t = trials[p].execute(pred[p], pair_s)
                t_exec += time.perf_counter() - te
                n_exec += len(pair_s)
                for key, value in _rates(t, ex.acceptance_mm).items():
                    rates[key][rows_of_pairs] = value
            frames.append(table.assign(**rates))
    timings.append(
        {
            "model": "execute",
            "n_calls": n_exec,
            "seconds": t_exec,
            "ms_per_call": 1e3 * t_exec / max(n_exec, 1),
        }
    )
    runs = pd.DataFrame(
        {
            "seed": ex.seeds,
            "n_tries": ex.lanes.n_tries.copy(),
            "n_collected": collected,
            "chapter6_n_new": _chapter6_samples(ex, config),
        }
    )
    return SampleEfficiencyResult(
        table=pd.concat(frames, ignore_index=True),
        runs=runs,
        timings=pd.DataFrame(timings),
        max_tries=max_tries,
        n_test=n,
        config=config,
        elapsed_s=time.perf_counter() - t0,
    )


# --------------------------------------------------------------------------- as sweep tasks (Dask)
#: The self-taught sample counts of the sample-efficiency curve, chapter 8's default grid: every
#: count up to the paper's six, then coarser to 30.
SAMPLE_COUNTS: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30)


def _task_setup(params: Mapping[str, Any]) -> tuple[ExperimentConfig, Layout, Any]:
    """The config, the cell and the one model a task's parameters name."""
    from gmm_grasp.experiments.sweep import cell

    layout, _ = cell(params.get("focal_length_mm"), params.get("pixel_pitch_um"))
    acceptance = params.get("acceptance_mm")
    config = ExperimentConfig(acceptance_mm=None if acceptance is None else float(acceptance))
    name = params["model"]
    models = default_models(config, layout)
    if name not in models:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(models)}")
    return config, layout, {name: models[name]}


def baseline_task(task) -> list[dict[str, Any]]:
    """A sweep task (:mod:`gmm_grasp.experiments.sweep`): one model of :func:`default_models`
    (``task.params["model"]``) on chapter 6's test for the task's seeds, both platforms.

    Optional parameters ``focal_length_mm``, ``pixel_pitch_um`` (the cell's lens) and
    ``acceptance_mm``. One row per seed and platform: the columns of
    :attr:`BaselineResult.table`."""
    config, layout, model = _task_setup(task.params)
    result = baseline_experiment(task.seeds, config, layout=layout, models=model, keep_points=False)
    return result.table.drop(columns=["model"]).to_dict("records")


baseline_task.row_keys = ("platform",)


def sample_efficiency_task(task) -> list[dict[str, Any]]:
    """A sweep task: one model's success against the number of self-taught samples
    (:func:`sample_efficiency`, the counts ``task.params["counts"]``, space-separated; default
    :data:`SAMPLE_COUNTS`) for the task's seeds, on the plain platform. Optional parameters as
    :func:`baseline_task`. One row per seed and count: the columns of
    :attr:`SampleEfficiencyResult.table`."""
    config, layout, model = _task_setup(task.params)
    counts = [int(k) for k in str(task.params.get("counts", " ".join(map(str, SAMPLE_COUNTS)))).split()]
    with warnings.catch_warnings():
        # a seed that collected fewer than k samples is reported by its NaN rows (``available``)
        warnings.simplefilter("ignore", UserWarning)
        result = sample_efficiency(task.seeds, counts, model, config, layout=layout)
    return result.table.drop(columns=["model", "platform"]).to_dict("records")


sample_efficiency_task.row_keys = ("k",)
