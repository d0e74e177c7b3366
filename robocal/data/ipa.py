"""Loader for the ipa-robot-accuracy data: a real UR10 measured by a laser tracker.

The data (MIT licence, by Landgraf et al., IEEE CASE 2021) is *not* part of
robocal: get it from the public GitHub repository
``christianlandgraf/ipa-robot-accuracy`` and point robocal at the folder
holding ``Series_A`` ... ``Series_D`` (and the ``LICENSE`` file, which must stay
beside the data). The folder is found, in this order, from

1. the ``path`` argument,
2. the environment variable ``ROBOCAL_IPA_DATA``,
3. ``<project root>/../shared/data/ipa-robot-accuracy`` (the project root is the
   folder holding the ``robocal`` package).

Each series is one CSV file: ``;`` separators, ``,`` as the decimal mark, one
header row (see the data's ``PROVENANCE.md``). Units after loading: millimetres
and radians (the file stores the commanded pose in metres and the measured
orientation in degrees; :func:`load_ipa` converts both).

Example
-------
>>> data = load_ipa(series="D")          # doctest: +SKIP
>>> data.q.shape, data.measured_position.shape    # doctest: +SKIP
((632, 6), (632, 3))
"""
from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
from scipy.spatial.transform import Rotation

from ..filecheck import FileFormatError, lines_of, read_text
from ..kinematics.rotations import xyzrpy_to_pose
from .measurements import header_columns, number_cell

ENV_VAR = "ROBOCAL_IPA_DATA"
REPOSITORY = "https://github.com/christianlandgraf/ipa-robot-accuracy"
SERIES_FILES = MappingProxyType({"A": "Series_A/measurements_grid.csv",
                                 "B": "Series_B/measurements_joint_configurations.csv",
                                 "C": "Series_C/measurements_random_poses.csv",
                                 "D": "Series_D/measurements_iso_cubes.csv"})
# data rows of the published files
SERIES_ROWS = MappingProxyType({"A": 11911, "B": 1495, "C": 2773, "D": 632})
JOINT_COLUMNS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                 "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
GOAL_COLUMNS = ("Goal x", "Goal y", "Goal z", "Goal roll", "Goal pitch", "Goal yaw")
POSITION_COLUMNS = ("measurement_x", "measurement_y", "measurement_z")
ANGLE_COLUMNS = ("measurement_rx", "measurement_ry", "measurement_rz")
STD_POSITION_COLUMNS = ("measurement_std_x", "measurement_std_y", "measurement_std_z")
STD_ANGLE_COLUMNS = ("measurement_std_rx", "measurement_std_ry", "measurement_std_rz")
TEMPERATURE_COLUMN = "measurement_temperature"
#: Series whose published file ends with a line break (series A's does not).
ENDS_WITH_NEWLINE = frozenset("BCD")
TIME_COLUMN = "Timestamp"


@dataclass(frozen=True, eq=False)
class IPAData:
    """One measurement series of the UR10 (mm, rad); arrays are read-only.

    Attributes
    ----------
    series : str
        "A", "B", "C" or "D".
    path : pathlib.Path
        The CSV file read.
    q : (N, 6) array
        Joint angles, rad (shoulder_pan ... wrist_3, the controller's values).
    measured_position : (N, 3) array
        Measured T-Mac probe position in the laser tracker's frame, mm.
    orientation : (N, 3, 3) array
        Measured T-Mac orientation in the tracker's frame, rotation matrices
        (the file's intrinsic X-Y-Z angles: ``R = Rx(rx) Ry(ry) Rz(rz)``).
    commanded : (N, 4, 4) array
        Commanded pose in the robot base frame, mm (the file's metres times
        1000; orientation ``Rz(yaw) Ry(pitch) Rx(roll)``). Checked against the
        nominal UR10: it is the planned T-Mac tool centre point (109 mm beyond
        the flange along its z axis, turned 90 deg about it) in ROS
        ``base_link`` (UR's DH base turned by pi about z), not the bare flange.
    temperature : (N,) array
        Temperature at the measurement, deg C.
    timestamp : (N,) array
        The file's timestamp column as a number (series B-D store it rounded
        to six digits, so it does not order the rows there).
    position_std : (N, 3) array or None
        The tracker's own standard deviation of each position value, mm
        (None for series A, which has none).
    orientation_std : (N, 3) array or None
        The same for the three angles, rad (None for series A).
    """

    series: str
    path: Path
    q: np.ndarray
    measured_position: np.ndarray
    orientation: np.ndarray
    commanded: np.ndarray
    temperature: np.ndarray
    timestamp: np.ndarray
    position_std: np.ndarray | None = None
    orientation_std: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.q)


def default_data_dir() -> Path:
    """The data folder: ``$ROBOCAL_IPA_DATA`` or ``<project root>/../shared/data/ipa-robot-accuracy``."""
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2].parent / "shared" / "data" / "ipa-robot-accuracy"


def data_available(path=None) -> bool:
    """True when every series file of the data set is found (see :func:`load_ipa`)."""
    root = Path(path) if path is not None else default_data_dir()
    return all((root / f).is_file() for f in SERIES_FILES.values())


def _missing(root: Path, file: Path) -> FileNotFoundError:
    return FileNotFoundError(
        f"ipa-robot-accuracy data not found: {file} does not exist. Get the data (MIT licence) "
        f"from {REPOSITORY} (git clone it), then pass its folder as path=..., or set the "
        f"environment variable {ENV_VAR} to it (default folder: {root}).")


def series_file(path=None, series: str = "C") -> Path:
    """Path of the CSV file of ``series`` ("A".."D") in the data folder ``path``."""
    key = str(series).upper()
    if key not in SERIES_FILES:
        raise ValueError(f"series: expected one of {sorted(SERIES_FILES)}, got {series!r}")
    root = Path(path) if path is not None else default_data_dir()
    file = root / SERIES_FILES[key]
    if not file.is_file():
        raise _missing(root, file)
    return file


_CELL = r"[ \t]*[+-]?(?:[0-9]+(?:,[0-9]+)?|,[0-9]+)(?:[eE][+-]?[0-9]+)?[ \t]*"
_ROWS = {}


def _parse_row(line: str, n_cols: int, lineno: int, file: Path, header) -> list:
    row = _ROWS.get(n_cols)
    if row is None:
        row = _ROWS[n_cols] = re.compile(";".join([_CELL] * n_cols))
    if row.fullmatch(line):                        # the common case: one match per line
        values = [float(c.replace(",", ".")) for c in line.split(";")]
        if all(map(math.isfinite, values)):
            return values
    cells = line.split(";")
    if len(cells) != n_cols:
        raise FileFormatError(file, f"expected {n_cols} ';'-separated cells, found "
                                    f"{len(cells)} (truncated or malformed row)", line=lineno)
    return [number_cell(cell, lineno, name, file, ",") for name, cell in zip(header, cells)]


def read_semicolon_csv(file) -> tuple[tuple, np.ndarray]:
    """Read a ``;``-separated, decimal-comma CSV with one header row.

    Returns the header (tuple of column names) and the values (rows, columns)
    as floats. Raises :class:`robocal.FileFormatError` (a ``ValueError``)
    naming the file and the line number (1 = the header) and, for a cell, the
    column, for: text that is not UTF-8, an empty file, a header without
    rows, an unnamed or duplicated column name, a row with a wrong number of
    cells, a cell that is not a finite decimal-comma number (``12,`` and
    ``1_0`` included). Blank lines are skipped.

    What a file cut short leaves behind is refused where it can be seen: a
    last row with fewer cells, an empty last cell, a fragment that is not a
    number (``-``, ``12,``). A cut at the end of a line, or inside the last
    number so that digits remain (``12,34`` for ``12,345``), leaves a valid
    file: :func:`load_ipa` compares the row count with the published files and, for
    series B-D, refuses a last line without its line break.
    """
    file = Path(file)
    lines = lines_of(read_text(file, "data file"))
    if not lines or not lines[0].strip():
        raise FileFormatError(file, "empty file (expected a ';'-separated header row and "
                                    "data rows)", line=1)
    header = tuple(c.strip() for c in lines[0].split(";"))
    header_columns(header, file)
    rows = [_parse_row(line, len(header), k, file, header)
            for k, line in enumerate(lines[1:], start=2) if line.strip()]
    if not rows:
        raise FileFormatError(file, "no data rows after the header", line=len(lines))
    return header, np.array(rows, dtype=float)


def _columns(header, values, names, file, required=True):
    missing = [n for n in names if n not in header]
    if missing:
        if not required:
            return None
        raise FileFormatError(file, f"missing columns {missing} in the header", line=1)
    return values[:, [header.index(n) for n in names]]


def _frozen(x):
    if x is None:
        return None
    x = np.ascontiguousarray(x, dtype=float)
    x.setflags(write=False)
    return x


def intrinsic_xyz_to_rotation(angles) -> np.ndarray:
    """Intrinsic X-Y-Z angles (..., 3) rad -> ``Rx(a) Ry(b) Rz(c)`` (..., 3, 3).

    >>> intrinsic_xyz_to_rotation([0.0, 0.0, np.pi / 2]).round(12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    a = np.asarray(angles, dtype=float)
    return Rotation.from_euler("XYZ", a.reshape(-1, 3)).as_matrix().reshape(a.shape + (3,))


def commanded_pose(goal) -> np.ndarray:
    """The file's goal (x, y, z m, roll, pitch, yaw rad) (..., 6) -> flange poses (..., 4, 4) mm."""
    g = np.asarray(goal, dtype=float)
    return xyzrpy_to_pose(np.concatenate([1000.0 * g[..., :3], g[..., 3:]], axis=-1))


def load_ipa(path=None, series: str = "C") -> IPAData:
    """Load one series of the UR10 laser-tracker data (mm, rad).

    Parameters
    ----------
    path : str or Path, optional
        Folder holding ``Series_A`` ... ``Series_D``; default
        ``$ROBOCAL_IPA_DATA`` or ``<project root>/../shared/data/ipa-robot-accuracy``.
    series : {"A", "B", "C", "D"}
        A: 11,910 grid poses (no tracker standard deviations); B: 1,495 joint
        configurations; C: 2,773 random poses; D: 632 ISO 9283 cube poses.

    Returns
    -------
    IPAData

    Raises
    ------
    FileNotFoundError
        The data is not there (the message says where to get it).
    FileFormatError
        (a ``ValueError``) a malformed or non-finite row, a duplicated or
        missing column, text that is not UTF-8 (names the file, the line and
        the column; see :func:`read_semicolon_csv`); for series B-D, a last
        line without a line break (a copy cut inside its last number).

    Warns
    -----
    UserWarning
        When the file holds another number of rows than the published
        series (:data:`SERIES_ROWS`): a copy cut at the end of a line, or
        with rows added or removed.

    Examples
    --------
    >>> d = load_ipa(series="C")     # doctest: +SKIP
    >>> len(d), d.position_std.shape # doctest: +SKIP
    (2773, (2773, 3))
    """
    file = series_file(path, series)
    header, values = read_semicolon_csv(file)
    _columns(header, values, JOINT_COLUMNS + GOAL_COLUMNS + POSITION_COLUMNS + ANGLE_COLUMNS
             + (TEMPERATURE_COLUMN, TIME_COLUMN), file)            # a foreign file: say so first
    if str(series).upper() in ENDS_WITH_NEWLINE:
        with open(file, "rb") as f:
            f.seek(-1, os.SEEK_END)
            if f.read(1) != b"\n":
                raise FileFormatError(file, "the last line has no line break, as the published "
                                            f"series {str(series).upper()} has: cut short (inside "
                                            "its last number?); get the data again",
                                      line=len(values) + 1)
    published = SERIES_ROWS[str(series).upper()]
    if len(values) != published:
        warnings.warn(f"{file}: {len(values)} data rows, but the published series "
                      f"{str(series).upper()} has {published}: a cut, edited or made-up copy "
                      f"(get the data from {REPOSITORY})", UserWarning, stacklevel=2)
    std_pos = _columns(header, values, STD_POSITION_COLUMNS, file, required=False)
    std_ang = _columns(header, values, STD_ANGLE_COLUMNS, file, required=False)
    return IPAData(
        series=str(series).upper(), path=file,
        q=_frozen(_columns(header, values, JOINT_COLUMNS, file)),
        measured_position=_frozen(_columns(header, values, POSITION_COLUMNS, file)),
        orientation=_frozen(intrinsic_xyz_to_rotation(
            np.deg2rad(_columns(header, values, ANGLE_COLUMNS, file)))),
        commanded=_frozen(commanded_pose(_columns(header, values, GOAL_COLUMNS, file))),
        temperature=_frozen(_columns(header, values, (TEMPERATURE_COLUMN,), file)[:, 0]),
        timestamp=_frozen(_columns(header, values, (TIME_COLUMN,), file)[:, 0]),
        position_std=_frozen(std_pos),
        orientation_std=_frozen(None if std_ang is None else np.deg2rad(std_ang)))
