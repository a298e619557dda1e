"""Benchmark the experiments (gmm_grasp.experiments): Monte Carlo throughput of the whole experiment.

One seed of the whole experiment is a self-taught run (section 3.1, eqs. 20-23) on the plain fast
platform, then 60 test points for the original and the improved model on the plain and on the
perturbed kinematic executor (the paper's Figs. 10-12).

(1) ``monte_carlo`` over 200 seeds (target: < 60 s on one core), batched across seeds and test
    points: seeds per second.
(2) Peers measured in the same run, on the same experiment:
    (a) the naive loop — one ``ImprovedModel.predict`` / ``partial_fit`` and one platform call per
        try and per test query, as one would write it from the paper's description (a handful of
        seeds, extrapolated to seeds/s); its plain-platform numbers are checked against the
        batched ones (the perturbed platform's noise is drawn in another order there, so only
        the plain platform agrees exactly);
    (b) ``run_experiment`` seed after seed (batched across test points, not across seeds).
(3) Prediction alone: one improved-model query per call (``ImprovedModel.predict``) vs all
    200 x 60 test queries of 200 different models in one ``ImprovedModelStack.predict`` call.

It prints, never asserts. Run ``.venv/bin/python benchmarks/bench_experiments.py``; ``--quick`` for
fewer seeds.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from gmm_grasp.areas import ConvexArea
from gmm_grasp.data import load_table1
from gmm_grasp.experiments.monte_carlo import monte_carlo
from gmm_grasp.experiments.success import run_experiment
from gmm_grasp.model.improved import ImprovedModel, ImprovedModelStack
from gmm_grasp.scenario import Scenario
from gmm_grasp.sim.executor import KinematicExecutor
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.perturbation import Perturbation
from gmm_grasp.sim.trials import KinematicTrials


def one_core() -> None:
    """Pin this process to one CPU (the target is per core)."""
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        pass


def naive_experiment(seed: int, layout: Layout, demos, config: Scenario) -> dict[str, float]:
    """The whole experiment written query by query (the peer of (2a)); same random streams."""
    rng = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(5)]
    executor = KinematicExecutor(layout)
    plain = KinematicTrials(layout, Perturbation.none(), executor=executor)
    p = config.errors
    perturbed = KinematicTrials(layout, p, errors=p.realize(rng[0]), executor=executor)
    original = ImprovedModel().fit(demos.pixels, demos.joints)
    model = ImprovedModel().fit(demos.pixels, demos.joints)
    area = ConvexArea.from_bounds(layout.setup.new_area_px)
    acc, reward = layout.setup.acceptance_mm, config.reward
    R, tries, accepted = 0.0, 0, 0
    while tries < config.max_tries:
        target = area.sample(1, rng[1])
        xy = plain.place_blocks(target, rng[1])
        seen = plain.observe_blocks(xy, rng[1])
        out = plain.execute(model.predict(seen), xy, seen, rng[1])
        tries += 1
        dd = out.delta_d_mm[0]
        if np.isfinite(dd) and dd < acc:
            model.partial_fit(out.tool_pixel, out.reached_joints)
            R += reward.reward(dd)
            accepted += 1
        if R > reward.kappa:
            break
    test = area.sample(config.n_test, rng[2])
    row = {"n_tries": tries, "n_new_samples": accepted}
    for k, (pname, plat) in enumerate((("plain", plain), ("perturbed", perturbed))):
        gen = rng[3 + k]
        hits = {"original": 0, "improved": 0}
        for i in range(len(test)):
            xy = plat.place_blocks(test[i : i + 1], gen)
            seen = plat.observe_blocks(xy, gen)
            for name, m in (("original", original), ("improved", model)):
                hits[name] += int(plat.execute(m.predict(seen), xy, seen, gen).success[0])
        for name, h in hits.items():
            row[f"success_{name}_{pname}"] = h / len(test)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="fewer seeds")
    args = parser.parse_args()
    one_core()
    n_seeds = 50 if args.quick else 200
    n_naive = 2 if args.quick else 5
    n_serial = 5 if args.quick else 20

    demos = load_table1()
    layout = Layout.from_demonstrations(demos)
    config = Scenario()
    monte_carlo(2, layout=layout)  # warm-up (imports, first calls)

    print(
        f"Whole experiment per seed: self-taught run + {config.n_test} test points x 2 models x 2 platforms"
    )
    print()
    t0 = time.perf_counter()
    mc = monte_carlo(n_seeds, layout=layout)
    t_mc = time.perf_counter() - t0
    rate_mc = n_seeds / t_mc
    print(f"(1) monte_carlo, {n_seeds} seeds, batched:      {t_mc:7.2f} s   {rate_mc:8.1f} seeds/s")
    t0 = time.perf_counter()
    monte_carlo(n_seeds, layout=layout, keep_points=False)
    t_np = time.perf_counter() - t0
    print(f"    ... without per-point records:        {t_np:7.2f} s   {n_seeds / t_np:8.1f} seeds/s")
    print(f"    200 seeds would take ~{200 / rate_mc:.1f} s (target < 60 s on one core)")

    t0 = time.perf_counter()
    naive = [naive_experiment(s, layout, demos, config) for s in range(n_naive)]
    t_naive = time.perf_counter() - t0
    rate_naive = n_naive / t_naive
    print(f"(2a) naive per-query loop, {n_naive} seeds:         {t_naive:7.2f} s   {rate_naive:8.1f} seeds/s")
    t0 = time.perf_counter()
    for s in range(n_serial):
        run_experiment(s, layout=layout)
    t_serial = time.perf_counter() - t0
    rate_serial = n_serial / t_serial
    print(
        f"(2b) run_experiment seed by seed, {n_serial} seeds:  {t_serial:7.2f} s   {rate_serial:8.1f} seeds/s"
    )
    print(f"     ratio batched / naive:         {rate_mc / rate_naive:8.0f} x")
    print(f"     ratio batched / seed by seed:  {rate_mc / rate_serial:8.1f} x")
    table = mc.table.set_index("seed")
    keys = ("n_tries", "n_new_samples", "success_original_plain", "success_improved_plain")
    agree = all(np.isclose(naive[s][k], table.loc[s, k]) for s in range(n_naive) for k in keys)
    print(f"     naive loop agrees with the batched run on {', '.join(keys)}: {agree}")

    # (3) prediction alone
    model = ImprovedModel().fit(demos.pixels, demos.joints)
    stack = ImprovedModelStack(model, 200)
    rng = np.random.default_rng(0)
    new = np.c_[
        model.predict(rng.uniform([455, 87], [725, 297], (200, 2))),
        rng.uniform([455, 87], [725, 297], (200, 2)),
    ]
    for _ in range(6):
        stack.add(np.arange(200), new + rng.normal(0, 1e-3, new.shape))
    one = stack.model(0)
    queries = rng.uniform([455, 87], [725, 297], (200, 60, 2))
    reps = 300
    t0 = time.perf_counter()
    for i in range(reps):
        one.predict(queries[0, i % 60 : i % 60 + 1])
    per_call = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    stack.predict(queries)
    batched = (time.perf_counter() - t0) / queries[..., 0].size
    print()
    print(f"(3) one query per ImprovedModel.predict call:  {per_call * 1e6:9.1f} us per query")
    print(f"    200 models x 60 queries in one stack call: {batched * 1e6:9.2f} us per query")
    print(f"    ratio: {per_call / batched:8.0f} x")
    print()
    s = mc.summary()
    cols = [f"success_{m}_{p}" for m in ("original", "improved") for p in ("plain", "perturbed")]
    print(f"Monte Carlo summary over {n_seeds} seeds (mean [p5, p95]):")
    for c in ["n_new_samples", "n_tries", *cols]:
        print(f"    {c:30s} {s.loc[c, 'mean']:7.3f}  [{s.loc[c, 'p5']:.3f}, {s.loc[c, 'p95']:.3f}]")


if __name__ == "__main__":
    main()
