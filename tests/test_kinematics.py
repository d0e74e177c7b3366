"""Serial-robot kinematics: golden KR6 poses, URDF chain == MDH, batching, poses, bad input."""
import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import robocal
from robocal.kinematics import mdh_transform

GOLDEN_Q = [0.1, -0.5, 0.8, 0.3, -0.6, 1.0]
GOLDEN_T = np.array([[0.959806849, 0.240641636, -0.144438278, 908.493204924],
                     [0.071399162, 0.288349384, 0.954859567, -77.737282429],
                     [0.271427657, -0.926793524, 0.259578102, 549.171122923],
                     [0, 0, 0, 1]])

# ROS-Industrial kr6r900sixx_macro.xacro: joint origins (mm) and axes, parent frame
URDF_ORIGINS = [(0, 0, 400), (25, 0, 0), (455, 0, 0), (0, 0, 35), (420, 0, 0), (80, 0, 0)]
URDF_AXES = [(0, 0, -1), (0, 1, 0), (0, 1, 0), (-1, 0, 0), (0, 1, 0), (-1, 0, 0)]


def axis_angle(axis, angle):
    """Rodrigues' formula, 4x4 homogeneous."""
    k = np.asarray(axis, float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    return T


def urdf_chain(q):
    """Independent KR6 forward kinematics: product of URDF origin shifts and axis rotations."""
    T = np.eye(4)
    for origin, axis, qi in zip(URDF_ORIGINS, URDF_AXES, q):
        shift = np.eye(4)
        shift[:3, 3] = origin
        T = T @ shift @ axis_angle(axis, qi)
    return T


@pytest.fixture(scope="module")
def robot():
    return robocal.kr6r900()


def test_golden_zero_pose(robot):
    T = robot.fk(np.zeros(6))
    np.testing.assert_allclose(T, [[1, 0, 0, 980], [0, 1, 0, 0], [0, 0, 1, 435], [0, 0, 0, 1]],
                               atol=1e-9)


def test_golden_pose(robot):
    np.testing.assert_allclose(robot.fk(GOLDEN_Q), GOLDEN_T, atol=1e-6)


def test_urdf_chain_golden():
    np.testing.assert_allclose(urdf_chain(GOLDEN_Q), GOLDEN_T, atol=1e-6)


def test_mdh_equals_urdf_chain_random(robot):
    rng = np.random.default_rng(5)
    q = rng.uniform(-np.pi, np.pi, size=(200, 6))
    expected = np.stack([urdf_chain(x) for x in q])
    np.testing.assert_allclose(robot.fk(q), expected, atol=1e-9)


def test_batched_equals_looped_any_leading_dims(robot):
    q = np.random.default_rng(1).uniform(-2, 2, size=(3, 4, 6))
    T = robot.fk(q)
    assert T.shape == (3, 4, 4, 4)
    for idx in np.ndindex(3, 4):
        np.testing.assert_allclose(T[idx], robot.fk(q[idx]), atol=1e-12)


def test_large_batch_spans_blocks(robot):
    q = robocal.sample_joints(robot, 40_000, rng=3)
    T = robot.fk(q)
    idx = [0, 16383, 16384, 39_999]
    np.testing.assert_allclose(T[idx], np.stack([urdf_chain(q[i]) for i in idx]), atol=1e-9)


def test_fk_tables_equals_with_errors(robot):
    rng = np.random.default_rng(2)
    errors = np.stack([robocal.random_errors(robot, rng) for _ in range(5)])
    q = robocal.sample_joints(robot, 7, rng)
    out = robocal.kinematics.fk_tables(robot, robot.mdh + errors, q)
    assert out.shape == (5, 7, 4, 4)
    for p in range(5):
        np.testing.assert_allclose(out[p], robot.with_errors(errors[p]).fk(q), atol=1e-12)
        np.testing.assert_allclose(out[p, 3], robot.with_errors(errors[p]).fk(q[3]), atol=1e-12)


def test_joint_frames_and_mdh_transform(robot):
    q = np.random.default_rng(4).uniform(-2, 2, size=(10, 6))
    F = robocal.kinematics.joint_frames(robot, q)
    assert F.shape == (10, 8, 4, 4)
    np.testing.assert_allclose(F[:, -1], robot.fk(q), atol=1e-12)
    # Eq. 5 as a product of the four elementary transforms
    al, a, th, d = 0.3, 12.0, -0.7, 5.0
    Rx, Rz = axis_angle((1, 0, 0), al), axis_angle((0, 0, 1), th)
    Tx, Tz = np.eye(4), np.eye(4)
    Tx[0, 3], Tz[2, 3] = a, d
    np.testing.assert_allclose(mdh_transform(al, a, th, d), Rx @ Tx @ Rz @ Tz, atol=1e-12)


def test_skeleton_at_zero(robot):
    pts = robocal.kinematics.skeleton_points(robot, np.zeros(6))
    assert pts.shape == (14, 3)
    np.testing.assert_allclose(pts[-1], [980, 0, 435], atol=1e-9)
    # the 35 mm offset then the 420 mm forearm
    assert any(np.allclose(p, [480, 0, 435]) for p in pts)
    assert any(np.allclose(p, [900, 0, 435]) for p in pts)


angles6 = arrays(np.float64, 6, elements=st.floats(-3.5, 3.5))


@settings(max_examples=50, deadline=None)
@given(angles6)
def test_rotations_orthonormal(q):
    R = robocal.kr6r900().fk(q)[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(R) - 1) < 1e-12


@settings(max_examples=100, deadline=None)
@given(arrays(np.float64, 6, elements=st.floats(-1000, 1000)),
       st.floats(-np.pi + 1e-6, np.pi - 1e-6), st.floats(-np.pi / 2 + 1e-4, np.pi / 2 - 1e-4),
       st.floats(-np.pi + 1e-6, np.pi - 1e-6))
def test_xyzrpy_round_trip(xyz, roll, pitch, yaw):
    p = np.r_[xyz[:3], roll, pitch, yaw]
    T = robocal.xyzrpy_to_pose(p)
    np.testing.assert_allclose(robocal.pose_to_xyzrpy(T), p, atol=1e-8)


@settings(max_examples=50, deadline=None)
@given(angles6)
def test_pose_round_trip_from_fk(q):
    T = robocal.kr6r900().fk(q)
    np.testing.assert_allclose(robocal.xyzrpy_to_pose(robocal.pose_to_xyzrpy(T)), T, atol=1e-8)


def test_euler_convention():
    roll, pitch, yaw = 0.2, -0.3, 0.4
    R = robocal.kinematics.rpy_to_rotation([roll, pitch, yaw])
    expected = (axis_angle((0, 0, 1), yaw) @ axis_angle((0, 1, 0), pitch)
                @ axis_angle((1, 0, 0), roll))[:3, :3]
    np.testing.assert_allclose(R, expected, atol=1e-12)
    lock = robocal.kinematics.rpy_to_rotation([0.0, np.pi / 2, 0.5])
    np.testing.assert_allclose(robocal.kinematics.rpy_to_rotation(robocal.kinematics.rotation_to_rpy(lock)), lock,
                               atol=1e-9)


def test_error_names_and_flattening(robot):
    names = robocal.kinematics.error_names(6)
    assert names[:5] == ["dalpha1", "da1", "dtheta1", "dd1", "dalpha2"] and len(names) == 24
    e = robocal.random_errors(robot, rng=0)
    flat = robocal.kinematics.flatten_errors(e)
    assert flat[names.index("dd2")] == e[1, 3]
    np.testing.assert_array_equal(robocal.kinematics.unflatten_errors(flat), e)
    np.testing.assert_array_equal(robot.with_errors(flat).mdh, robot.mdh + e)


def test_with_errors_new_robot_frozen(robot):
    e = np.full((6, 4), 1e-3)
    bad = robot.with_errors(e)
    assert bad is not robot and np.allclose(bad.mdh - robot.mdh, e)
    assert np.all(robot.mdh == robocal.kr6r900().mdh)
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot.name = "x"
    with pytest.raises(ValueError):
        robot.mdh[0, 0] = 1.0


def test_bad_joint_input(robot):
    with pytest.raises(ValueError, match=r"q: expected joint values of shape \(\.\.\., 6\)"):
        robot.fk(np.zeros(5))
    q = np.zeros((4, 6))
    q[2, 1] = np.nan
    q[3, 0] = np.inf
    with pytest.raises(ValueError, match=r"rows \[2, 3\]"):
        robot.fk(q)
    with pytest.raises(ValueError, match="tables"):
        robocal.kinematics.fk_tables(robot, np.zeros((2, 5, 4)), np.zeros((3, 6)))
    with pytest.raises(ValueError, match="tables"):
        robocal.kinematics.fk_tables(robot, robot.mdh, np.zeros((3, 6)))
    with pytest.raises(ValueError, match="errors"):
        robot.with_errors(np.zeros((6, 3)))
    with pytest.raises(ValueError, match="mdh"):
        robocal.SerialRobot(np.zeros((6, 3)), np.eye(4), np.eye(4), robot.limits, np.ones(6))
    with pytest.raises(ValueError, match="joint_sign"):
        robocal.SerialRobot(robot.mdh, np.eye(4), np.eye(4), robot.limits, np.zeros(6))


def test_limits_documented_choice(robot):
    q = np.zeros((3, 6))
    q[1, 1] = robocal.deg2rad(60)  # joint 2 above its +45 deg limit
    T = robot.fk(q)  # fk computes anyway
    assert np.isfinite(T).all()
    np.testing.assert_array_equal(robocal.kinematics.within_limits(robot, q), [True, False, True])
    with pytest.raises(ValueError, match=r"rows \[1\]"):
        robocal.kinematics.check_limits(robot, q)
    np.testing.assert_allclose(robot.limits[1], robocal.deg2rad([-190, 45]))


def test_fk_tables_positions_and_out_buffer(robot):
    rng = np.random.default_rng(8)
    tables = robot.mdh + np.stack([robocal.random_errors(robot, rng) for _ in range(3)])
    q = robocal.sample_joints(robot, 9, rng)
    full = robocal.kinematics.fk_tables(robot, tables, q)
    np.testing.assert_allclose(robocal.kinematics.fk_tables_positions(robot, tables, q), full[..., :3, 3],
                               atol=1e-12)
    buf = np.empty((3, 9, 4, 4))
    assert robocal.kinematics.fk_tables(robot, tables, q, out=buf) is buf
    np.testing.assert_array_equal(buf, full)
    with pytest.raises(ValueError, match="out"):
        robocal.kinematics.fk_tables(robot, tables, q, out=np.empty((3, 9, 3)))


def test_general_base_and_flange():
    """A robot with a non-trivial base and flange against the same product by matmuls."""
    base = robocal.xyzrpy_to_pose([100.0, -50.0, 20.0, 0.1, -0.2, 0.3])
    flange = robocal.xyzrpy_to_pose([5.0, 6.0, 70.0, -0.3, 0.2, 0.1])
    r = robocal.kr6r900()
    other = robocal.SerialRobot(r.mdh, base, flange, r.limits, r.joint_sign)
    q = robocal.sample_joints(r, 5, rng=0)
    np.testing.assert_allclose(other.fk(q), base @ r.fk(q) @ np.linalg.inv(r.flange) @ flange,
                               atol=1e-9)
    np.testing.assert_allclose(robocal.kinematics.joint_frames(other, q)[:, -1], other.fk(q), atol=1e-9)


def test_docstring_examples():
    import doctest

    from robocal.calibration import identification as identify
    from robocal.data import simulation as dataset
    from robocal.kinematics import rotations as poses
    from robocal.kinematics import serial as kinematics
    for module in (kinematics, poses, dataset, identify):
        assert doctest.testmod(module).failed == 0


def test_fk_tables_many_blocks(robot):
    """P-blocks and N-blocks (threaded) put every pose in its place."""
    rng = np.random.default_rng(9)
    tables = robot.mdh + rng.normal(scale=1e-3, size=(100, 6, 4))
    q = robocal.sample_joints(robot, 300, rng)
    out = robocal.kinematics.fk_tables(robot, tables, q)
    for p in (0, 53, 54, 99):
        np.testing.assert_allclose(out[p], robot.with_errors(tables[p] - robot.mdh).fk(q), atol=1e-10)
    q_long = robocal.sample_joints(robot, 20_000, rng)
    out = robocal.kinematics.fk_tables_positions(robot, tables[:2], q_long)
    for p in (0, 1):
        np.testing.assert_allclose(out[p], robot.with_errors(tables[p] - robot.mdh).fk(q_long)[:, :3, 3],
                                   atol=1e-10)
