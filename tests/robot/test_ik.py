"""Tests for gmm_grasp.robot.ik: the analytic UR3 inverse kinematics against ur3_fk and brute force."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import ur_analytic_ik
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gmm_grasp.data import load_table1
from gmm_grasp.robot.ik import DEMONSTRATION_REFERENCE, MAX_SOLUTIONS, ur3_ik, ur3_ik_all
from gmm_grasp.robot.kinematics import UR3_JOINT_LOWER, UR3_JOINT_UPPER, ur3_fk

angles = st.floats(-np.pi, np.pi, allow_nan=False, allow_infinity=False)
configs = st.lists(angles, min_size=6, max_size=6).map(np.array)
wide = st.floats(-2 * np.pi, 2 * np.pi, allow_nan=False, allow_infinity=False)
wide_configs = st.lists(wide, min_size=6, max_size=6).map(np.array)


def _regular(q: np.ndarray) -> bool:
    """Away from the UR's singularities (wrist 2 aligned, elbow stretched/folded, wrist centre on
    the base axis), where branches coincide and a pose has no unique nearest solution."""
    T = ur3_fk(q)
    wrist = T[:3, 3] - 0.0819 * T[:3, 2]
    return abs(np.sin(q[4])) > 0.1 and abs(np.sin(q[2])) > 0.1 and np.hypot(*wrist[:2]) > 0.13


@settings(max_examples=200, deadline=None)
@given(wide_configs)
def test_ur3_fk_equals_the_package_forward_kinematics(q):
    assert np.abs(ur3_fk(q) - ur_analytic_ik.ur3.forward_kinematics(*q)).max() < 1e-9


def test_default_reference_is_table1s_mean_joints_to_a_milliradian():
    mean = load_table1().joints.mean(axis=0)
    assert np.abs(DEMONSTRATION_REFERENCE - mean).max() <= 0.5e-3 + 1e-12
    assert not DEMONSTRATION_REFERENCE.flags.writeable


@settings(max_examples=200, deadline=None)
@given(configs, wide_configs)
def test_ik_reproduces_the_pose_to_1e9(q, reference):
    assume(_regular(q))
    T = ur3_fk(q)
    sol = ur3_ik(T, reference)
    assert np.all(np.isfinite(sol))
    assert np.abs(ur3_fk(sol) - T).max() < 1e-9
    limits_ok = (sol >= UR3_JOINT_LOWER - 1e-12) & (sol <= UR3_JOINT_UPPER + 1e-12)
    assert limits_ok.all()


@settings(max_examples=60, deadline=None)
@given(configs, wide_configs)
def test_the_chosen_solution_is_the_nearest_of_every_branch_and_every_2pi_representative(q, reference):
    """Brute force: every branch x every combination of 2 pi turns inside the joint limits."""
    assume(_regular(q))
    T = ur3_fk(q)
    sol = ur3_ik(T, reference)
    turns = np.array(list(itertools.product(range(-2, 3), repeat=6))) * 2 * np.pi  # (5^6, 6)
    best = np.inf
    for branch in ur3_ik_all(T):
        cand = branch + turns
        inside = np.all((cand >= UR3_JOINT_LOWER - 1e-12) & (cand <= UR3_JOINT_UPPER + 1e-12), axis=1)
        best = min(best, np.linalg.norm(cand[inside] - reference, axis=1).min())
    assert np.linalg.norm(sol - reference) == pytest.approx(best, abs=1e-9)
    # and at least as near as the package's own choice where that respects the joint limits (it may
    # not: it ignores the elbow's +-pi; see the module docstring for why it can also be farther)
    theirs = np.array(ur_analytic_ik.ur3.inverse_kinematics_closest(np.ascontiguousarray(T), *reference)[0])
    assert np.abs(ur3_fk(theirs) - T).max() < 1e-9
    if np.all((theirs >= UR3_JOINT_LOWER) & (theirs <= UR3_JOINT_UPPER)):
        assert np.linalg.norm(sol - reference) <= np.linalg.norm(theirs - reference) + 1e-9


@settings(max_examples=200, deadline=None)
@given(configs)
def test_a_configuration_is_its_own_nearest_solution(q):
    assume(_regular(q))
    assert np.abs(ur3_ik(ur3_fk(q), reference=q) - q).max() < 1e-7


def test_demonstrations_come_back_on_their_own_branch_with_the_default_reference():
    joints = load_table1().joints
    assert np.abs(ur3_ik(ur3_fk(joints)) - joints).max() < 1e-9


def test_all_eight_branches_of_a_regular_pose():
    q = np.array([0.3, -1.2, 1.4, -0.9, 1.1, 0.5])
    sols = ur3_ik_all(ur3_fk(q))
    assert sols.shape == (MAX_SOLUTIONS, 6)
    for s in sols:
        assert np.abs(ur3_fk(s) - ur3_fk(q)).max() < 1e-9
    # distinct branches, each angle in [-pi, pi]
    assert len({tuple(np.round(s, 6)) for s in sols}) == MAX_SOLUTIONS
    assert np.all(np.abs(sols) <= np.pi + 1e-12)
    assert np.min(np.abs(sols - q).max(axis=1)) < 1e-9


def test_an_exact_wrist_singularity_has_no_analytic_solution():
    """Documented limitation of the package: wrist 2 = 0 leaves wrist 1 + wrist 3 undetermined and
    its solver returns nothing (our NaN), while 1e-9 rad away it solves again."""
    q = np.array([0.2, -1.0, 0.5, -1.0, 0.0, 1.0])
    assert np.all(np.isnan(ur3_ik(ur3_fk(q))))
    q[4] = 1e-6
    assert np.abs(ur3_fk(ur3_ik(ur3_fk(q))) - ur3_fk(q)).max() < 1e-9


def test_unreachable_poses_give_nan_rows_and_the_mask():
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.0, 0.2]
    near = ur3_fk(load_table1().joints[0])
    q = ur3_ik(np.stack([near, far, near]))
    mask = np.isfinite(q).all(axis=-1)
    assert mask.tolist() == [True, False, True]
    assert np.all(np.isnan(q[1]))
    assert ur3_ik_all(far).shape == (0, 6)


def test_shapes_are_vectorized_and_reference_broadcasts():
    rng = np.random.default_rng(1)
    Q = rng.uniform(-np.pi, np.pi, (2, 3, 6))
    T = ur3_fk(Q)
    assert ur3_ik(T[0, 0]).shape == (6,)
    out = ur3_ik(T, reference=Q)
    assert out.shape == (2, 3, 6)
    assert np.abs(ur3_fk(out) - T).max() < 1e-9
    # one reference per pose is used per pose: each configuration's own reference returns it
    regular = np.array([[_regular(q) for q in row] for row in Q])
    assert np.abs(out - Q)[regular].max() < 1e-7
    assert ur3_ik(T.tolist()).shape == (2, 3, 6)  # lists work


@pytest.mark.parametrize(
    ("poses", "match"),
    [
        (np.eye(3), r"shape \(\.\.\., 4, 4\)"),
        (np.zeros((2, 4, 3)), r"shape \(\.\.\., 4, 4\)"),
        (np.full((4, 4), np.nan), "finite"),
        (np.diag([1.0, 1.0, 1.0, 2.0]), r"last row"),
        (np.diag([1.0, 1.0, 1.0 + 1e-6, 1.0]), "orthonormal"),
        (np.diag([1.0, 1.0, -1.0, 1.0]), "proper rotation"),
        ("pose", "numeric"),
    ],
)
def test_bad_poses_are_refused_with_the_reason(poses, match):
    with pytest.raises(ValueError, match=match):
        ur3_ik(poses)


def test_bad_references_and_single_pose_misuse_are_refused():
    T = ur3_fk(load_table1().joints)
    with pytest.raises(ValueError, match=r"reference must have shape"):
        ur3_ik(T, reference=[0.0] * 5)
    with pytest.raises(ValueError, match="broadcast"):
        ur3_ik(T, reference=np.zeros((3, 6)))
    with pytest.raises(ValueError, match="finite"):
        ur3_ik(T, reference=[np.nan] * 6)
    with pytest.raises(ValueError, match="single"):
        ur3_ik_all(T)
