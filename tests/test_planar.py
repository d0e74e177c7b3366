"""Planar linear and articulated robots: golden values, properties, bad input."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from robocal.kinematics import planar as P

PI = np.pi


# ------------------------------------------------------------------ golden values

def test_linear_golden():
    d = [10.0, 20.0, 5.0, 7.0]
    off = [[1.0, 2.0], [0.5, -1.0], [0.0, 0.0], [-2.0, 1.0]]
    assert P.linear_ideal_position(d).tolist() == [15.0, 27.0]
    np.testing.assert_allclose(P.linear_measured_position(d, off), [14.5, 29.0])
    np.testing.assert_allclose(P.linear_joint_positions(d),
                               [[0, 0], [10, 0], [10, 20], [15, 20], [15, 27]])
    np.testing.assert_allclose(P.linear_joint_positions(d, off),
                               [[0, 0], [11, 2], [11.5, 21], [16.5, 21], [14.5, 29]])


def test_articulated_golden_eq1():
    np.testing.assert_allclose(P.articulated_ideal_position([PI / 2, -PI / 2], [100.0, 50.0]),
                               [50.0, 100.0], atol=1e-12)
    s3 = np.sqrt(3) / 2
    np.testing.assert_allclose(P.articulated_ideal_position([PI / 6] * 3, [1.0, 1.0, 1.0]),
                               [s3 + 0.5, 0.5 + s3 + 1.0], atol=1e-12)


def test_articulated_golden_eq2_3_sums_joint_errors():
    # dtheta_2 = +90 deg turns link 2 from +x (ideal) to +y; dl changes both lengths
    p = P.articulated_measured_position([PI / 2, -PI / 2], [100.0, 50.0], [1.0, -2.0],
                                        [0.0, PI / 2])
    np.testing.assert_allclose(p, [0.0, 149.0], atol=1e-12)
    # an error of joint 1 rotates every later link too (sum over j <= i of theta_j + dtheta_j)
    p = P.articulated_measured_position([0.0, 0.0], [1.0, 1.0], [0.0, 0.0], [PI / 2, 0.0])
    np.testing.assert_allclose(p, [0.0, 2.0], atol=1e-12)


def test_robot_classes_agree_with_functions():
    robot = P.ArticulatedPlanarRobot(lengths=[100.0, 80.0, 60.0], dlengths=[0.5, -0.2, 0.1],
                                     dtheta=[1e-3, -2e-3, 5e-4])
    q = robot.sample_joints(7, rng=0)
    np.testing.assert_allclose(robot.measured(q), P.articulated_measured_position(
        q, robot.lengths, robot.dlengths, robot.dtheta))
    np.testing.assert_allclose(robot.joint_positions(q, measured=True)[:, -1], robot.measured(q))
    np.testing.assert_allclose(robot.joint_positions(q)[:, -1], robot.ideal(q))
    assert np.all((q >= 0) & (q <= PI / 2))


# ------------------------------------------------------------------ properties

angles = hnp.arrays(float, st.tuples(st.integers(1, 5), st.integers(1, 6)),
                    elements=st.floats(-PI, PI))


@settings(max_examples=50, deadline=None)
@given(angles, st.floats(10.0, 500.0))
def test_zero_errors_measured_equals_ideal(theta, length):
    n = theta.shape[1]
    lengths = np.full(n, length)
    zero = np.zeros(n)
    np.testing.assert_allclose(P.articulated_measured_position(theta, lengths, zero, zero),
                               P.articulated_ideal_position(theta, lengths), atol=1e-9)
    d = np.abs(theta) * length
    np.testing.assert_allclose(P.linear_measured_position(d, np.zeros((n, 2))),
                               P.linear_ideal_position(d))


@settings(max_examples=50, deadline=None)
@given(angles, st.integers(0, 10_000))
def test_batched_equals_looped(theta, seed):
    n = theta.shape[1]
    rng = np.random.default_rng(seed)
    lengths, dl, dt = rng.uniform(50, 300, n), rng.normal(0, 1, n), rng.normal(0, 1e-2, n)
    batched = P.articulated_measured_position(theta, lengths, dl, dt)
    looped = np.array([P.articulated_measured_position(t, lengths, dl, dt) for t in theta])
    np.testing.assert_allclose(batched, looped, atol=1e-9)
    joints = P.articulated_joint_positions(theta[None], lengths, dl, dt)  # extra batch axis
    np.testing.assert_allclose(joints[0, :, -1], batched, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(angles, st.floats(-PI, PI))
def test_first_joint_error_rotates_whole_arm(theta, alpha):
    n = theta.shape[1]
    lengths = np.linspace(100, 200, n)
    p = P.articulated_ideal_position(theta, lengths)
    rot = np.array([[np.cos(alpha), -np.sin(alpha)], [np.sin(alpha), np.cos(alpha)]])
    dt = np.zeros(n)
    dt[0] = alpha
    np.testing.assert_allclose(P.articulated_measured_position(theta, lengths, np.zeros(n), dt),
                               p @ rot.T, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 6), st.integers(0, 10_000))
def test_linear_error_is_constant(n, seed):
    data = P.linear_data(n, 50, rng=seed, error_scale=2.0)
    np.testing.assert_allclose(data.error, np.broadcast_to(data.robot.offsets.sum(0), (50, 2)),
                               atol=1e-9)
    lo, hi = data.robot.stroke[0]
    assert np.all((data.joints >= lo) & (data.joints <= hi))


# ------------------------------------------------------------------ generators

def test_generators_seeded_and_explicit():
    a = P.articulated_data(4, 20, rng=3)
    b = P.articulated_data(4, 20, rng=3)
    np.testing.assert_array_equal(a.measured, b.measured)
    c = P.articulated_data(4, 20, rng=4)
    assert not np.allclose(a.measured, c.measured)
    given_ = P.articulated_data(2, 5, rng=0, dlengths=[1.0, 2.0], dtheta=[0.0, 0.0])
    assert given_.robot.dlengths.tolist() == [1.0, 2.0]
    lin = P.linear_data(2, 5, rng=0, offsets=[[1.0, 0.0], [0.0, 1.0]])
    np.testing.assert_allclose(lin.error, [[1.0, 1.0]] * 5)


def test_error_scale_controls_magnitude():
    small = P.random_articulated_robot(6, rng=1, length_error=0.0, angle_error=0.0)
    assert np.all(small.dlengths == 0) and np.all(small.dtheta == 0)
    big = P.random_linear_robot(500, rng=1, error_scale=3.0)
    assert abs(big.offsets.std() - 3.0) < 0.3


# ------------------------------------------------------------------ bad input

@pytest.mark.parametrize("call, name", [
    (lambda: P.random_linear_robot(0), "n_links"),
    (lambda: P.articulated_data(0, 10), "n_links"),
    (lambda: P.linear_data(2, 0), "n_samples"),
    (lambda: P.articulated_ideal_position([0.1, 0.2], [1.0, 1.0, 1.0]), "theta"),
    (lambda: P.articulated_ideal_position([0.1], []), "lengths"),
    (lambda: P.articulated_measured_position([0.1, 0.2], [1.0, 1.0], [0.0], [0.0, 0.0]),
     "dlengths"),
    (lambda: P.articulated_measured_position([[0.1, 0.2], [0.0, np.nan]], [1.0, 1.0], [0.0, 0.0],
                                             [0.0, 0.0]), "theta"),
    (lambda: P.linear_measured_position([1.0, 2.0], [[0.0, 0.0]]), "offsets"),
    (lambda: P.linear_ideal_position([1.0, np.inf]), "d"),
    (lambda: P.LinearPlanarRobot(offsets=[[0.0, 0.0, 0.0]]), "offsets"),
    (lambda: P.ArticulatedPlanarRobot(lengths=[1.0], angle_range=(1.0, 0.0)), "angle_range"),
    (lambda: P.random_articulated_robot(2, angle_error=-1.0), "angle_error"),
    (lambda: P.random_articulated_robot(3, length=[1.0, 2.0]), "length"),
])
def test_bad_input_names_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_nan_rows_reported():
    with pytest.raises(ValueError, match=r"rows \[1\]"):
        P.articulated_ideal_position([[0.0, 0.0], [np.nan, 0.0]], [1.0, 1.0])


# ------------------------------------------------------------------ correction baselines

def test_correction_baselines_linear_offset_is_exact():
    robot = P.LinearPlanarRobot(offsets=[[1.0, -2.0], [0.5, 0.25]])
    b = P.correction_baselines(P.sample_data(robot, 50, rng=0), P.sample_data(robot, 40, rng=1))
    # the summed offset is (1.5, -1.75): per-coordinate MSE (1.5^2 + 1.75^2) / 2
    assert b["uncorrected"] == pytest.approx((1.5 ** 2 + 1.75 ** 2) / 2, rel=1e-12)
    assert b["constant"] < 1e-24


def test_correction_baselines_articulated_constant_helps_but_not_fully():
    robot = P.random_articulated_robot(3, rng=4, length=200.0, angle_error=np.deg2rad(0.2))
    train, test = P.sample_data(robot, 2000, rng=5), P.sample_data(robot, 2000, rng=6)
    b = P.correction_baselines(train, test)
    # the constant removes the mean error: what is left is the error's spread about its mean
    spread = float(np.mean(test.error.var(axis=0)))
    assert b["constant"] == pytest.approx(spread, rel=0.05)
    assert 0 < b["constant"] < b["uncorrected"]


def test_correction_baselines_bad_input():
    data = P.linear_data(1, 5, rng=0)
    with pytest.raises(ValueError, match="PlanarData"):
        P.correction_baselines(data, data.ideal)
