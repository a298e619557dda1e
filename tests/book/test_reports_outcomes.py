"""The reports of chapters 6 and 7 (in gmm_grasp.book.reports), computed
from real experiments on the fast platform: keys, values, and agreement with the library's numbers."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from bookbuild.results import to_plain
from gmm_grasp.book import reports
from gmm_grasp.experiments.monte_carlo import one_error_at_a_time, perturbation_sweep
from gmm_grasp.experiments.stats import clopper_pearson_interval, wilson_interval
from gmm_grasp.experiments.success import (
    COMBINATIONS,
    deviation_ordering,
    failed_points,
    failure_table,
)
from gmm_grasp.sim.perturbation import Perturbation

#: the keys later tooling reads from results/06_success_rates.json
CONTRACT_06 = [
    "success_rate_original",
    "success_rate_original_perturbed",
    "success_rate_improved_sim",
    "success_rate_improved_perturbed",
]


def _json_ready(values):
    json.dumps(to_plain(values))  # what Results.record would store: finite, plain


def test_every_combination_has_a_key_a_label_and_a_paper_value():
    assert (
        set(reports.COMBO_KEYS) == set(COMBINATIONS) == set(reports.COMBO_LABELS) == set(reports.PAPER_RATES)
    )
    assert [reports.COMBO_KEYS[c] for c in COMBINATIONS] == [
        k.removeprefix("success_rate_") for k in CONTRACT_06
    ]
    assert (
        reports.PAPER_RATES[("improved", "plain")] == 0.817
        and reports.PAPER_RATES[("original", "plain")] is None
    )
    assert reports.PAPER_GAP == pytest.approx(0.067)


def test_single_draw_summary_and_table(draw):
    values = reports.single_draw_summary(
        draw.summary(), seed=0, n_tries=draw.run.n_tries, n_new_samples=draw.run.n_new_samples
    )
    _json_ready(values)
    assert (
        values["n_test"] == 60 and values["seed"] == 0 and values["n_new_samples"] == draw.run.n_new_samples
    )
    for key, combo in zip(CONTRACT_06, COMBINATIONS):
        ev = draw.evaluations[combo]
        assert values[key] == pytest.approx(ev.success_rate)
        assert values[f"{key}_ci95"] == pytest.approx(list(wilson_interval(ev.successes, 60)))
        assert values[f"{key}_ci95_exact"] == pytest.approx(list(clopper_pearson_interval(ev.successes, 60)))
        assert values[f"{key}_ci95_low"] <= values[key] <= values[f"{key}_ci95_high"]
        short = key.removeprefix("success_rate_")
        assert values[f"within_rate_{short}"] == pytest.approx(ev.within_rate)
    assert values["paper_success_rate_improved_sim"] == 0.817 and "paper_success_rate_original" not in values
    assert values["paper_in_ci95_improved_sim"] in ("inside", "outside")
    table = reports.single_draw_table(values)
    assert len(table) == 4 and table.loc[reports.COMBO_LABELS[("improved", "plain")], "paper"] == "81.7 %"


def test_monte_carlo_summary_is_nested_and_flat(mc):
    values = reports.monte_carlo_summary(mc.table, n_test=60)
    _json_ready(values)
    nested = values["monte_carlo"]
    assert nested["n_seeds"] == len(mc.table) == values["mc_n_seeds"] and nested["n_test"] == 60
    for short in ("original", "original_perturbed", "improved_sim", "improved_perturbed"):
        stats = nested[f"success_rate_{short}"]
        assert {"mean", "p5", "p95"} <= set(stats) and stats["p5"] <= stats["mean"] <= stats["p95"]
        assert values[f"mc_success_rate_{short}_mean"] == stats["mean"]
    assert nested["success_rate_improved_sim"]["mean"] == pytest.approx(
        mc.table.success_improved_plain.mean()
    )
    assert 0 <= values["mc_share_new_samples_eq_paper"] <= 1
    table = reports.monte_carlo_table(values)
    assert list(table.index) == [reports.COMBO_LABELS[c] for c in COMBINATIONS]


def test_paper_odds(mc):
    values = reports.paper_odds_summary(mc.table, n_test=60)
    _json_ready(values)
    rates = mc.table.success_improved_plain.to_numpy()
    assert values["mc_share_improved_sim_ge_81_7"] == pytest.approx(np.mean(rates >= 49 / 60 - 1e-9))
    gap = mc.table.success_improved_plain - mc.table.success_improved_perturbed
    assert values["mc_gap_mean"] == pytest.approx(gap.mean())
    assert values["mc_share_gap_ge_paper"] == pytest.approx(np.mean(gap >= 4 / 60 - 1e-9))
    assert 0.3 < values["paper_gap_fisher_p"] <= 1.0  # 49 / 60 against 45 / 60 is no evidence
    assert values["paper_gap_points"] == pytest.approx(6.7)
    # a synthetic table: rates of 49, 45 and 11 successes
    t = pd.DataFrame({f"success_{m}_{p}": [49 / 60, 45 / 60, 11 / 60] for m, p in COMBINATIONS})
    odd = reports.paper_odds_summary(t, n_test=60)
    assert odd["mc_share_improved_sim_ge_81_7"] == pytest.approx(1 / 3)
    assert odd["mc_share_improved_sim_le_18_3"] == pytest.approx(1 / 3)
    assert odd["mc_share_improved_sim_le_75"] == pytest.approx(2 / 3)


def test_draw_rank(mc):
    row = mc.table.iloc[3]
    single = {f"success_rate_{reports.COMBO_KEYS[c]}": row[f"success_{c[0]}_{c[1]}"] for c in COMBINATIONS}
    values = reports.draw_rank_summary(mc.table, single)
    r = mc.table.success_improved_plain
    assert values["draw_rank_improved_sim"] == pytest.approx(np.mean(r <= row.success_improved_plain))


def test_agreement_summary():
    agreement = pd.DataFrame(
        {
            "true_delta_d_mm": [5.0, 15.0, 20.0, 40.0],
            "kinematic_success": [True, True, False, False],
            "physical_success": [True, False, False, False],
        }
    )
    agreement["agree"] = agreement.kinematic_success == agreement.physical_success
    values = reports.agreement_summary(agreement, boundary_mm=(11.0, 32.0))
    _json_ready(values)
    assert (
        values["agreement_n"] == 4 and values["agreement_n_agree"] == 3 and values["agreement_rate"] == 0.75
    )
    assert values["agreement_boundary_n"] == 2 and values["agreement_boundary_rate"] == 0.5
    assert values["agreement_outside_n"] == 2 and values["agreement_outside_rate"] == 1.0
    assert values["agreement_ci95"] == pytest.approx(list(wilson_interval(3, 4)))


def test_executor_comparison_of_a_draw_with_itself(draw):
    table, values = reports.executor_comparison_table(draw.points(), draw.points())
    assert values["e2e_same_outcome_min"] == 1.0 and len(table) == 4
    assert values["e2e_kinematic_success_rate_improved_sim"] == pytest.approx(
        draw.evaluations[("improved", "plain")].success_rate
    )


def test_sensitivity_and_breakdown(layout):
    seeds = range(4)
    sweep = perturbation_sweep({f: Perturbation().scaled(f) for f in (0.0, 1.0, 30.0)}, seeds, layout=layout)
    sens = reports.sensitivity_table(sweep.table, sweep.unvalidated)
    assert list(sens.index) == [0.0, 1.0, 30.0] and sens.loc[0.0, "gap_mean"] == 0.0
    values = reports.sensitivity_summary(sens)
    _json_ready(values)
    assert (
        values["sens_factors"] == [0.0, 1.0, 30.0]
        and values["sens_gap_at_stated"] == sens.loc[1.0, "gap_mean"]
    )
    assert (
        values["sens_factor_reaching_paper_gap"] == 30.0
        and values["sens_factor_reaching_paper_gap_text"] == "30×"
    )
    factors, curves, gap = reports.sensitivity_curves(sweep.table)
    np.testing.assert_allclose(gap[0], sens["gap_mean"])
    assert len(curves) == 3 and all(len(v) == 3 for v in curves.values())
    bd = perturbation_sweep(one_error_at_a_time(Perturbation(), 20.0), seeds, layout=layout)
    bvals = reports.breakdown_summary(reports.sensitivity_table(bd.table, bd.unvalidated), factor=20.0)
    _json_ready(bvals)
    assert bvals["breakdown_dominant_error"] in one_error_at_a_time()
    assert bvals["breakdown_dominant_gap"] == max(
        v for k, v in bvals.items() if k.startswith("breakdown_gap_")
    )


def test_failure_readings_and_fig13(layout, draw):
    failures = failure_table(draw.points(), layout)
    values = reports.failure_readings_summary(failures)
    _json_ready(values)
    assert values["n_failed_all"] <= values["n_failed_fig11"] <= values["n_failed_any"]
    assert values["n_failed_fig11"] == 60 - draw.evaluations[("improved", "plain")].successes
    chosen = failed_points(failures, "fig11")
    fig13 = reports.fig13_summary(chosen)
    _json_ready(fig13)
    assert fig13["n_failed_points"] == len(chosen)
    assert fig13["mean_delta_d_mm_improved_sim"] == pytest.approx(chosen.delta_d_mm_improved_plain.mean())
    assert fig13["ordering_holds_text"] in ("holds", "does not hold")
    other = reports.fig13_summary(failed_points(failures, "any"), prefix="any_")
    assert all(k.startswith("any_") for k in other)
    table = reports.fig13_table(chosen)
    assert len(table) == len(chosen) and table.index[0] == 1


def test_ordering_profiles_and_commonality(layout, mc):
    order = deviation_ordering(mc.points, "fig11")
    values = reports.ordering_summary(order, prefix="mc_")
    _json_ready(values)
    defined = order[order.n_failed > 0]
    assert values["mc_share_ordered"] == pytest.approx(defined.ordered.mean())
    assert values["mc_share_original_gt_perturbed"] > 0.9  # the robust half of the paper's claim
    centres, curves, table = reports.failure_profile(mc.points, "distance_px", np.arange(0, 301, 50))
    assert len(centres) == 6 and set(table.method) == {
        "original_perturbed",
        "improved_sim",
        "improved_perturbed",
    }
    near = next(iter(curves.values()))[0]
    assert near == 0.0  # next to the trained area every method grasps
    common = reports.commonality_summary(mc.points)
    _json_ready(common)
    assert (
        common["mc_improved_sim_median_distance_failed_px"]
        > common["mc_improved_sim_median_distance_grasped_px"]
    )
    assert common["mc_improved_sim_failure_rate_near"] < common["mc_improved_sim_failure_rate_far"]
    offsets = reports.tool_offset_summary(mc.points, layout)
    _json_ready(offsets)
    assert offsets["mc_improved_sim_tool_offset_px"] > 0
    counts, worst = reports.worst_joint_summary(failure_table(mc.points, layout), prefix="mc_")
    _json_ready(worst)
    assert worst["mc_worst_joint_improved_sim"] in counts[reports.COMBO_LABELS[("improved", "plain")]]
    assert 0 < worst["mc_worst_joint_share_improved_sim"] <= 1
