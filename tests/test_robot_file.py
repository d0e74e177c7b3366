"""Robot files (TOML), rigid-frame checks, and calibrate's frames: 4x4 arrays and the frame trap."""
import warnings
from pathlib import Path

import numpy as np
import pytest

import robocal
from robocal import load_robot
from robocal.kinematics import check_rigid, read_robot_file, robot_from_table

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def fk_diff(a, b, n=200):
    q = robocal.sample_joints(b, n, rng=0)
    return float(np.abs(a.fk(q) - b.fk(q)).max())


def test_example_files_are_the_builtin_robots():
    kr6 = load_robot(EXAMPLES / "kr6r900.toml")
    assert fk_diff(kr6, robocal.kr6r900()) < 1e-9
    np.testing.assert_allclose(kr6.limits, robocal.kr6r900().limits, rtol=1e-15)
    np.testing.assert_array_equal(kr6.joint_sign, robocal.kr6r900().joint_sign)
    assert kr6.name == "KUKA KR 6 R900 sixx"
    ur = load_robot(EXAMPLES / "ur10_dh.toml")      # standard DH in metres and radians
    assert fk_diff(ur, robocal.ur10()) < 1e-9


def test_load_robot_names_and_urdf():
    assert load_robot("ur10").name == "Universal Robots UR10"
    assert fk_diff(load_robot(str(EXAMPLES / "kr6r900sixx.urdf")), robocal.kr6r900()) < 1e-9
    with pytest.raises(ValueError, match=r"robot: expected one of \['kr6r900', 'ur10'\]"):
        load_robot("kr16")


def write(tmp_path, text, name="arm.toml"):
    f = tmp_path / name
    f.write_text(text)
    return f


HEAD = 'convention = "modified"\nlength_unit = "m"\nangle_unit = "deg"\n'


def test_units_frames_and_array_of_tables(tmp_path):
    f = write(tmp_path, HEAD + """
name = "two"
[[joints]]
alpha = 0
a = 0
theta = 90
d = 0.5
limits = [-90, 90]
[[joints]]
alpha = 90
a = 0.25
theta = 0
d = 0
sign = -1
limits = [-45, 45]
[base]
xyz = [1, 2, 3]
rpy = [0, 0, 180]
[flange]
xyz = [0, 0, 0.1]
""")
    r = read_robot_file(f)
    np.testing.assert_allclose(r.mdh, [[0, 0, np.pi / 2, 500], [np.pi / 2, 250, 0, 0]])
    np.testing.assert_allclose(r.limits, [[-np.pi / 2, np.pi / 2], [-np.pi / 4, np.pi / 4]])
    np.testing.assert_array_equal(r.joint_sign, [1, -1])
    np.testing.assert_allclose(r.base, [[-1, 0, 0, 1000], [0, -1, 0, 2000], [0, 0, 1, 3000],
                                        [0, 0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(r.flange[:3, 3], [0, 0, 100])
    # by hand at q = 0: base . Rz(90) Tz(500) . Rx(90) Tx(250) Rz(0) . Tz(100)
    T = r.base @ robocal.kinematics.mdh_transform(0, 0, np.pi / 2, 500) @ \
        robocal.kinematics.mdh_transform(np.pi / 2, 250, 0, 0) @ r.flange
    np.testing.assert_allclose(r.fk([0.0, 0.0]), T, atol=1e-12)
    assert r.name == "two"


def test_standard_table_matches_standard_dh_fk():
    from robocal.kinematics.ur import UR10_DH
    r = robot_from_table(UR10_DH, "standard", limits=np.tile([-6.3, 6.3], (6, 1)))
    q = np.random.default_rng(1).uniform(-3, 3, (50, 6))
    np.testing.assert_allclose(r.fk(q), robocal.kinematics.standard_dh_fk(UR10_DH, q), atol=1e-9)


@pytest.mark.parametrize("text, message", [
    ('length_unit = "mm"\nangle_unit = "deg"\njoints = []', "'convention' is required"),
    (HEAD.replace('"m"', '"inch"') + "joints = []", "length_unit = 'inch'; expected one of"),
    (HEAD + "joints = []", "expected 'joints', a list of rows"),
    (HEAD + "joints = [{alpha = 0, a = 0, theta = 0, limits = [-1, 1]}]",
     r"joints\[0\] \(joint 1\): missing \['d'\]"),
    (HEAD + "joints = [{alpha = 0, a = 0, theta = 0, d = 0, lim = [-1, 1], limits = [-1, 1]}]",
     r"unknown keys \['lim'\]"),
    (HEAD + "joints = [{alpha = 0, a = 0, theta = 0, d = 0, limits = [1, -1]}]",
     "limits: low 1.0 > high -1.0"),
    (HEAD + "joints = [{alpha = 0, a = 0, theta = 0, d = 'x', limits = [-1, 1]}]",
     r"joints\[0\] \(joint 1\) d: expected a finite number, got 'x'"),
    (HEAD + "joints = [{alpha = 0, a = 0, theta = 0, d = 0, sign = 2, limits = [-1, 1]}]",
     "sign: expected \\+1 or -1"),
    (HEAD + "joints = [{alpha = 0, a = 0, theta = 0, d = 0, limits = [-1, 1]}]\n"
            "[base]\nmatrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]",
     "base: expected a rigid transform .* reflection"),
    (HEAD + "joints = [{alpha = 0, a = 0, theta = 0, d = 0, limits = [-1, 1]}]\n"
            "[flange]\nxyz = [1, 2]", r"\[flange\] xyz: expected \[x, y, z\]"),
    (HEAD + "joint = []", r"unknown keys \['joint'\]"),
    (HEAD + "name = = 1\n", "not valid TOML: .*line 4"),
])
def test_bad_files_name_file_and_key(tmp_path, text, message):
    f = write(tmp_path, text)
    with pytest.raises(ValueError, match="arm.toml: .*" + message):
        read_robot_file(f)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.toml: no such robot file"):
        load_robot(tmp_path / "nope.toml")


def test_check_rigid():
    T = robocal.xyzrpy_to_pose([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(check_rigid(T, "base"), T)
    bad = T.copy()
    bad[:3, :3] *= 1.01
    with pytest.raises(ValueError, match=r"tool: .* not orthonormal \(\|R\^T R - I\| = 0.0201"):
        check_rigid(bad, "tool")
    bad = T.copy()
    bad[3, 0] = 1.0
    with pytest.raises(ValueError, match=r"last row \(0, 0, 0, 1\)"):
        check_rigid(bad, "base")
    with pytest.raises(ValueError, match=r"shape \(4, 4\) mm, got shape \(3,\)"):
        check_rigid([1.0, 2.0, 3.0], "base")


# --------------------------------------------------------------------------- calibrate's frames
@pytest.fixture(scope="module")
def tracker_data():
    r = robocal.kr6r900()
    true = r.with_errors(robocal.random_errors(r, rng=1))
    d = robocal.make_dataset(r, true, 60, rng=2, noise=0)
    base = robocal.xyzrpy_to_pose([2200.0, 300.0, -500.0, 0.02, -0.01, 1.3])
    tool = robocal.xyzrpy_to_pose([5.0, -3.0, 120.0, 0.0, 0.0, 0.0])
    m = robocal.calibration.probe_positions(true.fk(d.q), base, tool[:3, 3])
    return r, d, base, tool, m


def test_frame_trap_warns_with_the_distance_and_the_hint(tracker_data):
    r, d, _, _, m = tracker_data
    rms = np.sqrt(np.mean(np.sum((r.fk(d.q)[:, :3, 3] - m) ** 2, axis=1)))
    assert rms > 1000
    with pytest.warns(UserWarning, match=rf"lie {rms:.0f} mm RMS .*base='estimate', "
                                         r"tool='estimate'") as rec:
        robocal.calibrate(r, d.q, m)
    assert rec[0].filename == __file__            # points at the caller
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # no warning with the frames handled
        res = robocal.calibrate(r, d.q, m, base="estimate", tool="estimate")
        robocal.calibrate(r, d.q, m, method="frames")
        robocal.calibrate(r, d.q, d.measured_position)   # simulated flange data: silent
    assert np.sqrt(res.train_mse) < 1.0


def test_frame_trap_threshold(tracker_data):
    r, d, _, _, _ = tracker_data
    from robocal.calibration.core import FRAME_TRAP_MM
    assert FRAME_TRAP_MM == 100.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # a 90 mm tool offset is under the threshold
        robocal.calibrate(r, d.q, d.measured_position + [90.0, 0.0, 0.0])
    with pytest.warns(UserWarning, match="lie 110 mm RMS"):
        robocal.calibrate(r, d.q, d.measured_position + [0.0, 110.0, 0.0])


def test_known_frames_as_arrays(tracker_data):
    r, d, base, tool, m = tracker_data
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = robocal.calibrate(r, d.q, m, base=base, tool=tool)
    assert res.train_mse < 1e-16                 # the exact frames: the table fit is exact
    np.testing.assert_allclose(res.robot.base, base @ r.base)
    np.testing.assert_allclose(res.robot.flange, r.flange @ tool)
    np.testing.assert_array_equal(res.info["frames_given"]["tool"], tool)
    # nominal: the nominal table in the given frames (what compensation aims at)
    np.testing.assert_array_equal(res.nominal.mdh, r.mdh)
    np.testing.assert_allclose(res.nominal.base, base @ r.base)
    np.testing.assert_allclose(res.nominal.flange, r.flange @ tool)
    # base only: the tool defaults to identity, the 120 mm probe is then missing
    with pytest.warns(UserWarning, match="lie 120 mm RMS"):     # the frame trap again
        only = robocal.calibrate(r, d.q, m, base=base)
    np.testing.assert_allclose(only.robot.flange, r.flange)
    assert only.train_mse > 1.0


@pytest.mark.parametrize("kwargs, message", [
    ({"base": np.diag([1.0, -1.0, 1.0, 1.0])}, "base: expected a rigid transform .* reflection"),
    ({"tool": np.eye(3)}, r"tool: .*shape \(4, 4\) mm, got shape \(3, 3\)"),
    ({"base": "estimate"}, "base, tool: 'estimate' identifies both frames together"),
    ({"base": "estimate", "tool": np.eye(4)}, r"tool=an array of shape \(4, 4\)"),
    ({"base": "guess"}, "base: expected None, 'estimate' or a rigid transform"),
    ({"base": np.full((4, 4), np.nan)}, "base: expected a finite rigid transform"),
])
def test_bad_frames_are_refused(tracker_data, kwargs, message):
    r, d, _, _, m = tracker_data
    with pytest.raises(ValueError, match=message):
        robocal.calibrate(r, d.q, m, **kwargs)


KR6 = (Path(__file__).resolve().parents[1] / "examples" / "kr6r900.toml").read_text()


@pytest.mark.parametrize("old, new, message", [
    ('length_unit = "mm"', 'length_unit = "m"', "the flange would reach 1.0[0-9]+ km|the flange would reach [0-9.]+ m from the base: lengths in mm where metres"),
    ('angle_unit = "deg"', 'angle_unit = "rad"', r"joint 2\): an angle beyond one turn \(90 rad\): "
                                                 "degrees with angle_unit = 'rad'"),
    ("limits = [-350, 350]", "limits = [-3500, 3500]", "joint 6 would turn 7000 deg"),
])
def test_mismatched_units_are_refused(tmp_path, old, new, message):
    assert old in KR6
    f = write(tmp_path, KR6.replace(old, new))
    with pytest.raises(robocal.FileFormatError, match="arm.toml: .*" + message):
        load_robot(f)


def test_absurd_lengths_and_limits_from_any_source(tmp_path):
    from robocal.kinematics.robot_file import check_plausible
    r = robocal.kr6r900()
    small = robocal.SerialRobot(r.mdh * [1, 1e-3, 1, 1e-3], np.eye(4), np.eye(4), r.limits,
                                r.joint_sign, "tiny")
    with pytest.raises(ValueError, match="tiny: the flange would stay within [0-9.]+ mm of the base: lengths in metres"):
        check_plausible(small, "tiny")
    stiff = robocal.SerialRobot(r.mdh, r.base, r.flange, np.deg2rad(r.limits), r.joint_sign)
    with pytest.raises(ValueError, match="no joint turns more than 12.2 deg: limits in radians"):
        check_plausible(stiff, "stiff")
    assert check_plausible(r, "kr6") is r
