"""The physical layout of the simulated work cell, derived from a :class:`CellSetup` and Table 1.

All positions are in the UR controller's base frame (metres, z up), which is also the pybullet
world frame of :class:`gmm_grasp.sim.world.GraspWorld`.

Choices, and why (the paper states none of these numbers; the assumptions themselves live in
:class:`gmm_grasp.cell.CellSetup`):

* **The robot stands on the table** (``table_top_z = 0``): the paper's UR3 is "on the
  experimental platform" next to the block, so base and block share one surface.
* **The grasp point** (tool centre point, TCP) is the block's centre, half an edge above the
  table, directly below the flange when the tool points down — as in every demonstration, whose
  tool axis is within 0.3° of vertical.
* **The gripper length** (flange to TCP) therefore follows from Table 1: the demonstrations put
  the flange at a mean height of ~188 mm, so ``tcp_offset = mean flange z − edge/2``
  (~173 mm). The demonstrated joint angles then put the fingers around a block resting on the
  table.
* **The camera** sees the block's *top* centre; it is calibrated
  (:func:`gmm_grasp.perception.calibration.fit_camera`) so that the top centre of a block resting
  directly below each demonstration's TCP projects to that demonstration's pixel.
* **The arm** is the nominal UR3 (:data:`~gmm_grasp.robot.kinematics.UR3_DH`) unless a layout is
  built for another one (``dh``: the *true* arm of the simulated cell, e.g. one drawn by
  :func:`~gmm_grasp.robot.kinematics.perturbed_dh`, an uncalibrated arm's absolute accuracy). The
  demonstrations' joints are that arm's joints, so gripper length and camera are derived with
  its forward kinematics, and every TCP of the cell is that arm's. Both executors simulate it:
  the kinematic one from that arm's forward kinematics, the pybullet world by driving its URDF,
  which is the nominal arm, to the joints at which the URDF's flange (and so the gripper) stands
  where that arm's would (:func:`~gmm_grasp.robot.ik.nominal_equivalent_joints`; only the links
  between base and flange then differ slightly from the true arm's).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.cell import BlockSpec, CellSetup
from gmm_grasp.data import SampleSet, load_table1
from gmm_grasp.perception.calibration import CameraFit, fit_camera
from gmm_grasp.perception.camera import Camera
from gmm_grasp.robot.kinematics import UR3_DH, DHParameters, flange_position, ur3_fk

__all__ = ["Layout"]


@dataclass(frozen=True, eq=False)
class Layout:
    """Where things are. Build with :meth:`from_demonstrations` to derive it from Table 1.

    Attributes
    ----------
    tcp_offset : float
        Flange -> TCP along the tool axis (the gripper length), m.
    calibration : CameraFit
        The overhead camera's calibration to the demonstrations (its residuals included);
        ``camera`` is ``calibration.camera``.
    setup : CellSetup
        The assumptions the layout was derived from (block, table, lens, acceptance radius).
    reference_joints : (6,) rad
        The joint angles of ``setup.reference_demonstration``.
    dh : DHParameters
        The kinematic parameters of the cell's *true* arm (default the nominal
        :data:`~gmm_grasp.robot.kinematics.UR3_DH`): where its joints put the TCP.
    """

    tcp_offset: float
    calibration: CameraFit
    setup: CellSetup = field(default_factory=CellSetup)
    reference_joints: NDArray[np.float64] | None = None
    dh: DHParameters = UR3_DH

    @property
    def camera(self) -> Camera:
        """The overhead camera, calibrated to the demonstrations."""
        return self.calibration.camera

    @property
    def block(self) -> BlockSpec:
        return self.setup.block

    @property
    def table_top_z(self) -> float:
        return self.setup.table_top_z

    @property
    def block_centre_z(self) -> float:
        return self.setup.block_centre_z

    @property
    def block_top_z(self) -> float:
        return self.setup.block_top_z

    @classmethod
    def from_demonstrations(
        cls, demos: SampleSet | None = None, setup: CellSetup | None = None, dh: DHParameters = UR3_DH
    ) -> Layout:
        """Derive gripper length and camera from the demonstrations (default: Table 1).

        The camera is fitted (constrained model of :meth:`Camera.fit`, focal length
        ``setup.focal_px``) to the block-top points directly below each demonstration's TCP,
        at height ``table_top_z + edge``. ``dh`` is the arm whose joints the demonstrations
        recorded (default the nominal UR3): flange and TCP positions are its forward kinematics,
        and the layout's :attr:`dh`.
        """
        demos = load_table1() if demos is None else demos
        setup = CellSetup() if setup is None else setup
        flange = flange_position(demos.joints, dh)
        tcp_offset = float(flange[:, 2].mean() - setup.block_centre_z)
        # the block sits directly below the tool point (TCP), which the 0.2-0.3 deg tool tilt
        # moves ~0.7 mm from the flange's vertical
        tcp = _tcp_position(demos.joints, tcp_offset, dh)
        tops = np.c_[tcp[:, :2], np.full(len(tcp), setup.block_top_z)]
        calibration = fit_camera(demos, focal_px=setup.focal_px, points=tops, image_size=setup.sensor_size_px)
        ref = np.flatnonzero(demos.sample == setup.reference_demonstration)
        reference = demos.joints[ref[0]].copy() if ref.size else None
        return cls(
            tcp_offset=tcp_offset, calibration=calibration, setup=setup, reference_joints=reference, dh=dh
        )

    def tcp_position(self, joints: ArrayLike) -> NDArray[np.float64]:
        """TCP position (..., 3) m for joint vectors (..., 6) rad of the cell's arm :attr:`dh`:
        flange + tcp_offset along the tool axis."""
        return _tcp_position(joints, self.tcp_offset, self.dh)

    def joints_or_reference(self, joints: ArrayLike | None) -> NDArray[np.float64]:
        """``joints`` as an array, or the reference demonstration's joints when None."""
        if joints is not None:
            return np.asarray(joints, dtype=float)
        if self.reference_joints is None:
            raise ValueError(
                f"this layout has no reference demonstration {self.setup.reference_demonstration} "
                "(not in the demonstrations it was built from); pass joints explicitly"
            )
        return self.reference_joints


def _tcp_position(joints: ArrayLike, tcp_offset: float, dh: DHParameters) -> NDArray[np.float64]:
    T = ur3_fk(joints, dh)
    return T[..., :3, 3] + tcp_offset * T[..., :3, 2]
