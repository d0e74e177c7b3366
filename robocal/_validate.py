"""One shared set of argument checks for every public entry point.

Each check converts its argument (a float, an int, an array, a generator) or
raises an error whose message starts with the argument's name and says what
was expected and what came instead (with the first offending rows of an
array).  Two error types:

* :class:`ArgumentTypeError` -- the argument has the wrong *type* (text for a
  number, a bool for a count, a torch generator for ``rng``); it is both a
  ``TypeError`` and a ``ValueError``, so code that catches either sees it;
* ``ValueError`` -- the right type with a wrong value (negative, NaN, out of
  range, wrong shape).

This module imports nothing from robocal, so every module can use it.
Units are not converted here: millimetres and radians throughout.
"""
from __future__ import annotations

import math
import numbers
import warnings

import numpy as np

#: Poses closer than this (rad, largest joint difference) count as one pose.
POSE_TOL = 1e-4


class ArgumentTypeError(TypeError, ValueError):
    """An argument of the wrong type (a ``TypeError`` that is also a ``ValueError``)."""


def _kind(x) -> str:
    if hasattr(x, "dtype") and hasattr(x, "shape"):
        return f"{type(x).__name__} of {x.dtype}"
    return type(x).__name__


def _show(x) -> str:
    s = repr(x)
    return s if len(s) <= 60 else s[:57] + "..."


def _is_int(x) -> bool:
    return isinstance(x, (numbers.Integral, np.integer)) and not isinstance(x, (bool, np.bool_))


def _is_real(x) -> bool:
    return (isinstance(x, (numbers.Real, np.floating, np.integer))
            and not isinstance(x, (bool, np.bool_)))


def _scalar(x):
    """A 0-d numpy array -> its element (so ``np.float64(1)`` and ``np.array(1.0)`` pass)."""
    if isinstance(x, np.ndarray) and x.shape == () and x.dtype.kind in "iuf":
        return x.item()
    return x


def _bounds(minimum, maximum, strict: bool) -> str:
    parts = []
    if minimum is not None:
        parts.append(f"{'>' if strict else '>='} {minimum:g}")
    if maximum is not None:
        parts.append(f"<= {maximum:g}")
    return " ".join(parts) if parts else ""


def check_int(x, name: str, minimum: int | None = None, maximum: int | None = None,
              allow_none: bool = False) -> int | None:
    """``x`` as an ``int``, or an error naming ``name``.

    Integers (Python or numpy) pass; a float passes only if it is a whole
    finite number (``1000.0``); text, bools, ``2.5``, NaN and inf are refused.

    >>> check_int(3, "population", minimum=2)
    3
    >>> try:
    ...     check_int("30", "population")
    ... except TypeError as e:
    ...     print(e)
    population: expected an integer, got '30' (str)
    """
    x = _scalar(x)
    if x is None and allow_none:
        return None
    want = "an integer" + (f" {_bounds(minimum, maximum, False)}" if
                           minimum is not None or maximum is not None else "")
    want += " or None" if allow_none else ""
    if _is_int(x):
        value = int(x)
    elif _is_real(x):
        if not (math.isfinite(float(x)) and float(x) == int(x)):
            raise ValueError(f"{name}: expected {want}, got {_show(x)}")
        value = int(x)
    else:
        raise ArgumentTypeError(f"{name}: expected {want}, got {_show(x)} ({_kind(x)})")
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise ValueError(f"{name}: expected {want}, got {_show(x)}")
    return value


def check_float(x, name: str, minimum: float | None = None, maximum: float | None = None,
                finite: bool = True, strict: bool = False, allow_none: bool = False,
                unit: str = "") -> float | None:
    """``x`` as a ``float``, or an error naming ``name``.

    NaN is always refused, inf unless ``finite=False``; ``strict`` makes the
    minimum exclusive (``> minimum``). ``unit`` (e.g. ``"mm"``) is only named
    in the message.

    >>> check_float(0.5, "tol", minimum=0, strict=True)
    0.5
    >>> try:
    ...     check_float(float("nan"), "target", minimum=0)
    ... except ValueError as e:
    ...     print(e)
    target: expected a finite number >= 0, got nan
    """
    x = _scalar(x)
    if x is None and allow_none:
        return None
    want = ("a finite number" if finite else "a number") + \
        (f" {_bounds(minimum, maximum, strict)}" if minimum is not None or maximum is not None
         else "") + (f" {unit}" if unit else "") + (" or None" if allow_none else "")
    if not _is_real(x):
        raise ArgumentTypeError(f"{name}: expected {want}, got {_show(x)} ({_kind(x)})")
    value = float(x)
    bad = (math.isnan(value) or (finite and math.isinf(value))
           or (minimum is not None and (value <= minimum if strict else value < minimum))
           or (maximum is not None and value > maximum))
    if bad:
        raise ValueError(f"{name}: expected {want}, got {_show(x)}")
    return value


def check_bool(x, name: str) -> bool:
    """``x`` as a ``bool`` (``True``/``False``, numpy bools), or an error naming ``name``."""
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    raise ArgumentTypeError(f"{name}: expected True or False, got {_show(x)} ({_kind(x)})")


def check_choice(x, name: str, choices) -> object:
    """``x`` if it is one of ``choices``, or an error listing them.

    >>> check_choice("keep", "orientation", ("keep", "free"))
    'keep'
    """
    choices = tuple(choices)
    try:
        ok = any(type(x) is type(c) and x == c for c in choices) or \
            (isinstance(x, str) and x in [c for c in choices if isinstance(c, str)])
    except Exception:   # an array or an object whose == is not a bool
        ok = False
    if not ok:
        raise ValueError(f"{name}: expected one of {list(choices)}, got {_show(x)}")
    return x


def check_rng(rng, name: str = "rng") -> np.random.Generator:
    """``np.random.default_rng(rng)`` after checking ``rng``, or an error naming ``name``.

    Accepted: None (fresh entropy), an integer >= 0, a sequence of integers
    >= 0, a ``numpy.random.SeedSequence``, ``BitGenerator`` or ``Generator``
    (returned as it is, so a shared generator keeps advancing). Refused:
    text, floats, negative integers, bools and foreign generators (torch's,
    ``random.Random``, ``np.random.RandomState``).

    >>> bool(check_rng(3).integers(10) == np.random.default_rng(3).integers(10))
    True
    """
    if rng is None or isinstance(rng, (np.random.Generator, np.random.SeedSequence,
                                       np.random.BitGenerator)):
        return np.random.default_rng(rng)
    want = ("a seed (None, an integer >= 0, a sequence of them, a numpy SeedSequence) "
            "or a numpy Generator")
    if _is_int(rng):
        if rng < 0:
            raise ValueError(f"{name}: expected {want}, got {rng!r} (negative)")
        return np.random.default_rng(int(rng))
    if isinstance(rng, (list, tuple, np.ndarray)) and not isinstance(rng, str):
        seq = np.asarray(rng, dtype=object).ravel()
        if seq.size and all(_is_int(s) and s >= 0 for s in seq):
            return np.random.default_rng(rng)
    raise ArgumentTypeError(f"{name}: expected {want}, got {_show(rng)} ({_kind(rng)})")


def as_real(x, name: str, expected: str) -> np.ndarray:
    """``x`` as a float64 array, or ``ValueError`` naming ``name`` and ``expected``.

    Text, bools, ragged lists, objects and complex numbers are refused (complex
    values are never silently truncated); bools because ``True`` is not a
    measurement.
    """
    if isinstance(x, (str, bytes)):
        raise ValueError(f"{name}: expected real numbers, {expected}; got text {_show(x)}")
    try:
        if not np.iscomplexobj(x):
            with warnings.catch_warnings():
                warnings.simplefilter("error", np.exceptions.ComplexWarning)
                raw = np.asarray(x)
                if raw.dtype.kind in "USb":
                    raise TypeError(f"{raw.dtype.kind in 'US' and 'text' or 'bool'} values")
                return np.asarray(raw, dtype=float)
    except (TypeError, ValueError, np.exceptions.ComplexWarning) as e:
        raise ValueError(f"{name}: expected real numbers, {expected}; got a {_kind(x)} "
                         f"that is not a numeric array ({e})") from None
    raise ValueError(f"{name}: expected real numbers, {expected}; got complex values")


def bad_rows(x: np.ndarray, ok: np.ndarray | None = None, limit: int = 10) -> list:
    """The first ``limit`` row indices (axis 0) where ``ok`` (default: finite) fails."""
    ok = np.isfinite(x) if ok is None else ok
    if x.ndim == 0:
        return [] if bool(np.all(ok)) else [0]
    rows = ~ok.reshape(len(x), -1).all(axis=1)
    return np.flatnonzero(rows)[:limit].tolist()


def _shape_text(shape) -> str:
    parts = ["..." if s is Ellipsis else ("N" if s is None else str(s)) for s in shape]
    return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"


def _shape_ok(actual: tuple, shape) -> bool:
    shape = tuple(shape)
    if shape and shape[0] is Ellipsis:
        tail = shape[1:]
        return len(actual) >= len(tail) and all(
            s is None or s == a for s, a in zip(tail, actual[len(actual) - len(tail):]))
    return len(actual) == len(shape) and all(s is None or s == a for s, a in zip(shape, actual))


def check_array(x, name: str, shape=None, finite: bool = True, max_abs: float | None = None,
                what: str = "values", unit: str = "", min_rows: int = 0) -> np.ndarray:
    """``x`` as a float64 array of ``shape``, or a ``ValueError`` naming ``name``.

    Parameters
    ----------
    shape : tuple, optional
        Entries are sizes, ``None`` (any size) or a leading ``...`` (any
        leading dimensions), e.g. ``(None, 3)`` or ``(..., 3)``. Arrays are
        never broadcast: a ``(3,)`` where ``(N, 3)`` is expected is refused.
    finite : bool
        Refuse NaN/inf, naming the first rows holding them.
    max_abs : float, optional
        Refuse magnitudes above this (e.g. 1e200 positions), naming the rows.
    what, unit : str
        Words for the message ("positions", "mm").
    min_rows : int
        Fewest rows (axis 0).

    >>> check_array([[1, 2, 3]], "measured", (None, 3)).shape
    (1, 3)
    """
    expected = f"{what} of shape {_shape_text(shape)}" if shape is not None else what
    expected += f" {unit}" if unit else ""
    a = as_real(x, name, expected)
    if shape is not None and not _shape_ok(a.shape, shape):
        hint = ""
        if len(shape) == 2 and a.ndim == 2 and shape[1] is not None and a.shape[0] == shape[1]:
            hint = f" (transposed? pass {name}.T)"
        raise ValueError(f"{name}: expected {expected}, got shape {a.shape}{hint}")
    if a.ndim and len(a) < min_rows:
        raise ValueError(f"{name}: expected {expected} with N >= {min_rows} rows, "
                         f"got {len(a)}")
    if finite and not np.isfinite(a).all():
        raise ValueError(f"{name}: NaN/inf in rows {bad_rows(a)} (expected finite {what}"
                         f"{' in ' + unit if unit else ''})")
    if max_abs is not None:
        with np.errstate(invalid="ignore"):
            big = np.abs(a) > max_abs
        if big.any():
            raise ValueError(f"{name}: {what} of magnitude above {max_abs:g}{' ' + unit if unit else ''}"
                             f" in rows {bad_rows(a, ~big)} (largest {np.nanmax(np.abs(a)):.3g});"
                             " implausible -- check the unit and the data")
    return a


def check_rigid(T, name: str, tol: float = 1e-6) -> np.ndarray:
    """``T`` as a float (4, 4) rigid transform (mm), or ``ValueError`` naming ``name``.

    Rotation part with ``R^T R = I`` (to ``tol``) and ``det R = +1``, last
    row ``(0, 0, 0, 1)``: ``2 * eye(4)`` (a scaling) is refused.

    >>> check_rigid(np.eye(4), "base").shape
    (4, 4)
    >>> try:
    ...     check_rigid(np.diag([1.0, 1, -1, 1]), "tool")
    ... except ValueError as e:
    ...     print(str(e)[-38:])
    rotation part is a reflection (det -1)
    """
    if isinstance(T, (str, bytes)):
        raise ValueError(f"{name}: expected a rigid transform (4, 4) mm, got text {_show(T)}")
    try:
        T = np.array(T, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a rigid transform (4, 4) mm, got "
                         f"{type(T).__name__}") from None
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ValueError(f"{name}: expected a finite rigid transform of shape (4, 4) mm, "
                         f"got shape {T.shape}" + ("" if T.shape != (4, 4) else
                                                   " with NaN/inf entries"))
    if np.abs(T[3] - [0, 0, 0, 1]).max() > tol:
        raise ValueError(f"{name}: expected a rigid transform (4, 4) mm with last row "
                         f"(0, 0, 0, 1), got {T[3].tolist()}")
    R = T[:3, :3]
    off = np.abs(R.T @ R - np.eye(3)).max()
    if off > tol:
        raise ValueError(f"{name}: expected a rigid transform (4, 4) mm, but its rotation "
                         f"part is not orthonormal (|R^T R - I| = {off:.3g} > {tol:g})")
    if np.linalg.det(R) < 0:
        raise ValueError(f"{name}: expected a rigid transform (4, 4) mm, but its rotation "
                         "part is a reflection (det -1)")
    return T


def distinct_poses(q: np.ndarray, tol: float = POSE_TOL) -> tuple:
    """Group poses closer than ``tol`` rad (largest joint difference) into one.

    q (N, n) rad -> (number of distinct poses, rows that repeat an earlier
    pose (sorted)). Transitive: a chain of poses each within ``tol`` of the
    next is one pose. Exact duplicates are the ``tol = 0`` case.

    >>> distinct_poses(np.array([[0.0, 0], [1e-6, 0], [1.0, 0]]))
    (2, [1])
    """
    q = np.asarray(q, dtype=float)
    if len(q) < 2:
        return len(q), []
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree
    if tol <= 0:
        _, first = np.unique(q, axis=0, return_index=True)
        rows = np.setdiff1d(np.arange(len(q)), first)
        return len(q) - len(rows), rows.tolist()
    pairs = cKDTree(q).query_pairs(r=tol, p=np.inf, output_type="ndarray")
    if len(pairs) == 0:
        return len(q), []
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(q),) * 2)
    k, labels = connected_components(graph, directed=False)
    _, first = np.unique(labels, return_index=True)
    return int(k), np.setdiff1d(np.arange(len(q)), first).tolist()
