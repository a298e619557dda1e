"""Tests for gmm_grasp.sim.capture: physical measurements of the gripper's tolerances, and the
stored measurements (gmm_grasp/sim/measured/*.json) against fresh ones.

The fresh measurements here are cheap (a few directions, a few heights, ~30 trials); the full
regeneration of the height thresholds (~350 trials) is marked slow. ``python -m gmm_grasp.sim.measured
capture_radius --dry-run`` compares the whole capture table (576 trials, ~45 s).
"""

from __future__ import annotations

import numpy as np
import pytest

from gmm_grasp.robot.gripper import PAD_HEIGHT
from gmm_grasp.robot.kinematics import tcp_shifted
from gmm_grasp.sim import executor as K
from gmm_grasp.sim import measured
from gmm_grasp.sim.capture import (
    _reference_pose,
    capture_radius_record,
    height_tolerance_record,
    measure_capture_curve,
    measure_capture_radius,
    measure_height_thresholds,
    measure_height_tolerance,
)
from gmm_grasp.sim.world import GraspWorld


@pytest.fixture(scope="module")
def world():
    with GraspWorld() as w:
        yield w


def _reference(world, record):
    """The grasp pose a record was measured at (the layout's reference demonstration, which must
    be the one the record names)."""
    assert world.layout.setup.reference_demonstration == record.condition("reference_demonstration")
    return world.layout.joints_or_reference(None)


def test_capture_curve_is_measured_from_physical_trials(world):
    out = measure_capture_curve(world, [0.0, 6.0, 30.0], [0.0, 90.0, 270.0])
    assert out["success"].shape == (3, 3)
    np.testing.assert_allclose(out["success_rate"], [1.0, 1.0, 0.0])
    assert set(out["reasons"][2]) <= {"collision", "missed"}


def test_stored_capture_table_matches_a_fresh_measurement(world):
    """Four tabulated directions (towards each finger, and between fingers 0 and 1) re-measured
    under the stored conditions at 0.5 mm tolerance (7 trials each): each fresh radius within
    that tolerance of the stored one."""
    table = K.read_capture_table()
    rec = table.source
    assert rec is measured.load("capture_radius")
    picks = np.flatnonzero(np.isin(table.directions_deg, [0.0, 60.0, 120.0, 240.0]))
    assert len(picks) == 4
    fresh = measure_capture_radius(
        world,
        table.directions_deg[picks],
        joints=_reference(world, rec),
        lo_mm=rec.condition("lo_mm"),
        hi_mm=rec.condition("hi_mm"),
        tol_mm=0.5,
        yaw=np.radians(rec.condition("block_yaw_deg")),
    )
    np.testing.assert_allclose(fresh, table.radius_mm[picks], atol=0.5)
    # the table's relative yaw is the measurement's: block yaw - tool yaw (mod 90)
    yaw = rec.condition("block_yaw_deg") - rec.condition("tool_yaw_deg")
    assert yaw % 90 == pytest.approx(table.relative_yaw_deg, abs=0.01)


def test_stored_height_thresholds_match_fresh_trials(world):
    """Fingertips 0.1 mm (two of the measurement's steps) either side of each stored threshold:
    above the table threshold the grasp succeeds, below it the descent ends on the table; below
    the block-top threshold the grasp holds, above it it does not."""
    rec = measured.load("height_tolerance")
    q0 = _reference(world, rec)
    L = world.layout
    xy = L.tcp_position(q0)[:2]
    tips0 = L.tcp_position(q0)[2] - PAD_HEIGHT / 2 - L.table_top_z
    top = L.block.edge - K.MIN_PAD_OVERLAP  # fingertip height of the upper threshold

    def trial(tips):
        world.place_cube(xy)
        r = world.grasp(tcp_shifted(q0, [0.0, 0.0, tips - tips0], L.tcp_offset))
        return r.success, r.reason

    assert trial(K.TIP_CLEARANCE_MIN + 1e-4) == (True, None)
    assert trial(K.TIP_CLEARANCE_MIN - 1e-4) == (False, "collision")
    assert trial(top - 1e-4) == (True, None)
    assert trial(top + 1e-4) == (False, "slipped")


def test_height_walk_brackets_the_stored_thresholds(world):
    """measure_height_thresholds with coarse steps (1 mm down, 2 mm up: ~20 trials) brackets the
    stored thresholds and names the failures."""
    m = measure_height_thresholds(world, step_down_mm=1.0, step_up_mm=2.0)
    assert m["tips_collide_mm"] < K.TIP_CLEARANCE_MIN * 1000 < m["tips_grasp_mm"]
    assert m["tips_grasp_mm"] - m["tips_collide_mm"] == pytest.approx(1.0, abs=1e-4)
    assert m["tips_hold_mm"] < (world.layout.block.edge - K.MIN_PAD_OVERLAP) * 1000 < m["tips_slip_mm"]
    assert (m["reason_down"], m["reason_up"]) == ("collision", "slipped")
    # down: tips 6.79, 5.79, ..., -0.21 mm (8 trials); up: 6.79, 8.79, ..., 28.79 mm (12 trials)
    assert m["trials"] == 20


def test_records_are_measured_only_in_a_default_world():
    """A record says "GraspWorld() with its defaults"; another world is refused before any trial."""
    for other in (GraspWorld(time_step=1 / 480), GraspWorld(stepping="uniform")):
        with other:
            with pytest.raises(ValueError, match="default GraspWorld"):
                capture_radius_record([0.0], world=other)
            with pytest.raises(ValueError, match="default GraspWorld"):
                height_tolerance_record(world=other)


@pytest.mark.slow
def test_the_stored_height_brackets_are_still_the_transitions():
    """The four trials at the stored brackets' poses (the walk's own steps: step k of
    ``step_*_mm`` from the reference pose) end as the record says: the lowest grasp and the first
    collision below it, the highest hold and the first slip above it, at the stored clearances.
    The whole walk is regenerated by the reproducible test below."""
    rec = measured.load("height_tolerance")
    values, cond = rec.values, rec.conditions
    with GraspWorld() as w:
        q, _ = _reference_pose(w)
        tips0 = float((w.layout.tcp_position(q)[2] - PAD_HEIGHT / 2 - w.layout.table_top_z) * 1000.0)
        down, up = cond["step_down_mm"], cond["step_up_mm"]
        k_grasp = round((tips0 - values["tips_grasp"]) / down)
        k_hold = round((values["tips_hold"] - tips0) / up)
        dz = [-k_grasp * down, -(k_grasp + 1) * down, k_hold * up, (k_hold + 1) * up]
        r = measure_height_tolerance(w, dz, joints=q)
    assert list(r["success"]) == [True, False, True, False]
    assert r["reasons"][1] == "collision" and r["reasons"][3] == "slipped"
    stored = [values[k] for k in ("tips_grasp", "tips_collide", "tips_hold", "tips_slip")]
    assert np.round(r["tip_clearance_mm"], 2).tolist() == stored


@pytest.mark.slow
@pytest.mark.reproducible
def test_height_tolerance_regeneration_reproduces_the_stored_file():
    """The regeneration (~350 trials, ~15 s) gives the stored values bit for bit."""
    stored = measured.load("height_tolerance")
    fresh = measured.parse(measured.to_json(height_tolerance_record()), "fresh")
    assert measured.diff(stored, fresh) == []
    assert dict(fresh.conditions) == dict(stored.conditions)


def test_a_members_record_is_measured_only_in_that_members_default_world(world):
    """The narrow gripper's table is not measured in the default world (nor the default's in a
    narrow world): refused before any trial."""
    from gmm_grasp.cell import CellSetup
    from gmm_grasp.sim.layout import Layout

    with pytest.raises(ValueError, match=r"CellSetup\(gripper='narrow'\)"):
        capture_radius_record([0.0], gripper="narrow", world=world)
    narrow = Layout.from_demonstrations(setup=CellSetup(gripper="narrow"))
    with GraspWorld(layout=narrow) as w:
        with pytest.raises(ValueError, match="default GraspWorld"):
            capture_radius_record([0.0], world=w)
    with GraspWorld(gripper="narrow") as w:  # the default cell with another gripper built
        with pytest.raises(ValueError, match="default GraspWorld"):
            capture_radius_record([0.0], world=w)


@pytest.mark.slow
@pytest.mark.parametrize("member", ["narrow", "wide"])
def test_a_members_stored_table_matches_a_fresh_measurement(member):
    """Three directions (towards each finger) re-measured as the record (~24 trials): the same radii
    to the record's rounding."""
    rec = measured.load(f"capture_radius_{member}")
    table = K.read_capture_table(name=f"capture_radius_{member}")
    picks = np.flatnonzero(np.isin(table.directions_deg, [0.0, 120.0, 240.0]))
    fresh = capture_radius_record(table.directions_deg[picks], gripper=member)
    np.testing.assert_allclose(fresh["values"]["radius"]["value"], table.radius_mm[picks], atol=0.01)
    assert fresh["command"] == rec.command and fresh["conditions"]["hi_mm"] == rec.condition("hi_mm")


@pytest.mark.slow
@pytest.mark.parametrize(("member", "yaw"), [("default", 30), ("narrow", 45), ("wide", 15)])
def test_a_yaw_tables_stored_radii_match_a_fresh_measurement(member, yaw):
    """A yaw table re-measured towards each finger (~24 trials): the same radii, the same
    record (command, relative yaw, conditions but the number of trials)."""
    name = K.CAPTURE_YAW_MEMBER_NAMES[member][float(yaw)]
    table = K.read_capture_table(name=name)
    picks = np.flatnonzero(np.isin(table.directions_deg, [0.0, 120.0, 240.0]))
    fresh = capture_radius_record(table.directions_deg[picks], gripper=member, block_yaw_deg=float(yaw))
    np.testing.assert_allclose(fresh["values"]["radius"]["value"], table.radius_mm[picks], atol=0.01)
    assert fresh["command"] == table.source.command and fresh["quantity"] == table.source.quantity
    assert fresh["values"]["relative_yaw"]["value"] == table.relative_yaw_deg
    ignore = {"trials", "direction_step_deg"}
    assert {k: v for k, v in fresh["conditions"].items() if k not in ignore} == {
        k: v for k, v in _plain(table.source.conditions).items() if k not in ignore
    }


def _plain(obj):
    """A measurement's read-only conditions as plain dicts and lists (as a record holds them)."""
    if hasattr(obj, "items"):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, tuple):
        return [_plain(v) for v in obj]
    return obj
