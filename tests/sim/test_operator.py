"""Tests for gmm_grasp.sim.operator: hand-guided demonstrations in a simulated cell."""

from __future__ import annotations

import numpy as np
import pytest

from gmm_grasp.data import load_table1
from gmm_grasp.robot.kinematics import flange_position, perturbed_dh, tcp_shifted, tool_axis, tool_yaw
from gmm_grasp.sim.executor import KinematicExecutor
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.operator import DemonstrationError, demonstrate, guide_offsets, record_demonstrations

TABLE1 = load_table1()


@pytest.fixture(scope="module")
def layout():
    return Layout.from_demonstrations(TABLE1)


@pytest.fixture(scope="module")
def executor(layout):
    return KinematicExecutor(layout)


def _grid(n_side=20):
    xx, yy = np.meshgrid(np.linspace(240, 700, n_side), np.linspace(90, 300, n_side))
    return np.c_[xx.ravel(), yy.ravel()]


def _blocks(layout, pixels):
    return layout.camera.backproject(pixels, layout.block_top_z)[:, :2]


def test_without_error_the_tool_point_is_on_the_block_and_the_pixel_is_its_projection(layout):
    px = _grid(5)
    demos = demonstrate(px, layout, DemonstrationError(), np.random.default_rng(0), start=TABLE1)
    assert demos.sample.tolist() == list(range(1, len(px) + 1))
    np.testing.assert_allclose(demos.pixels, px, atol=1e-6)
    tcp = layout.tcp_position(demos.joints)
    np.testing.assert_allclose(tcp[:, :2], _blocks(layout, px), atol=1e-6)
    # the tool keeps the orientation of the nearest demonstration, so the wrist stays on its branch
    nearest = np.argmin(np.linalg.norm(px[:, None] - TABLE1.pixels[None], axis=-1), axis=1)
    np.testing.assert_allclose(tool_yaw(demos.joints), tool_yaw(TABLE1.joints[nearest]), atol=1e-6)


def test_table1_redemonstrated_without_error_is_table1_to_the_cameras_residual(layout):
    demos = demonstrate(TABLE1.pixels, layout, DemonstrationError(), np.random.default_rng(0), start=TABLE1)
    # Table 1's joints put the tool within the camera fit's residual (< 1 mm) of its blocks
    moved_mm = np.linalg.norm(layout.tcp_position(demos.joints) - layout.tcp_position(TABLE1.joints), axis=1)
    assert moved_mm.max() * 1000 < 1.5


def test_the_guiding_error_has_its_spread_and_every_demonstration_grasps(layout, executor):
    px = _grid(20)  # 400 demonstrations
    sigma = 4.0
    demos = demonstrate(
        px, layout, DemonstrationError(guide_error_mm=sigma), np.random.default_rng(1), start=TABLE1
    )
    offset_mm = (layout.tcp_position(demos.joints)[:, :2] - _blocks(layout, px)) * 1000
    # well inside the capture radius (>= 11.5 mm) conditioning barely trims a 4 mm Gaussian
    assert np.std(offset_mm, axis=0) == pytest.approx([sigma, sigma], rel=0.15)
    assert abs(np.mean(offset_mm)) < 0.5
    # the operator only records grasps that close around the block
    assert executor.run(demos.joints, _blocks(layout, px)).success.all()


def test_a_guiding_error_near_the_gripper_tolerance_is_truncated_to_it(layout, executor):
    rng = np.random.default_rng(2)
    yaw = np.full(2000, -1.71)
    off = guide_offsets(2000, 12.0, executor, yaw, rng) * 1000
    direction = np.degrees(np.arctan2(-off[:, 1], -off[:, 0]) - yaw)
    assert (np.hypot(off[:, 0], off[:, 1]) < executor.capture_radius(direction)).all()
    assert np.std(off[:, 0]) < 12.0  # the tails beyond the gripper are gone
    with pytest.raises(ValueError, match="capture radius"):
        guide_offsets(50, 500.0, executor, yaw[:50], rng)


def test_pixel_noise_has_its_spread_and_does_not_move_the_joints(layout):
    px = _grid(20)
    clean = demonstrate(px, layout, DemonstrationError(), np.random.default_rng(3), start=TABLE1)
    noisy = demonstrate(
        px, layout, DemonstrationError(pixel_noise_px=0.8), np.random.default_rng(3), start=TABLE1
    )
    np.testing.assert_array_equal(noisy.joints, clean.joints)
    assert np.std(noisy.pixels - clean.pixels, axis=0) == pytest.approx([0.8, 0.8], rel=0.15)


def test_the_same_seed_gives_the_same_demonstrations(layout):
    err = DemonstrationError(guide_error_mm=3.0, pixel_noise_px=0.5)
    a, b = (demonstrate(TABLE1.pixels, layout, err, np.random.default_rng(7), start=TABLE1) for _ in range(2))
    np.testing.assert_array_equal(a.joints, b.joints)
    np.testing.assert_array_equal(a.pixels, b.pixels)


@pytest.mark.parametrize(
    "kwargs", [{"guide_error_mm": -1.0}, {"pixel_noise_px": float("nan")}, {"guide_error_mm": True}]
)
def test_bad_magnitudes_are_refused(kwargs):
    with pytest.raises(ValueError, match="DemonstrationError"):
        DemonstrationError(**kwargs)


@pytest.mark.parametrize("pixels", [np.zeros((0, 2)), np.zeros((3, 3)), [[np.nan, 1.0]]])
def test_bad_pixels_are_refused(layout, pixels):
    with pytest.raises(ValueError, match="pixels"):
        demonstrate(pixels, layout, DemonstrationError(), np.random.default_rng(0), start=TABLE1)


def test_near_the_tolerance_every_recorded_demonstration_still_grasps(layout, executor):
    """At σ = 9 mm many draws fall beyond the capture radius in their direction (11.5-32 mm):
    the redraws must judge the direction as the executor does, or some recorded demonstrations
    would not grasp."""
    px = _grid(25)
    demos = demonstrate(
        px, layout, DemonstrationError(guide_error_mm=9.0), np.random.default_rng(4), start=TABLE1
    )
    trials = executor.run(demos.joints, _blocks(layout, px))
    assert trials.success.all()
    assert np.percentile(trials.delta_d_mm, 99) > 11.5  # the tolerance was really probed


# ----------------------------------------------------------------- a cell with an uncalibrated arm


@pytest.fixture(scope="module")
def arm():
    return perturbed_dh(np.random.default_rng(77), 1.0, 1.0)


@pytest.fixture(scope="module")
def true_layout(arm):
    """The cell whose arm is ``arm``: Table 1's joints are that arm's joints."""
    return Layout.from_demonstrations(TABLE1, dh=arm)


def _true_tcp(joints, arm, tcp_offset):
    """Independent of the layout: flange + tcp_offset along the tool axis of the arm ``arm``."""
    return flange_position(joints, arm) + tcp_offset * tool_axis(joints, arm)


def test_a_demonstration_on_a_perturbed_arm_puts_the_true_tcp_at_the_block(true_layout, arm):
    px = _grid(6)
    demos = demonstrate(px, true_layout, DemonstrationError(), np.random.default_rng(0), start=TABLE1)
    blocks = _blocks(true_layout, px)
    tcp = _true_tcp(demos.joints, arm, true_layout.tcp_offset)
    np.testing.assert_allclose(tcp[:, :2], blocks, atol=1e-6)
    np.testing.assert_allclose(true_layout.tcp_position(demos.joints), tcp, atol=1e-15)
    # the nominal model of the same joints misses the block: the arm was the true one
    nominal = flange_position(demos.joints) + true_layout.tcp_offset * tool_axis(demos.joints)
    miss_mm = np.linalg.norm(nominal[:, :2] - blocks, axis=1) * 1000
    assert miss_mm.min() > 0.1
    # the wrist keeps the nearest demonstration's orientation, on the true arm
    nearest = np.argmin(np.linalg.norm(px[:, None] - TABLE1.pixels[None], axis=-1), axis=1)
    np.testing.assert_allclose(tool_yaw(demos.joints, arm), tool_yaw(TABLE1.joints[nearest], arm), atol=1e-6)


def test_on_a_perturbed_arm_every_guided_demonstration_grasps(true_layout, arm):
    px = _grid(15)
    demos = demonstrate(
        px, true_layout, DemonstrationError(guide_error_mm=6.0), np.random.default_rng(5), start=TABLE1
    )
    blocks = _blocks(true_layout, px)
    offset_mm = (_true_tcp(demos.joints, arm, true_layout.tcp_offset)[:, :2] - blocks) * 1000
    assert np.std(offset_mm, axis=0) == pytest.approx([6.0, 6.0], rel=0.2)
    assert KinematicExecutor(true_layout).run(demos.joints, blocks).success.all()


# ----------------------------------------------------------------- the block's yaw


def _as_before(pixels, layout, executor, error, rng):
    """The operator before the block's yaw, written out independently of the module: Gaussian
    offsets redrawn by rounds while beyond the nominal capture radius, then the pixel noise."""
    nearest = np.argmin(np.linalg.norm(pixels[:, None] - TABLE1.pixels[None], axis=-1), axis=1)
    q0 = TABLE1.joints[nearest]
    block = _blocks(layout, pixels)
    n = len(pixels)
    centred = tcp_shifted(q0, np.c_[block - layout.tcp_position(q0)[:, :2], np.zeros(n)], layout.tcp_offset)
    yaw = tool_yaw(centred)
    offsets, todo = np.zeros((n, 2)), np.arange(n)
    while error.guide_error_mm > 0 and todo.size:
        draw = rng.normal(0.0, error.guide_error_mm, (todo.size, 2))
        psi = np.degrees(np.arctan2(-draw[:, 1], -draw[:, 0]) - yaw[todo])
        inside = np.hypot(draw[:, 0], draw[:, 1]) < executor.capture_radius(psi)
        offsets[todo[inside]] = draw[inside] * 1e-3
        todo = todo[~inside]
    joints = tcp_shifted(centred, np.c_[offsets, np.zeros(n)], layout.tcp_offset)
    seen = layout.camera.project(np.c_[block, np.full(n, layout.block_top_z)])
    if error.pixel_noise_px > 0:
        seen = seen + rng.normal(0.0, error.pixel_noise_px, seen.shape)
    return joints, seen


@pytest.mark.parametrize("error", [DemonstrationError(9.0, 0.5), DemonstrationError(pixel_noise_px=0.8)])
def test_without_a_yaw_the_demonstrations_and_the_stream_are_those_of_before(layout, executor, error):
    px = _grid(15)
    joints, seen = _as_before(px, layout, executor, error, ref := np.random.default_rng(4))
    for err in (error, DemonstrationError(error.guide_error_mm, error.pixel_noise_px, block_yaw_deg=0.0)):
        rng = np.random.default_rng(4)
        rec = record_demonstrations(px, layout, err, rng, start=TABLE1)
        assert rec.block_yaw is None
        np.testing.assert_array_equal(rec.samples.joints, joints)
        np.testing.assert_array_equal(rec.samples.pixels, seen)
        np.testing.assert_array_equal(rec.block_xy, _blocks(layout, px))
        assert rng.bit_generator.state == ref.bit_generator.state  # nothing more drawn
        np.testing.assert_array_equal(
            demonstrate(px, layout, err, np.random.default_rng(4), start=TABLE1).joints, joints
        )


def test_with_a_yaw_every_demonstration_closes_at_its_yaw_and_the_yaw_matters(layout, executor):
    """σ 9 mm, yaw σ 45°, 625 blocks: replayed with its block's yaw every demonstration grasps; a
    yaw-blind replay of the same demonstrations fails on some (30 here), and so would the
    demonstrations made without the yaw, replayed at these yaws. The yaw comes after every other
    draw: the pixels are those without it, and a block whose offset did not have to change keeps
    its joints bit for bit."""
    px = _grid(25)
    err = DemonstrationError(guide_error_mm=9.0, pixel_noise_px=0.5, block_yaw_deg=45.0)
    rec = record_demonstrations(px, layout, err, np.random.default_rng(4), start=TABLE1)
    before = demonstrate(px, layout, DemonstrationError(9.0, 0.5), np.random.default_rng(4), start=TABLE1)
    blocks = _blocks(layout, px)
    np.testing.assert_array_equal(rec.block_xy, blocks)
    assert rec.block_yaw.shape == (len(px),)
    assert executor.run(rec.samples.joints, blocks, block_yaw=rec.block_yaw).success.all()
    blind = executor.run(rec.samples.joints, blocks).success
    assert 10 <= np.sum(~blind) <= 60, np.sum(~blind)  # the yaw matters for a few percent
    assert not executor.run(before.joints, blocks, block_yaw=rec.block_yaw).success.all()
    np.testing.assert_array_equal(rec.samples.pixels, before.pixels)
    kept = np.all(rec.samples.joints == before.joints, axis=1)
    assert 0.85 < kept.mean() < 1.0
    # a block whose offset changed had one that did not close at its yaw, or took an earlier draw
    # that the yaw-blind rule had refused
    old_at_yaw = executor.run(before.joints, blocks, block_yaw=rec.block_yaw).success
    assert np.all(~old_at_yaw[~kept] | ~blind[~kept])
    assert np.all(old_at_yaw[kept])


def test_the_blocks_yaws_have_their_spread_and_leave_a_centred_grasp_alone(layout):
    """2000 blocks, yaw σ 30°: the yaws' standard deviation within 5 standard errors (σ/√(2n) =
    0.47°) of 30°, their mean within 5 σ/√n = 3.4° of 0. Without a guiding error the yaw moves
    nothing: the joints and pixels are those of the same stream without it."""
    px = np.tile(_grid(20), (5, 1))
    sigma = 30.0
    rec = record_demonstrations(
        px,
        layout,
        DemonstrationError(pixel_noise_px=0.3, block_yaw_deg=sigma),
        np.random.default_rng(6),
        start=TABLE1,
    )
    yaw_deg = np.degrees(rec.block_yaw)
    n = len(px)
    assert abs(np.std(yaw_deg) - sigma) < 5 * sigma / np.sqrt(2 * n)
    assert abs(np.mean(yaw_deg)) < 5 * sigma / np.sqrt(n)
    plain = demonstrate(
        px, layout, DemonstrationError(pixel_noise_px=0.3), np.random.default_rng(6), start=TABLE1
    )
    np.testing.assert_array_equal(rec.samples.joints, plain.joints)
    np.testing.assert_array_equal(rec.samples.pixels, plain.pixels)


def test_the_narrow_gripper_conditions_on_its_own_yaw_tables():
    """A narrow-gripper cell (capture radius 1.5-27 mm, median 4 mm): the guiding error is
    conditioned on the narrow gripper's yaw tables, so every demonstration closes at its yaw."""
    from gmm_grasp.cell import CellSetup

    narrow = Layout.from_demonstrations(TABLE1, setup=CellSetup(gripper="narrow"))
    ex = KinematicExecutor(narrow)
    px = _grid(15)
    err = DemonstrationError(guide_error_mm=2.0, block_yaw_deg=45.0)
    rec = record_demonstrations(px, narrow, err, np.random.default_rng(8), start=TABLE1)
    assert ex.covers_yaw
    assert ex.run(rec.samples.joints, rec.block_xy, block_yaw=rec.block_yaw).success.all()
    assert not ex.run(rec.samples.joints, rec.block_xy).success.all()


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), True, "45"])
def test_a_bad_yaw_sigma_is_refused_naming_the_field(bad):
    with pytest.raises(ValueError, match=r"DemonstrationError\.block_yaw_deg"):
        DemonstrationError(block_yaw_deg=bad)


def test_the_error_must_be_a_demonstration_error(layout):
    with pytest.raises(TypeError, match="DemonstrationError"):
        record_demonstrations(
            TABLE1.pixels, layout, {"guide_error_mm": 1.0}, np.random.default_rng(0), start=TABLE1
        )
