"""The robocal command line: calibrate, report, compensate, export; errors and exit codes."""
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import robocal
from robocal.cli import distance_stats, main

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A KR6 with table errors, measured as a probe in a tracker's frame (joints in deg),
    and the same poses as flange positions in the robot's frame (joints in rad)."""
    d = tmp_path_factory.mktemp("cli")
    r = robocal.kr6r900()
    true = r.with_errors(robocal.random_errors(r, rng=1))
    data = robocal.make_dataset(r, true, 100, rng=2, noise=0.02)
    base = robocal.xyzrpy_to_pose([2500.0, -400.0, -700.0, 0.01, -0.02, 2.0])
    m = robocal.calibration.probe_positions(true.fk(data.q), base, [10.0, -5.0, 60.0])
    m = m + np.random.default_rng(3).normal(0.0, 0.02, m.shape)
    robocal.write_measurements(d / "tracker.csv", data.q, m, unit="deg")
    robocal.write_measurements(d / "flange.csv", data.q, data.measured_position, unit="rad")
    return d


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def stats_line(out, label):
    """The five numbers (n, rms, mean, p90, max) of a report line."""
    line = next(x for x in out.splitlines() if x.strip().startswith(label))
    return [float(v) for v in line.split()[-5:]]


@pytest.fixture(scope="module")
def estimated(files):
    """One tracker-frame calibration with a holdout, shared by several tests."""
    out = files / "est"
    code = main(["calibrate", str(files / "tracker.csv"), "--robot", "kr6r900", "--unit", "deg",
                 "--out", str(out), "--frames", "estimate", "--holdout", "0.2", "--seed", "0",
                 "-q"])
    assert code == 0
    return Path(str(out) + ".json")


def test_calibrate_writes_a_loadable_result_and_reports(files, capsys):
    code, out, err = run(capsys, "calibrate", files / "tracker.csv", "--robot", "kr6r900",
                         "--unit", "deg", "--out", files / "r1", "--frames", "estimate",
                         "--holdout", "0.25", "--seed", "4")
    assert code == 0
    assert "calibrating KUKA KR 6 R900 sixx with geometric on 75 poses (25 held out)" in err
    res = robocal.load_result(files / "r1.json")
    assert isinstance(res, robocal.CalibrationResult) and res.method == "geometric"
    summary = json.loads((files / "r1.json").read_text())["summary"]["data"]
    assert len(summary["holdout_rows"]) == 25 and summary["frames"] == "estimate"
    # the printed numbers are the result's errors on the rows it names
    m = robocal.read_measurements(files / "tracker.csv", unit="deg")
    val = summary["holdout_rows"]
    want = distance_stats(res.predict(m.q[val]), m.measured_position[val])
    got = stats_line(out, "calibrated, holdout")
    np.testing.assert_allclose(got, [25, want["rms"], want["mean"], want["p90"], want["max"]],
                               rtol=1e-3, atol=1e-4)
    assert got[1] < 0.2                                          # mm, after calibration
    assert stats_line(out, "nominal, holdout")[1] > 0.5          # mm, before
    # identified parameters with uncertainties, and the jointly fitted frames (the base
    # translation is redundant with the first joint's errors: undetermined on its own)
    assert re.search(r"dtheta2 +[-+]\d\.\d+e[-+]\d+ \+- \d\.\d+e[-+]\d+ rad", out)
    assert re.search(r"base_x +\+2\.49\d+e\+03 mm  undetermined", out)
    # the base rotation as roll/pitch/yaw in degrees (set: 0.01, -0.02, 2.0 rad)
    for name, deg in (("base_roll", 0.573), ("base_pitch", -1.146), ("base_yaw", 114.59)):
        value = re.search(rf"{name} +(\S+) (?:\+- \S+ )?deg", out).group(1)
        assert abs(float(value) - deg) < 0.05, name
    assert "warnings:" not in out
    assert f"wrote {files / 'r1.json'}" in out


def test_frame_trap_exits_2_with_the_flag_to_pass(files, capsys):
    code, out, err = run(capsys, "calibrate", files / "tracker.csv", "--robot", "kr6r900",
                         "--unit", "deg", "--out", files / "trap", "-q")
    assert code == 2 and out == "" and "pass --frames estimate" in err
    assert "base='estimate'" not in err and not (files / "trap.json").exists()
    code, out, err = run(capsys, "calibrate", files / "tracker.csv", "--robot", "kr6r900",
                         "--unit", "deg", "--out", files / "trap", "-q", "--force")
    assert code == 0 and (files / "trap.json").exists()
    assert "warnings:" in out and "the fit leaves" in out
    assert stats_line(out, "nominal, training")[1] > 1000


def test_flange_data_with_the_robot_file_and_frames_method(files, capsys):
    code, out, _ = run(capsys, "calibrate", files / "flange.csv", "--robot",
                       ROOT / "examples" / "kr6r900.toml", "--unit", "rad", "--out", files / "rf",
                       "-q")
    assert code == 0 and stats_line(out, "calibrated, training")[1] < 0.1
    code, out, _ = run(capsys, "calibrate", files / "tracker.csv", "--robot", "kr6r900",
                       "--unit", "deg", "--out", files / "fr", "--method", "frames", "-q")
    assert code == 0 and "tool_z" in out
    assert robocal.load_result(files / "fr.json").method == "frames"


def test_never_overwrites(files, estimated, capsys):
    before = estimated.read_bytes()
    code, _, err = run(capsys, "calibrate", files / "tracker.csv", "--robot", "kr6r900",
                       "--unit", "deg", "--out", estimated.with_suffix(""), "-q")
    assert code == 2 and "exists; robocal never overwrites" in err
    assert estimated.read_bytes() == before


@pytest.mark.parametrize("argv, message", [
    (["calibrate", "{d}/tracker.csv", "--robot", "kr6r900", "--out", "{d}/x"],
     "the following arguments are required: --unit"),
    (["calibrate", "{d}/tracker.csv", "--robot", "kr6r900", "--unit", "rad", "--out", "{d}/x"],
     "MEASUREMENTS: {d}/tracker.csv: the file says joints in deg, but --unit rad"),
    (["calibrate", "{d}/missing.csv", "--robot", "kr6r900", "--unit", "rad", "--out", "{d}/x"],
     "missing.csv"),
    (["calibrate", "{d}/tracker.csv", "--robot", "kr16", "--unit", "deg", "--out", "{d}/x"],
     "robot: expected one of"),
    (["calibrate", "{d}/tracker.csv", "--robot", "kr6r900", "--unit", "deg", "--out", "{d}/x",
      "--holdout", "1.5"], "--holdout: expected a fraction in [0, 1)"),
    (["calibrate", "{d}/tracker.csv", "--robot", "kr6r900", "--unit", "deg", "--out", "{d}/x",
      "--method", "magic"], "argument --method: invalid choice"),
    (["calibrate", "{d}/short.csv", "--robot", "kr6r900", "--unit", "rad", "--out", "{d}/x"],
     "short.csv has 5 joint columns, the robot 'KUKA KR 6 R900 sixx' has 6 joints"),
    (["calibrate", "{d}/broken.csv", "--robot", "kr6r900", "--unit", "rad", "--out", "{d}/x"],
     "broken.csv, line 3, column 'q2': not a number: 'abc'"),
    (["calibrate", "{d}/tracker.csv", "--robot", "kr6r900", "--unit", "deg", "--out",
      "{d}/nofolder/x"], "--out: folder"),
    (["report", "{d}/nothing.json"], "RESULT: {d}/nothing.json: no such result file"),
    (["report", "{d}/tracker.csv"], "not a robocal result file"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
])
def test_bad_input_exits_2_with_a_message(files, capsys, argv, message):
    robocal.write_measurements(files / "short.csv", np.zeros((3, 5)), np.ones((3, 3)), "rad",
                               overwrite=True)
    (files / "broken.csv").write_text("q1,q2,q3,q4,q5,q6,x,y,z\n0,0,0,0,0,0,1,2,3\n"
                                      "0,abc,0,0,0,0,1,2,3\n")
    code, out, err = run(capsys, *[a.format(d=files) for a in argv])
    assert code == 2
    assert message.format(d=files) in err and err.count("robocal: error:") == 1
    assert not (files / "x.json").exists()


def test_failure_exits_1(files, capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("the solver diverged")
    monkeypatch.setattr(robocal.calibration, "calibrate", broken)
    code, _, err = run(capsys, "calibrate", files / "flange.csv", "--robot", "kr6r900",
                       "--unit", "rad", "--out", files / "never", "-q")
    assert code == 1 and "failed: RuntimeError: the solver diverged" in err
    assert not (files / "never.json").exists()


def test_report_with_a_test_file(files, estimated, capsys):
    code, out, _ = run(capsys, "report", estimated, "--test", files / "tracker.csv",
                       "--unit", "deg")
    assert code == 0
    res = robocal.load_result(estimated)
    m = robocal.read_measurements(files / "tracker.csv", unit="deg")
    want = distance_stats(res.predict(m.q), m.measured_position)
    np.testing.assert_allclose(stats_line(out, "calibrated, test")[1], want["rms"], rtol=1e-3)
    assert stats_line(out, "calibrated, holdout")[0] == 20      # stored with the result
    assert "dtheta2" in out
    want = distance_stats(res.nominal.fk(m.q)[:, :3, 3], m.measured_position)
    np.testing.assert_allclose(stats_line(out, "nominal, test")[1], want["rms"], rtol=1e-3)
    assert stats_line(out, "nominal, test")[1] > 5 * stats_line(out, "calibrated, test")[1]
    assert "80 of 100 rows of --test" in out and "are training rows" in out
    # the same poses measured from another tracker position
    moved = robocal.xyzrpy_to_pose([1000.0, 200.0, 0.0, 0.0, 0.0, 0.5])
    x = m.measured_position @ moved[:3, :3].T + moved[:3, 3]
    robocal.write_measurements(files / "moved.csv", m.q[:30], x[:30], unit="deg")
    code, out, _ = run(capsys, "report", estimated, "--test", files / "moved.csv", "--unit", "deg")
    assert code == 0 and "rows of --test" not in out
    assert re.search(r"lies \S+ mm RMS from the calibrated model, 0\.\d+ mm once its frames are "
                     "fitted again: another tracker set-up", out)
    code, _, err = run(capsys, "report", estimated, "--test", files / "tracker.csv")
    assert code == 2 and "--unit: required with --test" in err


def test_compensate(files, estimated, capsys):
    res = robocal.load_result(estimated)
    q = robocal.sample_joints(res.nominal, 6, rng=9)
    targets = res.predict(q) + [0.4, -0.3, 0.2]            # a little off: commands must move
    robocal.write_measurements(files / "targets.csv", q, targets, unit="deg")
    code, out, _ = run(capsys, "compensate", estimated, files / "targets.csv", "--unit", "deg",
                       "--out", files / "cmds.csv", "-q")
    assert code == 0 and "6 commands" in out
    cmds = robocal.read_measurements(files / "cmds.csv", unit="deg")
    np.testing.assert_allclose(res.predict(cmds.q), targets, atol=1e-6)
    np.testing.assert_allclose(cmds.measured_position, targets, atol=1e-6)
    assert np.abs(cmds.q - q).max() > 1e-5
    code, _, err = run(capsys, "compensate", estimated, files / "targets.csv", "--unit", "deg",
                       "--out", files / "cmds.csv")
    assert code == 2 and "exists" in err


def test_export_keeps_the_input_urdf(files, capsys):
    urdf = ROOT / "examples" / "kr6r900sixx.urdf"
    code, _, _ = run(capsys, "calibrate", files / "flange.csv", "--robot", urdf, "--unit", "rad",
                     "--out", files / "from_urdf", "-q")
    assert code == 0
    code, out, _ = run(capsys, "export", files / "from_urdf.json", "--urdf", files / "named.urdf",
                       "--effort", "12")
    assert code == 0 and f"names, meshes and limits as in {urdf}" in out
    text = (files / "named.urdf").read_text()
    assert 'name="joint_a1"' in text and 'name="joint_1"' not in text and 'effort="12.0"' in text
    res = robocal.load_result(files / "from_urdf.json")
    q = robocal.sample_joints(res.robot, 100, rng=1)
    assert np.abs(robocal.from_urdf(files / "named.urdf").fk(q) - res.robot.fk(q)).max() < 1e-6


def test_export(files, estimated, capsys):
    code, out, _ = run(capsys, "export", estimated, "--urdf", files / "cal.urdf",
                       "--name", "kr6_cal")
    assert code == 0 and re.search(r"FK matches to \S+ mm", out)
    res = robocal.load_result(estimated)
    back = robocal.from_urdf(files / "cal.urdf")
    q = robocal.sample_joints(res.nominal, 100, rng=1)
    assert np.abs(back.fk(q)[:, :3, 3] - res.predict(q)).max() < 1e-9 * 3000
    assert '<robot name="kr6_cal">' in (files / "cal.urdf").read_text()
    code, _, err = run(capsys, "export", estimated, "--urdf", files / "cal.urdf")
    assert code == 2 and "never overwrites" in err
    code, _, _ = run(capsys, "export", "ur10", "--urdf", files / "ur10.urdf")
    assert code == 0
    q = robocal.sample_joints(robocal.ur10(), 50, rng=2)
    np.testing.assert_allclose(robocal.from_urdf(files / "ur10.urdf").fk(q), robocal.ur10().fk(q),
                               atol=1e-9)


@pytest.mark.parametrize("command", [[], ["calibrate"], ["report"], ["compensate"], ["export"]])
def test_help(capsys, command):
    code, out, _ = run(capsys, *command, "--help")
    assert code == 0 and out.startswith("usage: robocal")


def test_no_command(capsys):
    code, _, err = run(capsys)
    assert code == 2 and "usage: robocal" in err


def test_python_dash_m(files, tmp_path):
    """The real process: python -m robocal, its exit status and streams."""
    proc = subprocess.run([sys.executable, "-m", "robocal", "calibrate",
                           str(files / "flange.csv"), "--robot", "kr6r900",
                           "--unit", "rad", "--out", str(tmp_path / "sub"), "--holdout", "0.1"],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "calibrating" in proc.stderr and "calibrated, holdout" in proc.stdout
    assert robocal.load_result(tmp_path / "sub.json").method == "lm"


def test_the_howto_example_numbers(tmp_path, capsys):
    """The README / how-to example, on the files in examples/: the numbers the page shows."""
    ex = ROOT / "examples"
    code, out, _ = run(capsys, "calibrate", ex / "kr6_tracker.csv", "--robot", ex / "kr6r900.toml",
                       "--unit", "deg", "--frames", "estimate", "--holdout", "0.2",
                       "--out", tmp_path / "my_kr6", "-q")
    assert code == 0
    np.testing.assert_allclose(stats_line(out, "calibrated, training"),
                               [48, 0.0323, 0.0297, 0.0437, 0.0656], atol=2e-4)
    np.testing.assert_allclose(stats_line(out, "calibrated, holdout"),
                               [12, 0.0436, 0.0401, 0.0626, 0.0736], atol=2e-4)
    code, out, _ = run(capsys, "compensate", tmp_path / "my_kr6.json", ex / "kr6_targets.csv",
                       "--unit", "deg", "--out", tmp_path / "commands.csv", "-q")
    assert code == 0 and "5 commands" in out


def _angle_deg(R1, R2):
    from scipy.spatial.transform import Rotation
    return np.rad2deg(Rotation.from_matrix(np.swapaxes(R1, -1, -2) @ R2).magnitude())


def test_orientation_columns_reach_the_geometric_fit(tmp_path, capsys):
    """6-D data on the command line: roll/pitch/yaw columns in deg, or a rotation vector in rad."""
    from scipy.spatial.transform import Rotation
    r = robocal.kr6r900()
    true = r.with_errors(robocal.random_errors(r, rng=1))
    q = robocal.sample_joints(r, 80, rng=5)
    base = robocal.xyzrpy_to_pose([2500.0, -400.0, -700.0, 0.01, -0.02, 2.0])
    T = base @ true.fk(q) @ robocal.xyzrpy_to_pose([10.0, -5.0, 60.0, 0.1, 0.2, 0.3])
    m = T[:, :3, 3] + np.random.default_rng(3).normal(0.0, 0.02, (80, 3))
    robocal.write_measurements(tmp_path / "six.csv", q, m, "deg", orientation=T[:, :3, :3])
    back = robocal.read_measurements(tmp_path / "six.csv", "deg")
    assert _angle_deg(back.orientation, T[:, :3, :3]).max() < 1e-9
    assert "roll_deg,pitch_deg,yaw_deg" in (tmp_path / "six.csv").read_text()
    rv = Rotation.from_matrix(T[:, :3, :3]).as_rotvec()
    (tmp_path / "rv.csv").write_text("q1,q2,q3,q4,q5,q6,x,y,z,rotvec_x_rad,rotvec_y_rad,"
                                     "rotvec_z_rad\n" + "".join(",".join(map(repr, row)) + "\n"
                                     for row in np.hstack([q, m, rv]).tolist()))
    assert _angle_deg(robocal.read_measurements(tmp_path / "rv.csv", "rad").orientation,
                      T[:, :3, :3]).max() < 1e-9
    for name, unit in (("six.csv", "deg"), ("rv.csv", "rad")):
        code, out, _ = run(capsys, "calibrate", tmp_path / name, "--robot", "kr6r900", "--unit",
                           unit, "--frames", "estimate", "--method", "geometric",
                           "--out", tmp_path / f"g_{name}", "-q")
        assert code == 0 and stats_line(out, "calibrated, training")[1] < 0.1
        res = robocal.load_result(tmp_path / f"g_{name}.json")
        assert _angle_deg(res.robot.fk(q)[:, :3, :3], T[:, :3, :3]).max() < 0.01     # deg
    # the default joint fit uses them too; lm fits positions only and says so
    code, out, _ = run(capsys, "calibrate", tmp_path / "six.csv", "--robot", "kr6r900", "--unit",
                       "deg", "--frames", "estimate", "--out", tmp_path / "default", "-q")
    res = robocal.load_result(tmp_path / "default.json")
    assert code == 0 and res.method == "geometric" and res.info["orientation"] is True
    assert _angle_deg(res.robot.fk(q)[:, :3, :3], T[:, :3, :3]).max() < 0.01     # deg
    code, out, _ = run(capsys, "calibrate", tmp_path / "six.csv", "--robot", "kr6r900", "--unit",
                       "deg", "--frames", "estimate", "--method", "lm", "--out", tmp_path / "lm",
                       "-q")
    assert code == 0 and "--method lm fits positions only (--method geometric uses both)" in out


@pytest.mark.parametrize("header, message", [
    ("q1,x,y,z,roll,pitch,yaw", "orientation columns .*the form and the unit in the names"),
    ("q1,x,y,z,roll_deg,pitch_deg,yaw_rad", "orientation columns"),
    ("q1,x,y,z,roll_deg,pitch_deg", "orientation columns"),
    ("q1,x,y,z,roll_deg,pitch_deg,yaw_deg,rotvec_x_deg", "orientation columns"),
])
def test_orientation_columns_must_state_form_and_unit(tmp_path, header, message):
    f = tmp_path / "o.csv"
    f.write_text(header + "\n" + ",".join(["0.5"] * len(header.split(","))) + "\n")
    with pytest.raises(robocal.FileFormatError, match="o.csv, line 1: " + message):
        robocal.read_measurements(f, "rad")


def test_report_plot_and_iso_numbers(files, estimated, capsys):
    res = robocal.load_result(estimated)
    m = robocal.read_measurements(files / "tracker.csv", unit="deg")
    q = np.repeat(m.q[:4], 5, axis=0)                      # four poses, five times each
    x = res.predict(q) + [0.05, 0.0, 0.0] + np.random.default_rng(0).normal(0, 0.01, (20, 3))
    robocal.write_measurements(files / "repeat.csv", q, x, unit="deg")
    code, out, _ = run(capsys, "report", estimated, "--test", files / "repeat.csv", "--unit",
                       "deg", "--plot", files / "errors.png")
    assert code == 0 and (files / "errors.png").stat().st_size > 10_000
    line = next(s for s in out.splitlines() if s.startswith("ISO 9283-style"))
    assert "over 4 poses of --test measured up to 5 times" in line
    ap = float(re.search(r"(\S+) mm calibrated", line).group(1))
    rp = float(re.search(r"RP max (\S+) mm", line).group(1))
    assert 0.04 < ap < 0.07 and 0.02 < rp < 0.08           # the offset, and 3 sigma of noise
    code, _, err = run(capsys, "report", estimated, "--plot", files / "e2.png")
    assert code == 2 and "--plot: expected a .png, .pdf or .svg file name, with --test" in err
