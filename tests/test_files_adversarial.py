"""Damaged, foreign and tampered files: every reader refuses with the file and the place.

Readers: ``read_measurements``, ``load_ipa`` / ``read_semicolon_csv``,
``load_result``, ``read_robot_file``, ``from_urdf``; writers: ``atomic_write``
(``write_measurements``, ``save_result``); and the command line. Each refusal
is a :class:`robocal.FileFormatError` (a ``ValueError``) whose message names
the file and the line (text files) or the field (result files). The last
tests run a few hundred mutations of :mod:`benchmarks/fuzz_files.py` with a
fixed seed.
"""
import importlib.util
import json
import os
import re
import stat
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robocal
from robocal import FileFormatError
from robocal.cli import main
from robocal.data import ipa as data_ipa

ROOT = Path(__file__).resolve().parent.parent
ROBOT = robocal.kr6r900()
Q = robocal.sample_joints(ROBOT, 12, rng=3)
POS = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1)).fk(Q)[:, :3, 3]
HEADER = "q1,q2,q3,q4,q5,q6,x,y,z"
ROW = "0.1,0.2,0.3,0.4,0.5,0.6,900.5,-10.25,400.125"


def refused(call, path, place=None, match=None):
    """``call()`` must raise FileFormatError naming ``path`` and ``place`` (a regex)."""
    with pytest.raises(FileFormatError) as info:
        call()
    msg = str(info.value)
    assert str(path) in msg, msg
    if place is not None:
        assert re.search(place, msg), msg
    if match is not None:
        assert re.search(match, msg), msg
    assert "Traceback" not in msg
    return info.value


@pytest.fixture
def csv_file(tmp_path):
    return robocal.write_measurements(tmp_path / "m.csv", Q, POS, "rad")


def read_m(path):
    return lambda: robocal.read_measurements(path, "rad")


# --------------------------------------------------------------------------- measurement CSV
def test_every_cut_of_a_written_file_is_refused(tmp_path):
    """A file written by robocal ends with '# end: N rows': a cut at any byte is refused."""
    data = robocal.write_measurements(tmp_path / "m.csv", Q[:3], POS[:3], "rad").read_bytes()
    cut = tmp_path / "cut.csv"
    for k in range(len(data)):
        cut.write_bytes(data[:k])
        if data[k:].strip() == b"":
            continue                               # only the final newline removed
        e = refused(read_m(cut), cut, r"line \d+")
        assert e.line is not None
    cut.write_bytes(data.rstrip(b"\n"))              # without the final newline: the same file
    np.testing.assert_array_equal(robocal.read_measurements(cut, "rad").q, Q[:3])


@pytest.mark.parametrize("edit, place, match", [
    (lambda t: t.replace("# end: 12 rows", "# end: 11 rows"), "line 15", "says 11 rows.*holds 12"),
    (lambda t: t.replace("# end: 12 rows", "# end: 12 ro"), "line 15", "malformed end line"),
    (lambda t: t + ROW + "\n", "line 16", "after the '# end' line"),
    (lambda t: "\n".join(t.split("\n")[:5] + t.split("\n")[6:]), "line 14", "holds 11"),
    (lambda t: t.replace("# end: 12 rows\n", ""), "line 14", "lacks the '# end: N rows'"),
])
def test_end_line_guards_rows(tmp_path, csv_file, edit, place, match):
    csv_file.write_text(edit(csv_file.read_text()))
    refused(read_m(csv_file), csv_file, place, match)


@pytest.mark.parametrize("tail, place, match", [
    (ROW[:20], r"line 3\b", "expected 9 comma-separated cells, found 6"),   # a short last row
    (ROW.rsplit(",", 1)[0] + ",", r"line 3, column 'z'", "empty cell"),        # empty last cell
    (ROW[:-4] + ".", r"line 3, column 'z'", r"not a number: '400\.'"),       # cut after the '.'
    (ROW.rsplit(",", 1)[0] + ",-", r"line 3, column 'z'", "not a number: '-'"),
    (ROW[:-6] + "e", r"line 3, column 'z'", "not a number: '4e'"),
])
def test_hand_written_file_cut_in_its_last_row(tmp_path, tail, place, match):
    """Without a final newline and without an '# end' line, what a cut leaves is refused
    where it shows: a short row, an empty last cell, a fragment that is not a number."""
    f = tmp_path / "hand.csv"
    f.write_text(f"{HEADER}\n{ROW}\n{tail}")
    refused(read_m(f), f, place, match)


def test_hand_written_file_without_final_newline_is_valid(tmp_path):
    """A complete last row without a newline reads (a cut leaving '400.12' for '400.125'
    cannot be told from it: documented in read_measurements)."""
    f = tmp_path / "hand.csv"
    f.write_text(f"{HEADER}\n{ROW}\n{ROW[:-1]}")
    m = robocal.read_measurements(f, "rad")
    assert m.measured_position[1, 2] == 400.12 and len(m) == 2


@pytest.mark.parametrize("header, match", [
    ("q1,q2,q3,q5,q6,x,y,z", r"joint column\(s\) \['q4'\] missing between q1 and q6"),
    ("q1,q3,x,y,z", r"\['q2'\] missing"),
    ("q2,q3,x,y,z", r"\['q1'\] missing"),
    ("q1,q2,x,y,z,x", r"names column 'x' twice \(columns 3 and 6\)"),
    ("q1,q1,x,y,z", r"names column 'q1' twice"),
    ("q1,q2,x,y,z,", r"header column 6 has no name"),
    ("q1,,x,y,z", r"header column 2 has no name"),
    ("q0,q1,x,y,z", r"joint column 'q0'"),
    ("q01,q2,x,y,z", r"joint column 'q01'"),
    ("q1,q2,x,y", r"no column\(s\) \['z'\]"),
    ("time,x,y,z", r"no joint columns"),
])
def test_bad_headers_name_the_column(tmp_path, header, match):
    n = len(header.split(","))
    f = tmp_path / "h.csv"
    f.write_text(f"# joints\n{header}\n" + ",".join(["1.0"] * n) + "\n")
    refused(read_m(f), f, r"line 2\b", match)


@pytest.mark.parametrize("cell, match", [
    ("1_000", "not a number: '1_000'"), ("١٢", "not a number"), ("12.", r"not a number: '12\.'"),
    ("0x1p3", "not a number"), ("", "empty cell"), ("nan", "non-finite"), ("-inf", "non-finite"),
    ("1e999", "non-finite"), ('"1.5', "malformed CSV"),
])
def test_cells_must_be_plain_finite_numbers(tmp_path, cell, match):
    f = tmp_path / "c.csv"
    f.write_text(f"{HEADER}\n{ROW}\n" + ROW.replace("900.5", cell) + "\n")
    refused(read_m(f), f, r"line 3" + ("" if '"' in cell else r", column 'x'"), match)


def test_a_quoted_header_and_numbers_read(tmp_path):
    f = tmp_path / "q.csv"
    f.write_text('"q1","x","y","z"\n"1.5",2,3,4\n')
    m = robocal.read_measurements(f, "rad")
    assert m.q.tolist() == [[1.5]] and m.measured_position.tolist() == [[2.0, 3.0, 4.0]]


# --------------------------------------------------------------------------- every reader
def _ipa_header():
    return ";".join(("Timestamp",) + data_ipa.GOAL_COLUMNS + data_ipa.JOINT_COLUMNS
                    + (data_ipa.TEMPERATURE_COLUMN,) + data_ipa.POSITION_COLUMNS
                    + data_ipa.ANGLE_COLUMNS + data_ipa.STD_POSITION_COLUMNS
                    + data_ipa.STD_ANGLE_COLUMNS)


def _ipa_row(k):
    return ";".join(["20200101" + str(k)] + ["0,5"] * 25)


def _ipa_file(root, text_bytes):
    f = root / data_ipa.SERIES_FILES["D"]
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_bytes(text_bytes)
    return f


def _valid_bytes(kind, tmp_path):
    if kind == "csv":
        return robocal.write_measurements(tmp_path / "v.csv", Q[:3], POS[:3], "rad").read_bytes()
    if kind == "ipa":
        return ("\r\n".join([_ipa_header()] + [_ipa_row(k) for k in range(3)]) + "\r\n").encode()
    if kind == "result":
        res = robocal.calibrate(ROBOT, Q, POS, method="frames")
        return robocal.save_result(res, tmp_path / "v.json").read_bytes()
    if kind == "toml":
        return (ROOT / "examples" / "kr6r900.toml").read_bytes()
    return robocal.to_urdf(ROBOT).encode()


READERS = {
    "csv": ("m.csv", lambda f: robocal.read_measurements(f, "rad")),
    "ipa": (data_ipa.SERIES_FILES["D"], lambda f: robocal.load_ipa(f.parents[1], "D")),
    "result": ("r.json", robocal.load_result),
    "toml": ("robot.toml", robocal.kinematics.read_robot_file),
    "urdf": ("robot.urdf", robocal.from_urdf),
}


def _write(tmp_path, kind, data: bytes) -> Path:
    f = tmp_path / "in" / READERS[kind][0]
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_bytes(data)
    return f


def _read(kind, f):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)       # load_ipa's row count
        return READERS[kind][1](f)


@pytest.mark.parametrize("kind", sorted(READERS))
def test_non_utf8_bytes_name_the_file_and_line(tmp_path, kind):
    lines = _valid_bytes(kind, tmp_path).split(b"\n")
    lines[2] = lines[2][:3] + b"\xff\xfe" + lines[2][3:]
    f = _write(tmp_path, kind, b"\n".join(lines))
    e = refused(lambda: _read(kind, f), f, r"line 3\b", r"not UTF-8 text \(byte 0xff")
    assert e.line == 3


@pytest.mark.parametrize("kind", sorted(READERS))
@pytest.mark.parametrize("encoding", ["utf-16", "utf-32"])
def test_utf16_text_is_refused(tmp_path, kind, encoding):
    f = _write(tmp_path, kind, _valid_bytes(kind, tmp_path).decode().encode(encoding))
    refused(lambda: _read(kind, f), f, r"line 1\b")


@pytest.mark.parametrize("kind", sorted(READERS))
def test_a_bom_and_crlf_read_the_same(tmp_path, kind):
    data = _valid_bytes(kind, tmp_path)
    f = _write(tmp_path, kind, data)
    before = _read(kind, f)
    f.write_bytes(b"\xef\xbb\xbf" + data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n"))
    after = _read(kind, f)
    if kind == "result":
        assert json.dumps(before.to_dict()) == json.dumps(after.to_dict())
    else:
        np.testing.assert_array_equal(getattr(before, "q", getattr(before, "mdh", None)),
                                      getattr(after, "q", getattr(after, "mdh", None)))


@pytest.mark.parametrize("kind", ["csv", "ipa", "result", "toml", "urdf"])
@pytest.mark.parametrize("content", [b"", b"\n\n", b"   "])
def test_empty_files(tmp_path, kind, content):
    f = _write(tmp_path, kind, content)
    refused(lambda: _read(kind, f), f)


@pytest.mark.parametrize("kind, text, match", [
    ("csv", HEADER + "\n", "no data rows"),
    ("csv", "# robocal measurements: joints in rad\n" + HEADER + "\n# end: 0 rows\n",
     "no data rows"),
    ("ipa", _ipa_header() + "\r\n", "no data rows"),
])
def test_header_only_files(tmp_path, kind, text, match):
    f = _write(tmp_path, kind, text.encode())
    refused(lambda: _read(kind, f), f, r"line \d+", match)


def test_ipa_duplicate_column_and_strict_numbers(tmp_path):
    header = _ipa_header().replace("measurement_temperature", "measurement_x")
    f = _ipa_file(tmp_path, "\n".join([header, _ipa_row(0)]).encode())
    refused(lambda: _read("ipa", f), f, r"line 1\b", "names column 'measurement_x' twice")
    for cell, match in (("1_5", "not a number"), ("12,", "not a number"), ("", "empty cell"),
                        ("-", "not a number")):
        row = _ipa_row(1).rsplit(";", 1)[0] + ";" + cell
        f = _ipa_file(tmp_path, "\n".join([_ipa_header(), _ipa_row(0), row]).encode())
        refused(lambda: _read("ipa", f), f, r"line 3, column 'measurement_std_rz'", match)


def test_ipa_row_count_against_the_published_series(tmp_path):
    _ipa_file(tmp_path, "\n".join([_ipa_header(), _ipa_row(0), _ipa_row(1), ""]).encode())
    with pytest.warns(UserWarning, match="2 data rows, but the published series D has 632"):
        assert len(robocal.load_ipa(tmp_path, "D")) == 2


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.binary(max_size=400), kind=st.sampled_from(sorted(READERS)))
def test_random_bytes_are_read_or_refused_with_the_file(tmp_path, data, kind):
    f = _write(tmp_path, kind, data)
    try:
        _read(kind, f)
    except FileFormatError as e:
        assert str(f) in str(e) and (e.line is not None or e.field is not None
                                     or kind in ("toml", "urdf"))
    except ValueError as e:                        # URDF chain checks: plain, but named
        assert type(e) is ValueError and kind == "urdf" and str(f) in str(e)


# --------------------------------------------------------------------------- results
@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    d = tmp_path_factory.mktemp("results")
    res = robocal.calibrate(ROBOT, Q, POS, method="lm")
    f = robocal.save_result(res, d / "lm.json")
    return res, json.loads(f.read_text())


def _tamper(doc, path, value):
    obj = doc
    for k in path[:-1]:
        obj = obj[k]
    if value is KeyError:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value
    return doc


F = ("result", "fields")
TAMPER = [
    (F + ("errors",), KeyError, r"field result\.errors\): missing"),
    (F + ("method",), 5, r"field result\.method\): expected str, got int"),
    (F + ("seconds",), "fast", r"field result\.seconds\): expected float"),
    (F + ("errors", "shape"), [6, 5], r"field result\.errors\): array values: expected a list "
                                      r"of 30 values"),
    (F + ("errors", "shape"), [-1], r"field result\.errors\): array shape"),
    (F + ("errors", "dtype"), "object", r"field result\.errors\): array dtype"),
    (F + ("errors", "__ndarray__", 0), "0.1", r"field result\.errors\): array value 0"),
    (F + ("errors", "__ndarray__", 0), {"__float__": "abc"}, r"field result\.errors\[0\]\)"),
    (F + ("history",), [1, 2], r"field result\.history\): expected dict"),
    (F + ("history", "train_mse"), KeyError, r"field result\.history\['train_mse'\]\): missing"),
    (F + ("robot", "fields", "mdh", "shape"), [4, 6], r"field result\.robot\)"),
    (F + ("identifiability", "fields", "free", "dtype"), "float64",
     r"field result\.identifiability\.free\)"),
    (F + ("extra",), 1, r"field result\.extra\): CalibrationResult has no field"),
    (("result", "__dataclass__"), "os.system", r"field result\): refusing to rebuild"),
    (("result", "__dataclass__"), "robocal.cli.main", r"not a robocal dataclass"),
    (("result",), KeyError, r"field result\): missing"),
    (("version",), "1", r"field version\): expected a version number"),
    (("version",), 99, r"field version\).*newer robocal"),
    (("summary",), [1], r"field summary\): expected a dict"),
    (("format",), "other", r"field format\).*format 'robocal.calibration_result' expected"),
]


@pytest.mark.parametrize("path, value, match", TAMPER,
                         ids=[".".join(map(str, p)) + f"={v!r}"[:20] for p, v, _ in TAMPER])
def test_tampered_results_name_the_field(tmp_path, saved, path, value, match):
    _tampered_file_is_refused(tmp_path, saved[1], path, value, match)


def _tampered_file_is_refused(tmp_path, document, path, value, match):
    """``document`` with the value at ``path`` replaced is refused, naming the field."""
    doc = _tamper(json.loads(json.dumps(document)), path, value)
    f = tmp_path / "t.json"
    f.write_text(json.dumps(doc))
    e = refused(lambda: robocal.load_result(f), f, match=match)
    assert e.field is not None


def test_errors_of_the_wrong_shape_for_the_robot(tmp_path, saved):
    """A (5, 4) errors table (a 5-joint robot's) in a result of a 6-joint robot."""
    doc = json.loads(json.dumps(saved[1]))
    err = doc["result"]["fields"]["errors"]
    err["__ndarray__"], err["shape"] = err["__ndarray__"][:20], [5, 4]
    f = tmp_path / "t.json"
    f.write_text(json.dumps(doc))
    refused(lambda: robocal.load_result(f), f,
            match=r"field result\.errors\): expected MDH errors for a robot of 6 joints of "
                  r"shape \(6, 4\), got shape \(5, 4\)")


@pytest.mark.parametrize("depth", [70, 1000, 200_000])
def test_deeply_nested_json(tmp_path, saved, depth):
    text = json.dumps(_tamper(json.loads(json.dumps(saved[1])), F + ("info",), "DEEP"))
    f = tmp_path / "d.json"
    f.write_text(text.replace('"DEEP"', "[" * depth + "0" + "]" * depth))
    refused(lambda: robocal.load_result(f), f, match="nested")


def test_invalid_json_names_the_line(tmp_path, saved):
    text = json.dumps(saved[1], indent=1).split("\n")
    text[7] = text[7] + ","
    f = tmp_path / "j.json"
    f.write_text("\n".join(text))
    e = refused(lambda: robocal.load_result(f), f, r"line \d+", "invalid JSON")
    assert e.line in (8, 9)


def test_a_result_whose_network_does_not_chain(tmp_path):
    res = robocal.calibrate(ROBOT, Q, POS, method="nn", rng=0, epochs=2, hidden=(4,))
    doc = json.loads(robocal.save_result(res, tmp_path / "nn.json").read_text())
    layers = doc["result"]["fields"]["network"]["fields"]["model"]["__torch_sequential__"]
    last = [layer for layer in layers if "Linear" in layer][-1]["Linear"]["weight"]
    last["__ndarray__"], last["shape"] = last["__ndarray__"][:3 * 3], [3, 3]
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(doc))
    refused(lambda: robocal.load_result(f), f,
            match=r"field result\.network\.model\): stored network layer \d+: takes 3 inputs, "
                  r"but the layer before gives 4")


@pytest.fixture(scope="module")
def saved_cv(tmp_path_factory):
    """A hybrid_cv result (geometric stage, its choices) as saved."""
    q = robocal.sample_joints(ROBOT, 30, rng=4)
    pos = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1)).fk(q)[:, :3, 3]
    res = robocal.calibrate(ROBOT, q, pos, method="hybrid_cv", rng=0, harmonics=[2],
                            networks=())
    f = robocal.save_result(res, tmp_path_factory.mktemp("cv") / "cv.json")
    return res, json.loads(f.read_text())


def _array(values, shape):
    return {"__ndarray__": values, "dtype": "float64", "shape": shape}


TAMPER_CV = [
    (F + ("method",), "geometric", r"field result\.method\): expected one of \['hybrid', 'hybrid_cv'\]"),
    (F + ("parametric", "fields", "method"), "lm", r"field result\.parametric\.info\['tool'\]\): "
                                                   r"expected a probe offset"),
    (F + ("parametric", "fields", "method"), "frames", r"field result\.parametric\.info"),
    (F + ("parametric", "fields", "info", "tool"), _array([0.0, 0.0, 1.0], [3]),
     r"field result\.parametric\.info\['tool'\]\): expected a rigid transform"),
    (F + ("parametric", "fields", "info", "ridge"), -1.0,
     r"field result\.parametric\.info\['ridge'\]\): expected a ridge strength"),
    (F + ("parametric", "fields", "info", "identified"), KeyError,
     r"field result\.parametric\.info\['identified'\]\): expected a IdentifiedParameters"),
    (F + ("choice", "fields", "cv_mse"), _array([1.0], [1]),
     r"field result\.choice\.cv_mse\): expected one held-out MSE"),
    (F + ("choice", "fields", "harmonics"), 7, r"field result\.choice\.harmonics\)"),
    (F + ("choice",), None, r"field result\.choice\)"),
    (F + ("network_choice", "fields", "hidden"), {"__tuple__": [4]},
     r"field result\.network_choice\.hidden\)"),
    (F + ("history", "val_mse"), KeyError, r"field result\.history\['val_mse'\]\): missing"),
    (F + ("nominal", "fields", "mdh", "shape"), [4, 6], r"field result\.nominal\)"),
    (F + ("network",), 3, r"field result\.network\)"),
]


@pytest.mark.parametrize("path, value, match", TAMPER_CV,
                         ids=[".".join(map(str, p)) + f"={v!r}"[:20] for p, v, _ in TAMPER_CV])
def test_tampered_hybrid_cv_results_name_the_field(tmp_path, saved_cv, path, value, match):
    _tampered_file_is_refused(tmp_path, saved_cv[1], path, value, match)


def test_untampered_hybrid_cv_file_loads(tmp_path, saved_cv):
    f = tmp_path / "ok.json"
    f.write_text(json.dumps(saved_cv[1]))
    back = robocal.load_result(f)
    np.testing.assert_array_equal(back.predict(Q), saved_cv[0].predict(Q))


# --------------------------------------------------------------------------- writing
def test_writing_into_a_missing_folder_names_the_folder(tmp_path):
    target = tmp_path / "nowhere" / "m.csv"
    with pytest.raises(FileNotFoundError) as info:
        robocal.write_measurements(target, Q, POS, "rad")
    msg = str(info.value)
    assert f"the folder {tmp_path / 'nowhere'} does not exist" in msg and ".tmp" not in msg
    (tmp_path / "file").write_text("x")
    with pytest.raises(NotADirectoryError, match="is not a folder"):
        robocal.write_measurements(tmp_path / "file" / "m.csv", Q, POS, "rad")


@pytest.mark.parametrize("overwrite", [False, True])
def test_save_result_onto_a_folder_says_so(tmp_path, saved, overwrite):
    (tmp_path / "out.json").mkdir()
    with pytest.raises(IsADirectoryError, match=r"out\.json: is a folder; give the name of a file"):
        robocal.save_result(saved[0], tmp_path / "out.json", overwrite=overwrite)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_files_get_the_usual_mode(tmp_path, saved):
    old = os.umask(0o022)
    try:
        f = robocal.save_result(saved[0], tmp_path / "r.json")
        g = robocal.write_measurements(tmp_path / "m.csv", Q, POS, "rad")
        assert stat.S_IMODE(f.stat().st_mode) == stat.S_IMODE(g.stat().st_mode) == 0o644
        os.chmod(f, 0o600)                          # a replaced file keeps its own mode
        robocal.save_result(saved[0], f, overwrite=True)
        assert stat.S_IMODE(f.stat().st_mode) == 0o600
        os.umask(0o077)
        h = robocal.filecheck.atomic_write(tmp_path / "x.txt", "x")
        assert stat.S_IMODE(h.stat().st_mode) == 0o600
    finally:
        os.umask(old)


def test_nothing_saved_is_lost_on_a_failed_save(tmp_path, saved):
    f = robocal.save_result(saved[0], tmp_path / "r.json")
    before = f.read_bytes()
    with pytest.raises(FileExistsError):
        robocal.save_result(saved[0], f)
    with pytest.raises(ValueError):
        robocal.save_result(robocal.Measurements(np.zeros((1, 6)), np.zeros((1, 3)),
                                                    object()), f, overwrite=True)
    assert f.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


# --------------------------------------------------------------------------- command line
def test_cli_file_errors_are_messages_with_exit_2(tmp_path, saved, capsys):
    good = robocal.save_result(saved[0], tmp_path / "good.json")
    doc = json.loads(good.read_text())
    doc["result"]["fields"]["errors"]["shape"] = [6, 5]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    summ = json.loads(good.read_text())
    summ["summary"]["data"] = {"parameters": [{"name": "dd1"}]}
    tampered = tmp_path / "summary.json"
    tampered.write_text(json.dumps(summ))
    latin = tmp_path / "latin.csv"
    latin.write_bytes(f"# caf\xe9\n{HEADER}\n{ROW}\n".encode("latin-1"))
    cut = tmp_path / "cut.csv"
    cut.write_bytes(robocal.write_measurements(tmp_path / "w.csv", Q, POS, "rad")
                    .read_bytes()[:300])
    cases = [
        (["report", bad], [str(bad), "field result.errors"]),
        (["report", tampered], [str(tampered), "field summary.data.parameters[0]"]),
        (["report", latin], [str(latin), "line 1", "not UTF-8"]),      # not a result at all
        (["calibrate", latin, "--robot", "kr6r900", "--unit", "rad", "--out", tmp_path / "o"],
         [str(latin), "line 1", "not UTF-8"]),
        (["calibrate", cut, "--robot", "kr6r900", "--unit", "rad", "--out", tmp_path / "o"],
         [str(cut), "line"]),
        (["compensate", good, cut, "--unit", "rad", "--out", tmp_path / "c.csv"],
         [str(cut), "line"]),
    ]
    for argv, parts in cases:
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        assert code == 2, (argv, err)
        assert all(p in err for p in parts), err
        assert "Traceback" not in err
    assert not (tmp_path / "o.json").exists() and not (tmp_path / "c.csv").exists()


# --------------------------------------------------------------------------- the fuzzer
def _fuzz_module():
    spec = importlib.util.spec_from_file_location("fuzz_files",
                                                  ROOT / "benchmarks" / "fuzz_files.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fuzz():
    return _fuzz_module()


def test_fuzz_a_few_hundred_mutations(fuzz, tmp_path):
    """Every mutation is read (as the file says) or refused with the file and the place."""
    counts, bad = fuzz.fuzz(300, seed=0, folder=tmp_path,
                            methods=("lm", "frames", "hybrid", "hybrid_cv"),
                            every_position=False)
    assert not bad, [b[:3] for b in bad[:10]]
    assert sum(counts.values()) == 300
    by_outcome = {o: sum(v for (_, oc), v in counts.items() if oc == o) for _, o in counts}
    assert by_outcome["refused"] > 150 and by_outcome["read-equal"] > 10


def test_fuzz_every_cut_of_the_small_files(fuzz, tmp_path):
    templates = fuzz.make_templates(tmp_path / "t2", ("lm",))
    for name in ("measurements.csv", "robot.urdf"):
        path, kind = templates[name]
        data = path.read_bytes()
        target = tmp_path / "cut" / name
        target.parent.mkdir(exist_ok=True)
        ref = fuzz.fingerprint(kind, fuzz.read(kind, path))
        for k in range(0, len(data), 7):
            outcome, why = fuzz.check(kind, target, data, data[:k], "truncate",
                                      data[k:].strip() == b"", ref)
            assert outcome in ("refused", "read-equal"), (name, k, why)


def test_the_fuzz_oracle_catches_bad_readers(fuzz, tmp_path, monkeypatch):
    """The oracle is not vacuous: a reader that drops the last row, one that raises a bare
    KeyError and one whose error does not name the file are all caught."""
    templates = fuzz.make_templates(tmp_path / "t", ("lm",))
    path, kind = templates["measurements.csv"]
    data = path.read_bytes()
    ref = fuzz.fingerprint(kind, fuzz.read(kind, path))
    target = tmp_path / "w.csv"
    real = fuzz.read

    def partial(kind, p):
        m = real(kind, p)
        return robocal.Measurements(m.q[:-1], m.measured_position[:-1], p)
    monkeypatch.setattr(fuzz, "read", partial)
    assert fuzz.check(kind, target, data, data, "crlf", True, ref)[0] == "BAD"
    assert fuzz.check(kind, target, data, data.replace(b"0.", b"1.", 1), "flip", False,
                      ref)[0] == "BAD"

    def bare(kind, p):
        raise KeyError("q1")
    monkeypatch.setattr(fuzz, "read", bare)
    assert fuzz.check(kind, target, data, data[:10], "truncate", False, ref)[0] == "BAD"

    def anonymous(kind, p):
        raise FileFormatError("elsewhere.csv", "bad", line=1)
    monkeypatch.setattr(fuzz, "read", anonymous)
    assert fuzz.check(kind, target, data, data[:10], "truncate", False, ref)[0] == "BAD"


def test_docstring_examples():
    import doctest

    from robocal import filecheck
    from robocal.calibration import persistence as io
    from robocal.kinematics import robot_file, urdf
    for module in (filecheck, io, data_ipa, robot_file, urdf):
        assert doctest.testmod(module).failed == 0, module.__name__
