"""Tests for gmm_grasp.experiments.monte_carlo: the whole experiment over many seeds, batched."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gmm_grasp.experiments.monte_carlo import (
    KINEMATIC_ERRORS,
    MonteCarloResult,
    executor_agreement,
    monte_carlo,
    one_error_at_a_time,
)
from gmm_grasp.experiments.success import COMBINATIONS, run_experiment
from gmm_grasp.sim.perturbation import Perturbation

SEEDS = [3, 0, 7, 11]


@pytest.fixture(scope="module")
def mc(layout):
    return monte_carlo(SEEDS, layout=layout)


def _assert_rows_equal(row: dict, mc_row: pd.Series) -> None:
    for key, value in row.items():
        if key == "seed":
            continue
        if isinstance(value, float):
            assert mc_row[key] == pytest.approx(value, rel=1e-9, abs=1e-9), key
        else:
            assert mc_row[key] == value, key


def test_table_has_one_row_per_seed(mc):
    assert isinstance(mc, MonteCarloResult) and mc.n_seeds == 4
    assert list(mc.table.seed) == SEEDS
    for col in ("n_tries", "n_new_samples", "terminated", "budget_exhausted", "stop_reason", "total_reward"):
        assert col in mc.table
    for m, p in COMBINATIONS:
        assert f"success_{m}_{p}" in mc.table and f"within_{m}_{p}" in mc.table
    assert len(mc.points) == 4 * 4 * 60 and set(mc.points.seed) == set(SEEDS)
    assert mc.elapsed_s > 0


@pytest.mark.parametrize("overrides", [{}, {"train_on": "perturbed"}, {"relabel": "target", "mode": "mean"}])
def test_a_seed_gives_the_same_numbers_alone_and_among_others(layout, overrides):
    batch = monte_carlo(SEEDS, layout=layout, **overrides).table.set_index("seed")
    for seed in (0, 11):
        _assert_rows_equal(run_experiment(seed, layout=layout, **overrides).row(), batch.loc[seed])


def test_points_match_the_single_seed_records(layout, mc):
    single = run_experiment(7, layout=layout).points()
    batch = mc.points[mc.points.seed == 7].reset_index(drop=True)
    pd.testing.assert_frame_equal(single, batch, check_exact=False, rtol=1e-9, atol=1e-9)


def test_summary(mc):
    s = mc.summary()
    assert list(s.columns) == ["mean", "std", "p5", "median", "p95"]
    assert "seed" not in s.index and "stop_reason" not in s.index
    row = s.loc["success_improved_plain"]
    assert row.p5 <= row["median"] <= row.p95
    assert row["mean"] == pytest.approx(mc.table.success_improved_plain.mean())
    assert s.loc["terminated", "mean"] == pytest.approx(mc.table.terminated.mean())
    custom = mc.summary((10, 90))
    assert "p10" in custom.columns and "p90" in custom.columns


def test_the_improved_model_wins_on_average(mc):
    t = mc.table
    for p in ("plain", "perturbed"):
        assert (t[f"success_improved_{p}"] > t[f"success_original_{p}"]).all()


def test_seeds_as_a_count_and_without_points(layout):
    r = monte_carlo(3, layout=layout, keep_points=False, n_test=10)
    assert list(r.table.seed) == [0, 1, 2] and r.points is None and r.scenario.n_test == 10
    with pytest.raises(ValueError, match="seeds"):
        monte_carlo(0, layout=layout)
    with pytest.raises(ValueError, match="seeds"):
        monte_carlo([], layout=layout)


@pytest.mark.filterwarnings("ignore:.*block yaw relative to the fingers")
def test_a_larger_joint_offset_lowers_the_perturbed_success_rate(layout):
    """The perturbation's magnitudes reach the experiment's trials (and only the perturbed ones).

    A random offset can as well cancel part of the original model's extrapolation error in the new
    area as add to it, so at moderate offsets only the accurate (improved) model must suffer."""
    seeds = range(8)

    def table(offset_mrad):
        p = Perturbation(joint_offset_mrad=offset_mrad)
        return monte_carlo(seeds, layout=layout, keep_points=False, errors=p).table

    small, large, huge = table(0.5), table(30.0), table(60.0)
    assert large.success_improved_perturbed.mean() < small.success_improved_perturbed.mean() - 0.1
    for m in ("original", "improved"):
        assert huge[f"success_{m}_perturbed"].mean() < small[f"success_{m}_perturbed"].mean() - 0.3
        np.testing.assert_array_equal(large[f"success_{m}_plain"], small[f"success_{m}_plain"])


# ----------------------------------------------------------------- physical replay, sweeps
def test_executor_agreement_replays_the_chosen_trials(layout, mc):
    out = executor_agreement(mc.points, 4, seed=1, layout=layout)
    assert len(out) == 4 and out.agree.dtype == bool
    assert list(out.columns[:4]) == ["seed", "point", "model", "platform"]
    again = executor_agreement(mc.points, 4, seed=1, layout=layout)
    pd.testing.assert_frame_equal(out, again)  # the choice and pybullet are deterministic
    # the rows are the Monte Carlo's own, in its order, with its kinematic outcome
    merged = out.merge(mc.points, on=["seed", "point", "model", "platform"])
    assert len(merged) == 4
    np.testing.assert_array_equal(merged.kinematic_success, merged.success)
    np.testing.assert_array_equal(out.agree, out.kinematic_success == out.physical_success)
    # the physical arm reached the same pose: its TCP lands where the kinematic one did (unless a
    # protective stop halted it above the block: then it reports where it stopped)
    reached = (out.physical_reason != "collision").to_numpy()
    assert reached.any()
    np.testing.assert_allclose(out.physical_true_delta_d_mm[reached], out.true_delta_d_mm[reached], atol=1.0)
    with pytest.raises(ValueError, match="n"):
        executor_agreement(mc.points, 0, layout=layout)


def test_one_error_at_a_time():
    base = Perturbation()
    errors = one_error_at_a_time(base, 3.0)
    assert tuple(errors) == KINEMATIC_ERRORS and "sensor_noise" not in errors
    for name, p in errors.items():
        assert getattr(p, name) == pytest.approx(3.0 * getattr(base, name))
        assert all(getattr(p, other) == 0 for other in KINEMATIC_ERRORS if other != name)
