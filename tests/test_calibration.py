"""robocal.calibrate: perturb -> calibrate -> recover, results, bad input."""
import dataclasses

import numpy as np
import pytest

import robocal
from robocal import METHODS as CALIBRATION_METHODS
from robocal import (
    CalibrationResult,
    calibrate,
    kr6r900,
    make_dataset,
    position_errors,
    random_errors,
)
from robocal.kinematics import flatten_errors

ROBOT = kr6r900()
ERRORS = random_errors(ROBOT, rng=1)
TRUE = ROBOT.with_errors(ERRORS)
NOISE = 0.018


@pytest.fixture(scope="module")
def clean():
    return make_dataset(ROBOT, TRUE, 1000, rng=2, noise=0.0)


@pytest.fixture(scope="module")
def noisy():
    return make_dataset(ROBOT, TRUE, 1000, rng=3, noise=NOISE)


@pytest.fixture(scope="module")
def test_set():
    return make_dataset(ROBOT, TRUE, 500, rng=4, noise=0.0)


@pytest.fixture(scope="module")
def lm_clean(clean):
    return calibrate(ROBOT, clean.q, clean.measured_position, method="lm")


def test_registry_has_the_methods():
    assert {"lm", "ga", "de", "nn", "frames"} <= set(CALIBRATION_METHODS)
    with pytest.raises(TypeError):
        CALIBRATION_METHODS["x"] = None  # a constant mapping


def test_frames_method_predicts_with_its_frames(clean):
    res = calibrate(ROBOT, clean.q[:100], clean.measured_position[:100], method="frames")
    assert np.array_equal(res.errors, np.zeros((6, 4)))
    np.testing.assert_allclose(res.predict(clean.q[:5]), res.robot.fk(clean.q[:5])[:, :3, 3])
    nominal = ((ROBOT.fk(clean.q[:100])[:, :3, 3] - clean.measured_position[:100]) ** 2).sum(1).mean()
    assert res.train_mse < nominal


# --------------------------------------------------------------------------- lm
def test_lm_noise_free_reaches_the_curvature_floor(lm_clean, test_set):
    # the directions the poses do not determine are held at nominal (judged there); the
    # null directions curve, so noise-free data is fitted to second order in the errors
    # (~1e-9 mm for errors of 1e-3), not to machine precision
    err = position_errors(lm_clean.predict(test_set.q), test_set.measured_position)
    assert err["rms"] <= 1e-8
    assert lm_clean.train_mse <= 1e-16


def test_lm_recovers_the_identifiable_combinations(lm_clean):
    ident = lm_clean.identifiability
    assert ident.rank == 20
    true = ident.project(flatten_errors(ERRORS))
    found = ident.project(flatten_errors(lm_clean.errors))
    # equal to first order; the null directions are curved, hence 1e-3 (mm, rad)
    np.testing.assert_allclose(found, true, atol=1e-3)
    # and the parameters of joints 1-4 outside any combination come back to 1e-7
    # (second order: the wrist's null directions, held at nominal, curve)
    plain = [n for n in ident.names if n[-1] in "1234" and n != "dd2"]
    free = ident.free & np.isin(ident.names, plain)
    np.testing.assert_allclose(flatten_errors(lm_clean.errors)[free],
                               flatten_errors(ERRORS)[free], atol=1e-7)


def test_lm_with_noise_reaches_the_noise_floor(noisy, test_set):
    res = calibrate(ROBOT, noisy.q, noisy.measured_position, method="lm",
                    q_val=test_set.q, measured_val=test_set.measured_position)
    rms = position_errors(res.predict(test_set.q), test_set.measured_position)["rms"]
    # noise floor ~ sigma * sqrt(rank / N) = 0.018 * sqrt(20 / 1000) = 0.0025 mm
    assert 0.001 < rms < 0.004
    assert res.train_mse == pytest.approx(3 * NOISE ** 2, rel=0.15)
    assert np.isfinite(res.history["val_mse"]).all()
    assert res.history["val_mse"][-1] == pytest.approx(rms ** 2, rel=1e-9)


def test_full_poses_equal_positions(clean):
    a = calibrate(ROBOT, clean.q[:50], clean.measured[:50])
    b = calibrate(ROBOT, clean.q[:50], clean.measured_position[:50])
    np.testing.assert_array_equal(a.errors, b.errors)


# --------------------------------------------------------------------------- result
def test_result_is_frozen_and_robot_untouched(clean):
    before = ROBOT.mdh.copy()
    res = calibrate(ROBOT, clean.q[:40], clean.measured_position[:40])
    assert isinstance(res, CalibrationResult)
    np.testing.assert_array_equal(ROBOT.mdh, before)
    assert res.nominal is ROBOT and res.robot is not ROBOT
    np.testing.assert_allclose(res.robot.mdh, ROBOT.mdh + res.errors)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.method = "x"
    assert res.errors.shape == (6, 4) and res.method == "lm" and res.seconds > 0
    assert res.predict(clean.q[:7]).shape == (7, 3)
    assert res.predict(clean.q[:6].reshape(2, 3, 6)).shape == (2, 3, 3)
    assert set(res.history) >= {"train_mse", "val_mse", "seconds"}
    assert np.isnan(res.history["val_mse"]).all()
    assert "dd2" in res.combinations and len(res.parameters) == 24
    assert res.info["identified"].rank == 20


# --------------------------------------------------------------------------- ga, de
@pytest.fixture(scope="module")
def ten(noisy):
    return noisy.subset(np.arange(10))


def test_ga_reaches_a_loose_target_on_ten_poses(ten, test_set):
    res = calibrate(ROBOT, ten.q, ten.measured_position, method="ga", rng=0,
                    target=0.01, generations=3000,
                    q_val=test_set.q[:100], measured_val=test_set.measured_position[:100])
    assert res.info["stop_reason"] == "target"
    assert res.train_mse <= 0.01
    h = res.history
    assert len(h["train_mse"]) == len(h["val_mse"]) == res.info["generations"] + 1
    assert np.all(np.diff(h["train_mse"]) <= 0)


def test_ga_matches_lm_on_ten_poses(ten):
    lm = calibrate(ROBOT, ten.q, ten.measured_position, method="lm")
    ga = calibrate(ROBOT, ten.q, ten.measured_position, method="ga", rng=1, generations=2000)
    assert ga.train_mse <= lm.train_mse * 1.01


def test_ga_same_seed_same_numbers(ten):
    kw = dict(method="ga", generations=30)
    a = calibrate(ROBOT, ten.q, ten.measured_position, rng=5, **kw)
    b = calibrate(ROBOT, ten.q, ten.measured_position, rng=5, **kw)
    c = calibrate(ROBOT, ten.q, ten.measured_position, rng=6, **kw)
    np.testing.assert_array_equal(a.errors, b.errors)
    np.testing.assert_array_equal(a.history["train_mse"], b.history["train_mse"])
    assert not np.array_equal(a.errors, c.errors)


def test_ga_raw_encoding_stays_in_bounds(ten):
    res = calibrate(ROBOT, ten.q, ten.measured_position, method="ga", rng=0, generations=200,
                    encoding="raw", bounds=(0.01, 1.0))
    e = res.errors
    assert np.all(np.abs(e[:, [0, 2]]) <= 0.01) and np.all(np.abs(e[:, [1, 3]]) <= 1.0)
    assert res.parameters[0] == "dalpha1" and len(res.parameters) == 24
    assert res.train_mse < 0.1 * res.history["train_mse"][0]


def test_de_improves_and_records_history(ten):
    res = calibrate(ROBOT, ten.q, ten.measured_position, method="de", rng=0, maxiter=60)
    h = res.history["train_mse"]
    assert len(h) == res.info["generations"] > 10
    assert h[-1] < 1e-2 * h[0]
    same = calibrate(ROBOT, ten.q, ten.measured_position, method="de", rng=0, maxiter=60)
    np.testing.assert_array_equal(res.errors, same.errors)


def test_de_stops_on_target(ten):
    res = calibrate(ROBOT, ten.q, ten.measured_position, method="de", rng=0, target=1.0)
    assert res.train_mse <= 1.0 and res.info["generations"] < 1000


# --------------------------------------------------------------------------- bad input
def _call(q, m, **kw):
    return calibrate(ROBOT, q, m, **kw)


def test_bad_shapes(clean):
    q, m = clean.q[:20], clean.measured_position[:20]
    with pytest.raises(ValueError, match=r"q: .*\(\.\.\., 6\)"):
        _call(q[:, :5], m)
    with pytest.raises(ValueError, match=r"q: .*\(N, 6\)"):
        _call(q[0], m)
    with pytest.raises(ValueError, match=r"measured: .*\(20, 3\)"):
        _call(q, m[:, :2])
    with pytest.raises(ValueError, match="measured"):
        _call(q, m[:19])


def test_nan_rows_are_named(clean):
    q, m = clean.q[:20].copy(), clean.measured_position[:20].copy()
    m[[3, 11], 1] = np.nan
    with pytest.raises(ValueError, match=r"measured: NaN/inf .*\[3, 11\]"):
        _call(q, m)
    q[5, 2] = np.inf
    with pytest.raises(ValueError, match=r"q: NaN/inf .*5"):
        _call(q, clean.measured_position[:20])


def test_metres_are_rejected(clean):
    with pytest.raises(ValueError, match="metres"):
        _call(clean.q[:20], clean.measured_position[:20] / 1000.0)


def test_too_few_poses(clean):
    with pytest.raises(ValueError, match="at least 7 poses"):
        _call(clean.q[:6], clean.measured_position[:6])
    assert _call(clean.q[:7], clean.measured_position[:7]).errors.shape == (6, 4)


def test_joints_outside_limits_are_rejected(clean):
    q = clean.q[:20].copy()
    q[4, 1] = ROBOT.limits[1, 1] + 0.1
    with pytest.raises(ValueError, match=r"q: joint values outside the joint limits .*\[4\]"):
        _call(q, clean.measured_position[:20])


def test_bad_method_options_and_validation_pair(clean):
    q, m = clean.q[:20], clean.measured_position[:20]
    with pytest.raises(ValueError, match="method"):
        _call(q, m, method="magic")
    with pytest.raises(ValueError, match="q_val"):
        _call(q, m, q_val=q)
    with pytest.raises(ValueError, match="measured_val"):
        _call(q, m, q_val=q, measured_val=m[:, :2])
    with pytest.raises(ValueError, match="bounds"):
        _call(q, m, method="ga", bounds=(0.01,))
    with pytest.raises(ValueError, match="encoding"):
        _call(q, m, method="ga", encoding="binary")


@pytest.mark.parametrize("method, options", [
    ("geometric", {}), ("hybrid_cv", dict(harmonics=[2], networks=()))])
def test_cross_validated_methods_keep_the_result_contract(method, options):
    """robot, nominal and predict share the jointly fitted frames; train_mse, val_mse and
    report are of what predict returns (per-pose mm^2); compensate reaches its targets."""
    import robocal
    tracker = robocal.xyzrpy_to_pose([2000.0, -500.0, 300.0, 0.1, -0.05, 1.5])
    seen = robocal.calibration.apply_frames(TRUE, tracker, np.array([8.0, -4.0, 70.0]))
    data = make_dataset(ROBOT, TRUE, 80, rng=5, noise=0.0)
    q = data.q
    m = seen.fk(q)[:, :3, 3] + np.random.default_rng(6).normal(0, 0.01, (80, 3))
    res = calibrate(ROBOT, q[:60], m[:60], method=method, rng=0, q_val=q[60:],
                    measured_val=m[60:], base="estimate", tool="estimate", **options)
    geo = res if method == "geometric" else res.parametric
    framed = res.nominal
    for r in (res.robot, framed):                   # the joint fit's frames, not the first ones
        np.testing.assert_array_equal(r.base, geo.info["base"])
        np.testing.assert_array_equal(r.flange, geo.info["tool"])
    np.testing.assert_array_equal(framed.mdh, ROBOT.mdh)
    np.testing.assert_allclose(res.robot.mdh - framed.mdh, geo.errors, atol=1e-12)
    if method == "hybrid_cv":
        assert res.nominal is framed or np.array_equal(res.nominal.base, framed.base)
        assert set(res.history) >= {"train_mse", "val_mse", "seconds", "geometric_train_mse"}
    assert set(res.history) >= {"train_mse", "val_mse", "seconds"}
    d = res.predict(q[:60]) - m[:60]
    assert res.train_mse == pytest.approx(np.mean(np.sum(d * d, axis=1)), rel=1e-12)
    dv = res.predict(q[60:]) - m[60:]
    assert res.history["val_mse"][-1] == pytest.approx(np.mean(np.sum(dv * dv, axis=1)),
                                                       rel=1e-12)
    assert res.report(q[60:], m[60:]).rms ** 2 == pytest.approx(res.history["val_mse"][-1])
    assert res.train_mse < 0.01 ** 2 * 3 * 2          # the noise floor, not the frame error
    cmd = res.compensate(q[60:])
    np.testing.assert_allclose(res.predict(cmd), framed.fk(q[60:])[:, :3, 3], atol=1e-6)
    assert repr(res).startswith(type(res).__name__ + f"(method={method!r}")


def test_position_errors_take_batches_of_positions():
    """(..., 3) as documented: a (2, 5, 3) batch is the same as its (10, 3) rows."""
    rng = np.random.default_rng(0)
    p, m = rng.normal(size=(2, 5, 3)), rng.normal(size=(2, 5, 3))
    assert robocal.position_errors(p, m) == robocal.position_errors(p.reshape(-1, 3),
                                                                    m.reshape(-1, 3))
    assert robocal.mse_mm2(p, m) == pytest.approx(robocal.position_errors(p, m)["mse"])


def test_internal_mse_of_a_diverged_network_is_nan_not_an_error():
    """The per-epoch monitors use the unchecked MSE: NaN predictions give NaN; the public
    mse_mm2 refuses them, naming the argument."""
    from robocal.calibration.problem import _mse_mm2
    bad = np.full((4, 3), np.nan)
    assert np.isnan(_mse_mm2(bad, np.zeros((4, 3))))
    with pytest.raises(ValueError, match="^predicted: NaN/inf"):
        robocal.mse_mm2(bad, np.zeros((4, 3)))
