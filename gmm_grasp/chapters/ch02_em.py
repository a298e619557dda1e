"""Chapter 2 (notebook ``02_em``): Gaussian mixtures and the EM algorithm (eqs. 2-4).

Figures only (the chapter's numbers come straight from :class:`~gmm_grasp.model.mixture.GaussianMixture`):
EM's iterations on a known mixture with the components as 2-σ ellipses, the log-likelihood's
convergence, BIC / AIC against the number of components and the components fitted to Table 1 on
the pixel plane."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from gmm_grasp.chapters.style import (
    finish_pixel_axes,
)


def _ellipse(ax, mean, cov, *, n_std=2.0, **kwargs):
    """Draw the n_std-sigma ellipse of a 2-D Gaussian."""
    from matplotlib.patches import Ellipse

    vals, vecs = np.linalg.eigh(np.asarray(cov, float))
    angle = np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1]))
    w, h = 2 * n_std * np.sqrt(np.maximum(vals[::-1], 0))
    ax.add_patch(Ellipse(mean, w, h, angle=angle, fill=False, **kwargs))


def em_iterations(X: ArrayLike, history: list, iterations: list[int], *, true_params=None) -> Figure:
    """EM on a 2-D example: data and each component's 2σ ellipse after the chosen iterations.

    ``history`` is ``GaussianMixture.history_``: one ``(weights, means, covariances)`` per
    iteration (index 0 = the initialisation). ``true_params`` (optional) is drawn dashed.
    """
    X = np.asarray(X, float)
    iterations = [i for i in iterations if i < len(history)]
    ncols = min(3, len(iterations))
    nrows = -(-len(iterations) // ncols)
    fig = Figure(figsize=(3.6 * ncols, 3.4 * nrows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols)).ravel()
    for ax in axes[len(iterations) :]:
        ax.set_visible(False)
    lo, hi = X.min(axis=0), X.max(axis=0)
    pad = 0.1 * (hi - lo)
    colors = [f"C{k}" for k in range(len(history[0][0]))]
    for ax, it in zip(axes, iterations):
        weights, means, covs = history[it]
        ax.scatter(X[:, 0], X[:, 1], s=4, color="0.6")
        for k, (m, c) in enumerate(zip(means, covs)):
            _ellipse(ax, m, c, color=colors[k], linewidth=2)
            ax.plot(*m, "x", color=colors[k], markersize=8, mew=2)
        if true_params is not None:
            for m, c in zip(true_params[1], true_params[2]):
                _ellipse(ax, m, c, color="k", linestyle="--", linewidth=1)
        ax.set_title("initialisation" if it == 0 else f"after iteration {it}")
        ax.set(xlim=(lo[0] - pad[0], hi[0] + pad[0]), ylim=(lo[1] - pad[1], hi[1] + pad[1]))
        ax.set_aspect("equal", adjustable="box")
    fig.suptitle("EM on a two-dimensional example: 2σ ellipses of each component")
    return fig


def convergence(curves: dict[str, ArrayLike]) -> Figure:
    """Mean log-likelihood per sample against the iteration: one panel per labelled run.

    Separate panels, because runs on different data live on unrelated log-likelihood scales.
    """
    fig = Figure(figsize=(4.2 * len(curves), 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(curves)))
    for i, (ax, (label, ll)) in enumerate(zip(axes, curves.items())):
        ll = np.asarray(ll, float)
        ax.plot(np.arange(1, len(ll) + 1), ll, marker="o", markersize=3, color=f"C{i}")
        ax.set(xlabel="iteration", title=label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean log-likelihood per sample")
    fig.suptitle("EM convergence")
    return fig


def information_criteria(
    n_components: ArrayLike,
    bic: ArrayLike,
    aic: ArrayLike | None = None,
    *,
    n_parameters: ArrayLike | None = None,
    n_samples: int | None = None,
) -> Figure:
    """BIC (and AIC) against the number of components; optionally the parameter count vs n."""
    k = np.asarray(n_components)
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(k, bic, marker="o", label="BIC")
    if aic is not None:
        ax.plot(k, aic, marker="s", label="AIC")
    ax.set(xlabel="number of components K", ylabel="criterion (lower is better)")
    ax.set_xticks(k)
    if n_parameters is not None and n_samples is not None:
        ax2 = ax.twinx()
        ax2.bar(k, n_parameters, alpha=0.15, color="k", label="free parameters")
        ax2.axhline(n_samples, color="k", linestyle=":", label=f"samples (n = {n_samples})")
        ax2.set_ylabel("count")
        ax2.legend(loc="lower right", fontsize="small")
    ax.legend(loc="upper left", fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def components_on_pixel_plane(
    pixels: ArrayLike,
    responsibilities: ArrayLike,
    means_px: ArrayLike,
    covs_px: ArrayLike,
    *,
    labels: ArrayLike | None = None,
) -> Figure:
    """Which mixture component claims each sample, drawn on the pixel plane.

    ``means_px`` (K, 2) and ``covs_px`` (K, 2, 2) are the components' pixel marginals; samples
    are coloured by their most responsible component, with the responsibility as marker size.
    """
    pixels = np.asarray(pixels, float)
    resp = np.asarray(responsibilities, float)
    k_best = resp.argmax(axis=1)
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    for k in range(resp.shape[1]):
        sel = k_best == k
        ax.scatter(
            pixels[sel, 0],
            pixels[sel, 1],
            s=30 + 70 * resp[sel, k],
            color=f"C{k}",
            label=f"component {k + 1} (n_k = {resp[:, k].sum():.1f})",
        )
        _ellipse(ax, means_px[k], covs_px[k], color=f"C{k}", linewidth=1.5)
    if labels is not None:
        for n, p in zip(np.asarray(labels), pixels):
            ax.annotate(str(n), p, textcoords="offset points", xytext=(4, 3), fontsize=7)
    finish_pixel_axes(ax, "Mixture components on the pixel plane (2σ of the pixel marginal)")
    return fig
