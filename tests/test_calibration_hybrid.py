"""The "hybrid" calibration: LM geometry + a network on the LM residual (mm, rad)."""
import numpy as np
import pytest

import robocal
from robocal import HybridCalibrationResult
from robocal.calibration import reregister_base

ROBOT = robocal.kr6r900()
TRUE = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1))
FAST = {"epochs": 60, "hidden": (32, 32)}


def bend(q):
    """A smooth, non-geometric joint-dependent displacement, mm (up to ~1 mm)."""
    return np.stack([0.6 * np.sin(q[:, 1]) * np.cos(q[:, 2]),
                     0.4 * np.sin(q[:, 0] + q[:, 2]),
                     0.5 * np.cos(q[:, 1] + q[:, 2])], axis=1)


@pytest.fixture(scope="module")
def data():
    q = robocal.sample_joints(ROBOT, 400, rng=2)
    noise = np.random.default_rng(3).normal(0, 0.01, (400, 3))
    measured = TRUE.fk(q)[:, :3, 3] + bend(q) + noise
    return q[:300], measured[:300], q[300:], measured[300:]


@pytest.fixture(scope="module")
def result(data):
    q, m, _, _ = data
    return robocal.calibrate(ROBOT, q, m, method="hybrid", rng=0, **FAST)


def rms(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))))


def test_beats_lm_on_non_geometric_error(data, result):
    _, _, qt, mt = data
    lm = robocal.calibrate(ROBOT, data[0], data[1], method="lm")
    lm_rms, hybrid_rms = rms(lm.predict(qt), mt), rms(result.predict(qt), mt)
    assert lm_rms > 0.15                       # LM cannot explain the bend
    assert hybrid_rms < 0.6 * lm_rms
    assert rms(result.parametric.predict(qt), lm.predict(qt)) < 1e-9   # same LM step


def test_result_fields(data, result):
    assert isinstance(result, HybridCalibrationResult)
    assert result.method == "hybrid" and result.parametric.method == "lm"
    assert result.robot is result.parametric.robot
    assert result.nominal is ROBOT
    assert result.seconds > 0
    assert len(result.history["train_mse"]) == FAST["epochs"]
    assert result.train_mse < result.history["lm_train_mse"][0]
    q = data[2][:4]
    assert result.predict(q).shape == (4, 3)
    assert result.predict(q[None]).shape == (1, 4, 3)
    np.testing.assert_allclose(result.predict(q),
                               result.parametric.predict(q) + result.residual(q), atol=1e-9)


def test_same_seed_same_numbers(data):
    q, m = data[0][:120], data[1][:120]
    a = robocal.calibrate(ROBOT, q, m, method="hybrid", rng=5, epochs=5)
    b = robocal.calibrate(ROBOT, q, m, method="hybrid", rng=5, epochs=5)
    c = robocal.calibrate(ROBOT, q, m, method="hybrid", rng=6, epochs=5)
    np.testing.assert_array_equal(a.predict(data[2]), b.predict(data[2]))
    np.testing.assert_array_equal(a.history["train_mse"], b.history["train_mse"])
    assert not np.array_equal(a.predict(data[2]), c.predict(data[2]))


def test_does_not_mutate_inputs(data):
    q, m = data[0][:120].copy(), data[1][:120].copy()
    mdh, base = ROBOT.mdh.copy(), ROBOT.base.copy()
    robocal.calibrate(ROBOT, q, m, method="hybrid", rng=0, epochs=3)
    np.testing.assert_array_equal(ROBOT.mdh, mdh)
    np.testing.assert_array_equal(ROBOT.base, base)
    np.testing.assert_array_equal(q, data[0][:120])
    np.testing.assert_array_equal(m, data[1][:120])


def test_estimated_frames(data):
    q, m = data[0][:150], data[1][:150]
    T = robocal.xyzrpy_to_pose(np.array([1500.0, -300.0, 200.0, 0.1, -0.2, 0.3]))
    moved = m @ T[:3, :3].T + T[:3, 3]
    res = robocal.calibrate(ROBOT, q, moved, method="hybrid", rng=0, base="estimate",
                            tool="estimate", epochs=20)
    lm = robocal.calibrate(ROBOT, q, moved, method="lm", base="estimate", tool="estimate")
    assert rms(res.predict(data[2]), data[3] @ T[:3, :3].T + T[:3, 3]) < \
        rms(lm.predict(data[2]), data[3] @ T[:3, :3].T + T[:3, 3])


def test_reregister_base_recovers_a_moved_frame(data, result):
    _, _, qt, mt = data
    T = robocal.xyzrpy_to_pose(np.array([-800.0, 250.0, 40.0, 0.05, 0.3, -1.2]))
    target = result.predict(qt) @ T[:3, :3].T + T[:3, 3]
    moved = reregister_base(result, qt[:5], target[:5])
    np.testing.assert_allclose(moved.predict(qt), target, atol=1e-6)
    np.testing.assert_allclose(moved.frame, T, atol=1e-9)
    np.testing.assert_allclose(moved.residual(qt), result.residual(qt) @ T[:3, :3].T,
                               atol=1e-9)
    lm = reregister_base(result.parametric, qt[:5], mt[:5] @ T[:3, :3].T + T[:3, 3])
    assert lm.method == "lm" and lm.predict(qt).shape == mt.shape
    np.testing.assert_array_equal(result.frame, np.eye(4))   # the original is unchanged


def test_reregister_bad_input(result, data):
    qt = data[2]
    with pytest.raises(ValueError, match="q, measured"):
        reregister_base(result, qt[:2], data[3][:2])
    bad = data[3][:5].copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"rows \[3\]"):
        reregister_base(result, qt[:5], bad)
    with pytest.raises(ValueError, match="result"):
        reregister_base(object(), qt[:5], data[3][:5])


def test_bad_input_like_the_other_methods(data):
    q, m = data[0][:50], data[1][:50].copy()
    m[7] = np.inf
    with pytest.raises(ValueError, match=r"rows \[7\]"):
        robocal.calibrate(ROBOT, q, m, method="hybrid", rng=0, epochs=2)
    with pytest.raises(ValueError, match="unknown"):
        robocal.calibrate(ROBOT, q, data[1][:50], method="hybrid", rng=0, epochs=2, colour=1)
    with pytest.raises(ValueError, match="inputs"):
        robocal.calibrate(ROBOT, q, data[1][:50], method="hybrid", rng=0, inputs="temperature")
    # the choice of the one hybrid: fixed or cv, and an option of "hybrid" only
    with pytest.raises(ValueError, match=r"^select: expected one of \['fixed', 'cv'\]"):
        robocal.calibrate(ROBOT, q, data[1][:50], method="hybrid", select="auto")
    with pytest.raises(ValueError, match=r"^select: an option of method 'hybrid'"):
        robocal.calibrate(ROBOT, q, data[1][:50], method="lm", select="cv")
    with pytest.raises(ValueError, match=r"^options: .*'epochz'.* for method 'hybrid_cv'"):
        robocal.calibrate(ROBOT, q, data[1][:50], method="hybrid", select="cv", epochz=2)


def test_compensation_uses_the_hybrid_model(result, data):
    qn = data[2][:5]
    targets = ROBOT.fk(qn)[:, :3, 3]
    cmd = result.compensate(qn, targets)
    assert rms(result.predict(cmd), targets) < 1e-3
