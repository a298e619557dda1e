"""Physical measurements of the gripper's tolerances, from which the fast executor's rule is made.

Each ``measure_*`` function runs physical trials in a :class:`gmm_grasp.sim.world.GraspWorld` and
reports what happened; ``joints`` default to the layout's reference demonstration
(:attr:`gmm_grasp.cell.CellSetup.reference_demonstration`, demonstration 10: the centre of the
demonstrated area). The capture-radius table of :mod:`gmm_grasp.sim.executor` and its height
thresholds were measured with these; :func:`capture_radius_record` and
:func:`height_tolerance_record` repeat those measurements in a default world and return them as
the records stored in ``gmm_grasp/sim/measured/`` (written by ``python -m gmm_grasp.sim.measured
capture_radius`` / ``height_tolerance``, see :mod:`gmm_grasp.sim.measured`).
"""

from __future__ import annotations

import datetime
from decimal import ROUND_HALF_UP, Decimal
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.robot.gripper import PAD_HEIGHT, gripper_spec
from gmm_grasp.robot.kinematics import tcp_shifted, tool_yaw
from gmm_grasp.sim.executor import capture_placements
from gmm_grasp.sim.measured import code_version

__all__ = [
    "capture_radius_record",
    "height_tolerance_record",
    "measure_capture_curve",
    "measure_capture_radius",
    "measure_height_thresholds",
    "measure_height_tolerance",
]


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
    ``hi_mm``), the midpoint of the final bracket (narrower than ``tol_mm``): ``ceil(log2((hi_mm -
    lo_mm) / tol_mm))`` trials per direction. Used to tabulate
    :data:`gmm_grasp.sim.executor.DEFAULT_CAPTURE_RADIUS_MM` (:func:`capture_radius_record`)."""
    q = world.layout.joints_or_reference(joints)
    tcp = world.layout.tcp_position(q)
    base = float(tool_yaw(q, world.layout.dh))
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
    :data:`gmm_grasp.sim.executor.TIP_CLEARANCE_MIN` and ``MIN_PAD_OVERLAP``
    (:func:`measure_height_thresholds` walks it).
    """
    q0 = world.layout.joints_or_reference(joints)
    L = world.layout
    dz = np.atleast_1d(np.asarray(dz_mm, dtype=float))
    xy = L.tcp_position(q0)[:2]
    succ = np.zeros(len(dz), dtype=bool)
    reasons = np.empty(len(dz), dtype=object)
    tips = np.zeros(len(dz))
    for i, d in enumerate(dz):
        q = tcp_shifted(q0, [0.0, 0.0, d / 1000.0], L.tcp_offset, dh=L.dh)
        tips[i] = (L.tcp_position(q)[2] - PAD_HEIGHT / 2 - L.table_top_z) * 1000.0
        world.place_cube(xy)
        r = world.grasp(q)
        succ[i], reasons[i] = r.success, r.reason
    return {"dz_mm": dz, "tip_clearance_mm": tips, "success": succ, "reasons": reasons}


def _bisection_steps(lo_mm: float, hi_mm: float, tol_mm: float) -> int:
    n, width = 0, hi_mm - lo_mm
    while width > tol_mm:
        width, n = width / 2, n + 1
    return n


def measure_height_thresholds(
    world,
    *,
    joints: ArrayLike | None = None,
    step_down_mm: float = 0.05,
    step_up_mm: float = 0.1,
    max_mm: float = 40.0,
) -> dict[str, Any]:
    """Walk the grasp pose down, then up, from ``joints`` (block centred under the TCP) until a
    trial fails, in steps of ``step_down_mm`` / ``step_up_mm`` (pose k = ``joints`` moved by
    k steps, :func:`measure_height_tolerance`; at most ``max_mm`` either way).

    Returns the fingertips' clearance above the table (mm) at the bracket of each transition:
    ``tips_grasp_mm`` (last success going down) and ``tips_collide_mm`` (first failure),
    ``tips_hold_mm`` (last success going up) and ``tips_slip_mm`` (first failure), with the
    failures' ``reason_down`` / ``reason_up`` and the number of ``trials``. Raises RuntimeError
    if ``joints`` itself does not grasp or no failure is found within ``max_mm``.
    """
    out: dict[str, Any] = {"trials": 0}
    for sign, step, ok_key, fail_key, reason_key in (
        (-1, step_down_mm, "tips_grasp_mm", "tips_collide_mm", "reason_down"),
        (1, step_up_mm, "tips_hold_mm", "tips_slip_mm", "reason_up"),
    ):
        last_ok = None
        for k in range(int(np.floor(max_mm / step)) + 1):
            r = measure_height_tolerance(world, [sign * k * step], joints=joints)
            out["trials"] += 1
            tips = float(r["tip_clearance_mm"][0])
            if r["success"][0]:
                last_ok = tips
                continue
            if last_ok is None:
                raise RuntimeError(f"the pose itself does not grasp ({r['reasons'][0]})")
            out.update({ok_key: last_ok, fail_key: tips, reason_key: r["reasons"][0]})
            break
        else:
            raise RuntimeError(f"no failure within {max_mm} mm {'below' if sign < 0 else 'above'} the pose")
    return out


def _mm2(x: float | Decimal) -> Decimal:
    """``x`` (mm) to 0.01 mm, half up (the midpoint of two 0.01 mm values ends in 5 or 0)."""
    return Decimal(str(x)).quantize(Decimal("0.01"), rounding=ROUND_HALF_UP)


def _reference_pose(world, gripper: str = "default") -> tuple[np.ndarray, int]:
    """The reference demonstration's joints and number, in a world the records may call default
    (with the gripper-family member ``gripper``)."""
    from gmm_grasp.cell import CellSetup

    if (
        world.layout.setup != CellSetup(gripper=gripper)
        or world.gripper != gripper_spec(gripper)
        or world.time_step != 1.0 / 240.0
        or world.stepping != "phased"
    ):
        setup = "CellSetup()" if gripper == "default" else f"CellSetup(gripper={gripper!r})"
        raise ValueError(
            f"a stored measurement is made in a default GraspWorld() ({setup}, 1/240 s, phased stepping)"
        )
    return world.layout.joints_or_reference(None), world.layout.setup.reference_demonstration


def capture_radius_record(
    directions_deg: ArrayLike | None = None,
    *,
    gripper: str = "default",
    block_yaw_deg: float = 0.0,
    lo_mm: float = 0.0,
    hi_mm: float | None = None,
    tol_mm: float = 0.25,
    world=None,
) -> dict[str, Any]:
    """Measure the capture-radius table (:func:`measure_capture_radius`) of the gripper-family
    member ``gripper`` at ``directions_deg`` (default every 5°) in a default :class:`GraspWorld`
    with that gripper (``CellSetup(gripper=gripper)``; or ``world``) with the reference
    demonstration's pose and the block at yaw ``block_yaw_deg`` (base frame; default 0), and
    return it as the record of ``measured/capture_radius.json`` (the default gripper, yaw 0),
    ``capture_radius_<gripper>.json`` (another member, yaw 0), ``capture_radius_yaw<d>.json``
    (the default gripper, block yaw d degrees) or ``capture_radius_<gripper>_yaw<d>.json``
    (another member at block yaw d): the yaw axis of the executor's tables, see
    :data:`gmm_grasp.sim.executor.CAPTURE_YAW_MEMBER_NAMES` (radii rounded to 0.01 mm).
    ``hi_mm`` (a failure) defaults to the open radius + 8 mm (40 mm for the default gripper):
    there a finger lands on the block's top. ~15 s for the 72 directions of the default
    gripper."""
    from gmm_grasp.cell import CellSetup
    from gmm_grasp.sim.layout import Layout
    from gmm_grasp.sim.world import GraspWorld

    spec = gripper_spec(gripper)
    if hi_mm is None:
        hi_mm = round(spec.open_radius * 1000.0 + 8.0, 6)
    dirs = np.arange(0.0, 360.0, 5.0) if directions_deg is None else np.asarray(directions_deg, float)
    own = world is None
    if own:
        layout = (
            None if gripper == "default" else Layout.from_demonstrations(setup=CellSetup(gripper=gripper))
        )
        world = GraspWorld(layout=layout)
    try:
        q, demo = _reference_pose(world, gripper)
        radius = measure_capture_radius(
            world, dirs, joints=q, lo_mm=lo_mm, hi_mm=hi_mm, tol_mm=tol_mm, yaw=np.radians(block_yaw_deg)
        )
        time_step = world.time_step
    finally:
        if own:
            world.close()
    yaw_tool = float(np.degrees(tool_yaw(q, world.layout.dh)))
    steps = _bisection_steps(lo_mm, hi_mm, tol_mm)
    record = {
        "quantity": "capture radius of the three-finger gripper",
        "description": (
            "How far (mm) the block's centre may be from the TCP, horizontally, and still be "
            "grasped, per direction of the offset in the gripper frame. "
            "gmm_grasp.sim.executor.KinematicExecutor interpolates it linearly and periodically "
            "between the tabulated directions (step 3 of its rule). Valid for the block's yaw "
            "relative to the fingers given by relative_yaw (mod 90 deg)."
        ),
        "values": {
            "direction": {
                "unit": "deg",
                "meaning": (
                    "direction of the block centre seen from the TCP, in the gripper frame: 0 = "
                    "towards finger 0 (tool0's x axis projected on the table), counter-clockwise "
                    "about the base z axis (finger 1 at 120, finger 2 at 240)"
                ),
                "value": [float(d) for d in dirs],
            },
            "radius": {
                "unit": "mm",
                "meaning": (
                    "capture radius in that direction: the offset at which physical grasps turn "
                    "from success to failure (midpoint of the final bisection bracket, rounded "
                    "to 0.01 mm)"
                ),
                "value": [float(v) for v in np.round(radius, 2)],
            },
            "relative_yaw": {
                "unit": "deg",
                "meaning": "block yaw minus tool yaw, modulo 90, at which the table was measured",
                "value": round((block_yaw_deg - yaw_tool) % 90.0, 2),
            },
        },
        "conditions": {
            "world": (
                "GraspWorld() with its defaults: Layout.from_demonstrations() of Table 1 with "
                f"CellSetup() (block {world.layout.block.edge * 1000:g} mm, "
                f"{world.layout.block.mass * 1000:g} g, friction {world.layout.block.friction:g}), "
                f"time step 1/{round(1 / time_step)} s"
            ),
            "pose": (
                f"the joint vector of Table 1's demonstration {demo} "
                "(CellSetup.reference_demonstration), the same grasp pose for every trial"
            ),
            "reference_demonstration": demo,
            "block_yaw_deg": float(block_yaw_deg),
            "tool_yaw_deg": round(yaw_tool, 2),
            "method": (
                "gmm_grasp.sim.capture.measure_capture_radius: per direction, bisection on the "
                "block's offset from the TCP between lo_mm (success assumed) and hi_mm (failure "
                "assumed) until the bracket is narrower than tol_mm; the bracket's midpoint"
            ),
            "lo_mm": lo_mm,
            "hi_mm": hi_mm,
            "tol_mm": tol_mm,
            "trials_per_direction": steps,
            "trials": steps * len(dirs),
            "rounding_mm": 0.01,
        },
        "command": ".venv/bin/python -m gmm_grasp.sim.measured capture_radius",
        "date": datetime.date.today().isoformat(),
        "commit": code_version(),
        "notes": "",
    }
    if gripper != "default":
        _as_member(record, gripper, spec, dirs)
    if block_yaw_deg != 0.0:
        _as_yaw_node(record, gripper, block_yaw_deg)
    return record


def _as_member(record: dict[str, Any], gripper: str, spec, dirs: NDArray[np.float64]) -> None:
    """Rewrite the default gripper's ``record`` (in place) as that of the family member
    ``gripper``: its name, its geometry and its world."""
    record["quantity"] = f"capture radius of the three-finger gripper, family member {gripper!r}"
    record["description"] += (
        f" The gripper is the family member {gripper!r} of gmm_grasp.robot.gripper.GRIPPER_FAMILY "
        f"(open span {spec.open_span_mm:g} mm), built from its generated URDF; "
        f"KinematicExecutor reads this table for CellSetup(gripper={gripper!r})."
    )
    cond = record["conditions"]
    cond["world"] = cond["world"].replace(
        "GraspWorld() with its defaults: Layout.from_demonstrations() of Table 1 with CellSetup()",
        f"GraspWorld() with its defaults but the gripper: Layout.from_demonstrations() of Table 1 "
        f"with CellSetup(gripper={gripper!r})",
    )
    record["conditions"] = {
        "gripper": gripper,
        "gripper_spec_mm": {
            "open_radius": round(spec.open_radius * 1000.0, 6),
            "closed_radius": round(spec.closed_radius * 1000.0, 6),
            "pad_width": round(spec.pad_width * 1000.0, 6),
            "pad_height": round(spec.pad_height * 1000.0, 6),
        },
        **cond,
        "direction_step_deg": float(np.diff(dirs)[0]) if len(dirs) > 1 else None,
    }
    record["command"] = f".venv/bin/python -m gmm_grasp.sim.measured capture_radius_{gripper}"
    record["notes"] = (
        "Only the open radius differs from the default gripper (same closed radius, pads, motor "
        "and block). The kinematic rule's height thresholds (measured/height_tolerance.json) "
        "were measured with the default gripper and apply unchanged: they depend on the pads' "
        "height and the block, not on the opening. As for the default table, where the "
        "boundary is not a single radius (between two fingers, where the closing fingers sweep "
        "the block in from far off) bisection finds one of the transitions."
    )


def _as_yaw_node(record: dict[str, Any], gripper: str, block_yaw_deg: float) -> None:
    """Rewrite the block-yaw-0 ``record`` of ``gripper`` (in place) as its table at block yaw
    ``block_yaw_deg``: a node of the executor's relative-yaw axis."""
    yaw_name = f"{block_yaw_deg:g}".replace("-", "m").replace(".", "p")
    base = "capture_radius" if gripper == "default" else f"capture_radius_{gripper}"
    record["quantity"] += f", block yaw {block_yaw_deg:g} deg"
    whose = "the default gripper's" if gripper == "default" else f"the {gripper!r} gripper's"
    names = "CAPTURE_YAW_NAMES" if gripper == "default" else f"CAPTURE_YAW_MEMBER_NAMES[{gripper!r}]"
    record["description"] += (
        f" Measured with the block turned by {block_yaw_deg:g} deg about the vertical from the "
        f"stored table's placement (measured/{base}.json, block yaw 0): one node of the "
        f"relative-yaw axis along which KinematicExecutor interpolates {whose} "
        f"capture radius (gmm_grasp.sim.executor.{names})."
    )
    record["command"] = f".venv/bin/python -m gmm_grasp.sim.measured {base}_yaw{yaw_name}"
    same = (
        f"Same world, pose, bisection and directions as measured/{base}.json; only the block's yaw differs."
    )
    if gripper == "default":
        record["notes"] = (
            f"{same} As there, where the boundary is not a single radius (where the closing "
            "fingers sweep the block in from far off) bisection finds one of the transitions."
        )
    else:
        record["notes"] = f"{same} {record['notes']}"


def height_tolerance_record(
    *, step_down_mm: float = 0.05, step_up_mm: float = 0.1, world=None
) -> dict[str, Any]:
    """Measure the height thresholds of the executor's rule (:func:`measure_height_thresholds`,
    reference demonstration's pose, block centred, yaw 0) in a default :class:`GraspWorld` (or
    ``world``) and return them as the record of ``measured/height_tolerance.json``. ~13 s (351 trials).

    Each bracket is reported to 0.01 mm; a threshold is its bracket's midpoint, to 0.01 mm (half
    up): ``tip_clearance_min`` between the collision and the lowest grasp, ``min_pad_overlap`` =
    block edge - the midpoint between the highest hold and the first slip.
    """
    from gmm_grasp.sim.world import GraspWorld

    own = world is None
    world = GraspWorld() if own else world
    try:
        q, demo = _reference_pose(world)
        m = measure_height_thresholds(world, joints=q, step_down_mm=step_down_mm, step_up_mm=step_up_mm)
        edge_mm, time_step = world.layout.block.edge * 1000.0, world.time_step
        tips0 = float((world.layout.tcp_position(q)[2] - PAD_HEIGHT / 2 - world.layout.table_top_z) * 1000.0)
    finally:
        if own:
            world.close()
    b = {k: _mm2(m[k]) for k in ("tips_collide_mm", "tips_grasp_mm", "tips_hold_mm", "tips_slip_mm")}
    tip_min = _mm2((b["tips_collide_mm"] + b["tips_grasp_mm"]) / 2)
    overlap = _mm2(Decimal(str(edge_mm))) - _mm2((b["tips_hold_mm"] + b["tips_slip_mm"]) / 2)

    def mm(value: Decimal, meaning: str) -> dict[str, Any]:
        return {"unit": "mm", "meaning": meaning, "value": float(value)}

    return {
        "quantity": "height tolerance of the grasp",
        "description": (
            "The vertical window in which the fingers straddle the block: the fingertips must "
            "clear the table by more than tip_clearance_min (else the descent ends in the "
            "protective stop on the table, 'collision') and reach below the block's top by at "
            "least min_pad_overlap (else the grasp does not hold). Step 2 of the rule of "
            "gmm_grasp.sim.executor (TIP_CLEARANCE_MIN, MIN_PAD_OVERLAP, in m there). The "
            "tips_* values are the measured brackets the thresholds are taken from."
        ),
        "values": {
            "tip_clearance_min": mm(tip_min, "minimum fingertip clearance above the table"),
            "min_pad_overlap": mm(overlap, "minimum overlap of the pads with the block's side"),
            "tips_grasp": mm(b["tips_grasp_mm"], "lowest fingertip clearance that still grasped"),
            "tips_collide": mm(
                b["tips_collide_mm"], f"next step down: the first failure ({m['reason_down']})"
            ),
            "tips_hold": mm(b["tips_hold_mm"], "highest fingertip clearance whose grasp held"),
            "tips_slip": mm(b["tips_slip_mm"], f"next step up: the first failure ({m['reason_up']})"),
        },
        "conditions": {
            "world": (
                "GraspWorld() with its defaults: Layout.from_demonstrations() of Table 1 with "
                f"CellSetup() (block {edge_mm:g} mm), time step 1/{round(1 / time_step)} s"
            ),
            "pose": (
                f"the joint vector of Table 1's demonstration {demo} (fingertips "
                f"{tips0:.2f} mm above the table), moved vertically with tcp_shifted, tool "
                "orientation kept; the block centred under its TCP"
            ),
            "reference_demonstration": demo,
            "block_yaw_deg": 0.0,
            "method": (
                "gmm_grasp.sim.capture.measure_height_thresholds: the pose lowered step by step "
                "(step_down_mm) until the first failed trial, then raised (step_up_mm) until the "
                "first failed trial; brackets reported to 0.01 mm, each threshold at its "
                "bracket's midpoint, to 0.01 mm (half up)"
            ),
            "step_down_mm": step_down_mm,
            "step_up_mm": step_up_mm,
            "block_edge_mm": edge_mm,
            "trials": m["trials"],
        },
        "command": ".venv/bin/python -m gmm_grasp.sim.measured height_tolerance",
        "date": datetime.date.today().isoformat(),
        "commit": code_version(),
        "notes": "",
    }
