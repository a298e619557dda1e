"""Monte Carlo over seeds of the whole experiment: how much of a success rate is luck.

One seed of the experiment (:func:`gmm_grasp.experiments.success.run_experiment`) is one
self-taught run and one set of 60 test points; its success rates carry the binomial noise of 60
trials (±12 points at 95 %) *and* the luck of that run's samples and of that perturbed cell.
:func:`monte_carlo` repeats the whole experiment over many seeds with the fast platform and
reports the spread.

It is batched across seeds and test points: the self-taught runs of all seeds advance side by
side, one try per run per step, with every run's prediction in one vectorised call
(:class:`gmm_grasp.model.improved.ImprovedModelStack`) and the plain platform's trials of all
runs in one call; the test phase predicts and executes all seeds' test points at once. Every
seed keeps its own random streams, so a seed's row equals ``run_experiment(seed).row()``.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from gmm_grasp.data import SampleSet
from gmm_grasp.experiments.success import (
    ExperimentConfig,
    _config,
    experiment_lanes,
    points_table,
    seed_table,
)
from gmm_grasp.sim.layout import Layout

__all__ = ["DEFAULT_N_SEEDS", "MonteCarloResult", "monte_carlo", "summarize"]

#: Default number of seeds.
DEFAULT_N_SEEDS: int = 200


def summarize(table: pd.DataFrame, percentiles: tuple[float, float] = (5.0, 95.0)) -> pd.DataFrame:
    """Mean, standard deviation, low percentile, median and high percentile of every numeric or
    boolean column of ``table`` except ``seed`` (booleans as fractions); one row per column."""
    cols = [
        c
        for c in table.columns
        if c != "seed" and (table[c].dtype == bool or np.issubdtype(table[c].dtype, np.number))
    ]
    values = table[cols].astype(float)
    lo, hi = percentiles
    out = pd.DataFrame(
        {
            "mean": values.mean(),
            "std": values.std(ddof=1) if len(values) > 1 else np.nan,
            f"p{lo:g}": values.quantile(lo / 100.0),
            "median": values.median(),
            f"p{hi:g}": values.quantile(hi / 100.0),
        }
    )
    out.index.name = "quantity"
    return out


@dataclass(frozen=True, eq=False)
class MonteCarloResult:
    """The whole experiment over many seeds.

    Attributes
    ----------
    table : DataFrame
        One row per seed: seed, n_tries, n_new_samples, total_reward, terminated,
        budget_exhausted, stop_reason, ``success_<model>_<platform>`` and
        ``within_<model>_<platform>`` (fraction of test points with Δd < acceptance radius) and
        ``mean_delta_d_mm_<model>_<platform>``, for model in (original, improved) and platform in
        (plain, perturbed).
    points : DataFrame or None
        Per-point records of every seed (as :meth:`ExperimentResult.points`), if kept.
    config : ExperimentConfig
    elapsed_s : float
        Wall time of the whole Monte Carlo.
    """

    table: pd.DataFrame
    points: pd.DataFrame | None
    config: ExperimentConfig
    elapsed_s: float

    @property
    def n_seeds(self) -> int:
        return len(self.table)

    def summary(self, percentiles: tuple[float, float] = (5.0, 95.0)) -> pd.DataFrame:
        """:func:`summarize` of :attr:`table`: mean, std, 5th / 50th / 95th percentile per column."""
        return summarize(self.table, percentiles)


def monte_carlo(
    seeds: int | Iterable[int] = DEFAULT_N_SEEDS,
    config: ExperimentConfig | None = None,
    *,
    layout: Layout | None = None,
    demos: SampleSet | None = None,
    keep_points: bool = True,
    **overrides: Any,
) -> MonteCarloResult:
    """Repeat the whole experiment over ``seeds`` with the fast platform.

    Parameters
    ----------
    seeds : int or iterable of int
        An int n means seeds 0 ... n − 1 (default 200).
    config : ExperimentConfig, optional
        As :func:`run_experiment`; keyword ``overrides`` replace its fields.
    layout, demos : optional
        The cell and the demonstrations (default: derived from Table 1).
    keep_points : bool
        Keep the per-point records (4 x n_test rows per seed) in :attr:`MonteCarloResult.points`.
    """
    t0 = time.perf_counter()
    config = _config(config, overrides)
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ValueError(f"seeds must be >= 1 (or a sequence of seeds), got {seeds}")
        seeds = range(int(seeds))
    ex = experiment_lanes(seeds, config, layout, demos)
    table = seed_table(ex)
    points = points_table(ex) if keep_points else None
    return MonteCarloResult(table=table, points=points, config=config, elapsed_s=time.perf_counter() - t0)
