"""What a grasp trial returns, whichever executor decided it (physical or fast).

The paper's outcome of a trial is whether the block was grasped; its acceptance rule for
self-taught samples is the positional deviation Δd of eq. 22. Both are here, with where the
camera saw the tool point, the pose the arm actually reached (physical trials) and, for a
recorded physical trial, the whole trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["REASONS", "TrialResult", "Trajectory"]


@dataclass(frozen=True)
class Trajectory:
    """A recorded physical trial (``GraspWorld(record=True)``), one row per physics step.

    ``t`` (T,) s from the start of the trial; ``arm_q`` (T, 6) rad, the URDF's joint states (for
    a layout whose arm is not the nominal UR3, the nominal-equivalent of that arm's joints,
    :meth:`~gmm_grasp.sim.world.GraspWorld.urdf_joints`: what a viewer replays with
    ``set_visual_state``); ``gripper_q`` (T, 3) m (finger
    travel, 0 = open); ``block_pose`` (T, 7) position (m) + quaternion (x, y, z, w);
    ``phases``: phase name -> (start time, end time) in s, in execution order
    (``approach``, ``descend``, ``close``, ``lift``, ``hold``; a trial stopped early has fewer).
    """

    t: NDArray[np.float64]
    arm_q: NDArray[np.float64]
    gripper_q: NDArray[np.float64]
    block_pose: NDArray[np.float64]
    phases: dict[str, tuple[float, float]] = field(default_factory=dict)


@dataclass(frozen=True)
class TrialResult:
    """Outcome of one grasp trial (physical or kinematic).

    Attributes
    ----------
    success : bool
        Physical: the block rose with the gripper by at least the success fraction of the lift and
        was still held at the end of the hold. Kinematic: the rule in the module docstring.
    delta_d_mm : float
        The paper's Δd: horizontal distance (mm) between the TCP and the block's centre as placed.
        Physical: the TCP the arm *reached* (``reached_tcp``); kinematic: the TCP of the joint
        vector (``ur3_fk`` + ``tcp_offset``). NaN when no grasp pose was reached (a non-finite or
        out-of-limits joint vector: no motion is attempted).
    observed_pixel : ndarray (2,)
        Where the camera sees the block-top plane point directly below that TCP:
        ``camera.project([tcp_x, tcp_y, layout.block_top_z])`` (the tables' convention), through
        the camera the world renders with (physical: ``GraspWorld.camera``, by default the
        calibrated ``layout.camera``; kinematic: ``layout.camera``). NaN as ``delta_d_mm``.
    block_pose_final : (ndarray (3,), ndarray (4,))
        Block position (m) and quaternion (x, y, z, w) at the end of the trial (kinematic: the
        placed pose, lifted by the lift height on success).
    reason : str or None
        None on success, else one of ``"missed"``, ``"slipped"``, ``"collision"``,
        ``"physics error"``, ``"joint limit"``.
    trajectory : Trajectory or None
        Only for physical trials run with ``record=True``.
    sim_time_s : float
        Simulated duration of the trial (s); 0 for kinematic trials.
    lift_mm : float
        How far the block's centre rose (mm) at the end of the trial.
    reached_joints : ndarray (6,) or None
        Physical: the arm's joint angles (rad) as its controller reports them when the descent to
        the grasp pose has settled, just before the gripper closes (for a trial stopped earlier -
        a protective stop - where the arm stopped); commanded + any execution error
        (``GraspWorld.grasp(..., joint_error=...)``) + the controller's residual tracking error.
        The joints of the layout's arm ``layout.dh`` (for another arm than the nominal one, not
        the URDF's: :meth:`~gmm_grasp.sim.world.GraspWorld.from_urdf_joints`). NaN when no
        motion was attempted. None if the executor does not report it.
    reached_tcp : ndarray (3,) or None
        Physical: the TCP position (m, UR base frame) at the same moment, from pybullet's link
        state (not from our kinematics). NaN / None as ``reached_joints``.
    """

    success: bool
    delta_d_mm: float
    observed_pixel: NDArray[np.float64]
    block_pose_final: tuple[NDArray[np.float64], NDArray[np.float64]]
    reason: str | None
    trajectory: Trajectory | None = None
    sim_time_s: float = 0.0
    lift_mm: float = 0.0
    reached_joints: NDArray[np.float64] | None = None
    reached_tcp: NDArray[np.float64] | None = None


REASONS = ("missed", "slipped", "collision", "physics error", "joint limit")
