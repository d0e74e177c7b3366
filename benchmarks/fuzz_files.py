"""Fuzz robocal's file readers: thousands of random mutations of valid files.

Valid files are made here (never the real data): a measurement CSV written by
``write_measurements``, a hand-written measurement CSV (no ``# end`` line), an
ipa-format CSV of made-up rows (``;``, decimal commas, CRLF, as many rows as
the published series D so that the row-count check is live), a saved result
of each calibration method (lm, frames, ga, de, nn, hybrid; tiny settings),
a TOML robot file and a URDF. Each is mutated at random (byte flips and
overwrites, truncation at every position of the small files, inserted and
deleted bytes and lines, duplicated, removed, renamed and permuted columns,
UTF-16 / Latin-1 / BOM / CRLF re-encodings, JSON values swapped for other
types, wrong shapes, deep nesting, removed and added keys) and read back.

Every outcome is one of

* ``read-equal``: read, equal to the original (required for the mutations
  that do not change the meaning: CRLF, a BOM, blank lines, permuted columns,
  re-indented JSON, no final newline ...);
* ``read-changed``: read, and what was read is what the mutated file says
  (checked against a plain reference parser for the CSVs; for results and
  robots: a valid object that predicts finite positions);
* ``refused``: a ``FileFormatError`` (or, for the URDF chain checks, a
  ``ValueError``) whose message names the file and whose error names the line
  or field;
* ``warned``: read with a ``UserWarning`` naming the file (``load_ipa``'s row
  count against the published series);
* ``undetectable``: a cut that leaves a valid file and that the format cannot
  show (documented: inside the last number of a CSV without a final newline
  that keeps a digit after the decimal mark, a cut at a line end of a file
  without a row count, a cut TOML file);

and a *bad* outcome is anything else: a bare library error (``KeyError``,
``UnicodeDecodeError``, ``JSONDecodeError``, ``RecursionError`` ...), an error
that does not name the file or the place, a neutral mutation read differently,
or a read that disagrees with the mutated file (a silent partial read).

Run: ``python benchmarks/fuzz_files.py [--n 4000] [--seed 0]``; prints the
counts per file kind and outcome and exits 1 on any bad outcome.
"""
from __future__ import annotations

import argparse
import collections
import csv
import json
import random
import re
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import robocal
from robocal import FileFormatError
from robocal.calibration import persistence as rio
from robocal.data import ipa as data_ipa

# --------------------------------------------------------------------------- templates
FAST = {"lm": {}, "frames": {}, "ga": dict(generations=2, population=6),
        "de": dict(maxiter=2, popsize=5), "nn": dict(epochs=2, hidden=(4,)),
        "hybrid": dict(epochs=2, hidden=(4,)), "geometric": {},
        "hybrid_cv": dict(harmonics=[2], networks=())}


def ipa_text(n_rows: int, rng) -> str:
    """Made-up rows in the ipa format (the column order of the published files)."""
    cols = (("Timestamp",) + data_ipa.GOAL_COLUMNS + data_ipa.JOINT_COLUMNS
            + (data_ipa.TEMPERATURE_COLUMN,) + data_ipa.POSITION_COLUMNS
            + data_ipa.ANGLE_COLUMNS + data_ipa.STD_POSITION_COLUMNS
            + data_ipa.STD_ANGLE_COLUMNS)
    lines = [";".join(cols)]
    for k in range(n_rows):
        v = np.concatenate([[20200101000000 + k], rng.uniform(-1, 1, 6), rng.uniform(-3, 3, 6),
                            [21.0 + rng.uniform()], rng.uniform(-2000, 2000, 3),
                            rng.uniform(-180, 180, 3), rng.uniform(0, 0.02, 6)])
        lines.append(";".join(f"{x:.6f}".replace(".", ",") for x in v))
    return "\r\n".join(lines) + "\r\n"


def make_templates(folder: Path, methods=tuple(FAST)) -> dict:
    """Valid files of each kind in ``folder``: name -> (path, reader kind)."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    robot = robocal.kr6r900()
    true = robot.with_errors(robocal.random_errors(robot, rng=1))
    q = robocal.sample_joints(robot, 40, rng=2)
    pos = true.fk(q)[:, :3, 3] + rng.normal(0, 0.01, (40, 3))
    out = {}
    out["measurements.csv"] = (robocal.write_measurements(folder / "measurements.csv", q[:12],
                                                          pos[:12], "deg"), "measurements")
    hand = folder / "hand.csv"
    rows = ["# my robot, joints in deg", "time,q1,q2,q3,q4,q5,q6,x,y,z"]
    rows += [",".join([str(k)] + [f"{v:.4f}" for v in np.rad2deg(q[k])]
                      + [f"{v:.3f}" for v in pos[k]]) for k in range(8)]
    hand.write_text("\n".join(rows))                   # no final newline
    out["hand.csv"] = (hand, "measurements")
    ipa_root = folder / "ipa"
    f = ipa_root / data_ipa.SERIES_FILES["D"]
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_bytes(ipa_text(data_ipa.SERIES_ROWS["D"], rng).encode())
    out["ipa-D.csv"] = (f, "ipa")
    for method in methods:
        res = robocal.calibrate(robot, q, pos, method=method, rng=0, **FAST[method])
        out[f"result-{method}.json"] = (robocal.save_result(res, folder / f"result-{method}.json"),
                                        "result")
    toml = folder / "robot.toml"
    toml.write_text((Path(__file__).resolve().parents[1] / "examples" / "kr6r900.toml")
                    .read_text())
    out["robot.toml"] = (toml, "toml")
    urdf = folder / "robot.urdf"
    urdf.write_text(robocal.to_urdf(robot, name="kr6"))
    out["robot.urdf"] = (urdf, "urdf")
    return out


# --------------------------------------------------------------------------- readers
def read(kind: str, path: Path):
    if kind == "measurements":
        return robocal.read_measurements(path, "deg")
    if kind == "ipa":
        return robocal.load_ipa(path.parents[1], "D")
    if kind == "result":
        return robocal.load_result(path)
    if kind == "toml":
        return robocal.kinematics.read_robot_file(path)
    return robocal.from_urdf(path)


def fingerprint(kind: str, value):
    """A comparable form of what a reader returned."""
    if kind == "measurements":
        return ("m", value.q.tobytes(), value.q.shape, value.measured_position.tobytes())
    if kind == "ipa":
        return ("ipa",) + tuple(None if getattr(value, k) is None else getattr(value, k).tobytes()
                                for k in ("q", "measured_position", "orientation", "commanded",
                                          "temperature", "timestamp", "position_std",
                                          "orientation_std"))
    if kind == "result":
        return json.dumps(rio.to_dict(value), sort_keys=True)
    r = value
    return ("robot", r.mdh.tobytes(), r.base.tobytes(), r.flange.tobytes(), r.limits.tobytes(),
            r.joint_sign.tobytes(), r.name)


def _ref_cells(line: str, sep: str):
    return [c.strip() for c in (line.split(sep) if sep == ";" else
                                next(csv.reader([line], strict=True)))]


def reference_csv(kind: str, data: bytes):
    """A plain reference parse of a (mutated) CSV: what it says, or None if it is not a
    plain file of that kind. Independent of robocal's reader (no shared code)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return None
    text = text.removeprefix("\ufeff")
    lines = [s.removesuffix("\r") for s in text.split("\n")]
    sep, dec = (";", ",") if kind == "ipa" else (",", ".")
    body = [s for s in lines if s.strip() and not s.lstrip().startswith("#")]
    if kind == "ipa":
        body = [s for s in lines if s.strip()]
    if len(body) < 2:
        return None
    try:
        header = _ref_cells(body[0], sep)
        rows = [[float(c.replace(dec, ".")) if re.fullmatch(r"[-+0-9.,eE]+", c) else None
                 for c in _ref_cells(s, sep)] for s in body[1:]]
    except (csv.Error, ValueError):
        return None
    if kind == "ipa":
        want = data_ipa.JOINT_COLUMNS + data_ipa.POSITION_COLUMNS
    else:
        nq = sum(1 for h in header if re.fullmatch(r"q[1-9]\d*", h))
        want = tuple(f"q{i}" for i in range(1, nq + 1)) + ("x", "y", "z")
    if len(set(header)) != len(header) or not all(w in header for w in want):
        return None
    idx = [header.index(w) for w in want]
    if any(len(r) != len(header) or any(r[i] is None for i in idx) for r in rows):
        return None
    v = np.array([[r[i] for i in idx] for r in rows])
    if kind == "ipa":
        return v[:, :6], v[:, 6:]
    return np.deg2rad(v[:, :-3]), v[:, -3:]


# --------------------------------------------------------------------------- mutations
def _lines(data: bytes):
    return data.split(b"\n")


def _join(lines):
    return b"\n".join(lines)


def m_flip(data, r):
    b = bytearray(data)
    for _ in range(r.randint(1, 3)):
        i = r.randrange(len(b))
        b[i] ^= 1 << r.randrange(8)
    return bytes(b), "flip", False


def m_set(data, r):
    b = bytearray(data)
    i = r.randrange(len(b))
    b[i] = r.choice([0, 0xFF, 0xC3, 0x80, ord(","), ord(";"), ord('"'), ord("\n"), ord("#"),
                     ord("-"), ord("."), ord("e"), ord("_"), ord(" "), r.randrange(256)])
    return bytes(b), "set-byte", False


def m_insert(data, r):
    i = r.randrange(len(data) + 1)
    junk = bytes(r.randrange(256) for _ in range(r.randint(1, 8)))
    return data[:i] + junk + data[i:], "insert-bytes", False


def m_delete(data, r):
    i = r.randrange(len(data))
    return data[:i] + data[i + r.randint(1, 20):], "delete-bytes", False


def m_random(data, r):
    return bytes(r.randrange(256) for _ in range(r.randint(0, 300))), "random-bytes", False


def m_truncate(data, r):
    i = r.randrange(len(data))
    return data[:i], "truncate", data[i:].strip() == b""


def m_line_delete(data, r):
    ls = _lines(data)
    i = r.randrange(len(ls))
    return _join(ls[:i] + ls[i + 1:]), "delete-line", ls[i].strip() == b""


def m_line_dup(data, r):
    ls = _lines(data)
    i = r.randrange(len(ls))
    return _join(ls[:i + 1] + [ls[i]] + ls[i + 1:]), "duplicate-line", ls[i].strip() == b""


def m_line_junk(data, r):
    ls = _lines(data)
    i = r.randrange(len(ls) + 1)
    junk = r.choice([b"1,2,3", b"nan", b"x;y", b"\xff\xfe", b"{", b"]", b"<a>", b"q1,q2",
                     b"#", b"# end: 3 rows", b";;;;", b"\"", b"[joints]"])
    return _join(ls[:i] + [junk] + ls[i:]), "insert-line", False


def m_line_swap(data, r):
    ls = _lines(data)
    i, j = r.randrange(len(ls)), r.randrange(len(ls))
    ls[i], ls[j] = ls[j], ls[i]
    return _join(ls), "swap-lines", ls[i] == ls[j]


def m_blank(data, r):
    ls = _lines(data)
    i = r.randrange(1, len(ls))
    return _join(ls[:i] + [b""] + ls[i:]), "blank-line", True


def m_crlf(data, r):
    return data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n"), "crlf", True


def m_lf(data, r):
    return data.replace(b"\r\n", b"\n"), "lf", True


def m_bom(data, r):
    return b"\xef\xbb\xbf" + data, "bom", True


def m_no_final_newline(data, r):
    return data.rstrip(b"\r\n"), "no-final-newline", True


def m_utf16(data, r):
    return data.decode("utf-8").encode(r.choice(["utf-16", "utf-16-le", "utf-32"])), \
        "utf-16", False


def m_latin1(data, r):
    text = data.decode("utf-8")
    i = r.randrange(len(text) + 1)
    return (text[:i] + r.choice("éäøß°µ") + text[i:]).encode("latin-1"), "latin-1", False


GENERIC = [m_flip, m_set, m_insert, m_delete, m_random, m_truncate, m_line_delete, m_line_dup,
           m_line_junk, m_line_swap, m_blank, m_crlf, m_lf, m_bom, m_no_final_newline, m_utf16,
           m_latin1]


def _table(data, sep):
    """(prefix lines, table rows as cell lists, suffix lines, line ending) of a CSV."""
    eol = b"\r\n" if b"\r\n" in data else b"\n"
    ls = data.decode("utf-8").replace("\r\n", "\n").split("\n")
    start = next(i for i, s in enumerate(ls) if s.strip() and not s.startswith("#"))
    stop = next((i for i in range(len(ls) - 1, -1, -1) if ls[i].strip()
                 and not ls[i].startswith("#")), len(ls) - 1) + 1
    return ls[:start], [s.split(sep) for s in ls[start:stop]], ls[stop:], eol


def _untable(pre, rows, post, sep, eol):
    return "\n".join(pre + [sep.join(r) for r in rows] + post).replace("\n", eol.decode()) \
        .encode()


def csv_mutation(kind):
    sep = ";" if kind == "ipa" else ","

    def m_columns(data, r):
        pre, rows, post, eol = _table(data, sep)
        n = len(rows[0])
        op = r.choice(["dup", "drop", "rename", "permute", "dup-name", "swap-cells"])
        if op == "dup":
            j = r.randrange(n)
            rows = [row[:j + 1] + [row[j]] + row[j + 1:] for row in rows]
        elif op == "drop":
            j = r.randrange(n)
            rows = [row[:j] + row[j + 1:] for row in rows]
        elif op == "rename":
            j = r.randrange(n)
            rows[0] = rows[0][:j] + [r.choice(["q7", "q0", "X", "", "q1", "time", "q01"])] \
                + rows[0][j + 1:]
        elif op == "dup-name":
            i, j = r.sample(range(n), 2)
            rows[0] = list(rows[0])
            rows[0][j] = rows[0][i]
        elif op == "swap-cells":
            k = r.randrange(1, len(rows))
            i, j = r.sample(range(n), 2)
            rows[k] = list(rows[k])
            rows[k][i], rows[k][j] = rows[k][j], rows[k][i]
        else:
            order = r.sample(range(n), n)
            rows = [[row[j] for j in order] for row in rows]
            return _untable(pre, rows, post, sep, eol), "permute-columns", True
        return _untable(pre, rows, post, sep, eol), f"column-{op}", False
    return m_columns


def _nodes(obj, path=()):
    yield path, obj
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _nodes(v, path + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _nodes(v, path + (i,))


def _set(obj, path, value):
    for k in path[:-1]:
        obj = obj[k]
    if value is _DELETE:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value


_DELETE = object()


def m_json(data, r):
    doc = json.loads(data)
    nodes = list(_nodes(doc))
    path, node = r.choice(nodes[1:])
    op = r.choice(["type", "type", "delete", "add-key", "deep", "shape", "number", "neutral"])
    if op == "neutral":
        return json.dumps(doc, indent=r.choice([None, 0, 2, 4])).encode(), "json-reformat", True
    if op == "delete" and isinstance(path[-1], str):
        _set(doc, path, _DELETE)
    elif op == "add-key" and isinstance(node, dict):
        node[r.choice(["__float__", "__x__", "extra", "__ndarray__", "fields"])] = 1
    elif op == "deep":
        d = r.choice([70, 1000, 100_000])
        _set(doc, path, "__DEEP__")
        text = json.dumps(doc, indent=1).replace('"__DEEP__"', "[" * d + "0" + "]" * d, 1)
        return text.encode(), "json-deep", False
    elif op == "shape":
        arrays = [p for p, v in nodes if isinstance(v, dict) and "__ndarray__" in v]
        p = r.choice(arrays)
        a = _get(doc, p)
        a["shape"] = r.choice([[len(a["__ndarray__"]) + 1], [-1], [0], list(reversed(a["shape"])),
                               a["shape"] + [1], [len(a["__ndarray__"])], "3", [1.5]])
        path = p
    elif op == "number" and isinstance(node, (int, float)) and not isinstance(node, bool):
        _set(doc, path, r.choice([node + 1, -node, node * 1e300, 0, 10**400]))
    else:
        _set(doc, path, r.choice([None, True, "x", "nan", 3, 2.5, [], {}, [1, 2], {"a": 1},
                                  {"__float__": "abc"}, {"__dataclass__": "robocal.nope"},
                                  {"__dataclass__": "builtins.dict", "fields": {}},
                                  {"__ndarray__": ["1"], "dtype": "float64", "shape": [1]},
                                  {"__ndarray__": [1], "dtype": "object", "shape": [1]}]))
        op = "type"
    return json.dumps(doc, indent=1, allow_nan=True).encode(), f"json-{op}", False


def _get(obj, path):
    for k in path:
        obj = obj[k]
    return obj


def m_toml_value(data, r):
    text = data.decode()
    nums = list(re.finditer(r"(?<![\w.])-?\d+(\.\d+)?", text))
    m = r.choice(nums)
    new = r.choice(['"7"', "true", "[1, 2]", "{a = 1}", "nan", "inf", "1e400", "-0", "7.5",
                    "[[1]]", '"deg"'])
    return (text[:m.start()] + new + text[m.end():]).encode(), "toml-value", False


def mutations_for(kind):
    extra = {"measurements": [csv_mutation("m")] * 3, "ipa": [csv_mutation("ipa")] * 3,
             "result": [m_json] * 6, "toml": [m_toml_value] * 3, "urdf": []}[kind]
    return GENERIC + extra


# --------------------------------------------------------------------------- oracle
LOCATED = re.compile(r"line \d+|field |joint |link |tip=|<robot>|no <joint>|root")


def _refusal_ok(e, path, kind):
    msg = str(e)
    if str(path) not in msg:
        return f"error does not name the file: {type(e).__name__}: {msg[:200]}"
    if isinstance(e, FileFormatError):
        if e.line is None and e.field is None and kind not in ("toml", "urdf"):
            return f"FileFormatError without line or field: {msg[:200]}"
        return None
    if type(e) is ValueError and kind in ("toml", "urdf") and LOCATED.search(msg):
        return None
    return f"not a FileFormatError: {type(e).__name__}: {msg[:200]}"


def _undetectable_cut(kind, original: bytes, mutated: bytes) -> bool:
    """A truncation the format cannot show (documented in the readers)."""
    if not original.startswith(mutated):
        return False
    if kind == "toml":
        return True                     # TOML has no end marker
    if kind in ("measurements", "ipa"):
        rest = original[len(mutated):]
        cut_line = mutated.split(b"\n")[-1]
        whole = (cut_line + rest.split(b"\n")[0]).rstrip(b"\r")
        if cut_line.strip() == b"" or cut_line.endswith(b"\r"):
            return True                 # cut at a line end: a file with fewer rows
        sep, dec = (b";", b",") if kind == "ipa" else (b",", b".")
        a, b = cut_line.split(sep), whole.split(sep)
        return len(a) == len(b) and re.fullmatch(rb"[-+]?\d+(" + re.escape(dec) + rb"\d+)?",
                                                 a[-1].strip()) is not None
    return False


def ref_rows(kind, data):
    return reference_csv(kind, data)[0]


def check(kind, path, original: bytes, mutated: bytes, label: str, neutral: bool, ref_value):
    """One mutation: (outcome, detail)."""
    path.write_bytes(mutated)
    if kind == "ipa" and not mutated.endswith(b"\n"):     # series B-D end with a line break
        neutral = False
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            value = read(kind, path)
    except (FileFormatError, ValueError) as e:
        why = _refusal_ok(e, path, kind)
        if why:
            return "BAD", why
        if neutral:
            return "BAD", f"neutral mutation refused: {str(e)[:200]}"
        return "refused", None
    except (FileNotFoundError, IsADirectoryError):
        return "BAD", "file vanished"
    except Exception as e:              # noqa: BLE001 -- anything else is a bad outcome
        return "BAD", f"bare {type(e).__name__}: {str(e)[:200]}"
    flagged = [w for w in caught if issubclass(w.category, UserWarning)
               and str(path) in str(w.message)]
    same = fingerprint(kind, value) == ref_value
    if neutral:
        return ("read-equal", None) if same else ("BAD", "neutral mutation read differently")
    if same:
        return "read-equal", None
    if kind in ("measurements", "ipa"):
        ref = reference_csv(kind, mutated)
        if ref is None:
            return "BAD", "read a file the reference parser cannot read"
        got = (value.q, value.measured_position)
        if not all(a.shape == b.shape and np.array_equal(a, b) for a, b in zip(got, ref)):
            return "BAD", "read values differ from what the file says"
    if flagged:
        return "warned", None
    if label == "truncate":
        if _undetectable_cut(kind, original, mutated):
            return "undetectable", None
        return "BAD", "a cut file read without an error or a warning (silent partial read)"
    if kind in ("measurements", "ipa") and len(value.q) != len(ref_rows(kind, original)):
        if kind == "measurements" and b"# end:" not in original:
            return "undetectable", None     # a file without a row count: another valid file
        return "BAD", "rows lost or added without an error or a warning"
    if kind == "result":
        r = value.robot
        q = np.clip(r.limits.mean(1), *r.limits.T)[None]
        if not np.isfinite(value.predict(q)).all():
            return "BAD", "loaded result predicts NaN/inf"
    return "read-changed", None


def fuzz(n: int, seed: int = 0, folder=None, methods=tuple(FAST), every_position=True,
         verbose=False):
    """Run ``n`` random mutations (and truncations at every position of the small files
    when ``every_position``); returns (counts {(file, outcome): k}, bad [(file, label, why)])."""
    folder = Path(folder or tempfile.mkdtemp(prefix="robocal-fuzz-"))
    templates = make_templates(folder / "templates", methods)
    r = random.Random(seed)
    counts, bad = collections.Counter(), []
    work = folder / "work"
    jobs = []
    names = sorted(templates)
    for k in range(n):
        jobs.append((names[k % len(names)], None))
    if every_position:
        for name, (path, kind) in templates.items():
            size = path.stat().st_size
            positions = range(size) if size <= 5000 else sorted(
                set(r.sample(range(size), 300)) | set(range(max(0, size - 400), size)))
            jobs += [(name, p) for p in positions]
    originals = {}
    for name, (path, kind) in templates.items():
        data = path.read_bytes()
        target = work / path.relative_to(folder / "templates")
        target.parent.mkdir(parents=True, exist_ok=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = fingerprint(kind, read(kind, path))
        originals[name] = (data, kind, target, ref, mutations_for(kind))
    for name, pos in jobs:
        data, kind, target, ref, muts = originals[name]
        if pos is None:
            mutated, label, neutral = r.choice(muts)(data, r)
        else:
            mutated, label, neutral = data[:pos], "truncate", data[pos:].strip() == b""
        outcome, why = check(kind, target, data, mutated, label, neutral, ref)
        counts[(name, outcome)] += 1
        if outcome == "BAD":
            bad.append((name, label, why, mutated))
            if verbose:
                print(f"BAD {name} {label}: {why}", file=sys.stderr)
    return counts, bad


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, default=4000, help="random mutations (default 4000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--keep", help="folder to keep the bad cases in")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    counts, bad = fuzz(args.n, args.seed, verbose=True)
    seconds = time.perf_counter() - t0
    outcomes = ["read-equal", "read-changed", "refused", "warned", "undetectable", "BAD"]
    files = sorted({f for f, _ in counts})
    print(f"{'file':<22}" + "".join(f"{o:>14}" for o in outcomes))
    for f in files:
        print(f"{f:<22}" + "".join(f"{counts[(f, o)]:>14}" for o in outcomes))
    print(f"{'total':<22}" + "".join(f"{sum(counts[(f, o)] for f in files):>14}"
                                    for o in outcomes))
    print(f"{sum(counts.values())} cases ({args.n} random mutations + truncations), seed "
          f"{args.seed}, {seconds:.1f} s")
    if args.keep and bad:
        keep = Path(args.keep)
        keep.mkdir(parents=True, exist_ok=True)
        for k, (name, label, why, data) in enumerate(bad):
            (keep / f"{k:04d}-{label}-{name}").write_bytes(data)
    for name, label, why, _ in bad[:30]:
        print(f"BAD {name} ({label}): {why}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
