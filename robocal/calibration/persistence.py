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
the method reports them, your own data summary) and a ``result`` block, the
result's :meth:`~robocal.CalibrationResult.to_dict`: every field its type's schema
in :data:`SAVED_TYPES` names (robots, error tables, networks layer by layer,
histories, ``info``), from which :func:`load_result` rebuilds it. Arrays keep
dtype and shape, NaN and infinities are kept. An existing file is never overwritten unless
``overwrite=True``; the file is written to a temporary file and then renamed,
so a failure never leaves a half-written file or loses the one saved before.
New files get the usual mode (0666 less the umask). A damaged or tampered
result file is refused with a :class:`robocal.FileFormatError` naming the
file and the field, ``not a robocal result (field result.errors): ...``:
missing, unknown or wrongly typed fields, arrays whose dtype or shape do not
fit (``errors`` must be (n, 4) for a robot of n joints), networks whose
layers do not chain, nesting deeper than :data:`MAX_DEPTH`, a result that
cannot predict. Files of every earlier version load (:data:`VERSION`).
Units: millimetres and radians.
"""
from __future__ import annotations

import contextvars
import dataclasses
import importlib
import json
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..filecheck import FileFormatError, atomic_write, read_text
from ..nn.serialize import sequential_in, sequential_out

FORMAT = "robocal.calibration_result"
#: Version 2 names saved classes by their stable names (:data:`SAVED_TYPES`); version 1 files
#: (robocal 0.1) named them by module path, and still load. Version 3: a
#: :class:`robocal.CalibrationResult`'s ``nominal`` is the framed nominal table (the result
#: contract); in older files it is the unframed robot passed in, and loading frames it
#: (:func:`robocal.calibration.results.legacy_framed_nominal`). Fields renamed since are
#: read under their old names too (:attr:`Field.old`).
VERSION = 3

#: Stable names of earlier versions -> today's: the cross-validated hybrid's own result type
#: became the one hybrid result type.
RENAMED_TYPES = MappingProxyType({"MappedCalibrationResult": "HybridCalibrationResult"})

MAX_DEPTH = 64   # deepest nesting of free values (``info``) robocal accepts (it writes about 3)

_READING_VERSION = contextvars.ContextVar("robocal_result_version", default=VERSION)


class _Bad(Exception):
    """A stored value that is not what robocal writes (``where``: its field path)."""

    def __init__(self, where: str, message: str):
        super().__init__(message)
        self.where, self.message = where, message


def _kind(v) -> str:
    return "null" if v is None else type(v).__name__


def _only(obj: dict, keys: set, where: str):
    extra = sorted(set(obj) - keys)
    if extra:
        raise _Bad(where, f"unexpected keys {extra} beside {sorted(keys)}")


# --------------------------------------------------------------------------- values
def _float_out(v: float):
    return v if np.isfinite(v) else {"__float__": repr(v)}


def _float_in(v, where) -> float:
    if not isinstance(v, str) or v not in ("nan", "inf", "-inf"):
        raise _Bad(where, f"stored float: expected 'nan', 'inf' or '-inf', got {v!r}")
    return float(v)


def _array_out(a: np.ndarray, where):
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{where}: cannot save an array of dtype {a.dtype}")
    flat = [_float_out(v) for v in a.astype(float).ravel().tolist()] if a.dtype.kind == "f" \
        else a.ravel().tolist()
    return {"__ndarray__": flat, "dtype": str(a.dtype), "shape": list(a.shape)}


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
    size = int(np.prod(shape, dtype=object))
    if not isinstance(flat, list) or len(flat) != size:
        raise _Bad(where, f"array values: expected a list of {size} values for shape "
                          f"{tuple(shape)}, got {len(flat) if isinstance(flat, list) else _kind(flat)}")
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


def value_out(v, where="value"):
    """A free value (an ``info`` entry) -> JSON: None, bool, int, float (NaN and infinities
    as ``{"__float__": "nan"}``), str, numeric arrays, lists, tuples (``{"__tuple__":
    [...]}``), dicts of string keys and the saved types (:func:`to_dict`)."""
    if v is None or isinstance(v, (bool, str)):
        return v
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return _float_out(float(v))
    if isinstance(v, np.ndarray):
        return _array_out(v, where)
    if isinstance(v, (list, tuple)):
        items = [value_out(x, f"{where}[{i}]") for i, x in enumerate(v)]
        return items if isinstance(v, list) else {"__tuple__": items}
    if isinstance(v, (dict, MappingProxyType)):
        for k in v:
            if not isinstance(k, str) or k.startswith("__"):
                raise ValueError(f"{where}[{k!r}]: cannot save this key: keys are strings "
                                 f"that do not start with '__'")
        return {k: value_out(x, f"{where}[{k!r}]") for k, x in v.items()}
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return to_dict(v, where)
    raise ValueError(f"{where}: cannot save a value of type {type(v).__module__}."
                     f"{type(v).__qualname__}")


# --------------------------------------------------------------------------- the schema
# Each kind of field stores (``dump``) and checks on loading (``load``) one value.
@dataclass(frozen=True)
class Free:
    """Any free value (:func:`value_out`), nested at most :data:`MAX_DEPTH` levels."""

    def dump(self, v, where):
        return value_out(v, where)

    def load(self, v, where, depth=0):
        if depth > MAX_DEPTH:
            raise _Bad(where, f"nested more than {MAX_DEPTH} levels deep")
        if isinstance(v, list):
            return [self.load(x, f"{where}[{i}]", depth + 1) for i, x in enumerate(v)]
        if not isinstance(v, dict):
            return v
        kind = Scalar(float) if "__float__" in v else Array() if "__ndarray__" in v else \
            Seq(self) if "__tuple__" in v else Record(None) if "__dataclass__" in v else Table(self)
        return kind.load(v, where, depth)


@dataclass(frozen=True)
class Scalar(Free):
    """A str, int, bool or float (NaN and infinities allowed)."""

    type: type

    def load(self, v, where, depth=0):
        if self.type is float and isinstance(v, dict) and set(v) == {"__float__"}:
            return _float_in(v["__float__"], where)
        if isinstance(v, bool) != (self.type is bool) or \
                not isinstance(v, (int, float) if self.type is float else self.type):
            raise _Bad(where, f"expected {self.type.__name__}, got {_kind(v)}")
        return float(v) if self.type is float else v


@dataclass(frozen=True)
class Array(Free):
    """A numpy array of one of the dtype ``kinds`` ("f", "iu", "b") with ``ndim`` dimensions
    (any number of dimensions and any numeric dtype: ``Array("biuf")``)."""

    kinds: str = "biuf"
    ndim: int | None = None

    def load(self, v, where, depth=0):
        if not isinstance(v, dict) or "__ndarray__" not in v:
            raise _Bad(where, f"expected an array, got {_kind(v)}")
        a = _array_in(v, where)
        if a.dtype.kind not in self.kinds or self.ndim not in (None, a.ndim):
            raise _Bad(where, f"expected a {self.ndim}-D array of dtype kind {self.kinds!r}, "
                              f"got shape {a.shape} of dtype {a.dtype}")
        return a


@dataclass(frozen=True)
class Seq(Free):
    """A tuple (stored ``{"__tuple__": [...]}``) or a list of ``item`` values."""

    item: Free
    type: type = tuple

    def dump(self, v, where):
        items = [self.item.dump(x, f"{where}[{i}]") for i, x in enumerate(v)]
        return {"__tuple__": items} if self.type is tuple else items

    def load(self, v, where, depth=0):
        if self.type is tuple:
            if not isinstance(v, dict) or set(v) != {"__tuple__"}:
                raise _Bad(where, f"expected a tuple, got {_kind(v)}")
            v = v["__tuple__"]
        if not isinstance(v, list):
            raise _Bad(where, f"expected a list, got {_kind(v)}")
        return self.type(self.item.load(x, f"{where}[{i}]", depth + 1) for i, x in enumerate(v))


@dataclass(frozen=True)
class Table(Free):
    """A dict of string keys to ``item`` values; the keys in ``known`` to their own kinds."""

    item: Free
    known: dict | None = None

    def load(self, v, where, depth=0):
        if not isinstance(v, dict):
            raise _Bad(where, f"expected dict, got {_kind(v)}")
        if any(k.startswith("__") for k in v):      # earlier versions also wrote these two
            raise _Bad(where, f"unknown stored object with keys {sorted(v)} (to convert a "
                              "{'__path__': text} write the text, an {'__items__': [[key, "
                              "value], ...]} a dict of string keys)")
        return {k: (self.known or {}).get(k, self.item).load(x, f"{where}[{k!r}]", depth + 1)
                for k, x in v.items()}


@dataclass(frozen=True)
class Maybe(Free):
    """None or a ``kind`` value."""

    kind: Free

    def dump(self, v, where):
        return None if v is None else self.kind.dump(v, where)

    def load(self, v, where, depth=0):
        return None if v is None else self.kind.load(v, where, depth)


@dataclass(frozen=True)
class Record(Free):
    """A value of the saved type ``name`` (:data:`SAVED_TYPES`; None: any of them)."""

    name: str | None

    def load(self, v, where, depth=0):
        return _record_in(v, where, self.name)


@dataclass(frozen=True)
class Curve(Free):
    """A ``history`` entry: a 1-D numeric array, or a list of numbers (some fits keep one)."""

    def load(self, v, where, depth=0):
        return (Seq(FLOAT, list) if isinstance(v, list) else Array("fiu", 1)).load(v, where)


@dataclass(frozen=True)
class Network(Free):
    """A ``torch.nn.Sequential``, layer by layer (:mod:`robocal.nn.serialize`)."""

    def dump(self, v, where):
        return {"__torch_sequential__": value_out(sequential_out(v, where), where)}

    def load(self, v, where, depth=0):
        if not isinstance(v, dict) or set(v) != {"__torch_sequential__"}:
            raise _Bad(where, f"expected a stored network, got {_kind(v)}")
        try:
            return sequential_in(Free().load(v["__torch_sequential__"], where, depth))
        except (ValueError, TypeError, RuntimeError) as e:
            raise _Bad(where, str(e)) from None


@dataclass(frozen=True)
class Field:
    """One stored field of a saved type: its name, its kind and its name in older files."""

    name: str
    kind: Free
    old: str | None = None


@dataclass(frozen=True)
class Schema:
    """How a saved type is stored: where the class lives, every field it stores, and
    ``check(obj, where)``, what the fields' kinds cannot see (shapes that must agree); a
    check may return the value in today's meaning (:data:`VERSION`)."""

    module: str
    fields: tuple
    check: object = None


def to_dict(obj, where="result") -> dict:
    """A value of a saved type -> ``{"__dataclass__": its name, "fields": {...}}`` of JSON
    values, each field as its schema says (:data:`SAVED_TYPES`); ``ValueError`` naming the
    field path of what cannot be saved."""
    name = type(obj).__name__
    if saved_type(name) is not type(obj):
        raise ValueError(f"{where}: cannot save a {name}: it is not a saved type "
                         f"(robocal.calibration.persistence.SAVED_TYPES)")
    return {"__dataclass__": name,
            "fields": {f.name: f.kind.dump(getattr(obj, f.name), f"{where}.{f.name}")
                       for f in SAVED_TYPES[name].fields}}


def from_dict(d, where="result", expected=None):
    """Inverse of :func:`to_dict` for the saved type ``expected`` (default: any), each field
    checked once: ``ValueError`` ``"not a robocal result (field result.errors): ..."``."""
    try:
        return _record_in(d, where, expected)
    except _Bad as e:
        raise ValueError(f"not a robocal result (field {e.where}): {e.message}") from None


def saved_type(name: str):
    """The class saved under the stable ``name`` (see :data:`SAVED_TYPES`, and
    :data:`RENAMED_TYPES` for names of earlier versions), or None."""
    name = RENAMED_TYPES.get(name, name)
    schema = SAVED_TYPES.get(name)
    return None if schema is None else getattr(importlib.import_module(schema.module), name)


def _record_in(d, where, expected=None):
    if not isinstance(d, dict) or "__dataclass__" not in d:
        raise _Bad(where, f"expected a {expected or 'stored robocal dataclass'}, got {_kind(d)}")
    _only(d, {"__dataclass__", "fields"}, where)
    spec = d["__dataclass__"]
    if not isinstance(spec, str):
        raise _Bad(where, f"class name: expected a string, got {_kind(spec)}")
    module, _, name = spec.rpartition(".")
    if module and not module.startswith("robocal."):     # version 1: robocal.<module>.<Class>
        raise _Bad(where, f"refusing to rebuild {spec!r}: only robocal classes are loaded")
    name = RENAMED_TYPES.get(name, name)
    if name not in SAVED_TYPES:
        raise _Bad(where, f"{spec!r} is not a robocal dataclass in this version of robocal "
                          f"(saved types: {', '.join(sorted(SAVED_TYPES))})")
    if expected is not None and name != expected:
        raise _Bad(where, f"expected a {expected}, got a {name}")
    schema, cls = SAVED_TYPES[name], saved_type(name)
    stored = d.get("fields")
    if not isinstance(stored, dict):
        raise _Bad(where, f"{name}: expected a dict of fields, got {_kind(stored)}")
    unknown = sorted(set(stored) - {n for f in schema.fields for n in (f.name, f.old)})
    if unknown:
        raise _Bad(f"{where}.{unknown[0]}", f"{name} has no field {unknown[0]!r}")
    values, defaults = {}, cls.__dataclass_fields__
    for f in schema.fields:
        w = f"{where}.{f.name}"
        if f.old in stored and f.name in stored:
            raise _Bad(w, "stored under both its old and its new name")
        if f.name in stored or f.old in stored:
            values[f.name] = f.kind.load(stored[f.name if f.name in stored else f.old], w)
        elif defaults[f.name].default is defaults[f.name].default_factory is dataclasses.MISSING:
            raise _Bad(w, f"missing (a {name} needs it)")
    try:
        obj = cls(**values)
    except (ValueError, TypeError, IndexError, KeyError, AttributeError) as e:
        raise _Bad(where, f"cannot rebuild {name}: {e}") from None
    checked = schema.check(obj, where) if schema.check else None
    return obj if checked is None else checked


# --------------------------------------------------------------------------- checks
def _shape(where, a, shape, what, kinds="f"):
    if not isinstance(a, np.ndarray) or a.dtype.kind not in kinds or a.shape != shape:
        got = f"shape {a.shape} of dtype {a.dtype}" if isinstance(a, np.ndarray) else _kind(a)
        raise _Bad(where, f"expected {what} of shape {shape}, got {got}")


def _check_history(h, where):
    if "train_mse" not in h:
        raise _Bad(f"{where}['train_mse']", "missing (every result records its training MSE)")
    for key, v in h.items():
        if len(v) == 0:
            raise _Bad(f"{where}[{key!r}]", "expected a non-empty 1-D array, got none")
    lengths = {k: len(h[k]) for k in ("train_mse", "val_mse", "seconds") if k in h}
    if len(set(lengths.values())) > 1:
        raise _Bad(where, f"train_mse, val_mse and seconds differ in length: {lengths}")


#: The methods whose result is a :class:`CalibrationResult` (a table on a nominal robot).
TABLE_RESULT_METHODS = ("lm", "ga", "de", "frames", "geometric")


def _check_calibration(obj, where):
    """A table result: robot, nominal and errors agree, identifiability fits the robot."""
    from .results import legacy_framed_nominal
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
    ident, m, w = obj.identifiability, 4 * n, f"{where}.identifiability"
    if len(ident.names) != m:
        raise _Bad(f"{w}.names", f"expected {m} parameter names")
    _shape(f"{w}.free", ident.free, (m,), "a bool mask", "b")
    for name in ("singular_values", "raw_singular_values"):
        _shape(f"{w}.{name}", getattr(ident, name), (m,), "singular values")
    if ident.absorb is not None:
        _shape(f"{w}.absorb", ident.absorb, (m, m), "a matrix")
    if ident.basis.shape[0] != m:
        raise _Bad(f"{w}.basis", f"expected shape ({m}, rank)")
    if not 0 <= ident.rank <= m:
        raise _Bad(f"{w}.rank", f"expected 0..{m}, got {ident.rank}")
    _check_history(obj.history, f"{where}.history")
    geometric = obj.method == "geometric"
    for key, shape, what in (("base", (4, 4), "a rigid transform (mm)"),
                             ("tool", (4, 4), "a rigid transform (mm)") if geometric else
                             ("tool", (3,), "a probe offset (mm)")):
        if key in obj.info:
            _shape(f"{where}.info[{key!r}]", obj.info[key], shape, what)
    if geometric:
        _check_geometric_info(obj.info, f"{where}.info", n)
    if _READING_VERSION.get() < 3:
        try:
            return dataclasses.replace(obj, nominal=legacy_framed_nominal(obj))
        except (ValueError, TypeError, KeyError, AttributeError) as e:
            raise _Bad(f"{where}.nominal", f"cannot frame the nominal robot: {e}") from None
    return obj


def _check_geometric_info(info, where, n):
    """The "geometric" method's info: base and tool poses, ridge, what was identified."""
    for key, what in (("base", "a rigid transform (mm)"), ("tool", "a rigid transform (mm)"),
                      ("ridge", "a ridge strength >= 0"), ("identified", "a IdentifiedParameters"),
                      ("orientation", "a bool")):
        if key not in info:
            raise _Bad(f"{where}[{key!r}]", f"expected {what}, got nothing (missing)")
    if not info["ridge"] >= 0:
        raise _Bad(f"{where}['ridge']", f"expected a ridge strength >= 0, got {info['ridge']!r}")
    if len(info["identified"].names) != 4 * n + 12:
        raise _Bad(f"{where}['identified'].names", f"expected {4 * n + 12} parameter names "
                                                   f"for a robot of {n} joints")


def _check_nn(obj, where):
    from .nonparametric import INPUTS, OUTPUTS
    n = obj.robot.n_joints
    if not all(0 <= j < n for j in obj.joints):
        raise _Bad(f"{where}.joints", f"expected joint indices 0..{n - 1}, got {obj.joints}")
    if obj.inputs not in INPUTS or obj.output not in OUTPUTS:
        raise _Bad(f"{where}.inputs", f"expected inputs in {sorted(INPUTS)} and output "
                                      f"in {sorted(OUTPUTS)}, got {obj.inputs!r}, {obj.output!r}")
    _check_history(obj.history, f"{where}.history")
    epochs = len(obj.history["train_mse"])
    if not -epochs <= obj.info.get("best_epoch", -1) < epochs:
        raise _Bad(f"{where}.info['best_epoch']", f"expected an epoch of the {epochs} run")


def _check_harmonics_choice(obj, where):
    c = obj.candidates
    if len(c) == 0 or 0 not in c:
        raise _Bad(f"{where}.candidates", "expected a 1-D integer array of harmonics with 0")
    k = len(c)
    _shape(f"{where}.cv_mse", obj.cv_mse, (k,), "one held-out MSE (mm^2) per candidate")
    if obj.pose_errors.shape[1] != k:
        raise _Bad(f"{where}.pose_errors", f"expected (N, {k}) squared errors (mm^2)")
    if obj.fold_mse is not None and obj.fold_mse.shape != (obj.folds, k):
        raise _Bad(f"{where}.fold_mse", f"expected ({obj.folds}, {k}) fold MSEs (mm^2)")
    if obj.harmonics not in c or obj.best not in c:
        raise _Bad(f"{where}.harmonics", f"expected harmonics and best among the candidates "
                                         f"{c.tolist()}, got {obj.harmonics}, {obj.best}")
    if obj.harmonics != (obj.best if obj.significant else 0):
        raise _Bad(f"{where}.harmonics", f"expected {obj.best if obj.significant else 0} "
                                         f"(best {obj.best}, significant {obj.significant})")


def _check_network_choice(obj, where):
    if not all(x > 0 for h in obj.candidates for x in h):
        raise _Bad(f"{where}.candidates", "expected a tuple of hidden-layer tuples of sizes > 0")
    k = len(obj.candidates)
    if obj.holdout_mse.shape not in ((1,), (k + 1,)):
        raise _Bad(f"{where}.holdout_mse", f"expected (1,) or ({k + 1},) MSEs (mm^2), got "
                                           f"{obj.holdout_mse.shape}")
    if obj.hidden is not None and (obj.hidden not in obj.candidates or not obj.significant):
        raise _Bad(f"{where}.hidden", f"expected None or a significant candidate, got "
                                      f"{obj.hidden!r}")


#: The hybrid's method names -> the method of its geometric stage (``parametric``).
HYBRID_STAGES = MappingProxyType({"hybrid": "lm", "hybrid_cv": "geometric"})


def _check_hybrid(obj, where):
    """The one hybrid result type, either choice: stage, map, network and choices agree."""
    n = obj.robot.n_joints
    stage = HYBRID_STAGES.get(obj.method)
    if stage is None:
        raise _Bad(f"{where}.method", f"expected one of {list(HYBRID_STAGES)} for a "
                                      f"HybridCalibrationResult, got {obj.method!r}")
    if obj.parametric.method != stage:
        raise _Bad(f"{where}.parametric", f"expected the geometric stage (a CalibrationResult "
                                          f"of method {stage!r}), got {obj.parametric.method!r}")
    cv = obj.method == "hybrid_cv"
    if obj.network is None and not cv:
        raise _Bad(f"{where}.network", "expected an NNCalibrationResult, got null")
    for name, part in (("nominal", obj.nominal), ("parametric", obj.parametric.robot),
                       ("network", getattr(obj.network, "robot", obj.robot))):
        if part.n_joints != n:
            raise _Bad(f"{where}.{name}", f"expected a model of a robot of {n} joints")
    _shape(f"{where}.frame", obj.frame, (4, 4), "a rigid transform (mm)")
    if obj.joint_map is not None and obj.joint_map.coefficients.shape[0] != n:
        raise _Bad(f"{where}.joint_map", f"expected a JointMap with coefficients for {n} joints")
    _check_history(obj.history, f"{where}.history")
    if not cv:
        for name in ("choice", "network_choice"):
            if getattr(obj, name) is not None:
                raise _Bad(f"{where}.{name}", "expected null: the 'hybrid' method's choice "
                                              "is fixed")
        return
    if obj.choice is None:
        raise _Bad(f"{where}.choice", "expected a HarmonicsChoice, got null")
    if obj.choice.harmonics != obj.harmonics:
        raise _Bad(f"{where}.joint_map", f"the choice says {obj.choice.harmonics} harmonics, "
                                         f"the map has {obj.harmonics}")
    nc = obj.network_choice
    if nc is not None and (nc.hidden is None) != (obj.network is None):
        raise _Bad(f"{where}.network", f"the network choice says {nc.hidden!r}, the result "
                                       f"holds {'no' if obj.network is None else 'a'} network")
    for key in ("val_mse", "seconds", "geometric_train_mse"):
        if key not in obj.history:
            raise _Bad(f"{where}.history[{key!r}]", "missing")


def _check_ridge_choice(obj, where):
    k = len(obj.candidates)
    _shape(f"{where}.cv_mse", obj.cv_mse, (k,), "one held-out MSE (mm^2) per candidate")
    if obj.pose_errors is not None and obj.pose_errors.shape[1] != k:
        raise _Bad(f"{where}.pose_errors", f"expected (N, {k}) squared errors (mm^2)")
    if obj.rule not in ("min", "significant", "trimmed"):
        raise _Bad(f"{where}.rule", f"expected 'trimmed', 'min' or 'significant', got {obj.rule!r}")


def _check_identified(obj, where):
    m = len(obj.names)
    _shape(f"{where}.resolution", obj.resolution, (m,), "one resolution per parameter")
    if not 0 <= obj.rank <= len(obj.singular_values) or obj.n_parameters > m:
        raise _Bad(f"{where}.singular_values", f"expected a 1-D array of at least rank "
                                               f"{obj.rank} values, at most {m}")
    if set(obj.status) != set(obj.names):
        raise _Bad(f"{where}.status", "expected parameter name -> status for every name")


def _check_frame_fit(obj, where):
    _shape(f"{where}.base", obj.base, (4, 4), "a rigid transform (mm)")
    _shape(f"{where}.tool", obj.tool, (3,), "a probe offset (mm)")
    if obj.residuals.shape[1] != 3:
        raise _Bad(f"{where}.residuals", "expected (N, 3) residuals (mm)")
    _shape(f"{where}.std", obj.std, (len(obj.parameters),), "standard deviations")


def _check_joint_map(obj, where):
    if obj.coefficients.shape[2] != 2:
        raise _Bad(f"{where}.coefficients", f"expected a float array (n, H, 2), got "
                                            f"{obj.coefficients.shape}")


STR, INT, FLOAT, BOOL = Scalar(str), Scalar(int), Scalar(float), Scalar(bool)
FLOATS, MATRIX, INTS = Array("f", 1), Array("f", 2), Array("iu", 1)
NAMES, SIZES, ROBOT, HISTORY = Seq(STR), Seq(INT), Record("SerialRobot"), Table(Curve())
#: A result's ``info``: the entries robocal writes, by kind (checked where present), and free
#: values beside them.
INFO = Table(Free(), {
    **dict.fromkeys(("nfev", "njev", "status", "refine", "generations", "evaluations",
                     "n_inputs", "n_train", "n_val", "n_holdout", "best_epoch", "harmonics"), INT),
    **dict.fromkeys(("message", "stop_reason", "encoding", "inputs"), STR),
    **dict.fromkeys(("model_informed", "orientation"), BOOL),
    **dict.fromkeys(("lm", "nn", "frames_given"), Table(Free())),
    "train_mse": FLOAT, "ridge": FLOAT, "std": Table(FLOAT), "genes": Array("fiu", 1),
    "outliers": INTS, "base": MATRIX, "tool": Array("f"), "frames": Record("FrameFit"),
    "config": Record("NetworkConfig"), "ridge_choice": Maybe(Record("RidgeChoice")),
    "identified": Record("IdentifiedParameters")})


def _schema(module, check, *fields):
    return Schema(f"robocal.{module}", tuple(Field(*f) for f in fields), check)


#: Every type a result file may hold, by its stable name (a file stores the name, so moving
#: a module never breaks a saved file: only this table changes), with the fields it stores.
SAVED_TYPES = MappingProxyType({
    "CalibrationResult": _schema(
        "calibration.results", _check_calibration, ("method", STR), ("robot", ROBOT),
        ("nominal", ROBOT), ("errors", MATRIX), ("history", HISTORY), ("seconds", FLOAT),
        ("identifiability", Record("Identifiability")), ("parameters", NAMES),
        ("info", INFO)),
    "NNCalibrationResult": _schema(
        "calibration.nonparametric", _check_nn, ("method", STR), ("robot", ROBOT),
        ("network", Record("TrainedNetwork")), ("inputs", STR), ("output", STR, "target"),
        ("joints", SIZES), ("history", HISTORY), ("seconds", FLOAT), ("info", INFO)),
    "HybridCalibrationResult": _schema(
        "calibration.hybrid", _check_hybrid, ("method", STR), ("robot", ROBOT),
        ("nominal", ROBOT), ("parametric", Record("CalibrationResult")),
        ("network", Maybe(Record("NNCalibrationResult"))),
        ("joint_map", Maybe(Record("JointMap"))), ("history", HISTORY), ("seconds", FLOAT),
        ("info", INFO), ("frame", MATRIX), ("choice", Maybe(Record("HarmonicsChoice"))),
        ("network_choice", Maybe(Record("NetworkChoice")))),
    "HarmonicsChoice": _schema(
        "calibration.hybrid", _check_harmonics_choice, ("harmonics", INT),
        ("candidates", INTS), ("cv_mse", FLOATS), ("best", INT), ("significant", BOOL),
        ("folds", INT), ("pose_errors", MATRIX), ("fold_mse", Maybe(MATRIX))),
    "NetworkChoice": _schema(
        "calibration.hybrid", _check_network_choice, ("hidden", Maybe(SIZES)),
        ("candidates", Seq(SIZES)), ("holdout_mse", FLOATS), ("significant", BOOL),
        ("holdout", INTS)),
    "IdentifiedParameters": _schema(
        "calibration.geometric", _check_identified, ("names", NAMES), ("rank", INT),
        ("n_parameters", INT), ("singular_values", FLOATS),
        ("null_directions", Seq(Table(FLOAT), list)), ("resolution", FLOATS),
        ("status", Table(STR)), ("ridge", FLOAT), ("partners", Table(NAMES)),
        ("std", Maybe(FLOATS)), ("covariance", Maybe(MATRIX))),
    "RidgeChoice": _schema(
        "calibration.geometric", _check_ridge_choice, ("ridge", FLOAT), ("candidates", FLOATS),
        ("cv_mse", FLOATS), ("folds", INT), ("best", FLOAT), ("rule", STR),
        ("pose_errors", Maybe(MATRIX))),
    "FrameFit": _schema(
        "calibration.frames", _check_frame_fit, ("base", MATRIX), ("tool", FLOATS),
        ("residuals", MATRIX), ("rms", FLOAT), ("sigma", FLOAT), ("outliers", INTS),
        ("k", FLOAT), ("covariance", MATRIX), ("std", FLOATS), ("loss", STR), ("nfev", INT),
        ("message", STR), ("parameters", NAMES)),
    "Identifiability": _schema(
        "calibration.identification", None, ("rank", INT), ("singular_values", FLOATS),
        ("raw_singular_values", FLOATS), ("null_directions", Seq(Table(FLOAT), list)),
        ("basis", MATRIX), ("free", Array("b", 1)), ("names", Seq(STR, list)),
        ("combinations", Table(STR)), ("absorb", Maybe(MATRIX))),
    "JointMap": _schema(
        "calibration.joint_maps", _check_joint_map, ("coefficients", Array("f", 3)),
        ("joint_range", Maybe(MATRIX))),
    "SerialRobot": _schema(
        "kinematics.serial", None, ("mdh", MATRIX), ("base", MATRIX), ("flange", MATRIX),
        ("limits", MATRIX), ("joint_sign", Array("fiu", 1)), ("name", STR)),
    "NetworkConfig": _schema(
        "nn.mlp", None, ("hidden", SIZES), ("activation", STR), ("output_activation", STR),
        ("loss", STR), ("optimizer", STR), ("learning_rate", FLOAT), ("decay_rate", FLOAT),
        ("decay_steps", INT), ("batch_size", INT), ("epochs", INT),
        ("norm_range", Seq(FLOAT)), ("dtype", STR), ("holdout", FLOAT), ("patience", INT),
        ("min_delta", FLOAT), ("min_learning_rate", FLOAT)),
    "Normalizer": _schema(
        "nn.mlp", None, ("low", FLOATS), ("high", FLOATS), ("feature_range", Seq(FLOAT))),
    "TrainedNetwork": _schema(
        "nn.mlp", None, ("model", Network()), ("x_normalizer", Record("Normalizer")),
        ("y_normalizer", Record("Normalizer")), ("config", Record("NetworkConfig")),
        ("history", Record("TrainingHistory"))),
    "TrainingHistory": _schema(
        "nn.mlp", None, ("train_loss", FLOATS), ("val_mse_axis_mm2", FLOATS, "val_mse"),
        ("train_mse_axis_mm2", Maybe(FLOATS), "train_mse"),
        ("holdout_mse_axis_mm2", Maybe(FLOATS), "holdout_mse"), ("best_epoch", INT),
        ("stop_reason", STR), ("n_holdout", INT), ("holdout_rows", Maybe(INTS))),
})


def _check_usable(obj, where="result"):
    """A rebuilt result must predict positions (its ``train_mse`` the checks of ``history``
    and ``info`` ensure)."""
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
           "result": to_dict(result)}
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
        result = _record_in(doc["result"], "result")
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
