"""Benchmark the baselines of chapter 8 (gmm_grasp.experiments.baselines): cost per fit, and the sweep.

(1) Cost per (seed, k, model) of the sample-efficiency sweep: one fit on Table 1 + k self-taught
    samples and its predictions at 60 test pixels, per model, for k = 0, 6, 30 (a real run's samples),
    and the trials of one (seed, k, model) on the plain platform.
(2) Peer in the same run: scikit-learn's ``GaussianProcessRegressor`` fitted exactly as
    ``GPRBaseline`` fits its four candidates, but with the BLAS thread pool as found (the
    default: all cores) — ``GPRBaseline`` limits BLAS to one thread, since L-BFGS-B's many tiny BLAS
    calls otherwise spend their time waking threads. Ratio = peer / ours.
(3) ``sample_efficiency`` for a few seeds x 31 k x the 5 default models, timed, and the
    projection to 20 seeds (the lead's sizing of the chapter's default and of the full sweep).

It prints, never asserts. Run ``.venv/bin/python benchmarks/bench_baselines.py``; ``--quick`` for
fewer repetitions and seeds.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor

from gmm_grasp.data import load_table1
from gmm_grasp.experiments.baselines import GPRBaseline, default_gpr_kernels, fit_on_samples
from gmm_grasp.experiments.comparison import no_termination, sample_efficiency
from gmm_grasp.experiments.models import default_models
from gmm_grasp.experiments.success import experiment_lanes
from gmm_grasp.scenario import Scenario
from gmm_grasp.sim.layout import Layout


def _best_of(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _peer_gpr(X: np.ndarray, Y: np.ndarray) -> None:
    """GPRBaseline's candidates with plain scikit-learn and the default BLAS threads."""
    Xs = (X - X.mean(axis=0)) / X.std(axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for kernel in default_gpr_kernels().values():
            GaussianProcessRegressor(kernel, normalize_y=True, alpha=1e-10, random_state=0).fit(Xs, Y)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    repeat = 2 if args.quick else 5
    n_seeds = 2 if args.quick else 5

    layout = Layout.from_demonstrations()
    demos = load_table1()
    config = Scenario()
    ex = experiment_lanes([0], no_termination(config, 100), layout, demos)
    new = ex.stack.added_samples(0)
    seen = ex.trials["plain"].block_pixel[0]
    models = default_models(config, layout)

    print("(1) one fit + 60 predictions, best of", repeat, "(ms)")
    print(f"    {'model':10s}" + "".join(f"{'k=' + str(k):>10s}" for k in (0, 6, 30)))
    for name, model in models.items():
        cells = []
        for k in (0, 6, 30):
            t = _best_of(
                lambda m=model, k=k: fit_on_samples(
                    m, demos.pixels, demos.joints, new[:k, 6:], new[:k, :6]
                ).predict(seen),
                repeat,
            )
            cells.append(f"{1e3 * t:10.1f}")
        print(f"    {name:10s}" + "".join(cells))
    plain = ex.platforms["plain"][0]
    xy = ex.trials["plain"].block_xy[0]
    q = ex.predicted[("improved", "plain")]
    t = _best_of(lambda: plain.execute(q, xy, seen, np.random.default_rng(0)), repeat)
    print(f"    plain-platform trials of one (seed, k, model), 60 points: {1e3 * t:.2f} ms")

    X, Y = np.vstack([demos.pixels, new[:6, 6:]]), np.vstack([demos.joints, new[:6, :6]])
    ours = _best_of(lambda: GPRBaseline().fit(X, Y), repeat)
    peer = _best_of(lambda: _peer_gpr(X, Y), repeat)
    print(
        f"(2) GPR, 4 candidates, 18 samples: ours (1 BLAS thread) {1e3 * ours:.0f} ms, "
        f"scikit-learn as found {1e3 * peer:.0f} ms, ratio {peer / ours:.2f}"
    )

    t0 = time.perf_counter()
    r = sample_efficiency(n_seeds, range(0, 31), models, config, layout=layout, demos=demos)
    dt = time.perf_counter() - t0
    print(f"(3) sample_efficiency: {n_seeds} seeds x 31 k x {len(models)} models in {dt:.1f} s")
    for row in r.timings.itertuples():
        print(
            f"    {row.model:10s} {row.n_calls:6d} calls  {row.seconds:7.2f} s  {row.ms_per_call:8.2f} ms/call"
        )
    print(f"    projected to 20 seeds: {dt * 20 / n_seeds:.0f} s on one process")


if __name__ == "__main__":
    main()
