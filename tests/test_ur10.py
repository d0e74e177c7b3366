"""The nominal UR10: standard-DH product == modified DH, golden poses; docstring examples."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import robocal
from robocal import ur10
from robocal.kinematics import standard_dh_fk, standard_to_mdh
from robocal.kinematics.ur import UR10_DH, standard_dh_transform


def independent_standard_dh(q):
    """UR's standard DH chain written out factor by factor (no shared code with robocal)."""
    d = [127.3, 0, 0, 163.941, 115.7, 92.2]
    a = [0, -612.0, -572.3, 0, 0, 0]
    alpha = [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0]
    T = np.eye(4)
    for qi, di, ai, al in zip(q, d, a, alpha):
        Rz = np.eye(4)
        Rz[:2, :2] = [[np.cos(qi), -np.sin(qi)], [np.sin(qi), np.cos(qi)]]
        Tz = np.eye(4)
        Tz[2, 3] = di
        Tx = np.eye(4)
        Tx[0, 3] = ai
        Rx = np.eye(4)
        Rx[1:3, 1:3] = [[np.cos(al), -np.sin(al)], [np.sin(al), np.cos(al)]]
        T = T @ Rz @ Tz @ Tx @ Rx
    return T


def test_golden_pose_at_zero():
    """By hand: A1 = Tz(d1) Rx(90), then x shifts a2 + a3 along x, d4 and d6 along -y,
    d5 along -z; the flange axes end as x = (1,0,0), y = (0,0,1), z = (0,-1,0)."""
    T = ur10().fk(np.zeros(6))
    expected = np.array([[1, 0, 0, -1184.3], [0, 0, -1, -256.141], [0, 1, 0, 11.6], [0, 0, 0, 1]])
    np.testing.assert_allclose(T, expected, atol=1e-12)


def test_golden_pose_elbow_up():
    """By hand: q2 = -pi/2 turns x2 to -z, so -a2 - a3 = 1184.3 mm go up from d1; d4 and d6
    still point along -y, while z4 (and so d5) now points along -x."""
    T = ur10().fk([0, -np.pi / 2, 0, 0, 0, 0])
    np.testing.assert_allclose(T[:3, 3], [-115.7, -256.141, 127.3 + 1184.3], atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(arrays(float, 6, elements=st.floats(-2 * np.pi, 2 * np.pi)))
def test_mdh_matches_standard_dh(q):
    T = ur10().fk(q)
    np.testing.assert_allclose(T, independent_standard_dh(q), atol=1e-9)
    np.testing.assert_allclose(T, standard_dh_fk(UR10_DH, q), atol=1e-9)


def test_batch_and_conversion_of_any_table():
    rng = np.random.default_rng(3)
    dh = np.column_stack([rng.uniform(-1, 1, 5), rng.uniform(-300, 300, 5),
                          rng.uniform(-300, 300, 5), rng.uniform(-2, 2, 5)])
    mdh, flange = standard_to_mdh(dh)
    robot = robocal.SerialRobot(mdh, np.eye(4), flange, np.tile([-7.0, 7.0], (5, 1)), np.ones(5))
    q = rng.uniform(-3, 3, (40, 5))
    np.testing.assert_allclose(robot.fk(q), standard_dh_fk(dh, q), atol=1e-9)
    assert standard_dh_transform(np.zeros(3), 1.0, 2.0, 0.0).shape == (3, 4, 4)


def test_model_facts():
    r = ur10()
    assert r.n_joints == 6 and r.name == "Universal Robots UR10"
    np.testing.assert_allclose(r.limits, np.tile([-2 * np.pi, 2 * np.pi], (6, 1)))
    np.testing.assert_array_equal(r.joint_sign, np.ones(6))
    np.testing.assert_array_equal(r.base, np.eye(4))
    np.testing.assert_array_equal(r.flange, np.eye(4))
    ident = robocal.identifiability(r, robocal.sample_joints(r, 60, rng=0))
    assert ident.rank < 24   # some MDH errors are redundant for positions, as for any 6R arm


def test_docstring_examples():
    import doctest

    from robocal.calibration import frames
    from robocal.calibration import persistence as io
    from robocal.data import ipa as data_ipa
    from robocal.kinematics import ur
    for module in (ur, frames, io, data_ipa):
        assert doctest.testmod(module).failed == 0


CONF = """[mounting]
delta_theta = [ 3.1e-05, -0.0521, 0.1693, -0.1172, 2.2e-05, -4.1e-05]
delta_a = [ 2.9e-05, 0.00051, 0.00123, 4.1e-05, 6.3e-05, 0]
delta_d = [ 0.00019, -5.83, 7.91, -2.07, -8.2e-05, 0.00037]
delta_alpha = [ 0.00011, 0.0021, 0.0109, 0.00052, -0.00027, 0]
joint_checksum = [ 1, 2, 3, 4, 5, 6]
"""


def _vendor_fk(q, model_lengths_m, conf_text):
    """The controller's formula, written out: prod Rz(q + dtheta) Tz(d + dd) Tx(a + da)
    Rx(alpha + dalpha), from the file's numbers in metres; returns mm."""
    deltas = {}
    for line in conf_text.splitlines():
        if line.startswith("delta_"):
            key, values = line.split("=")
            deltas[key.strip()] = [float(v) for v in values.strip(" []").split(",")]
    d1, a2, a3, d4, d5, d6 = model_lengths_m
    d = np.array([d1, 0, 0, d4, d5, d6]) + deltas["delta_d"]
    a = np.array([0, a2, a3, 0, 0, 0]) + deltas["delta_a"]
    alpha = np.array([np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0]) + deltas["delta_alpha"]
    T = np.eye(4)
    for i in range(6):
        t = q[i] + deltas["delta_theta"][i]
        ct, st, ca, sa = np.cos(t), np.sin(t), np.cos(alpha[i]), np.sin(alpha[i])
        T = T @ np.array([[ct, -st * ca, st * sa, a[i] * ct], [st, ct * ca, -ct * sa, a[i] * st],
                          [0, sa, ca, d[i]], [0, 0, 0, 1]])
    return T[:3, 3] * 1000.0


def test_import_ur_matches_the_controllers_formula(tmp_path, capsys):
    from robocal.cli import main
    (tmp_path / "calibration.conf").write_text(CONF)
    code = main(["import-ur", str(tmp_path / "calibration.conf"), "--model", "ur10", "--out",
                 str(tmp_path / "ur10_vendor")])
    out = capsys.readouterr().out
    assert code == 0 and "wrote" in out
    robot = robocal.load_robot(tmp_path / "ur10_vendor.toml")
    q = robocal.sample_joints(robot, 50, rng=3)
    lengths = (0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922)     # UR10, metres
    want = np.array([_vendor_fk(row, lengths, CONF) for row in q])
    np.testing.assert_allclose(robot.fk(q)[:, :3, 3], want, rtol=0, atol=1e-8)
    # the calibration moves the flange by millimetres, not metres (the d offsets cancel)
    moved = np.linalg.norm(want - robocal.ur10().fk(q)[:, :3, 3], axis=1)
    assert 0.5 < moved.max() < 500


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("delta_a = ", "delta_b = "), "field delta_a.*no 'delta_a = \\[...\\]' line"),
    (lambda t: t.replace("0.00051, ", ""), "expected six finite numbers"),
    (lambda t: t.replace("0.00051", "nan"), "expected six finite numbers"),
])
def test_import_ur_refuses_a_damaged_file(tmp_path, edit, message):
    from robocal.kinematics.ur import read_ur_calibration
    f = tmp_path / "calibration.conf"
    f.write_text(edit(CONF))
    with pytest.raises(robocal.FileFormatError, match="calibration.conf.*" + message):
        read_ur_calibration(f, "ur10")


def test_import_ur_reads_the_ros_calibration_yaml(tmp_path, capsys):
    """A ur_calibration file written from a calibrated table (each entry the joint origin
    [Tx(a) Rx(alpha)]_{i-1} [Rz(theta) Tz(d)]_i in URDF form) imports to that table's FK."""
    from robocal.cli import main
    from robocal.kinematics.rotations import rotation_to_rpy
    from robocal.kinematics.ur import read_ur_calibration, standard_dh_transform
    (tmp_path / "calibration.conf").write_text(CONF)
    table = read_ur_calibration(tmp_path / "calibration.conf", "ur10")
    lines = ["kinematics:"]
    prev = np.eye(4)
    for name, (theta, d, a, alpha) in zip(robocal.kinematics.ur.UR_YAML_LINKS, table):
        origin = prev @ standard_dh_transform(theta, d, 0.0, 0.0)
        x, y, z = origin[:3, 3] / 1000.0
        roll, pitch, yaw = rotation_to_rpy(origin[:3, :3], exact=True)
        lines += [f"  {name}:"] + [f"    {k}: {float(v)!r}" for k, v in
                                   zip(("x", "y", "z", "roll", "pitch", "yaw"),
                                       (x, y, z, roll, pitch, yaw))]
        prev = standard_dh_transform(0.0, 0.0, a, alpha)
    (tmp_path / "robot_calibration.yaml").write_text("\n".join(lines + ["  hash: calib_1"]) + "\n")
    code = main(["import-ur", str(tmp_path / "robot_calibration.yaml"), "--model", "ur10",
                 "--out", str(tmp_path / "from_yaml.toml")])
    assert code == 0, capsys.readouterr().err
    robot = robocal.load_robot(tmp_path / "from_yaml.toml")
    q = robocal.sample_joints(robot, 50, rng=4)
    np.testing.assert_allclose(robot.fk(q), standard_dh_fk(table, q), rtol=0, atol=1e-8)
    (tmp_path / "bad.yaml").write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(robocal.FileFormatError, match="bad.yaml: kinematics.wrist_3: missing"):
        robocal.kinematics.ur.read_ur_kinematics_yaml(tmp_path / "bad.yaml")
