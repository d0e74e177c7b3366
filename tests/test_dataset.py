"""Virtual robot data: limits respected, noise-free identity, seeds, splits."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import robocal


@pytest.fixture(scope="module")
def robot():
    return robocal.kr6r900()


def test_samples_within_limits_and_box(robot):
    q = robocal.sample_joints(robot, 5000, rng=0)
    assert q.shape == (5000, 6) and robocal.kinematics.within_limits(robot, q).all()
    robocal.kinematics.check_limits(robot, q)
    box = robot.limits.copy()
    box[1] = [-1.0, -0.5]
    box[4] = [0.3, 0.3]  # a fixed joint
    qb = robocal.sample_joints(robot, 1000, rng=1, box=box)
    assert (qb[:, 1] >= -1.0).all() and (qb[:, 1] <= -0.5).all() and (qb[:, 4] == 0.3).all()
    with pytest.raises(ValueError, match="box"):
        robocal.sample_joints(robot, 3, rng=0, box=robot.limits * 2)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_zero_errors_no_noise_identical(seed):
    r = robocal.kr6r900()
    data = robocal.make_dataset(r, r.with_errors(np.zeros((6, 4))), 20, rng=seed, noise=0.0)
    np.testing.assert_array_equal(data.ideal, data.measured)
    assert robocal.kinematics.within_limits(r, data.q).all()


def test_same_seed_same_numbers(robot):
    true = robot.with_errors(robocal.random_errors(robot, rng=7))
    a = robocal.make_dataset(robot, true, 50, rng=3)
    b = robocal.make_dataset(robot, true, 50, rng=3)
    c = robocal.make_dataset(robot, true, 50, rng=4)
    np.testing.assert_array_equal(a.measured, b.measured)
    assert not np.allclose(a.q, c.q)
    np.testing.assert_array_equal(robocal.random_errors(robot, rng=5), robocal.random_errors(robot, rng=5))


def test_noise_level(robot):
    q = robocal.sample_joints(robot, 20000, rng=0)
    data = robocal.make_dataset(robot, robot, q, rng=1)
    noise = data.measured_position - data.ideal_position
    assert np.std(noise) == pytest.approx(robocal.data.TRACKER_NOISE_MM, rel=0.03)
    np.testing.assert_array_equal(data.measured[:, :3, :3], data.ideal[:, :3, :3])
    np.testing.assert_allclose(data.error, noise)


def test_random_errors_scales(robot):
    e = np.stack([robocal.random_errors(robot, rng=i) for i in range(400)])
    assert np.std(e[..., [1, 3]]) == pytest.approx(0.5, rel=0.1)
    assert np.std(e[..., [0, 2]]) == pytest.approx(0.0015, rel=0.1)
    u = robocal.random_errors(robot, rng=0, angle=0.002, length=1.0, distribution="uniform")
    assert np.abs(u[:, [1, 3]]).max() <= 1.0 and np.abs(u[:, [0, 2]]).max() <= 0.002
    with pytest.raises(ValueError, match="distribution"):
        robocal.random_errors(robot, distribution="cauchy")


def test_errors_move_the_flange(robot):
    true = robot.with_errors(robocal.random_errors(robot, rng=2))
    data = robocal.make_dataset(robot, true, 200, rng=0, noise=0.0)
    d = np.linalg.norm(data.error, axis=1)
    assert 0.1 < d.mean() < 10.0


def test_splits(robot):
    data = robocal.make_dataset(robot, robot, 366, rng=0)
    train, test = robocal.train_test_split(data, *robocal.data.PAPER_SPLIT, rng=1)
    assert (len(train), len(test)) == (315, 51)
    rows = {tuple(x) for x in train.q} | {tuple(x) for x in test.q}
    assert len(rows) == 366  # disjoint and complete
    t10, t100 = robocal.train_test_split(data, 10, 100, rng=2)
    assert (len(t10), len(t100)) == (10, 100)
    a, _ = robocal.train_test_split(data, 10, rng=2)
    np.testing.assert_array_equal(a.q, t10.q)
    with pytest.raises(ValueError, match="n_train"):
        robocal.train_test_split(data, 300, 100)


def test_bad_input(robot):
    with pytest.raises(ValueError, match="noise"):
        robocal.make_dataset(robot, robot, 3, noise=-1.0)
    with pytest.raises(ValueError, match="n"):
        robocal.make_dataset(robot, robot, np.zeros((2, 5)))
    q = np.zeros((3, 6))
    q[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"rows \[1\]"):
        robocal.make_dataset(robot, robot, q)


def test_make_train_test_independent(robot):
    true = robot.with_errors(robocal.random_errors(robot, rng=0))
    for n_train in (10, 100, 1000):
        train, test = robocal.data.make_train_test(robot, true, n_train, 500, rng=n_train)
        assert (len(train), len(test)) == (n_train, 500)
        assert not ({tuple(x) for x in train.q} & {tuple(x) for x in test.q})
    a = robocal.data.make_train_test(robot, true, 10, 20, rng=1)
    b = robocal.data.make_train_test(robot, true, 10, 20, rng=1)
    np.testing.assert_array_equal(a[1].measured, b[1].measured)


# --------------------------------------------------------------------------- matched before-calibration error
def test_error_measure_readings():
    d = np.array([[1.0, 2.0, 2.0], [0.0, 0.0, 3.0]])   # |d|^2 = 9, 9
    assert robocal.data.error_measure(d, "per-axis mm^2") == pytest.approx(3.0)
    assert robocal.data.error_measure(d, "per-pose mm^2") == pytest.approx(9.0)
    assert robocal.data.error_measure(d, "RMS mm") == pytest.approx(3.0)
    assert robocal.data.MSE_READINGS == robocal.paper.MSE_UNIT_READINGS
    with pytest.raises(ValueError, match="reading"):
        robocal.data.error_measure(d, "mm")
    with pytest.raises(ValueError, match="diff"):
        robocal.data.error_measure(np.ones((2, 2)))


@pytest.mark.parametrize("reading", robocal.data.MSE_READINGS)
@pytest.mark.parametrize("n, before", [(10, 14.26), (100, 8.96)])
def test_scaled_dataset_hits_the_before_value(robot, reading, n, before):
    errors = robocal.random_errors(robot, rng=3)
    data, true, scale = robocal.data.make_scaled_dataset(robot, errors, n, before, reading, rng=4)
    assert len(data) == n and scale > 0
    assert robocal.data.error_measure(data.error, reading) == pytest.approx(before, rel=1e-9)
    # the true robot is the nominal one with the scaled table, and it made the data (up to the noise)
    np.testing.assert_allclose(true.mdh, robot.mdh + scale * errors, atol=1e-15)
    noise = data.measured_position - true.fk(data.q)[:, :3, 3]
    assert 0.005 < noise.std() < 0.04                      # the 0.018 mm tracker noise
    np.testing.assert_allclose(data.ideal, robot.fk(data.q), atol=1e-12)


def test_scaled_dataset_scale_one_is_make_dataset(robot):
    errors = robocal.random_errors(robot, rng=5)
    plain = robocal.make_dataset(robot, robot.with_errors(errors), 30, rng=6)
    before = robocal.data.error_measure(plain.error)
    data, _, scale = robocal.data.make_scaled_dataset(robot, errors, 30, before, rng=6)
    assert scale == pytest.approx(1.0, rel=1e-9)
    np.testing.assert_allclose(data.measured, plain.measured, atol=1e-9)
    np.testing.assert_array_equal(data.q, plain.q)
    # larger before -> larger scale, same seed -> same numbers
    _, _, s2 = robocal.data.make_scaled_dataset(robot, errors, 30, 4 * before, rng=6)
    _, _, s3 = robocal.data.make_scaled_dataset(robot, errors, 30, 4 * before, rng=6)
    assert s2 > 1.5 and s2 == s3


def test_scaled_dataset_rejects_unreachable(robot):
    errors = robocal.random_errors(robot, rng=7)
    with pytest.raises(ValueError, match="before"):   # below what 0.018 mm noise alone gives
        robocal.data.make_scaled_dataset(robot, errors, 20, 1e-6, rng=0)
    with pytest.raises(ValueError, match="errors"):
        robocal.data.make_scaled_dataset(robot, np.zeros((6, 4)), 20, 1.0, rng=0)
    data, _, _ = robocal.data.make_scaled_dataset(robot, errors, 20, 1e-6, rng=0, noise=0.0)
    assert robocal.data.error_measure(data.error) == pytest.approx(1e-6, rel=1e-9)
