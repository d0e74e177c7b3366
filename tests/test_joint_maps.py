"""Joint error maps: the Fourier series of each joint's angle error (mm, rad)."""
import numpy as np
import pytest

import robocal
from robocal.calibration.joint_maps import max_harmonics

ROBOT = robocal.kr6r900()


def true_map(harmonics=6, scale=3e-4, rng=0):
    """A random map of ~0.3 mrad per harmonic on joints 1-3."""
    c = np.zeros((6, harmonics, 2))
    c[:3] = np.random.default_rng(rng).normal(0, scale, (3, harmonics, 2))
    return robocal.calibration.JointMap(c)


def rms(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))))


def test_joint_error_golden():
    c = np.zeros((1, 2, 2))
    c[0, 0, 0], c[0, 1, 1] = 1e-3, 2e-3                  # 1 mrad sin(q) + 2 mrad cos(2q)
    q = np.array([[np.pi / 2], [0.0]])
    np.testing.assert_allclose(robocal.calibration.joint_error(c, q), [[1e-3 - 2e-3], [2e-3]], atol=1e-15)


def test_design_matches_finite_differences():
    q = robocal.sample_joints(ROBOT, 5, rng=1)
    A = robocal.calibration.joint_map_design(ROBOT, q, 3)             # (5, 3, 36)
    c0 = np.zeros((6, 3, 2))
    for col in (0, 7, 20, 35):
        c = c0.copy().reshape(-1)
        c[col] = 1e-7
        shift = robocal.calibration.JointMap(c.reshape(6, 3, 2)).predict(ROBOT, q) - ROBOT.fk(q)[:, :3, 3]
        np.testing.assert_allclose(shift / 1e-7, A[:, :, col], rtol=1e-4, atol=1e-4)


def test_perturb_fit_recover():
    q = robocal.sample_joints(ROBOT, 500, rng=2)
    true = true_map()
    fit = robocal.calibration.fit_joint_map(ROBOT, q, true.predict(ROBOT, q), harmonics=6, ridge=0.0)
    assert np.abs(fit.coefficients - true.coefficients).max() < 2e-6      # rad, of ~3e-4
    qt = robocal.sample_joints(ROBOT, 200, rng=3)
    assert rms(fit.predict(ROBOT, qt), true.predict(ROBOT, qt)) < 1e-3     # mm


def test_select_harmonics_finds_the_map_and_refuses_noise():
    q = robocal.sample_joints(ROBOT, 600, rng=4)
    noise = np.random.default_rng(5).normal(0, 0.01, (600, 3))
    mapped = true_map().predict(ROBOT, q) + noise
    assert robocal.calibration.select_harmonics(ROBOT, q, mapped) >= 6
    assert robocal.calibration.select_harmonics(ROBOT, q, ROBOT.fk(q)[:, :3, 3] + noise) <= 2


def test_max_harmonics():
    assert max_harmonics(2218, 6) == 32
    assert max_harmonics(100, 6) == 6
    assert max_harmonics(10, 6) == 0


def test_hybrid_uses_the_map():
    true = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1))
    q = robocal.sample_joints(ROBOT, 700, rng=6)
    m = true_map().predict(true, q) + np.random.default_rng(7).normal(0, 0.01, (700, 3))
    fast = dict(epochs=20, hidden=(16,))
    res = robocal.calibrate(ROBOT, q[:600], m[:600], method="hybrid", rng=0, **fast)
    plain = robocal.calibrate(ROBOT, q[:600], m[:600], method="hybrid", rng=0, harmonics=0,
                              **fast)
    assert res.info["harmonics"] >= 6 and plain.joint_map is None
    lm_rms = rms(res.parametric.predict(q[600:]), m[600:])
    # LM first takes the map's geometric-looking part, so the map alone leaves ~0.2 mm of 0.68
    assert rms(res.predict_map(q[600:]), m[600:]) < 0.4 * lm_rms
    assert rms(res.predict(q[600:]), m[600:]) < 0.3 * rms(plain.predict(q[600:]), m[600:])
    np.testing.assert_allclose(plain.predict_map(q[:5]), plain.parametric.predict(q[:5]),
                               atol=1e-9)
    np.testing.assert_allclose(res.predict(q[:5]), res.parametric.predict(q[:5])
                               + res.residual(q[:5]), atol=1e-9)


@pytest.mark.parametrize("kwargs, match", [
    (dict(harmonics=0), "harmonics: expected an integer >= 1"),
    (dict(harmonics=2.5), "harmonics"),
    (dict(harmonics=True), "harmonics"),
    (dict(harmonics=2, ridge=-1.0), "ridge"),
    (dict(harmonics=2, ridge=np.nan), "ridge"),
])
def test_bad_options(kwargs, match):
    q = robocal.sample_joints(ROBOT, 50, rng=8)
    with pytest.raises(ValueError, match=match):
        robocal.calibration.fit_joint_map(ROBOT, q, ROBOT.fk(q)[:, :3, 3], **kwargs)


def test_bad_measured():
    q = robocal.sample_joints(ROBOT, 50, rng=9)
    p = ROBOT.fk(q)[:, :3, 3]
    for fit in (robocal.calibration.fit_joint_map, robocal.calibration.select_harmonics):
        with pytest.raises(ValueError, match=r"measured: expected positions \(50, 3\) mm, got shape "
                                             r"\(3, 50\) \(transposed\? pass measured.T\)"):
            fit(ROBOT, q, p.T)
    with pytest.raises(ValueError, match=r"rows \[7\]"):
        robocal.calibration.select_harmonics(ROBOT, q, np.where(np.arange(50)[:, None] == 7, np.nan, p))
    bad = p.copy()
    bad[7, 1] = np.nan
    with pytest.raises(ValueError, match=r"rows \[7\]"):
        robocal.calibration.fit_joint_map(ROBOT, q, bad)
    with pytest.raises(ValueError, match="metres"):
        robocal.calibration.fit_joint_map(ROBOT, q, p / 1000)
    with pytest.raises(ValueError, match="harmonics"):
        robocal.calibrate(ROBOT, q, p, method="hybrid", harmonics="many", epochs=2)


def test_map_does_not_mutate_inputs():
    q = robocal.sample_joints(ROBOT, 60, rng=10)
    p = true_map().predict(ROBOT, q)
    q0, p0, mdh0 = q.copy(), p.copy(), ROBOT.mdh.copy()
    robocal.calibration.fit_joint_map(ROBOT, q, p, harmonics=2)
    np.testing.assert_array_equal(q, q0)
    np.testing.assert_array_equal(p, p0)
    np.testing.assert_array_equal(ROBOT.mdh, mdh0)
