"""Tests for gmm_grasp.experiments.self_taught: the self-taught loop of section 3.1 with eqs. 20-23,
on the kinematic executor."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from gmm_grasp.areas import ConvexArea
from gmm_grasp.data import SampleSet, load_table1
from gmm_grasp.experiments.self_taught import STOP_REASONS, SelfTaughtRun, check_new_area, self_taught
from gmm_grasp.model.improved import ImprovedModel
from gmm_grasp.model.reward import RewardParameters
from gmm_grasp.sim.executor import KinematicExecutor
from gmm_grasp.sim.perturbation import Perturbation
from gmm_grasp.sim.trials import KinematicTrials

DEMOS = load_table1()
KAPPA = RewardParameters.default().kappa


@pytest.fixture(scope="module")
def plain(layout):
    return KinematicTrials(layout, executor=KinematicExecutor(layout))


@pytest.fixture(scope="module")
def perturbed(layout):
    return KinematicTrials(layout, Perturbation(), seed=3, executor=KinematicExecutor(layout))


@pytest.fixture(scope="module")
def model():
    return ImprovedModel().fit(DEMOS.pixels, DEMOS.joints)


@pytest.fixture(scope="module")
def run(model, plain):
    return self_taught(model, plain, rng=0)


def test_the_loop_terminates_as_eq_23_says(run):
    p = RewardParameters.default()
    assert isinstance(run, SelfTaughtRun) and run.stop_reason in STOP_REASONS
    assert run.terminated and not run.budget_exhausted and run.stop_reason == "terminated"
    n = run.n_tries
    assert len(run.to_frame()) == n == len(run.delta_d_mm) and 0 < n < run.max_tries
    np.testing.assert_array_equal(run.accepted, np.isfinite(run.delta_d_mm) & (run.delta_d_mm < 10.0))
    expected = np.where(run.accepted, p.reward(np.nan_to_num(run.delta_d_mm, nan=0.0)), 0.0)
    np.testing.assert_allclose(run.reward, expected)
    np.testing.assert_allclose(run.cumulative_reward, np.cumsum(run.reward))
    assert run.total_reward == pytest.approx(run.cumulative_reward[-1])
    # stopped at the first try where R > κ, not before
    assert run.cumulative_reward[-1] > KAPPA and np.all(run.cumulative_reward[:-1] <= KAPPA)
    assert run.accepted[-1]
    assert run.n_new_samples == run.accepted.sum() == run.model.n_new_samples_
    assert 4 <= run.n_new_samples <= 12  # the default's documented bounds
    assert run.new_area.contains(run.target_pixel).all()


def test_each_try_predicts_with_the_model_of_the_samples_before_it(run, model):
    """Replaying the run with ImprovedModel.partial_fit gives the predictions the loop made."""
    replay = ImprovedModel(**model.get_params()).fit(DEMOS.pixels, DEMOS.joints)
    for t in range(run.n_tries):
        np.testing.assert_allclose(
            replay.predict(run.block_pixel[t : t + 1])[0], run.predicted_joints[t], atol=1e-12, rtol=0
        )
        if run.accepted[t]:
            replay.partial_fit(run.sample_pixel[t : t + 1], run.sample_joints[t : t + 1])
    np.testing.assert_array_equal(replay.new_samples_, run.model.new_samples_)
    assert run.original_model is model and model.n_new_samples_ == 0  # the caller's model is untouched


def test_relabel_observed_pairs_reached_joints_with_the_tool_pixel(run):
    assert run.relabel == "observed"
    np.testing.assert_array_equal(run.sample_joints, run.reached_joints)
    np.testing.assert_array_equal(run.sample_pixel, run.tool_pixel)
    samples = run.new_samples()
    assert isinstance(samples, SampleSet) and len(samples) == run.n_new_samples
    np.testing.assert_array_equal(samples.sample, np.flatnonzero(run.accepted) + 1)
    np.testing.assert_array_equal(samples.delta_d_mm, run.delta_d_mm[run.accepted])
    np.testing.assert_array_equal(samples.X, run.model.new_samples_)


def test_relabel_target_pairs_commanded_joints_with_the_seen_pixel_and_learns_nothing(model, plain):
    run = self_taught(model, plain, rng=0, relabel="target")
    np.testing.assert_array_equal(run.sample_joints, run.predicted_joints)
    np.testing.assert_array_equal(run.sample_pixel, run.block_pixel)
    assert run.n_new_samples >= 4
    q = np.random.default_rng(0).uniform([455, 87], [725, 297], (200, 2))
    np.testing.assert_allclose(run.model.predict(q), model.predict(q), atol=1e-10, rtol=0)


def test_relabel_observed_improves_the_new_area(run, model, plain):
    rng = np.random.default_rng(9)
    px = run.new_area.sample(300, rng)
    xy = plain.place_blocks(px, rng)
    seen = plain.observe_blocks(xy, rng)
    before = plain.execute(model.predict(seen), xy, seen, rng)
    after = plain.execute(run.model.predict(seen), xy, seen, rng)
    assert after.success.mean() > before.success.mean() + 0.05
    assert np.mean(after.delta_d_mm) < np.mean(before.delta_d_mm)


def test_a_run_is_determined_by_its_seed(model, plain, perturbed):
    for platform in (plain, perturbed):
        a = self_taught(model, platform, rng=5).to_frame()
        b = self_taught(model, platform, rng=np.random.default_rng(5)).to_frame()
        assert a.equals(b)
        c = self_taught(model, platform, rng=6).to_frame()
        assert not np.array_equal(a["target_x"].to_numpy()[:1], c["target_x"].to_numpy()[:1])


def test_perturbed_platform_run_records_the_reached_joints(model, perturbed):
    run = self_taught(model, perturbed, rng=1)
    dev = run.reached_joints - run.predicted_joints - perturbed.errors.joint_offset
    assert np.abs(dev).max() < 5 * 0.025e-3 and np.abs(dev).max() > 0
    assert np.max(np.abs(run.delta_d_mm - run.true_delta_d_mm)) > 0  # observed, not the truth


# ----------------------------------------------------------------- budgets and unreachable κ


def test_budget_exhaustion_is_reported(model, plain):
    hard = RewardParameters(s_r=1.0, lam=np.log(2) / 5, s_r_prime=0.0, kappa=11.5)  # reachable in principle
    run = self_taught(model, plain, reward=hard, max_tries=15, rng=0)
    assert run.budget_exhausted and not run.terminated and run.stop_reason == "budget_exhausted"
    assert run.n_tries == 15 and run.cumulative_reward[-1] <= 11.5


def test_a_zero_budget_makes_no_try(model, plain):
    run = self_taught(model, plain, max_tries=0, rng=0)
    assert run.n_tries == 0 and run.n_new_samples == 0 and run.budget_exhausted and not run.terminated
    assert len(run.to_frame()) == 0 and run.model.n_new_samples_ == 0


def test_kappa_beyond_the_budget_is_reported_without_trying(model, plain):
    p = RewardParameters(s_r=1.0, lam=0.1, s_r_prime=0.0, kappa=20.0)  # 20 tries earn at most 20
    with pytest.warns(UserWarning, match="cannot be exceeded"):
        run = self_taught(model, plain, reward=p, max_tries=20, rng=0)
    assert run.stop_reason == "unreachable" and run.n_tries == 0
    assert not run.terminated and not run.budget_exhausted


def test_rewards_that_cannot_be_positive_never_terminate_and_say_so(model, plain):
    p = RewardParameters(s_r=1.0, lam=0.1, s_r_prime=-1.0, kappa=0.0)  # r = e^(-λΔd) - 1 <= 0
    with pytest.warns(UserWarning, match="cannot be exceeded"):
        run = self_taught(model, plain, reward=p, max_tries=10**6, rng=0)
    assert run.stop_reason == "unreachable" and run.n_tries == 0


def test_negative_rewards_are_added_and_the_run_still_ends(model, plain):
    p = RewardParameters(s_r=1.0, lam=np.log(2) / 5, s_r_prime=-0.5, kappa=1.0)
    run = self_taught(model, plain, reward=p, max_tries=60, rng=2)
    assert run.n_tries <= 60 and run.stop_reason in ("terminated", "budget_exhausted")
    acc = run.accepted
    np.testing.assert_allclose(run.reward[acc], p.reward(run.delta_d_mm[acc]))
    assert np.any(run.reward[acc] < 0)  # accepted samples beyond 5 mm cost reward
    np.testing.assert_allclose(run.cumulative_reward, np.cumsum(run.reward))


def test_a_negative_kappa_terminates_before_the_first_try(model, plain):
    p = RewardParameters(s_r=1.0, lam=0.1, s_r_prime=0.0, kappa=-0.5)
    run = self_taught(model, plain, reward=p, rng=0)
    assert run.terminated and run.n_tries == 0 and run.total_reward == 0.0


# ----------------------------------------------------------------- bad areas and arguments


def test_bad_new_areas_are_refused(model, plain):
    with pytest.raises(ValueError, match="new area.*empty rectangle"):
        self_taught(model, plain, (700.0, 600.0, 87.0, 297.0), rng=0)
    with pytest.raises(ValueError, match="empty rectangle"):
        self_taught(model, plain, (600.0, 600.0, 87.0, 297.0), rng=0)  # degenerate: no width
    with pytest.raises(ValueError, match="bounds"):
        self_taught(model, plain, (600.0, 700.0, 87.0), rng=0)
    with pytest.raises(ValueError, match="no area"):
        self_taught(model, plain, ConvexArea(np.array([[500, 100], [600, 200], [700, 300]], float)), rng=0)
    with pytest.raises(ValueError, match="overlaps the trained area"):
        self_taught(model, plain, (400.0, 600.0, 87.0, 297.0), rng=0)
    with pytest.raises(ValueError, match="leaves the 1600 x 1200 image"):
        self_taught(model, plain, (1500.0, 1700.0, 87.0, 297.0), rng=0)
    run = self_taught(model, plain, (400.0, 600.0, 87.0, 297.0), rng=0, allow_overlap=True, max_tries=10)
    assert run.n_tries <= 10


def test_check_new_area_accepts_the_default_adjacent_area(layout):
    trained = ConvexArea.hull(DEMOS.pixels)
    area = check_new_area(layout.setup.new_area_px, trained, layout.setup.sensor_size_px)
    assert area.bounds == layout.setup.new_area_px


def test_bad_arguments_are_refused(model, plain):
    with pytest.raises(ValueError, match="relabel"):
        self_taught(model, plain, relabel="commanded", rng=0)
    with pytest.raises(ValueError, match="max_tries"):
        self_taught(model, plain, max_tries=-1, rng=0)
    with pytest.raises(ValueError, match="max_tries"):
        self_taught(model, plain, max_tries=2.0, rng=0)
    with pytest.raises(ValueError, match="acceptance_mm"):
        self_taught(model, plain, acceptance_mm=0.0, rng=0)
    with pytest.raises(TypeError, match="RewardParameters"):
        self_taught(model, plain, reward=(1, 0.1, 0, 3), rng=0)
    with pytest.raises(TypeError, match="ImprovedModel"):
        self_taught(object(), plain, rng=0)
    with pytest.raises(NotFittedError):
        self_taught(ImprovedModel(), plain, rng=0)


def test_default_run_makes_no_warning(model, plain):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        self_taught(model, plain, rng=4)
