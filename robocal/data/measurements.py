"""Measurement files: joints and laser-tracker positions as CSV (read, write, check).

Units: joints in the unit the file declares (rad or deg, converted to rad),
positions in millimetres. A file may also carry the measured orientation of
the probe frame in the measuring frame, as three columns whose names state
the form and the unit: ``roll_deg,pitch_deg,yaw_deg`` (or ``_rad``; fixed
axes, ``R = Rz(yaw) Ry(pitch) Rx(roll)`` as in URDF) or
``rotvec_x_deg,rotvec_y_deg,rotvec_z_deg`` (or ``_rad``; a rotation vector,
axis times angle). The format in full: :mod:`robocal.calibration.persistence`.
"""
from __future__ import annotations

import csv
import io as _io
import re
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..filecheck import FileFormatError, atomic_write, lines_of, parse_number, read_text
from ..kinematics.serial import as_real_array

UNITS = ("rad", "deg")


ORIENTATION = MappingProxyType({"rpy": ("roll", "pitch", "yaw"),
                                "rotvec": ("rotvec_x", "rotvec_y", "rotvec_z")})


@dataclass(frozen=True, eq=False)
class Measurements:
    """Measured poses of a robot: q (N, n) rad, measured_position (N, 3) mm, the file read,
    and the measured orientations (N, 3, 3) when the file has orientation columns."""

    q: np.ndarray
    measured_position: np.ndarray
    path: Path | None = None
    orientation: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.q)


def _check_unit(unit) -> str:
    if unit not in UNITS:
        raise ValueError(f"unit: expected 'rad' or 'deg' for the joint columns, got {unit!r}")
    return unit


def header_columns(header, file, lineno=1) -> dict:
    """{name: index} of a header row; refuses an unnamed or a duplicated column."""
    seen = {}
    for k, name in enumerate(header):
        if not name:
            raise FileFormatError(file, f"header column {k + 1} has no name (an empty cell "
                                        "or a trailing separator); name every column", line=lineno)
        if name in seen:
            raise FileFormatError(file, f"header names column {name!r} twice (columns "
                                        f"{seen[name] + 1} and {k + 1}); each name once",
                                  line=lineno)
        seen[name] = k
    return seen


def _joint_columns(header, file, lineno) -> list:
    """Column indices of q1..qn, x, y, z; refuses duplicated, unnamed or skipped columns."""
    seen = header_columns(header, file, lineno)
    numbers = []
    for name in header:
        m = re.fullmatch(r"q([0-9]+)", name)
        if m:
            if name != f"q{int(m.group(1))}" or int(m.group(1)) == 0:
                raise FileFormatError(file, f"joint column {name!r}: joint columns are named "
                                            "q1, q2, ... qn (from 1, no leading zeros)",
                                      line=lineno)
            numbers.append(int(m.group(1)))
    n = max(numbers, default=0)
    skipped = [f"q{i}" for i in range(1, n + 1) if i not in numbers]
    missing = [c for c in ("x", "y", "z") if c not in seen]
    if not numbers or skipped or missing:
        what = (f"joint column(s) {skipped} missing between q1 and q{n}" if skipped else
                "no joint columns q1..qn" if not numbers else f"no column(s) {missing}")
        raise FileFormatError(file, f"{what}; the header must name joint columns q1..qn "
                                    f"and x, y, z (mm); got {header}", line=lineno)
    return [seen[f"q{i}"] for i in range(1, n + 1)] + [seen[c] for c in ("x", "y", "z")] \
        + _orientation_columns(seen, file, lineno)


def _orientation_columns(seen, file, lineno) -> list:
    """Indices of the orientation columns (``roll_deg`` ... see the module docstring), or []."""
    named = {}
    for name in seen:
        m = re.fullmatch(r"(roll|pitch|yaw|rotvec_[xyz]|r[xyz])(?:_(rad|deg))?", name)
        if m:
            named[m.group(1)] = m.group(2)
    if not named:
        return []
    form = next((f for f, cols in ORIENTATION.items() if set(cols) == set(named)), None)
    units = set(named.values())
    if form is None or None in units or len(units) > 1:
        raise FileFormatError(file, f"orientation columns {sorted(named)}: expected roll_deg, "
                                    "pitch_deg, yaw_deg or rotvec_x_deg, rotvec_y_deg, "
                                    "rotvec_z_deg (or all three with _rad): the form and the "
                                    "unit in the names", line=lineno)
    unit = units.pop()
    return [seen[f"{c}_{unit}"] for c in ORIENTATION[form]] + [(form, unit)]


def _declared_unit(comments, unit, file):
    for lineno, line in comments:
        m = re.search(r"joints in (\w+)", line)
        if m and m.group(1) in UNITS and m.group(1) != unit:
            raise FileFormatError.from_message(
                file, f"{file}: the file says joints in {m.group(1)}, but unit={unit!r} "
                      f"(line {lineno})", line=lineno)


def number_cell(cell, lineno, column, file, decimal=".") -> float:
    """A cell as a finite float, or :class:`FileFormatError` naming the file, line and column."""
    v = parse_number(cell, decimal)
    if v is not None and np.isfinite(v):
        return v
    text = cell.strip()
    try:
        bad = not np.isfinite(float(text.replace(",", ".") if decimal == "," else text))
    except ValueError:
        bad = False
    what = f"non-finite value {text!r}" if bad else "empty cell" if not text else \
        f"not a number: {text!r}"
    like = "-12.5 or 1e-3" if decimal == "." else "-12,5, with ',' as the decimal mark"
    raise FileFormatError(file, f"{what} (expected a decimal number like {like})", line=lineno,
                          column=column)


MARK = "# robocal measurements"


_END = re.compile(r"#\s*end:\s*([0-9]+)\s+rows\s*")


def _cells(line, lineno, file) -> list:
    try:
        return [c.strip() for c in next(csv.reader([line], strict=True))]
    except csv.Error as e:
        raise FileFormatError(file, f"malformed CSV ({e}): a quote cut short or misplaced?",
                              line=lineno) from None


def read_measurements(path, unit) -> Measurements:
    """Read a measurement CSV (format in the module docstring).

    Parameters
    ----------
    path : str or Path
    unit : {"rad", "deg"}
        Unit of the joint columns q1..qn (required; never guessed).

    Returns
    -------
    Measurements
        ``q`` (N, n) in rad, ``position`` (N, 3) in mm.

    Raises
    ------
    FileFormatError
        (a ``ValueError``) naming the file, the line and, for a cell, the
        column: text that is not UTF-8, a header with a duplicated, unnamed or
        skipped column (``q1,q2,q4`` names the missing ``q3``), a row with too
        few or too many cells, a cell that is not a finite decimal number, no
        header or no data, a last line cut short, a file written by robocal
        whose ``# end: N rows`` line is missing or disagrees with its rows.
    FileNotFoundError
        No such file.
    """
    unit, file = _check_unit(unit), Path(path)
    text = read_text(file, "measurement file")
    lines = lines_of(text)
    rows, comments, header, cols = [], [], None, None
    marked, end, last_data = False, None, None
    for lineno, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        if end is not None:
            raise FileFormatError(file, f"text after the '# end' line (line {end[0]}); the "
                                        "'# end: N rows' line must come last", line=lineno)
        if line.lstrip().startswith("#"):
            stripped = line.strip()
            if stripped.startswith(MARK) and header is None:
                marked = True
            if re.match(r"#\s*end:", stripped):
                m = _END.fullmatch(stripped)
                if m is None:
                    raise FileFormatError(file, f"malformed end line {stripped!r} (robocal "
                                                "writes '# end: N rows' last): cut short?",
                                          line=lineno)
                end = (lineno, int(m.group(1)))
            comments.append((lineno, line))
            continue
        cells = _cells(line, lineno, file)
        if header is None:
            header, cols = cells, _joint_columns(cells, file, lineno)
            form = cols.pop() if isinstance(cols[-1], tuple) else None
            continue
        if len(cells) != len(header):
            raise FileFormatError(file, f"expected {len(header)} comma-separated cells, found "
                                        f"{len(cells)}"
                                        + (" (a row cut short?)" if len(cells) < len(header)
                                           else ""), line=lineno)
        rows.append([number_cell(cells[c], lineno, header[c], file) for c in cols])
        last_data = (lineno, cells)
    if header is None:
        raise FileFormatError(file, "no header rows (expected a header q1..qn,x,y,z and one "
                                    "pose per row)", line=max(len(lines), 1))
    if not rows:
        raise FileFormatError(file, "no data rows after the header (expected one pose per "
                                    "row)", line=max(len(lines), 1))
    lineno, cells = last_data
    if lineno == len(lines) and not text.endswith("\n") and not cells[-1]:
        raise FileFormatError(file, f"the last line ends in an empty cell (column "
                                    f"{header[-1]!r}) without a final newline: cut short?",
                              line=lineno)
    if end is not None and end[1] != len(rows):
        raise FileFormatError(file, f"the end line says {end[1]} rows, the file holds "
                                    f"{len(rows)}: rows lost or added (after editing the file "
                                    "by hand, correct that line or delete it)", line=end[0])
    if marked and end is None:
        raise FileFormatError(file, f"the file starts as robocal writes it ('{MARK} ...') but "
                                    "lacks the '# end: N rows' line robocal writes last: it "
                                    "is cut short (if you removed that line on purpose, remove "
                                    "the first line too)", line=len(lines))
    _declared_unit(comments, unit, file)
    values = np.array(rows)
    k = len(cols) - (3 if form else 0)
    q = values[:, :k - 3] if unit == "rad" else np.deg2rad(values[:, :k - 3])
    return Measurements(q, values[:, k - 3:k], file, None if form is None else
                        _rotations(values[:, k:], *form))


def _rotations(values, form, unit):
    from scipy.spatial.transform import Rotation
    a = values if unit == "rad" else np.deg2rad(values)
    return (Rotation.from_euler("xyz", a) if form == "rpy" else Rotation.from_rotvec(a)).as_matrix()


def write_measurements(path, q, measured, unit, overwrite=False, orientation=None) -> Path:
    """Write poses as a measurement CSV (format in the module docstring), atomically.

    Parameters
    ----------
    path : str or Path
    q : (N, n) array, rad
    measured : (N, 3) array, mm
    unit : {"rad", "deg"}
        Unit the joint columns are written in (q itself is always rad).
    overwrite : bool
        Replace an existing file (default: refuse with ``FileExistsError``).
    orientation : (N, 3, 3) array, optional
        Measured orientations, written as ``roll_deg, pitch_deg, yaw_deg``.

    Examples
    --------
    >>> import tempfile, os
    >>> f = os.path.join(tempfile.mkdtemp(), "m.csv")
    >>> _ = write_measurements(f, np.zeros((2, 6)), np.ones((2, 3)), unit="deg")
    >>> read_measurements(f, unit="deg").q.shape
    (2, 6)
    """
    unit = _check_unit(unit)
    q = as_real_array(q, "q", "joint values (N, n) in rad")
    measured = as_real_array(measured, "measured", "positions (N, 3) in mm")
    if q.ndim != 2 or len(q) == 0:
        raise ValueError(f"q: expected joint values of shape (N, n) in rad, N >= 1, "
                         f"got shape {q.shape}")
    if measured.shape != (len(q), 3):
        raise ValueError(f"measured: expected positions of shape ({len(q)}, 3) in mm "
                         f"(N, 3) matching q, got shape {measured.shape}")
    for name, x in (("q", q), ("measured", measured)):
        bad = np.flatnonzero(~np.isfinite(x).all(axis=1))
        if bad.size:
            raise ValueError(f"{name}: NaN/inf in rows {bad[:10].tolist()}")
    joints = [q if unit == "rad" else np.rad2deg(q), measured]
    names = [f"q{i + 1}" for i in range(q.shape[1])] + ["x", "y", "z"]
    if orientation is not None:
        from ..kinematics.rotations import rotation_to_rpy
        R = as_real_array(orientation, "orientation", "rotations (N, 3, 3)")
        if R.shape != (len(q), 3, 3) or not np.isfinite(R).all():
            raise ValueError(f"orientation: expected finite rotations of shape ({len(q)}, 3, 3), "
                             f"got shape {R.shape}")
        joints.append(np.rad2deg(rotation_to_rpy(R)))
        names += ["roll_deg", "pitch_deg", "yaw_deg"]
    buf = _io.StringIO()
    buf.write(f"# robocal measurements: joints in {unit}, positions in mm"
              + (", orientation roll, pitch, yaw in deg (R = Rz Ry Rx)\n" if orientation is not
                 None else "\n"))
    buf.write(",".join(names) + "\n")
    for row in np.hstack(joints):
        buf.write(",".join(repr(float(v)) for v in row) + "\n")
    buf.write(f"# end: {len(q)} rows\n")
    return atomic_write(path, buf.getvalue(), overwrite)
