"""User measurement CSV and saved calibration results: round trips, refusals, atomicity."""
import dataclasses
import json
import os

import numpy as np
import pytest

import robocal
from robocal.calibration import fit_frames, make_problem
from robocal.calibration import persistence as rio


def poses(n=5, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-3, 3, (n, 6)), rng.uniform(-1500, 1500, (n, 3))


@pytest.mark.parametrize("unit", ["rad", "deg"])
def test_measurements_round_trip(tmp_path, unit):
    q, p = poses()
    f = robocal.write_measurements(tmp_path / "m.csv", q, p, unit=unit)
    m = robocal.read_measurements(f, unit=unit)
    np.testing.assert_allclose(m.q, q, rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(m.measured_position, p)
    assert len(m) == 5 and m.path == f
    text = f.read_text().splitlines()
    assert text[0] == f"# robocal measurements: joints in {unit}, positions in mm"
    assert text[1] == "q1,q2,q3,q4,q5,q6,x,y,z"


def test_hand_written_file_in_degrees(tmp_path):
    f = tmp_path / "robot.csv"
    f.write_text("# my robot\ntime,q1,q2,x,y,z\n0,90,-45,1.5,2,3\n\n1,0,180,4,5,6.25\n")
    m = robocal.read_measurements(f, unit="deg")
    np.testing.assert_allclose(m.q, [[np.pi / 2, -np.pi / 4], [0, np.pi]])
    np.testing.assert_array_equal(m.measured_position, [[1.5, 2, 3], [4, 5, 6.25]])
    np.testing.assert_allclose(robocal.read_measurements(f, unit="rad").q, [[90, -45], [0, 180]])


def test_declared_unit_must_match(tmp_path):
    q, p = poses()
    f = robocal.write_measurements(tmp_path / "m.csv", q, p, unit="deg")
    with pytest.raises(ValueError, match="joints in deg"):
        robocal.read_measurements(f, unit="rad")
    with pytest.raises(ValueError, match="unit"):
        robocal.read_measurements(f, unit="degrees")


@pytest.mark.parametrize("body, match", [
    ("", "no header"),
    ("q1,q2,x,y,z\n", "no data"),
    ("a,b,c\n1,2,3\n", "q1..qn"),
    ("q1,x,y,z\n1,2,3\n", "line 2: expected 4"),
    ("q1,x,y,z\n1,2,3,4\n1,two,3,4\n", "line 3, column 'x': not a number"),
    ("q1,x,y,z\n1,2,inf,4\n", "line 2, column 'y': non-finite"),
])
def test_malformed_csv(tmp_path, body, match):
    f = tmp_path / "bad.csv"
    f.write_text(body)
    with pytest.raises(ValueError, match=match):
        robocal.read_measurements(f, unit="rad")


def test_writer_refuses_bad_input_and_existing_file(tmp_path):
    q, p = poses()
    f = robocal.write_measurements(tmp_path / "m.csv", q, p, unit="rad")
    before = f.read_bytes()
    with pytest.raises(FileExistsError, match="overwrite=True"):
        robocal.write_measurements(f, q[:2], p[:2], unit="rad")
    assert f.read_bytes() == before
    robocal.write_measurements(f, q[:2], p[:2], unit="rad", overwrite=True)
    assert len(robocal.read_measurements(f, unit="rad")) == 2
    p[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"measured: NaN/inf in rows \[1\]"):
        robocal.write_measurements(tmp_path / "n.csv", q, p, unit="rad")
    assert sorted(os.listdir(tmp_path)) == ["m.csv"]          # no temporary files left


def lm_result():
    r = robocal.kr6r900()
    data = robocal.make_dataset(r, r.with_errors(robocal.random_errors(r, rng=1)), 40, rng=2,
                                noise=0.01)
    return robocal.calibrate(r, data.q[:30], data.measured_position[:30], q_val=data.q[30:],
                             measured_val=data.measured_position[30:]), data


def assert_same(a, b):
    """Deep equality of decoded values (arrays exact, NaN == NaN)."""
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a, b)
    elif isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_same(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
    elif hasattr(a, "__dataclass_fields__"):
        assert type(a) is type(b)
        for name in a.__dataclass_fields__:
            assert_same(getattr(a, name), getattr(b, name))
    elif isinstance(a, float) and np.isnan(a):
        assert np.isnan(b)
    elif type(a).__module__.startswith("torch"):          # a network: its layers and weights
        assert type(a) is type(b) and str(a) == str(b)
        sa, sb = a.state_dict(), b.state_dict()
        assert sa.keys() == sb.keys()
        for k in sa:
            assert sa[k].dtype == sb[k].dtype and bool((sa[k] == sb[k]).all())
    else:
        assert a == b


def test_result_round_trip(tmp_path):
    res, data = lm_result()
    f = robocal.save_result(res, tmp_path / "cal.json", data={"poses": 30, "source": "virtual"})
    back = robocal.load_result(f)
    assert isinstance(back, robocal.CalibrationResult)
    assert_same(res, back)
    np.testing.assert_array_equal(back.predict(data.q), res.predict(data.q))
    assert np.isnan(back.history["val_mse"]).sum() == np.isnan(res.history["val_mse"]).sum()
    doc = json.loads(f.read_text())                           # strict JSON, readable summary
    s = doc["summary"]
    assert s["method"] == "lm" and s["robot"]["name"] == res.robot.name
    assert s["errors_rad_mm"]["dd1"] == float(res.errors[0, 3])
    assert s["data"] == {"poses": 30, "source": "virtual"}


def test_frames_result_keeps_uncertainties(tmp_path):
    r = robocal.ur10()
    q = np.random.default_rng(0).uniform(-3, 3, (60, 6))
    B = np.eye(4)
    B[:3, 3] = [2000.0, 500.0, -300.0]
    m = robocal.calibration.probe_positions(r.fk(q), B, [0, 0, 100.0])
    m = m + np.random.default_rng(1).normal(0, 0.01, m.shape)
    fit = fit_frames(make_problem(r, q, m), None)
    from robocal import CalibrationResult
    res = CalibrationResult("frames", r, r, fit.errors, fit.history, 0.1,
                            robocal.identifiability(r, q), fit.parameters, fit.info)
    f = robocal.save_result(res, tmp_path / "frames.json")
    s = json.loads(f.read_text())["summary"]
    assert set(s["uncertainties_rad_mm"]) == set(robocal.calibration.frames.FRAME_PARAMETERS)
    np.testing.assert_allclose(s["tool_mm"], fit.info["tool"])
    back = robocal.load_result(f)
    assert_same(res, back)
    assert isinstance(back.info["frames"], robocal.calibration.FrameFit)


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_network_results_round_trip(tmp_path, dtype):
    """nn and hybrid results (torch networks, a joint map) save and load to the same numbers."""
    r = robocal.kr6r900()
    true = r.with_errors(robocal.random_errors(r, rng=1))
    q = robocal.sample_joints(r, 300, rng=2)
    c = np.zeros((6, 4, 2))
    c[1, 2, 0] = 3e-4                                          # a joint map to find
    m = robocal.calibration.JointMap(c).predict(true, q)
    fast = dict(epochs=3, hidden=(8, 8), dtype=dtype)
    for method in ("nn", "hybrid"):
        res = robocal.calibrate(r, q, m, method=method, rng=0, **fast)
        f = robocal.save_result(res, tmp_path / f"{method}-{dtype}.json")
        back = robocal.load_result(f)
        assert type(back) is type(res)
        np.testing.assert_array_equal(back.predict(q[:20]), res.predict(q[:20]))
        s = json.loads(f.read_text())["summary"]
        assert s["method"] == method
    assert s["joint_map_harmonics"] == res.info["harmonics"] > 0
    assert set(s["errors_rad_mm"]) == set(robocal.kinematics.error_names(6))   # the hybrid's LM step


def test_unsupported_torch_layers_are_named():
    import torch
    with pytest.raises(ValueError, match=r"net\[1\]: cannot save a torch layer of type Dropout"):
        rio.Network().dump(torch.nn.Sequential(torch.nn.Linear(2, 2), torch.nn.Dropout()), "net")


def test_save_refuses_overwrite_and_keeps_old_file_on_failure(tmp_path):
    res, _ = lm_result()
    f = robocal.save_result(res, tmp_path / "cal.json")
    before = f.read_bytes()
    with pytest.raises(FileExistsError):
        robocal.save_result(res, f)
    bad = robocal.CalibrationResult(res.method, res.robot, res.nominal, res.errors, res.history,
                                    res.seconds, res.identifiability, res.parameters,
                                    {"thing": object()})
    with pytest.raises(ValueError, match=r"result.info\['thing'\]: cannot save"):
        robocal.save_result(bad, f, overwrite=True)
    assert f.read_bytes() == before
    robocal.save_result(res, f, overwrite=True)
    assert sorted(os.listdir(tmp_path)) == ["cal.json"]


def test_load_refuses_foreign_files(tmp_path):
    f = tmp_path / "x.json"
    f.write_text('{"format": "other"}')
    with pytest.raises(ValueError, match="not a robocal result"):
        robocal.load_result(f)
    f.write_text("{not json")
    with pytest.raises(ValueError, match="invalid JSON"):
        robocal.load_result(f)
    f.write_text(json.dumps({"format": rio.FORMAT, "version": 1,
                             "result": {"__dataclass__": "os.path.Thing", "fields": {}}}))
    with pytest.raises(ValueError, match="only robocal classes"):
        robocal.load_result(f)
    with pytest.raises(ValueError, match="result"):
        robocal.save_result({"a": 1}, tmp_path / "y.json")


def test_free_values_round_trip():
    values = {"a": np.array([[1.0, np.nan], [np.inf, -np.inf]]), "b": (1, "x", None),
              "c": {"k": np.int64(3)}, "d": [True, 2.5], "e": np.arange(3, dtype=np.int32)}
    text = json.dumps(rio.value_out(values), allow_nan=False)
    assert_same(rio.Free().load(json.loads(text), "v"), {**values, "c": {"k": 3}})
    with pytest.raises(ValueError, match=r"v\['c'\]\[1\]: cannot save this key"):
        rio.value_out({"c": {1: 3}}, "v")


def _cv_result():
    """A hybrid_cv result whose cross-validation chooses a joint map (a 2 mrad sin(2 q2) error)."""
    r = robocal.kr6r900()
    true = r.with_errors(robocal.random_errors(r, rng=1))
    q = robocal.sample_joints(r, 80, rng=2)
    c = np.zeros((6, 2, 2))
    c[1, 1, 0] = 2e-3
    m = robocal.calibration.JointMap(c).predict(true, q) + np.random.default_rng(3).normal(0, 0.01, (80, 3))
    res = robocal.calibrate(r, q[:60], m[:60], method="hybrid_cv", rng=0, harmonics=[2],
                            networks=((4,),), epochs=3, prior="none", q_val=q[60:],
                            measured_val=m[60:])
    return res, q


def test_geometric_result_round_trip(tmp_path):
    """Full poses in a tracker frame: base, tool pose, ridge choice and identified parameters
    come back bit for bit; nominal uses the jointly fitted frames."""
    r = robocal.ur10()
    q = robocal.sample_joints(r, 40, rng=0)
    tracker = robocal.xyzrpy_to_pose([1500.0, -300.0, 200.0, 0.05, -0.1, 1.0])
    probe = robocal.xyzrpy_to_pose([5.0, -3.0, 80.0, 0.02, 0.0, 0.3])
    seen = robocal.SerialRobot(r.with_errors(robocal.random_errors(r, rng=1)).mdh,
                               tracker, probe, r.limits, r.joint_sign, r.name)
    E = seen.fk(q)
    res = robocal.calibrate(r, q, E[:, :3, 3], method="geometric", base="estimate",
                            tool="estimate", orientation=E[:, :3, :3], sigma_position=0.01,
                            sigma_orientation=1e-5, folds=4, prior="cv")
    f = robocal.save_result(res, tmp_path / "geo.json")
    back = robocal.load_result(f)
    assert_same(res, back)
    np.testing.assert_array_equal(back.predict(q), res.predict(q))
    fn = back.nominal
    np.testing.assert_array_equal(fn.base, back.robot.base)
    np.testing.assert_array_equal(fn.flange, back.robot.flange)
    np.testing.assert_array_equal(fn.mdh, r.mdh)
    s = json.loads(f.read_text())["summary"]
    assert s["method"] == "geometric" and np.shape(s["tool_mm"]) == (4, 4)


def test_hybrid_cv_result_round_trip(tmp_path):
    res, q = _cv_result()
    assert res.harmonics == 2
    f = robocal.save_result(res, tmp_path / "cv.json")
    back = robocal.load_result(f)
    assert type(back) is robocal.MappedCalibrationResult is robocal.HybridCalibrationResult
    np.testing.assert_array_equal(back.choice.fold_mse, res.choice.fold_mse)
    assert_same(res, back)
    np.testing.assert_array_equal(back.predict(q), res.predict(q))
    np.testing.assert_array_equal(back.compensate(q[:5]), res.compensate(q[:5]))
    # with a network on top (built by hand: the tiny network above is not chosen)
    from robocal.calibration import NetworkChoice
    net = robocal.calibrate(res.robot, q[:60], res.predict(q[:60]) + 0.1, method="nn", rng=0,
                            epochs=2, hidden=(4,), output="residual")
    nc = res.network_choice
    with_net = dataclasses.replace(res, network=net, network_choice=NetworkChoice(
        (4,), nc.candidates, nc.holdout_mse, True, nc.holdout))
    back = robocal.load_result(robocal.save_result(with_net, tmp_path / "cv-net.json"))
    assert_same(with_net, back)
    np.testing.assert_array_equal(back.predict(q), with_net.predict(q))
    assert np.abs(back.predict(q) - res.predict(q)).max() > 0
