"""The simulated work cell: the layout derived from Table 1 (``layout``), the physical pybullet
world (``world``), what a trial returns (``trial``), the fast executor that decides the same trials
from kinematics alone (``executor``), the physical measurements its rule is built from
(``capture``) and their stored records (``measured``, JSON files with the command that
regenerates each), and the checks that the platform reproduces the paper's set-up
(``validation``).

Importing this package does not import pybullet; :class:`GraspWorld` is loaded on first use.
"""

from gmm_grasp.sim.executor import KinematicExecutor, KinematicTrials
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.trial import Trajectory, TrialResult
from gmm_grasp.sim.world import HOME_Q, GraspWorld, WorldClosedError

__all__ = [
    "Layout",
    "GraspWorld",
    "WorldClosedError",
    "TrialResult",
    "Trajectory",
    "KinematicExecutor",
    "KinematicTrials",
    "HOME_Q",
]
