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
