"""The simulated work cell: layout (from Table 1), the physical pybullet world, and the
kinematic executor that decides the same trials from forward kinematics alone.

Importing this package does not import pybullet; :class:`GraspWorld` is loaded on first use.
"""

from gmm_grasp.sim.kinematic import (
    DEFAULT_CAPTURE_DIRECTIONS_DEG,
    DEFAULT_CAPTURE_RADIUS_MM,
    KinematicExecutor,
    KinematicTrials,
    TrialResult,
    Trajectory,
    tcp_shifted,
    tool_yaw,
)
from gmm_grasp.sim.layout import BlockSpec, Layout
from gmm_grasp.sim.world import (
    HOME_Q,
    GraspWorld,
    WorldClosedError,
    compare_executors,
    measure_capture_curve,
    measure_capture_radius,
)

__all__ = [
    "BlockSpec",
    "Layout",
    "GraspWorld",
    "WorldClosedError",
    "TrialResult",
    "Trajectory",
    "KinematicExecutor",
    "KinematicTrials",
    "DEFAULT_CAPTURE_DIRECTIONS_DEG",
    "DEFAULT_CAPTURE_RADIUS_MM",
    "HOME_Q",
    "compare_executors",
    "measure_capture_curve",
    "measure_capture_radius",
    "tcp_shifted",
    "tool_yaw",
]
