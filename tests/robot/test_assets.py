"""Tests for gmm_grasp.robot.assets: finding example-robot-data, loading the UR3 into
pybullet with real meshes, link/joint lookup, and the body <-> UR base frame transform."""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
from ur3_reference import UR3_MESH_LINKS

from gmm_grasp.robot import assets as ra
from gmm_grasp.robot.kinematics import ur3_fk

EXPECTED_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
MESH_FILES = UR3_MESH_LINKS


@pytest.fixture(scope="module")
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


@pytest.fixture(scope="module")
def ur3(client):
    return ra.load_ur3(client)


def _links(client, body):
    return {
        p.getJointInfo(body, j, physicsClientId=client)[12].decode(): j
        for j in range(p.getNumJoints(body, physicsClientId=client))
    }


# ----------------------------------------------------------------- files


def test_urdf_found():
    data = ra.example_robot_data_dir()
    assert data.parts[-3:] == ("cmeel.prefix", "share", "example-robot-data")
    urdf = ra.ur3_urdf_path()
    assert urdf.is_file() and urdf.name == "ur3_robot.urdf"
    assert urdf.is_relative_to(data)
    text = urdf.read_text()
    assert 'link name="tool0"' in text and "package://example-robot-data/robots/" in text


def _no_site_packages(monkeypatch, tmp_path):
    monkeypatch.setattr(sys, "path", [str(tmp_path)])
    monkeypatch.setattr(sysconfig, "get_paths", lambda *a, **k: {"purelib": str(tmp_path / "lib")})


def test_missing_data_dir_gives_clear_error(monkeypatch, tmp_path):
    _no_site_packages(monkeypatch, tmp_path)
    with pytest.raises(ra.RobotAssetsError) as err:
        ra.example_robot_data_dir()
    msg = str(err.value)
    assert "example-robot-data not found" in msg
    assert str(tmp_path / "cmeel.prefix" / "share" / "example-robot-data") in msg
    assert str(tmp_path / "lib" / "cmeel.prefix" / "share" / "example-robot-data") in msg
    assert isinstance(err.value, FileNotFoundError)
    with pytest.raises(ra.RobotAssetsError, match="not found"):
        ra.ur3_urdf_path()
    with pytest.raises(ra.RobotAssetsError, match="not found"):
        ra.load_ur3(0)  # fails before touching any client


def test_search_follows_sys_path(monkeypatch, tmp_path):
    fake = tmp_path / "cmeel.prefix" / "share" / "example-robot-data"
    (fake / "robots").mkdir(parents=True)
    monkeypatch.setattr(sys, "path", [str(tmp_path / "nothing-here"), str(tmp_path), *sys.path])
    assert ra.example_robot_data_dir() == fake
    with pytest.raises(ra.RobotAssetsError, match="no UR3 URDF"):
        ra.ur3_urdf_path()


def test_resolve_package_uris(tmp_path):
    share = ra.example_robot_data_dir().parent
    text = (
        '<mesh filename="package://example-robot-data/robots/ur_description/meshes/ur3/collision/base.stl"/>'
    )
    out = ra.resolve_package_uris(text)
    target = share / "example-robot-data/robots/ur_description/meshes/ur3/collision/base.stl"
    assert out == f'<mesh filename="{target.resolve()}"/>'
    with pytest.raises(ra.RobotAssetsError, match="nope.stl"):
        ra.resolve_package_uris('<mesh filename="package://example-robot-data/nope.stl"/>')
    # XML-special characters in the install path must be escaped, not break the URDF.
    share_amp = tmp_path / "a&b"
    share_amp.mkdir()
    (share_amp / "m.stl").write_text("solid m")
    out = ra.resolve_package_uris('<mesh filename="package://m.stl"/>', share_amp)
    assert out == f'<mesh filename="{(share_amp / "m.stl").resolve()}"/>'.replace("a&b", "a&amp;b")


def test_resolved_urdf_has_no_package_uris():
    text = ra.resolve_package_uris(ra.ur3_urdf_path().read_text())
    assert "package://" not in text
    assert text.count(str(ra.example_robot_data_dir().resolve())) == 14  # 7 visual + 7 collision


# ----------------------------------------------------------------- loading


def test_arm_joints_in_controller_order(client, ur3):
    idx = ra.arm_joint_indices(ur3, client)
    assert len(idx) == 6
    infos = [p.getJointInfo(ur3, j, physicsClientId=client) for j in idx]
    assert [i[1].decode() for i in infos] == EXPECTED_JOINTS
    assert all(i[2] == p.JOINT_REVOLUTE for i in infos)
    # Controller order is kinematic-chain order: each joint's parent link is the previous
    # joint's child.
    parents = [i[16] for i in infos]
    assert parents[1:] == list(idx[:-1])
    assert list(ra.ARM_JOINT_NAMES) == EXPECTED_JOINTS
    revolute = [
        j
        for j in range(p.getNumJoints(ur3, physicsClientId=client))
        if p.getJointInfo(ur3, j, physicsClientId=client)[2] == p.JOINT_REVOLUTE
    ]
    assert sorted(idx) == revolute  # no other movable joints


def test_meshes_really_loaded(client, ur3):
    data = ra.example_robot_data_dir().resolve()
    links = _links(client, ur3)
    for link, stem in MESH_FILES.items():
        shapes = p.getCollisionShapeData(ur3, links[link], physicsClientId=client)
        assert len(shapes) == 1, link
        (shape,) = shapes
        assert shape[2] == p.GEOM_MESH, link
        fname = Path(shape[4].decode())
        assert fname.name == f"{stem}.stl" and fname.is_file() and fname.is_relative_to(data)
        assert shape[3] == pytest.approx((1.0, 1.0, 1.0))  # mesh scale
        lo, hi = np.array(p.getAABB(ur3, links[link], physicsClientId=client))
        assert np.all(hi - lo > 0.03), (link, hi - lo)  # real geometry, centimetres across
    visual = [s for s in p.getVisualShapeData(ur3, physicsClientId=client) if s[2] == p.GEOM_MESH]
    assert sorted(Path(s[4].decode()).name for s in visual) == sorted(f"{m}.dae" for m in MESH_FILES.values())
    ra.check_meshes_loaded(ur3, client)  # no exception


def test_check_meshes_loaded_rejects_meshless_body(client, tmp_path):
    urdf = tmp_path / "box.urdf"
    urdf.write_text(
        '<robot name="r"><link name="base_link"><collision><geometry><box size="0.1 0.1 0.1"/>'
        '</geometry></collision><inertial><mass value="1"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>'
    )
    body = p.loadURDF(str(urdf), physicsClientId=client)
    try:
        with pytest.raises(ra.RobotAssetsError, match="base_link: no collision mesh"):
            ra.check_meshes_loaded(body, client, links=("base_link",))
    finally:
        p.removeBody(body, physicsClientId=client)


def test_load_ur3_fails_loudly_and_cleans_up_if_meshes_missing(client, monkeypatch):
    def no_meshes(body, client_id, links=()):
        raise ra.RobotAssetsError("UR3 meshes not loaded: simulated")

    monkeypatch.setattr(ra, "check_meshes_loaded", no_meshes)
    before = p.getNumBodies(physicsClientId=client)
    with pytest.raises(ra.RobotAssetsError, match="simulated"):
        ra.load_ur3(client)
    assert p.getNumBodies(physicsClientId=client) == before


def test_inertia_from_file_by_default(client, ur3):
    info = p.getDynamicsInfo(ur3, ra.link_index(ur3, "upper_arm_link", client), physicsClientId=client)
    assert info[0] == pytest.approx(3.42)
    assert info[2] == pytest.approx((0.0217284832211, 0.0217284832211, 0.00961875))


def test_merge_fixed_links_refused(client):
    with pytest.raises(ValueError, match="MERGE_FIXED_LINKS"):
        ra.load_ur3(client, flags=p.URDF_MERGE_FIXED_LINKS)


def test_loads_at_zero_configuration(client, ur3):
    np.testing.assert_array_equal(ra.get_arm_joints(ur3, client), np.zeros(6))


# ----------------------------------------------------------------- lookup


def test_link_index(client, ur3):
    links = _links(client, ur3)
    assert ra.link_index(ur3, "world", client) == -1
    assert ra.link_index(ur3, "base_link", client) == 0
    for name in ("tool0", "base", "wrist_3_link", "ee_link"):
        assert ra.link_index(ur3, name, client) == links[name]
    tool0 = p.getJointInfo(ur3, ra.link_index(ur3, "tool0", client), physicsClientId=client)
    assert tool0[16] == links["wrist_3_link"]  # the flange hangs off wrist 3
    with pytest.raises(KeyError, match="no link 'gripper'.*tool0"):
        ra.link_index(ur3, "gripper", client)


def test_set_and_get_arm_joints(client, ur3):
    q = np.array([0.1, -1.2, 0.4, -0.3, 1.0, 0.2])
    ra.set_arm_joints(ur3, q, client)
    try:
        np.testing.assert_allclose(ra.get_arm_joints(ur3, client), q, atol=1e-12)
        raw = [p.getJointState(ur3, j, physicsClientId=client)[0] for j in (1, 2, 3, 4, 5, 6)]
        np.testing.assert_allclose(raw, q, atol=1e-12)
        with pytest.raises(ValueError):
            ra.set_arm_joints(ur3, q[:5], client)
        with pytest.raises(ValueError):
            ra.set_arm_joints(ur3, np.r_[q[:5], np.nan], client)
    finally:
        ra.set_arm_joints(ur3, np.zeros(6), client)


# ----------------------------------------------------------------- frames


def test_ur_base_in_body_constant():
    np.testing.assert_array_equal(ra.UR_BASE_IN_BODY, np.diag([-1.0, -1.0, 1.0, 1.0]))
    with pytest.raises(ValueError):
        ra.UR_BASE_IN_BODY[0, 0] = 1.0
    np.testing.assert_array_equal(ra.UR_BASE_IN_BODY @ ra.UR_BASE_IN_BODY, np.eye(4))


def _world_link(client, body, link):
    s = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
    T = np.eye(4)
    T[:3, :3] = np.reshape(p.getMatrixFromQuaternion(s[5]), (3, 3))
    T[:3, 3] = s[4]
    return T


@pytest.fixture(scope="module")
def placed_ur3(client):
    """A UR3 whose body frame is translated and tilted in the world."""
    orn = p.getQuaternionFromEuler((0.1, -0.2, 2.5))
    return ra.load_ur3(client, base_position=(0.4, -0.3, 0.75), base_orientation=orn), orn


def test_body_frame_matches_base_link(client, placed_ur3):
    body, orn = placed_ur3
    T = ra.body_pose(body, client)
    np.testing.assert_allclose(T, ra.pose_matrix((0.4, -0.3, 0.75), orn), atol=1e-6)
    np.testing.assert_allclose(
        T, _world_link(client, body, ra.link_index(body, "base_link", client)), atol=1e-6
    )


def test_world_from_ur_base_matches_urdf_base_link(client, placed_ur3):
    body, _ = placed_ur3
    pybullet_base = _world_link(client, body, ra.link_index(body, "base", client))
    np.testing.assert_allclose(ra.world_from_ur_base(body, client), pybullet_base, atol=1e-6)
    # ... and it is the body frame turned 180 deg about its own z.
    body_T = ra.body_pose(body, client)
    np.testing.assert_allclose(pybullet_base[:3, 3], body_T[:3, 3], atol=1e-6)
    np.testing.assert_allclose(pybullet_base[:3, 0], -body_T[:3, 0], atol=1e-6)
    np.testing.assert_allclose(pybullet_base[:3, 2], body_T[:3, 2], atol=1e-6)


def test_link_pose_in_ur_base_is_ur3_fk(client, placed_ur3):
    body, _ = placed_ur3
    rng = np.random.default_rng(7)
    for q in rng.uniform(-np.pi, np.pi, size=(20, 6)):
        ra.set_arm_joints(body, q, client)
        np.testing.assert_allclose(ra.link_pose_in_ur_base(body, "tool0", client), ur3_fk(q), atol=1e-6)
        # World flange position = world_from_ur_base applied to the FK position.
        world = ra.world_from_ur_base(body, client) @ ur3_fk(q)
        flange = _world_link(client, body, ra.link_index(body, "tool0", client))
        np.testing.assert_allclose(world, flange, atol=1e-6)
    np.testing.assert_allclose(
        ra.link_pose_in_ur_base(body, -1, client), np.diag([-1.0, -1.0, 1, 1]), atol=1e-6
    )


def test_link_pose_uses_link_frame_not_centre_of_mass(client, placed_ur3):
    # upper_arm_link's inertial origin is 0.121825 m along its z: pybullet's COM frame and
    # the URDF link frame differ there.
    body, _ = placed_ur3
    q = np.array([0.3, -1.0, 0.5, 0.2, -0.4, 0.1])
    ra.set_arm_joints(body, q, client)
    idx = ra.link_index(body, "upper_arm_link", client)
    expected = np.linalg.inv(ra.world_from_ur_base(body, client)) @ _world_link(client, body, idx)
    np.testing.assert_allclose(ra.link_pose_in_ur_base(body, "upper_arm_link", client), expected, atol=1e-6)
    # The shoulder-lift axis (URDF upper_arm_link origin) sits d1 above the base, on the
    # base joint's z axis rotated by q0, offset 0.1198 m sideways.
    origin = ra.link_pose_in_ur_base(body, idx, client)[:3, 3]
    assert origin[2] == pytest.approx(0.1519, abs=1e-6)
    assert np.hypot(*origin[:2]) == pytest.approx(0.1198, abs=1e-6)


def test_body_pose_undoes_root_inertial_offset(client, tmp_path):
    urdf = tmp_path / "offset.urdf"
    urdf.write_text(
        '<robot name="r"><link name="root"><inertial><origin xyz="0.1 0.2 0.3" rpy="0 0 0.5"/>'
        '<mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
        "</inertial></link></robot>"
    )
    orn = p.getQuaternionFromEuler((0.0, 0.0, 1.0))
    body = p.loadURDF(
        str(urdf),
        basePosition=(1.0, 2.0, 3.0),
        baseOrientation=orn,
        useFixedBase=True,
        physicsClientId=client,
    )
    try:
        np.testing.assert_allclose(
            ra.body_pose(body, client), ra.pose_matrix((1.0, 2.0, 3.0), orn), atol=1e-6
        )
    finally:
        p.removeBody(body, physicsClientId=client)


def test_pose_matrix_roundtrip():
    rng = np.random.default_rng(11)
    quats = list(rng.normal(size=(50, 4)))
    quats += [np.array([0.0, 0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0])]
    for qt in quats:
        qt = qt / np.linalg.norm(qt)
        pos = rng.normal(size=3)
        T = ra.pose_matrix(pos, qt)
        np.testing.assert_allclose(T[:3, :3], np.reshape(p.getMatrixFromQuaternion(qt), (3, 3)), atol=1e-12)
        pos2, qt2 = ra.matrix_to_pose(T)
        np.testing.assert_allclose(pos2, pos, atol=1e-12)
        # q and -q are the same rotation
        assert min(np.abs(np.subtract(qt2, qt)).max(), np.abs(np.add(qt2, qt)).max()) < 1e-12
