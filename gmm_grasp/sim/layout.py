"""The physical layout of the simulated work cell, derived from the paper's Table 1.

All positions are in the UR controller's base frame (metres, z up), which is also the pybullet
world frame of :class:`gmm_grasp.sim.world.GraspWorld`.

Choices, and why (the paper states none of these numbers):

* **The robot stands on the table** (``table_top_z = 0``): the paper's UR3 is "on the
  experimental platform" next to the block, so base and block share one surface.
* **The block** is a 30 mm cube: "a small cube" that a small single-actuator three-finger gripper
  can enclose; 30 g (ABS/wood, ~1 g/cm³); friction 0.8 against rubber-tipped fingers.
* **The grasp point** (tool centre point, TCP) is the block's centre, half an edge above the
  table, directly below the flange when the tool points down — as in every demonstration, whose
  tool axis is within 0.3° of vertical.
* **The gripper length** (flange to TCP) therefore follows from Table 1: the demonstrations put
  the flange at a mean height of ~188 mm, so ``tcp_offset = mean flange z − edge/2``
  (~173 mm). The demonstrated joint angles then put the fingers around a block resting on the
  table, which is the condition the issue asks for.
* **The camera** sees the block's *top* centre; it is calibrated so that the top centre of a block
  resting directly below each demonstration's TCP projects to that demonstration's pixel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gmm_grasp.camera import DEFAULT_FOCAL_PX, Camera
from gmm_grasp.data import SampleSet, load_table1
from gmm_grasp.kinematics import flange_position


@dataclass(frozen=True)
class BlockSpec:
    """The cube to be grasped: edge (m), mass (kg), Coulomb friction coefficient, RGB colour."""

    edge: float = 0.030
    mass: float = 0.030
    friction: float = 0.8
    color: tuple[float, float, float] = (0.85, 0.12, 0.10)  # red: easy to segment on a grey table


@dataclass(frozen=True)
class Layout:
    """Where things are. Build with :meth:`from_demonstrations` to derive it from Table 1."""

    block: BlockSpec = field(default_factory=BlockSpec)
    table_top_z: float = 0.0
    tcp_offset: float = 0.173  # flange -> TCP along the tool axis, m
    camera: Camera | None = None

    @property
    def block_centre_z(self) -> float:
        return self.table_top_z + self.block.edge / 2

    @property
    def block_top_z(self) -> float:
        return self.table_top_z + self.block.edge

    @classmethod
    def from_demonstrations(cls, demos: SampleSet | None = None, *, block: BlockSpec | None = None,
                            table_top_z: float = 0.0, focal_px: float = DEFAULT_FOCAL_PX) -> "Layout":
        """Derive gripper length and camera from the demonstrations (default: Table 1).

        The camera is fitted (constrained model of :meth:`Camera.fit`) to the block-top points
        directly below each demonstration's TCP, at height ``table_top_z + edge``.
        """
        demos = load_table1() if demos is None else demos
        block = BlockSpec() if block is None else block
        flange = flange_position(demos.joints)
        tcp_offset = float(flange[:, 2].mean() - (table_top_z + block.edge / 2))
        layout = cls(block=block, table_top_z=table_top_z, tcp_offset=tcp_offset)
        # the block sits directly below the tool point (TCP), which the 0.2-0.3 deg tool tilt
        # moves ~0.7 mm from the flange's vertical
        tcp = layout.tcp_position(demos.joints)
        tops = np.c_[tcp[:, :2], np.full(len(tcp), layout.block_top_z)]
        camera = Camera.fit(tops, demos.pixels, focal_px=focal_px)
        return cls(block=block, table_top_z=table_top_z, tcp_offset=tcp_offset, camera=camera)

    def tcp_position(self, joints) -> np.ndarray:
        """TCP position (..., 3) for joint vectors (..., 6): flange + tcp_offset along the tool axis."""
        from gmm_grasp.kinematics import ur3_fk

        T = ur3_fk(joints)
        return T[..., :3, 3] + self.tcp_offset * T[..., :3, 2]
