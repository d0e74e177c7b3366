"""Accuracy reports: distance statistics every result gives the same way (mm)."""
import numpy as np
import pytest

import robocal

ROBOT = robocal.kr6r900()
TRUE = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1))


def test_golden_values():
    e = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    r = robocal.accuracy_report(e, np.zeros((4, 3)))
    d = np.array([5.0, 0.0, 1.0, 1.0])
    assert r.n == 4 and r.mean == pytest.approx(d.mean()) and r.max == 5.0
    assert r.rms == pytest.approx(np.sqrt(np.mean(d ** 2)))
    assert r.mse_mm2 == pytest.approx(np.mean(d ** 2))
    assert r.p90 == pytest.approx(np.percentile(d, 90))
    np.testing.assert_allclose(r.bias, [1.0, 1.0, 0.25])
    assert r.ap == pytest.approx(np.sqrt(2.0625))
    spread = np.linalg.norm(e - e.mean(0), axis=1)
    assert r.rp == pytest.approx(spread.mean() + 3 * spread.std())
    assert r.as_dict()["n"] == 4 and len(r.lines("test")) == 3


def test_a_pure_offset_is_all_accuracy_no_scatter():
    m = np.random.default_rng(0).normal(size=(50, 3)) * 100
    r = robocal.accuracy_report(m + [0.3, 0.0, -0.4], m)
    assert r.ap == pytest.approx(0.5) and r.rp == pytest.approx(0.0, abs=1e-12)
    assert r.mean == pytest.approx(0.5) and r.max == pytest.approx(0.5)


@pytest.mark.parametrize("method", ["lm", "nn"])
def test_every_result_reports_itself(method):
    data = robocal.make_dataset(ROBOT, TRUE, 120, rng=2)
    res = robocal.calibrate(ROBOT, data.q, data.measured_position, method=method, rng=0)
    rep = res.report(data.q, data.measured_position)
    want = robocal.position_errors(res.predict(data.q), data.measured_position)
    assert rep.rms == pytest.approx(want["rms"]) and rep.mean == pytest.approx(want["mean"])
    # poses (N, 4, 4) give the same report as their positions
    assert res.report(data.q, data.measured).rms == pytest.approx(rep.rms)


@pytest.mark.parametrize("pred, meas, match", [
    (np.zeros((3, 2)), np.zeros((3, 2)), "predicted: expected positions of shape"),
    (np.zeros((3, 3)), np.zeros((4, 3)), "measured: expected the shape"),
    (np.zeros((0, 3)), np.zeros((0, 3)), "N >= 1"),
    (np.array([[np.nan, 0, 0]]), np.zeros((1, 3)), "predicted: NaN/inf in rows \\[0\\]"),
])
def test_bad_input_is_named(pred, meas, match):
    with pytest.raises(ValueError, match=match):
        robocal.accuracy_report(pred, meas)
