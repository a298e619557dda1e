"""Tests for gmm_grasp.sim.physical_trials: the Trials interface with pybullet trials, against
the kinematic executor (gmm_grasp.sim.trials.KinematicTrials).

Observing a block (a rendered window around it and the detector) costs ~10 ms, a physical trial
~0.035 s; the module shares one plain platform and keeps the perturbed ones small.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gmm_grasp.data import load_table1
from gmm_grasp.model.gaussian import condition, fit_mle
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.perturbation import CellErrors, Perturbation
from gmm_grasp.sim.physical_trials import PhysicalTrials, add_sensor_noise
from gmm_grasp.sim.trials import KinematicTrials, Outcomes

DEMOS = load_table1()
#: 30 pixels around the demonstrated area (x 239-455, y 87-297 px), out into the new area and beyond
AROUND = np.array([(x, y) for y in (40, 130, 220, 310, 400) for x in (160, 280, 400, 520, 640, 760)], float)


@pytest.fixture(scope="module")
def layout():
    return Layout.from_demonstrations()


@pytest.fixture(scope="module")
def plain(layout):
    with PhysicalTrials(layout) as ph:
        yield ph


def _run(platform, pixels, joints, rng):
    """The experiments' sequence: place, observe, predict (``joints(observed)``), execute."""
    xy = platform.place_blocks(pixels, rng)
    seen = platform.observe_blocks(xy, rng)
    return platform.execute(joints(seen), xy, seen, rng), seen


def _gaussian_model():
    """The paper's original model: one Gaussian on Table 1, joints conditioned on the pixels."""
    mean, cov = fit_mle(DEMOS.X)
    return lambda pixels: condition(mean, cov, [6, 7], pixels)[0]


def _errors(offset_mrad=(0.0,) * 6, shift_mm=(0.0, 0.0, 0.0), tilt_deg=(0.0, 0.0, 0.0)) -> CellErrors:
    return CellErrors(
        np.asarray(offset_mrad, float) * 1e-3, np.asarray(shift_mm, float) * 1e-3, np.radians(tilt_deg)
    )


# ----------------------------------------------------------------- plain: physical vs fast


def test_plain_platforms_agree_on_the_demonstrations(layout, plain):
    fast = KinematicTrials(layout)
    ph, ph_seen = _run(plain, DEMOS.pixels, lambda _: DEMOS.joints, np.random.default_rng(0))
    fa, fa_seen = _run(fast, DEMOS.pixels, lambda _: DEMOS.joints, np.random.default_rng(0))
    assert isinstance(ph, Outcomes) and len(ph) == 12
    assert ph.success.all() and fa.success.all()
    np.testing.assert_array_equal(ph.block_xy, fa.block_xy)  # placement is the same rule
    assert np.linalg.norm(ph_seen - fa_seen, axis=1).max() < 1.0  # detected vs projected
    assert np.linalg.norm(ph.tool_pixel - fa.tool_pixel, axis=1).max() < 1.0  # reached vs FK
    assert np.abs(ph.reached_joints - DEMOS.joints).max() < 0.5e-3
    np.testing.assert_allclose(ph.delta_d_mm, fa.delta_d_mm, atol=0.5)
    np.testing.assert_allclose(ph.true_delta_d_mm, fa.true_delta_d_mm, atol=0.05)
    assert plain.is_deterministic and plain.world.camera is plain.true_camera


def test_plain_platforms_agree_around_the_trained_area(layout, plain):
    """The original Gaussian model's predictions at 30 pixels in, around and beyond the
    demonstrated area, executed on both platforms: the outcomes agree (measured: 30 of 30, 20
    successes), and where both grasped, the tool pixels agree to < 1 px (they differ by ~1 mm
    where a protective stop halted the arm mid-descent: the physical executor reports where it
    stopped, the fast one the commanded pose)."""
    model = _gaussian_model()
    ph, ph_seen = _run(plain, AROUND, model, np.random.default_rng(0))
    fa, fa_seen = _run(KinematicTrials(layout), AROUND, model, np.random.default_rng(0))
    agreement = np.mean(ph.success == fa.success)
    assert agreement >= 0.95, (agreement, ph.reason, fa.reason)
    assert 0.3 < ph.success.mean() < 0.9  # the points span both outcomes
    assert np.linalg.norm(ph_seen - fa_seen, axis=1).max() < 1.0
    both = ph.success & fa.success
    assert np.linalg.norm(ph.tool_pixel[both] - fa.tool_pixel[both], axis=1).max() < 1.0


@pytest.mark.slow
def test_observing_a_window_finds_the_centre_of_the_full_frame(layout, plain):
    """observe_blocks renders and searches only the window around each block: the centres it
    reports (in full-image pixels) are those found in the full frame (to 1e-9 px: the window is
    the full frame's crop, bit for bit); a block out of view is NaN, as a full frame would give."""
    from gmm_grasp.perception.vision import BlockNotFoundError, detect_block_center

    xy = np.r_[plain.place_blocks(AROUND[::4], None), [[0.65, 0.40]]]  # the last one out of view
    seen = plain.observe_blocks(xy, np.random.default_rng(0))
    for p_xy, uv in zip(xy, seen):
        plain.world.place_cube(p_xy)
        try:
            full = detect_block_center(plain.world.render(composite=False))
        except BlockNotFoundError:
            full = (np.nan, np.nan)
        np.testing.assert_allclose(uv, full, atol=1e-9)
    assert np.isnan(seen[-1]).all() and np.isfinite(seen[:-1]).all()


# ----------------------------------------------------------------- perturbations reach the trial


def test_the_joint_offset_and_noise_reach_the_trial(layout):
    """Reached = commanded + offset + noise (the noise drawn first from the call's rng, as on the
    kinematic executor), to the controller's residual (< 0.5 mrad); the tool pixel follows."""
    pert = replace(Perturbation.none(), joint_noise_mrad=1.0)
    offset = np.array([3.0, -2.0, 2.0, -3.0, 2.5, 4.0])
    q = DEMOS.joints[[1, 9]]
    with PhysicalTrials(layout, pert, errors=_errors(offset)) as ph:
        xy = layout.tcp_position(q)[:, :2]
        out = ph.execute(q, xy, DEMOS.pixels[[1, 9]], np.random.default_rng(3))
    noise = np.random.default_rng(3).normal(0.0, 1e-3, (2, 6))
    assert np.abs(out.reached_joints - (q + offset * 1e-3 + noise)).max() < 0.5e-3
    assert np.abs(out.reached_joints - q).max() > 3e-3
    fast = KinematicTrials(layout, pert, errors=_errors(offset)).execute(
        q, xy, DEMOS.pixels[[1, 9]], np.random.default_rng(3)
    )
    np.testing.assert_allclose(out.reached_joints, fast.reached_joints, atol=0.5e-3)
    assert np.linalg.norm(out.tool_pixel - fast.tool_pixel, axis=1).max() < 1.0


def test_a_larger_joint_offset_lowers_the_physical_success_rate(layout):
    """The demonstrations executed in cells whose joint offset grows (the same direction in joint
    space, 0, 30 and 40 mrad per joint; the tool moves by 17.5 and 23 mm on average): the physical
    success rate falls (measured: 12, 2 and 0 of 12), as the fast one does (12, 3, 0)."""
    direction = np.array([1.0, -1.0, 1.0, -1.0, 1.0, 1.0])
    rates, fast_rates = [], []
    for size in (0.0, 30.0, 40.0):
        errors = _errors(size * direction)
        xy = layout.tcp_position(DEMOS.joints)[:, :2]
        with PhysicalTrials(layout, errors=errors) as ph:
            out = ph.execute(DEMOS.joints, xy, DEMOS.pixels, np.random.default_rng(0))
        fast = KinematicTrials(layout, errors=errors).execute(DEMOS.joints, xy, DEMOS.pixels, None)
        rates.append(out.success.mean())
        fast_rates.append(fast.success.mean())
        assert np.mean(out.success == fast.success) >= 11 / 12
    assert rates[0] == 1.0 and rates[0] > rates[1] >= rates[2] and rates[1] < 0.5, rates
    assert fast_rates[0] >= fast_rates[1] >= fast_rates[2], fast_rates


def test_blocks_are_placed_and_seen_through_the_true_camera(layout):
    """A moved camera: the blocks land where the *true* camera sees the target pixels, the robot
    sees them there (not where the calibrated camera would project them), and Δd is computed
    through the calibrated camera (the robot's belief) - as on the kinematic executor."""
    errors = _errors(shift_mm=(3.0, -2.0, 1.0), tilt_deg=(0.2, -0.15, 0.1))
    pixels = DEMOS.pixels[[0, 6, 9]]
    with PhysicalTrials(layout, errors=errors) as ph:
        rng = np.random.default_rng(0)
        xy = ph.place_blocks(pixels, rng)
        seen = ph.observe_blocks(xy, rng)
        out = ph.execute(DEMOS.joints[[0, 6, 9]], xy, seen, rng)
    fast = KinematicTrials(layout, errors=errors)
    np.testing.assert_allclose(xy, fast.place_blocks(pixels, None))
    tops = np.c_[xy, np.full(3, layout.block_top_z)]
    assert np.linalg.norm(seen - fast.true_camera.project(tops), axis=1).max() < 1.0
    assert np.linalg.norm(seen - layout.camera.project(tops), axis=1).min() > 3.0
    tool = fast.execute(DEMOS.joints[[0, 6, 9]], xy, seen, None)
    assert np.linalg.norm(out.tool_pixel - tool.tool_pixel, axis=1).max() < 1.0
    np.testing.assert_allclose(out.delta_d_mm, tool.delta_d_mm, atol=0.5)
    np.testing.assert_array_equal(out.success, tool.success)


# ----------------------------------------------------------------- noise, determinism


def test_sensor_noise_reaches_the_detector(layout, plain):
    """The detector is robust to noise (measured on these blocks: the same centres up to
    sigma = 8 grey levels); at 12 the centres move, by less than a pixel."""
    xy = np.array([[0.30, -0.10], [0.34, -0.05]])
    clean = plain.observe_blocks(xy, np.random.default_rng(0))
    with PhysicalTrials(layout, replace(Perturbation.none(), sensor_noise=12.0), errors=plain.errors) as ph:
        assert not ph.is_deterministic
        noisy = ph.observe_blocks(xy, np.random.default_rng(1))
    assert not np.allclose(noisy, clean)
    assert np.linalg.norm(noisy - clean, axis=1).max() < 1.0


def test_add_sensor_noise_rounds_clips_and_draws_nothing_at_zero():
    img = np.array([[0, 128, 255]], dtype=np.uint8)
    rng = np.random.default_rng(0)
    assert add_sensor_noise(img, 0.0, rng) is img
    assert rng.bit_generator.state == np.random.default_rng(0).bit_generator.state
    grey = add_sensor_noise(np.full((200, 200), 128, np.uint8), 5.0, rng).astype(float)
    assert grey.mean() == pytest.approx(128.0, abs=0.1) and grey.std() == pytest.approx(5.0, abs=0.1)
    assert np.array_equal(grey, np.rint(grey))  # whole grey levels
    ends = add_sensor_noise(np.array([[0, 255]] * 1000, np.uint8), 5.0, rng)
    assert ends.dtype == np.uint8 and ends[:, 0].min() == 0 and ends[:, 1].max() == 255
    assert ends[:, 0].max() > 0 and ends[:, 1].min() < 255
    with pytest.raises(ValueError):
        add_sensor_noise(img, -1.0, rng)


def test_same_seed_gives_bit_identical_outcomes(layout):
    """Every error on (the defaults of Perturbation), three blocks: the same seed and rng give the
    same Outcomes bit for bit, in fresh worlds."""
    pert = Perturbation()
    model = _gaussian_model()

    def run():
        with PhysicalTrials(layout, pert, seed=4) as ph:
            return _run(ph, DEMOS.pixels[[2, 5, 10]], model, np.random.default_rng(9))[0]

    a, b = run(), run()
    for field in ("success", "block_xy", "block_pixel", "reached_joints", "tool_pixel", "delta_d_mm"):
        assert getattr(a, field).tobytes() == getattr(b, field).tobytes(), field
    assert list(a.reason) == list(b.reason)
    assert a.success.all()


def test_shapes_are_checked_and_a_foreign_world_is_refused(layout, plain):
    with pytest.raises(ValueError, match="one row per trial"):
        plain.execute(DEMOS.joints[:2], np.zeros((3, 2)), np.zeros((2, 2)), np.random.default_rng(0))
    with pytest.raises(ValueError, match="layout"):
        PhysicalTrials(Layout.from_demonstrations(), world=plain.world)


def test_physical_trials_refuse_a_scaled_gripper():
    from gmm_grasp.cell import CellSetup

    with pytest.raises(ValueError, match="capture_scale"):
        PhysicalTrials(Layout.from_demonstrations(setup=CellSetup(capture_scale=0.5)))


#: an uncalibrated arm (1 mm / 1 mrad) whose TCP is 3.7-3.9 mm (horizontally) from the nominal
#: model's at every demonstration
_ARM_SEED, _ARM_SIGMA = 3, 1.0


def _flip_points(layout, arm_layout, joints):
    """Per joint vector two blocks where the arm's error flips the outcome: along the line from
    the nominal model's TCP to the true arm's (distance d apart), at the capture radius of that
    direction minus d/2 behind the nominal TCP (the nominal arm captures it, the true arm, d/2
    beyond its radius, does not) and plus d/2 ahead (the other way round). Returns (joints (2n, 6),
    block positions (2n, 2) m)."""
    from gmm_grasp.robot.kinematics import tool_yaw
    from gmm_grasp.sim.executor import KinematicExecutor

    ex = KinematicExecutor(arm_layout)
    qs, xy = [], []
    for q in joints:
        tcp_nom, tcp_arm = layout.tcp_position(q)[:2], arm_layout.tcp_position(q)[:2]
        d = np.linalg.norm(tcp_arm - tcp_nom)
        u = (tcp_arm - tcp_nom) / d
        for side in (-1.0, 1.0):
            psi = np.degrees(np.arctan2(side * u[1], side * u[0]) - tool_yaw(q, arm_layout.dh)) % 360.0
            r = float(ex.capture_radius(psi)) / 1000.0
            qs.append(q)
            xy.append(tcp_nom + side * u * (r + side * d / 2))
    return np.array(qs), np.array(xy)


def test_a_perturbed_arm_is_simulated_and_its_error_flips_the_outcomes_as_on_the_kinematic_executor(layout):
    """A layout whose true arm has kinematic-parameter errors is accepted, and its error reaches
    the physics: at blocks where it flips the outcome (inside the capture radius for the nominal
    arm, outside for the true one, or the other way round, by 1.9 mm) the physical trials agree
    with the kinematic executor of the true arm on every one (measured: 24 of 24 over the twelve
    demonstrations), against none with the nominal arm's; the reached TCP is the true arm's."""
    from gmm_grasp.robot.kinematics import perturbed_dh
    from gmm_grasp.sim.executor import KinematicExecutor

    arm = replace(layout, dh=perturbed_dh(np.random.default_rng(_ARM_SEED), _ARM_SIGMA, _ARM_SIGMA))
    q, xy = _flip_points(layout, arm, DEMOS.joints[[1, 4, 7, 10]])
    px = layout.camera.project(np.c_[xy, np.full(len(xy), layout.block_top_z)])
    nominal = KinematicExecutor(layout).run(q, xy).success
    fast = KinematicTrials(arm).execute(q, xy, px, None)
    assert np.all(fast.success != nominal)  # the arm's error flips every one
    assert 0 < fast.success.sum() < len(q)
    with PhysicalTrials(arm) as ph:
        o = ph.execute(q, xy, px, None)
    np.testing.assert_array_equal(o.success, fast.success)
    # where the arm reached the grasp pose (no protective stop on the way down), Δd of the reached
    # TCP (pybullet's) is the true arm's, to the tracking residual, and the arm reports its joints
    reached = o.reason != "collision"
    assert reached.sum() >= fast.success.sum()
    np.testing.assert_allclose(o.true_delta_d_mm[reached], fast.true_delta_d_mm[reached], atol=0.15)
    np.testing.assert_allclose(o.reached_joints[reached], q[reached], atol=0.5e-3)


def test_physical_trials_take_a_layout_built_for_another_arm():
    from gmm_grasp.robot.kinematics import perturbed_dh

    arm = Layout.from_demonstrations(dh=perturbed_dh(np.random.default_rng(1), 0.1, 0.0))
    with PhysicalTrials(arm) as ph:
        assert ph.world.layout is arm and ph.world.arm_dh == arm.dh


def test_physical_trials_grasp_with_the_layouts_gripper_member():
    """A member of the gripper family is physical: the trials' world builds it, and a world
    with another gripper is refused (its kinematic twin would read another table)."""
    from gmm_grasp.cell import CellSetup
    from gmm_grasp.robot.gripper import GRIPPER_FAMILY
    from gmm_grasp.sim.world import GraspWorld

    narrow = Layout.from_demonstrations(setup=CellSetup(gripper="narrow"))
    with PhysicalTrials(narrow) as trials:
        assert trials.world.gripper == GRIPPER_FAMILY["narrow"]
    with GraspWorld(layout=narrow, gripper="default") as w:
        with pytest.raises(ValueError, match="gripper"):
            PhysicalTrials(narrow, world=w)


# ----------------------------------------------------------------- the block's yaw


def _yawed(sigma_deg: float) -> Perturbation:
    return replace(Perturbation.none(), block_yaw_deg=sigma_deg)


def test_blocks_are_put_down_with_their_drawn_yaw(layout):
    with PhysicalTrials(layout, _yawed(30.0)) as ph:
        assert not ph.is_deterministic
        xy = ph.place_blocks(AROUND[8:10], np.random.default_rng(0))
        yaws = ph.block_yaws(xy)
        for i in range(2):
            ph.observe_blocks(xy[i : i + 1], None)
            _, quat = ph.world.block_pose()
            yaw = 2 * np.arctan2(quat[2], quat[3])
            assert (np.degrees(yaw - yaws[i]) + 45) % 90 - 45 == pytest.approx(0.0, abs=0.05)


@pytest.mark.slow
def test_platforms_agree_on_rotated_blocks(layout):
    """The Gaussian model's predictions at the 30 pixels, every block turned by a yaw drawn with
    σ = 45° (a cube put down by hand): the same yaws on both platforms, the outcomes agree
    (measured: 30 of 30, 19 successes; the yaw-blind kinematic rule agrees on 28), and the
    detector finds each rotated block's top centre within 1 px of its projection - except on the
    top row (y = 40 px), where a turned block's silhouette reaches past the image's edge (the
    detector flags it as touching the border; up to ~7 px off there, 0.13 px unturned)."""
    model = _gaussian_model()
    with PhysicalTrials(layout, _yawed(45.0)) as ph:
        o, seen = _run(ph, AROUND, model, np.random.default_rng(0))
        yaws_ph = ph.block_yaws(o.block_xy)
    fast = KinematicTrials(layout, _yawed(45.0))
    f, f_seen = _run(fast, AROUND, model, np.random.default_rng(0))
    np.testing.assert_array_equal(yaws_ph, fast.block_yaws(f.block_xy))
    assert np.abs(np.degrees(yaws_ph)).max() > 30.0  # some are far from the nominal yaw
    agreement = np.mean(o.success == f.success)
    assert agreement >= 0.95, (agreement, o.reason, f.reason)
    assert 0.3 < o.success.mean() < 0.9
    inside = AROUND[:, 1] > 40
    assert np.linalg.norm(seen[inside] - f_seen[inside], axis=1).max() < 1.0


@pytest.mark.slow
def test_a_rotated_blocks_capture_boundary_is_the_interpolated_one(layout):
    """At the reference pose, 40 blocks at random yaws (±45°) and directions, 1.5 mm inside or
    outside the capture radius interpolated at their relative yaw: the physical grasps agree with
    the yaw-aware rule (measured 39 of 40; 196 of 200 in a longer run, the misses in the sectors
    where the boundary is not a single radius) far better than with the yaw-blind one (27 of 40;
    124 of 200)."""
    from gmm_grasp.robot.kinematics import tool_yaw
    from gmm_grasp.sim.executor import KinematicExecutor, capture_placements

    ex = KinematicExecutor(layout)
    q = layout.joints_or_reference(None)
    rng = np.random.default_rng(1)
    n = 40
    yaw, dirs = rng.uniform(-np.pi / 4, np.pi / 4, n), rng.uniform(0.0, 360.0, n)
    rel = np.mod(np.degrees(yaw - tool_yaw(q, layout.dh)), 90.0)
    off = ex.capture_radius(dirs, rel) + np.where(np.arange(n) % 2 == 0, -1.5, 1.5)
    xy = capture_placements(layout, q, off, dirs)[range(n), range(n)]
    qq = np.broadcast_to(q, (n, 6))
    aware, blind = ex.run(qq, xy, block_yaw=yaw).success, ex.run(qq, xy).success
    with PhysicalTrials(layout) as ph:
        physical = np.array([_grasp(ph.world, q, p, a) for p, a in zip(xy, yaw)])
    assert np.mean(aware == physical) >= 0.9, np.mean(aware == physical)
    assert np.mean(blind == physical) < 0.8
    assert 0.3 < physical.mean() < 0.7


def _grasp(world, q, xy, yaw) -> bool:
    world.place_cube(xy, float(yaw))
    return world.grasp(q).success
