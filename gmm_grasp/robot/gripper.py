"""The motor-driven three-finger gripper with one degree of freedom (the paper's section 4.1).

Its geometry is defined here once, for the physical world (:mod:`gmm_grasp.sim.world`, which
loads ``urdf/three_finger_gripper.urdf``) and for the fast executor
(:mod:`gmm_grasp.sim.executor`, which decides trials from this geometry); the test-suite checks
that the URDF carries these numbers.

Three prismatic fingers sit at 0°/120°/240° about the tool axis; finger 0 points along the
flange's x axis (tool0). The tool centre point (TCP) is at the pads' mid-height, ``TCP`` metres
from the flange when the palm is mounted directly on it; :func:`compose_robot_urdf` inserts a
spacer for another flange-to-TCP length. All lengths in metres.

The gripper as a physical family
--------------------------------
The geometry that decides the gripper's tolerance is a :class:`GripperSpec`: the pads' open and
closed radius, their width and height. :data:`DEFAULT_GRIPPER` is the gripper above, whose URDF
is the static file ``urdf/three_finger_gripper.urdf`` read verbatim (:func:`gripper_urdf`); any
other spec gets that file with its numbers rewritten (fingers' travel, bar and pad positions,
boxes, inertia). :data:`GRIPPER_FAMILY` names three members, each with its capture-radius table
measured physically (``gmm_grasp/sim/measured/capture_radius[_<member>].json``, and at block
yaws 15-75° ``capture_radius[_<member>]_yaw<d>.json``, which the kinematic executor interpolates):

* ``"narrow"``: 44 mm open span (pads at 22 mm). Centred, a 30 mm block leaves 7 mm between
  each pad and the face it points at squarely; but with the block's yaw relative to the fingers
  (8°) the three fingers meet it 8°, 22° and 38° off a face normal, and the last meets a side
  15 / cos 38° = 19.1 mm out: 3 mm of room. A gripper sized for the part - measured, its capture
  radius is 1.5-9 mm in most directions (median 4.2 mm, below the 10 mm acceptance radius).
* ``"default"``: 64 mm (pads at 32 mm), 2.13 x the block's edge: the gripper of the book.
* ``"wide"``: 80 mm (pads at 40 mm), 2.67 x the edge: a general-purpose opening; the fingers
  land on the block's top later and sweep it in from farther off, so its capture radius grows
  (measured 19.6-34.6 mm, median 25.7, against the default's 11.5-32.1, median 18.1).

All three share the closed radius (6 mm: closing on nothing shows as full travel), the pads
(14 x 16 mm) and the motor; only the opening differs, so the height tolerance measured for the
default (``measured/height_tolerance.json``: fingertips vs table, pads vs the block's top)
applies to each - it depends on the pad height and the block, not on the radius.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, fields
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
    "PAD_THICKNESS",
    "BAR_THICKNESS",
    "DEFAULT_GRIPPER",
    "GRIPPER_FAMILY",
    "GripperSpec",
    "compose_robot_urdf",
    "gripper_spec",
    "gripper_urdf",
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
#: Radial thickness of a fingertip pad and of a finger bar (m); not family parameters.
PAD_THICKNESS = 0.003
BAR_THICKNESS = 0.008
#: A finger link's mass (kg) and its joint's height below the flange (m, the palm's lower face).
_FINGER_MASS = 0.04
_FINGER_JOINT_Z = 0.075


@dataclass(frozen=True)
class GripperSpec:
    """The geometry that decides a three-finger gripper's tolerance, in metres.

    ``open_radius`` / ``closed_radius``: radius of the pads' inner faces with the fingers open /
    closed (the span is twice it); ``pad_width`` (tangential) and ``pad_height`` (along the tool
    axis, centred on the TCP). The default is the book's gripper, bit for bit
    (:data:`DEFAULT_GRIPPER`; module docstring: the family).
    """

    open_radius: float = FINGER_OPEN_RADIUS
    closed_radius: float = FINGER_CLOSED_RADIUS
    pad_width: float = PAD_WIDTH
    pad_height: float = PAD_HEIGHT

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"GripperSpec.{f.name} must be a finite number > 0 (m), got {v!r}")
        if not self.closed_radius < self.open_radius:
            raise ValueError(
                f"GripperSpec: closed_radius {self.closed_radius} must be below open_radius {self.open_radius}"
            )
        if self.pad_height / 2 > GRIPPER_NOMINAL_TCP - _FINGER_JOINT_Z:
            raise ValueError(f"GripperSpec.pad_height {self.pad_height} m reaches above the palm")

    @property
    def stroke(self) -> float:
        """Each finger's travel from open to closed (m)."""
        return self.open_radius - self.closed_radius

    @property
    def outer_radius(self) -> float:
        """Radius of the fingers' outer faces when open (pad + bar outside the pad face), m."""
        return self.open_radius + (PAD_THICKNESS + BAR_THICKNESS)

    @property
    def open_span_mm(self) -> float:
        """The open span (twice the open radius), mm."""
        return 2000.0 * self.open_radius


#: The book's gripper: the module constants above and the static URDF.
DEFAULT_GRIPPER = GripperSpec()
#: The named family (module docstring): member name -> its geometry. The names are
#: :data:`gmm_grasp.cell.GRIPPER_MEMBERS`.
GRIPPER_FAMILY: dict[str, GripperSpec] = {
    "narrow": GripperSpec(open_radius=0.022),
    "default": DEFAULT_GRIPPER,
    "wide": GripperSpec(open_radius=0.040),
}


def gripper_spec(gripper: str | GripperSpec | None = None) -> GripperSpec:
    """The :class:`GripperSpec` of a family member's name (None: the default); a spec is
    returned as is. An unknown name raises ``ValueError`` listing the family."""
    if gripper is None:
        return DEFAULT_GRIPPER
    if isinstance(gripper, GripperSpec):
        return gripper
    try:
        return GRIPPER_FAMILY[gripper]
    except (KeyError, TypeError):
        raise ValueError(f"unknown gripper {gripper!r}; the family: {', '.join(GRIPPER_FAMILY)}") from None


def _num(x: float) -> str:
    """A length as the URDF writes it (shortest round-trip decimal, at most 9 decimals)."""
    return repr(round(float(x), 9))


def _generated_urdf(spec: GripperSpec) -> str:
    """The static URDF with ``spec``'s numbers written in (ElementTree edit). For the default spec
    the result carries the same numbers as the file (the test-suite checks it)."""
    root = ET.parse(GRIPPER_URDF).getroot()
    bar_len = GRIPPER_NOMINAL_TCP - _FINGER_JOINT_Z + spec.pad_height / 2
    bar_x = spec.open_radius + PAD_THICKNESS + BAR_THICKNESS / 2
    pad_x = spec.open_radius + PAD_THICKNESS / 2
    pad_z = GRIPPER_NOMINAL_TCP - _FINGER_JOINT_Z
    bar_xyz = f"{_num(bar_x)} 0 {_num(bar_len / 2)}"
    pad_xyz = f"{_num(pad_x)} 0 {_num(pad_z)}"
    for name in FINGER_JOINT_NAMES:
        joint = root.find(f"joint[@name='{name}']")
        joint.find("limit").set("upper", _num(spec.stroke))
        link = root.find(f"link[@name='{joint.find('child').get('link')}']")
        if spec.pad_width != PAD_WIDTH or spec.pad_height != PAD_HEIGHT:
            m, w = _FINGER_MASS, spec.pad_width
            ixx = m / 12 * (w**2 + bar_len**2)
            iyy = m / 12 * (BAR_THICKNESS**2 + bar_len**2)
            izz = m / 12 * (BAR_THICKNESS**2 + w**2)
            link.find("inertial/inertia").attrib.update(ixx=f"{ixx:.3g}", iyy=f"{iyy:.3g}", izz=f"{izz:.3g}")
        link.find("inertial/origin").set("xyz", bar_xyz)
        for kind in ("visual", "collision"):
            bar, pad = link.findall(kind)
            bar.find("origin").set("xyz", bar_xyz)
            bar.find("geometry/box").set(
                "size", f"{_num(BAR_THICKNESS)} {_num(spec.pad_width)} {_num(bar_len)}"
            )
            pad.find("origin").set("xyz", pad_xyz)
            pad.find("geometry/box").set(
                "size", f"{_num(PAD_THICKNESS)} {_num(spec.pad_width)} {_num(spec.pad_height)}"
            )
    note = ET.Comment(
        f" generated by gmm_grasp.robot.gripper.gripper_urdf from {spec!r} (open span "
        f"{spec.open_span_mm:g} mm, finger travel 0-{_num(spec.stroke)} m); otherwise "
        "three_finger_gripper.urdf "
    )
    note.tail = "\n  "
    root.insert(0, note)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


@functools.cache
def gripper_urdf(gripper: str | GripperSpec | None = None) -> str:
    """URDF text of the gripper ``gripper`` (a spec or a family member's name; default: the book's
    gripper, whose text is ``urdf/three_finger_gripper.urdf`` verbatim). Another spec gets the
    static file with its numbers rewritten: the fingers' travel (joint limit = stroke), the pads
    at the open radius, the bars behind them down to the pads' lower edge, box sizes, and the
    finger links' inertia if the pads change size."""
    spec = gripper_spec(gripper)
    if spec == DEFAULT_GRIPPER:
        return GRIPPER_URDF.read_text(encoding="utf-8")
    return _generated_urdf(spec)


def compose_robot_urdf(
    tcp_offset: float = GRIPPER_NOMINAL_TCP, gripper: str | GripperSpec | None = None
) -> str:
    """URDF text of the UR3 with the three-finger gripper fixed to ``tool0``, package URIs resolved.

    A spacer (fixed joint ``tool0-gripper_palm``) of ``tcp_offset - GRIPPER_NOMINAL_TCP`` metres
    along the tool axis puts the TCP at ``tcp_offset`` from the flange. ``gripper``: a
    :class:`GripperSpec` or a family member's name (default: the book's gripper, the static file).
    """
    arm = ET.fromstring(ra.resolve_package_uris(ra.ur3_urdf_path().read_text(encoding="utf-8")))
    spec = gripper_spec(gripper)
    grip = ET.parse(GRIPPER_URDF).getroot() if spec == DEFAULT_GRIPPER else ET.fromstring(gripper_urdf(spec))
    for child in list(grip):
        arm.append(child)
    mount = ET.SubElement(arm, "joint", name="tool0-gripper_palm", type="fixed")
    ET.SubElement(mount, "parent", link=ra.FLANGE_LINK)
    ET.SubElement(mount, "child", link="gripper_palm")
    ET.SubElement(mount, "origin", xyz=f"0 0 {tcp_offset - GRIPPER_NOMINAL_TCP:.9f}", rpy="0 0 0")
    return ET.tostring(arm, encoding="unicode")
