"""The experiments of the paper's section 4.2, run on any grasping platform.

``self_taught`` is the self-taught expansion of section 3.1 (draw a target in the new area,
predict, execute, observe, accept if Δd < the acceptance radius, reward by eq. 22, stop by
eq. 23); ``success`` measures grasp success rates in the new area for the original and the
improved model on the plain and the perturbed platform (the paper's Figs. 10-12), and runs the
whole experiment for one seed; ``failures`` reads Fig. 13's points where grasping failed off its
records; ``monte_carlo`` repeats it over many seeds, batched across seeds
and test points; ``stats`` holds the binomial confidence intervals they report.

Everything here talks to a platform only through the :class:`gmm_grasp.sim.trials.Trials`
protocol (place, observe, execute) and to the models only through their estimators.
"""

from gmm_grasp.experiments.failures import failure_table
from gmm_grasp.experiments.monte_carlo import MonteCarloResult, monte_carlo
from gmm_grasp.experiments.self_taught import RELABELS, SelfTaughtRun, self_taught
from gmm_grasp.experiments.stats import clopper_pearson_interval, wilson_interval
from gmm_grasp.experiments.success import (
    ExperimentResult,
    GraspEvaluation,
    evaluate_grasps,
    run_experiment,
)

__all__ = [
    "RELABELS",
    "ExperimentResult",
    "GraspEvaluation",
    "MonteCarloResult",
    "SelfTaughtRun",
    "clopper_pearson_interval",
    "failure_table",
    "monte_carlo",
    "run_experiment",
    "evaluate_grasps",
    "self_taught",
    "wilson_interval",
]
