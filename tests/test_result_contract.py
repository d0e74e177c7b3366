"""The result contract: every method of ``robocal.METHODS`` returns a result that answers
the same questions the same way (robocal.calibration.results).

Each method is fitted once per frame setting (module-scoped fixtures, small fits):

* "estimate": probe positions in a tracker's frame (turned 0.7 rad, ~0.9 m away, a
  55 mm probe offset), ``base="estimate", tool="estimate"``, with a validation set;
* "given": the same measurements with the true frames passed as 4x4 arrays;
* "none": the robot's own frames (simulated data, no probe offset: the UR10's
  axis 6 then does not move the measured point).

Tolerances: compensated commands must land within 1e-6 mm of their targets in the
model (``robocal.compensate`` iterates to 1e-9 mm and warns beyond 0.01 mm);
``train_mse`` and the recorded validation MSE must equal the recomputed ones to 1e-9
relative (1e-6 for the networks, whose forward pass runs in float32 on a copy).
"""
import dataclasses
import json
import warnings

import numpy as np
import pytest

import robocal
from robocal.calibration import persistence
from robocal.calibration.frames import _with_frames
from robocal.calibration.registration import reregister_base
from robocal.kinematics.jacobians import joint_jacobian

ROBOT = robocal.ur10()
TRUE = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1))
Q = robocal.sample_joints(ROBOT, 60, rng=2)
Q_VAL = robocal.sample_joints(ROBOT, 15, rng=3)
Q_TEST = robocal.sample_joints(ROBOT, 12, rng=4)
_c, _s = np.cos(0.7), np.sin(0.7)
BASE = np.array([[_c, -_s, 0, 800.0], [_s, _c, 0, -300.0], [0, 0, 1, 150.0], [0, 0, 0, 1]])
TOOL = np.eye(4)
TOOL[:3, 3] = [10.0, -5.0, 50.0]
TRACKED = _with_frames(TRUE, BASE, TOOL)

#: small fits: 60 poses, few generations / epochs
OPTIONS = {"lm": {}, "ga": {"generations": 150}, "de": {"maxiter": 60}, "nn": {"epochs": 25},
           "frames": {}, "hybrid": {"epochs": 15, "harmonics": 0}, "geometric": {},
           "hybrid_cv": {"harmonics": [2], "networks": ((8,),), "epochs": 10, "prior": "none"}}
SETTINGS = ("estimate", "given", "none")
MISS_MM = 1e-6
NETWORK_RESULTS = (robocal.NNCalibrationResult, robocal.HybridCalibrationResult)


def positions(robot, q):
    return robot.fk(q)[:, :3, 3]


def measured(q, setting):
    return positions(TRUE if setting == "none" else TRACKED, q)


def mse(p, m):
    return float(np.mean(np.sum((p - m) ** 2, axis=1)))


def _fit(method, setting):
    frames = {"estimate": {"base": "estimate", "tool": "estimate"},
              "given": {"base": BASE, "tool": TOOL}, "none": {}}[setting]
    val = {"q_val": Q_VAL, "measured_val": measured(Q_VAL, setting)} if setting == "estimate" \
        else {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # undetermined / frame-trap warnings of tiny fits
        return robocal.calibrate(ROBOT, Q, measured(Q, setting), method=method, rng=0,
                                 **frames, **val, **OPTIONS[method])


@pytest.fixture(scope="module")
def fits():
    cache = {}

    def get(method, setting):
        if (method, setting) not in cache:
            cache[method, setting] = _fit(method, setting)
        return cache[method, setting]
    return get


CASES = [(m, s) for m in robocal.METHODS for s in SETTINGS]


def test_the_suite_covers_every_method():
    assert set(OPTIONS) == set(robocal.METHODS)


def _returned_epoch(r):
    """Index of the history entry that describes the returned model."""
    if isinstance(r, robocal.NNCalibrationResult):
        return r.info["best_epoch"]
    if isinstance(r, robocal.HybridCalibrationResult) and r.method == "hybrid":
        return r.info["nn"]["best_epoch"]
    return -1


# --------------------------------------------------------------------------- predict, frames
@pytest.mark.parametrize("method, setting", CASES)
def test_predict_answers_in_the_frame_of_the_measurements(fits, method, setting):
    r = fits(method, setting)
    p = r.predict(Q_TEST)
    assert p.shape == (len(Q_TEST), 3)
    assert r.predict(Q_TEST[0]).shape == (3,)
    truth = measured(Q_TEST, setting)
    # the tracker is ~0.9 m away: any answer in the robot's frame would miss by ~1e3 mm
    assert np.sqrt(mse(p, truth)) < 15.0
    # robot and nominal are framed too: their fk is in the measuring frame
    for robot in (r.robot, r.nominal):
        assert np.sqrt(mse(positions(robot, Q_TEST), truth)) < 15.0


@pytest.mark.parametrize("method, setting", CASES)
def test_robot_is_nominal_plus_the_identified_table_errors(fits, method, setting):
    r = fits(method, setting)
    if isinstance(r, robocal.NNCalibrationResult):
        assert r.robot is r.nominal          # no table: the framed nominal it corrects
        return
    errors = r.errors if isinstance(r, robocal.CalibrationResult) else r.parametric.errors
    np.testing.assert_allclose(positions(r.nominal.with_errors(errors), Q_TEST),
                               positions(r.robot, Q_TEST), rtol=0, atol=1e-9)
    if isinstance(r, robocal.CalibrationResult):
        np.testing.assert_allclose(r.predict(Q_TEST), positions(r.robot, Q_TEST), rtol=0,
                                   atol=1e-12)
    assert not hasattr(r, "framed_nominal")          # one name: nominal


# --------------------------------------------------------------------------- compensation
@pytest.mark.parametrize("method, setting", CASES)
def test_compensation_lands_on_the_nominal_positions_by_default(fits, method, setting):
    r = fits(method, setting)
    with warnings.catch_warnings():
        warnings.simplefilter("error", robocal.CompensationWarning)
        q_cmd = r.compensate(Q_TEST)
    assert q_cmd.shape == Q_TEST.shape
    miss = np.linalg.norm(r.predict(q_cmd) - positions(r.nominal, Q_TEST), axis=1)
    assert miss.max() < MISS_MM
    assert np.abs(q_cmd - Q_TEST).max() < 0.2     # a correction, not another arm configuration


@pytest.mark.parametrize("method, setting", CASES)
def test_compensation_lands_on_explicit_targets(fits, method, setting):
    r = fits(method, setting)
    targets = measured(Q_TEST, setting) + [1.0, -2.0, 0.5]
    with warnings.catch_warnings():
        warnings.simplefilter("error", robocal.CompensationWarning)
        q_cmd = r.compensate(Q_TEST, targets)
    assert np.linalg.norm(r.predict(q_cmd) - targets, axis=1).max() < MISS_MM


@pytest.mark.parametrize("method", list(robocal.METHODS))
def test_compensation_leaves_joints_that_do_not_move_the_point_alone(fits, method):
    r = fits(method, "none")
    J = joint_jacobian(r.nominal, Q_TEST)[:, :3, :]
    idle = np.flatnonzero(np.abs(J).max(axis=(0, 1)) < 1e-9)
    if method == "frames":       # fits a probe offset, so axis 6 moves the point a little
        assert idle.size == 0
        return
    assert idle.tolist() == [5]
    with warnings.catch_warnings():
        warnings.simplefilter("error", robocal.CompensationWarning)
        q_cmd = r.compensate(Q_TEST, orientation="free")
    np.testing.assert_allclose(q_cmd[:, idle], Q_TEST[:, idle], rtol=0, atol=1e-12)
    assert np.abs(q_cmd - Q_TEST).max() > 1e-6                 # the others did move


@pytest.mark.parametrize("method", list(robocal.METHODS))
def test_unreachable_targets_are_reported_by_row(fits, method):
    r = fits(method, "estimate")
    targets = positions(r.nominal, Q_TEST)
    targets[3] += [2500.0, 0.0, 0.0]       # 2.5 m beyond: out of the UR10's reach
    with pytest.warns(robocal.CompensationWarning, match=r"row 3\b"):
        q_cmd = r.compensate(Q_TEST, targets)
    ok = np.arange(len(Q_TEST)) != 3
    assert np.linalg.norm(r.predict(q_cmd[ok]) - targets[ok], axis=1).max() < MISS_MM
    with pytest.raises(ValueError, match=r"^compensate: .*rows \[3\]"):
        r.compensate(Q_TEST, targets, strict=True)


# --------------------------------------------------------------------------- history, mse
@pytest.mark.parametrize("method, setting", CASES)
def test_history_has_the_same_keys_and_units(fits, method, setting):
    r = fits(method, setting)
    h = r.history
    for key in ("train_mse", "val_mse", "seconds"):
        v = np.asarray(h[key])
        assert v.ndim == 1 and len(v) == len(h["train_mse"]) and v.dtype.kind == "f", key
    assert not [k for k in h if "axis" in k]         # per pose everywhere
    assert np.all(np.diff(h["seconds"]) >= 0) and h["seconds"][-1] <= r.seconds
    if setting == "estimate":      # validation MSE per pose, of the returned model
        expected = mse(r.predict(Q_VAL), measured(Q_VAL, setting))
        rel = 1e-6 if isinstance(r, NETWORK_RESULTS) else 1e-9
        assert h["val_mse"][_returned_epoch(r)] == pytest.approx(expected, rel=rel)
        assert r.summary()["val_mse_mm2"] == h["val_mse"][_returned_epoch(r)]
    else:
        assert np.isnan(h["val_mse"]).all()


@pytest.mark.parametrize("method, setting", CASES)
def test_train_mse_is_the_fit_of_what_is_returned(fits, method, setting):
    r = fits(method, setting)
    expected = mse(r.predict(Q), measured(Q, setting))
    rel = 1e-6 if isinstance(r, NETWORK_RESULTS) else 1e-9
    assert r.train_mse == pytest.approx(expected, rel=rel, abs=1e-20)


# --------------------------------------------------------------------------- summary, repr
@pytest.mark.parametrize("method, setting", CASES)
def test_summary_and_a_short_repr(fits, method, setting):
    r = fits(method, setting)
    s = r.summary()
    assert s["method"] == method and s["type"] == type(r).__name__
    assert s["n_train"] == len(Q) and s["n_joints"] == 6 and s["robot"] == ROBOT.name
    assert s["train_mse_mm2"] == r.train_mse
    assert s["frames"] == ("fitted" if method in ("frames", "geometric", "hybrid_cv") else
                           {"estimate": "estimated", "given": "given", "none": "none"}[setting])
    assert all(not isinstance(v, np.ndarray) for v in s.values())
    text = repr(r)
    assert len(text) < 300 and "array(" not in text and "\n" not in text
    assert text.startswith(type(r).__name__ + "(") and repr(method) in text


# --------------------------------------------------------------------------- files
@pytest.mark.parametrize("method", list(robocal.METHODS))
def test_save_and_load_predict_identically(fits, method, tmp_path):
    r = fits(method, "estimate")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        back = robocal.load_result(robocal.save_result(r, tmp_path / "r.json"))
    assert type(back) is type(r)
    np.testing.assert_array_equal(back.predict(Q_TEST), r.predict(Q_TEST))
    np.testing.assert_array_equal(positions(back.nominal, Q_TEST), positions(r.nominal, Q_TEST))
    assert back.train_mse == r.train_mse and repr(back) == repr(r)


def test_a_version_2_file_with_the_unframed_nominal_loads_framed(fits, tmp_path):
    r = fits("lm", "estimate")
    old = dataclasses.replace(r, nominal=ROBOT)        # what calibrate stored before
    path = robocal.save_result(old, tmp_path / "old.json")
    doc = json.loads(path.read_text())
    doc["version"] = 2
    path.write_text(json.dumps(doc))
    back = robocal.load_result(path)
    np.testing.assert_allclose(positions(back.nominal, Q_TEST), positions(r.nominal, Q_TEST),
                               rtol=0, atol=1e-9)
    q_cmd = back.compensate(Q_TEST)
    assert np.linalg.norm(back.predict(q_cmd) - positions(r.nominal, Q_TEST), axis=1).max() \
        < MISS_MM
    # the same file as version 3 keeps its nominal as stored
    doc["version"] = persistence.VERSION
    path.write_text(json.dumps(doc))
    assert np.abs(positions(robocal.load_result(path).nominal, Q_TEST)
                  - positions(ROBOT, Q_TEST)).max() < 1e-9


def test_an_old_network_file_reads_target_as_output(tmp_path, fits):
    r = fits("nn", "none")
    doc = json.loads(robocal.save_result(r, tmp_path / "nn.json").read_text())
    fields = doc["result"]["fields"]
    fields["target"] = fields.pop("output")
    (tmp_path / "old.json").write_text(json.dumps(doc))
    back = robocal.load_result(tmp_path / "old.json")
    assert back.output == r.output == "residual"
    np.testing.assert_array_equal(back.predict(Q_TEST), r.predict(Q_TEST))
    fields["output"] = "residual"             # both names: refused, naming the field
    (tmp_path / "both.json").write_text(json.dumps(doc))
    with pytest.raises(robocal.FileFormatError, match=r"result\.output.*old and its new"):
        robocal.load_result(tmp_path / "both.json")


# --------------------------------------------------------------------------- options
def test_the_network_output_option_goes_through_calibrate():
    m = measured(Q, "none")
    res = robocal.calibrate(ROBOT, Q, m, method="nn", rng=0, output="pose", epochs=2)
    assert res.output == "pose" and res.summary()["output"] == "pose"
    with pytest.raises(ValueError, match=r"^output: .*'residual'"):
        robocal.calibrate(ROBOT, Q, m, method="nn", output="delta", epochs=2)
    with pytest.raises(ValueError, match=r"^target: .*called output"):
        robocal.calibrate(ROBOT, Q, m, method="nn", target="residual", epochs=2)


def test_reregistering_moves_nominal_with_the_robot(fits):
    shift = np.array([25.0, -10.0, 5.0])
    for method in ("lm", "hybrid"):
        r = fits(method, "none")
        moved = reregister_base(r, Q[:5], r.predict(Q[:5]) + shift)
        np.testing.assert_allclose(positions(moved.nominal, Q_TEST),
                                   positions(r.nominal, Q_TEST) + shift, atol=1e-6)
        q_cmd = moved.compensate(Q_TEST)
        np.testing.assert_allclose(q_cmd, r.compensate(Q_TEST), atol=1e-6)


def test_reregistering_frames_moves_nominal_too(fits):
    from robocal.calibration.registration import reregister_frames
    for method in ("lm", "hybrid", "hybrid_cv"):
        r = fits(method, "none")
        T = np.eye(4)
        T[:3, 3] = [25.0, -10.0, 5.0]
        new = (TRUE.fk(Q[:8]) @ np.r_[0.0, 0.0, 5.0, 1.0])[:, :3] + T[:3, 3]
        moved = reregister_frames(r, Q[:8], new)
        # robot and nominal stay in one frame: they differ by the table errors only
        errors = r.errors if isinstance(r, robocal.CalibrationResult) else r.parametric.errors
        np.testing.assert_allclose(positions(moved.nominal.with_errors(errors), Q_TEST),
                                   positions(moved.robot, Q_TEST), rtol=0, atol=1e-9)
        q_cmd = moved.compensate(Q_TEST)
        assert np.linalg.norm(moved.predict(q_cmd) - positions(moved.nominal, Q_TEST),
                              axis=1).max() < MISS_MM
