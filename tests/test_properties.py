"""Properties (hypothesis) of the kinematics, the data, the calibration and the compensation."""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import robocal

KR6, UR10 = robocal.kr6r900(), robocal.ur10()
SETTINGS = settings(max_examples=25, deadline=None)
seeds = st.integers(0, 2**32 - 1)


def joints_within(robot, n_max=8):
    """Strategy: (N, n) joint arrays inside the robot's limits, rad."""
    low, high = robot.limits[:, 0], robot.limits[:, 1]
    unit = arrays(np.float64, st.tuples(st.integers(1, n_max), st.just(robot.n_joints)),
                  elements=st.floats(0.0, 1.0))
    return unit.map(lambda u: low + u * (high - low))


@SETTINGS
@given(q=joints_within(KR6))
def test_kr6_fk_rotations_are_orthonormal_with_determinant_one(q):
    R = KR6.fk(q)[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)


@SETTINGS
@given(q=joints_within(UR10))
def test_ur10_fk_rotations_are_orthonormal_with_determinant_one(q):
    T = UR10.fk(q)
    R = T[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_array_equal(T[:, 3], np.broadcast_to([0.0, 0.0, 0.0, 1.0], (len(q), 4)))


@SETTINGS
@given(seed=seeds, errors=arrays(np.float64, (6, 4), elements=st.floats(-1e-2, 1e-2)))
def test_fk_rotations_stay_orthonormal_with_errors(seed, errors):
    robot = KR6.with_errors(errors)
    R = robot.fk(robocal.sample_joints(KR6, 4, rng=seed))[:, :3, :3]
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)


@SETTINGS
@given(seed=seeds, n=st.integers(1, 20))
def test_zero_errors_and_zero_noise_give_identical_ideal_and_measured(seed, n):
    zero = KR6.with_errors(np.zeros((6, 4)))
    data = robocal.make_dataset(KR6, zero, n, rng=seed, noise=0)
    np.testing.assert_array_equal(data.ideal, data.measured)
    np.testing.assert_array_equal(data.error, 0.0)


@SETTINGS
@given(seed=seeds, n_links=st.integers(1, 4))
def test_planar_zero_errors_give_identical_ideal_and_measured(seed, n_links):
    lin = robocal.kinematics.linear_data(n_links, 5, rng=seed, error_scale=0.0)
    np.testing.assert_allclose(lin.ideal, lin.measured, atol=0)
    art = robocal.kinematics.articulated_data(n_links, 5, rng=seed, length_error=0.0, angle_error=0.0)
    np.testing.assert_allclose(art.ideal, art.measured, atol=1e-12)


@settings(max_examples=10, deadline=None)
@given(seed=seeds)
def test_lm_on_noise_free_nominal_data_returns_the_nominal_robot(seed):
    q = robocal.sample_joints(KR6, 30, rng=seed)
    res = robocal.calibrate(KR6, q, KR6.fk(q), method="lm")
    np.testing.assert_allclose(res.errors, 0.0, atol=1e-9)
    np.testing.assert_allclose(res.robot.mdh, KR6.mdh, atol=1e-9)
    assert res.train_mse < 1e-16


class NominalModel:
    """A model whose prediction is the nominal forward kinematics."""

    def __init__(self, robot):
        self.robot = robot

    def predict(self, q):
        return self.robot.fk(q)[..., :3, 3]


@SETTINGS
@given(q=joints_within(KR6, n_max=5))
def test_compensating_the_identity_model_is_the_identity(q):
    out = robocal.compensate(NominalModel(KR6), KR6, q)
    np.testing.assert_array_equal(out, q)          # already on target: no step at all


@SETTINGS
@given(q=joints_within(UR10, n_max=5))
def test_compensating_the_identity_model_is_the_identity_ur10(q):
    np.testing.assert_array_equal(robocal.compensate(NominalModel(UR10), UR10, q), q)
