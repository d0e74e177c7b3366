"""Compensation: joint commands that make the modelled robot land on its targets."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import robocal
from robocal import compensate
from robocal.kinematics import joint_jacobian

ROBOT = robocal.kr6r900()
TRUE = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1))
# a workspace away from the wrist (q5 = 0) and elbow singularities
BOX = robocal.deg2rad([[-150, 150], [-150, -30], [10, 140], [-160, 160], [20, 110], [-300, 300]])


class TrueModel:
    """A "calibration" that knows the real robot exactly."""

    def __init__(self, robot):
        self.robot = robot

    def predict(self, q):
        return self.robot.fk(q)[..., :3, 3]


def positions(robot, q):
    return robot.fk(q)[..., :3, 3]


def test_position_rows_match_finite_differences():
    q = robocal.sample_joints(ROBOT, 6, rng=0)
    h = 1e-6
    fd = np.stack([(positions(ROBOT, q + h * e) - positions(ROBOT, q - h * e)) / (2 * h)
                   for e in np.eye(6)], axis=-1)
    np.testing.assert_allclose(joint_jacobian(ROBOT, q)[:, :3], fd, atol=1e-6)


def test_angular_rows_match_finite_differences():
    q = robocal.sample_joints(ROBOT, 4, rng=1)
    h = 1e-6
    R = ROBOT.fk(q)[:, :3, :3]
    cols = []
    for e in np.eye(6):
        dR = (ROBOT.fk(q + h * e)[:, :3, :3] - ROBOT.fk(q - h * e)[:, :3, :3]) / (2 * h)
        S = dR @ np.swapaxes(R, 1, 2)                   # skew matrix of the angular velocity
        cols.append(np.stack([S[:, 2, 1], S[:, 0, 2], S[:, 1, 0]], axis=-1))
    np.testing.assert_allclose(joint_jacobian(ROBOT, q)[:, 3:], np.stack(cols, -1), atol=1e-8)


def test_round_trip_on_a_known_map():
    q = robocal.sample_joints(ROBOT, 50, rng=2, box=BOX)
    targets = positions(ROBOT, q)
    q_cmd = compensate(TrueModel(TRUE), ROBOT, q)
    assert np.abs(positions(TRUE, q_cmd) - targets).max() < 1e-6
    naive = np.linalg.norm(positions(TRUE, q) - targets, axis=1)
    assert naive.mean() > 0.3                             # there was something to correct


def test_keep_holds_the_nominal_orientation():
    q = robocal.sample_joints(ROBOT, 20, rng=3, box=BOX)
    keep = compensate(TrueModel(TRUE), ROBOT, q)
    free = compensate(TrueModel(TRUE), ROBOT, q, orientation="free")
    R0 = ROBOT.fk(q)[:, :3, :3]
    tilt = {k: np.abs(ROBOT.fk(v)[:, :3, :3] - R0).max() for k, v in
            {"keep": keep, "free": free}.items()}
    assert tilt["keep"] < 1e-7 < 1e-4 < tilt["free"]
    assert np.abs(positions(TRUE, free) - positions(ROBOT, q)).max() < 1e-6


def test_explicit_targets_and_identity_model():
    q = robocal.sample_joints(ROBOT, 10, rng=4, box=BOX)
    # the nominal model as its own calibration: nothing to change
    np.testing.assert_allclose(compensate(TrueModel(ROBOT), ROBOT, q), q, atol=1e-12)
    shifted = positions(ROBOT, q) + np.array([0.5, -0.3, 0.2])
    q_cmd = compensate(TrueModel(ROBOT), ROBOT, q, shifted)
    assert np.abs(positions(ROBOT, q_cmd) - shifted).max() < 1e-6


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_round_trip_property(seed):
    rng = np.random.default_rng(seed)
    true = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=rng))
    q = robocal.sample_joints(ROBOT, 5, rng=rng, box=BOX)
    q_cmd = compensate(TrueModel(true), ROBOT, q)
    assert np.abs(positions(true, q_cmd) - positions(ROBOT, q)).max() < 1e-6


def test_works_with_parametric_results():
    data = robocal.make_dataset(ROBOT, TRUE, 60, rng=5, noise=0.0)
    res = robocal.calibrate(ROBOT, data.q, data.measured_position)
    q = robocal.sample_joints(ROBOT, 10, rng=6, box=BOX)
    q_cmd = compensate(res, ROBOT, q)
    assert np.abs(positions(TRUE, q_cmd) - positions(ROBOT, q)).max() < 1e-5


def test_nn_result_offers_compensate():
    data = robocal.make_dataset(ROBOT, TRUE, 80, rng=7)
    res = robocal.calibrate(ROBOT, data.q, data.measured_position, method="nn", rng=0, epochs=20)
    q = robocal.sample_joints(ROBOT, 5, rng=8, box=BOX)
    q_cmd = res.compensate(q)
    assert np.abs(res.predict(q_cmd) - positions(ROBOT, q)).max() < 1e-6
    np.testing.assert_array_equal(q_cmd, compensate(res, ROBOT, q))


def test_does_not_mutate_inputs():
    q = robocal.sample_joints(ROBOT, 3, rng=9, box=BOX)
    q0 = q.copy()
    compensate(TrueModel(TRUE), ROBOT, q)
    np.testing.assert_array_equal(q, q0)


def test_bad_input():
    q = robocal.sample_joints(ROBOT, 4, rng=10, box=BOX)
    model = TrueModel(TRUE)
    with pytest.raises(ValueError, match="model"):
        compensate(object(), ROBOT, q)
    bad = q.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"q_nominal.*2"):
        compensate(model, ROBOT, bad)
    with pytest.raises(ValueError, match="q_nominal"):
        compensate(model, ROBOT, q[:, :5])
    with pytest.raises(ValueError, match="targets"):
        compensate(model, ROBOT, q, np.zeros((3, 3)))
    t = positions(ROBOT, q)
    t[1] = np.inf
    with pytest.raises(ValueError, match=r"targets.*\[1\]"):
        compensate(model, ROBOT, q, t)
    with pytest.raises(ValueError, match="orientation"):
        compensate(model, ROBOT, q, orientation="tool")
    with pytest.raises(ValueError, match="iterations"):
        compensate(model, ROBOT, q, iterations=0)


@pytest.mark.parametrize("method", ["lm", "frames", "geometric", "hybrid_cv"])
def test_compensation_in_the_tracker_frame(method):
    """With estimated frames the commands land on targets given in the tracker's frame."""
    nominal = robocal.kr6r900()
    true = nominal.with_errors(robocal.random_errors(nominal, rng=3))
    tracker = robocal.xyzrpy_to_pose([2500.0, -800.0, 400.0, 0.1, -0.2, 2.0])
    probe = np.eye(4)
    probe[:3, 3] = [10.0, -5.0, 90.0]
    seen = robocal.calibration.apply_frames(true, tracker, probe[:3, 3])
    q = robocal.sample_joints(nominal, 150, rng=4)
    measured = seen.fk(q)[:, :3, 3]
    kw = {} if method == "frames" else {"base": "estimate", "tool": "estimate"}
    if method == "hybrid_cv":
        kw.update(harmonics=[2], networks=())
    res = robocal.calibrate(nominal, q, measured, method=method, **kw)
    q_new = robocal.sample_joints(nominal, 40, rng=5)
    # default targets: where the framed nominal model puts q_new, in the tracker frame
    targets = res.nominal.fk(q_new)[:, :3, 3]
    cmd = res.compensate(q_new)
    reach = np.linalg.norm(res.predict(cmd) - targets, axis=1)
    assert reach.max() < 1e-6
    assert np.median(np.abs(cmd - q_new)) < 0.02    # a correction, not another configuration
    cmd2 = res.compensate(q_new, targets)
    np.testing.assert_allclose(cmd2, cmd, atol=1e-9)
