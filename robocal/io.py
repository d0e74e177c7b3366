"""Files: a plain CSV format for your own robot's measurements, and saved calibration results.

Measurement CSV (read with :func:`read_measurements`, written with :func:`write_measurements`)
--------------------------------------------------------------------------------------------
One pose per row, comma-separated, ``.`` as the decimal mark, UTF-8::

    # robocal measurements: joints in deg, positions in mm
    q1,q2,q3,q4,q5,q6,x,y,z
    0.0,-90.0,90.0,0.0,45.0,0.0,1012.331,-3.207,655.914
    ...

* Lines starting with ``#`` are comments. One header row names the columns.
* ``q1`` ... ``qn``: the controller's joint values, all in the same unit,
  radians or degrees. The unit is *not* guessed: the reader and the writer
  take it as a required argument ``unit="rad"`` or ``unit="deg"``. A comment
  ``# ... joints in <unit> ...`` (as the writer puts first) is checked against it.
* ``x``, ``y``, ``z``: the measured position of the probe in the measuring
  device's frame, millimetres.
* Other columns (a timestamp, a temperature) are allowed and ignored.
* Empty, malformed or non-finite cells raise ``ValueError`` naming the file
  and the line.

Calibration results (:func:`save_result`, :func:`load_result`)
-------------------------------------------------------------
A result is written as readable JSON: a ``summary`` block for people (method,
robot, the identified errors by name, their uncertainties and the frames when
the method reports them, your own data summary) and a ``result`` block that
stores every public field of the result dataclass (any robocal dataclass:
:class:`robocal.CalibrationResult` and what it holds, and the networks of the
"nn" and "hybrid" results, layer by layer, :mod:`robocal.io_torch`) so that
:func:`load_result` rebuilds it. Arrays keep dtype and shape, NaN and
infinities are kept. An existing file is never overwritten unless
``overwrite=True``; the file is written to a temporary file and then renamed,
so a failure never leaves a half-written file or loses the one saved before.
Units: millimetres and radians.
"""
from __future__ import annotations

import csv
import dataclasses
import importlib
import io as _io
import json
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
import torch

from .io_torch import sequential_in, sequential_out
from .kinematics import as_real_array

FORMAT = "robocal.calibration_result"
VERSION = 1
UNITS = ("rad", "deg")


@dataclass(frozen=True, eq=False)
class Measurements:
    """Measured poses of a robot: q (N, n) rad, position (N, 3) mm, and the file read."""

    q: np.ndarray
    position: np.ndarray
    path: Path | None = None

    def __len__(self) -> int:
        return len(self.q)


def _check_unit(unit) -> str:
    if unit not in UNITS:
        raise ValueError(f"unit: expected 'rad' or 'deg' for the joint columns, got {unit!r}")
    return unit


def _joint_columns(header, file) -> list:
    joints = []
    while f"q{len(joints) + 1}" in header:
        joints.append(header.index(f"q{len(joints) + 1}"))
    missing = [c for c in ("x", "y", "z") if c not in header]
    if not joints or missing:
        raise ValueError(f"{file}: header must name joint columns q1..qn and x, y, z (mm); "
                         f"got {header}")
    return joints + [header.index(c) for c in ("x", "y", "z")]


def _declared_unit(comments, unit, file):
    for line in comments:
        m = re.search(r"joints in (\w+)", line)
        if m and m.group(1) in UNITS and m.group(1) != unit:
            raise ValueError(f"{file}: the file says joints in {m.group(1)}, but unit={unit!r}")


def _number(cell, lineno, name, file) -> float:
    try:
        v = float(cell)
    except ValueError:
        raise ValueError(f"{file}, line {lineno}, column {name!r}: not a number: {cell!r}") from None
    if not np.isfinite(v):
        raise ValueError(f"{file}, line {lineno}, column {name!r}: non-finite value {v}")
    return v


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
    """
    unit, file = _check_unit(unit), Path(path)
    rows, comments, header, cols = [], [], None, None
    for lineno, line in enumerate(file.read_text(encoding="utf-8-sig").splitlines(), start=1):
        if line.lstrip().startswith("#") or not line.strip():
            comments += [line] if line.strip() else []
            continue
        cells = [c.strip() for c in next(csv.reader([line]))]
        if header is None:
            header, cols = cells, _joint_columns(cells, file)
            continue
        if len(cells) != len(header):
            raise ValueError(f"{file}, line {lineno}: expected {len(header)} comma-separated "
                             f"cells, found {len(cells)}")
        rows.append([_number(cells[c], lineno, header[c], file) for c in cols])
    if header is None or not rows:
        raise ValueError(f"{file}: no {'header' if header is None else 'data'} rows "
                         "(expected a header q1..qn,x,y,z and one pose per row)")
    _declared_unit(comments, unit, file)
    values = np.array(rows)
    q = values[:, :-3] if unit == "rad" else np.deg2rad(values[:, :-3])
    return Measurements(q, values[:, -3:], file)


def write_measurements(path, q, position, unit, overwrite=False) -> Path:
    """Write poses as a measurement CSV (format in the module docstring), atomically.

    Parameters
    ----------
    path : str or Path
    q : (N, n) array, rad
    position : (N, 3) array, mm
    unit : {"rad", "deg"}
        Unit the joint columns are written in (q itself is always rad).
    overwrite : bool
        Replace an existing file (default: refuse with ``FileExistsError``).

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
    position = as_real_array(position, "position", "positions (N, 3) in mm")
    if q.ndim != 2 or len(q) == 0:
        raise ValueError(f"q: expected joint values of shape (N, n) in rad, N >= 1, "
                         f"got shape {q.shape}")
    if position.shape != (len(q), 3):
        raise ValueError(f"position: expected positions of shape ({len(q)}, 3) in mm "
                         f"(N, 3) matching q, got shape {position.shape}")
    for name, x in (("q", q), ("position", position)):
        bad = np.flatnonzero(~np.isfinite(x).all(axis=1))
        if bad.size:
            raise ValueError(f"{name}: NaN/inf in rows {bad[:10].tolist()}")
    joints = q if unit == "rad" else np.rad2deg(q)
    buf = _io.StringIO()
    buf.write(f"# robocal measurements: joints in {unit}, positions in mm\n")
    buf.write(",".join([f"q{i + 1}" for i in range(q.shape[1])] + ["x", "y", "z"]) + "\n")
    for row in np.hstack([joints, position]):
        buf.write(",".join(repr(float(v)) for v in row) + "\n")
    return atomic_write(path, buf.getvalue(), overwrite)


def atomic_write(path, text: str, overwrite=False) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename.

    Without ``overwrite`` an existing ``path`` raises ``FileExistsError`` (and
    stays untouched); on any failure the temporary file is removed.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path}: exists; pass overwrite=True to replace it")
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        if overwrite:
            os.replace(tmp, path)
        else:
            _link_new(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _link_new(tmp, path):
    """Move ``tmp`` to ``path`` only if ``path`` does not exist (atomic where links work)."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise FileExistsError(f"{path}: exists; pass overwrite=True to replace it") from None
    except OSError:          # no hard links on this file system
        if os.path.exists(path):
            raise FileExistsError(f"{path}: exists; pass overwrite=True to replace it") from None
        os.replace(tmp, path)


# --------------------------------------------------------------------------- results
def _float_out(v: float):
    return v if np.isfinite(v) else {"__float__": repr(v)}


def _array_out(a: np.ndarray, where):
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{where}: cannot save an array of dtype {a.dtype}")
    values = a.astype(float) if a.dtype.kind == "f" else a
    flat = [_float_out(float(v)) if a.dtype.kind == "f" else v.item() for v in values.ravel()]
    return {"__ndarray__": flat, "dtype": str(a.dtype), "shape": list(a.shape)}


def encode(obj, where="result"):
    """Python/numpy/robocal-dataclass value -> JSON-ready value (see :func:`decode`)."""
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _float_out(float(obj))
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return _array_out(obj, where)
    if isinstance(obj, Path):
        return {"__path__": str(obj)}
    if isinstance(obj, (dict, MappingProxyType)):
        if all(isinstance(k, str) and not k.startswith("__") for k in obj):
            return {k: encode(v, f"{where}[{k!r}]") for k, v in obj.items()}
        return {"__items__": [[encode(k, where), encode(v, f"{where}[{k!r}]")]
                              for k, v in obj.items()]}
    if isinstance(obj, (list, tuple)):
        items = [encode(v, f"{where}[{i}]") for i, v in enumerate(obj)]
        return items if isinstance(obj, list) else {"__tuple__": items}
    if isinstance(obj, torch.nn.Sequential):
        return sequential_out(obj, where, _array_out)
    if dataclasses.is_dataclass(obj) and type(obj).__module__.startswith("robocal."):
        cls = type(obj)
        return {"__dataclass__": f"{cls.__module__}.{cls.__qualname__}",
                "fields": {f.name: encode(getattr(obj, f.name), f"{where}.{f.name}")
                           for f in dataclasses.fields(obj) if f.init}}
    raise ValueError(f"{where}: cannot save a value of type {type(obj).__module__}."
                     f"{type(obj).__qualname__}")


def _dataclass_in(spec: str):
    module, _, name = spec.rpartition(".")
    if not module.startswith("robocal."):
        raise ValueError(f"refusing to rebuild {spec!r}: only robocal classes are loaded")
    cls = getattr(importlib.import_module(module), name, None)
    if cls is None or not dataclasses.is_dataclass(cls):
        raise ValueError(f"{spec!r} is not a robocal dataclass in this version of robocal")
    return cls


def decode(obj):
    """Inverse of :func:`encode`."""
    if isinstance(obj, list):
        return [decode(v) for v in obj]
    if not isinstance(obj, dict):
        return obj
    if "__float__" in obj:
        return float(obj["__float__"])
    if "__ndarray__" in obj:
        flat = [decode(v) for v in obj["__ndarray__"]]
        return np.array(flat, dtype=obj["dtype"]).reshape(obj["shape"])
    if "__path__" in obj:
        return Path(obj["__path__"])
    if "__items__" in obj:
        return {_hashable(decode(k)): decode(v) for k, v in obj["__items__"]}
    if "__tuple__" in obj:
        return tuple(decode(v) for v in obj["__tuple__"])
    if "__torch_sequential__" in obj:
        return sequential_in(obj["__torch_sequential__"], decode)
    if "__dataclass__" in obj:
        cls = _dataclass_in(obj["__dataclass__"])
        names = {f.name for f in dataclasses.fields(cls) if f.init}
        return cls(**{k: decode(v) for k, v in obj["fields"].items() if k in names})
    if any(k.startswith("__") for k in obj):
        raise ValueError(f"unknown stored object with keys {sorted(obj)}")
    return {k: decode(v) for k, v in obj.items()}


def _hashable(k):
    return tuple(k) if isinstance(k, list) else k


def plain(obj):
    """Any value -> plain JSON values for people: arrays as lists, NaN/inf as None."""
    if isinstance(obj, (dict, MappingProxyType)):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [plain(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj if obj is None or isinstance(obj, str) else str(obj)


def _summary(result, data) -> dict:
    """The human-readable block: method, robot, named errors, uncertainties, frames, data."""
    out = {"method": getattr(result, "method", None), "type": type(result).__name__}
    robot = getattr(result, "robot", None)
    if robot is not None:
        out["robot"] = {"name": robot.name, "n_joints": robot.n_joints}
    geometric = getattr(result, "parametric", result)       # a hybrid's LM step
    errors = getattr(geometric, "errors", None)
    if errors is not None and robot is not None:
        from .kinematics import error_names
        out["errors_rad_mm"] = dict(zip(error_names(robot.n_joints),
                                        np.asarray(errors, float).ravel().tolist()))
    for name in ("train_mse", "seconds"):
        try:
            out[name] = float(getattr(result, name))
        except (AttributeError, KeyError, IndexError, TypeError, ValueError):
            pass
    info = getattr(geometric, "info", {}) or {}
    if "harmonics" in (getattr(result, "info", {}) or {}):
        out["joint_map_harmonics"] = int(result.info["harmonics"])
    if "std" in info:
        out["uncertainties_rad_mm"] = info["std"]
    for key in ("base", "tool"):
        if key in info:
            out[f"{key}_mm"] = np.asarray(info[key], float).tolist()
    if data is not None:
        out["data"] = data
    return out


def save_result(result, path, overwrite=False, data=None) -> Path:
    """Save a calibration result (any robocal result dataclass) as readable JSON.

    Parameters
    ----------
    result : CalibrationResult or another robocal dataclass
    path : str or Path
    overwrite : bool
        Replace an existing file (default: ``FileExistsError``, file untouched).
    data : dict, optional
        Your summary of the data (e.g. ``{"series": "C", "n_train": 2218}``),
        stored in the summary block (JSON values only).

    Returns
    -------
    Path of the written file.
    """
    if not dataclasses.is_dataclass(result) or isinstance(result, type):
        raise ValueError(f"result: expected a robocal result dataclass, got {type(result).__name__}")
    doc = {"format": FORMAT, "version": VERSION,
           "summary": plain(_summary(result, data)),
           "result": encode(result)}
    return atomic_write(path, json.dumps(doc, indent=1, allow_nan=False) + "\n", overwrite)


def load_result(path):
    """Load a result written by :func:`save_result`; returns the rebuilt dataclass."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not a robocal result file (invalid JSON: {e})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"{path}: not a robocal result file (format {FORMAT!r} expected)")
    if doc.get("version", 0) > VERSION:
        raise ValueError(f"{path}: written by a newer robocal (version {doc['version']})")
    return decode(doc["result"])
