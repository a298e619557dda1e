"""A world generated from its unknowns: the cell the paper's tables were measured in, as one
draw θ of what the paper does not state.

Every other chapter's cell is *fitted* to Table 1 (:meth:`Layout.from_demonstrations`): its camera
meets Table 1's pixels to 0.7 px and its demonstrations are Table 1 itself, so nothing in it errs
the way a real cell errs. Here the cell is *generated* from a :class:`CellUnknowns` θ, the
physical quantities the paper leaves open, and the demonstrations are made in it by a simulated
operator (:func:`gmm_grasp.sim.operator.demonstrate`):

* ``guide_error_mm`` and ``pixel_noise_px`` — the operator's hand-guiding error and the noise of
  the recorded block centre (:class:`~gmm_grasp.sim.operator.DemonstrationError`);
* ``radial_k1`` — the lens's radial distortion (OpenCV's k1 on normalised coordinates; the true
  camera projects through it, :class:`~gmm_grasp.perception.camera.Camera`);
* ``arm_error`` — the arm's absolute accuracy: each DH length errs by ``arm_error`` mm and each DH
  angle and joint zero by ``arm_error`` mrad (σ, :func:`~gmm_grasp.robot.kinematics.perturbed_dh`);
* ``capture_scale`` — the gripper's tolerance, the measured capture table × this factor
  (:attr:`gmm_grasp.cell.CellSetup.capture_scale`).

The operator may also put the blocks down turned (:func:`realize_world`'s ``block_yaw_deg``, σ
of each block's yaw, :attr:`~gmm_grasp.sim.operator.DemonstrationError.block_yaw_deg`; default 0,
every block at the stored capture table's yaw): not part of θ, it only changes which guiding
offsets close around the block.

What θ does not fix is pinned by Table 1 and drawn around it (:func:`realize_world`): the gripper
length from the demonstrations' flange height, and the camera's pose — refitted to Table 1's
pixels through the true lens and arm, then drawn from that fit's uncertainty for the pixel error
θ implies (a demonstration off-centre by the guiding error moves its pixel by as much). So a
world is consistent with Table 1 to within the errors θ says Table 1 has, no closer.

Two measurements of the paper's cell are then simulated in the world: Table 1 (the operator's
demonstrations, summarised by the reprojection RMS a pinhole calibration leaves on them,
:func:`table1_rms_px`) and Table 2 (the paper's commanded joints at its pixels, and the Δd the cell
measures between target and tool, :func:`table2_deviation_mm`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from gmm_grasp.cell import CellSetup
from gmm_grasp.data import SampleSet, load_table1
from gmm_grasp.model import checks
from gmm_grasp.perception.calibration import CameraFit, refine_pose
from gmm_grasp.perception.camera import Camera
from gmm_grasp.robot.kinematics import UR3_DH, flange_position, perturbed_dh, ur3_fk
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.operator import DemonstrationError, record_demonstrations

_PAPER_TABLE1 = load_table1()

__all__ = ["CellUnknowns", "TrueWorld", "realize_world", "table1_rms_px", "table2_deviation_mm"]


@dataclass(frozen=True)
class CellUnknowns:
    """θ: the physical quantities of the paper's cell that the paper does not state (module
    docstring). Defaults: the fitted cell of the other chapters (no error, the measured gripper).

    Attributes
    ----------
    guide_error_mm : float >= 0
        The operator's guiding error, σ per horizontal axis, mm.
    pixel_noise_px : float >= 0
        Noise of a recorded or observed block/tool pixel, σ per axis, px.
    radial_k1 : float
        The lens's radial distortion k1 (negative: barrel), on normalised image coordinates.
    arm_error : float >= 0
        The arm's kinematic-parameter error: σ of each DH length (mm) and angle (mrad).
    capture_scale : float > 0
        The gripper's tolerance, a factor on the measured capture radii.
    """

    guide_error_mm: float = 0.0
    pixel_noise_px: float = 0.0
    radial_k1: float = 0.0
    arm_error: float = 0.0
    capture_scale: float = 1.0

    def __post_init__(self) -> None:
        checks.real_scalar("CellUnknowns.radial_k1", self.radial_k1)  # k1 < 0 is barrel distortion
        for name in ("guide_error_mm", "pixel_noise_px", "arm_error"):
            checks.nonnegative_scalar(f"CellUnknowns.{name}", getattr(self, name))
        checks.positive_scalar("CellUnknowns.capture_scale", self.capture_scale)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, values) -> CellUnknowns:
        """θ from a mapping of names to numbers (e.g. a pyabc parameter); other keys are ignored."""
        return cls(**{n: float(values[n]) for n in cls.names() if n in values})

    def as_dict(self) -> dict[str, float]:
        return {n: float(getattr(self, n)) for n in self.names()}

    @property
    def demonstration_error(self) -> DemonstrationError:
        return DemonstrationError(self.guide_error_mm, self.pixel_noise_px)


@dataclass(frozen=True, eq=False)
class TrueWorld:
    """One realised world: its truth (``layout``: the true camera, arm and gripper) and the
    demonstrations the operator made in it.

    ``unknowns`` is the θ it was drawn from; ``calibrated`` the cell a user would calibrate from
    the demonstrations (pinhole camera, nominal arm), as the oracle of chapter 8 does.
    ``demonstration_block_yaw`` (n,) rad: the yaws (base frame) of the blocks the demonstrations
    were made at, None when they were all at the stored capture table's relative yaw
    (:func:`realize_world`'s ``block_yaw_deg`` 0)."""

    unknowns: CellUnknowns
    layout: Layout
    demonstrations: SampleSet
    demonstration_block_yaw: NDArray[np.float64] | None = None

    @property
    def calibrated(self) -> Layout:
        return Layout.from_demonstrations(self.demonstrations, self.layout.setup)


def _pixel_sigma(unknowns: CellUnknowns, camera: Camera, tops: NDArray[np.float64]) -> float:
    """The per-axis pixel error of a demonstration θ implies: the guiding error seen at the
    table's image scale (px per mm at the blocks' depth) and the pixel noise, in quadrature."""
    depth = float(np.mean(camera.to_camera(tops)[:, 2]))
    px_per_mm = camera.focal_px / depth * 1e-3
    return math.hypot(unknowns.guide_error_mm * px_per_mm, unknowns.pixel_noise_px)


def _block_tops(joints, tcp_offset: float, dh, top_z: float) -> NDArray[np.float64]:
    """(n, 3) m: the top centres of blocks resting below the tool points of ``joints``."""
    T = ur3_fk(joints, dh)
    tcp = T[..., :3, 3] + tcp_offset * T[..., :3, 2]
    return np.c_[tcp[:, :2], np.full(len(tcp), top_z)]


def _calibration(camera: Camera, tops, pixels, top_z: float) -> CameraFit:
    residuals_px = camera.project(tops) - pixels
    on_plane = camera.backproject(pixels, top_z)
    return CameraFit(
        camera,
        tops,
        np.asarray(pixels, float),
        residuals_px,
        np.linalg.norm(on_plane[:, :2] - tops[:, :2], axis=1) * 1000,
        float(top_z),
    )


def _reference_joints(table1: SampleSet, setup: CellSetup):
    ref = np.flatnonzero(table1.sample == setup.reference_demonstration)
    return table1.joints[ref[0]].copy() if ref.size else None


@functools.lru_cache(maxsize=16)
def _nominal_camera_cached(setup: CellSetup, pixels: bytes, joints: bytes) -> Camera:
    px = np.frombuffer(pixels).reshape(-1, 2)
    demos = SampleSet(
        sample=np.arange(1, len(px) + 1), pixels=px, joints=np.frombuffer(joints).reshape(-1, 6)
    )
    return Layout.from_demonstrations(demos, setup).camera


def _nominal_camera(setup: CellSetup, table1: SampleSet) -> Camera:
    """The pinhole calibration of the nominal cell (the start of every world's pose fit), cached
    per cell and demonstrations: an inference draws thousands of worlds from the same ones."""
    pixels = np.ascontiguousarray(table1.pixels, dtype=float).tobytes()
    joints = np.ascontiguousarray(table1.joints, dtype=float).tobytes()
    return _nominal_camera_cached(replace(setup, capture_scale=1.0), pixels, joints)


def realize_world(
    unknowns: CellUnknowns,
    rng: np.random.Generator,
    *,
    setup: CellSetup | None = None,
    table1: SampleSet | None = None,
    block_yaw_deg: float = 0.0,
) -> TrueWorld:
    """Draw one world from θ = ``unknowns`` and make the demonstrations in it.

    Order of the draws from ``rng``: the arm's DH errors, the camera's pose, the demonstrations
    (:func:`~gmm_grasp.sim.operator.demonstrate` at Table 1's pixels, keeping Table 1's tool
    orientations; the blocks' yaws last within them).

    Parameters
    ----------
    unknowns : CellUnknowns
        θ.
    rng : numpy Generator
    setup : CellSetup, optional
        The cell's stated assumptions (lens, sensor, block, acceptance radius); its
        ``capture_scale`` is replaced by θ's.
    table1 : SampleSet, optional
        The demonstrations the world must agree with (default the paper's Table 1).
    block_yaw_deg : float >= 0
        σ of the yaw of each block the operator demonstrates at, degrees
        (:attr:`DemonstrationError.block_yaw_deg`: the guiding error is conditioned on closing at
        it; drawn after everything else, so 0, the default, leaves the world as before, bit for
        bit). Not part of θ: the paper says nothing about it, but nothing lines a hand-placed
        cube up either.
    """
    error = replace(unknowns.demonstration_error, block_yaw_deg=block_yaw_deg)  # validated here
    table1 = load_table1() if table1 is None else table1
    setup = (CellSetup() if setup is None else setup).replace_parameters(capture_scale=unknowns.capture_scale)
    dh = perturbed_dh(rng, unknowns.arm_error, unknowns.arm_error) if unknowns.arm_error > 0 else UR3_DH
    # the gripper length and the block tops through the true arm (Layout.from_demonstrations' rule)
    tcp_offset = float(flange_position(table1.joints, dh)[:, 2].mean() - setup.block_centre_z)
    tops = _block_tops(table1.joints, tcp_offset, dh, setup.block_top_z)
    # the true lens, its pose refitted from the nominal cell's pinhole calibration
    nominal = _nominal_camera(setup, table1)
    lens = replace(nominal, distortion=(unknowns.radial_k1, 0.0, 0.0, 0.0, 0.0))
    fit = refine_pose(lens, tops, table1.pixels)
    camera = fit.draw(_pixel_sigma(unknowns, fit.camera, tops), rng)
    layout = Layout(
        tcp_offset=tcp_offset,
        calibration=_calibration(camera, tops, table1.pixels, setup.block_top_z),
        setup=setup,
        reference_joints=_reference_joints(table1, setup),
        dh=dh,
    )
    demos = record_demonstrations(table1.pixels, layout, error, rng, start=table1)
    return TrueWorld(unknowns, layout, demos.samples, demos.block_yaw)


def table1_rms_px(world: TrueWorld) -> float:
    """Table 1 as the world would have recorded it, summarised: the reprojection RMS (px) a
    pinhole calibration with the nominal arm leaves on the world's demonstrations — the statistic
    that is 0.73 px on the paper's Table 1 (chapter 1). The calibration of
    :meth:`Layout.from_demonstrations`, refined from the true camera's pose: the same least-squares
    pose wherever the RMS is below ~4 px (to 1e-9 px). In noisier worlds the pinhole fit has several
    local minima, and :meth:`Camera.fit`'s homography start ends in another one for about one
    prior world in eight (up to 1.4 px apart, tests/sim/test_true_world.py); this one is the
    minimum nearest the true pose. Only worlds far from the paper's 0.73 px are affected."""
    demos, setup = world.demonstrations, world.layout.setup
    tcp_offset = float(flange_position(demos.joints)[:, 2].mean() - setup.block_centre_z)
    tops = _block_tops(demos.joints, tcp_offset, UR3_DH, setup.block_top_z)
    pinhole = replace(world.layout.camera, distortion=(0.0, 0.0, 0.0, 0.0, 0.0))
    return refine_pose(pinhole, tops, demos.pixels).rms_px


def table2_deviation_mm(world: TrueWorld, table2: SampleSet, rng: np.random.Generator) -> NDArray[np.float64]:
    """Table 2's Δd (n,) mm as the world measures it: the tool sent to the paper's commanded
    joints, its top seen by the true camera with the pixel noise, both it and the target pixel
    read on the block-top plane (eq. 22; the paper observed the tool's pixel, section 3.1)."""
    L = world.layout
    tool = L.tcp_position(table2.joints) + np.array([0.0, 0.0, L.block.edge / 2])
    seen = L.camera.project(tool)
    if world.unknowns.pixel_noise_px > 0:
        seen = seen + rng.normal(0.0, world.unknowns.pixel_noise_px, seen.shape)
    reached = L.camera.backproject(seen, L.block_top_z)
    target = L.camera.backproject(table2.pixels, L.block_top_z)
    return np.linalg.norm(reached[:, :2] - target[:, :2], axis=1) * 1000
