"""Base/tool frame estimation: exact recovery, analytic Jacobian, robust fit, uncertainties."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import robocal
from robocal import ur10
from robocal.calibration import frames as F
from robocal.calibration import make_problem

TRUE_TOOL = np.array([1.5, -2.0, 109.0])


def true_base():
    B = np.eye(4)
    B[:3, :3] = F.rotvec_to_rotation([0.3, -1.2, 2.0])
    B[:3, 3] = [2500.0, -1000.0, 300.0]
    return B


def synthetic(n=200, noise=0.0, rng=1):
    r = ur10()
    rng = np.random.default_rng(rng)
    q = rng.uniform(-3, 3, (n, 6))
    m = F.probe_positions(r.fk(q), true_base(), TRUE_TOOL) + rng.normal(0, noise, (n, 3))
    return r, q, m


def test_kabsch_recovers_rigid_motion():
    rng = np.random.default_rng(0)
    p = rng.normal(0, 500, (30, 3))
    B = true_base()
    T = F.kabsch(p, p @ B[:3, :3].T + B[:3, 3])
    np.testing.assert_allclose(T, B, atol=1e-9)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="points"):
        F.kabsch(p[:, :2], p[:, :2])


def test_rotation_helpers():
    w = np.array([0.2, -0.4, 0.9])
    R = F.rotvec_to_rotation(w)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(R @ w, w, atol=1e-14)          # the axis is fixed
    np.testing.assert_allclose(F.skew(w) @ [1.0, 2, 3], np.cross(w, [1.0, 2, 3]))


def test_analytic_jacobian_matches_finite_differences():
    r, q, _ = synthetic(20)
    flange = r.fk(q)
    R0 = true_base()[:3, :3]
    x = np.array([0.1, -0.2, 0.3, 10.0, 20.0, 30.0, 1.0, 2.0, 100.0])

    def res(x):
        b, t = F._unpack(x, R0)
        return F.probe_positions(flange, b, t).ravel()

    h = 1e-6
    num = np.stack([(res(x + e) - res(x - e)) / (2 * h) for e in np.eye(9) * h], axis=1)
    np.testing.assert_allclose(F._jacobian(x, R0, flange), num, atol=1e-5)


def test_noise_free_recovery():
    r, q, m = synthetic()
    fit = robocal.estimate_frames(r, q, m)
    np.testing.assert_allclose(fit.base, true_base(), atol=1e-9)
    np.testing.assert_allclose(fit.tool, TRUE_TOOL, atol=1e-9)
    assert fit.rms < 1e-9 and fit.outliers.size == 0
    # the start alone (Kabsch + linear tool) is already close
    b0, t0 = F.initial_frames(r.fk(q), m)
    assert np.abs(t0 - TRUE_TOOL).max() < 1e-6


def test_uncertainty_matches_scatter():
    """covariance = s^2 (J^T J)^-1: its std agrees with the spread over noise draws."""
    fits = [robocal.estimate_frames(*synthetic(150, 0.05, rng=s)) for s in range(30)]
    tools = np.array([f.tool for f in fits])
    scatter = tools.std(axis=0, ddof=1)
    predicted = np.mean([f.std[6:] for f in fits], axis=0)
    np.testing.assert_allclose(scatter, predicted, rtol=0.5)
    assert abs(fits[0].sigma - 0.05) < 0.01                     # per-axis noise, mm
    assert fits[0].covariance.shape == (9, 9)


def test_robust_fit_with_gross_outliers():
    r, q, m = synthetic(600, 0.02, rng=4)
    rng = np.random.default_rng(5)
    bad = rng.choice(len(m), 6, replace=False)                 # 1 % gross outliers
    m = m.copy()
    m[bad] += rng.choice([-1, 1], (6, 3)) * rng.uniform(20, 60, (6, 3))
    clean = robocal.estimate_frames(r, np.delete(q, bad, 0), np.delete(m, bad, 0))
    plain = robocal.estimate_frames(r, q, m)
    robust = robocal.estimate_frames(r, q, m, loss="soft_l1")
    err = {k: np.abs(f.tool - TRUE_TOOL).max() for k, f in
           (("clean", clean), ("plain", plain), ("robust", robust))}
    assert err["robust"] < 3 * max(err["clean"], 5 * clean.std[6:].max())
    assert err["plain"] > 3 * err["robust"]
    assert set(bad) <= set(robust.outliers) and len(robust.outliers) <= len(bad) + 2
    assert robust.sigma == pytest.approx(0.02, rel=0.2)
    resid = np.delete(robust.distances, bad)
    assert np.sqrt(np.mean(resid ** 2)) < 0.05                 # noise floor: sqrt(3) * 0.02


def test_fit_frames_registry_signature_and_apply():
    r, q, m = synthetic(100)
    problem = make_problem(r, q[:80], m[:80], q[80:], m[80:])
    fit = F.fit_frames(problem, None)
    assert fit.errors.shape == (6, 4) and not fit.errors.any()
    assert fit.parameters == F.FRAME_PARAMETERS
    framed = robocal.calibration.apply_frames(r, fit.info["base"], fit.info["tool"])
    np.testing.assert_allclose(framed.fk(q)[:, :3, 3], m, atol=1e-8)
    assert fit.history["train_mse"][-1] < 1e-16 and fit.history["val_mse"][-1] < 1e-16


def test_inputs_are_not_mutated_and_bad_input():
    r, q, m = synthetic(30)
    q0, m0 = q.copy(), m.copy()
    robocal.estimate_frames(r, q, m)
    np.testing.assert_array_equal(q, q0)
    np.testing.assert_array_equal(m, m0)
    m[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"measured: NaN/inf in rows \[3\]"):
        robocal.estimate_frames(r, q, m)
    with pytest.raises(ValueError, match="measured"):
        robocal.estimate_frames(r, q, m0[:10])


@settings(max_examples=30, deadline=None)
@given(arrays(float, 3, elements=st.floats(-3, 3)), arrays(float, 3, elements=st.floats(-5e3, 5e3)),
       arrays(float, 3, elements=st.floats(-200, 200)))
def test_recovery_property(w, b, t):
    """Any base rotation/translation and tool offset are recovered from exact data."""
    r = ur10()
    q = np.random.default_rng(7).uniform(-3, 3, (40, 6))
    B = np.eye(4)
    B[:3, :3] = F.rotvec_to_rotation(w)
    B[:3, 3] = b
    fit = robocal.estimate_frames(r, q, F.probe_positions(r.fk(q), B, t))
    np.testing.assert_allclose(fit.base, B, atol=1e-7)
    np.testing.assert_allclose(fit.tool, t, atol=1e-7)


def test_calibrate_method_frames_and_saved_result(tmp_path):
    """Registered as calibrate(method="frames"); the result saves and loads with its frames."""
    r, q, m = synthetic(60, 0.01, rng=3)
    res = robocal.calibrate(r, q[:50], m[:50], method="frames", q_val=q[50:], measured_val=m[50:])
    np.testing.assert_allclose(res.predict(q), m, atol=0.1)
    assert res.info["frames"].std[6:].max() < 0.01
    back = robocal.load_result(robocal.save_result(res, tmp_path / "frames.json"))
    np.testing.assert_array_equal(back.predict(q), res.predict(q))
    np.testing.assert_array_equal(back.info["tool"], res.info["tool"])
