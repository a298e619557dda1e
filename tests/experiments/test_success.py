"""Tests for gmm_grasp.experiments.success: success rates in the new area and the whole experiment
for one seed (kinematic executor)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gmm_grasp.data import JOINT_NAMES, load_table1
from gmm_grasp.experiments.success import (
    COMBINATIONS,
    PAPER_FIGURES,
    ExperimentResult,
    GraspEvaluation,
    evaluate_grasps,
    run_experiment,
)
from gmm_grasp.model.improved import ImprovedModel
from gmm_grasp.model.mixture import GaussianMixtureRegressor
from gmm_grasp.model.reward import RewardParameters
from gmm_grasp.scenario import Scenario
from gmm_grasp.sim.trials import KinematicTrials

DEMOS = load_table1()


def test_the_experiment_record(draw):
    assert isinstance(draw, ExperimentResult) and draw.seed == 0
    assert draw.scenario == Scenario()
    assert draw.test_pixels.shape == (60, 2) and draw.new_area.contains(draw.test_pixels).all()
    assert set(draw.evaluations) == set(COMBINATIONS)
    for (m, p), ev in draw.evaluations.items():
        assert isinstance(ev, GraspEvaluation) and (ev.model, ev.platform) == (m, p) and ev.n == 60
        np.testing.assert_array_equal(ev.target_pixel, draw.test_pixels)
    assert draw.improved_model is draw.run.model
    assert draw.improved_model.n_new_samples_ == draw.run.n_new_samples
    assert draw.original_model.n_new_samples_ == 0


def test_both_models_face_the_same_blocks_seen_the_same_way(draw):
    for p in ("plain", "perturbed"):
        a, b = draw.evaluations[("original", p)].outcomes, draw.evaluations[("improved", p)].outcomes
        np.testing.assert_array_equal(a.block_xy, b.block_xy)
        np.testing.assert_array_equal(a.block_pixel, b.block_pixel)
    plain = draw.evaluations[("original", "plain")].outcomes
    pert = draw.evaluations[("original", "perturbed")].outcomes
    assert not np.array_equal(plain.block_xy, pert.block_xy)  # the perturbed cell places differently


def test_summary_table(draw):
    s = draw.summary()
    assert list(zip(s.model, s.platform)) == list(COMBINATIONS)
    assert list(s.paper_figure) == [PAPER_FIGURES[c] for c in COMBINATIONS]
    assert (s.n == 60).all()
    np.testing.assert_allclose(s.success_rate, s.successes / 60)
    np.testing.assert_allclose(s.within_rate, s.n_within / 60)
    for what in ("success", "within"):
        rate = s[f"{what}_rate"]
        for kind in ("wilson", "cp"):
            assert (s[f"{what}_{kind}_low"] <= rate).all() and (rate <= s[f"{what}_{kind}_high"]).all()
    row = draw.row()
    for m, p in COMBINATIONS:
        ev = draw.evaluations[(m, p)]
        assert row[f"success_{m}_{p}"] == pytest.approx(ev.success_rate)
        assert row[f"within_{m}_{p}"] == pytest.approx(ev.within_rate)
    assert row["n_new_samples"] == draw.run.n_new_samples and row["n_tries"] == draw.run.n_tries
    assert row["terminated"] == draw.run.terminated


def test_points_table(draw):
    pts = draw.points()
    assert len(pts) == 4 * 60
    for col in [
        "seed",
        "point",
        "pixel_x",
        "pixel_y",
        "distance_px",
        "direction_deg",
        "model",
        "platform",
        "success",
        "reason",
        "delta_d_mm",
        "true_delta_d_mm",
        "within",
        "block_x_m",
        "seen_x",
    ]:
        assert col in pts.columns
    assert all(f"pred_{j}" in pts.columns and f"reached_{j}" in pts.columns for j in JOINT_NAMES)
    assert (pts.distance_px >= 0).all() and (pts.seed == 0).all()
    one = pts[(pts.model == "improved") & (pts.platform == "perturbed")]
    ev = draw.evaluations[("improved", "perturbed")]
    np.testing.assert_array_equal(one.success.to_numpy(), ev.outcomes.success)
    np.testing.assert_allclose(one[[f"pred_{j}" for j in JOINT_NAMES]].to_numpy(), ev.predicted_joints)
    np.testing.assert_allclose(one.delta_d_mm.to_numpy(), ev.outcomes.delta_d_mm)
    frame = ev.to_frame()
    assert len(frame) == 60 and "seed" not in frame.columns


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_improved_model_beats_the_original_in_the_new_area(layout, seed):
    r = run_experiment(seed, layout=layout)
    row = r.row()
    for p in ("plain", "perturbed"):
        assert row[f"success_improved_{p}"] > row[f"success_original_{p}"]
        assert row[f"within_improved_{p}"] > row[f"within_original_{p}"]


def test_the_experiment_is_determined_by_its_seed(layout, draw):
    again = run_experiment(0, layout=layout)
    assert again.row() == draw.row()
    pd.testing.assert_frame_equal(again.points(), draw.points())
    other = run_experiment(1, layout=layout)
    assert not np.array_equal(other.test_pixels, draw.test_pixels)


def test_test_points_do_not_depend_on_the_self_taught_run(layout, draw):
    longer = RewardParameters(s_r=1.0, lam=np.log(2) / 5, s_r_prime=0.0, kappa=5.0)
    r = run_experiment(0, layout=layout, reward=longer)
    assert r.run.n_tries > draw.run.n_tries
    np.testing.assert_array_equal(r.test_pixels, draw.test_pixels)
    for m, p in COMBINATIONS:
        a, b = r.evaluations[(m, p)].outcomes, draw.evaluations[(m, p)].outcomes
        np.testing.assert_array_equal(a.block_pixel, b.block_pixel)
    orig = ("original", "perturbed")
    np.testing.assert_array_equal(
        r.evaluations[orig].outcomes.success, draw.evaluations[orig].outcomes.success
    )


def test_relabel_target_leaves_the_original_model(layout):
    r = run_experiment(0, layout=layout, relabel="target")
    assert r.run.n_new_samples >= 4
    for p in ("plain", "perturbed"):
        a, b = r.evaluations[("original", p)], r.evaluations[("improved", p)]
        np.testing.assert_allclose(a.predicted_joints, b.predicted_joints, atol=1e-10, rtol=0)
    row = r.row()
    assert row["success_improved_plain"] == row["success_original_plain"]


def test_training_on_the_perturbed_platform(layout):
    r = run_experiment(0, layout=layout, train_on="perturbed")
    joint_offset = r.platforms["perturbed"].errors.joint_offset
    dev = r.run.reached_joints - r.run.predicted_joints - joint_offset
    assert np.abs(dev).max() < 5 * 0.025e-3


def test_evaluate_grasps_takes_any_regressor(layout):
    platform = KinematicTrials(layout)
    models = {
        "gmr": GaussianMixtureRegressor().fit(DEMOS.pixels, DEMOS.joints),
        "improved": ImprovedModel().fit(DEMOS.pixels, DEMOS.joints),
    }
    px = np.random.default_rng(0).uniform([455, 87], [725, 297], (30, 2))
    out = evaluate_grasps(models, platform, px, rng=0, platform_name="plain")
    assert list(out) == ["gmr", "improved"]
    np.testing.assert_allclose(out["gmr"].predicted_joints, out["improved"].predicted_joints, atol=1e-12)
    np.testing.assert_array_equal(out["gmr"].outcomes.success, out["improved"].outcomes.success)
    summary = out["gmr"].summary()
    assert summary["n"] == 30 and summary["platform"] == "plain"
    with pytest.raises(ValueError, match="pixels"):
        evaluate_grasps(models, platform, np.ones((0, 2)))


def test_overrides_are_the_scenarios_flat_parameters():
    with pytest.raises(TypeError, match="no_such_field"):
        run_experiment(0, no_such_field=1)
    with pytest.raises(ValueError, match="n_test"):
        run_experiment(0, n_test=0)


def test_bad_seeds_and_areas(layout):
    with pytest.raises(ValueError, match="seed"):
        run_experiment(-1, layout=layout)
    with pytest.raises(ValueError, match="overlaps"):
        run_experiment(0, layout=layout, new_area_px=(300.0, 600.0, 87.0, 297.0))
    with pytest.raises(ValueError, match="x_max > x_min"):
        run_experiment(0, layout=layout, new_area_px=(600.0, 600.0, 87.0, 297.0))
    r = run_experiment(0, layout=layout, max_tries=0, n_test=5)
    assert r.run.n_tries == 0 and r.row()["budget_exhausted"]
    np.testing.assert_array_equal(
        r.evaluations[("improved", "plain")].predicted_joints,
        r.evaluations[("original", "plain")].predicted_joints,
    )


# ----------------------------------------------------------------- the physical executor
@pytest.fixture(scope="module")
def physical(layout):
    """A small physical experiment (at most 4 tries, 3 test points: ~5 s) and its kinematic twin."""
    kw = dict(layout=layout, n_test=3, max_tries=4)
    return run_experiment(5, executor="physical", **kw), run_experiment(5, executor="kinematic", **kw)


def test_the_physical_experiment_shares_the_kinematic_ones_random_streams(physical):
    from gmm_grasp.sim.physical_trials import PhysicalTrials

    ph, kin = physical
    assert ph.executor == "physical" and kin.executor == "kinematic" and ph.elapsed_s > kin.elapsed_s
    assert all(isinstance(p, PhysicalTrials) and p.world.closed for p in ph.platforms.values())
    np.testing.assert_array_equal(ph.test_pixels, kin.test_pixels)  # the same test points
    assert ph.run.n_tries > 0
    n = min(ph.run.n_tries, kin.run.n_tries)
    np.testing.assert_array_equal(ph.run.target_pixel[:n], kin.run.target_pixel[:n])  # plain: same targets
    np.testing.assert_array_equal(
        ph.platforms["perturbed"].errors.joint_offset, kin.platforms["perturbed"].errors.joint_offset
    )
    for c in COMBINATIONS:
        a, b = ph.evaluations[c].outcomes, kin.evaluations[c].outcomes
        np.testing.assert_array_equal(a.block_xy, b.block_xy)  # placement is the same rule
        assert np.linalg.norm(a.block_pixel - b.block_pixel, axis=1).max() < 1.5  # detected vs projected
    assert set(ph.points().columns) == set(kin.points().columns)
    assert ph.row().keys() == kin.row().keys()


def test_an_unknown_executor_is_refused(layout):
    with pytest.raises(ValueError, match="executor"):
        run_experiment(0, layout=layout, executor="real robot")


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["physical", "kinematic"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_improved_model_beats_the_original_on_both_executors(layout, seed, executor):
    """The paper's claim, on both executors and both platforms, for several seeds: after its
    self-taught run the improved model grasps more of the same 30 test points than the original."""
    result = run_experiment(seed, layout=layout, executor=executor, n_test=30)
    successes = {(row.model, row.platform): row.successes for row in result.summary().itertuples()}
    for platform in ("plain", "perturbed"):
        assert successes[("improved", platform)] > successes[("original", platform)], (platform, successes)
    assert result.run.n_new_samples > 0 and result.run.terminated


def test_a_tighter_gripper_lowers_the_rates_but_not_the_samples(layout):
    wide = run_experiment(0, layout=layout)
    tight = run_experiment(0, Scenario().replace(capture_scale=0.25), layout=layout)
    assert tight.run.n_new_samples == wide.run.n_new_samples  # accepted by Δd, not by grasps
    rate = {
        name: {c: r.evaluations[c].success_rate for c in COMBINATIONS}
        for name, r in (("wide", wide), ("tight", tight))
    }
    for c in COMBINATIONS:
        assert rate["tight"][c] <= rate["wide"][c], c
    assert rate["tight"][("original", "plain")] < rate["wide"][("original", "plain")]
    with pytest.raises(ValueError, match="capture_scale"):
        run_experiment(0, Scenario().replace(capture_scale=0.25), layout=layout, executor="physical")


def test_both_executors_take_an_uncalibrated_arm(layout):
    """A layout whose true arm has kinematic-parameter errors runs on the physical executor too
    (a tiny experiment: 4 tries, 2 test points): in the original model's test trials the
    physical tool pixel and Δd are the true arm's (the kinematic executor's for that arm at the
    same joints and blocks), not the nominal arm's (its TCP ~3.8 mm, some 9 px, away)."""
    from dataclasses import replace

    from gmm_grasp.robot.kinematics import perturbed_dh
    from gmm_grasp.sim.executor import KinematicExecutor

    arm = replace(layout, dh=perturbed_dh(np.random.default_rng(3), 1.0, 1.0))
    ph = run_experiment(5, layout=arm, executor="physical", n_test=2, max_tries=4)
    assert ph.platforms["plain"].world.arm_dh == arm.dh
    ev = ph.evaluations[("original", "plain")]
    o = ev.outcomes
    reached = o.reason != "collision"  # the arm reached the grasp pose
    assert reached.any()
    true_arm = KinematicExecutor(arm).run(ev.predicted_joints, o.block_xy)
    nominal = KinematicExecutor(layout).run(ev.predicted_joints, o.block_xy)
    np.testing.assert_allclose(o.true_delta_d_mm[reached], true_arm.delta_d_mm[reached], atol=0.15)
    # the plain platform sees the reached TCP without noise, through the calibrated camera
    to_arm = np.linalg.norm(o.tool_pixel - true_arm.observed_pixel, axis=1)[reached]
    to_nominal = np.linalg.norm(o.tool_pixel - nominal.observed_pixel, axis=1)[reached]
    assert to_arm.max() < 0.5 and to_nominal.min() > 3.0


def test_the_scenarios_gripper_member_decides_the_kinematic_trials(layout):
    """A layout built for the default gripper, a scenario naming another member: the kinematic
    executor grasps with the scenario's member (a narrower opening grasps less, a wider one more,
    the self-taught samples are accepted by Δd and do not change); the physical one refuses."""
    rate = {}
    for member in ("narrow", "default", "wide"):
        r = run_experiment(0, Scenario().replace(gripper=member), layout=layout)
        rate[member] = {c: r.evaluations[c].success_rate for c in COMBINATIONS}
        rate[member]["samples"] = r.run.n_new_samples
    assert rate["narrow"]["samples"] == rate["default"]["samples"] == rate["wide"]["samples"]
    for c in COMBINATIONS:
        assert rate["narrow"][c] <= rate["default"][c] <= rate["wide"][c], c
    assert rate["narrow"][("original", "plain")] < rate["default"][("original", "plain")]
    with pytest.raises(ValueError, match="gripper"):
        run_experiment(0, Scenario().replace(gripper="narrow"), layout=layout, executor="physical")
