"""Chapter 8's reports and figures (gmm_grasp.chapters.ch08_beyond), on real sweeps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.colors import to_hex

from gmm_grasp.chapters.ch08_beyond import (
    baseline_summary,
    baseline_table,
    sample_efficiency,
    sample_efficiency_curves,
    sample_efficiency_summary,
    sensitivity_panels,
    sensitivity_readings,
    sweep_run_summary,
)
from gmm_grasp.chapters.paper import PAPER_CONSTANTS
from gmm_grasp.chapters.style import sweep_panels
from gmm_grasp.experiments.comparison import baseline_task, sample_efficiency_task
from gmm_grasp.experiments.models import MODELS
from gmm_grasp.experiments.sweep import (
    grid,
    run_sweep,
    sensitivity_bands,
    sensitivity_task,
    sensitivity_tasks,
)

TESTED = ["improved", "knn", "oracle"]  # models of the registry the sweeps here run


@pytest.fixture(scope="module")
def baselines():
    return run_sweep(
        baseline_task, grid("b", {"model": TESTED}, [0, 1, 2], None), serial=True, progress=False
    )


@pytest.fixture(scope="module")
def efficiency():
    tasks = grid("e", {"model": TESTED, "counts": ["0 3 6"]}, [0, 1], None)
    return run_sweep(sample_efficiency_task, tasks, serial=True, progress=False)


@pytest.fixture(scope="module")
def sensitivity():
    tasks = sensitivity_tasks("default", sweeps=["kappa", "lam", "new_area_shift_px"], n_seeds=4)
    return run_sweep(sensitivity_task, tasks, serial=True, progress=False)


def test_baseline_summary_pools_the_seeds_per_model_and_platform(baselines):
    s = baseline_summary(baselines.table, n_test=60)
    t = baselines.table
    for m in TESTED:
        for p in ("plain", "perturbed"):
            rows = t[(t.model == m) & (t.platform == p)]
            assert s[f"success_{m}_{p}_pct"] == pytest.approx(100 * rows["success_rate"].mean())
            lo, hi = s[f"success_{m}_{p}_ci95_pct"]
            assert lo <= s[f"success_{m}_{p}_pct"] <= hi
    assert s["success_oracle_plain_pct"] == 100.0 and s["baseline_n_seeds"] == 3
    assert s["best_learner"] == "improved"  # the oracle is not a learner; k-NN extrapolates poorly
    table = baseline_table(s, TESTED)
    assert list(table.index) == [MODELS[m].label for m in TESTED]
    assert table.loc[MODELS["oracle"].label, "success, plain (%)"] == 100.0


def test_sample_efficiency_curves_and_their_quoted_numbers(efficiency):
    curves = sample_efficiency_curves(efficiency.table, n_test=60)
    assert set(curves) == set(TESTED)
    k, mean, lo, hi = curves["improved"]
    assert list(k) == [0, 3, 6] and np.all(lo <= mean) and np.all(mean <= hi)
    s = sample_efficiency_summary(curves, efficiency.table, target_pct=50.0)
    t = efficiency.table
    assert s["efficiency_improved_k6_pct"] == pytest.approx(
        100 * t[(t.model == "improved") & (t.k == 6)].success_rate.mean()
    )
    assert s["efficiency_oracle_k_to_target"] == 0
    assert s["efficiency_knn_k_to_target"] in (None, 0, 3, 6)
    assert "efficiency_improved_k10_pct" not in s  # not on the grid
    fig = sample_efficiency(curves, paper=(6, 81.7))
    ax = fig.axes[0]
    assert len(ax.lines) == len(TESTED) + 1 and len(ax.collections) == len(TESTED)
    # each model drawn in its registry colour, under its registry label
    for line, m in zip(ax.lines, curves):
        assert to_hex(line.get_color()) == to_hex(MODELS[m].colour)
        assert line.get_label().startswith(MODELS[m].label)
    with pytest.raises(KeyError, match="unregistered"):
        sample_efficiency({"unregistered": curves["improved"]})
    with pytest.raises(ValueError, match="at least one model"):
        sample_efficiency({})


def test_sensitivity_panels_and_readings_follow_the_summary(sensitivity):
    bands = sensitivity_bands(sensitivity.table)
    sweeps = ["kappa", "lam", "new_area_shift_px"]
    panels = sensitivity_panels(bands, sweeps)
    assert [p["xlabel"].split()[0] for p in panels] == ["κ", "reward", "new"]
    lam = panels[1]
    assert lam["x"][0] == pytest.approx(1.25) and lam["markers"]["default"] == pytest.approx(
        5.0
    )  # half-distance, mm
    r = sensitivity_readings(bands, sweeps)
    far = bands[(bands.sweep == "new_area_shift_px") & (bands.quantity == "success_original_plain")]
    assert r["sens_new_area_shift_px_original_last_pct"] == pytest.approx(100 * far["mean"].iloc[-1])
    ranges = {s: r[f"sens_{s}_success_range_pct"] for s in sweeps}
    assert r["sens_largest_lever"] == max(ranges, key=ranges.get)
    assert r["sens_largest_constant"] in PAPER_CONSTANTS and r["sens_largest_constant"] != "new_area_shift_px"
    fig = sweep_panels(panels)
    assert len(fig.axes) == 2 * len(sweeps)
    labels = fig.axes[len(sweeps)].get_legend_handles_labels()[1]  # the first success panel (row 2)
    assert "improved, plain, 95 % CI of the mean" in labels
    with pytest.raises(ValueError, match="no sweep 'acceptance_mm'"):
        sensitivity_panels(bands, ["acceptance_mm"])
    assert sweep_run_summary(sensitivity, "s") == {
        "s_n_tasks": len(sensitivity.tasks),
        "s_n_failed": 0,
        "s_n_rows": len(sensitivity.table),
    }
    assert not any(isinstance(v, float) and math.isnan(v) for v in r.values())


@pytest.fixture(scope="module")
def demonstrations():
    from gmm_grasp.experiments.comparison import demonstration_error_task

    tasks = grid(
        "d", {"model": ["knn", "oracle"], "guide_error_mm": [0.0, 5.0], "pixel_noise_px": [0.5]}, [0, 1], None
    )
    return run_sweep(demonstration_error_task, tasks, serial=True, progress=False)


def test_the_noisy_demonstration_sweep_reads_as_curves_and_numbers(demonstrations):
    from gmm_grasp.chapters.ch08_beyond import demonstration_error_summary, model_curves, model_success_curves

    t = demonstrations.table
    assert demonstrations.failures.empty and len(t) == 2 * 2 * 2
    curves = model_curves(t, "guide_error_mm", n_test=60)
    assert list(curves) == ["knn", "oracle"]
    for model, (x, mean, lo, hi) in curves.items():
        assert x.tolist() == [0.0, 5.0]
        for j, e in enumerate(x):
            rates = 100 * t[(t.model == model) & (t.guide_error_mm == e)]["success_rate"]
            assert mean[j] == pytest.approx(rates.mean())
        assert np.all(lo <= mean + 1e-9) and np.all(mean <= hi + 1e-9)
    s = demonstration_error_summary(curves, t)
    assert (s["demo_error_first_mm"], s["demo_error_last_mm"], s["demo_error_n_seeds"]) == (0.0, 5.0, 2)
    assert s["demo_error_pixel_noise_px"] == 0.5
    assert s["demo_error_oracle_first_pct"] == curves["oracle"][1][0]
    losses = {m: c[1][0] - c[1].min() for m, c in curves.items()}
    worst = max(losses, key=losses.get)
    assert s["demo_error_max_loss_pct"] == losses[worst] >= 0
    assert s["demo_error_max_loss_label"] == MODELS[worst].label
    fig = model_success_curves(curves, xlabel="σ (mm)")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "σ (mm)" and "(%)" in ax.get_ylabel()
    assert [to_hex(line.get_color()) for line in ax.get_lines()] == [to_hex(MODELS[m].colour) for m in curves]
    with pytest.raises(KeyError):
        model_success_curves({"svm": curves["knn"]}, xlabel="σ (mm)")


def _efficiency_table(curves_pct):
    """A sample-efficiency table of given per-seed curves: {seed: [success % at k = 0, 2, 4]}."""
    import pandas as pd

    rows = [
        {"seed": s, "model": "improved", "k": k, "success_rate": r / 100}
        for s, curve in curves_pct.items()
        for k, r in zip((0, 2, 4), curve)
    ]
    return pd.DataFrame(rows)


def test_samples_to_target_and_its_interval_over_seeds():
    from gmm_grasp.chapters.ch08_beyond import samples_to_target

    same = _efficiency_table({s: [50, 85, 90] for s in range(5)})
    assert samples_to_target(same, "improved", 81.7) == (2, 2.0, 2.0)  # no spread, no interval
    spread = _efficiency_table({0: [50, 70, 90], 1: [50, 95, 95], 2: [50, 85, 95], 3: [50, 60, 70]})
    point, lo, hi = samples_to_target(spread, "improved", 81.7, n_boot=4000)
    assert point == 4  # the mean at k = 2 is 77.5 %, at k = 4 it is 87.5 %
    assert lo == 2.0  # resamples rich in seeds 1 and 2 reach it at k = 2
    assert hi is None  # and some (seed 3 drawn four times) never do on this grid
    assert samples_to_target(spread, "improved", 81.7, n_boot=4000) == (point, lo, hi)  # seeded
    assert samples_to_target(spread, "improved", 99.0) == (None, None, None)
