"""The UR3 model from example-robot-data, loaded into pybullet, and its frames.

Where the files are
-------------------
The PyPI package ``example-robot-data`` has no importable module; it installs data files
under ``<site-packages>/cmeel.prefix/share/example-robot-data``. The UR3 is ROS-Industrial's
``robots/ur_description/urdf/ur3_robot.urdf``, whose meshes are referenced as
``package://example-robot-data/robots/...``, i.e. relative to ``cmeel.prefix/share``.

How ``package://`` is resolved (measured with pybullet 3.2.7)
------------------------------------------------------------
* ``pybullet.setAdditionalSearchPath(<share>)`` does **not** help: a copy of the URDF outside
  the data tree fails with "cannot find 'example-robot-data/...' in any directory in urdf
  path".
* Loading the file in place happens to work, because pybullet strips ``package://`` and
  retries the remainder from up to a few parent directories of the URDF - a heuristic tied
  to the install layout, useless for a URDF written elsewhere (e.g. arm plus gripper).
* :func:`load_ur3` therefore rewrites every ``package://`` URI to an absolute path (checking
  that each file exists) in a temporary copy, loads that, and then checks that every link
  that should carry a mesh really has one, raising :class:`RobotAssetsError` otherwise.

Frames (all lengths in metres, quaternions ``(x, y, z, w)`` as in pybullet)
-----------------------------------------------------------------------------
* **body frame**: the pybullet body's root. The URDF's root link is ``world``, joined to
  ``base_link`` by an identity fixed joint, so the body frame *is* ``base_link``;
  ``load_ur3(base_position, base_orientation)`` places it in the pybullet world.
* **UR base frame**: the UR controller's "Base" frame, the frame of
  :func:`gmm_grasp.robot.kinematics.ur3_fk`. In the URDF it is the link ``base``, attached to
  ``base_link`` by ``base_link-base_fixed_joint`` with rpy (0, 0, -pi): the same origin,
  rotated 180 deg about z. :data:`UR_BASE_IN_BODY` is that fixed transform.
* **flange**: link ``tool0`` (ROS-Industrial's name for the UR tool flange), the frame
  returned by ``ur3_fk``.

Everything the rest of the project computes is in the UR base frame; convert at the
simulation boundary, once, with :func:`world_from_ur_base` / :func:`link_pose_in_ur_base`.
"""

from __future__ import annotations

import re
import sys
import sysconfig
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "RobotAssetsError",
    "pybullet_module",
    "DATA_SUBDIR",
    "UR3_URDF_RELPATH",
    "ARM_JOINT_NAMES",
    "UR_BASE_LINK",
    "FLANGE_LINK",
    "BODY_LINK",
    "UR_BASE_IN_BODY",
    "example_robot_data_dir",
    "ur3_urdf_path",
    "resolve_package_uris",
    "load_ur3",
    "check_meshes_loaded",
    "link_index",
    "arm_joint_indices",
    "set_arm_joints",
    "get_arm_joints",
    "pose_matrix",
    "matrix_to_pose",
    "body_pose",
    "world_from_ur_base",
    "link_pose_in_ur_base",
]

DATA_SUBDIR = Path("cmeel.prefix", "share", "example-robot-data")
"""Where example-robot-data puts its files, relative to a site-packages directory."""

UR3_URDF_RELPATH = Path("robots", "ur_description", "urdf", "ur3_robot.urdf")
"""The UR3 URDF, relative to :func:`example_robot_data_dir`."""

ARM_JOINT_NAMES: tuple[str, ...] = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
"""URDF names of the six revolute joints, in controller order (base, shoulder, elbow,
wrist 1, wrist 2, wrist 3 - the column order of the paper's Table 1)."""

UR_BASE_LINK = "base"
"""URDF link that is the UR controller's base frame."""

FLANGE_LINK = "tool0"
"""URDF link that is the UR tool flange (the frame of ``kinematics.ur3_fk``)."""

BODY_LINK = "base_link"
"""URDF link that coincides with the pybullet body frame."""

UR_BASE_IN_BODY: NDArray[np.float64] = np.diag([-1.0, -1.0, 1.0, 1.0])
"""Pose (4, 4) of the UR base frame in the pybullet body frame: a rotation of 180 deg about
z, no translation (URDF joint ``base_link-base_fixed_joint``, rpy 0 0 -pi). Written exactly
rather than from cos(pi) so that conversions add no 1e-16 noise. It is its own inverse."""
UR_BASE_IN_BODY.flags.writeable = False

# Links of ur3_robot.urdf that carry a visual and a collision mesh.
_MESH_LINKS = (
    "base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
)

_PACKAGE_URI = re.compile(r"package://([^\"'<>\s]+)")


class RobotAssetsError(FileNotFoundError):
    """The robot's data files are missing or were not loaded correctly."""


def pybullet_module() -> Any:
    """The ``pybullet`` module, imported on first use.

    Imported lazily, here for the whole package: finding the files (for meshcat, for the book)
    should not need a physics engine, and importing pybullet prints a banner.
    """
    import pybullet

    return pybullet


# --------------------------------------------------------------------------- files


def _candidate_dirs() -> list[Path]:
    roots: list[str] = [p for p in sys.path if p]
    paths = sysconfig.get_paths()
    roots += [paths[k] for k in ("purelib", "platlib") if k in paths]
    seen: set[Path] = set()
    out: list[Path] = []
    for root in roots:
        cand = Path(root) / DATA_SUBDIR
        if cand not in seen:
            seen.add(cand)
            out.append(cand)
    return out


def example_robot_data_dir() -> Path:
    """The ``example-robot-data`` data directory (contains ``robots/``).

    Searched as ``<entry>/cmeel.prefix/share/example-robot-data`` for every entry of
    ``sys.path`` (in order) and then the ``sysconfig`` purelib/platlib directories.

    Raises
    ------
    RobotAssetsError
        (a FileNotFoundError) naming every place looked, if none exists.
    """
    candidates = _candidate_dirs()
    for cand in candidates:
        if (cand / "robots").is_dir():
            return cand
    looked = "\n  ".join(str(c) for c in candidates) or "(no search paths)"
    raise RobotAssetsError(
        "example-robot-data not found: no directory "
        f"'{DATA_SUBDIR.as_posix()}/robots' under sys.path or sysconfig paths. "
        f"Looked in:\n  {looked}\n"
        "Install the project environment (make test bootstraps .venv), which includes the "
        "PyPI package example-robot-data."
    )


def ur3_urdf_path() -> Path:
    """Absolute path of ROS-Industrial's ``ur3_robot.urdf`` inside example-robot-data."""
    path = example_robot_data_dir() / UR3_URDF_RELPATH
    if not path.is_file():
        raise RobotAssetsError(f"example-robot-data is installed but has no UR3 URDF at {path}")
    return path


def resolve_package_uris(urdf_text: str, share_dir: Path | None = None) -> str:
    """Replace every ``package://<rest>`` in a URDF by the absolute path ``share_dir/<rest>``.

    ``share_dir`` defaults to the parent of :func:`example_robot_data_dir` (the ``share``
    directory, since the URIs start with the package name). Use it for any URDF text built
    from example-robot-data parts, e.g. an arm plus gripper written to a temporary file.

    Raises
    ------
    RobotAssetsError
        Listing the referenced files that do not exist, so a load can never silently lose
        a mesh.
    """
    share = Path(share_dir) if share_dir is not None else example_robot_data_dir().parent
    missing: list[str] = []

    def repl(m: re.Match[str]) -> str:
        target = (share / m.group(1)).resolve()
        if not target.is_file():
            missing.append(f"{m.group(0)} -> {target}")
        return escape(str(target), {'"': "&quot;", "'": "&apos;"})

    out = _PACKAGE_URI.sub(repl, urdf_text)
    if missing:
        raise RobotAssetsError("URDF references files that do not exist:\n  " + "\n  ".join(missing))
    return out


# --------------------------------------------------------------------------- loading


def load_ur3(
    client_id: int,
    *,
    base_position: Sequence[float] = (0.0, 0.0, 0.0),
    base_orientation: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
    use_fixed_base: bool = True,
    flags: int | None = None,
) -> int:
    """Load the UR3 into an existing pybullet connection, meshes resolved and verified.

    Parameters
    ----------
    client_id : int
        A pybullet physics client id (from ``pybullet.connect``).
    base_position : 3 floats, metres
        Position of the body frame (= URDF ``base_link``; the UR base frame has the same
        origin) in the pybullet world frame.
    base_orientation : 4 floats
        Quaternion ``(x, y, z, w)`` of the body frame in the world frame. Note the UR base
        frame is this rotated a further 180 deg about z (:data:`UR_BASE_IN_BODY`).
    use_fixed_base : bool
        Bolt the root to the world (the paper's arm is table-mounted).
    flags : int, optional
        ``pybullet.loadURDF`` flags. Default ``URDF_USE_INERTIA_FROM_FILE``: the URDF carries
        inertias, which pybullet would otherwise replace by estimates from the collision
        meshes. ``URDF_MERGE_FIXED_LINKS`` is refused: it deletes the ``base`` and ``tool0``
        frames this project relies on.

    Returns
    -------
    int
        The pybullet body unique id. Joints are at zero, i.e. ``ur3_fk(np.zeros(6))``.

    Raises
    ------
    RobotAssetsError
        If a data file is missing or a link that should carry a mesh has none after loading
        (the body is removed again in that case).
    """
    p = pybullet_module()
    if flags is None:
        flags = p.URDF_USE_INERTIA_FROM_FILE
    if flags & p.URDF_MERGE_FIXED_LINKS:
        raise ValueError("URDF_MERGE_FIXED_LINKS would remove the 'base' and 'tool0' frames; load without it")
    src = ur3_urdf_path()
    text = resolve_package_uris(src.read_text(encoding="utf-8"))
    # pybullet reads the file synchronously, so the copy can go as soon as loadURDF returns.
    with tempfile.TemporaryDirectory(prefix="gmm_grasp_ur3_") as tmp:
        urdf = Path(tmp) / src.name
        urdf.write_text(text, encoding="utf-8")
        try:
            body = p.loadURDF(
                str(urdf),
                basePosition=list(base_position),
                baseOrientation=list(base_orientation),
                useFixedBase=bool(use_fixed_base),
                flags=int(flags),
                physicsClientId=client_id,
            )
        except p.error as exc:
            raise RobotAssetsError(f"pybullet could not load {src} (resolved copy): {exc}") from exc
    try:
        check_meshes_loaded(body, client_id)
        for name in (UR_BASE_LINK, FLANGE_LINK, BODY_LINK):
            link_index(body, name, client_id)
        arm_joint_indices(body, client_id)
    except (RobotAssetsError, KeyError, ValueError):
        p.removeBody(body, physicsClientId=client_id)
        raise
    return body


def check_meshes_loaded(body: int, client_id: int, links: Iterable[str] = _MESH_LINKS) -> None:
    """Raise :class:`RobotAssetsError` unless each named link has a collision *and* a
    visual shape of type ``GEOM_MESH`` whose file exists.

    pybullet 3.2.7 refuses a URDF whose mesh file is missing, but the guarantee is not
    documented, and a link whose mesh ends up without geometry still simulates - just
    without the contacts a grasp depends on. This check makes that impossible to miss.
    """
    p = pybullet_module()
    visual_by_link: dict[int, list[tuple]] = {}
    for shape in p.getVisualShapeData(body, physicsClientId=client_id):
        visual_by_link.setdefault(shape[1], []).append(shape)
    problems: list[str] = []
    for name in links:
        idx = link_index(body, name, client_id)
        for kind, shapes in (
            ("collision", p.getCollisionShapeData(body, idx, physicsClientId=client_id)),
            ("visual", visual_by_link.get(idx, [])),
        ):
            # Both tuples: (body, link, geometry type, dimensions, file name, ...).
            meshes = [s for s in shapes if s[2] == p.GEOM_MESH]
            if not meshes:
                problems.append(f"{name}: no {kind} mesh (shapes: {shapes!r})")
                continue
            for s in meshes:
                fname = s[4].decode() if isinstance(s[4], bytes) else s[4]
                if not fname or not Path(fname).is_file():
                    problems.append(f"{name}: {kind} mesh file {fname!r} does not exist")
    if problems:
        raise RobotAssetsError("UR3 meshes not loaded:\n  " + "\n  ".join(problems))


# --------------------------------------------------------------------------- lookup


def link_index(body: int, name: str, client_id: int) -> int:
    """pybullet link index of the URDF link ``name`` (-1 for the root link ``world``).

    Raises
    ------
    KeyError
        Naming the links that do exist.
    """
    p = pybullet_module()
    root = p.getBodyInfo(body, physicsClientId=client_id)[0].decode()
    if name == root:
        return -1
    names = [root]
    for j in range(p.getNumJoints(body, physicsClientId=client_id)):
        child = p.getJointInfo(body, j, physicsClientId=client_id)[12].decode()
        if child == name:
            return j  # in pybullet, link j is the child of joint j
        names.append(child)
    raise KeyError(f"body {body} has no link {name!r}; links: {names}")


def arm_joint_indices(body: int, client_id: int) -> tuple[int, ...]:
    """pybullet joint indices of the six arm joints, in controller order (see
    :data:`ARM_JOINT_NAMES`). Raises ValueError if one is missing or not revolute."""
    p = pybullet_module()
    by_name: dict[str, tuple] = {}
    for j in range(p.getNumJoints(body, physicsClientId=client_id)):
        info = p.getJointInfo(body, j, physicsClientId=client_id)
        by_name[info[1].decode()] = info
    out = []
    for name in ARM_JOINT_NAMES:
        info = by_name.get(name)
        if info is None:
            raise ValueError(f"body {body} has no joint {name!r}; joints: {list(by_name)}")
        if info[2] != p.JOINT_REVOLUTE:
            raise ValueError(f"joint {name!r} of body {body} has type {info[2]}, not revolute")
        out.append(int(info[0]))
    return tuple(out)


def set_arm_joints(body: int, q: ArrayLike, client_id: int) -> None:
    """Teleport the six arm joints to ``q`` (shape (6,), rad, controller order), zero
    velocity. This is ``resetJointState``: for setting up a scene, not for control."""
    p = pybullet_module()
    q = np.asarray(q, dtype=float)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q must be 6 finite joint angles in rad, got {q!r}")
    for j, qj in zip(arm_joint_indices(body, client_id), q):
        p.resetJointState(body, j, float(qj), 0.0, physicsClientId=client_id)


def get_arm_joints(body: int, client_id: int) -> NDArray[np.float64]:
    """Current arm joint angles, shape (6,), rad, controller order."""
    p = pybullet_module()
    joints = list(arm_joint_indices(body, client_id))
    states = p.getJointStates(body, joints, physicsClientId=client_id)
    return np.array([s[0] for s in states])


# --------------------------------------------------------------------------- frames


def pose_matrix(position: ArrayLike, quaternion: ArrayLike) -> NDArray[np.float64]:
    """4x4 homogeneous transform from a position (m) and a pybullet quaternion (x, y, z, w)."""
    x, y, z, w = np.asarray(quaternion, dtype=float) / np.linalg.norm(quaternion)
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = np.asarray(position, dtype=float)
    return T


def matrix_to_pose(T: ArrayLike) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Inverse of :func:`pose_matrix`: ``(position, quaternion (x, y, z, w))`` for pybullet."""
    T = np.asarray(T, dtype=float)
    m = T[:3, :3]
    # Shepperd's method: pick the largest of (trace, diagonal) as pivot, so rotations near
    # 180 deg - such as UR_BASE_IN_BODY itself - do not divide by ~0.
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = s / 4
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    return tuple(float(v) for v in T[:3, 3]), tuple(float(v) for v in q)


def body_pose(body: int, client_id: int) -> NDArray[np.float64]:
    """World pose (4, 4) of the body frame (= URDF root link frame, not its centre of mass)."""
    p = pybullet_module()
    com_pos, com_orn = p.getBasePositionAndOrientation(body, physicsClientId=client_id)
    dyn = p.getDynamicsInfo(body, -1, physicsClientId=client_id)
    # getBasePositionAndOrientation reports the root's inertial frame; undo its local offset.
    local_inertial = pose_matrix(dyn[3], dyn[4])
    return pose_matrix(com_pos, com_orn) @ np.linalg.inv(local_inertial)


def world_from_ur_base(body: int, client_id: int) -> NDArray[np.float64]:
    """World pose (4, 4) of the UR controller base frame of a loaded UR3.

    Map a point ``x_ur`` given in the UR base frame (e.g. ``kinematics.flange_position``) to
    the pybullet world with ``world_from_ur_base(...) @ [*x_ur, 1]``.
    """
    return body_pose(body, client_id) @ UR_BASE_IN_BODY


def link_pose_in_ur_base(body: int, link: int | str, client_id: int) -> NDArray[np.float64]:
    """Pose (4, 4) of a link's URDF frame (not its centre of mass) in the UR base frame,
    from pybullet's forward kinematics at the current joint state. ``link`` is an index or a
    URDF link name, e.g. ``"tool0"`` - then this is pybullet's answer to ``ur3_fk``."""
    p = pybullet_module()
    idx = link_index(body, link, client_id) if isinstance(link, str) else int(link)
    if idx == -1:
        world_link = body_pose(body, client_id)
    else:
        st = p.getLinkState(body, idx, computeForwardKinematics=True, physicsClientId=client_id)
        world_link = pose_matrix(st[4], st[5])
    return np.linalg.inv(world_from_ur_base(body, client_id)) @ world_link
