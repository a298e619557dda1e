"""The physical executor: the experiments' :class:`~gmm_grasp.sim.trials.Trials` decided by pybullet
trials, the blocks seen in rendered images, instead of kinematics and projections.

:class:`PhysicalTrials` runs the paper's sequence (section 4.2) in a
:class:`~gmm_grasp.sim.world.GraspWorld`, block by block (the world holds one block at a time):

* ``place_blocks`` - where the blocks go: the target pixel back-projected onto the block-top plane
  through the cell's *true* camera, plus the placement error (the same rule as
  :class:`~gmm_grasp.sim.trials.KinematicTrials`; nothing is simulated yet), and with
  ``block_yaw_deg`` > 0 each block's yaw (drawn after the placement, remembered by position:
  :meth:`~gmm_grasp.sim.trials.ErrorModel.block_yaws`; the block is put down turned by it in
  ``observe_blocks`` and ``execute``, as the kinematic executor decides it at that yaw);
* ``observe_blocks`` - the block is put down at each position, the scene rendered through the
  true camera (the world's :attr:`~gmm_grasp.sim.world.GraspWorld.camera`), Gaussian sensor noise
  added to every grey level (:func:`add_sensor_noise`), and the centre found by
  :func:`gmm_grasp.perception.vision.detect_block_center` - the robot's view of the block. Only
  the window of the image around the block is rendered, noised and searched
  (``GraspWorld.block_window``: the block's projected bounding box plus 12 px; the simulator
  knows where it put the block), and the detected centre is shifted back to full-image pixels.
  The window is the same crop of the full frame, bit for bit, so a noise-free detection is the
  full frame's (to 1e-12 px, tested); the noise is drawn for the window's pixels only - the
  same noise model, another draw than a full frame's (each block consumes ``3 x width x
  height`` normal deviates of ``rng``, not 3 x 1600 x 1200). ~20x cheaper than a full frame;
* ``execute`` - per trial: the block put down where it really is, the physical grasp run with the
  cell's joint offset plus the trial's joint noise as execution error
  (``GraspWorld.grasp(joints, joint_error=...)``: the arm reaches commanded + offset + noise and
  its controller reports that), the tool pixel observed - there is no detector for the gripper:
  the block-top-plane point below the *reached* TCP (pybullet's TCP link) projected through the
  true camera, plus Gaussian noise of ``detection_noise_px`` per axis and the cell's constant
  tool-detector offset (``errors.tool_pixel_bias``) as on the kinematic executor - and Δd (eq. 22) computed from the two observed pixels through the *calibrated* camera
  (:func:`gmm_grasp.sim.trials.observed_delta_d_mm`), the robot's own idea of the geometry.

The cell's constant errors (:class:`~gmm_grasp.sim.perturbation.CellErrors`) are drawn from the
perturbation with ``seed`` exactly as :class:`KinematicTrials` draws them, so the two executors' trials built
with one perturbation and one seed model the same cell; per-trial noise comes from the ``rng`` of
each call, drawn in the kinematic executor's order (joint noise for all trials, then the tool pixels'
noise). The same seed and the same rng give bit-identical :class:`Outcomes`: pybullet is
deterministic and ``place_cube`` resets the world before every block.

The arm is the layout's true arm ``layout.dh``, as on the kinematic executor: for an arm with
kinematic-parameter errors (:func:`~gmm_grasp.robot.kinematics.perturbed_dh`) the world drives
the nominal URDF to the joints at which its flange stands where that arm's would
(:mod:`gmm_grasp.sim.world`, *The arm*), so the gripper, the reached TCP, Δd and the tool pixel are
the true arm's, and ``reached_joints`` the arm's own joints (commanded + offset + noise + the
controller's tracking residual). Only the links between base and flange stand slightly
differently from a truly perturbed arm's. On blocks placed where the arm's error flips the
outcome (inside the capture radius for the nominal arm, outside for the true one, or the other
way round, by ~1.9 mm) the two executors agree (``tests/sim/test_physical_trials.py``: 8 of 8;
24 of 24 over the twelve demonstrations). Measured once near the capture boundary (10 arms of
σ = 0.5 mm / 0.5 mrad, 20 trials each at Table 1's joints, blocks 0.5-2 mm inside or outside the
true arm's capture radius): 192 of 200 agree (196 of 200 at the same offsets with the nominal
arm; the rule blind to the arm's error, 150), and pybullet's tool0 at the reached pose lies within
2e-5 mm of the true arm's flange for the reported joints.

A plain physical executor (``Perturbation.none()``) agrees with the plain fast one on the
outcomes (measured in ``tests/sim/test_physical_trials.py``), and its observed pixels lie within
1 px of the kinematic executor's projections (detection error < 0.5 px, the reached TCP ~0.06 mm
from the commanded one).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.robot.gripper import gripper_spec
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.perturbation import CellErrors, Perturbation
from gmm_grasp.sim.trials import ErrorModel, Outcomes
from gmm_grasp.sim.world import GraspWorld

__all__ = ["PhysicalTrials", "add_sensor_noise", "grasp_trials"]

#: Background pixels kept around the block's projected bounding box in the rendered window
#: (the detector needs 4, :meth:`gmm_grasp.sim.world.GraspWorld.block_window`).
_WINDOW_MARGIN_PX = 12


def add_sensor_noise(image: ArrayLike, sigma: float, rng: np.random.Generator) -> NDArray[np.uint8]:
    """``image`` (uint8, any shape) with independent Gaussian noise of ``sigma`` grey levels added
    to every value, rounded to the nearest level and clipped to 0-255 (an 8-bit sensor's temporal
    noise). ``sigma == 0`` returns the image unchanged and draws nothing from ``rng``."""
    img = np.asarray(image)
    if sigma < 0 or not np.isfinite(sigma):
        raise ValueError(f"sigma must be a finite number >= 0, got {sigma!r}")
    if sigma == 0:
        return img
    noisy = img + np.float32(sigma) * rng.standard_normal(img.shape, dtype=np.float32)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


def grasp_trials(
    world: GraspWorld,
    joints: ArrayLike,
    block_xy: ArrayLike,
    joint_error: ArrayLike,
    block_yaw: ArrayLike | None = None,
) -> tuple[
    NDArray[np.bool_], NDArray[np.object_], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]
]:
    """n physical grasp trials in ``world``, one block at a time: the block put down at
    ``block_xy[i]`` (m) with yaw ``block_yaw[i]`` (rad; None: 0), the commanded ``joints[i]`` (rad) executed with ``joint_error[i]``
    (rad: the arm reaches commanded + error, :meth:`GraspWorld.grasp`).

    Returns (success (n,), reason (n,), reached joints (n, 6) rad, tool pixel (n, 2) px as the
    true camera sees the reached TCP without detection noise, true Δd (n,) mm); NaN where no
    motion was attempted."""
    q = np.asarray(joints, dtype=float).reshape(-1, 6)
    xy = np.asarray(block_xy, dtype=float).reshape(-1, 2)
    error = np.asarray(joint_error, dtype=float).reshape(-1, 6)
    n = len(q)
    success = np.zeros(n, dtype=bool)
    reason = np.full(n, None, dtype=object)
    reached = np.full((n, 6), np.nan)
    tool_px = np.full((n, 2), np.nan)
    true_dd = np.full(n, np.nan)
    yaw = np.zeros(n) if block_yaw is None else np.broadcast_to(np.asarray(block_yaw, dtype=float), (n,))
    for i in range(n):
        world.place_cube(xy[i], float(yaw[i]))
        r = world.grasp(q[i], joint_error=error[i])
        success[i], reason[i] = r.success, r.reason
        reached[i], tool_px[i], true_dd[i] = r.reached_joints, r.observed_pixel, r.delta_d_mm
    return success, reason, reached, tool_px, true_dd


class PhysicalTrials(ErrorModel):
    """Trials in the pybullet world (module docstring), on the plain or the perturbed platform.

    Parameters
    ----------
    layout : Layout
        The cell as calibrated from the demonstrations (its camera is the *calibrated* camera).
        Its arm ``layout.dh`` is the cell's true arm, the nominal UR3 or another (the world drives
        the URDF to the nominal-equivalent joints, module docstring); its gripper must be the
        measured one (``capture_scale`` 1), other layouts are refused (ValueError).
        The world grasps with the layout's gripper-family member (``layout.setup.gripper``).
    perturbation : Perturbation
        Error magnitudes; ``Perturbation.none()`` (default) is the plain simulation.
        ``detection_noise_px`` applies to the tool pixel only (the block pixels come from the
        detector on images with ``sensor_noise``).
    errors : CellErrors, optional
        The cell's constant errors; default: drawn from ``perturbation`` with ``seed`` (as
        :class:`~gmm_grasp.sim.trials.KinematicTrials` does).
    seed : int
        Seeds the draw of ``errors`` only; per-trial noise comes from the ``rng`` of each call.
    world : GraspWorld, optional
        The world to run in; its :attr:`~gmm_grasp.sim.world.GraspWorld.camera` is set to the
        true camera, its layout should be ``layout``. Default: a new world, owned (and closed by
        :meth:`close`) by the trials. Use them as a context manager or call
        :meth:`close`.
    """

    def __init__(
        self,
        layout: Layout,
        perturbation: Perturbation | None = None,
        *,
        errors: CellErrors | None = None,
        seed: int = 0,
        world: GraspWorld | None = None,
    ) -> None:
        if layout.setup.capture_scale != 1.0:
            raise ValueError(
                f"capture_scale = {layout.setup.capture_scale:g}: physical trials grasp with the simulated "
                "gripper itself, whose tolerance is what it is; scale it with the kinematic executor"
            )
        super().__init__(layout, perturbation, errors=errors, seed=seed)
        self._owns_world = world is None
        if world is None:
            world = GraspWorld(layout=layout, camera=self.true_camera)
        elif world.layout is not layout:
            raise ValueError("world.layout must be the trials' layout")
        elif world.gripper != gripper_spec(layout.setup.gripper):
            raise ValueError(
                f"world.gripper is not the layout's gripper {layout.setup.gripper!r}: the kinematic "
                "executor would decide these trials with another gripper's table"
            )
        else:
            world.camera = self.true_camera
        self.world = world

    def close(self) -> None:
        """Close the world if these trials created it (idempotent)."""
        if self._owns_world:
            self.world.close()

    @property
    def is_deterministic(self) -> bool:
        """True if no per-trial noise is drawn (placement, sensor, detection, joint noise and block yaw all 0):
        the methods then never touch their ``rng`` (see :class:`~gmm_grasp.sim.trials.Trials`)."""
        p = self.perturbation
        return (
            p.placement_noise_mm == 0
            and p.sensor_noise == 0
            and p.detection_noise_px == 0
            and p.joint_noise_mrad == 0
            and p.block_yaw_deg == 0
        )

    # ------------------------------------------------------------------ the trials
    def observe_blocks(self, block_xy: ArrayLike, rng: np.random.Generator) -> NDArray[np.float64]:
        """The detected block centres (n, 2) px: each block put down at ``block_xy`` (n, 2) m
        (with its yaw, :meth:`block_yaws`; 0 without a yaw error), rendered through the true camera, ``sensor_noise`` added, detected. NaN for a
        block the detector does not find (out of view)."""
        from gmm_grasp.perception.vision import BlockNotFoundError, detect_block_center

        xy = np.asarray(block_xy, dtype=float).reshape(-1, 2)
        out = np.full((len(xy), 2), np.nan)
        yaws = self.block_yaws(xy)
        for i, p in enumerate(xy):
            self.world.place_cube(p, 0.0 if yaws is None else float(yaws[i]))
            # only the window around the block is rendered, noised and searched (module docstring)
            window = self.world.block_window(_WINDOW_MARGIN_PX)
            if window is None:  # no part of the block can be in the image
                continue
            image = add_sensor_noise(self.world.render(window=window), self.perturbation.sensor_noise, rng)
            try:
                u, v = detect_block_center(image)
            except BlockNotFoundError:
                continue
            out[i] = (u + window[0], v + window[1])  # window -> full-image pixels
        return out

    def execute(
        self, joints: ArrayLike, block_xy: ArrayLike, block_pixel: ArrayLike, rng: np.random.Generator
    ) -> Outcomes:
        """Grasp the blocks at ``block_xy`` (n, 2) m with the commanded ``joints`` (n, 6) rad, one
        physical trial each; ``block_pixel`` (n, 2) is where the robot saw them (for Δd).

        ``reached_joints`` / ``tool_pixel`` / ``delta_d_mm`` / ``true_delta_d_mm`` are NaN for a
        trial in which no motion was attempted (a non-finite joint vector, or one outside the
        joint limits with its execution error)."""
        q, xy, px = self._trials(joints, block_xy, block_pixel)
        n = len(q)
        error = np.broadcast_to(self.errors.joint_offset, (n, 6)).copy()
        noise = self._joint_noise((n, 6), rng)
        if noise is not None:
            error += noise
        success, reason, reached, tool_px, true_dd = grasp_trials(
            self.world, q, xy, error, self.block_yaws(xy)
        )
        tool_px = self._observe_tool(tool_px, rng)
        dd = self._observed_delta_d(px, tool_px)
        return Outcomes(
            success=success,
            reason=reason,
            block_xy=xy,
            block_pixel=px,
            reached_joints=reached,
            tool_pixel=tool_px,
            delta_d_mm=dd,
            true_delta_d_mm=true_dd,
        )
