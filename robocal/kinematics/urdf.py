"""URDF in and out: serial revolute chains <-> :class:`robocal.SerialRobot`.

URDF (the ROS robot description) states each joint by the pose of its
frame in the parent link (``<origin xyz rpy>``, metres and radians, the
rotation ``Rz(yaw) Ry(pitch) Rx(roll)``) and a rotation axis in that frame.
robocal's modified-DH link transform regroups exactly into that form, because
``Rz`` and ``Tz`` commute:

    Rx(alpha) Tx(a) Rz(s q + theta) Tz(d) = [Rx(alpha) Tx(a) Rz(theta) Tz(d)] Rz(s q),

so MDH row ``i`` is a joint whose origin is the row's transform at ``q = 0``
and whose axis is ``(0, 0, s)`` (``s`` the joint sign). :func:`to_urdf`
writes that chain; :func:`from_urdf` goes the other way for any chain of
revolute (or continuous) joints, fixed joints allowed in between: each
link's own frame is kept where it already is a valid MDH frame (so a file
written by :func:`to_urdf` comes back with the same table), otherwise an MDH
frame is put on the joint axis along the common normal to the next axis.
Every serial revolute chain has such frames, so the conversion is exact
(to rounding); prismatic, floating, planar and mimic joints and branching
trees are refused with the joint or link named.

robocal works in millimetres; URDF files are in metres (converted on the
way in and out).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .._validate import as_real
from ..filecheck import FileFormatError, read_text
from .rotations import rotation_to_rpy, rpy_to_rotation
from .serial import SerialRobot, mdh_transform

MM_PER_M = 1000.0
ROOT_LINK, TIP_LINK = "base_link", "tool0"
CONTINUOUS_LIMIT = 2 * np.pi   # limits given to continuous joints, rad (one turn each way)
_TOL = 1e-12                   # a link frame within this (relative) counts as an MDH frame


# --------------------------------------------------------------------------- export
def _robot_of(robot_or_result) -> SerialRobot:
    if isinstance(robot_or_result, SerialRobot):
        return robot_or_result
    method = getattr(robot_or_result, "method", None)
    robot = getattr(robot_or_result, "robot", None)
    if method in ("nn", "hybrid"):
        raise ValueError(f"robot_or_result: a {method!r} result corrects positions with a "
                         "network, which has no URDF form; export a geometric result "
                         "(method lm, ga, de, frames or geometric) or its robot")
    if method == "hybrid_cv" and (getattr(robot_or_result, "joint_map", None) is not None
                                  or getattr(robot_or_result, "network", None) is not None):
        raise ValueError("robot_or_result: this 'hybrid_cv' result corrects its geometry with a "
                         "joint map or a network, which have no URDF form; export its geometric "
                         "stage (result.parametric) instead, knowing it is less accurate")
    if not isinstance(robot, SerialRobot):
        raise ValueError("robot_or_result: expected a SerialRobot or a calibration result "
                         f"with a .robot, got {type(robot_or_result).__name__}")
    return robot


def _fmt(x: float) -> str:
    x = float(x) + 0.0        # no "-0.0"
    return repr(x)


def _origin(T, indent: str) -> str:
    xyz = " ".join(_fmt(v / MM_PER_M) for v in T[:3, 3])
    rpy = " ".join(_fmt(v) for v in rotation_to_rpy(T[:3, :3], exact=True))
    return f'{indent}<origin xyz="{xyz}" rpy="{rpy}"/>\n'


def _per_joint(value, n: int, name: str) -> np.ndarray:
    v = as_real(value, name, f"one number >= 0 or {n} of them")
    v = np.broadcast_to(v, (n,)) if v.ndim == 0 else v
    if v.shape != (n,) or not np.isfinite(v).all() or (v < 0).any():
        raise ValueError(f"{name}: expected one number >= 0 or {n} of them, got {value!r}")
    return v


def _xml_name(name: str) -> str:
    return (str(name).replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")
            .replace(">", "&gt;"))


def to_urdf(robot_or_result, name: str | None = None, effort=None, velocity=None,
            template=None) -> str:
    """The URDF text of a robot or of a calibrated result (metres, radians).

    The chain is ``base_link`` --fixed (the robot's base frame)--> ``link_0``
    --``joint_1``--> ``link_1`` ... ``link_n`` --fixed (the flange frame)-->
    ``tool0``; link ``i`` carries MDH frame ``i``, joint ``i``'s origin is MDH
    row ``i`` at ``q = 0`` and its axis ``(0, 0, joint_sign_i)``, so URDF joint
    values are the controller's joint values. A calibration result exports
    its calibrated robot with the frames it was calibrated in (for
    ``base="estimate"`` the root is the measuring device's frame and
    ``tool0`` the probe point).

    Parameters
    ----------
    robot_or_result : SerialRobot or CalibrationResult
        A geometric result (``lm``, ``ga``, ``de``, ``frames``, ``geometric``, or
        ``hybrid_cv`` when it fell back to its geometric stage); network results
        (``nn``, ``hybrid``) and joint maps have no URDF form (``ValueError``).
    name : str, optional
        ``<robot name>``; default the robot's name (or ``"robot"``).
    effort, velocity : float or (n,) array, optional
        The ``<limit>`` attributes URDF requires (N m, rad/s): default the
        template's, else 0 (robocal does not know them: a placeholder).
    template : str or Path, optional
        The URDF the robot was read from: then the output is that file with
        its chain's joint origins and limits calibrated, and its joint and
        link names, meshes, side branches and other elements kept.

    Returns
    -------
    str
        The URDF document. Joint limits are the robot's (rad); links carry
        no inertia or geometry.

    Examples
    --------
    >>> from robocal import kr6r900
    >>> text = to_urdf(kr6r900(), name="kr6")
    >>> text.count('type="revolute"'), np.allclose(from_urdf(text).fk(np.ones(6)),
    ...                                            kr6r900().fk(np.ones(6)))
    (6, True)
    """
    robot = _robot_of(robot_or_result)
    if template is not None:
        return _into_template(robot, template, name, effort, velocity)
    n = robot.n_joints
    effort, velocity = (_per_joint(0.0 if v is None else v, n, k)
                        for v, k in ((effort, "effort"), (velocity, "velocity")))
    title = _xml_name(name if name is not None else (robot.name or "robot"))
    out = ['<?xml version="1.0"?>\n',
           "<!-- written by robocal: a modified-DH chain, link_i = MDH frame i; "
           "lengths in metres, angles in radians -->\n",
           f'<robot name="{title}">\n', f'  <link name="{ROOT_LINK}"/>\n']
    links = ["link_0"] + [f"link_{i + 1}" for i in range(n)]
    out += _joint_xml(f"{ROOT_LINK}-link_0", "fixed", ROOT_LINK, "link_0", robot.base)
    for i, (alpha, a, theta, d) in enumerate(robot.mdh):
        out.append(f'  <link name="{links[i]}"/>\n')
        extra = (f'    <axis xyz="0 0 {int(robot.joint_sign[i])}"/>\n'
                 f'    <limit lower="{_fmt(robot.limits[i, 0])}" upper="{_fmt(robot.limits[i, 1])}"'
                 f' effort="{_fmt(effort[i])}" velocity="{_fmt(velocity[i])}"/>\n')
        out += _joint_xml(f"joint_{i + 1}", "revolute", links[i], links[i + 1],
                          mdh_transform(alpha, a, theta, d), extra)
    out.append(f'  <link name="{links[-1]}"/>\n')
    out += _joint_xml(f"{links[-1]}-{TIP_LINK}", "fixed", links[-1], TIP_LINK, robot.flange)
    out += [f'  <link name="{TIP_LINK}"/>\n', "</robot>\n"]
    return "".join(out)


def _joint_xml(name, kind, parent, child, T, extra="") -> list:
    return [f'  <joint name="{name}" type="{kind}">\n', f'    <parent link="{parent}"/>\n',
            f'    <child link="{child}"/>\n', _origin(T, "    "), extra, "  </joint>\n"]


# --------------------------------------------------------------------------- import
def _source(path_or_text):
    """(XML text, label for messages) from a path or the text itself."""
    if isinstance(path_or_text, Path) or (isinstance(path_or_text, str)
                                          and not path_or_text.lstrip().startswith("<")):
        path = Path(path_or_text)
        return read_text(path, "URDF file"), str(path)
    if not isinstance(path_or_text, str):
        raise ValueError(f"path_or_text: expected a path or URDF text, got "
                         f"{type(path_or_text).__name__}")
    return path_or_text, "URDF text"


def _floats(element, attr, default, label, where, count=3) -> np.ndarray:
    if element is None or element.get(attr) is None:
        return np.array(default, float)
    text = element.get(attr)
    try:
        v = np.array([float(x) for x in text.split()])
    except ValueError:
        v = np.array([])
    if v.shape != (count,) or not np.isfinite(v).all():
        raise ValueError(f"{label}: {where}: {element.tag} {attr}={text!r} is not "
                         f"{count} finite numbers")
    return v


def _origin_in(joint, label) -> np.ndarray:
    where = f"joint {joint.get('name')!r}"
    o = joint.find("origin")
    T = np.eye(4)
    T[:3, :3] = rpy_to_rotation(_floats(o, "rpy", [0, 0, 0], label, where))
    T[:3, 3] = _floats(o, "xyz", [0, 0, 0], label, where) * MM_PER_M
    return T


def _chain(root, label, tip):
    """The joints from the root link to ``tip`` (or to the only leaf), in order."""
    joints = root.findall("joint")
    if not joints:
        raise ValueError(f"{label}: no <joint> elements (expected a <robot> with joints)")
    children = {}
    parents = {}
    for j in joints:
        name = j.get("name")
        p, c = j.find("parent"), j.find("child")
        if p is None or c is None or p.get("link") is None or c.get("link") is None:
            raise ValueError(f"{label}: joint {name!r} needs <parent link=...> and "
                             "<child link=...>")
        if c.get("link") in parents:
            raise ValueError(f"{label}: link {c.get('link')!r} is the child of two joints, "
                             f"{parents[c.get('link')].get('name')!r} and {name!r}")
        parents[c.get("link")] = j
        children.setdefault(p.get("link"), []).append(j)
    roots = sorted(set(children) - set(parents))
    if len(roots) != 1:
        raise ValueError(f"{label}: expected one root link, found {roots or 'none (a loop)'}")
    reached, stack = set(), [roots[0]]
    while stack:
        for j in children.get(stack.pop(), []):
            if j.find("child").get("link") not in reached:
                reached.add(j.find("child").get("link"))
                stack.append(j.find("child").get("link"))
    loose = [j.get("name") for j in joints if j.find("child").get("link") not in reached]
    if loose:
        raise ValueError(f"{label}: joints {loose} are not connected to the root link "
                         f"{roots[0]!r} (a loop detached from the tree?)")
    if tip is None:
        link, order = roots[0], []
        while link in children:
            kids = children[link]
            movable = [k for k in kids if _moves_below(k, children)]
            if len(kids) > 1 and (len(movable) > 1 or not movable):
                names = [k.get("name") for k in (movable or kids)]
                raise ValueError(f"{label}: the tree branches at link {link!r} (joints {names}); "
                                 "a serial chain is expected -- name the end link with tip=")
            order.append(movable[0] if movable else kids[0])
            link = order[-1].find("child").get("link")
        return roots[0], order, link
    if tip not in parents:
        raise ValueError(f"{label}: tip={tip!r} is not the child link of any joint")
    order, link = [], tip
    while link in parents:
        order.append(parents[link])
        link = parents[link].find("parent").get("link")
    return roots[0], order[::-1], tip


def _moves_below(joint, children) -> bool:
    """Whether ``joint`` or a joint below it is not fixed."""
    stack = [joint]
    while stack:
        j = stack.pop()
        if j.get("type") != "fixed":
            return True
        stack += children.get(j.find("child").get("link"), [])
    return False


def _revolute(joint, label):
    """(axis (3,), limits (2,)) of a revolute/continuous joint, or ValueError naming it."""
    name, kind = joint.get("name"), joint.get("type")
    if kind not in ("revolute", "continuous"):
        raise ValueError(f"{label}: joint {name!r} is {kind!r}; only revolute, continuous and "
                         "fixed joints form a robocal SerialRobot")
    if joint.find("mimic") is not None:
        raise ValueError(f"{label}: joint {name!r} mimics another joint; a SerialRobot needs "
                         "independent joints")
    axis = _floats(joint.find("axis"), "xyz", [1, 0, 0], label, f"joint {name!r}")
    norm = np.linalg.norm(axis)
    if norm < 1e-12:
        raise ValueError(f"{label}: joint {name!r} has a zero axis")
    if kind == "continuous":
        return axis / norm, np.array([-CONTINUOUS_LIMIT, CONTINUOUS_LIMIT])
    lim = joint.find("limit")
    if lim is None or lim.get("lower") is None or lim.get("upper") is None:
        raise ValueError(f"{label}: revolute joint {name!r} needs <limit lower=... "
                         "upper=...> (rad)")
    limits = np.array([_floats(lim, k, 0, label, f"joint {name!r}", 1)[0]
                       for k in ("lower", "upper")])
    if not limits[0] <= limits[1]:
        raise ValueError(f"{label}: joint {name!r}: limit lower {limits[0]} > upper {limits[1]}")
    return axis / norm, limits


def _unit(v):
    return v / np.linalg.norm(v)


def _perpendicular(v, u, fallback):
    """``v`` with its ``u`` component removed, normalised (else ``fallback``'s, else any)."""
    for w in (v, fallback, np.eye(3)[np.argmin(np.abs(u))]):
        p = w - (w @ u) * u
        if np.linalg.norm(p) > 1e-9:
            return _unit(p)
    raise AssertionError("unreachable")


def _frame(origin, z, x) -> np.ndarray:
    F = np.eye(4)
    F[:3, 0], F[:3, 2] = x, z
    F[:3, 1] = np.cross(z, x)
    F[:3, 3] = origin
    return F


def _meets_next(F, p, u, scale) -> bool:
    """Whether frame ``F``'s x axis is perpendicular to, and its line meets, line (p, u)."""
    x = F[:3, 0]
    if abs(x @ u) > _TOL:
        return False
    pl, ul = F[:3, :3].T @ (p - F[:3, 3]), F[:3, :3].T @ u
    return abs(pl[1] * ul[2] - pl[2] * ul[1]) <= _TOL * scale


def _on_axis(F, p, u, scale) -> bool:
    """Whether frame ``F`` has its z axis on line (p, u) (either direction)."""
    z, o = F[:3, 2], F[:3, 3]
    off = (o - p) - ((o - p) @ u) * u
    return np.linalg.norm(np.cross(z, u)) <= _TOL and np.linalg.norm(off) <= _TOL * scale


def _closest_on_first(p1, u1, p2, u2):
    """Point of line 1 closest to line 2 (lines not parallel)."""
    w = np.cross(u1, u2)
    t = np.cross(p2 - p1, u2) @ w / (w @ w)
    return p1 + t * u1


def _mdh_frame(link, p, u, nxt, prev, scale):
    """MDH frame on axis (p, u): the link's own frame if valid, else a constructed one.

    ``nxt`` is the next axis (p, u) or None for the last joint; ``prev`` the
    previous MDH frame, whose x line meets this axis."""
    if _on_axis(link, p, u, scale) and (nxt is None or _meets_next(link, *nxt, scale)):
        return link
    z = link[:3, 2] if np.linalg.norm(np.cross(link[:3, 2], u)) <= _TOL else u
    z = _unit(z)
    if nxt is None:
        o = p + ((link[:3, 3] - p) @ z) * z
        return _frame(o, z, _perpendicular(link[:3, 0], z, link[:3, 1]))
    p2, u2 = nxt
    w = np.cross(z, u2)
    if np.linalg.norm(w) > 1e-9:                 # skew or intersecting axes
        o = _closest_on_first(p, z, p2, u2)
        foot = _closest_on_first(p2, u2, p, z)
        gap = foot - o
        x = _unit(gap) if np.linalg.norm(gap) > 1e-9 * scale else _unit(w)
        return _frame(o, z, _perpendicular(x, z, link[:3, 0]))
    # parallel axes: origin where the previous x line meets this axis (d = 0)
    o = _closest_on_first(p, z, prev[:3, 3], prev[:3, 0])
    gap = (p2 - o) - ((p2 - o) @ z) * z
    x = _unit(gap) if np.linalg.norm(gap) > 1e-9 * scale else None
    return _frame(o, z, _perpendicular(x if x is not None else link[:3, 0], z, link[:3, 1]))


def _mdh_row(T, label, joint, scale) -> np.ndarray:
    """(alpha, a, theta, d) with ``mdh_transform(...) == T``, or ValueError naming the joint."""
    alpha = math.atan2(-T[1, 2], T[2, 2])
    theta = math.atan2(-T[0, 1], T[0, 0])
    a = T[0, 3]
    d = -math.sin(alpha) * T[1, 3] + math.cos(alpha) * T[2, 3]
    row = np.array([alpha, a, theta, d])
    err = np.abs(mdh_transform(*row) - T)
    if err[:3, :3].max() > 1e-9 or err[:3, 3].max() > 1e-9 * scale:
        raise ValueError(f"{label}: joint {joint!r} cannot be written as a modified-DH row "
                         f"(mismatch {err.max():.3g})")
    return row


def from_urdf(path_or_text, tip: str | None = None, name: str | None = None) -> SerialRobot:
    """A :class:`SerialRobot` (mm, rad) from a URDF serial chain of revolute joints.

    Parameters
    ----------
    path_or_text : str or Path
        A URDF file, or its text (a string starting with ``<``).
    tip : str, optional
        The end link (the flange or tool frame). Default: the end of the
        chain; fixed side branches (sensor frames, covers) are skipped, but
        two branches that hold joints, or several fixed ends, need ``tip``.
    name : str, optional
        The robot's name; default the ``<robot name>`` attribute.

    Returns
    -------
    SerialRobot
        Base frame = MDH frame 0 in the root link's frame, flange = the tip
        link in MDH frame n; joint values and limits are the URDF's (a
        ``continuous`` joint gets +-2 pi rad). Its ``fk`` equals the URDF
        chain's tip pose (in mm) for every joint vector, to rounding.

    Raises
    ------
    FileFormatError
        (a ``ValueError``) naming the file and the joint or link: prismatic,
        floating, planar or mimic joints, a branching tree, missing limits, a
        zero axis, malformed numbers, XML (with its line) or bytes that are
        not UTF-8 (with the line).
    FileNotFoundError
        No such file.

    Examples
    --------
    >>> text = '''<robot name="arm"><link name="a"/><link name="b"/>
    ...   <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    ...     <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    ...     <limit lower="-1" upper="1" effort="0" velocity="0"/></joint></robot>'''
    >>> r = from_urdf(text)
    >>> r.n_joints, r.fk([0.0])[:3, 3].round(9) + 0.0
    (1, array([  0.,   0., 400.]))
    """
    text, label = _source(path_or_text)
    try:
        return _robot_of_text(text, label, tip, name)
    except FileFormatError:
        raise
    except ValueError as e:           # the chain checks: already named; one error type
        msg = str(e)
        raise FileFormatError.from_message(label, msg if msg.startswith(label)
                                           else f"{label}: {msg}") from None


def _robot_of_text(text, label, tip, name, details=False):
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        line, col = e.position
        raise FileFormatError.from_message(
            label, f"{label}, line {line}, column {col}: not well-formed XML ({e})",
            line=line) from None
    if root.tag != "robot":
        raise ValueError(f"{label}: expected a <robot> root element, got <{root.tag}>")
    if "xacro" in text and any("xacro" in e.tag for e in root.iter()):
        raise ValueError(f"{label}: a xacro macro file, not URDF: expand it first, e.g. "
                         "'xacro my_robot.urdf.xacro > my_robot.urdf' (the ROS xacro package; "
                         "with its arguments, such as ur_type:=ur10), then read my_robot.urdf")
    _, joints, tip_link = _chain(root, label, tip)
    # world poses at q = 0: the link frames, the joint axes as lines (point, direction)
    pose, links, axes, limits, names, parents = np.eye(4), [], [], [], [], []
    parent_of_first = None
    for j in joints:
        if parent_of_first is None and j.get("type") != "fixed":
            parent_of_first = pose.copy()     # the link joint 1 turns against
        parents.append(pose)
        pose = pose @ _origin_in(j, label)
        if j.get("type") == "fixed":
            continue
        axis, lim = _revolute(j, label)
        axes.append((pose[:3, 3].copy(), pose[:3, :3] @ axis))
        links.append(pose.copy())
        limits.append(lim)
        names.append(j.get("name"))
    if not axes:
        raise ValueError(f"{label}: no revolute or continuous joint between the root and "
                         f"{tip_link!r}")
    n = len(axes)
    scale = max(1.0, max(np.abs(lk[:3, 3]).max() for lk in links), np.abs(pose[:3, 3]).max())
    # frame 0: the parent link of joint 1 if its x line meets axis 1, else one on axis 1
    first = parent_of_first
    frames = [first if _meets_next(first, *axes[0], scale) else
              _mdh_frame(first, *axes[0], None, None, scale)]
    for i in range(n):
        nxt = axes[i + 1] if i + 1 < n else None
        frames.append(_mdh_frame(links[i], *axes[i], nxt, frames[-1], scale))
    mdh = np.array([_mdh_row(np.linalg.inv(frames[i]) @ frames[i + 1], label, names[i], scale)
                    for i in range(n)])
    sign = np.array([1.0 if frames[i + 1][:3, 2] @ axes[i][1] > 0 else -1.0 for i in range(n)])
    flange = np.linalg.inv(frames[-1]) @ pose
    flange[3] = [0.0, 0.0, 0.0, 1.0]
    from .robot_file import check_plausible
    robot = check_plausible(SerialRobot(mdh, frames[0], flange, np.array(limits), sign,
                                        name if name is not None else root.get("name", "")),
                            f"{label} (URDF: metres and radians)")
    return (robot, root, joints, parents, frames, links) if details else robot


def _into_template(robot: SerialRobot, template, name, effort, velocity) -> str:
    """``template`` (a URDF of the same chain) with its chain's joint origins and limits set to
    ``robot``'s; links keep their names, meshes and frames relative to the moving parts (link
    i sits where it sat against MDH frame i), effort and velocity stay unless given."""
    text, label = _source(template)
    nominal, root, joints, parents, frames, links = _robot_of_text(text, label, None, None, True)
    if nominal.n_joints != robot.n_joints or (nominal.joint_sign != robot.joint_sign).any():
        raise ValueError(f"template: {label} has {nominal.n_joints} joints (signs "
                         f"{nominal.joint_sign.tolist()}), the robot {robot.n_joints} "
                         f"({robot.joint_sign.tolist()}): not the same chain")
    F = [robot.base]
    for row in robot.mdh:
        F.append(F[-1] @ mdh_transform(*row))
    pose, moved, i = np.eye(4), np.eye(4), 0       # moved: new pose of the last moving link
    for j, parent in zip(joints, parents):
        origin = j.find("origin")
        if origin is None:
            origin = ET.SubElement(j, "origin")
        if j.get("type") == "fixed":
            T = _origin_in(j, label)
            pose = moved @ np.linalg.inv(links[i - 1]) @ parent @ T if i else parent @ T
        else:
            lk = F[i + 1] @ np.linalg.inv(frames[i + 1]) @ links[i]
            par = moved @ np.linalg.inv(links[i - 1]) @ parent if i else parent
            T, pose, moved = np.linalg.inv(par) @ lk, lk, lk
            lim = j.find("limit") if j.find("limit") is not None else ET.SubElement(j, "limit")
            lim.set("lower", _fmt(robot.limits[i, 0]))
            lim.set("upper", _fmt(robot.limits[i, 1]))
            for key, value in (("effort", effort), ("velocity", velocity)):
                if value is not None or lim.get(key) is None:
                    lim.set(key, _fmt(_per_joint(0.0 if value is None else value,
                                                 robot.n_joints, key)[i]))
            i += 1
        if j is joints[-1] and j.get("type") == "fixed":
            T = np.linalg.inv(pose @ np.linalg.inv(T)) @ F[-1] @ robot.flange    # the new tip
        origin.set("xyz", " ".join(_fmt(v / MM_PER_M) for v in T[:3, 3]))
        origin.set("rpy", " ".join(_fmt(v) for v in rotation_to_rpy(T[:3, :3], exact=True)))
    if joints[-1].get("type") != "fixed":
        raise ValueError(f"template: {label} ends in a moving joint; robocal needs a fixed "
                         "joint to the tool frame (e.g. tool0) to carry the calibrated flange")
    if name is not None:
        root.set("name", str(name))
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
