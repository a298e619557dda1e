"""Tests for gmm_grasp.sim.layout: the work cell derived from Table 1."""

import numpy as np
import pytest

from gmm_grasp.cell import BlockSpec, CellSetup
from gmm_grasp.data import load_table1
from gmm_grasp.robot.kinematics import flange_position, tool_axis
from gmm_grasp.sim.layout import Layout


@pytest.fixture(scope="module")
def layout():
    return Layout.from_demonstrations()


def test_tcp_is_the_block_centre_for_the_demonstrations(layout):
    tcp = layout.tcp_position(load_table1().joints)
    # the gripper length puts the demonstrations' tool point at the block's mid-height
    # (to cos(tilt): the 0.2-0.3° tool tilt shortens the vertical drop by a few micrometres)
    assert tcp[:, 2].mean() == pytest.approx(layout.block_centre_z, abs=1e-5)
    assert np.ptp(tcp[:, 2]) < 1e-3


def test_tcp_offset_is_along_the_tool_axis(layout):
    q = load_table1().joints
    np.testing.assert_allclose(layout.tcp_position(q), flange_position(q) + layout.tcp_offset * tool_axis(q))
    assert 0.15 < layout.tcp_offset < 0.2


def test_camera_sees_block_tops_at_the_demonstrated_pixels(layout):
    t1 = load_table1()
    tcp = layout.tcp_position(t1.joints)
    tops = np.c_[tcp[:, :2], np.full(len(t1), layout.block_top_z)]
    residual = np.linalg.norm(layout.camera.project(tops) - t1.pixels, axis=1)
    assert np.sqrt(np.mean(residual**2)) < 1.5 and residual.max() < 3.0


def test_a_bigger_block_moves_the_grasp_point_not_the_camera_scale():
    small = Layout.from_demonstrations(setup=CellSetup(block=BlockSpec(edge=0.02)))
    big = Layout.from_demonstrations(setup=CellSetup(block=BlockSpec(edge=0.04)))
    assert small.tcp_offset - big.tcp_offset == pytest.approx(0.01)
    assert big.block_top_z - small.block_top_z == pytest.approx(0.02)
