"""Files: a plain CSV format for your own robot's measurements, and saved calibration results.

Measurement CSV (read with :func:`read_measurements`, written with :func:`write_measurements`)
--------------------------------------------------------------------------------------------
One pose per row, comma-separated, ``.`` as the decimal mark, UTF-8::

    # robocal measurements: joints in deg, positions in mm
    q1,q2,q3,q4,q5,q6,x,y,z
    0.0,-90.0,90.0,0.0,45.0,0.0,1012.331,-3.207,655.914
    ...
    # end: 60 rows

* Lines starting with ``#`` are comments. One header row names the columns,
  each once (a duplicated or unnamed column is an error).
* ``q1`` ... ``qn``: the controller's joint values, all in the same unit,
  radians or degrees, numbered from 1 without gaps (``q1,q2,q4`` is refused
  naming ``q3``). The unit is *not* guessed: the reader and the writer
  take it as a required argument ``unit="rad"`` or ``unit="deg"``. A comment
  ``# ... joints in <unit> ...`` (as the writer puts first) is checked against it.
* ``x``, ``y``, ``z``: the measured position of the probe in the measuring
  device's frame, millimetres.
* Other columns (a timestamp, a temperature) are allowed and ignored.
* Cells are plain decimal numbers (``-12.5``, ``1e-3``; ASCII digits, at
  least one digit after a ``.``): empty, malformed (``12.``, ``1_000``) or
  non-finite cells raise :class:`robocal.FileFormatError` (a ``ValueError``)
  naming the file, the line and the column; so do bytes that are not UTF-8.
* The writer ends the file with ``# end: N rows``. A file that starts with
  the writer's first line must end with that line, and N must be the number
  of data rows: so a file written by robocal that is cut at any byte, or that
  lost or gained rows, is refused. After editing such a file by hand, correct
  or delete the end line (and then the first line too).
* A hand-written file without an end line may lack the final newline. What a
  cut leaves in its last row is refused where it shows -- a row with fewer
  cells, an empty last cell, a fragment that is not a number (``-``,
  ``12.``, ``4e``) -- but a cut at the end of a line or inside the last number
  that keeps a digit after the ``.`` leaves a valid file and cannot be seen:
  write the end line (as :func:`write_measurements` does) to rule that out.

Calibration results (:func:`save_result`, :func:`load_result`)
-------------------------------------------------------------
A result is written as readable JSON: a ``summary`` block for people (method,
robot, the identified errors by name, their uncertainties and the frames when
the method reports them, your own data summary) and a ``result`` block that
stores every public field of the result dataclass (any robocal dataclass:
:class:`robocal.CalibrationResult` and what it holds, and the networks of the
"nn" and "hybrid" results, layer by layer, :mod:`robocal.nn.serialize`) so that
:func:`load_result` rebuilds it. Arrays keep dtype and shape, NaN and
infinities are kept. An existing file is never overwritten unless
``overwrite=True``; the file is written to a temporary file and then renamed,
so a failure never leaves a half-written file or loses the one saved before.
New files get the usual mode (0666 less the umask). A damaged or tampered
result file is refused with a :class:`robocal.FileFormatError` naming the
file and the field, ``not a robocal result (field result.errors): ...``:
missing, unknown or wrongly typed fields, arrays whose dtype or shape do not
fit (``errors`` must be (n, 4) for a robot of n joints), networks whose
layers do not chain, nesting deeper than :data:`MAX_DEPTH`, a result that
cannot predict. Units: millimetres and radians.
"""
from __future__ import annotations

import contextvars
import dataclasses
import importlib
import json
import types
import typing
from pathlib import Path
from types import MappingProxyType

import numpy as np
import torch

from ..filecheck import FileFormatError, atomic_write, read_text
from ..nn.serialize import sequential_in, sequential_out

FORMAT = "robocal.calibration_result"
#: Version 2 names saved classes by their stable names (:data:`SAVED_TYPES`); version 1 files
#: (robocal 0.1) named them by module path, and still load. Version 3: a
#: :class:`robocal.CalibrationResult`'s ``nominal`` is the framed nominal table (the result
#: contract); in older files it is the unframed robot passed in, and loading frames it
#: (:func:`robocal.calibration.results.legacy_framed_nominal`).
VERSION = 3

#: Fields renamed since a file could hold them: class name -> {old field: new field}.
#: A stored old name is read as the new one (files of every version).
RENAMED_FIELDS = MappingProxyType({
    "NNCalibrationResult": MappingProxyType({"target": "output"}),
    "TrainingHistory": MappingProxyType({"val_mse": "val_mse_axis_mm2",
                                         "train_mse": "train_mse_axis_mm2",
                                         "holdout_mse": "holdout_mse_axis_mm2"}),
})

_READING_VERSION = contextvars.ContextVar("robocal_result_version", default=VERSION)

#: Stable name of every class a result file may hold -> where the class lives now. A file
#: stores the stable name, so moving a module never breaks a saved file: only this table
#: changes. Version-1 files stored ``robocal.<module>.<Class>``; the class name is looked up
#: here, whatever the module was.
SAVED_TYPES = MappingProxyType({
    "CalibrationResult": "robocal.calibration.results",
    "NNCalibrationResult": "robocal.calibration.nonparametric",
    "HybridCalibrationResult": "robocal.calibration.hybrid",
    "HarmonicsChoice": "robocal.calibration.hybrid",
    "NetworkChoice": "robocal.calibration.hybrid",
    "IdentifiedParameters": "robocal.calibration.geometric",
    "RidgeChoice": "robocal.calibration.geometric",
    "FrameFit": "robocal.calibration.frames",
    "Identifiability": "robocal.calibration.identification",
    "JointMap": "robocal.calibration.joint_maps",
    "AccuracyReport": "robocal.calibration.report",
    "Fit": "robocal.calibration.problem",
    "SerialRobot": "robocal.kinematics.serial",
    "ArticulatedPlanarRobot": "robocal.kinematics.planar",
    "LinearPlanarRobot": "robocal.kinematics.planar",
    "PlanarData": "robocal.kinematics.planar",
    "Dataset": "robocal.data.simulation",
    "Measurements": "robocal.data.measurements",
    "GAOptions": "robocal.ga.algorithm",
    "GAResult": "robocal.ga.algorithm",
    "NetworkConfig": "robocal.nn.mlp",
    "Normalizer": "robocal.nn.mlp",
    "TrainedNetwork": "robocal.nn.mlp",
    "TrainingHistory": "robocal.nn.mlp",
    "SearchSpace": "robocal.nn.search",
    "SearchResult": "robocal.nn.search",
    "SequenceModel": "robocal.nn.sequence",
    "GaussianProcess": "robocal.nn.gp",
})


#: Stable names of earlier versions -> today's: the cross-validated hybrid's own result type
#: became the one hybrid result type.
RENAMED_TYPES = MappingProxyType({"MappedCalibrationResult": "HybridCalibrationResult"})


def saved_type(name: str):
    """The class saved under the stable ``name`` (see :data:`SAVED_TYPES`, and
    :data:`RENAMED_TYPES` for names of earlier versions), or None."""
    name = RENAMED_TYPES.get(name, name)
    module = SAVED_TYPES.get(name)
    if module is None:
        return None
    cls = getattr(importlib.import_module(module), name, None)
    return cls if isinstance(cls, type) and dataclasses.is_dataclass(cls) else None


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
        if saved_type(cls.__name__) is not cls:
            raise ValueError(f"{where}: cannot save a {cls.__name__}: it is not a saved type "
                             f"(robocal.calibration.persistence.SAVED_TYPES)")
        return {"__dataclass__": cls.__name__,
                "fields": {f.name: encode(getattr(obj, f.name), f"{where}.{f.name}")
                           for f in dataclasses.fields(obj) if f.init}}
    raise ValueError(f"{where}: cannot save a value of type {type(obj).__module__}."
                     f"{type(obj).__qualname__}")


class _Bad(Exception):
    """A stored value that is not what robocal writes (``where``: its field path)."""

    def __init__(self, where: str, message: str):
        super().__init__(message)
        self.where, self.message = where, message


MAX_DEPTH = 64   # deepest nesting of stored values robocal accepts (it writes about 10)


def _dataclass_in(spec, where="result"):
    if not isinstance(spec, str):
        raise _Bad(where, f"class name: expected a string, got {_kind(spec)}")
    module, _, name = spec.rpartition(".")
    if module and not module.startswith("robocal."):     # version 1: robocal.<module>.<Class>
        raise _Bad(where, f"refusing to rebuild {spec!r}: only robocal classes are loaded")
    cls = saved_type(name)
    if cls is None:
        raise _Bad(where, f"{spec!r} is not a robocal dataclass in this version of robocal "
                          f"(saved types: {', '.join(sorted(SAVED_TYPES))})")
    return cls


def _kind(v) -> str:
    return "null" if v is None else type(v).__name__


def decode(obj, where="result"):
    """Inverse of :func:`encode`.

    Raises ``ValueError`` ("not a robocal result (field ...)") naming the
    field path of anything :func:`encode` does not write: unknown markers,
    arrays whose values, dtype or shape do not agree, nesting deeper than
    :data:`MAX_DEPTH`, dataclass fields missing, unknown or of the wrong type.
    """
    try:
        return _decode(obj, where, 0)
    except _Bad as e:
        raise ValueError(f"not a robocal result (field {e.where}): {e.message}") from None


def _only(obj: dict, keys: set, where: str):
    extra = sorted(set(obj) - keys)
    if extra:
        raise _Bad(where, f"unexpected keys {extra} beside {sorted(keys)}")


def _float_in(v, where) -> float:
    if not isinstance(v, str) or v not in ("nan", "inf", "-inf"):
        raise _Bad(where, f"stored float: expected 'nan', 'inf' or '-inf', got {v!r}")
    return float(v)


def _array_in(obj: dict, where: str) -> np.ndarray:
    _only(obj, {"__ndarray__", "dtype", "shape"}, where)
    flat, dtype, shape = obj["__ndarray__"], obj.get("dtype"), obj.get("shape")
    try:
        dt = np.dtype(dtype) if isinstance(dtype, str) else None
    except TypeError:
        dt = None
    if dt is None or dt.kind not in "biuf":
        raise _Bad(where, f"array dtype: expected a numeric dtype name like 'float64', "
                          f"got {dtype!r}")
    if not isinstance(shape, list) or not all(isinstance(n, int) and not isinstance(n, bool)
                                              and n >= 0 for n in shape):
        raise _Bad(where, f"array shape: expected a list of sizes >= 0, got {shape!r}")
    if not isinstance(flat, list) or len(flat) != int(np.prod(shape, dtype=object)):
        raise _Bad(where, f"array values: expected a list of {int(np.prod(shape, dtype=object))} "
                          f"values for shape {tuple(shape)}, got "
                          f"{len(flat) if isinstance(flat, list) else _kind(flat)}")
    values = []
    for i, v in enumerate(flat):
        if dt.kind == "f" and isinstance(v, dict) and set(v) == {"__float__"}:
            v = _float_in(v["__float__"], f"{where}[{i}]")
        ok = isinstance(v, bool) if dt.kind == "b" else \
            isinstance(v, int) and not isinstance(v, bool) if dt.kind in "iu" else \
            isinstance(v, (int, float)) and not isinstance(v, bool)
        if not ok:
            raise _Bad(where, f"array value {i}: expected a number of dtype {dt}, got {v!r}")
        values.append(v)
    try:
        return np.array(values, dtype=dt).reshape(shape)
    except (OverflowError, ValueError) as e:
        raise _Bad(where, f"array values do not fit dtype {dt}: {e}") from None


def _decode(obj, where, depth):
    if depth > MAX_DEPTH:
        raise _Bad(where, f"nested more than {MAX_DEPTH} levels deep")
    if isinstance(obj, list):
        return [_decode(v, f"{where}[{i}]", depth + 1) for i, v in enumerate(obj)]
    if not isinstance(obj, dict):
        return obj
    if "__float__" in obj:
        _only(obj, {"__float__"}, where)
        return _float_in(obj["__float__"], where)
    if "__ndarray__" in obj:
        return _array_in(obj, where)
    if "__path__" in obj:
        _only(obj, {"__path__"}, where)
        if not isinstance(obj["__path__"], str):
            raise _Bad(where, f"stored path: expected a string, got {_kind(obj['__path__'])}")
        return Path(obj["__path__"])
    if "__items__" in obj:
        _only(obj, {"__items__"}, where)
        items = obj["__items__"]
        if not isinstance(items, list) or not all(isinstance(kv, list) and len(kv) == 2
                                                  for kv in items):
            raise _Bad(where, "stored mapping: expected a list of [key, value] pairs")
        out = {}
        for i, (k, v) in enumerate(items):
            key = _hashable(_decode(k, f"{where}[{i}]", depth + 1))
            try:
                hash(key)
            except TypeError:
                raise _Bad(f"{where}[{i}]", f"stored mapping key of type {_kind(key)} "
                                            "cannot be a key") from None
            out[key] = _decode(v, f"{where}[{key!r}]", depth + 1)
        return out
    if "__tuple__" in obj:
        _only(obj, {"__tuple__"}, where)
        if not isinstance(obj["__tuple__"], list):
            raise _Bad(where, f"stored tuple: expected a list, got {_kind(obj['__tuple__'])}")
        return tuple(_decode(v, f"{where}[{i}]", depth + 1)
                     for i, v in enumerate(obj["__tuple__"]))
    if "__torch_sequential__" in obj:
        _only(obj, {"__torch_sequential__"}, where)
        try:
            return sequential_in(obj["__torch_sequential__"],
                                 lambda a: _decode(a, where, depth + 2))
        except (ValueError, TypeError, RuntimeError) as e:
            raise _Bad(where, str(e)) from None
    if "__dataclass__" in obj:
        return _dataclass_value(obj, where, depth)
    if any(isinstance(k, str) and k.startswith("__") for k in obj):
        raise _Bad(where, f"unknown stored object with keys {sorted(obj)}")
    return {k: _decode(v, f"{where}[{k!r}]", depth + 1) for k, v in obj.items()}


def _dataclass_value(obj, where, depth):
    _only(obj, {"__dataclass__", "fields"}, where)
    cls = _dataclass_in(obj["__dataclass__"], where)
    stored = obj.get("fields")
    if not isinstance(stored, dict):
        raise _Bad(where, f"{cls.__name__}: expected a dict of fields, got {_kind(stored)}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    renamed = RENAMED_FIELDS.get(cls.__name__, {})
    if any(old in stored for old in renamed):
        clash = [new for old, new in renamed.items() if old in stored and new in stored]
        if clash:
            raise _Bad(f"{where}.{clash[0]}", "stored under both its old and its new name")
        stored = {renamed.get(k, k): v for k, v in stored.items()}
    unknown = sorted(set(stored) - set(fields))
    if unknown:
        raise _Bad(f"{where}.{unknown[0]}", f"{cls.__name__} has no field {unknown[0]!r}")
    missing = [n for n, f in fields.items() if n not in stored
               and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    if missing:
        raise _Bad(f"{where}.{missing[0]}", f"missing (a {cls.__name__} needs {missing})")
    hints = _hints(cls)
    values = {}
    for name, v in stored.items():
        value = _decode(v, f"{where}.{name}", depth + 1)
        hint = hints.get(name)
        if hint is not None and not _type_ok(value, hint) and not (
                value is None and fields[name].default is None):
            raise _Bad(f"{where}.{name}", f"expected {_hint_name(hint)}, got {_kind(value)}")
        values[name] = value
    try:
        out = cls(**values)
    except (ValueError, TypeError, IndexError, KeyError, AttributeError) as e:
        raise _Bad(where, f"cannot rebuild {cls.__name__}: {e}") from None
    _check_value(out, where)
    return _upgrade(out, where)


def _upgrade(obj, where):
    """A value of an older file in today's meaning (see :data:`VERSION`)."""
    from .results import CalibrationResult, legacy_framed_nominal
    if isinstance(obj, CalibrationResult) and _READING_VERSION.get() < 3:
        try:
            return dataclasses.replace(obj, nominal=legacy_framed_nominal(obj))
        except (ValueError, TypeError, KeyError, AttributeError) as e:
            raise _Bad(f"{where}.nominal", f"cannot frame the nominal robot: {e}") from None
    return obj


_HINTS = {}


def _hints(cls) -> dict:
    if cls not in _HINTS:
        try:
            _HINTS[cls] = typing.get_type_hints(cls)
        except Exception:            # noqa: BLE001 -- resolve field by field instead
            space = vars(importlib.import_module(cls.__module__))
            hints = {}
            for f in dataclasses.fields(cls):
                try:
                    hints[f.name] = eval(f.type, space) if isinstance(f.type, str) else f.type
                except Exception:    # noqa: BLE001 -- an annotation not resolvable: unchecked
                    pass
            _HINTS[cls] = hints
    return _HINTS[cls]


def _type_ok(value, hint) -> bool:
    if hint is typing.Any or hint is object:
        return True
    origin = typing.get_origin(hint)
    if origin is typing.Union or origin is types.UnionType:
        return any(_type_ok(value, h) for h in typing.get_args(hint))
    if hint is type(None):
        return value is None
    hint = origin if origin is not None else hint
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint in (dict, typing.Mapping):
        return isinstance(value, (dict, MappingProxyType))
    return isinstance(value, hint) if isinstance(hint, type) else True


def _hint_name(hint) -> str:
    return getattr(hint, "__name__", None) or str(hint).replace("typing.", "")


def _shape(where, a, shape, what, kinds="f"):
    if not isinstance(a, np.ndarray) or a.dtype.kind not in kinds or a.shape != shape:
        got = f"shape {a.shape} of dtype {a.dtype}" if isinstance(a, np.ndarray) else _kind(a)
        raise _Bad(where, f"expected {what} of shape {shape}, got {got}")


_INT, _STR, _BOOL = (int,), (str,), (bool,)
#: types of the ``info`` entries robocal writes (checked where present; others are free)
_INFO = {"nfev": _INT, "njev": _INT, "status": _INT, "refine": _INT, "generations": _INT,
         "evaluations": _INT, "n_inputs": _INT, "n_train": _INT, "n_holdout": _INT,
         "best_epoch": _INT, "harmonics": _INT, "message": _STR, "stop_reason": _STR,
         "n_val": _INT, "train_mse": (float,),
         "encoding": _STR, "inputs": _STR, "model_informed": _BOOL, "lm": (dict,),
         "nn": (dict,), "std": (dict,), "frames_given": (dict,), "genes": (np.ndarray,),
         "outliers": (np.ndarray,)}


def _check_history(h, where, n_info=None):
    if "train_mse" not in h:
        raise _Bad(f"{where}['train_mse']", "missing (every result records its training MSE)")
    for key, v in h.items():
        if isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) and
                                                not isinstance(x, bool) for x in v):
            v = np.array(v, dtype=float)
        if not isinstance(key, str) or not isinstance(v, np.ndarray) or v.ndim != 1 or \
                v.dtype.kind not in "fiu" or len(v) == 0:
            raise _Bad(f"{where}[{key!r}]", f"expected a non-empty 1-D float array, got "
                                            f"{getattr(v, 'shape', _kind(v))}")
    lengths = {k: len(h[k]) for k in ("train_mse", "val_mse", "seconds") if k in h}
    if len(set(lengths.values())) > 1:
        raise _Bad(where, f"train_mse, val_mse and seconds differ in length: {lengths}")


def _check_info(info, where, cls_name, tool_pose=False):
    from ..nn.mlp import NetworkConfig
    from .frames import FrameFit
    for key, kinds in _INFO.items():
        if key in info:
            v = info[key]
            if not isinstance(v, kinds) or (kinds is _INT and isinstance(v, bool)):
                raise _Bad(f"{where}[{key!r}]", f"expected {kinds[0].__name__}, got {_kind(v)}")
    for key, cls in (("frames", FrameFit), ("config", NetworkConfig)):
        if key in info and not isinstance(info[key], cls):
            raise _Bad(f"{where}[{key!r}]", f"expected a {cls.__name__}, got {_kind(info[key])}")
    if "base" in info:
        _shape(f"{where}['base']", info["base"], (4, 4), "a rigid transform (mm)")
    if "tool" in info:
        if tool_pose:
            _shape(f"{where}['tool']", info["tool"], (4, 4), "a rigid transform (mm)")
        else:
            _shape(f"{where}['tool']", info["tool"], (3,), "a probe offset (mm)")
    if "std" in info and not all(isinstance(k, str) and isinstance(v, (int, float))
                                 and not isinstance(v, bool) for k, v in info["std"].items()):
        raise _Bad(f"{where}['std']", "expected parameter names -> numbers")


def _strings(v, where, what="a list of strings", kind=list):
    if not isinstance(v, kind) or not all(isinstance(x, str) for x in v):
        raise _Bad(where, f"expected {what}")


def _check_value(obj, where):
    """Checks across fields that a type check cannot see (shapes that must agree)."""
    from .frames import FrameFit
    from .geometric import IdentifiedParameters, RidgeChoice
    from .hybrid import HarmonicsChoice, HybridCalibrationResult, NetworkChoice
    from .identification import Identifiability
    from .joint_maps import JointMap
    from .nonparametric import NNCalibrationResult
    from .results import CalibrationResult
    if isinstance(obj, CalibrationResult):
        n = obj.robot.n_joints
        if obj.nominal.n_joints != n:
            raise _Bad(f"{where}.nominal", f"{obj.nominal.n_joints} joints, the robot has {n}")
        _shape(f"{where}.errors", obj.errors, (n, 4), f"MDH errors for a robot of {n} joints")
        if not np.isfinite(obj.errors).all():
            raise _Bad(f"{where}.errors", "NaN/inf values")
        if obj.method not in TABLE_RESULT_METHODS:
            raise _Bad(f"{where}.method", f"expected one of {list(TABLE_RESULT_METHODS)} for a "
                                          f"CalibrationResult, got {obj.method!r}")
        gap = np.abs(obj.robot.mdh - (obj.nominal.mdh + obj.errors)).max()
        if not gap <= 1e-9 * (1.0 + np.abs(obj.robot.mdh).max()):
            raise _Bad(f"{where}.errors", f"the table does not match the robot: robot.mdh differs "
                                          f"from nominal.mdh + errors by up to {gap:.3g} (rad/mm)")
        ident = obj.identifiability
        m = 4 * n
        if not isinstance(ident.names, list) or len(ident.names) != m:
            raise _Bad(f"{where}.identifiability.names", f"expected {m} parameter names")
        _shape(f"{where}.identifiability.free", ident.free, (m,), "a bool mask", "b")
        _shape(f"{where}.identifiability.singular_values", ident.singular_values, (m,),
               "singular values")
        if ident.absorb is not None:
            _shape(f"{where}.identifiability.absorb", ident.absorb, (m, m), "a matrix")
        if not isinstance(ident.basis, np.ndarray) or ident.basis.ndim != 2 or \
                ident.basis.shape[0] != m:
            raise _Bad(f"{where}.identifiability.basis", f"expected shape ({m}, rank)")
        _shape(f"{where}.identifiability.raw_singular_values", ident.raw_singular_values, (m,),
               "singular values")
        w = f"{where}.identifiability"
        _strings(ident.names, f"{w}.names")
        if not 0 <= ident.rank <= m:
            raise _Bad(f"{w}.rank", f"expected 0..{m}, got {ident.rank}")
        if not all(isinstance(k, str) and isinstance(v, str)
                   for k, v in ident.combinations.items()):
            raise _Bad(f"{w}.combinations", "expected parameter names -> strings")
        if not all(isinstance(d, dict) and all(isinstance(k, str) and isinstance(v, (int, float))
                                               and not isinstance(v, bool) for k, v in d.items())
                   for d in ident.null_directions):
            raise _Bad(f"{w}.null_directions", "expected a list of {name: coefficient}")
        _strings(obj.parameters, f"{where}.parameters", "a tuple of names", tuple)
        _check_history(obj.history, f"{where}.history")
        geometric = obj.method == "geometric"
        _check_info(obj.info, f"{where}.info", "CalibrationResult", tool_pose=geometric)
        if geometric:
            _check_geometric_info(obj.info, f"{where}.info", n)
    elif isinstance(obj, Identifiability):
        pass                          # checked with its CalibrationResult (which knows n)
    elif isinstance(obj, NNCalibrationResult):
        from ..nn.mlp import TrainedNetwork
        if not isinstance(obj.network, TrainedNetwork):
            raise _Bad(f"{where}.network", f"expected a TrainedNetwork, got {_kind(obj.network)}")
        n = obj.robot.n_joints
        if not all(isinstance(j, int) and not isinstance(j, bool) and 0 <= j < n
                   for j in obj.joints):
            raise _Bad(f"{where}.joints", f"expected joint indices 0..{n - 1}, got {obj.joints}")
        from .nonparametric import INPUTS as NN_INPUTS
        from .nonparametric import OUTPUTS as NN_OUTPUTS
        if obj.inputs not in NN_INPUTS or obj.output not in NN_OUTPUTS:
            raise _Bad(f"{where}.inputs", f"expected inputs in {sorted(NN_INPUTS)} and output "
                                          f"in {sorted(NN_OUTPUTS)}, got {obj.inputs!r}, "
                                          f"{obj.output!r}")
        _check_history(obj.history, f"{where}.history")
        _check_info(obj.info, f"{where}.info", "NNCalibrationResult")
        if not -len(obj.history["train_mse"]) <= obj.info.get("best_epoch", -1) < \
                len(obj.history["train_mse"]):
            raise _Bad(f"{where}.info['best_epoch']", f"expected an epoch of the "
                                                      f"{len(obj.history['train_mse'])} run")
    elif isinstance(obj, HybridCalibrationResult):
        _check_hybrid(obj, where)
    elif isinstance(obj, HarmonicsChoice):
        _check_harmonics_choice(obj, where)
    elif isinstance(obj, NetworkChoice):
        _check_network_choice(obj, where)
    elif isinstance(obj, RidgeChoice):
        k = len(obj.candidates) if isinstance(obj.candidates, np.ndarray) else -1
        _shape(f"{where}.candidates", obj.candidates, (k,), "ridge strengths")
        _shape(f"{where}.cv_mse", obj.cv_mse, (k,), "one held-out MSE (mm^2) per candidate")
        if obj.pose_errors is not None and (not isinstance(obj.pose_errors, np.ndarray)
                                            or obj.pose_errors.ndim != 2
                                            or obj.pose_errors.shape[1] != k):
            raise _Bad(f"{where}.pose_errors", f"expected (N, {k}) squared errors (mm^2)")
        if obj.rule not in ("min", "significant", "trimmed"):
            raise _Bad(f"{where}.rule", f"expected 'trimmed', 'min' or 'significant', got {obj.rule!r}")
    elif isinstance(obj, IdentifiedParameters):
        m = len(obj.names)
        _strings(obj.names, f"{where}.names", "a tuple of names", tuple)
        _shape(f"{where}.resolution", obj.resolution, (m,), "one resolution per parameter")
        if not isinstance(obj.singular_values, np.ndarray) or obj.singular_values.ndim != 1 \
                or not 0 <= obj.rank <= len(obj.singular_values) or obj.n_parameters > m:
            raise _Bad(f"{where}.singular_values", f"expected a 1-D array of at least rank "
                                                   f"{obj.rank} values, at most {m}")
        if not isinstance(obj.status, dict) or set(obj.status) != set(obj.names) or \
                not all(isinstance(v, str) for v in obj.status.values()):
            raise _Bad(f"{where}.status", "expected parameter name -> status for every name")
    elif isinstance(obj, JointMap):
        c = obj.coefficients
        if not isinstance(c, np.ndarray) or c.ndim != 3 or c.shape[2] != 2 or c.dtype.kind != "f":
            raise _Bad(f"{where}.coefficients", f"expected a float array (n, H, 2), got "
                                                f"{getattr(c, 'shape', _kind(c))}")
    elif isinstance(obj, FrameFit):
        _shape(f"{where}.base", obj.base, (4, 4), "a rigid transform (mm)")
        _shape(f"{where}.tool", obj.tool, (3,), "a probe offset (mm)")
        _strings(obj.parameters, f"{where}.parameters", "a tuple of names", tuple)
        if not isinstance(obj.residuals, np.ndarray) or obj.residuals.ndim != 2 or \
                obj.residuals.shape[1:] != (3,):
            raise _Bad(f"{where}.residuals", "expected (N, 3) residuals (mm)")
        _shape(f"{where}.std", obj.std, (len(obj.parameters),), "standard deviations")


def _check_geometric_info(info, where, n):
    """The "geometric" method's info: base and tool poses, ridge, what was identified."""
    from .geometric import IdentifiedParameters, RidgeChoice
    for key in ("base", "tool"):
        if key not in info:
            raise _Bad(f"{where}[{key!r}]", "missing (the jointly fitted frame, (4, 4) mm)")
    ridge = info.get("ridge")
    if not isinstance(ridge, (int, float)) or isinstance(ridge, bool) or not ridge >= 0:
        raise _Bad(f"{where}['ridge']", f"expected a ridge strength >= 0, got {ridge!r}")
    for key, cls in (("ridge_choice", RidgeChoice), ("identified", IdentifiedParameters)):
        v = info.get(key)
        if not isinstance(v, cls) and not (key == "ridge_choice" and v is None):
            raise _Bad(f"{where}[{key!r}]", f"expected a {cls.__name__}, got {_kind(v)}")
    if len(info["identified"].names) != 4 * n + 12:
        raise _Bad(f"{where}['identified'].names", f"expected {4 * n + 12} parameter names "
                                                   f"for a robot of {n} joints")
    if not isinstance(info.get("orientation"), bool):
        raise _Bad(f"{where}['orientation']", f"expected a bool, got "
                                              f"{_kind(info.get('orientation'))}")


def _check_harmonics_choice(obj, where):
    c = obj.candidates
    if not isinstance(c, np.ndarray) or c.ndim != 1 or c.dtype.kind not in "iu" or \
            len(c) == 0 or 0 not in c:
        raise _Bad(f"{where}.candidates", "expected a 1-D integer array of harmonics with 0")
    k = len(c)
    _shape(f"{where}.cv_mse", obj.cv_mse, (k,), "one held-out MSE (mm^2) per candidate")
    if not isinstance(obj.pose_errors, np.ndarray) or obj.pose_errors.ndim != 2 or \
            obj.pose_errors.shape[1] != k:
        raise _Bad(f"{where}.pose_errors", f"expected (N, {k}) squared errors (mm^2)")
    if obj.fold_mse is not None and (not isinstance(obj.fold_mse, np.ndarray) or
                                     obj.fold_mse.shape != (obj.folds, k)):
        raise _Bad(f"{where}.fold_mse", f"expected ({obj.folds}, {k}) fold MSEs (mm^2)")
    if obj.harmonics not in c or obj.best not in c:
        raise _Bad(f"{where}.harmonics", f"expected harmonics and best among the candidates "
                                         f"{c.tolist()}, got {obj.harmonics}, {obj.best}")
    if obj.harmonics != (obj.best if obj.significant else 0):
        raise _Bad(f"{where}.harmonics", f"expected {obj.best if obj.significant else 0} "
                                         f"(best {obj.best}, significant {obj.significant})")


def _check_network_choice(obj, where):
    if not all(isinstance(h, tuple) and all(isinstance(x, int) and not isinstance(x, bool)
                                            and x > 0 for x in h) for h in obj.candidates):
        raise _Bad(f"{where}.candidates", "expected a tuple of hidden-layer tuples of sizes > 0")
    k = len(obj.candidates)
    m = obj.holdout_mse
    if not isinstance(m, np.ndarray) or m.dtype.kind != "f" or m.shape not in ((1,), (k + 1,)):
        raise _Bad(f"{where}.holdout_mse", f"expected (1,) or ({k + 1},) MSEs (mm^2), got "
                                           f"{getattr(m, 'shape', _kind(m))}")
    if obj.hidden is not None and (obj.hidden not in obj.candidates or not obj.significant):
        raise _Bad(f"{where}.hidden", f"expected None or a significant candidate, got "
                                      f"{obj.hidden!r}")
    h = obj.holdout
    if not isinstance(h, np.ndarray) or h.ndim != 1 or h.dtype.kind not in "iu":
        raise _Bad(f"{where}.holdout", "expected a 1-D integer array of rows")


#: The hybrid's method names -> the method of its geometric stage (``parametric``).
HYBRID_STAGES = MappingProxyType({"hybrid": "lm", "hybrid_cv": "geometric"})


def _check_hybrid(obj, where):
    """The one hybrid result type, either choice: stage, map, network and choices agree."""
    from .hybrid import HarmonicsChoice, NetworkChoice
    from .joint_maps import JointMap
    from .nonparametric import NNCalibrationResult
    from .results import CalibrationResult
    n = obj.robot.n_joints
    stage = HYBRID_STAGES.get(obj.method)
    if stage is None:
        raise _Bad(f"{where}.method", f"expected one of {list(HYBRID_STAGES)} for a "
                                      f"HybridCalibrationResult, got {obj.method!r}")
    if not isinstance(obj.parametric, CalibrationResult) or obj.parametric.method != stage:
        raise _Bad(f"{where}.parametric", f"expected the geometric stage (a CalibrationResult "
                                          f"of method {stage!r}), got {_kind(obj.parametric)}")
    cv = obj.method == "hybrid_cv"
    if not isinstance(obj.network, NNCalibrationResult) and not (cv and obj.network is None):
        raise _Bad(f"{where}.network", f"expected {'None or ' if cv else ''}an "
                                       f"NNCalibrationResult, got {_kind(obj.network)}")
    for name, part in (("nominal", obj.nominal), ("parametric", obj.parametric.robot),
                       ("network", getattr(obj.network, "robot", obj.robot))):
        if getattr(part, "n_joints", None) != n:
            raise _Bad(f"{where}.{name}", f"expected a model of a robot of {n} joints")
    _shape(f"{where}.frame", obj.frame, (4, 4), "a rigid transform (mm)")
    if obj.joint_map is not None and (not isinstance(obj.joint_map, JointMap) or
                                      obj.joint_map.coefficients.shape[0] != n):
        raise _Bad(f"{where}.joint_map", f"expected a JointMap with coefficients for {n} joints")
    _check_history(obj.history, f"{where}.history")
    _check_info(obj.info, f"{where}.info", "HybridCalibrationResult")
    if not cv:
        for name in ("choice", "network_choice"):
            if getattr(obj, name) is not None:
                raise _Bad(f"{where}.{name}", "expected null: the 'hybrid' method's choice "
                                              "is fixed")
        return
    if not isinstance(obj.choice, HarmonicsChoice):
        raise _Bad(f"{where}.choice", f"expected a HarmonicsChoice, got {_kind(obj.choice)}")
    if obj.choice.harmonics != obj.harmonics:
        raise _Bad(f"{where}.joint_map", f"the choice says {obj.choice.harmonics} harmonics, "
                                         f"the map has {obj.harmonics}")
    nc = obj.network_choice
    if nc is not None and not isinstance(nc, NetworkChoice):
        raise _Bad(f"{where}.network_choice", f"expected a NetworkChoice, got {_kind(nc)}")
    if nc is not None and (nc.hidden is None) != (obj.network is None):
        raise _Bad(f"{where}.network", f"the network choice says {nc.hidden!r}, the result "
                                       f"holds {'no' if obj.network is None else 'a'} network")
    for key in ("val_mse", "seconds", "geometric_train_mse"):
        if key not in obj.history:
            raise _Bad(f"{where}.history[{key!r}]", "missing")


#: The methods whose result is a :class:`CalibrationResult` (a table on a nominal robot).
TABLE_RESULT_METHODS = ("lm", "ga", "de", "frames", "geometric")


def _check_usable(obj, where="result"):
    """A rebuilt result must answer what it is for: ``train_mse`` and ``predict``."""
    if isinstance(getattr(type(obj), "train_mse", None), property):
        try:
            float(obj.train_mse)
        except (KeyError, IndexError, TypeError, ValueError, AttributeError) as e:
            raise _Bad(f"{where}.history", f"no final train_mse ({type(e).__name__}: {e})") \
                from None
    robot = getattr(obj, "robot", None)
    if callable(getattr(obj, "predict", None)) and hasattr(robot, "limits"):
        q = np.clip(robot.limits.mean(axis=1) + [[-0.1], [0.1]], robot.limits[:, 0],
                    robot.limits[:, 1])
        try:
            p = np.asarray(obj.predict(q))
        except Exception as e:       # noqa: BLE001 -- any failure means a broken file
            raise _Bad(where, f"the rebuilt result cannot predict positions "
                              f"({type(e).__name__}: {e})") from None
        if p.shape != (2, 3) or not np.isfinite(p).all():
            raise _Bad(where, f"the rebuilt result predicts {p.shape} values "
                              f"{'with NaN/inf' if p.shape == (2, 3) else ''}, expected finite "
                              "(N, 3) positions")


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
        from ..kinematics.serial import error_names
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


def read_result_document(path) -> dict:
    """The JSON document of a result file (``format``, ``version``, ``summary``,
    ``result``), checked for format and version but not decoded.

    Raises :class:`FileFormatError` naming the file (and the line of a JSON
    syntax error, or the field).
    """
    path = Path(path)
    text = read_text(path, "result file")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise FileFormatError(path, f"not a robocal result file (invalid JSON: {e.msg}, "
                                    f"column {e.colno})", line=e.lineno) from None
    except RecursionError:
        raise FileFormatError(path, "JSON nested too deeply", field="result",
                              prefix="not a robocal result ") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise FileFormatError(path, f"not a robocal result file (format {FORMAT!r} expected)",
                              field="format")
    version = doc.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise FileFormatError(path, f"expected a version number, got {version!r}",
                              field="version", prefix="not a robocal result ")
    if version > VERSION:
        raise FileFormatError(path, f"written by a newer robocal (version {version}); this "
                                    f"one reads version {VERSION}", field="version")
    if "result" not in doc:
        raise FileFormatError(path, "missing", field="result", prefix="not a robocal result ")
    if not isinstance(doc.get("summary", {}), dict):
        raise FileFormatError(path, f"expected a dict, got {_kind(doc['summary'])}",
                              field="summary", prefix="not a robocal result ")
    return doc


def load_result(path):
    """Load a result written by :func:`save_result`; returns the rebuilt dataclass.

    Raises
    ------
    FileFormatError
        (a ``ValueError``) naming the file and, for a damaged or tampered
        file, the field: ``"<file>: not a robocal result (field
        result.errors): expected MDH errors for a robot of 6 joints of shape
        (6, 4), got ..."``. Invalid JSON names the line; bytes that are not
        UTF-8 name the line. Missing, unknown or wrongly typed fields, arrays
        whose shape does not fit, classes outside robocal, nesting deeper than
        :data:`MAX_DEPTH` and results that cannot predict are all refused.
    FileNotFoundError
        No such file.
    """
    path = Path(path)
    doc = read_result_document(path)
    token = _READING_VERSION.set(doc["version"])
    try:
        result = _decode(doc["result"], "result", 0)
        if not dataclasses.is_dataclass(result):
            raise _Bad("result", f"expected a stored robocal dataclass, got {_kind(result)}")
        _check_usable(result)
    except _Bad as e:
        raise FileFormatError(path, e.message, field=e.where,
                              prefix="not a robocal result ") from None
    except RecursionError:
        raise FileFormatError(path, "nested too deeply", field="result",
                              prefix="not a robocal result ") from None
    finally:
        _READING_VERSION.reset(token)
    return result
