"""Robot description files: your own arm as a DH table in TOML.

A robot file states the kinematic table, its convention (``"modified"``,
Craig's alpha, a, theta, d, or ``"standard"``, theta, d, a, alpha), its units
(``length_unit`` "mm" or "m", ``angle_unit`` "deg" or "rad"), one row per joint
with its ``limits`` and, optionally, a ``[base]`` and a ``[flange]`` frame
(``xyz`` and ``rpy``, R = Rz(yaw) Ry(pitch) Rx(roll) as in URDF, or a 4 x 4
``matrix``). ``examples/kr6r900.toml`` is the built-in KR6 written out, with
every key commented; the how-to page of the book walks through it.

``sign`` is optional (default +1); a ``[[joints]]`` array of tables works as
well as the inline rows. A standard-DH table is converted exactly to
robocal's modified DH (:func:`robocal.kinematics.standard_to_mdh`; its last
``Tx(a_n) Rx(alpha_n)`` goes into the flange frame, before the file's
``[flange]``). Unknown keys are errors (a typo is never ignored). Inside
robocal everything is millimetres and radians.
"""
from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .._validate import as_real, check_rigid
from ..filecheck import FileFormatError, read_text
from .rotations import rpy_to_rotation
from .serial import SerialRobot, kr6r900
from .ur import standard_to_mdh, ur10

CONVENTIONS = MappingProxyType({"modified": ("alpha", "a", "theta", "d"),
                                "standard": ("theta", "d", "a", "alpha")})
LENGTH_UNITS = MappingProxyType({"mm": 1.0, "m": 1000.0})
ANGLE_UNITS = MappingProxyType({"rad": 1.0, "deg": math.pi / 180.0})
BUILT_IN = MappingProxyType({"kr6r900": kr6r900, "ur10": ur10})
_TOP_KEYS = {"name", "convention", "length_unit", "angle_unit", "joints", "base", "flange"}


def robot_from_table(table, convention="modified", limits=None, joint_sign=None, base=None,
                     flange=None, name="", length_unit="mm", angle_unit="rad") -> SerialRobot:
    """A :class:`SerialRobot` from a modified- or standard-DH table in stated units.

    Parameters
    ----------
    table : (n, 4) array
        "modified": rows ``(alpha_{i-1}, a_{i-1}, theta_i, d_i)``;
        "standard": rows ``(theta_i, d_i, a_i, alpha_i)``; theta is the
        joint's offset (angle = sign * q + theta).
    convention : {"modified", "standard"}
    limits : (n, 2) array, optional
        Joint limits ``(low, high)`` in ``angle_unit``; default +-pi.
    joint_sign : (n,) array of +-1, optional
        Default all +1.
    base, flange : (4, 4) array, optional
        World -> frame 0 and frame n -> flange, translations in
        ``length_unit``; default identity. For "standard" the table's last
        ``Tx(a_n) Rx(alpha_n)`` comes before ``flange``.
    name : str
    length_unit : {"mm", "m"}
    angle_unit : {"rad", "deg"}

    Returns
    -------
    SerialRobot
        In millimetres and radians.

    Examples
    --------
    >>> from robocal.kinematics.ur import UR10_DH
    >>> r = robot_from_table(UR10_DH, "standard", limits=[[-6.3, 6.3]] * 6)
    >>> r.fk(np.zeros(6))[:3, 3].round(9) + 0.0
    array([-1184.3  ,  -256.141,    11.6  ])
    """
    if convention not in CONVENTIONS:
        raise ValueError(f"convention: expected 'modified' or 'standard', got {convention!r}")
    ls, angle = _scale(length_unit, LENGTH_UNITS, "length_unit"), \
        _scale(angle_unit, ANGLE_UNITS, "angle_unit")
    t = np.array(as_real(table, "table", f"an (n, 4) table with columns {CONVENTIONS[convention]}"))
    if t.ndim != 2 or t.shape[1] != 4 or len(t) == 0 or not np.isfinite(t).all():
        raise ValueError(f"table: expected a finite (n, 4) table with columns "
                         f"{CONVENTIONS[convention]}, got shape {t.shape}")
    n = len(t)
    cols = CONVENTIONS[convention]
    for j, c in enumerate(cols):
        t[:, j] *= angle if c in ("alpha", "theta") else ls
    lim = np.tile([-math.pi, math.pi], (n, 1)) if limits is None \
        else as_real(limits, "limits", f"joint limits ({n}, 2) in {angle_unit}") * angle
    sign = np.ones(n) if joint_sign is None else as_real(joint_sign, "joint_sign",
                                                         f"{n} values of +1/-1")
    base = _frame_mm(np.eye(4) if base is None else base, ls, "base")
    flange = _frame_mm(np.eye(4) if flange is None else flange, ls, "flange")
    if convention == "standard":
        t, dh_flange = standard_to_mdh(t)
        flange = dh_flange @ flange
    return SerialRobot(t, base, flange, lim, sign, str(name))


def _scale(unit, table, name) -> float:
    if unit not in table:
        raise ValueError(f"{name}: expected one of {sorted(table)}, got {unit!r}")
    return table[unit]


def _frame_mm(T, length_scale, name) -> np.ndarray:
    T = np.array(as_real(T, name, "a 4 x 4 transform"))
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ValueError(f"{name}: expected a finite 4 x 4 transform, got shape {T.shape}")
    T[:3, 3] *= length_scale
    return check_rigid(T, name)


#: A robot whose flange gets further than this from its base (mm, on joints spread over the
#: limits) has its lengths in the wrong unit; so has one that stays closer than
#: ``MIN_REACH_MM``, or whose joints all move less than ``MIN_SPAN`` (rad) or one joint more
#: than ``MAX_SPAN`` (rad, four turns).
MAX_REACH_MM, MIN_REACH_MM = 20_000.0, 10.0
MIN_SPAN, MAX_SPAN = math.radians(15.0), 8 * math.pi


def check_plausible(robot: SerialRobot, label: str) -> SerialRobot:
    """``robot`` (mm, rad), or ``ValueError`` naming ``label`` when its lengths or limits
    cannot be those of an arm: a file's unit mistaken (mm for m, deg for rad)."""
    span = robot.limits[:, 1] - robot.limits[:, 0]
    q = robot.limits[:, 0] + span * np.random.default_rng(0).random((32, robot.n_joints))
    reach = float(np.linalg.norm(robot.fk(np.vstack([np.zeros(robot.n_joints), q]))[:, :3, 3]
                                 - robot.base[:3, 3], axis=1).max())
    why = (f"the flange would reach {reach / 1000:.4g} m from the base: lengths in mm where "
           "metres are expected?" if reach > MAX_REACH_MM else
           f"the flange would stay within {reach:.3g} mm of the base: lengths in metres where "
           "millimetres are "
           "expected?" if reach < MIN_REACH_MM and robot.n_joints > 1 else
           f"joint {int(np.argmax(span)) + 1} would turn {math.degrees(span.max()):.4g} deg: "
           "limits in degrees where radians are expected?" if span.max() > MAX_SPAN else
           f"no joint turns more than {math.degrees(span.max()):.3g} deg: limits in radians "
           "where degrees are expected?" if span.max() < MIN_SPAN else None)
    if why:
        raise ValueError(f"{label}: {why} (check the file's units)")
    return robot


def _number(value, where) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _numbers(value, shape, where, what) -> np.ndarray:
    if not isinstance(value, list):
        raise ValueError(f"{where}: expected {what}, got {value!r}")
    try:
        arr = np.array(value, dtype=object)
    except ValueError:
        raise ValueError(f"{where}: expected {what}, got {value!r}") from None
    if arr.shape != shape:
        raise ValueError(f"{where}: expected {what}, got {value!r}")
    return np.array([_number(v, where) for v in arr.ravel()]).reshape(shape)


def _frame_in(doc, key, label, angle) -> np.ndarray | None:
    if key not in doc:
        return None
    spec = doc[key]
    where = f"{label}: [{key}]"
    if not isinstance(spec, dict):
        raise ValueError(f"{where}: expected a table with xyz/rpy or matrix")
    unknown = set(spec) - {"xyz", "rpy", "matrix"}
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)} (expected xyz, rpy or matrix)")
    if "matrix" in spec:
        if {"xyz", "rpy"} & set(spec):
            raise ValueError(f"{where}: give either matrix or xyz/rpy, not both")
        return _numbers(spec["matrix"], (4, 4), f"{where} matrix", "a 4 x 4 list of rows")
    T = np.eye(4)
    if "xyz" in spec:
        T[:3, 3] = _numbers(spec["xyz"], (3,), f"{where} xyz", "[x, y, z] in length_unit")
    if "rpy" in spec:
        rpy = _numbers(spec["rpy"], (3,), f"{where} rpy", "[roll, pitch, yaw] in angle_unit")
        T[:3, :3] = rpy_to_rotation(rpy * angle)
    return T


def _joints_in(doc, label, columns, angle_unit):
    rows = doc.get("joints")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        raise ValueError(f"{label}: expected 'joints', a list of rows like "
                         f"{{{', '.join(f'{c} = ...' for c in columns)}, limits = [low, high]}}")
    table, limits, signs = [], [], []
    for i, row in enumerate(rows):
        where = f"{label}: joints[{i}] (joint {i + 1})"
        missing = [c for c in (*columns, "limits") if c not in row]
        unknown = sorted(set(row) - {*columns, "limits", "sign"})
        if missing or unknown:
            raise ValueError(f"{where}: " + "; ".join(
                ([f"missing {missing}"] if missing else []) +
                ([f"unknown keys {unknown}"] if unknown else [])) +
                f" (expected {', '.join(columns)}, limits and optionally sign)")
        table.append([_number(row[c], f"{where} {c}") for c in columns])
        lim = _numbers(row["limits"], (2,), f"{where} limits", f"[low, high] in {angle_unit}")
        if not lim[0] <= lim[1]:
            raise ValueError(f"{where} limits: low {lim[0]} > high {lim[1]}")
        limits.append(lim)
        sign = row.get("sign", 1)
        if isinstance(sign, bool) or sign not in (1, -1):
            raise ValueError(f"{where} sign: expected +1 or -1, got {sign!r}")
        signs.append(float(sign))
    return table, limits, signs


def read_robot_file(path) -> SerialRobot:
    """Read a TOML robot file (format in the module docstring) -> SerialRobot (mm, rad).

    Raises ``ValueError`` naming the file and the key (and, for TOML syntax
    errors, the line) for anything malformed, missing or unknown.
    """
    path = Path(path)
    label = str(path)
    text = read_text(path, "robot file")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(e))
        raise FileFormatError.from_message(path, f"{path}: not valid TOML: {e}",
                                           line=int(m.group(1)) if m else None) from None
    except RecursionError:
        raise FileFormatError(path, "not valid TOML: nested too deeply") from None
    if "name" in doc and not isinstance(doc["name"], str):
        raise FileFormatError(path, f"expected a string, got {doc['name']!r}", field="name")
    try:
        return _robot_of_doc(doc, path, label)
    except FileFormatError:
        raise
    except TypeError as e:            # a value of a type no check above expected
        raise FileFormatError(path, f"a value of the wrong type ({e})") from None
    except ValueError as e:
        msg = str(e)
        key = msg.removeprefix(f"{label}: ").split(":")[0]
        raise FileFormatError.from_message(path, msg if msg.startswith(label)
                                           else f"{label}: {msg}", field=key) from None


def _robot_of_doc(doc, path, label) -> SerialRobot:
    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise ValueError(f"{label}: unknown keys {unknown} (expected {sorted(_TOP_KEYS)})")
    for key, choices in (("convention", CONVENTIONS), ("length_unit", LENGTH_UNITS),
                         ("angle_unit", ANGLE_UNITS)):
        if key not in doc:
            raise ValueError(f"{label}: '{key}' is required (one of {sorted(choices)}); "
                             "units are never guessed")
        if not isinstance(doc[key], str) or doc[key] not in choices:
            raise ValueError(f"{label}: {key} = {doc[key]!r}; expected one of {sorted(choices)}")
    angle = ANGLE_UNITS[doc["angle_unit"]]
    columns = CONVENTIONS[doc["convention"]]
    table, limits, signs = _joints_in(doc, label, columns, doc["angle_unit"])
    big = np.abs(np.array(table)[:, [columns.index("alpha"), columns.index("theta")]]) * angle
    if big.max() > 2 * math.pi + 1e-9:
        i = int(np.argmax(big.max(axis=1)))
        raise ValueError(f"{label}: joints[{i}] (joint {i + 1}): an angle beyond one turn "
                         f"({big.max():.4g} rad)" + (": degrees with angle_unit = 'rad'?"
                                                     if angle == 1.0 else ""))
    base = _frame_in(doc, "base", label, angle)
    flange = _frame_in(doc, "flange", label, angle)
    try:
        robot = robot_from_table(table, doc["convention"], limits, signs, base, flange,
                                 doc.get("name", path.stem), doc["length_unit"],
                                 doc["angle_unit"])
    except ValueError as e:
        raise ValueError(f"{label}: {e}") from None
    return check_plausible(robot, label)


def robot_toml(robot: SerialRobot, comment: str = "") -> str:
    """A robot file (modified DH, mm, rad, base and flange as matrices) that reads back as
    ``robot``, to rounding of the printed floats (``repr``: exact)."""
    import json
    rows = "".join(f"  {{alpha = {al!r}, a = {a!r}, theta = {t!r}, d = {d!r}, sign = {int(s)}, "
                   f"limits = [{lo!r}, {hi!r}]}},\n" for (al, a, t, d), s, (lo, hi) in
                   zip(robot.mdh.tolist(), robot.joint_sign, robot.limits.tolist()))
    frames = "".join(f"\n[{k}]\nmatrix = {np.asarray(T, float).tolist()!r}\n"
                     for k, T in (("base", robot.base), ("flange", robot.flange)))
    return (f"# {comment}\n" if comment else "") + (
        f"name = {json.dumps(robot.name)}\nconvention = \"modified\"\nlength_unit = \"mm\"\n"
        f"angle_unit = \"rad\"\njoints = [\n{rows}]\n{frames}")


def load_robot(spec) -> SerialRobot:
    """A robot by name or file: "kr6r900", "ur10", a ``.toml`` robot file or a ``.urdf``.

    Parameters
    ----------
    spec : str or Path
        A built-in name (:data:`BUILT_IN`), a robot file (TOML, see the
        module docstring) or a URDF file (:func:`robocal.from_urdf`).

    Returns
    -------
    SerialRobot (mm, rad)

    Examples
    --------
    >>> load_robot("kr6r900").n_joints
    6
    """
    if not isinstance(spec, (str, Path)):
        raise ValueError(f"spec: expected a built-in robot name {sorted(BUILT_IN)} or the path "
                         f"of a robot file, got {type(spec).__name__}")
    if isinstance(spec, str) and spec in BUILT_IN:
        return BUILT_IN[spec]()
    path = Path(spec)
    if path.suffix.lower() in (".urdf", ".xacro"):
        from .urdf import from_urdf
        return from_urdf(path)
    if path.suffix.lower() == ".toml":
        return read_robot_file(path)
    raise ValueError(f"robot: expected one of {sorted(BUILT_IN)}, a .toml robot file or a "
                     f".urdf file, got {str(spec)!r}")
