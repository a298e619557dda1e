"""The motor-driven three-finger gripper with one degree of freedom (the paper's section 4.1).

Its geometry is defined here once, for the physical world (:mod:`gmm_grasp.sim.world`, which
loads ``urdf/three_finger_gripper.urdf``) and for the fast executor
(:mod:`gmm_grasp.sim.executor`, which decides trials from this geometry); the test-suite checks
that the URDF carries these numbers.

Three prismatic fingers sit at 0°/120°/240° about the tool axis; finger 0 points along the
flange's x axis (tool0). The tool centre point (TCP) is at the pads' mid-height, ``TCP`` metres
from the flange when the palm is mounted directly on it; :func:`compose_robot_urdf` inserts a
spacer for another flange-to-TCP length. All lengths in metres.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from gmm_grasp.robot import assets as ra

__all__ = [
    "GRIPPER_URDF",
    "GRIPPER_NOMINAL_TCP",
    "FINGER_JOINT_NAMES",
    "FINGER_OPEN_RADIUS",
    "FINGER_CLOSED_RADIUS",
    "FINGER_STROKE",
    "FINGER_OUTER_RADIUS",
    "PAD_HEIGHT",
    "PAD_WIDTH",
    "GRIPPER_FORCE",
    "GRIPPER_SPEED",
    "compose_robot_urdf",
]

GRIPPER_URDF = Path(__file__).parent / "urdf" / "three_finger_gripper.urdf"
FINGER_JOINT_NAMES = ("finger_0_joint", "finger_1_joint", "finger_2_joint")
#: Flange -> TCP (pad mid-height) in the gripper URDF, m.
GRIPPER_NOMINAL_TCP = 0.173
#: Radius of the pads' inner faces when open / closed (m): spans 64 mm / 12 mm. Open, the span
#: is 2.13 x a 30 mm block's edge; closed, it is less than the edge, so closing on nothing shows
#: as full travel.
FINGER_OPEN_RADIUS = 0.032
FINGER_CLOSED_RADIUS = 0.006
FINGER_STROKE = FINGER_OPEN_RADIUS - FINGER_CLOSED_RADIUS
#: Radius of the fingers' outer faces when open (pad 3 mm + bar 8 mm outside the pad face), m.
FINGER_OUTER_RADIUS = FINGER_OPEN_RADIUS + 0.011
#: Fingertip pad height and width (m); the TCP is at the pads' mid-height.
PAD_HEIGHT = 0.016
PAD_WIDTH = 0.014
#: The single motor's force limit (N, shared by the three coupled fingers) and closing speed (m/s).
#: 5 N is a gentle grip for the 30 g block, which ~0.2 N per pad already holds (weight / 2 /
#: pad-on-block friction 0.8): 20 times that, and a squeeze the simulator's iterative solver
#: resolves in 30 iterations (the former 45 N took 200; :mod:`gmm_grasp.sim.world`, *Physics*).
GRIPPER_FORCE = 5.0
GRIPPER_SPEED = 0.1


def compose_robot_urdf(tcp_offset: float = GRIPPER_NOMINAL_TCP) -> str:
    """URDF text of the UR3 with the three-finger gripper fixed to ``tool0``, package URIs resolved.

    A spacer (fixed joint ``tool0-gripper_palm``) of ``tcp_offset - GRIPPER_NOMINAL_TCP`` metres
    along the tool axis puts the TCP at ``tcp_offset`` from the flange.
    """
    arm = ET.fromstring(ra.resolve_package_uris(ra.ur3_urdf_path().read_text(encoding="utf-8")))
    grip = ET.parse(GRIPPER_URDF).getroot()
    for child in list(grip):
        arm.append(child)
    mount = ET.SubElement(arm, "joint", name="tool0-gripper_palm", type="fixed")
    ET.SubElement(mount, "parent", link=ra.FLANGE_LINK)
    ET.SubElement(mount, "child", link="gripper_palm")
    ET.SubElement(mount, "origin", xyz=f"0 0 {tcp_offset - GRIPPER_NOMINAL_TCP:.9f}", rpy="0 0 0")
    return ET.tostring(arm, encoding="unicode")
