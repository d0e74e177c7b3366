"""The nominal Universal Robots UR10 (mm, rad), and the standard-DH chain it comes from.

Universal Robots publish the UR10's kinematics in the *standard*
(distal) Denavit-Hartenberg convention, one factor per joint

    A_i = Rz(theta_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i),

with d1 = 127.3, a2 = -612, a3 = -572.3, d4 = 163.941, d5 = 115.7,
d6 = 92.2 mm (all other a, d zero) and alpha = (pi/2, 0, 0, pi/2, -pi/2, 0).
robocal uses Craig's modified DH (:mod:`robocal.kinematics`). Since
``Tx(a)`` and ``Rx(alpha)`` commute, the product regroups exactly:

    A_1 ... A_6 = [Rz Tz]_1 · [Tx(a_1) Rx(alpha_1) Rz Tz]_2 · ... · [Tx(a_5) Rx(alpha_5) Rz Tz]_6
                  · Tx(a_6) Rx(alpha_6),

so MDH row ``i`` is ``(alpha_{i-1}, a_{i-1}, 0, d_i)`` from the standard
table's previous row (row 1 is ``(0, 0, 0, d_1)``), and the flange frame is
the standard table's last ``Tx(a_6) Rx(alpha_6)`` = identity. The flange
frame is therefore UR's DH frame 6 (the tool flange, z along the wrist-3
axis), expressed in UR's DH base frame (the controller's "base", which is
ROS ``base_link`` turned by pi about z). No rounding enters the conversion.
"""
from __future__ import annotations

from pathlib import Path
from types import MappingProxyType

import numpy as np

from .._validate import as_real, check_array
from .serial import SerialRobot, mdh_transform

#: Universal Robots' published nominal standard-DH lengths (d1, a2, a3, d4, d5, d6) in mm
#: ("DH parameters for calculations of kinematics and dynamics", Universal Robots support
#: article); alpha is (pi/2, 0, 0, pi/2, -pi/2, 0) and theta 0 on every model.
UR_MODELS = MappingProxyType({"ur3": (151.9, -243.65, -213.25, 112.35, 85.35, 81.9),
                               "ur5": (89.159, -425.0, -392.25, 109.15, 94.65, 82.3),
                               "ur10": (127.3, -612.0, -572.3, 163.941, 115.7, 92.2),
                               "ur3e": (151.85, -243.55, -213.2, 131.05, 85.35, 92.1),
                               "ur5e": (162.5, -425.0, -392.2, 133.3, 99.7, 99.6),
                               "ur10e": (180.7, -612.7, -571.55, 174.15, 119.85, 116.55),
                               "ur16e": (180.7, -478.4, -360.0, 174.15, 119.85, 116.55)})
_DELTAS = ("delta_theta", "delta_a", "delta_d", "delta_alpha")


def ur_dh(model: str) -> np.ndarray:
    """The nominal standard-DH table (theta rad, d mm, a mm, alpha rad) of a UR ``model``."""
    if model not in UR_MODELS:
        raise ValueError(f"model: expected one of {sorted(UR_MODELS)}, got {model!r}")
    d1, a2, a3, d4, d5, d6 = UR_MODELS[model]
    return np.array([[0, d1, 0, np.pi / 2], [0, 0, a2, 0], [0, 0, a3, 0],
                     [0, d4, 0, np.pi / 2], [0, d5, 0, -np.pi / 2], [0, d6, 0, 0]], float)


#: Universal Robots' standard DH table of the UR10: rows (theta_offset rad, d mm, a mm, alpha rad)
UR10_DH = ur_dh("ur10")
UR10_DH.setflags(write=False)
UR10_LIMITS = np.tile([-2 * np.pi, 2 * np.pi], (6, 1))  # rad, every joint +-360 deg
UR10_LIMITS.setflags(write=False)
#: ROS ``base_link`` <- UR's DH base: a half turn about z. The commanded poses
#: of the ipa-robot-accuracy data are given in ``base_link``.
UR10_ROS_BASE = np.diag([-1.0, -1.0, 1.0, 1.0])
UR10_ROS_BASE.setflags(write=False)


def standard_dh_transform(theta, d, a, alpha) -> np.ndarray:
    """One standard-DH factor ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``, element-wise -> (..., 4, 4).

    Angles in rad, lengths in mm.

    >>> standard_dh_transform(0.0, 5.0, 10.0, 0.0)[:3, 3] + 0.0
    array([10.,  0.,  5.])
    """
    theta, d, a, alpha = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                               for x in (theta, d, a, alpha)))
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, :] = np.stack([ct, -st * ca, st * sa, a * ct], axis=-1)
    T[..., 1, :] = np.stack([st, ct * ca, -ct * sa, a * st], axis=-1)
    T[..., 2, :] = np.stack([0 * ct, sa, ca, d], axis=-1)
    T[..., 3, 3] = 1.0
    return T


def standard_dh_fk(dh, q) -> np.ndarray:
    """Forward kinematics of a standard-DH table: product of :func:`standard_dh_transform`.

    Parameters
    ----------
    dh : (n, 4) array
        Rows (theta_offset rad, d mm, a mm, alpha rad), e.g. :data:`UR10_DH`.
    q : (..., n) array
        Joint values, rad (theta_i = q_i + theta_offset_i).

    Returns
    -------
    (..., 4, 4) flange poses in the DH base frame, mm.

    >>> standard_dh_fk(UR10_DH, np.zeros(6))[:3, 3].round(9) + 0.0
    array([-1184.3  ,  -256.141,    11.6  ])
    """
    dh = check_array(dh, "dh", (None, 4), what="a standard-DH table", unit="(rad, mm, mm, rad)")
    q = as_real(q, "q", "joints (..., n) rad")
    if dh.ndim != 2 or dh.shape[1] != 4 or q.shape[-1:] != (dh.shape[0],):
        raise ValueError(f"dh, q: expected a (n, 4) table and joints (..., n) rad, got "
                         f"{dh.shape} and {q.shape}")
    A = standard_dh_transform(q + dh[:, 0], dh[:, 1], dh[:, 2], dh[:, 3])
    T = A[..., 0, :, :]
    for i in range(1, dh.shape[0]):
        T = T @ A[..., i, :, :]
    return T


def standard_to_mdh(dh) -> tuple[np.ndarray, np.ndarray]:
    """Exact standard-DH -> modified-DH conversion (see the module docstring).

    Parameters
    ----------
    dh : (n, 4) array
        Standard rows (theta_offset rad, d mm, a mm, alpha rad).

    Returns
    -------
    mdh : (n, 4) array
        Rows (alpha_{i-1} rad, a_{i-1} mm, theta_offset_i rad, d_i mm).
    flange : (4, 4) array
        ``Tx(a_n) Rx(alpha_n)`` of the last standard row, mm.
    """
    dh = check_array(dh, "dh", (None, 4), what="a standard-DH table", unit="(rad, mm, mm, rad)",
                     min_rows=1)
    mdh = np.zeros_like(dh)
    mdh[:, 2], mdh[:, 3] = dh[:, 0], dh[:, 1]
    mdh[1:, 0], mdh[1:, 1] = dh[:-1, 3], dh[:-1, 2]
    return mdh, mdh_transform(dh[-1, 3], dh[-1, 2], 0.0, 0.0)


def read_ur_calibration(path, model: str) -> np.ndarray:
    """The calibrated standard-DH table of a UR controller's ``calibration.conf``.

    The controller stores its factory calibration as deltas on the nominal
    table, in metres and radians (``[mounting]``: ``delta_theta``, ``delta_a``,
    ``delta_d``, ``delta_alpha``, six numbers each); its kinematics is
    ``prod_i Rz(q_i + theta_i + dtheta_i) Tz(d_i + dd_i) Tx(a_i + da_i) Rx(alpha_i + dalpha_i)``.
    Returns that table, rows (theta rad, d mm, a mm, alpha rad), for
    :func:`standard_dh_fk` or :func:`robocal.kinematics.robot_from_table`.
    """
    import re

    from ..filecheck import FileFormatError, read_text
    table = ur_dh(model)
    text = read_text(path, "UR calibration file")
    for col, key in zip((0, 2, 1, 3), _DELTAS):
        m = re.search(rf"^\s*{key}\s*=\s*\[([^\]]*)\]", text, re.M)
        if m is None:
            raise FileFormatError(path, f"no '{key} = [...]' line (a UR controller's "
                                        "calibration.conf has delta_theta, delta_a, delta_d "
                                        "and delta_alpha)", field=key)
        try:
            v = np.array([float(x) for x in m.group(1).split(",")])
        except ValueError:
            v = np.array([])
        if v.shape != (6,) or not np.isfinite(v).all():
            raise FileFormatError(path, f"expected six finite numbers, got [{m.group(1).strip()}]",
                                  field=key, line=text.count("\n", 0, m.start()) + 1)
        table[:, col] += v * (1000.0 if col in (1, 2) else 1.0)
    return table


#: The entries of a ROS ``ur_calibration`` kinematics file, base to flange.
UR_YAML_LINKS = ("shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3")


def read_ur_kinematics_yaml(path) -> SerialRobot:
    """The robot of a ROS ``ur_calibration`` file, as ``ur_description`` builds its URDF.

    The file (``kinematics:`` then ``shoulder`` ... ``wrist_3``, each with
    ``x, y, z`` in metres and ``roll, pitch, yaw`` in radians) holds each joint's
    origin in its parent link, URDF-style (``R = Rz(yaw) Ry(pitch) Rx(roll)``),
    every axis z, from ``base_link_inertia`` (UR's DH base) to ``wrist_3_link``.
    """
    import re

    from ..filecheck import FileFormatError, lines_of, parse_number, read_text
    from .urdf import from_urdf
    values, link = {}, None
    for lineno, line in enumerate(lines_of(read_text(path, "UR kinematics file")), start=1):
        head = re.fullmatch(r"  (\w+):\s*(\S.*)?", line)
        key = re.fullmatch(r"    (x|y|z|roll|pitch|yaw):\s*(\S+)\s*", line)
        if head:
            link = head.group(1) if head.group(1) in UR_YAML_LINKS else None
        elif key and link:
            v = parse_number(key.group(2))
            if v is None:
                raise FileFormatError(path, f"{link}.{key.group(1)}: not a number: "
                                            f"{key.group(2)!r}", line=lineno)
            values.setdefault(link, {})[key.group(1)] = v
    joints = []
    for i, name in enumerate(UR_YAML_LINKS):
        v = values.get(name, {})
        missing = [k for k in ("x", "y", "z", "roll", "pitch", "yaw") if k not in v]
        if missing:
            raise FileFormatError(path, f"kinematics.{name}: missing {missing} (a ur_calibration "
                                        f"file lists x, y, z, roll, pitch, yaw of "
                                        f"{', '.join(UR_YAML_LINKS)})")
        joints.append(f'<joint name="{name}" type="revolute"><parent link="l{i}"/>'
                      f'<child link="l{i + 1}"/><origin xyz="{v["x"]!r} {v["y"]!r} {v["z"]!r}" '
                      f'rpy="{v["roll"]!r} {v["pitch"]!r} {v["yaw"]!r}"/><axis xyz="0 0 1"/>'
                      f'<limit lower="{-2 * np.pi!r}" upper="{2 * np.pi!r}" effort="0" '
                      'velocity="0"/></joint>')
    end = '<joint name="tool" type="fixed"><parent link="l6"/><child link="tool0"/></joint>'
    return from_urdf(f'<robot name="UR from {Path(path).name}">{"".join(joints)}{end}</robot>')


def ur10() -> SerialRobot:
    """The nominal UR10 from Universal Robots' published standard DH parameters.

    Converted exactly to robocal's modified DH (:func:`standard_to_mdh`):
    base = identity (UR's DH base frame), flange = identity (UR's DH frame 6,
    the tool flange), joint signs all +1 (the controller's joint values are
    the DH angles), joint limits +-2 pi rad on every joint. mm, rad.

    At q = 0 the arm lies stretched along -x: flange at
    (a2 + a3, -(d4 + d6), d1 - d5) = (-1184.3, -256.141, 11.6) mm.

    >>> ur10().fk(np.zeros(6))[:3, 3].round(9) + 0.0
    array([-1184.3  ,  -256.141,    11.6  ])
    """
    mdh, flange = standard_to_mdh(UR10_DH)
    return SerialRobot(mdh, np.eye(4), flange, UR10_LIMITS, np.ones(6), "Universal Robots UR10")
