"""Synthetic data for teaching and testing: draws from a known Gaussian mixture (eq. 2).

Real demonstrations are few (12) and eight-dimensional; EM's behaviour is easier to see first on
a two-dimensional mixture whose true parameters are known.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.model.mixture import GaussianMixture


def teaching_mixture() -> tuple[NDArray, NDArray, NDArray]:
    """Weights (3,), means (3, 2), covariances (3, 2, 2) of a three-area 2-D example.

    Three overlapping, differently shaped clusters — loosely, three work-space areas seen in
    the pixel plane — so that EM needs several iterations to separate them.
    """
    weights = np.array([0.45, 0.35, 0.20])
    means = np.array([[0.0, 0.0], [3.0, 1.0], [1.0, 3.5]])
    covs = np.array(
        [
            [[1.0, 0.6], [0.6, 0.8]],
            [[0.5, -0.3], [-0.3, 0.9]],
            [[0.4, 0.0], [0.0, 0.25]],
        ]
    )
    return weights, means, covs


def sample_mixture(
    weights: ArrayLike, means: ArrayLike, covariances: ArrayLike, n: int, rng: np.random.Generator
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Draw ``n`` samples (n, d) and their component labels (n,) from a Gaussian mixture (eq. 2).

    Each sample first draws its component with probability ``weights`` (the latent variable of
    eq. 2), then a point from that component's normal distribution. This is
    :meth:`GaussianMixture.sample` of the mixture with these parameters
    (:meth:`GaussianMixture.from_parameters`): there is one sampler.

    Parameters
    ----------
    weights : (K,), non-negative, summing to 1
    means : (K, d)
    covariances : (K, d, d), symmetric positive definite
    n : int >= 1
    rng : numpy.random.Generator (or an int seed)
    """
    model = GaussianMixture.from_parameters(weights, means, covariances)
    return model.sample(n, random_state=rng)
