"""Saved results keep loading when modules move: files name classes by stable names.

``tests/data/saved_0_1/`` holds one result per calibration method saved by robocal 0.1,
before the package moved into subpackages (its files name classes by module path,
e.g. ``robocal.calibration.CalibrationResult``), with the predictions that version made.
"""
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import robocal
from robocal.calibration import persistence

DATA = Path(__file__).parent / "data" / "saved_0_1"
EXPECTED = json.loads((DATA / "expected.json").read_text())
Q = np.array(EXPECTED["joints"])


@pytest.mark.parametrize("method", sorted(EXPECTED["methods"]))
def test_a_file_saved_by_robocal_0_1_loads_and_predicts_the_same(method, tmp_path):
    old = (DATA / f"{method}.json").read_text()
    assert '"robocal.calibration' in old or '"robocal.kinematics.SerialRobot"' in old  # module paths
    expected = EXPECTED["methods"][method]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = robocal.load_result(DATA / f"{method}.json")
    # the cross-validated hybrid's own type of 0.1 loads as the one hybrid result type
    assert type(result).__name__ == persistence.RENAMED_TYPES.get(expected["class"],
                                                                  expected["class"])
    assert result.method == method
    np.testing.assert_allclose(result.predict(Q), expected["predict"], rtol=0, atol=1e-9)
    assert result.train_mse == pytest.approx(expected["train_mse"], rel=1e-12)
    # saved again: today's version (2: stable class names only; 3: nominal framed), and the
    # same predictions and nominal robot
    path = robocal.save_result(result, tmp_path / "again.json")
    doc = json.loads(path.read_text())
    assert doc["version"] == persistence.VERSION >= 3
    names = set()

    def walk(v):
        if isinstance(v, dict):
            if "__dataclass__" in v:
                names.add(v["__dataclass__"])
            for x in v.values():
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)
    walk(doc["result"])
    assert names and names <= set(persistence.SAVED_TYPES), names
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = robocal.load_result(path)
    np.testing.assert_array_equal(again.predict(Q), result.predict(Q))
    np.testing.assert_array_equal(again.nominal.fk(Q), result.nominal.fk(Q))


def test_every_saved_type_resolves_to_its_class():
    for name in persistence.SAVED_TYPES:
        cls = persistence.saved_type(name)
        assert cls is not None and cls.__name__ == name
    for old, new in persistence.RENAMED_TYPES.items():
        assert old not in persistence.SAVED_TYPES
        assert persistence.saved_type(old) is persistence.saved_type(new) is not None


def test_the_hybrid_files_of_0_1_load_as_one_type_with_their_own_checks(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fixed = robocal.load_result(DATA / "hybrid.json")
        cv = robocal.load_result(DATA / "hybrid_cv.json")
    assert type(fixed) is type(cv) is robocal.HybridCalibrationResult
    assert (fixed.choice, fixed.network_choice) == (None, None)
    assert cv.choice is not None and cv.choice.fold_mse is None      # not recorded in 0.1
    np.testing.assert_array_equal(cv.frame, np.eye(4))             # not stored in 0.1
    # a fixed-choice file claiming the cross-validated method lacks its choices: refused
    doc = json.loads((DATA / "hybrid.json").read_text())
    doc["result"]["fields"]["method"] = "hybrid_cv"
    (tmp_path / "h.json").write_text(json.dumps(doc))
    with pytest.raises(robocal.FileFormatError, match=r"result\.parametric.*'geometric'"):
        robocal.load_result(tmp_path / "h.json")


def test_a_class_missing_from_the_table_is_refused_on_save(tmp_path):
    import dataclasses

    from robocal.calibration.problem import Encoding
    enc = Encoding("x", np.eye(2), np.zeros(2), np.zeros(2), np.ones(2))
    result = robocal.load_result(DATA / "lm.json")
    bad = dataclasses.replace(result, info={**result.info, "encoding": enc})
    with pytest.raises(ValueError, match="Encoding: it is not a saved type"):
        robocal.save_result(bad, tmp_path / "x.json")
    assert not (tmp_path / "x.json").exists()


@pytest.fixture(scope="module")
def lm_file(tmp_path_factory):
    r = robocal.kr6r900()
    true = r.with_errors(robocal.random_errors(r, rng=1))
    q = robocal.sample_joints(r, 30, rng=2)
    path = tmp_path_factory.mktemp("tamper") / "lm.json"
    robocal.save_result(robocal.calibrate(r, q, true.fk(q)[:, :3, 3], method="lm"), path)
    return json.loads(path.read_text())


@pytest.mark.parametrize("method", ["bogus", "nn", "hybrid_cv"])
def test_a_tampered_method_is_refused_on_load(lm_file, method, tmp_path):
    doc = json.loads(json.dumps(lm_file))
    doc["result"]["fields"]["method"] = method
    (tmp_path / "r.json").write_text(json.dumps(doc))
    with pytest.raises(robocal.FileFormatError, match=r"result\.method.*" + method):
        robocal.load_result(tmp_path / "r.json")


def test_a_table_that_does_not_match_its_robot_is_refused_on_load(lm_file, tmp_path):
    doc = json.loads(json.dumps(lm_file))
    errors = doc["result"]["fields"]["errors"]["__ndarray__"]
    errors[0] += 0.01                                   # rad: no longer robot - nominal
    (tmp_path / "r.json").write_text(json.dumps(doc))
    with pytest.raises(robocal.FileFormatError, match=r"result\.errors.*does not match"):
        robocal.load_result(tmp_path / "r.json")


def test_every_schema_names_every_field_of_its_class():
    """A field added to a class but not to its schema would silently not be saved."""
    import dataclasses
    for name, schema in persistence.SAVED_TYPES.items():
        cls = persistence.saved_type(name)
        assert [f.name for f in schema.fields] == \
            [f.name for f in dataclasses.fields(cls) if f.init], name


def _loaded(method):
    return _loaded_from(DATA / f"{method}.json")


@pytest.mark.parametrize("method", sorted(EXPECTED["methods"]))
def test_to_dict_from_dict_round_trip_predicts_the_same(method):
    """Each result type through its own to_dict / from_dict (as JSON text): the same
    predictions and nominal positions to 1e-12 mm, and the same document again."""
    result = _loaded(method)
    d = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        back = type(result).from_dict(d)
    assert type(back) is type(result)
    np.testing.assert_allclose(back.predict(Q), result.predict(Q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.predict(Q), EXPECTED["methods"][method]["predict"],
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.nominal.fk(Q), result.nominal.fk(Q), rtol=0, atol=1e-12)
    assert back.to_dict() == d


def test_a_joint_map_round_trips_through_its_schema():
    c = np.zeros((6, 3, 2))
    c[1, 2, 0] = 3e-4
    jmap = robocal.calibration.JointMap(c, np.array([[-3.0] * 6, [3.0] * 6]))   # (lo, hi)
    back = persistence.from_dict(json.loads(json.dumps(persistence.to_dict(jmap))))
    r = robocal.ur10()
    np.testing.assert_allclose(back.predict(r, Q), jmap.predict(r, Q), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(back.joint_range, jmap.joint_range)


def test_an_old_network_file_reads_its_old_field_names():
    """robocal 0.1 stored the network's output as ``target`` and its training history as
    ``val_mse``, ``train_mse``, ``holdout_mse``: read under today's names."""
    old = json.loads((DATA / "nn.json").read_text())["result"]["fields"]
    stored = old["network"]["fields"]["history"]["fields"]
    result = _loaded("nn")
    assert result.output == old["target"]
    for name in ("val_mse", "train_mse", "holdout_mse"):
        values = [float(v["__float__"]) if isinstance(v, dict) else v    # NaN as a marker
                  for v in stored[name]["__ndarray__"]]
        np.testing.assert_array_equal(getattr(result.network.history, f"{name}_axis_mm2"),
                                      values)


@pytest.mark.parametrize("method, path, value, match", [
    ("lm", ("errors", "__ndarray__", 0), {"__float__": "nan"}, r"result\.errors\): NaN/inf"),
    ("nn", ("network", "fields", "x_normalizer", "fields", "low", "dtype"), "int64",
     r"result\.network\.x_normalizer\.low\): array value 0: expected a number of dtype int64"),
    ("nn", ("network", "fields", "config", "fields", "hidden", "__tuple__", 0), "50",
     r"result\.network\.config\.hidden\[0\]\): expected int, got str"),
    ("hybrid_cv", ("choice", "fields", "candidates", "dtype"), "float64",
     r"result\.choice\.candidates\): expected a 1-D array of dtype kind 'iu'"),
    ("geometric", ("info", "identified", "fields", "status"), [1],
     r"result\.info\['identified'\]\.status\): expected dict, got list"),
])
def test_a_corrupted_field_is_named_with_the_file(method, path, value, match, tmp_path):
    doc = json.loads((DATA / f"{method}.json").read_text())
    obj = doc["result"]["fields"]
    for k in path[:-1]:
        obj = obj[k]
    obj[path[-1]] = value
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(robocal.FileFormatError, match=match) as e:
        robocal.load_result(f)
    assert str(e.value).startswith(str(f)) and "not a robocal result" in str(e.value)
    with pytest.raises(ValueError, match=match):            # the same from the dict
        robocal.calibration.persistence.from_dict(doc["result"])


def test_from_dict_refuses_another_result_type():
    d = _loaded("lm").to_dict()
    with pytest.raises(ValueError, match=r"field result\): expected a NNCalibrationResult, "
                                         r"got a CalibrationResult"):
        robocal.NNCalibrationResult.from_dict(d)


def test_a_free_value_this_version_no_longer_reads_says_how_to_convert_it(tmp_path):
    doc = json.loads((DATA / "lm.json").read_text())
    doc["result"]["fields"]["info"]["source"] = {"__path__": "/data/run1.csv"}
    (tmp_path / "p.json").write_text(json.dumps(doc))
    with pytest.raises(robocal.FileFormatError, match=r"result\.info\['source'\]\).*__path__"
                                                      r".*write the text"):
        robocal.load_result(tmp_path / "p.json")
    doc["result"]["fields"]["info"]["source"] = "/data/run1.csv"       # converted: loads
    (tmp_path / "p.json").write_text(json.dumps(doc))
    assert _loaded_from(tmp_path / "p.json").info["source"] == "/data/run1.csv"


def _loaded_from(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return robocal.load_result(path)
