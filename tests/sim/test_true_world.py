"""Tests for gmm_grasp.sim.true_world: worlds generated from the cell's unknowns θ, and the two
tables simulated in them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gmm_grasp.cell import CellSetup
from gmm_grasp.data import load_table1, load_table2
from gmm_grasp.robot.kinematics import UR3_DH
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.true_world import CellUnknowns, realize_world, table1_rms_px, table2_deviation_mm

TABLE1 = load_table1()
TABLE2 = load_table2()
#: A θ with every error source on, inside the chapter's priors.
NOISY = CellUnknowns(guide_error_mm=1.5, pixel_noise_px=0.4, radial_k1=-0.1, arm_error=0.4, capture_scale=0.7)


@pytest.fixture(scope="module")
def zero_world():
    return realize_world(CellUnknowns(), np.random.default_rng(0))


def _world_arrays(world):
    L = world.layout
    return [
        L.camera.rotation,
        L.camera.translation,
        np.asarray(L.camera.distortion),
        np.asarray(L.dh, dtype=float),
        np.asarray([L.tcp_offset]),
        world.demonstrations.joints,
        world.demonstrations.pixels,
    ]


# ----------------------------------------------------------------------------- CellUnknowns
@pytest.mark.parametrize(
    "bad",
    [
        dict(guide_error_mm=-0.1),
        dict(pixel_noise_px=-1e-9),
        dict(arm_error=-1.0),
        dict(capture_scale=-0.5),
        dict(capture_scale=0.0),
        dict(guide_error_mm=math.nan),
        dict(radial_k1=math.inf),
        dict(pixel_noise_px=-math.inf),
        dict(arm_error=True),
        dict(guide_error_mm="1"),
    ],
)
def test_cell_unknowns_reject_negative_non_finite_and_non_numeric_values(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        CellUnknowns(**bad)


def test_cell_unknowns_accept_a_negative_k1_and_round_trip_through_a_mapping():
    theta = CellUnknowns(radial_k1=-0.3, capture_scale=0.2)
    assert CellUnknowns.from_mapping(theta.as_dict() | {"weight": 0.1}) == theta  # other keys ignored
    assert CellUnknowns.from_mapping({"guide_error_mm": 2}) == CellUnknowns(guide_error_mm=2.0)
    assert CellUnknowns.names() == (
        "guide_error_mm",
        "pixel_noise_px",
        "radial_k1",
        "arm_error",
        "capture_scale",
    )
    e = NOISY.demonstration_error
    assert (e.guide_error_mm, e.pixel_noise_px) == (1.5, 0.4)


# ----------------------------------------------------------------------------- the zero world
def test_the_zero_world_is_the_fitted_cell(zero_world, layout):
    L = zero_world.layout
    P = layout.calibration.points  # the block tops below Table 1's tool points
    np.testing.assert_allclose(L.camera.project(P), layout.camera.project(P), atol=1e-7, rtol=0)
    assert L.tcp_offset == pytest.approx(layout.tcp_offset, abs=1e-12)
    assert L.dh is UR3_DH and not L.camera.is_distorted
    np.testing.assert_array_equal(L.reference_joints, layout.reference_joints)
    # the world's truth is calibrated on Table 1's own pixels: same residuals as the fitted cell
    assert L.calibration.rms_px == pytest.approx(layout.calibration.rms_px, abs=1e-7)


def test_the_zero_worlds_demonstrations_are_table1_centred_on_its_blocks(zero_world, layout):
    demos = zero_world.demonstrations
    np.testing.assert_allclose(demos.pixels, TABLE1.pixels, atol=1e-9)
    np.testing.assert_allclose(demos.joints, TABLE1.joints, atol=5e-3)  # ~0.3°: Table 1's own residual
    # a centred demonstration puts the tool point on the block the camera sees at Table 1's pixel,
    # so it is as far from Table 1's tool point as the fitted camera's residual on the table
    ours = zero_world.layout.tcp_position(demos.joints)
    paper = layout.tcp_position(TABLE1.joints)
    np.testing.assert_allclose(
        np.linalg.norm(ours[:, :2] - paper[:, :2], axis=1) * 1000, layout.calibration.residuals_mm, atol=1e-6
    )
    np.testing.assert_allclose(ours[:, 2], paper[:, 2], atol=1e-9)
    # and a pinhole calibration of them is exact
    assert table1_rms_px(zero_world) < 1e-6


def test_table1_rms_px_is_the_calibration_of_layout_from_demonstrations():
    for seed in range(3):
        world = realize_world(NOISY, np.random.default_rng(seed))
        slow = Layout.from_demonstrations(world.demonstrations, world.layout.setup)
        assert table1_rms_px(world) == pytest.approx(slow.calibration.rms_px, abs=1e-9)
        assert world.calibrated.calibration.rms_px == pytest.approx(slow.calibration.rms_px, abs=1e-12)
        assert 0.5 < table1_rms_px(world) < 20


def test_table1_rms_px_is_the_slow_calibration_wherever_the_fit_is_good():
    """Across prior worlds: wherever the pinhole calibration leaves less than 4 px (the paper's
    Table 1: 0.73 px), the fast statistic is Layout.from_demonstrations' RMS. (Beyond ~5 px the
    least-squares pose has several minima, and the two starts may end in different ones.)"""
    from gmm_grasp.experiments.world_inference import prior_draws

    good = 0
    for j, theta in enumerate(prior_draws(60, seed=0)):
        world = realize_world(theta, np.random.default_rng(j))
        slow = Layout.from_demonstrations(world.demonstrations, world.layout.setup).calibration.rms_px
        if slow < 4.0:
            good += 1
            assert table1_rms_px(world) == pytest.approx(slow, abs=1e-9), theta
    assert good >= 10


# ----------------------------------------------------------------------------- what θ sets
def test_the_true_camera_carries_the_lens_and_the_arm_errs_iff_arm_error(layout):
    for k1 in (-0.25, 0.05):
        world = realize_world(CellUnknowns(radial_k1=k1), np.random.default_rng(1))
        assert world.layout.camera.distortion == (k1, 0.0, 0.0, 0.0, 0.0)
        assert world.layout.dh is UR3_DH
        # the true camera projects through its lens, and its pose is refitted through it: it meets
        # Table 1's pixels about as well as the pinhole fit does (what a pose cannot absorb remains)
        cam, P = world.layout.camera, world.layout.calibration.points
        assert np.max(np.abs(cam.project(P) - cam.pinhole().project(P))) > 1.0
        assert layout.calibration.rms_px * 0.8 < world.layout.calibration.rms_px < 2.0
    world = realize_world(CellUnknowns(arm_error=0.5), np.random.default_rng(1))
    dh, nominal = np.asarray(world.layout.dh, float), np.asarray(UR3_DH, float)
    assert not np.array_equal(dh, nominal)
    assert np.max(np.abs(dh - nominal)) < 5e-3  # millimetres and milliradians, not more
    assert not world.layout.camera.is_distorted


@pytest.mark.parametrize("scale", [0.2, 0.7, 1.5])
def test_capture_scale_reaches_the_cells_setup(scale):
    setup = CellSetup(focal_length_mm=12.0)
    world = realize_world(CellUnknowns(capture_scale=scale), np.random.default_rng(0), setup=setup)
    assert world.layout.setup.capture_scale == scale
    assert world.layout.setup.focal_length_mm == 12.0  # the rest of the setup is kept
    assert world.layout.camera.focal_px == pytest.approx(setup.focal_px)
    assert world.unknowns.capture_scale == scale


def test_a_world_is_a_function_of_its_seed():
    a = realize_world(NOISY, np.random.default_rng(7))
    b = realize_world(NOISY, np.random.default_rng(7))
    c = realize_world(NOISY, np.random.default_rng(8))
    for x, y in zip(_world_arrays(a), _world_arrays(b), strict=True):
        np.testing.assert_array_equal(x, y)
    differ = [not np.array_equal(x, y) for x, y in zip(_world_arrays(a), _world_arrays(c), strict=True)]
    # the camera's pose, the arm, the gripper length and the demonstrations all change with the seed
    assert differ == [True, True, False, True, True, True, True]
    rng = np.random.default_rng(3)
    np.testing.assert_array_equal(
        table2_deviation_mm(a, TABLE2, rng), table2_deviation_mm(b, TABLE2, np.random.default_rng(3))
    )


def test_table1_rms_grows_with_the_guiding_error():
    def mean_rms(guide_mm):
        return np.mean(
            [
                table1_rms_px(realize_world(CellUnknowns(guide_error_mm=guide_mm), np.random.default_rng(s)))
                for s in range(10)
            ]
        )

    r0, r1, r3 = mean_rms(0.0), mean_rms(1.0), mean_rms(3.0)
    assert r0 < 1e-6 < 1.0 < r1 < r3
    # ~2.3 px per mm at the table's image scale (f / depth): a mm of guiding error is px of residual
    assert 1.0 < r3 / 3.0 < 5.0


def test_table1_rms_grows_with_the_pixel_noise():
    rms = [
        np.mean(
            [
                table1_rms_px(realize_world(CellUnknowns(pixel_noise_px=s), np.random.default_rng(k)))
                for k in range(10)
            ]
        )
        for s in (0.0, 0.5, 1.0)
    ]
    assert rms[0] < 1e-6 < rms[1] < rms[2] < 2.0


# ----------------------------------------------------------------------------- Table 2
def _ray_on_plane(camera, pixels, z):
    """Where the ray of each pixel (pinhole) meets the plane at height z: K⁻¹, Rᵀ, a line."""
    uv1 = np.c_[pixels, np.ones(len(pixels))]
    d = (camera.rotation.T @ np.linalg.solve(camera.intrinsic_matrix, uv1.T)).T
    c = camera.position
    return c + ((z - c[2]) / d[:, 2])[:, None] * d


def _seen_on_plane(camera, points, z):
    """Where the ray from the camera centre through each 3-D point meets the plane at height z."""
    c = camera.position
    return c + ((z - c[2]) / (points[:, 2] - c[2]))[:, None] * (points - c)


def test_table2_deviation_in_the_zero_world_is_the_geometry_of_the_fitted_cell(zero_world, layout):
    dd = table2_deviation_mm(zero_world, TABLE2, np.random.default_rng(0))
    z = layout.block_top_z
    tool_top = layout.tcp_position(TABLE2.joints) + [0.0, 0.0, layout.block.edge / 2]
    target = _ray_on_plane(layout.camera, TABLE2.pixels, z)
    reached = _seen_on_plane(layout.camera, tool_top, z)
    expected = np.linalg.norm(reached[:, :2] - target[:, :2], axis=1) * 1000
    np.testing.assert_allclose(dd, expected, atol=1e-4)
    # what the tool point itself misses the target by, without the camera's parallax: within a mm
    plain = np.linalg.norm(layout.tcp_position(TABLE2.joints)[:, :2] - target[:, :2], axis=1) * 1000
    np.testing.assert_allclose(dd, plain, atol=1.5)
    # the range the chapter quotes, far above the paper's printed Δd
    assert 9.0 <= dd.min() and dd.max() <= 29.0
    assert np.all(dd > TABLE2.delta_d_mm)
    # no pixel noise: no draw from the generator
    np.testing.assert_array_equal(dd, table2_deviation_mm(zero_world, TABLE2, np.random.default_rng(99)))


def test_table2_deviation_draws_pixel_noise_only_when_theta_has_it():
    world = realize_world(CellUnknowns(pixel_noise_px=1.0), np.random.default_rng(0))
    a = table2_deviation_mm(world, TABLE2, np.random.default_rng(1))
    b = table2_deviation_mm(world, TABLE2, np.random.default_rng(2))
    assert a.shape == (len(TABLE2),) and not np.array_equal(a, b)
    np.testing.assert_array_equal(a, table2_deviation_mm(world, TABLE2, np.random.default_rng(1)))
    # 1 px of noise is ~0.4 mm on the table
    assert np.max(np.abs(a - b)) < 3.0


# ----------------------------------------------------------------------------- the blocks' yaw
#: A θ whose guiding error reaches the gripper's tolerance (σ 6 mm, capture × 0.7).
LOOSE = CellUnknowns(guide_error_mm=6.0, pixel_noise_px=0.4, radial_k1=-0.1, arm_error=0.4, capture_scale=0.7)


def test_without_a_yaw_the_world_is_the_one_of_before():
    """block_yaw_deg = 0 (the default) draws nothing more: the same world as the call without it,
    bit for bit, and no yaws."""
    a = realize_world(NOISY, np.random.default_rng(7))
    b = realize_world(NOISY, np.random.default_rng(7), block_yaw_deg=0.0)
    for x, y in zip(_world_arrays(a), _world_arrays(b), strict=True):
        np.testing.assert_array_equal(x, y)
    assert a.demonstration_block_yaw is None and b.demonstration_block_yaw is None


def test_with_a_yaw_every_demonstration_closes_at_its_blocks_yaw():
    """The yaws come last: the world's camera, arm and gripper and the recorded pixels are those
    without them; each demonstration, replayed in the world with its block's yaw, grasps. At this
    seed two of them had to be guided again (the yaw-blind replay fails on them)."""
    from gmm_grasp.sim.executor import KinematicExecutor

    before = realize_world(LOOSE, np.random.default_rng(4))
    world = realize_world(LOOSE, np.random.default_rng(4), block_yaw_deg=45.0)
    for x, y in zip(_world_arrays(before)[:5], _world_arrays(world)[:5], strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(world.demonstrations.pixels, before.demonstrations.pixels)
    L = world.layout
    blocks = L.camera.backproject(TABLE1.pixels, L.block_top_z)[:, :2]
    ex = KinematicExecutor(L)
    assert world.demonstration_block_yaw.shape == (len(TABLE1),)
    assert ex.run(world.demonstrations.joints, blocks, block_yaw=world.demonstration_block_yaw).success.all()
    assert ex.run(before.demonstrations.joints, blocks).success.all()
    blind = ex.run(world.demonstrations.joints, blocks).success
    changed = np.any(world.demonstrations.joints != before.demonstrations.joints, axis=1)
    assert np.sum(~blind) == 2 and np.sum(changed) == 2


@pytest.mark.parametrize("bad", [-5.0, math.nan])
def test_a_bad_yaw_sigma_is_refused_naming_the_field(bad):
    with pytest.raises(ValueError, match=r"DemonstrationError\.block_yaw_deg"):
        realize_world(CellUnknowns(), np.random.default_rng(0), block_yaw_deg=bad)
