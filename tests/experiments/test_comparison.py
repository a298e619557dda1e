"""Tests for gmm_grasp.experiments.comparison: every model on chapter 6's test (against chapter 6's
Monte Carlo), the sample-efficiency curve, and both as sweep tasks."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gmm_grasp.experiments.baselines import GMRBaseline, KNNBaseline, OracleIK
from gmm_grasp.experiments.comparison import (
    baseline_experiment,
    baseline_task,
    sample_efficiency,
    sample_efficiency_task,
)
from gmm_grasp.experiments.monte_carlo import monte_carlo
from gmm_grasp.experiments.sweep import grid, run_sweep
from gmm_grasp.model.improved import ImprovedModel
from gmm_grasp.scenario import Scenario

SEEDS = [3, 0, 7]


@pytest.fixture(scope="module")
def mc(layout):
    return monte_carlo(SEEDS, layout=layout)


@pytest.fixture(scope="module")
def result(layout):
    return baseline_experiment(SEEDS, layout=layout)


# --------------------------------------------------------------------------- chapter 6's test
def test_improved_rows_equal_chapter_6s_monte_carlo(result, mc):
    t = result.table
    for p in ("plain", "perturbed"):
        rows = t[(t.model == "improved") & (t.platform == p)].set_index("seed").loc[SEEDS]
        ref = mc.table.set_index("seed").loc[SEEDS]
        np.testing.assert_array_equal(rows["success_rate"], ref[f"success_improved_{p}"])
        np.testing.assert_array_equal(rows["within_rate"], ref[f"within_improved_{p}"])
        np.testing.assert_allclose(rows["mean_delta_d_mm"], ref[f"mean_delta_d_mm_improved_{p}"], rtol=1e-9)
        np.testing.assert_array_equal(rows["n_new_samples"], ref["n_new_samples"])
    # and point by point, with chapter 6's test points, blocks and pixels
    keys = ["seed", "point", "platform"]
    ours = result.points[result.points.model == "improved"].set_index(keys).sort_index()
    theirs = mc.points[mc.points.model == "improved"].set_index(keys).sort_index()
    for col in ("pixel_x", "pixel_y", "block_x_m", "seen_x", "success", "reason", "reached_wrist3"):
        pd.testing.assert_series_equal(ours[col], theirs[col], check_names=False)


def test_every_model_faces_the_same_test_and_the_oracle_grasps_everything(result):
    t, pts = result.table, result.points
    assert len(t) == len(SEEDS) * 5 * 2
    assert set(t.model) == {"improved", "gpr", "gmr", "knn", "oracle"}
    assert (t.n_samples == 12 + t.n_new_samples).all()
    first = pts[pts.model == "improved"].sort_values(["seed", "platform", "point"])
    for m in ("gpr", "gmr", "knn", "oracle"):
        other = pts[pts.model == m].sort_values(["seed", "platform", "point"])
        for col in ("pixel_x", "pixel_y", "block_x_m", "block_y_m", "seen_x", "seen_y"):
            np.testing.assert_array_equal(other[col].to_numpy(), first[col].to_numpy())
    oracle = t[t.model == "oracle"]
    assert (oracle[oracle.platform == "plain"].success_rate == 1.0).all()
    assert (oracle[oracle.platform == "plain"].mean_delta_d_mm < 1e-6).all()
    s = result.summary()
    assert set(s.columns) >= {"success_mean", "success_p5", "success_p95", "success_pooled_wilson_low"}
    row = s[(s.model == "oracle") & (s.platform == "plain")].iloc[0]
    assert row.success_pooled_wilson_low < 1.0 == row.success_pooled_wilson_high


def test_perturbed_trials_are_common_random_numbers_and_deterministic(layout):
    """Two names for the same model give identical perturbed outcomes; a second run repeats the first."""
    models = {"a": KNNBaseline(), "b": KNNBaseline()}
    r1 = baseline_experiment([5, 1], layout=layout, models=models, platforms="perturbed")
    r2 = baseline_experiment([5, 1], layout=layout, models=models, platforms=["perturbed"])
    a, b = (r1.points[r1.points.model == m].reset_index(drop=True) for m in "ab")
    pd.testing.assert_frame_equal(a.drop(columns="model"), b.drop(columns="model"))
    pd.testing.assert_frame_equal(r1.table, r2.table)
    assert set(r1.table.platform) == {"perturbed"}


def test_baseline_experiment_refuses_bad_arguments(layout):
    with pytest.raises(ValueError, match="platforms"):
        baseline_experiment([0], layout=layout, models={"k": KNNBaseline()}, platforms=["real"])
    with pytest.raises(ValueError, match="models"):
        baseline_experiment([0], layout=layout, models={})
    with pytest.raises(ValueError, match="fit and predict"):
        baseline_experiment([0], layout=layout, models={"x": object()})


# --------------------------------------------------------------------------- sample efficiency
@pytest.fixture(scope="module")
def efficiency(layout):
    models = {
        "improved": ImprovedModel(),
        "gmr": GMRBaseline(),
        "knn": KNNBaseline(),
        "oracle": OracleIK(layout),
    }
    return sample_efficiency(SEEDS, range(0, 13), models, layout=layout, platforms=("plain", "perturbed"))


def test_sample_efficiency_meets_chapter_6_where_its_run_stopped(efficiency, mc):
    t, runs = efficiency.table, efficiency.runs.set_index("seed")
    ref = mc.table.set_index("seed")
    assert (runs["n_collected"] >= 12).all() and (runs["n_tries"] == efficiency.max_tries).all()
    np.testing.assert_array_equal(runs.loc[SEEDS, "chapter6_n_new"], ref.loc[SEEDS, "n_new_samples"])
    imp = t[t.model == "improved"].set_index(["seed", "platform", "k"])
    for seed in SEEDS:
        k6 = int(runs.loc[seed, "chapter6_n_new"])
        for p in ("plain", "perturbed"):
            # k = 0 is the original model, k = chapter 6's sample count its improved model
            assert imp.loc[(seed, p, 0), "success_rate"] == ref.loc[seed, f"success_original_{p}"]
            assert imp.loc[(seed, p, k6), "success_rate"] == ref.loc[seed, f"success_improved_{p}"]
            assert imp.loc[(seed, p, k6), "within_rate"] == ref.loc[seed, f"within_improved_{p}"]


def test_with_table1_alone_gmr_is_the_original_model(efficiency):
    """k = 0: GMR's single Gaussian fitted to Table 1 is eq. 17 of the improved model's trained component."""
    t = efficiency.table[efficiency.table.k == 0].set_index(["seed", "platform", "model"])[
        "mean_true_delta_d_mm"
    ]
    for seed in SEEDS:
        for p in ("plain", "perturbed"):
            assert t[(seed, p, "gmr")] == pytest.approx(t[(seed, p, "improved")], rel=1e-9)


def test_sample_efficiency_table_is_tidy_and_the_oracle_flat(efficiency):
    t = efficiency.table
    assert len(t) == len(SEEDS) * 4 * 2 * 13
    assert not t.duplicated(["seed", "model", "platform", "k"]).any()
    assert t.available.all() and (t.n_samples == t.k + 12).all()
    oracle = t[(t.model == "oracle") & (t.platform == "plain")]
    assert (oracle.success_rate == 1.0).all()
    s = efficiency.summary()
    assert set(s.k) == set(range(13)) and (s.n_seeds == len(SEEDS)).all()
    tm = efficiency.timings.set_index("model")
    assert tm.loc["knn", "n_calls"] == len(SEEDS) * 13 and tm.loc["improved", "n_calls"] == 1
    assert tm.loc["execute", "n_calls"] == len(SEEDS) * 13 * 4 * 2


def test_sample_efficiency_reports_seeds_that_collected_too_few(layout):
    with pytest.warns(UserWarning, match="collected fewer than k = 30"):
        r = sample_efficiency([0, 1], [0, 5, 30], {"knn": KNNBaseline()}, layout=layout, max_tries=8)
    t = r.table
    short = t[t.k == 30]
    assert not short.available.any() and short.success_rate.isna().all()
    assert t[t.k == 0].success_rate.notna().all()
    assert (r.runs.n_tries == 8).all() and (r.runs.n_collected <= 8).all()


def test_sample_efficiency_refuses_bad_arguments(layout):
    with pytest.raises(ValueError, match="n_samples"):
        sample_efficiency([0], [-1], {"knn": KNNBaseline()}, layout=layout)
    with pytest.raises(ValueError, match="max_tries"):
        sample_efficiency([0], [0], {"knn": KNNBaseline()}, layout=layout, max_tries=0)
    bad = Scenario().replace(s_r_prime=-2.0)  # every reward negative
    with pytest.raises(ValueError, match="S_r"):
        sample_efficiency([0], [0], {"knn": KNNBaseline()}, bad, layout=layout)


# --------------------------------------------------------------------------- as sweep tasks
def test_the_sweep_tasks_give_the_rows_of_the_experiments(layout):
    tasks = grid("b", {"model": ["knn", "oracle"]}, [0, 1], None)
    run = run_sweep(baseline_task, tasks, serial=True, progress=False)
    assert run.failures.empty
    direct = baseline_experiment(
        [0, 1], layout=layout, models={"knn": KNNBaseline(), "oracle": OracleIK(layout)}
    )
    got = run.table.set_index(["model", "seed", "platform"])["success_rate"].sort_index()
    want = direct.table.set_index(["model", "seed", "platform"])["success_rate"].sort_index()
    pd.testing.assert_series_equal(got, want, check_exact=True)
    eff = run_sweep(
        sample_efficiency_task,
        grid("e", {"model": ["knn"], "counts": ["0 2"]}, [0], None),
        serial=True,
        progress=False,
    )
    assert eff.failures.empty and list(eff.table["k"]) == [0, 2]
    ref = sample_efficiency([0], [0, 2], {"knn": KNNBaseline()}, layout=layout).table
    np.testing.assert_array_equal(eff.table["success_rate"].to_numpy(), ref["success_rate"].to_numpy())
    bad = run_sweep(baseline_task, grid("b", {"model": ["svm"]}, [0], None), serial=True, progress=False)
    assert "unknown model 'svm'" in bad.failures["message"].iloc[0]


# --------------------------------------------------------------------------- noisy demonstrations
def test_a_seeds_demonstration_stream_is_its_own():
    from gmm_grasp.experiments.comparison import demonstration_stream

    first = demonstration_stream(4).random(3)
    np.testing.assert_array_equal(first, demonstration_stream(4).random(3))
    assert not np.array_equal(first, demonstration_stream(5).random(3))
    # none of the streams the engine spawns from the seed
    for child in np.random.SeedSequence(4).spawn(8):
        assert not np.array_equal(first, np.random.default_rng(child).random(3))


def test_the_oracle_calibrates_from_the_demonstrations_it_is_given(layout):
    from gmm_grasp.experiments.comparison import noisy_demonstration_experiment
    from gmm_grasp.sim.operator import DemonstrationError

    exact = noisy_demonstration_experiment([0, 1], DemonstrationError(), layout=layout, names=["oracle"])
    assert set(exact.table["model"]) == {"oracle"} and set(exact.table["platform"]) == {"plain"}
    assert exact.table["success_rate"].eq(1.0).all()
    assert exact.table["mean_delta_d_mm"].max() < 0.01  # exact demonstrations: an exact camera
    noisy = noisy_demonstration_experiment(
        [0, 1], DemonstrationError(guide_error_mm=4.0, pixel_noise_px=1.0), layout=layout, names=["oracle"]
    )
    # a camera calibrated from noisy demonstrations misses the block centre by a visible amount
    assert noisy.table["mean_delta_d_mm"].min() > 0.3
    again = noisy_demonstration_experiment(
        [1], DemonstrationError(guide_error_mm=4.0, pixel_noise_px=1.0), layout=layout, names=["oracle"]
    )
    assert again.table["mean_delta_d_mm"].iloc[0] == noisy.table["mean_delta_d_mm"].iloc[1]


def test_noisy_demonstrations_are_what_every_model_learns_from(layout):
    from gmm_grasp.experiments.comparison import demonstration_error_task, noisy_demonstration_experiment
    from gmm_grasp.sim.operator import DemonstrationError

    clean = noisy_demonstration_experiment([2], DemonstrationError(), layout=layout, names=["knn"])
    noisy = noisy_demonstration_experiment(
        [2], DemonstrationError(guide_error_mm=5.0), layout=layout, names=["knn"]
    )
    # the nearest demonstration's joints carry the guiding error straight into the grasp
    assert noisy.table["mean_true_delta_d_mm"].iloc[0] != clean.table["mean_true_delta_d_mm"].iloc[0]
    run = run_sweep(
        demonstration_error_task,
        grid("d", {"model": ["knn"], "guide_error_mm": [5.0]}, [2], None),
        serial=True,
        progress=False,
    )
    assert run.failures.empty
    assert run.table["success_rate"].tolist() == noisy.table["success_rate"].tolist()
    assert run.table["mean_delta_d_mm"].tolist() == noisy.table["mean_delta_d_mm"].tolist()


def test_the_blocks_yaw_reaches_the_demonstrations_only_when_asked(layout):
    """DemonstrationError.block_yaw_deg and the task's ``block_yaw_deg``: at 0 (the default) the
    rows of before, bit for bit; at 45° seed 2's operator guides one demonstration again (its
    first offset would not close at its block's yaw), which knn carries into its grasps; the task
    gives the experiment's rows."""
    from gmm_grasp.data import load_table1
    from gmm_grasp.experiments.comparison import (
        demonstration_error_task,
        demonstration_stream,
        noisy_demonstration_experiment,
    )
    from gmm_grasp.experiments.sweep import Task
    from gmm_grasp.sim.executor import KinematicExecutor
    from gmm_grasp.sim.operator import DemonstrationError, record_demonstrations

    start = load_table1()
    before = noisy_demonstration_experiment([2], DemonstrationError(5.0), layout=layout, names=["knn"])
    zero = noisy_demonstration_experiment(
        [2], DemonstrationError(5.0, block_yaw_deg=0.0), layout=layout, names=["knn"]
    )
    turned = noisy_demonstration_experiment(
        [2], DemonstrationError(5.0, block_yaw_deg=45.0), layout=layout, names=["knn"]
    )
    columns = ["success_rate", "mean_delta_d_mm", "mean_true_delta_d_mm"]
    pd.testing.assert_frame_equal(zero.table[columns], before.table[columns])
    assert turned.table["mean_true_delta_d_mm"].iloc[0] != before.table["mean_true_delta_d_mm"].iloc[0]
    # the demonstrations the experiment learnt from: one moved, all close at their blocks' yaws
    rec = record_demonstrations(
        start.pixels,
        layout,
        DemonstrationError(5.0, block_yaw_deg=45.0),
        demonstration_stream(2),
        start=start,
    )
    ex = KinematicExecutor(layout)
    assert ex.run(rec.samples.joints, rec.block_xy, block_yaw=rec.block_yaw).success.all()
    assert np.sum(~ex.run(rec.samples.joints, rec.block_xy).success) == 1
    run = run_sweep(
        demonstration_error_task,
        grid("d", {"model": ["knn"], "guide_error_mm": [5.0], "block_yaw_deg": [0.0, 45.0]}, [2], None),
        serial=True,
        progress=False,
    )
    assert run.failures.empty
    for yaw, expected in ((0.0, before), (45.0, turned)):
        rows = run.table[run.table["block_yaw_deg"] == yaw]
        assert rows[columns].to_numpy().tolist() == expected.table[columns].to_numpy().tolist()
    with pytest.raises(ValueError, match=r"DemonstrationError\.block_yaw_deg"):
        demonstration_error_task(Task("d", {"model": "knn", "block_yaw_deg": -1.0}, (2,)))
