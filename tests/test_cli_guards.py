"""The command line's guard rails: wrong data refused with its likely cause, file arguments
refused before anything is computed, misses that exit non-zero."""
import os
import re
import warnings

import numpy as np
import pytest

import robocal
from robocal.cli import main
from robocal.guards import ResidualWarning, check_fit


@pytest.fixture(scope="module")
def d(tmp_path_factory):
    """A KR6 with table errors measured as a probe in a tracker's frame, written right and
    with each of four mistakes; q2 and q3 stay where either one's limits hold the other."""
    d = tmp_path_factory.mktemp("guards")
    r = robocal.kr6r900()
    true = r.with_errors(robocal.random_errors(r, rng=1))
    q = robocal.sample_joints(r, 80, rng=5)
    q[:, 1:3] = np.random.default_rng(6).uniform(*np.deg2rad([-115, 40]), (80, 2))
    base = robocal.xyzrpy_to_pose([2500.0, -400.0, -700.0, 0.01, -0.02, 2.0])
    m = robocal.calibration.probe_positions(true.fk(q), base, [10.0, -5.0, 60.0])
    m = m + np.random.default_rng(3).normal(0.0, 0.02, m.shape)
    robocal.write_measurements(d / "good.csv", q, m, unit="deg")

    def plain(name, joints, xyz):          # as written by hand: no unit comment
        rows = [",".join(f"q{i}" for i in range(1, 7)) + ",x,y,z"]
        rows += [",".join(repr(float(v)) for v in row) for row in np.hstack([joints, xyz])]
        (d / name).write_text("\n".join(rows) + "\n")
    plain("radians.csv", q, m)
    plain("q23.csv", np.rad2deg(q[:, [0, 2, 1, 3, 4, 5]]), m)
    plain("yz.csv", np.rad2deg(q), m[:, [0, 2, 1]])
    return d


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("file, unit, robot, cause", [
    ("radians.csv", "deg", "kr6r900", "the joint columns look like radians: --unit rad"),
    ("q23.csv", "deg", "kr6r900", "joint columns q2 and q3 swapped"),
    ("yz.csv", "deg", "kr6r900", "two position columns swapped (x/y or x/z or y/z: the "
                                 "positions are a mirror image"),
    ("good.csv", "deg", "ur10", "data of another robot: --robot kr6r900"),
])
def test_a_wrong_fit_is_refused_with_its_cause(d, capsys, file, unit, robot, cause):
    argv = ["calibrate", d / file, "--robot", robot, "--unit", unit, "--frames", "estimate",
            "--out", d / f"out_{file}", "-q"]
    code, out, err = run(capsys, *argv)
    assert code == 1 and out == "" and not (d / f"out_{file}.json").exists()
    assert err.startswith("robocal: refused:") and err.count("\n") == 1      # one line
    assert cause in err and "mm RMS once undone" in err
    rms = float(err.split("the fit leaves ")[1].split(" mm RMS")[0])
    assert rms > 50                                                         # mm, far off
    # undone, the frames alone leave what the table errors make (about 1 mm)
    undone = float(err.split(cause)[1].split("(")[1].split(" mm")[0])
    assert undone < 3.0
    code, out, err = run(capsys, *argv, "--force")
    assert code == 0 and (d / f"out_{file}.json").exists() and cause in out


def test_the_right_file_passes_and_the_api_warns(d, capsys):
    code, out, _ = run(capsys, "calibrate", d / "good.csv", "--robot", "kr6r900", "--unit", "deg",
                       "--frames", "estimate", "--out", d / "good", "-q")
    assert code == 0 and "warnings:" not in out
    m = robocal.read_measurements(d / "yz.csv", "deg")
    with pytest.warns(ResidualWarning, match="two position columns swapped"):
        check = check_fit(robocal.kr6r900(), m.q, m.measured_position, 200.0, warn=True)
    assert not check.ok and check.frames_rms > 50
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_fit(robocal.kr6r900(), m.q, m.measured_position, 0.1).ok


def test_joints_outside_the_limits_name_the_file_and_unit(d, capsys):
    code, _, err = run(capsys, "compensate", d / "good.json", d / "q23.csv", "--unit", "rad",
                       "--out", d / "c.csv")
    assert code == 2 and "TARGETS" in err and "q23.csv" in err
    assert "read with --unit rad; the values fit with --unit deg" in err
    code, _, err = run(capsys, "compensate", d / "good.json", d / "good.csv", "--unit", "rad",
                       "--out", d / "c.csv")
    assert code == 2 and "TARGETS: " in err and "the file says joints in deg, but --unit rad" in err


def test_compensation_misses_exit_1(d, capsys):
    res = robocal.load_result(d / "good.json")
    q = robocal.sample_joints(res.nominal, 50, rng=2)
    (d / "rad_targets.csv").write_text("q1,q2,q3,q4,q5,q6,x,y,z\n" + "".join(
        ",".join(map(repr, row)) + "\n" for row in np.hstack([q, res.predict(q)]).tolist()))
    code, _, err = run(capsys, "compensate", d / "good.json", d / "rad_targets.csv", "--unit",
                       "deg", "--out", d / "c.csv", "-q")
    assert code == 2 and "is --unit right" in err and "rad_targets.csv" in err
    far = res.predict(q)
    far[0] += 600.0 * (far[0] - res.nominal.base[:3, 3]) / np.linalg.norm(far[0] - res.nominal.base[:3, 3])
    robocal.write_measurements(d / "far.csv", q, far, unit="deg")
    code, out, err = run(capsys, "compensate", d / "good.json", d / "far.csv", "--unit", "deg",
                         "--out", d / "c.csv", "-q")
    assert code == 1 and "refused:" in err and "1 miss by more than --max-miss" in err
    assert not (d / "c.csv").exists()
    code, out, _ = run(capsys, "compensate", d / "good.json", d / "far.csv", "--unit", "deg",
                       "--out", d / "c.csv", "-q", "--force")
    assert code == 0 and "warning: 1 commands miss" in out and (d / "c.csv").exists()


@pytest.mark.parametrize("option, value, message", [
    ("--out", "", "--out: empty file name"),
    ("--out", "{d}", "names a folder"),
    ("--out", "{d}/sub/", "names a folder"),
    ("--out", "a\x00b", "control characters"),
    ("--out", "\x1b[31mred", "control characters"),
    ("--out", "\ufeffname", "byte-order mark"),
    ("--out", "{d}/dangling", "a link to a missing file"),
    ("MEASUREMENTS", "{d}", "is a folder"),
    ("MEASUREMENTS", "{d}/dangling.json", "a link to a missing file"),
    ("MEASUREMENTS", "\ufeff{d}/good.csv", "byte-order mark"),
    ("MEASUREMENTS", "{d}/good.csv\n", "control characters"),
    ("--robot", "{d}/none.toml", "--robot: {d}/none.toml: no such robot file"),
])
def test_file_arguments_refused_before_computing(d, capsys, monkeypatch, option, value, message):
    for link in ("dangling.json", "dangling"):
        if not os.path.lexists(d / link):
            os.symlink(d / "nowhere", d / link)
    (d / "sub").mkdir(exist_ok=True)
    monkeypatch.setattr(robocal.kinematics.robot_file, "load_robot",
                        lambda *a: pytest.fail("computed before the file checks"))
    args = {"MEASUREMENTS": str(d / "good.csv"), "--out": str(d / "new"), "--robot": "kr6r900"}
    args[option] = value.format(d=d)
    code, out, err = run(capsys, "calibrate", args["MEASUREMENTS"], "--robot", args["--robot"],
                         "--unit", "deg", "--out", args["--out"])
    assert code == 2 and out == "" and message.format(d=d) in err and option in err
    assert err.isprintable() or err.endswith("\n") and err[:-1].isprintable()
    assert sorted(p.name for p in d.iterdir() if p.name.startswith(".")) == []


def test_version(capsys):
    code, out, _ = run(capsys, "--version")
    assert code == 0 and out == f"robocal {robocal.__version__}\n"


def test_fix_holds_the_named_parameters_or_is_refused_by_name(d, capsys):
    code, out, _ = run(capsys, "calibrate", d / "good.csv", "--robot", "kr6r900", "--unit",
                       "deg", "--frames", "estimate", "--out", d / "fx", "--fix", "dtheta2, dd3",
                       "-q")
    res = robocal.load_result(d / "fx.json")
    assert code == 0 and res.info["fixed"] == ["dtheta2", "dd3"]
    assert res.errors[1, 2] == 0.0 and res.errors[2, 3] == 0.0          # held at nominal
    assert re.search(r"dtheta2 +[-+]\d\.\d+e[-+]\d+ rad  fixed", out)
    assert re.search(r"dtheta3 +[-+]\d\.\d+e[-+]\d+ \+- \S+ rad", out)   # the others fitted
    code, _, err = run(capsys, "calibrate", d / "good.csv", "--robot", "kr6r900", "--unit", "deg",
                       "--frames", "estimate", "--out", d / "fx2", "--fix", "dtheta9", "-q")
    assert code == 2 and "--fix: unknown parameter name(s) ['dtheta9']" in err
    code, _, err = run(capsys, "calibrate", d / "good.csv", "--robot", "kr6r900", "--unit", "deg",
                       "--frames", "estimate", "--method", "ga", "--out", d / "fx3",
                       "--fix", "dtheta2", "-q")
    assert code == 2 and "--fix: --method ga cannot hold parameters; --method geometric" in err
    assert not (d / "fx2.json").exists() and not (d / "fx3.json").exists()


def test_fitted_base_rotation_prints_as_roll_pitch_yaw_with_its_sigma(d, capsys):
    """Held with the first joint's errors (which it absorbs otherwise), the joint fit
    determines the base rotation: roll/pitch/yaw in degrees, the 1-sigma carried over from
    the rotation vector's covariance."""
    from robocal.kinematics.rotations import rotation_to_rpy
    code, out, _ = run(capsys, "calibrate", d / "good.csv", "--robot", "kr6r900", "--unit",
                       "deg", "--frames", "estimate", "--out", d / "rpy", "-q",
                       "--fix", "dalpha1,da1,dtheta1,dd1,dd2,dtheta6,dd6")
    assert code == 0
    res = robocal.load_result(d / "rpy.json")
    ident = res.info["identified"]
    k = ident.names.index("base_rx")
    assert [ident.status[nm] for nm in ident.names[k:k + 3]] == ["determined"] * 3
    rotvec_std = np.rad2deg(ident.std[k:k + 3])
    want = np.rad2deg(rotation_to_rpy(res.info["base"][:3, :3]))
    for name, deg in zip(("base_roll", "base_pitch", "base_yaw"), want):
        value, std = re.search(rf"{name} +(\S+) \+- (\S+) deg", out).groups()
        assert abs(float(value) - deg) <= 1e-6 * max(1.0, abs(deg)), name     # 7 digits
        assert 0.2 * rotvec_std.min() < float(std) < 5 * rotvec_std.max(), name
    assert abs(want[2] - np.rad2deg(2.0)) < 0.1        # set: yaw 2 rad
