"""URDF export and import: FK through independent URDF readers, round trips, refusals."""
import warnings
from pathlib import Path

import numpy as np
import pytest

import robocal
from robocal import from_urdf, to_urdf
from robocal.kinematics.rotations import rotation_to_rpy
from robocal.kinematics.rotations import rpy_to_rotation as _from_rpy

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _axis_rotation(axis, angle: float) -> np.ndarray:
    """Rotation matrix about the unit vector ``axis`` by ``angle`` (Rodrigues)."""
    k = np.asarray(axis, float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
REL = 1e-9   # agreement, relative to the arm's reach (mm)


def joints(robot, n=200, seed=0):
    return robocal.sample_joints(robot, n, rng=seed)


def calibrated_robot():
    """A robot calibrated in a tracker frame with a probe: every entry and frame non-trivial."""
    r = robocal.kr6r900()
    true = r.with_errors(robocal.random_errors(r, rng=4))
    d = robocal.make_dataset(r, true, 80, rng=5)
    base = robocal.xyzrpy_to_pose([1800.0, -650.0, -400.0, 0.03, -0.02, 2.4])
    m = robocal.calibration.probe_positions(true.fk(d.q), base, [12.0, -7.0, 95.0])
    return robocal.calibrate(r, d.q, m, base="estimate", tool="estimate")


ROBOTS = {"kr6r900": robocal.kr6r900, "ur10": robocal.ur10}


def assert_fk_close(a, b, reach):
    """Poses (N, 4, 4) mm: positions within REL * reach, rotations within REL."""
    assert np.abs(a[:, :3, 3] - b[:, :3, 3]).max() <= REL * reach
    assert np.abs(a[:, :3, :3] - b[:, :3, :3]).max() <= REL


def reach(robot, q):
    return float(np.abs(robot.fk(q)[:, :3, 3]).max())


def rtb_fk(urdf_text, tmp_path, q, end="tool0"):
    """FK of a URDF file by Robotics Toolbox for Python's own URDF reader, in mm."""
    rtb = pytest.importorskip("roboticstoolbox")
    from roboticstoolbox.models.URDF.URDFRobot import URDF_file
    f = tmp_path / "robot.urdf"
    f.write_text(urdf_text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        links, name, _ = URDF_file(str(f))
        robot = rtb.Robot(links, name=name)
    T = np.array([robot.fkine(row, end=end).A for row in q])
    T[:, :3, 3] *= 1000.0
    return T


@pytest.mark.parametrize("which", ["kr6r900", "ur10", "calibrated"])
def test_to_urdf_fk_through_roboticstoolbox(tmp_path, which):
    robot = calibrated_robot().robot if which == "calibrated" else ROBOTS[which]()
    q = joints(robot, 60, seed=1)
    assert_fk_close(rtb_fk(to_urdf(robot), tmp_path, q), robot.fk(q), reach(robot, q))


def test_to_urdf_fk_through_pytorch_kinematics():
    """pytorch-kinematics parses URDF rpy in float32: agreement to its precision only."""
    pk = pytest.importorskip("pytorch_kinematics")
    import torch
    robot = robocal.ur10()
    q = joints(robot, 50, seed=2)
    chain = pk.build_serial_chain_from_urdf(to_urdf(robot).encode(), "tool0")
    chain = chain.to(dtype=torch.float64)
    T = chain.forward_kinematics(torch.tensor(q)).get_matrix().numpy()
    assert np.abs(T[:, :3, 3] * 1000.0 - robot.fk(q)[:, :3, 3]).max() < 1e-7 * reach(robot, q)


def test_result_exports_its_calibrated_framed_robot(tmp_path):
    res = calibrated_robot()
    text = to_urdf(res, name="kr6_calibrated")
    assert '<robot name="kr6_calibrated">' in text
    q = joints(res.robot, 40, seed=3)
    T = rtb_fk(text, tmp_path, q)
    np.testing.assert_allclose(T[:, :3, 3], res.predict(q), rtol=0, atol=REL * reach(res.robot, q))
    # the calibrated table, not the nominal one (same frames: they differ by the table errors)
    assert np.abs(T[:, :3, 3] - res.nominal.fk(q)[:, :3, 3]).max() > 1.0


@pytest.mark.parametrize("which", ["kr6r900", "ur10", "calibrated"])
def test_round_trip_same_fk_and_table(which):
    robot = calibrated_robot().robot if which == "calibrated" else ROBOTS[which]()
    back = from_urdf(to_urdf(robot))
    q = joints(robot, 300, seed=4)
    assert_fk_close(back.fk(q), robot.fk(q), reach(robot, q))
    # the link frames are MDH frames, so the table, signs, limits and frames come back
    np.testing.assert_allclose(back.mdh, robot.mdh, atol=1e-12 * reach(robot, q))
    np.testing.assert_array_equal(back.joint_sign, robot.joint_sign)
    np.testing.assert_allclose(back.limits, robot.limits, rtol=1e-15)
    np.testing.assert_allclose(back.base, robot.base, atol=1e-12 * reach(robot, q))
    np.testing.assert_allclose(back.flange, robot.flange, atol=1e-12)


def test_ros_style_kr6_urdf_equals_the_builtin_kr6(tmp_path):
    """The ROS-Industrial-style chain (axes along y and -x, a fixed side branch) imports
    to the same kinematics as robocal.kr6r900(), and as Robotics Toolbox reads the file."""
    path = EXAMPLES / "kr6r900sixx.urdf"
    robot = from_urdf(path)
    kr6 = robocal.kr6r900()
    q = joints(kr6, 200, seed=5)
    assert_fk_close(robot.fk(q), kr6.fk(q), reach(kr6, q))
    assert_fk_close(rtb_fk(path.read_text(), tmp_path, q[:40]), robot.fk(q[:40]), reach(kr6, q))
    np.testing.assert_allclose(robot.limits, kr6.limits, atol=1e-15)
    assert robot.name == "kuka_kr6r900sixx"
    q2 = joints(robot, 50, seed=6)
    again = from_urdf(to_urdf(robot))
    assert_fk_close(again.fk(q2), robot.fk(q2), reach(robot, q2))


def random_chain(rng, n=6, fixed_every=2, principal=False):
    """URDF text of a random revolute chain: random origins, rotations, axes, fixed links
    (``principal``: axes along +-x, +-y or +-z of the joint frame)."""
    parts, parent = ['<robot name="random">', '<link name="l0"/>'], "l0"
    for i in range(n):
        for kind in (["fixed"] if i % fixed_every == 1 else []) + ["revolute"]:
            child = f"{kind[0]}{i}"
            xyz = " ".join(repr(float(v)) for v in rng.uniform(-0.4, 0.4, 3))
            rpy = " ".join(repr(float(v)) for v in rng.uniform(-3, 3, 3))
            body = f'<origin xyz="{xyz}" rpy="{rpy}"/>'
            if kind == "revolute":
                v = np.eye(3)[rng.integers(3)] * rng.choice([-1, 1]) if principal \
                    else rng.normal(size=3)
                axis = " ".join(repr(float(x)) for x in v / np.linalg.norm(v))
                body += f'<axis xyz="{axis}"/><limit lower="-3" upper="3" effort="0" velocity="0"/>'
            parts += [f'<link name="{child}"/>', f'<joint name="j_{child}" type="{kind}">'
                      f'<parent link="{parent}"/><child link="{child}"/>{body}</joint>']
            parent = child
    return "".join(parts + ["</robot>"])


def direct_fk(text, q):
    """FK of a URDF chain straight from its definition, origin . Rot(axis, q) per joint (mm)."""
    import xml.etree.ElementTree as ET

    out = []
    for row in np.atleast_2d(q):
        T, k = np.eye(4), 0
        for j in ET.fromstring(text).findall("joint"):
            o, step = j.find("origin"), np.eye(4)
            step[:3, :3] = _from_rpy([float(v) for v in o.get("rpy").split()])
            step[:3, 3] = [1000.0 * float(v) for v in o.get("xyz").split()]
            T = T @ step
            if j.get("type") == "revolute":
                axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])
                turn = np.eye(4)
                turn[:3, :3] = _axis_rotation(axis / np.linalg.norm(axis), row[k])
                T, k = T @ turn, k + 1
        out.append(T)
    return np.array(out)


@pytest.mark.parametrize("seed", range(4))
def test_random_revolute_chain_imports_exactly(tmp_path, seed):
    """Any serial revolute chain (skew, arbitrary axes, fixed joints between) is MDH."""
    text = random_chain(np.random.default_rng(seed))
    robot = from_urdf(text)
    q = np.random.default_rng(seed + 10).uniform(-3, 3, (30, 6))
    assert_fk_close(robot.fk(q), direct_fk(text, q), reach(robot, q))
    # axes along the joint frames' axes, as Robotics Toolbox's URDF reader supports
    text = random_chain(np.random.default_rng(seed), principal=True)
    robot = from_urdf(text)
    assert_fk_close(robot.fk(q), rtb_fk(text, tmp_path, q, end="r5"), reach(robot, q))
    assert_fk_close(robot.fk(q), direct_fk(text, q), reach(robot, q))


def test_parallel_and_intersecting_axes():
    """A planar 3R arm (parallel axes) and a wrist (intersecting axes) on a tilted base."""
    text = ('<robot name="p"><link name="w"/><link name="a"/><link name="b"/><link name="c"/>'
            '<joint name="j1" type="continuous"><parent link="w"/><child link="a"/>'
            '<origin xyz="0.1 0.2 0.3" rpy="0.3 0.2 0.1"/><axis xyz="0 1 0"/></joint>'
            '<joint name="j2" type="revolute"><parent link="a"/><child link="b"/>'
            '<origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>'
            '<limit lower="-1" upper="1" effort="0" velocity="0"/></joint>'
            '<joint name="j3" type="revolute"><parent link="b"/><child link="c"/>'
            '<origin xyz="0.4 0 0"/><axis xyz="1 0 0"/>'
            '<limit lower="-2" upper="2" effort="0" velocity="0"/></joint></robot>')
    robot = from_urdf(text)
    np.testing.assert_allclose(robot.limits[0], [-2 * np.pi, 2 * np.pi])   # continuous
    q = np.random.default_rng(0).uniform(-1, 1, (20, 3))
    again = from_urdf(to_urdf(robot))
    np.testing.assert_allclose(again.fk(q), robot.fk(q), atol=1e-12)
    # by hand: the tip is the third link's frame
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = _from_rpy([0.3, 0.2, 0.1]), [100.0, 200.0, 300.0]
    for (x, axis), qi in zip([((0, 0, 0), (0, 1, 0)), ((500, 0, 0), (0, 1, 0)),
                              ((400, 0, 0), (1, 0, 0))], q[0]):
        step = np.eye(4)
        step[:3, 3] = x
        turn = np.eye(4)
        turn[:3, :3] = _axis_rotation(axis, qi)
        T = T @ step @ turn if x != (0, 0, 0) else T @ turn
    np.testing.assert_allclose(robot.fk(q[0]), T, atol=1e-12)


def test_rpy_accurate_near_gimbal_lock():
    for pitch in (np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-9, -np.pi / 2 + 3e-7, 0.3):
        R = _from_rpy([0.7, pitch, -1.2])
        assert np.abs(_from_rpy(rotation_to_rpy(R, exact=True)) - R).max() < 1e-15 * 4


@pytest.mark.parametrize("body, message", [
    ('<joint name="slide" type="prismatic"><parent link="a"/><child link="b"/>'
     '<limit lower="0" upper="1" effort="0" velocity="0"/></joint>', "'slide' is 'prismatic'"),
    ('<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>'
     '<limit lower="0" upper="1" effort="0" velocity="0"/></joint>'
     '<joint name="j2" type="revolute"><parent link="a"/><child link="c"/>'
     '<limit lower="0" upper="1" effort="0" velocity="0"/></joint>', "branches at link 'a'"),
    ('<joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint>',
     "'j1' needs <limit"),
    ('<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>'
     '<limit lower="0" upper="1" effort="0" velocity="0"/></joint>', "zero axis"),
    ('<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><origin xyz="1 two 3"/>'
     '<limit lower="0" upper="1" effort="0" velocity="0"/></joint>', "xyz='1 two 3'"),
    ('<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>'
     '<mimic joint="j0"/><limit lower="0" upper="1" effort="0" velocity="0"/></joint>', "mimics"),
    ('<joint name="f" type="fixed"><parent link="a"/><child link="b"/></joint>',
     "no revolute or continuous joint"),
])
def test_refusals_name_the_joint(body, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace("[", r"\[")):
        from_urdf(f'<robot name="x"><link name="a"/><link name="b"/><link name="c"/>{body}</robot>')


def test_bad_xml_and_files(tmp_path):
    f = tmp_path / "bad.urdf"
    f.write_text('<robot name="x">\n<link name="a">\n</robot>\n')
    with pytest.raises(ValueError, match=r"bad.urdf, line 3, column \d+: not well-formed XML"):
        from_urdf(f)
    with pytest.raises(FileNotFoundError, match="missing.urdf: no such URDF file"):
        from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(ValueError, match="expected a <robot> root element"):
        from_urdf("<model/>")


def test_tip_selects_among_fixed_ends():
    text = ('<robot name="x"><link name="a"/><link name="b"/><link name="t1"/><link name="t2"/>'
            '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0" velocity="0"/></joint>'
            '<joint name="f1" type="fixed"><parent link="b"/><child link="t1"/>'
            '<origin xyz="0.1 0 0"/></joint>'
            '<joint name="f2" type="fixed"><parent link="b"/><child link="t2"/>'
            '<origin xyz="0 0.2 0"/></joint></robot>')
    with pytest.raises(ValueError, match="branches at link 'b'.*tip="):
        from_urdf(text)
    np.testing.assert_allclose(from_urdf(text, tip="t2").fk([0.0])[:3, 3], [0, 200, 0], atol=1e-12)
    np.testing.assert_allclose(from_urdf(text, tip="t1").fk([np.pi / 2])[:3, 3], [0, 100, 0],
                               atol=1e-12)


def test_network_results_do_not_export():
    class Fake:
        method = "nn"
        robot = robocal.kr6r900()
    with pytest.raises(ValueError, match="no URDF form"):
        to_urdf(Fake())
    with pytest.raises(ValueError, match="velocity: expected one number >= 0 or 6"):
        to_urdf(robocal.kr6r900(), velocity=[1.0, 2.0])


def test_a_cv_hybrid_exports_only_when_it_is_geometric():
    """A hybrid_cv result with a joint map has no URDF form; fallen back to geometry, it exports
    exactly its robot."""
    class Mapped:
        method = "hybrid_cv"
        robot = robocal.kr6r900()
        network = None
        joint_map = object()
    with pytest.raises(ValueError, match="joint map or a network, which have no URDF form"):
        to_urdf(Mapped())
    Mapped.joint_map = None
    q = robocal.sample_joints(Mapped.robot, 50, rng=0)
    back = from_urdf(to_urdf(Mapped())).fk(q)
    np.testing.assert_allclose(back, Mapped.robot.fk(q), atol=1e-9)


def _revolute(name, parent, child, xyz="0 0 0.4"):
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="0 0 1"/>'
            '<limit lower="-3" upper="3" effort="0" velocity="0"/></joint>')


def test_detached_loops_mismatched_units_and_xacro_are_refused(tmp_path):
    links = "".join(f'<link name="{k}"/>' for k in "abcde")
    chain = _revolute("j1", "a", "b") + _revolute("j2", "b", "c")
    with pytest.raises(ValueError, match=r"joints \['l1', 'l2'\] are not connected to the root "
                                         "link 'a'"):
        from_urdf(f'<robot name="x">{links}{chain}{_revolute("l1", "d", "e")}'
                  f'{_revolute("l2", "e", "d")}</robot>')
    with pytest.raises(ValueError, match="the flange would reach 800 m from the base: lengths in mm where metres"):
        from_urdf(f'<robot name="x">{links}{chain.replace("0 0 0.4", "0 0 400")}</robot>')
    with pytest.raises(ValueError, match="joint 1 would turn 340 rad|would turn 1.948e\\+04 deg"):
        from_urdf(f'<robot name="x">{links}{chain.replace("-3", "-170").replace(chr(34) + "3", chr(34) + "170")}</robot>')
    f = tmp_path / "arm.urdf.xacro"
    f.write_text('<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">'
                 '<xacro:include filename="arm_macro.xacro"/><xacro:arm prefix=""/></robot>')
    for source in (f, str(f)):
        with pytest.raises(ValueError, match="arm.urdf.xacro: a xacro macro file, not URDF: "
                                             "expand it first, e.g. 'xacro my_robot.urdf.xacro"):
            robocal.load_robot(source)


def test_export_into_the_input_urdf_keeps_names_meshes_and_limits(tmp_path):
    """A calibrated robot written into the URDF it came from: the same joint and link names,
    meshes riding on the same links, effort and velocity kept, and the calibrated FK."""
    import xml.etree.ElementTree as ET
    src = (EXAMPLES / "kr6r900sixx.urdf").read_text()
    mesh = '<visual><geometry><mesh filename="package://kr6/meshes/link_3.stl"/></geometry></visual>'
    src = src.replace('<link name="link_3"/>', f'<link name="link_3">{mesh}</link>')
    src = src.replace('effort="0" velocity="0"', 'effort="30" velocity="6.5"', 1)
    nominal = from_urdf(src)
    calibrated = nominal.with_errors(robocal.random_errors(nominal, rng=4))
    calibrated = robocal.SerialRobot(calibrated.mdh, robocal.xyzrpy_to_pose(
        [1200.0, -300.0, 50.0, 0.02, 0.01, 1.5]) @ calibrated.base, calibrated.flange @
        robocal.xyzrpy_to_pose([5.0, 1.0, 90.0, 0, 0, 0]), calibrated.limits,
        calibrated.joint_sign, calibrated.name)
    out = to_urdf(calibrated, template=src, velocity=2.0)
    q = robocal.sample_joints(nominal, 200, rng=1)
    assert_fk_close(from_urdf(out).fk(q), calibrated.fk(q), reach(calibrated, q))
    a, b = ET.fromstring(src), ET.fromstring(out)
    assert [j.get("name") for j in a.iter("joint")] == [j.get("name") for j in b.iter("joint")]
    assert [k.get("name") for k in a.iter("link")] == [k.get("name") for k in b.iter("link")]
    assert b.find("link[@name='link_3']/visual/geometry/mesh").get("filename").endswith("link_3.stl")
    lim = b.find("joint[@name='joint_a1']/limit")
    assert lim.get("effort") == "30" and lim.get("velocity") == "2.0"
    assert b.find("joint[@name='joint_a1']/axis").get("xyz") == "0 0 -1"
    with pytest.raises(ValueError, match="not the same chain"):
        to_urdf(robocal.ur10(), template=src)
