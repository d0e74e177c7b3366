"""The nominal UR10: standard-DH product == modified DH, golden poses; docstring examples."""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import robocal
from robocal import ur10
from robocal.kinematics import standard_dh_fk, standard_to_mdh
from robocal.kinematics.ur import UR10_DH, standard_dh_transform


def independent_standard_dh(q):
    """UR's standard DH chain written out factor by factor (no shared code with robocal)."""
    d = [127.3, 0, 0, 163.941, 115.7, 92.2]
    a = [0, -612.0, -572.3, 0, 0, 0]
    alpha = [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0]
    T = np.eye(4)
    for qi, di, ai, al in zip(q, d, a, alpha):
        Rz = np.eye(4)
        Rz[:2, :2] = [[np.cos(qi), -np.sin(qi)], [np.sin(qi), np.cos(qi)]]
        Tz = np.eye(4)
        Tz[2, 3] = di
        Tx = np.eye(4)
        Tx[0, 3] = ai
        Rx = np.eye(4)
        Rx[1:3, 1:3] = [[np.cos(al), -np.sin(al)], [np.sin(al), np.cos(al)]]
        T = T @ Rz @ Tz @ Tx @ Rx
    return T


def test_golden_pose_at_zero():
    """By hand: A1 = Tz(d1) Rx(90), then x shifts a2 + a3 along x, d4 and d6 along -y,
    d5 along -z; the flange axes end as x = (1,0,0), y = (0,0,1), z = (0,-1,0)."""
    T = ur10().fk(np.zeros(6))
    expected = np.array([[1, 0, 0, -1184.3], [0, 0, -1, -256.141], [0, 1, 0, 11.6], [0, 0, 0, 1]])
    np.testing.assert_allclose(T, expected, atol=1e-12)


def test_golden_pose_elbow_up():
    """By hand: q2 = -pi/2 turns x2 to -z, so -a2 - a3 = 1184.3 mm go up from d1; d4 and d6
    still point along -y, while z4 (and so d5) now points along -x."""
    T = ur10().fk([0, -np.pi / 2, 0, 0, 0, 0])
    np.testing.assert_allclose(T[:3, 3], [-115.7, -256.141, 127.3 + 1184.3], atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(arrays(float, 6, elements=st.floats(-2 * np.pi, 2 * np.pi)))
def test_mdh_matches_standard_dh(q):
    T = ur10().fk(q)
    np.testing.assert_allclose(T, independent_standard_dh(q), atol=1e-9)
    np.testing.assert_allclose(T, standard_dh_fk(UR10_DH, q), atol=1e-9)


def test_batch_and_conversion_of_any_table():
    rng = np.random.default_rng(3)
    dh = np.column_stack([rng.uniform(-1, 1, 5), rng.uniform(-300, 300, 5),
                          rng.uniform(-300, 300, 5), rng.uniform(-2, 2, 5)])
    mdh, flange = standard_to_mdh(dh)
    robot = robocal.SerialRobot(mdh, np.eye(4), flange, np.tile([-7.0, 7.0], (5, 1)), np.ones(5))
    q = rng.uniform(-3, 3, (40, 5))
    np.testing.assert_allclose(robot.fk(q), standard_dh_fk(dh, q), atol=1e-9)
    assert standard_dh_transform(np.zeros(3), 1.0, 2.0, 0.0).shape == (3, 4, 4)


def test_model_facts():
    r = ur10()
    assert r.n_joints == 6 and r.name == "Universal Robots UR10"
    np.testing.assert_allclose(r.limits, np.tile([-2 * np.pi, 2 * np.pi], (6, 1)))
    np.testing.assert_array_equal(r.joint_sign, np.ones(6))
    np.testing.assert_array_equal(r.base, np.eye(4))
    np.testing.assert_array_equal(r.flange, np.eye(4))
    ident = robocal.identifiability(r, robocal.sample_joints(r, 60, rng=0))
    assert ident.rank < 24   # some MDH errors are redundant for positions, as for any 6R arm


def test_docstring_examples():
    import doctest

    from robocal.calibration import frames
    from robocal.calibration import persistence as io
    from robocal.data import ipa as data_ipa
    from robocal.kinematics import ur
    for module in (ur, frames, io, data_ipa):
        assert doctest.testmod(module).failed == 0
