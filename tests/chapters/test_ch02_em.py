"""Chapter 2's figures (gmm_grasp.chapters.ch02_em), each drawn from a real EM fit, with the data
actually drawn."""

from __future__ import annotations

import numpy as np
import pytest
from plot_checks import render

from gmm_grasp.chapters.ch02_em import (
    components_on_pixel_plane,
    convergence,
    em_iterations,
    information_criteria,
)
from gmm_grasp.data import load_table1, load_table2


@pytest.fixture(scope="module")
def tables():
    return load_table1(), load_table2()


def _scatter_offsets(ax):
    return np.concatenate([c.get_offsets() for c in ax.collections if hasattr(c, "get_offsets")])


def test_em_figures_from_a_real_fit(tables):
    from gmm_grasp.model.mixture import GaussianMixture
    from gmm_grasp.model.synthetic import sample_mixture, teaching_mixture

    true = teaching_mixture()
    X2, _ = sample_mixture(*true, 300, np.random.default_rng(0))
    em2 = GaussianMixture(3, random_state=0).fit(X2, record_history=True)
    fig = em_iterations(X2, em2.history_, [0, 1, 3, 10, len(em2.history_) - 1], true_params=true)
    render(fig)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == len({0, 1, 3, 10, len(em2.history_) - 1} & set(range(len(em2.history_))))
    assert visible[0].get_title() == "initialisation"
    assert len(visible[-1].patches) == 6  # 3 fitted + 3 true ellipses

    train, new = tables
    X = np.vstack([train.X, new.X])
    em = GaussianMixture(2, random_state=0).fit(X)
    fig2 = convergence({"2-D": em2.log_likelihood_, "tables": em.log_likelihood_})
    render(fig2)
    np.testing.assert_allclose(fig2.axes[1].get_lines()[0].get_ydata(), em.log_likelihood_)
    resp = em.predict_proba(X)
    fig3 = components_on_pixel_plane(X[:, 6:8], resp, em.means_[:, 6:8], em.covariances_[:, 6:8, 6:8])
    render(fig3)
    assert len(fig3.axes[0].patches) == 2
    assert len(_scatter_offsets(fig3.axes[0])) == len(X)


def test_information_criteria_plot(tables):
    from gmm_grasp.model.mixture import GaussianMixture

    train, _ = tables
    fits = [GaussianMixture(k, random_state=0).fit(train.X) for k in (1, 2)]
    bic = [f.bic(train.X) for f in fits]
    fig = information_criteria(
        [1, 2], bic, [f.aic(train.X) for f in fits], n_parameters=[44, 89], n_samples=12
    )
    render(fig)
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), bic)
