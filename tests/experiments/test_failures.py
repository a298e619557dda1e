"""Tests for gmm_grasp.experiments.failures: Fig. 13's points where grasping failed, under each
reading of the paper's sentence, and the ordering of the mean Δd there."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gmm_grasp.data import JOINT_NAMES
from gmm_grasp.experiments.failures import FAILURE_READINGS, deviation_ordering, failed_points, failure_table
from gmm_grasp.experiments.success import COMBINATIONS, PAPER_FIGURES, PAPER_METHODS


def test_failure_table(layout, draw):
    table = failure_table(draw.points())
    assert len(table) > 0 and (table.n_failed > 0).all()
    for m, p in COMBINATIONS:
        assert f"success_{m}_{p}" in table and f"delta_d_mm_{m}_{p}" in table
    failed_somewhere = (~draw.points().success).groupby(draw.points().point).any()
    assert set(table.point) == set(failed_somewhere[failed_somewhere].index)
    with_joints = failure_table(draw.points(), layout)
    for m, p in COMBINATIONS:
        assert set(with_joints[f"worst_joint_{m}_{p}"]) <= set(JOINT_NAMES)
    # where the original model failed on the plain platform, a joint is off by a visible amount
    failed = ~with_joints.success_original_plain
    assert (with_joints.loc[failed, "worst_joint_dev_mrad_original_plain"].abs() > 1.0).all()


# ----------------------------------------------------------------- the readings of Fig. 13
def _failures(rows):
    """A failure table of (original perturbed, improved plain, improved perturbed) outcomes."""
    data = {"seed": 0, "point": np.arange(len(rows))}
    for k, (m, p) in enumerate(PAPER_METHODS):
        data[f"success_{m}_{p}"] = [bool(r[k]) for r in rows]
        data[f"delta_d_mm_{m}_{p}"] = 10.0 + k
    data["success_original_plain"] = True
    return pd.DataFrame(data)


def test_failed_points_under_each_reading():
    table = _failures([(0, 0, 0), (0, 1, 1), (1, 0, 1), (0, 1, 0), (1, 1, 1)])
    assert failed_points(table, "fig11").point.tolist() == [0, 2]
    assert failed_points(table, "all").point.tolist() == [0]
    assert failed_points(table, "any").point.tolist() == [0, 1, 2, 3]
    assert set(FAILURE_READINGS) == {"fig11", "all", "any"}
    assert PAPER_METHODS == tuple(c for c, fig in PAPER_FIGURES.items() if fig)
    with pytest.raises(ValueError, match="reading"):
        failed_points(table, "some")


def test_deviation_ordering_per_seed(draw):
    points = draw.points()
    out = deviation_ordering(points, "fig11")
    assert out.seed.tolist() == [0] and list(out.columns[:2]) == ["seed", "n_failed"]
    failed = failed_points(failure_table(points), "fig11")
    assert out.n_failed.iloc[0] == len(failed)
    for m, p in PAPER_METHODS:
        assert out[f"mean_delta_d_mm_{m}_{p}"].iloc[0] == pytest.approx(failed[f"delta_d_mm_{m}_{p}"].mean())
    row = out.iloc[0]
    assert row.original_gt_perturbed == (
        row.mean_delta_d_mm_original_perturbed > row.mean_delta_d_mm_improved_perturbed
    )
    assert row.perturbed_gt_plain == (
        row.mean_delta_d_mm_improved_perturbed > row.mean_delta_d_mm_improved_plain
    )
    assert row.ordered == (row.original_gt_perturbed and row.perturbed_gt_plain)


def test_deviation_ordering_of_a_seed_without_failures():
    pts = []
    for m, p in COMBINATIONS:
        pts.append(
            pd.DataFrame(
                {
                    "seed": [3, 3],
                    "point": [0, 1],
                    "model": m,
                    "platform": p,
                    "success": True,
                    "delta_d_mm": 2.0,
                }
            )
        )
    out = deviation_ordering(pd.concat(pts, ignore_index=True), "any")
    assert out.n_failed.tolist() == [0] and not out.ordered.any()
    assert np.isnan(out.mean_delta_d_mm_original_perturbed.iloc[0])
