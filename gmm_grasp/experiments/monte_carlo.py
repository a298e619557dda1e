"""Monte Carlo over seeds of the whole experiment: how much of a success rate is luck.

One seed of the experiment (:func:`gmm_grasp.experiments.success.run_experiment`) is one
self-taught run and one set of 60 test points; its success rates carry the binomial noise of 60
trials (±12 points at 95 %) *and* the luck of that run's samples and of that perturbed cell.
:func:`monte_carlo` repeats the whole experiment over many seeds with the kinematic executor and
reports the spread.

It is batched across seeds and test points: the self-taught runs of all seeds advance side by
side, one try per run per step, with every run's prediction in one vectorised call
(:class:`gmm_grasp.model.improved.ImprovedModelStack`) and the plain platform's trials of all
runs in one call; the test phase predicts and executes all seeds' test points at once. Every
seed keeps its own random streams, so a seed's row equals ``run_experiment(seed).row()``.

Two companions: :func:`executor_agreement` replays a random subsample of a Monte Carlo's trials
physically (pybullet) to check that the kinematic executor decided them as the physical one
would, and :func:`one_error_at_a_time` gives the perturbations of chapter 6's breakdown (the
sweep over perturbations is :func:`gmm_grasp.experiments.sweep.perturbation_sweep`).
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
import pandas as pd

from gmm_grasp.data import JOINT_NAMES, SampleSet
from gmm_grasp.experiments.stats import bands
from gmm_grasp.experiments.success import (
    experiment_lanes,
    points_table,
    scenario_with,
    seed_table,
)
from gmm_grasp.scenario import Scenario
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.perturbation import Perturbation

__all__ = [
    "DEFAULT_N_SEEDS",
    "KINEMATIC_ERRORS",
    "MonteCarloResult",
    "executor_agreement",
    "monte_carlo",
    "one_error_at_a_time",
]

#: Default number of seeds.
DEFAULT_N_SEEDS: int = 200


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
    scenario : Scenario
    elapsed_s : float
        Wall time of the whole Monte Carlo.
    """

    table: pd.DataFrame
    points: pd.DataFrame | None
    scenario: Scenario
    elapsed_s: float

    @property
    def n_seeds(self) -> int:
        return len(self.table)

    def summary(self, percentiles: tuple[float, float] = (5.0, 95.0)) -> pd.DataFrame:
        """Bands over the seeds (:func:`~gmm_grasp.experiments.stats.bands`) of every numeric or
        boolean column of :attr:`table` but ``seed`` (booleans as fractions), one row per column
        (index ``quantity``): mean, std, the low percentile, median, the high percentile."""
        t = self.table
        cols = [
            c
            for c in t.columns
            if c != "seed" and (t[c].dtype == bool or np.issubdtype(t[c].dtype, np.number))
        ]
        lo, hi = percentiles
        b = bands(t, cols, percentiles=percentiles).set_index("quantity")
        return b[["mean", "std", f"p{lo:g}", "median", f"p{hi:g}"]]


def monte_carlo(
    seeds: int | Iterable[int] = DEFAULT_N_SEEDS,
    scenario: Scenario | None = None,
    *,
    layout: Layout | None = None,
    demos: SampleSet | None = None,
    keep_points: bool = True,
    **overrides: Any,
) -> MonteCarloResult:
    """Repeat the whole experiment over ``seeds`` with the kinematic executor.

    Parameters
    ----------
    seeds : int or iterable of int
        An int n means seeds 0 ... n − 1 (default 200).
    scenario : Scenario, optional
        As :func:`run_experiment`; keyword ``overrides`` replace its fields.
    layout, demos : optional
        The cell and the demonstrations (default: derived from Table 1).
    keep_points : bool
        Keep the per-point records (4 x n_test rows per seed) in :attr:`MonteCarloResult.points`.
    """
    t0 = time.perf_counter()
    scenario = scenario_with(scenario, overrides)
    ex = experiment_lanes(seeds, scenario, layout, demos)
    table = seed_table(ex)
    points = points_table(ex) if keep_points else None
    return MonteCarloResult(table=table, points=points, scenario=scenario, elapsed_s=time.perf_counter() - t0)


# --------------------------------------------------------------------------- physical check
def executor_agreement(
    points: pd.DataFrame,
    n: int,
    seed: int = 0,
    *,
    layout: Layout | None = None,
    world: Any = None,
) -> pd.DataFrame:
    """Replay ``n`` randomly chosen trials of per-point records physically and compare outcomes.

    Each chosen trial (a row of :attr:`MonteCarloResult.points` or
    :meth:`~gmm_grasp.experiments.success.ExperimentResult.points` of a kinematic experiment) is
    run again in a :class:`~gmm_grasp.sim.world.GraspWorld`: the block put down where it was
    (``block_x_m``, ``block_y_m``, yaw 0), the commanded joints (``pred_<joint>``) executed with
    the trial's execution error (``reached_<joint>`` − ``pred_<joint>``: the perturbed cell's joint
    offset and the trial's joint noise), so the physical arm reaches the joints the kinematic
    executor decided at. Only the decision differs.

    Parameters
    ----------
    points : DataFrame
        Per-point records with the columns above and ``success``, ``reason``, ``true_delta_d_mm``.
    n : int >= 1
        Trials to replay (all of them if there are fewer), drawn without replacement.
    seed : int
        Seeds the choice of trials.
    layout : Layout, optional
        The cell (default ``Layout.from_demonstrations()``); ignored if ``world`` is given.
    world : GraspWorld, optional
        The world to replay in (default: a new one, closed afterwards).

    Returns
    -------
    DataFrame, one row per replayed trial in the order of ``points``: seed, point, model,
    platform, true_delta_d_mm (the kinematic TCP-block distance), kinematic_success,
    kinematic_reason, physical_success, physical_reason, physical_true_delta_d_mm (the reached
    TCP's distance in pybullet), agree.
    """
    from gmm_grasp.model import checks

    checks.integer_scalar("n", n, 1)
    idx = np.sort(np.random.default_rng(seed).choice(len(points), size=min(n, len(points)), replace=False))
    rows = points.iloc[idx]
    pred = rows[[f"pred_{j}" for j in JOINT_NAMES]].to_numpy(float)
    reached = rows[[f"reached_{j}" for j in JOINT_NAMES]].to_numpy(float)
    xy = rows[["block_x_m", "block_y_m"]].to_numpy(float)
    from gmm_grasp.sim.physical_trials import grasp_trials  # pybullet: only for this check

    own = world is None
    if own:
        from gmm_grasp.sim.world import GraspWorld

        world = GraspWorld(layout=Layout.from_demonstrations() if layout is None else layout)
    try:
        success, reason, _, _, true_dd = grasp_trials(world, pred, xy, reached - pred)
    finally:
        if own:
            world.close()
    keep = [c for c in ("seed", "point", "model", "platform", "true_delta_d_mm") if c in rows.columns]
    out = rows[keep].reset_index(drop=True)
    out["kinematic_success"] = rows["success"].to_numpy(bool)
    out["kinematic_reason"] = rows["reason"].to_numpy(object)
    out["physical_success"] = success
    out["physical_reason"] = reason
    out["physical_true_delta_d_mm"] = true_dd
    out["agree"] = out["kinematic_success"] == out["physical_success"]
    return out


# --------------------------------------------------------------------------- perturbation sweeps
#: The :class:`Perturbation` fields the kinematic executor uses (``sensor_noise`` acts only on rendered
#: images, which the kinematic executor does not make; see :class:`~gmm_grasp.sim.trials.KinematicTrials`).
KINEMATIC_ERRORS: tuple[str, ...] = tuple(f.name for f in fields(Perturbation) if f.name != "sensor_noise")


def one_error_at_a_time(base: Perturbation | None = None, factor: float = 1.0) -> dict[str, Perturbation]:
    """One perturbation per error the kinematic executor uses (:data:`KINEMATIC_ERRORS`): that error
    at ``factor`` times its magnitude in ``base`` (default ``Perturbation()``), every other zero."""
    base = Perturbation() if base is None else base
    none = Perturbation.none()
    return {name: replace(none, **{name: getattr(base, name) * factor}) for name in KINEMATIC_ERRORS}
