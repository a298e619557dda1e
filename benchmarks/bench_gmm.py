"""Benchmark gmm_grasp.model.mixture against its peers, measured in the same run on the same machine.

(1) EM: ``gmm_grasp.model.mixture.GaussianMixture.fit`` vs scikit-learn's
    ``GaussianMixture(covariance_type="full").fit`` on 100 000 x 8 seeded synthetic samples from
    4 well-separated components, 4 components, exactly 20 EM iterations (tol=0) from the same
    explicit start (weights, means, covariances / precisions). Best of several repeats.
(2) GMR: ``GaussianMixture.regress(given, values, mode="mean")`` vs gmr's ``GMM.predict`` for
    10 000 queries of the fitted 8-D model, given = 2 dimensions (the pixel block [6, 7]).
(3) Densities: ``GaussianMixture.score_samples`` vs scikit-learn's on the same parameters, for the
    100 000 samples (the E-step's log-density and log-sum-exp, without the M-step).

Prints times and ratios ours / peer (target <= 1.0), the EM comparison once more with BLAS
limited to one thread, and the BLAS thread pools in use. This is a
script, not a test: it prints and never asserts. Run with ``.venv/bin/python benchmarks/bench_gmm.py``.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import threadpoolctl
from gmr import GMM
from sklearn.mixture import GaussianMixture as SkGaussianMixture

from gmm_grasp.model.mixture import GaussianMixture

N_SAMPLES, N_FEATURES, N_COMPONENTS, N_ITER = 100_000, 8, 4, 20
N_QUERIES, GIVEN = 10_000, [6, 7]
REPEATS = 5


def synthetic(seed: int = 0):
    """4 well-separated 8-D Gaussian blobs (centres ~8 standard deviations apart)."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(scale=8.0, size=(N_COMPONENTS, N_FEATURES))
    A = np.eye(N_FEATURES) + 0.3 * rng.normal(size=(N_COMPONENTS, N_FEATURES, N_FEATURES))
    labels = rng.integers(N_COMPONENTS, size=N_SAMPLES)
    X = centres[labels] + np.einsum("nij,nj->ni", A[labels], rng.normal(size=(N_SAMPLES, N_FEATURES)))
    # A shared, deliberately rough start: perturbed true centres, unit covariances.
    means0 = centres + rng.normal(scale=1.0, size=centres.shape)
    covs0 = np.stack([np.eye(N_FEATURES) * 2.0] * N_COMPONENTS)
    weights0 = np.full(N_COMPONENTS, 1.0 / N_COMPONENTS)
    return X, weights0, means0, covs0


def best_of(fn, repeats: int = REPEATS) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    X, w0, m0, c0 = synthetic()
    p0 = np.linalg.inv(c0)  # sklearn takes precisions; test-side inverse of a diagonal matrix

    def ours_fit():
        return GaussianMixture(
            N_COMPONENTS, max_iter=N_ITER, tol=0.0, weights_init=w0, means_init=m0, covariances_init=c0
        ).fit(X)

    def sk_fit():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # tol=0 always ends in sklearn's ConvergenceWarning
            return SkGaussianMixture(
                N_COMPONENTS,
                covariance_type="full",
                max_iter=N_ITER,
                tol=0.0,
                weights_init=w0,
                means_init=m0,
                precisions_init=p0,
            ).fit(X)

    ours_fit(), sk_fit()  # warm-up (imports, page faults, BLAS thread start)
    t_ours, ours = best_of(ours_fit)
    t_sk, sk = best_of(sk_fit)
    print(
        f"\n(1) EM fit, {N_SAMPLES} x {N_FEATURES}, K={N_COMPONENTS}, {N_ITER} iterations, best of {REPEATS}"
    )
    print(f"  iterations run: ours {ours.n_iter_}, sklearn {sk.n_iter_}")
    print(
        f"  max |means diff| {np.abs(ours.means_ - sk.means_).max():.2e}, "
        f"max |cov diff| {np.abs(ours.covariances_ - sk.covariances_).max():.2e}, "
        f"final mean log-lik diff {abs(ours.log_likelihood_[-1] - sk.lower_bound_):.2e}"
    )
    print(f"  ours    {t_ours * 1e3:8.1f} ms")
    print(f"  sklearn {t_sk * 1e3:8.1f} ms")
    print(f"  ratio ours/sklearn = {t_ours / t_sk:.2f}  (target <= 1.0)")
    # The same comparison with BLAS limited to one thread: with d = 8 the matrix products are too
    # small to gain from threads, and on a 2-core machine the idle-spinning threads of numpy's
    # and scipy's two OpenBLAS copies can slow both libraries down (and make timings noisy).
    with threadpoolctl.threadpool_limits(limits=1, user_api="blas"):
        t_ours1, _ = best_of(ours_fit)
        t_sk1, _ = best_of(sk_fit)
    print(
        f"  with 1 BLAS thread: ours {t_ours1 * 1e3:.1f} ms, sklearn {t_sk1 * 1e3:.1f} ms, "
        f"ratio {t_ours1 / t_sk1:.2f}"
    )

    rng = np.random.default_rng(1)
    queries = X[rng.choice(N_SAMPLES, N_QUERIES, replace=False)][:, GIVEN] + rng.normal(size=(N_QUERIES, 2))
    peer = GMM(N_COMPONENTS, priors=ours.weights_, means=ours.means_, covariances=ours.covariances_)
    ours.regress(GIVEN, queries, mode="mean"), peer.predict(np.array(GIVEN), queries)  # warm-up
    t_pred, y_ours = best_of(lambda: ours.regress(GIVEN, queries, mode="mean"))
    t_gmr, y_gmr = best_of(lambda: peer.predict(np.array(GIVEN), queries))
    print(f"\n(2) GMR predict, {N_QUERIES} queries, given={GIVEN}, mode='mean', best of {REPEATS}")
    print(f"  max |ours - gmr| {np.abs(y_ours - y_gmr).max():.2e}")
    print(f"  ours {t_pred * 1e3:8.2f} ms")
    print(f"  gmr  {t_gmr * 1e3:8.2f} ms")
    print(f"  ratio ours/gmr = {t_pred / t_gmr:.2f}  (target <= 1.0)")

    # Both models carry sklearn's fitted parameters, so the two evaluate the same densities.
    same = GaussianMixture.from_parameters(sk.weights_, sk.means_, sk.covariances_)
    same.score_samples(X), sk.score_samples(X)  # warm-up
    t_dens, s_ours = best_of(lambda: same.score_samples(X))
    t_dens_sk, s_sk = best_of(lambda: sk.score_samples(X))
    print(
        f"\n(3) score_samples, {N_SAMPLES} x {N_FEATURES}, K={N_COMPONENTS}, same parameters, best of {REPEATS}"
    )
    print(f"  max |ours - sklearn| {np.abs(s_ours - s_sk).max():.2e}")
    print(f"  ours    {t_dens * 1e3:8.2f} ms")
    print(f"  sklearn {t_dens_sk * 1e3:8.2f} ms")
    print(f"  ratio ours/sklearn = {t_dens / t_dens_sk:.2f}  (target <= 1.0)")

    # Listed last, once numpy, scipy and scikit-learn have loaded every library they use.
    print("\nBLAS / OpenMP thread pools in use (threadpoolctl):")
    for pool in threadpoolctl.threadpool_info():
        print(
            f"  {pool['user_api']:>6} {pool['internal_api']:<9} {str(pool.get('version')):<14} "
            f"threads={pool['num_threads']:<3} arch={pool.get('architecture')}  {pool['filepath']}"
        )


if __name__ == "__main__":
    main()
