"""The few-pose geometric fit (method "geometric") and the cross-validated hybrid ("hybrid_cv")."""
import numpy as np
import pytest

import robocal
from robocal.calibration import JointMap
from robocal.calibration import geometric as cp
from robocal.kinematics import rotvec_to_rotation

HAVE_DATA = robocal.ipa_data_available()
SP, SO = 0.01, 4e-5            # mm, rad: tracker-like standard deviations


def frames_truth():
    base = np.eye(4)
    base[:3, :3] = rotvec_to_rotation([0.3, -0.2, 2.0])
    base[:3, 3] = [2500.0, -800.0, 150.0]
    tool = np.eye(4)
    tool[:3, :3] = rotvec_to_rotation([0.05, 1.5, -0.1])
    tool[:3, 3] = [0.5, -1.0, 80.0]
    return base, tool


def simulated(n, rng, noise=0.0, jmap=None):
    """UR10 with MDH errors, a tracker base and a full tool pose; probe poses, tracker frame."""
    r = robocal.ur10()
    e = robocal.random_errors(r, rng=rng)
    base, tool = frames_truth()
    true = robocal.SerialRobot(r.mdh + e, base, r.flange @ tool, r.limits, r.joint_sign)
    q = robocal.sample_joints(r, n, rng=rng + 1, box=np.tile([-2.5, 2.5], (6, 1)))
    qr = q if jmap is None else q + jmap.offsets(q)
    E = true.fk(qr)
    g = np.random.default_rng(rng + 2)
    pos = E[:, :3, 3] + noise * SP * g.standard_normal((n, 3))
    turns = noise * SO * g.standard_normal((n, 3))
    R = np.stack([rotvec_to_rotation(w) for w in turns]) @ E[:, :3, :3]
    return r, true, e, q, pos, R


def test_weighted_pose_fit_recovers_errors_and_frames():
    r, true, e, q, pos, R = simulated(60, rng=3)
    res = robocal.calibrate(r, q, pos, method="geometric", base="estimate", tool="estimate",
                            orientation=R, sigma_position=SP, sigma_orientation=SO, prior="none")
    qt = robocal.sample_joints(r, 200, rng=9, box=np.tile([-2.5, 2.5], (6, 1)))
    Et, Ef = true.fk(qt), res.robot.fk(qt)
    assert np.abs(Ef[:, :3, 3] - Et[:, :3, 3]).max() < 1e-6          # mm
    # the tool rotation too (to second order: what the poses do not determine stays at nominal)
    assert np.abs(Ef[:, :3, :3] - Et[:, :3, :3]).max() < 1e-8
    ident = res.info["identified"]
    fully = ident.resolution[:24] > 1 - 1e-6                         # in no redundancy
    assert fully.sum() >= 12
    np.testing.assert_allclose(res.errors.ravel()[fully], e.ravel()[fully], atol=1e-7)
    # the probe in the flange frame is the injected tool, up to what joint 6 absorbs: a turn
    # about its axis (theta6 ~ tool_rz) and a shift along it (d6 ~ tool_z)
    t_fit, t_true = res.info["tool"][:3, 3], frames_truth()[1][:3, 3]
    assert abs(np.hypot(*t_fit[:2]) - np.hypot(*t_true[:2])) < 1e-6
    assert abs(t_fit[2] + res.errors[5, 3] - t_true[2] - e[5, 3]) < 1e-6


def test_noisy_fit_and_orientation_help():
    r, true, _, q, pos, R = simulated(40, rng=5, noise=1.0)
    qt = robocal.sample_joints(r, 300, rng=11, box=np.tile([-2.5, 2.5], (6, 1)))
    errs = {}
    for name, kw in (("pos", {}), ("pose", dict(orientation=R, sigma_orientation=SO))):
        res = robocal.calibrate(r, q, pos, method="geometric", base="estimate", tool="estimate",
                                sigma_position=SP, rng=0, **kw)
        errs[name] = np.linalg.norm(res.predict(qt) - true.fk(qt)[:, :3, 3], axis=1).mean()
    assert errs["pose"] < 3 * SP and errs["pos"] < 10 * SP
    assert errs["pose"] < errs["pos"]


def test_identified_parameters_names_the_redundancies():
    r = robocal.ur10()
    q = robocal.sample_joints(r, 80, rng=0)
    pos_only = cp.identified_parameters(r, q, orientation=False)
    full = cp.identified_parameters(r, q, orientation=True, sigma_position=SP,
                                    sigma_orientation=SO)
    assert pos_only.n_parameters == 33 and full.n_parameters == 36
    assert full.n_parameters - full.rank == len(full.null_directions) > 0
    assert pos_only.status["tool_rx"] == "not fitted"
    assert "| dtheta2 |" in full.table()
    by = full.by_status()
    assert sum(len(v) for v in by.values()) == 36


def test_ridge_is_chosen_on_the_training_poses_only():
    r, _, _, q, pos, R = simulated(40, rng=7, noise=1.0)
    kw = dict(method="geometric", base="estimate", tool="estimate", orientation=R,
              sigma_position=SP, sigma_orientation=SO, rng=0, folds=4, prior="cv")
    a = robocal.calibrate(r, q, pos, **kw)
    qv = robocal.sample_joints(r, 30, rng=99)
    b = robocal.calibrate(r, q, pos, q_val=qv, measured_val=r.fk(qv)[:, :3, 3] + 50.0, **kw)
    ca, cb = a.info["ridge_choice"], b.info["ridge_choice"]
    np.testing.assert_array_equal(ca.cv_mse, cb.cv_mse)                # validation poses unseen
    assert ca.pose_errors.shape == (40, len(cp.RIDGES)) and ca.ridge == cb.ridge
    assert ca.ridge in cp.RIDGES


def test_one_outlier_pose_does_not_decide_the_ridge():
    # one pose 50 mm off: its held-out error would dominate a mean; the trimmed score ignores it
    r, _, _, q, pos, R = simulated(40, rng=8, noise=1.0)
    bad = pos.copy()
    bad[3] += [50.0, 0.0, 0.0]
    kw = dict(method="geometric", base="estimate", tool="estimate", orientation=R,
              sigma_position=SP, sigma_orientation=SO, rng=0, folds=4, prior="cv")
    c = robocal.calibrate(r, q, bad, **kw).info["ridge_choice"]
    assert c.rule == "trimmed"
    assert np.max(c.pose_errors[3]) > 100.0 * np.median(c.pose_errors)     # the outlier
    # the chosen candidate's score is the best one, and every score is of the clean poses' size
    assert c.cv_mse[list(c.candidates).index(c.ridge)] == c.cv_mse.min()
    assert c.cv_mse.max() < 100.0 * c.cv_mse.min()


def test_hybrid_falls_back_to_geometry_without_joint_dependent_errors():
    r, _, _, q, pos, R = simulated(60, rng=4, noise=1.0)
    res = robocal.calibrate(r, q, pos, method="hybrid_cv", base="estimate", tool="estimate",
                            orientation=R, sigma_position=SP, sigma_orientation=SO, rng=0,
                            harmonics=[2, 4, 8])
    assert res.harmonics == 0 and res.joint_map is None
    assert res.network is None and not res.network_choice.significant
    qt = robocal.sample_joints(r, 50, rng=12)
    np.testing.assert_array_equal(res.predict(qt), res.parametric.predict(qt))


def test_one_outlier_pose_does_not_decide_the_hybrid_choice():
    # one pose 50 mm off: the choice stays the geometric stage (no map chases the outlier)
    r, _, _, q, pos, R = simulated(60, rng=4, noise=1.0)
    bad = pos.copy()
    bad[5] += [50.0, 0.0, 0.0]
    kw = dict(base="estimate", tool="estimate", rng=0, harmonics=[2, 4, 8], networks=(),
              prior="none", folds=4)
    res = robocal.calibrate(r, q, bad, method="hybrid", select="cv", **kw)
    assert type(res) is robocal.HybridCalibrationResult and res.method == "hybrid_cv"
    c = res.choice
    assert np.max(c.pose_errors[5]) > 100.0 * np.median(c.pose_errors)      # the outlier
    assert c.cv_mse.max() < 100.0 * c.cv_mse.min()
    assert res.harmonics == 0 and not c.significant
    med = np.median(c.fold_mse, axis=0)                   # never worse than the stage on the folds
    assert med[list(c.candidates).index(res.harmonics)] <= med[0]
    # method="hybrid_cv" is the same method
    same = robocal.calibrate(r, q, bad, method="hybrid_cv", **kw)
    np.testing.assert_array_equal(same.predict(q), res.predict(q))


def test_hybrid_uses_a_map_where_the_joints_err_periodically():
    c = np.zeros((6, 4, 2))
    c[1, 2, 0], c[2, 3, 1], c[0, 1, 0] = 3e-4, -2e-4, 2e-4      # rad: joint-dependent errors
    r, true, _, q, pos, R = simulated(150, rng=6, noise=1.0, jmap=JointMap(c))
    res = robocal.calibrate(r, q, pos, method="hybrid_cv", base="estimate", tool="estimate",
                            rng=0, harmonics=[2, 4], folds=3, networks=())
    assert res.harmonics == 4 and res.choice.significant
    med = np.median(res.choice.fold_mse, axis=0)
    assert med[list(res.choice.candidates).index(4)] < med[0]
    qt = robocal.sample_joints(r, 200, rng=13, box=np.tile([-2.5, 2.5], (6, 1)))
    truth = true.fk(qt + JointMap(c).offsets(qt))[:, :3, 3]
    e_h = np.linalg.norm(res.predict(qt) - truth, axis=1).mean()
    e_g = np.linalg.norm(res.parametric.predict(qt) - truth, axis=1).mean()
    assert e_h < 0.5 * e_g


def test_bad_inputs_name_the_argument():
    r, _, _, q, pos, R = simulated(30, rng=2)
    with pytest.raises(ValueError, match="sigma_orientation"):
        robocal.calibrate(r, q, pos, method="geometric", orientation=R, base="estimate",
                          tool="estimate")
    with pytest.raises(ValueError, match="orientation"):
        robocal.calibrate(r, q, pos, method="geometric", orientation=R[:5], sigma_orientation=SO,
                          base="estimate", tool="estimate")
    with pytest.raises(ValueError, match="prior"):
        robocal.calibrate(r, q, pos, method="geometric", prior="gcv", base="estimate",
                          tool="estimate")
    with pytest.raises(ValueError, match="sigma_position"):
        robocal.calibrate(r, q, pos, method="geometric", sigma_position=-1.0, base="estimate",
                          tool="estimate")
    with pytest.raises(ValueError, match="harmonics"):
        robocal.calibrate(r, q, pos, method="hybrid_cv", harmonics=[1.5], base="estimate",
                          tool="estimate")


@pytest.mark.skipif(not HAVE_DATA,
                    reason="ipa-robot-accuracy data not found (see robocal.data.ipa)")
def test_series_a_few_poses():
    d = robocal.load_ipa(series="A")
    r = robocal.ur10()
    idx = np.random.default_rng(0).permutation(len(d))
    tr, te = idx[:80], idx[80:2080]
    kw = dict(base="estimate", tool="estimate")
    lm = robocal.calibrate(r, d.q[tr], d.measured_position[tr], method="lm", **kw)
    hyb = robocal.calibrate(r, d.q[tr], d.measured_position[tr], method="hybrid_cv", rng=0,
                            orientation=d.orientation[tr], sigma_position=0.009,
                            sigma_orientation=3.9e-5, harmonics=[8, 32], **kw)

    def mean(res):
        return np.linalg.norm(res.predict(d.q[te]) - d.measured_position[te], axis=1).mean()

    geo = mean(hyb.parametric)
    assert 0.38 < geo < 0.43 and geo < mean(lm)
    assert mean(hyb) <= geo + 1e-12
