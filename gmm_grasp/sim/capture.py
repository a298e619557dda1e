"""Physical measurements of the gripper's tolerances, from which the fast executor's rule is made.

Each function runs physical trials in a :class:`gmm_grasp.sim.world.GraspWorld` and reports what
happened; ``joints`` default to the layout's reference demonstration
(:attr:`gmm_grasp.cell.CellSetup.reference_demonstration`, demonstration 10: the centre of the
demonstrated area). The capture-radius table of :mod:`gmm_grasp.sim.executor` and its height
thresholds were measured with these.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.robot.gripper import PAD_HEIGHT
from gmm_grasp.robot.kinematics import tcp_shifted, tool_yaw
from gmm_grasp.sim.executor import capture_placements

__all__ = ["measure_capture_curve", "measure_capture_radius", "measure_height_tolerance"]


def measure_capture_curve(
    world,
    offsets_mm: ArrayLike,
    directions: ArrayLike | int = 12,
    *,
    joints: ArrayLike | None = None,
    yaw: float = 0.0,
) -> dict[str, Any]:
    """Success rate of physical trials vs the block's horizontal offset from the TCP.

    For every offset (mm) and direction, the block is placed at ``TCP(joints) + offset ·
    (cos ψ, sin ψ)`` with ψ = ``tool_yaw(joints) + direction`` (directions in degrees in the
    gripper frame, 0 = towards finger 0; an int n means n equally spaced directions), and
    ``world.grasp(joints)`` is run.

    Returns a dict with ``offsets_mm`` (m,), ``directions_deg`` (k,), ``success`` (m, k) bool,
    ``reasons`` (m, k) object, ``success_rate`` (m,) - the gripper's real capture tolerance.
    """
    q = world.layout.joints_or_reference(joints)
    offsets = np.atleast_1d(np.asarray(offsets_mm, dtype=float))
    dirs = (
        np.arange(directions) * 360.0 / directions
        if np.ndim(directions) == 0 and isinstance(directions, (int, np.integer))
        else np.atleast_1d(np.asarray(directions, float))
    )
    placements = capture_placements(world.layout, q, offsets, dirs)
    succ = np.zeros(placements.shape[:2], dtype=bool)
    reasons = np.empty(placements.shape[:2], dtype=object)
    for (i, j), _ in np.ndenumerate(placements[..., 0]):
        world.place_cube(placements[i, j], yaw)
        res = world.grasp(q)
        succ[i, j] = res.success
        reasons[i, j] = res.reason
    return {
        "offsets_mm": offsets,
        "directions_deg": dirs,
        "success": succ,
        "reasons": reasons,
        "success_rate": succ.mean(axis=1),
    }


def measure_capture_radius(
    world,
    directions_deg: ArrayLike,
    *,
    joints: ArrayLike | None = None,
    lo_mm: float = 0.0,
    hi_mm: float = 40.0,
    tol_mm: float = 0.25,
    yaw: float = 0.0,
) -> NDArray[np.float64]:
    """Capture radius (mm) per direction (deg, gripper frame) by bisection with physical trials:
    the offset at which success turns into failure (assumes success at ``lo_mm`` and failure at
    ``hi_mm``). Used to tabulate :data:`gmm_grasp.sim.executor.DEFAULT_CAPTURE_RADIUS_MM`."""
    q = world.layout.joints_or_reference(joints)
    tcp = world.layout.tcp_position(q)
    base = float(tool_yaw(q))
    out = []
    for d in np.atleast_1d(np.asarray(directions_deg, dtype=float)):
        a = base + np.radians(d)
        u = np.array([np.cos(a), np.sin(a)])
        lo, hi = lo_mm, hi_mm
        while hi - lo > tol_mm:
            mid = 0.5 * (lo + hi)
            world.place_cube(tcp[:2] + mid / 1000.0 * u, yaw)
            if world.grasp(q).success:
                lo = mid
            else:
                hi = mid
        out.append(0.5 * (lo + hi))
    return np.array(out)


def measure_height_tolerance(world, dz_mm: ArrayLike, *, joints: ArrayLike | None = None) -> dict[str, Any]:
    """Physical trials with the block centred under the TCP and the grasp pose moved vertically
    by ``dz_mm`` (TCP raised for dz > 0, orientation kept).

    Returns ``dz_mm``, ``tip_clearance_mm`` (fingertips above the table), ``success``,
    ``reasons``: the vertical window in which the fingers straddle the block, the source of
    :data:`gmm_grasp.sim.executor.TIP_CLEARANCE_MIN` and ``MIN_PAD_OVERLAP``.
    """
    q0 = world.layout.joints_or_reference(joints)
    L = world.layout
    dz = np.atleast_1d(np.asarray(dz_mm, dtype=float))
    xy = L.tcp_position(q0)[:2]
    succ = np.zeros(len(dz), dtype=bool)
    reasons = np.empty(len(dz), dtype=object)
    tips = np.zeros(len(dz))
    for i, d in enumerate(dz):
        q = tcp_shifted(q0, [0.0, 0.0, d / 1000.0], L.tcp_offset)
        tips[i] = (L.tcp_position(q)[2] - PAD_HEIGHT / 2 - L.table_top_z) * 1000.0
        world.place_cube(xy)
        r = world.grasp(q)
        succ[i], reasons[i] = r.success, r.reason
    return {"dz_mm": dz, "tip_clearance_mm": tips, "success": succ, "reasons": reasons}
