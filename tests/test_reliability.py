"""Every public entry point, fed bad input, fails with a clear ``ValueError``.

"Clear" means: the exception is a ``ValueError`` (``FileNotFoundError`` for a
missing file, ``FileExistsError`` for a file that would be overwritten) whose
message starts with the argument's name (or the file and line) and says what
was expected -- never a bare numpy/torch message from deep inside.

Decisions recorded here (and in the package docstrings):

* an empty batch is fine for the pure functions (``robot.fk``, ``fk_tables``,
  the planar equations: they return empty arrays), but an error for anything
  that consumes data (``make_dataset`` with joints, ``calibrate``,
  ``compensate``, ``write_measurements``);
* duplicated poses given to ``calibrate`` *warn* (``UserWarning`` naming the
  rows: repeat measurements are legitimate and average the noise) and only
  the distinct poses count towards the minimum number of poses, so a data
  set of one pose repeated is an error;
* positions that look like metres (all below 5 in magnitude on a robot
  reaching ~1 m) are an error for ``calibrate`` and ``compensate``.

Every case uses a few poses and iterations; the module runs in seconds.
"""
import dataclasses
import json
import re

import numpy as np
import pytest

import robocal
from robocal.data import ipa as data_ipa

ROBOT = robocal.kr6r900()
TRUE = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1))
Q = robocal.sample_joints(ROBOT, 30, rng=2)
POS = TRUE.fk(Q)[:, :3, 3]
FAST = {"lm": {}, "ga": dict(generations=2, population=6), "de": dict(maxiter=2, popsize=5),
        "nn": dict(epochs=2), "frames": {}, "hybrid": dict(epochs=2), "geometric": {},
        "hybrid_cv": dict(harmonics=[2], networks=())}


class NominalModel:
    def predict(self, q):
        return ROBOT.fk(q)[..., :3, 3]


def with_nan(a, row, value=np.nan):
    a = np.array(a, dtype=float)
    a[row, 1] = value
    return a


def test_every_calibration_method_is_exercised():
    assert set(FAST) == set(robocal.METHODS)


# --- joint arrays: every entry point that takes joints --------------------------------

JOINT_TAKERS = {
    "fk": ("q", lambda q: ROBOT.fk(q)),
    "fk_tables": ("q", lambda q: robocal.kinematics.fk_tables(ROBOT, ROBOT.mdh[None], q)),
    "fk_tables_positions": ("q", lambda q: robocal.kinematics.fk_tables_positions(ROBOT, ROBOT.mdh[None], q)),
    "make_dataset": ("n", lambda q: robocal.make_dataset(ROBOT, TRUE, q, rng=0)),
    "measure": ("q", lambda q: robocal.measure(TRUE, q, rng=0)),
    "check_limits": ("q", lambda q: robocal.kinematics.check_limits(ROBOT, q)),
    "compensate": ("q_nominal", lambda q: robocal.compensate(NominalModel(), ROBOT, q)),
    "write_measurements": ("q", lambda q: robocal.write_measurements(
        "never-written.csv", q, POS, "rad")),
    **{f"calibrate_{m}": ("q", lambda q, m=m: robocal.calibrate(
        ROBOT, q, POS, method=m, rng=0, **FAST[m]))
       for m in robocal.METHODS},
}
CONSUMERS = [k for k in JOINT_TAKERS if not k.startswith("fk")]

BAD_JOINTS = {
    "nan": (with_nan(Q, 3), r"NaN/inf .*rows \[3\]"),
    "inf": (with_nan(Q, 4, np.inf), r"NaN/inf .*rows \[4\]"),
    "-inf": (with_nan(Q, 5, -np.inf), r"NaN/inf .*rows \[5\]"),
    "strings": (np.array([["0.1"] * 5 + ["abc"]] * 30), r"expected real numbers.*rad"),
    "object": (np.array([[object()] * 6] * 30, dtype=object), r"expected real numbers"),
    "complex": (Q + 0.5j, r"expected real numbers.*complex"),
    "ragged": ([[0.0] * 6, [0.0] * 5], r"expected real numbers"),
    "None": (None, r"(shape|integer)"),
    "width5": (Q[:, :5], r"shape \(\.\.\., 6\)"),
    "width7": (np.hstack([Q, Q[:, :1]]), r"shape \(\.\.\., 6\)"),
}


@pytest.mark.parametrize("bad", sorted(BAD_JOINTS))
@pytest.mark.parametrize("entry", sorted(JOINT_TAKERS))
def test_bad_joint_arrays_name_the_argument(entry, bad, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    name, call = JOINT_TAKERS[entry]
    value, match = BAD_JOINTS[bad]
    if entry == "write_measurements" and bad.startswith("width"):
        pytest.skip("a measurement file may hold any number of joints")
    with pytest.raises(ValueError, match=f"^{name}: .*{match}") as info:
        call(value)
    assert type(info.value) is ValueError
    assert not (tmp_path / "never-written.csv").exists()


@pytest.mark.parametrize("entry", sorted(CONSUMERS))
def test_empty_joint_arrays_are_rejected_by_data_consumers(entry, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    name, call = JOINT_TAKERS[entry]
    if entry in ("measure", "check_limits"):
        pytest.skip("pure per-row functions: an empty batch gives an empty result")
    with pytest.raises(ValueError, match=f"^{name}: "):
        call(np.zeros((0, 6)))


def test_empty_batches_are_fine_for_pure_functions():
    assert ROBOT.fk(np.zeros((0, 6))).shape == (0, 4, 4)
    assert robocal.kinematics.fk_tables(ROBOT, ROBOT.mdh[None], np.zeros((0, 6))).shape == (1, 0, 4, 4)
    assert robocal.kinematics.linear_ideal_position(np.zeros((0, 2))).shape == (0, 2)


@pytest.mark.parametrize("bad, match", [
    (np.full((1, 6, 4), np.nan), r"tables: NaN/inf"),
    (np.zeros((1, 6, 3)), r"tables: expected .*shape"),
    (np.zeros((1, 6, 4)) + 1j, r"tables: expected real numbers"),
    ([[["x"] * 4] * 6], r"tables: expected real numbers"),
])
def test_fk_tables_bad_tables(bad, match):
    with pytest.raises(ValueError, match=match):
        robocal.kinematics.fk_tables(ROBOT, bad, Q[:2])


@pytest.mark.parametrize("bad, match", [
    (np.full((6, 4), np.nan), r"errors: NaN/inf"),
    (np.zeros((6, 3)), r"errors: expected"),
    (np.zeros((6, 4)) + 1j, r"errors: expected real numbers.*complex"),
    ([["x"] * 4] * 6, r"errors: expected real numbers"),
])
def test_with_errors_bad_tables(bad, match):
    with pytest.raises(ValueError, match=match):
        ROBOT.with_errors(bad)


# --- measured positions ------------------------------------------------------------------

BAD_POSITIONS = {
    "nan": (with_nan(POS, 7), r"NaN/inf positions in rows \[7\]"),
    "inf": (with_nan(POS, 8, np.inf), r"NaN/inf positions in rows \[8\]"),
    "strings": (np.array([["1.0", "2.0", "z"]] * 30), r"expected real numbers.*mm"),
    "object": (np.array([[object()] * 3] * 30, dtype=object), r"expected real numbers"),
    "complex": (POS + 1j, r"expected real numbers.*complex"),
    "transposed": (POS.T, r"\(30, 3\).*transposed"),
    "too_few_rows": (POS[:-1], r"\(30, 3\)"),
    "empty": (np.zeros((0, 3)), r"\(30, 3\)"),
    "metres": (POS / 1000.0, r"metres; expected millimetres"),
}


@pytest.mark.parametrize("bad", sorted(BAD_POSITIONS))
@pytest.mark.parametrize("method", sorted(robocal.METHODS))
def test_bad_measured_positions(method, bad):
    value, match = BAD_POSITIONS[bad]
    with pytest.raises(ValueError, match=f"^measured: .*{match}"):
        robocal.calibrate(ROBOT, Q, value, method=method, rng=0, **FAST[method])


@pytest.mark.parametrize("bad", sorted(BAD_POSITIONS))
def test_bad_validation_positions(bad):
    value, match = BAD_POSITIONS[bad]
    with pytest.raises(ValueError, match=f"^measured_val: .*{match}"):
        robocal.calibrate(ROBOT, Q, POS, q_val=Q, measured_val=value)


@pytest.mark.parametrize("bad", sorted(BAD_POSITIONS))
def test_bad_compensation_targets(bad):
    value, match = BAD_POSITIONS[bad]
    with pytest.raises(ValueError, match=f"^targets: .*{match}"):
        robocal.compensate(NominalModel(), ROBOT, Q, targets=value)


@pytest.mark.parametrize("bad, match", [
    (with_nan(POS[:3], 1), r"measured: NaN/inf in rows \[1\]"),
    (POS[:3] + 1j, r"measured: expected real numbers.*complex"),
    ([["a", "b", "c"]] * 3, r"measured: expected real numbers"),
    (POS[:3].T[:, :2], r"measured: expected positions of shape \(3, 3\) in mm"),
])
def test_write_measurements_bad_positions(bad, match, tmp_path):
    with pytest.raises(ValueError, match=match):
        robocal.write_measurements(tmp_path / "m.csv", Q[:3], bad, "rad")
    assert not (tmp_path / "m.csv").exists()


# --- calibrate: method, options, poses ------------------------------------------------------

def test_method_typo_lists_the_methods():
    with pytest.raises(ValueError, match=r"^method: expected one of \[.*'lm'.*\], got 'LM'"):
        robocal.calibrate(ROBOT, Q, POS, method="LM")


@pytest.mark.parametrize("method", sorted(robocal.METHODS))
def test_unknown_option_is_a_value_error_naming_it(method):
    with pytest.raises(ValueError, match=r"^options: .*bogus"):
        robocal.calibrate(ROBOT, Q, POS, method=method, rng=0, bogus=1, **FAST[method])


def test_joints_in_degrees_are_rejected_with_a_hint():
    with pytest.raises(ValueError, match=r"^q: joint values outside the joint limits.*degrees"):
        robocal.calibrate(ROBOT, np.rad2deg(Q), POS)


def test_duplicated_poses_warn_and_still_calibrate():
    q, m = np.vstack([Q, Q[:3]]), np.vstack([POS, POS[:3]])
    with pytest.warns(UserWarning, match=r"q: 3 duplicated poses \(rows \[30, 31, 32\]\)"):
        res = robocal.calibrate(ROBOT, q, m)
    assert res.train_mse < 1e-12


def test_one_pose_repeated_is_too_few_distinct_poses():
    q, m = np.repeat(Q[:1], 30, axis=0), np.repeat(POS[:1], 30, axis=0)
    with pytest.warns(UserWarning, match="29 duplicated poses"), \
            pytest.raises(ValueError, match=r"^q: 1 distinct poses .*need at least \d+ poses"):
        robocal.calibrate(ROBOT, q, m)


def test_calibrate_does_not_mutate_its_inputs():
    q, m = Q.copy(), POS.copy()
    robocal.calibrate(ROBOT, q, m, method="ga", rng=0, **FAST["ga"])
    np.testing.assert_array_equal(q, Q)
    np.testing.assert_array_equal(m, POS)


# --- scalar arguments of the generators ---------------------------------------------------

@pytest.mark.parametrize("n", [-1, 2.5, np.inf, np.nan, None, "3", True])
def test_sample_counts(n):
    with pytest.raises(ValueError, match=r"^n: expected a non-negative integer"):
        robocal.sample_joints(ROBOT, n, rng=0)
    if not isinstance(n, str):
        with pytest.raises(ValueError, match=r"^n: "):
            robocal.make_dataset(ROBOT, TRUE, n, rng=0)


@pytest.mark.parametrize("field", ["angle", "length"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -1.0, "a", 1j, [1.0, 2.0]])
def test_random_error_scales(field, value):
    with pytest.raises(ValueError, match=f"^{field}: expected "):
        robocal.random_errors(ROBOT, rng=0, **{field: value})


def test_random_error_distribution_typo():
    with pytest.raises(ValueError, match=r"^distribution: expected 'normal' or 'uniform'"):
        robocal.random_errors(ROBOT, rng=0, distribution="gauss")


@pytest.mark.parametrize("value", [np.nan, -0.1, "a", 1j])
def test_noise(value):
    with pytest.raises(ValueError, match=r"^noise: expected .* mm"):
        robocal.make_dataset(ROBOT, TRUE, 3, rng=0, noise=value)


@pytest.mark.parametrize("box, match", [
    (np.full((6, 2), np.nan), "box: expected finite"),
    (ROBOT.limits * 2, "box: must lie inside the joint limits"),
    (ROBOT.limits[:, ::-1], "box: expected finite"),
    ([["a", "b"]] * 6, "box: expected real numbers"),
])
def test_sample_box(box, match):
    with pytest.raises(ValueError, match=match):
        robocal.sample_joints(ROBOT, 3, rng=0, box=box)


@pytest.mark.parametrize("make", [robocal.kinematics.linear_data, robocal.kinematics.articulated_data])
@pytest.mark.parametrize("kw, match", [
    (dict(n_links=0, n_samples=5), "n_links: expected an integer >= 1"),
    (dict(n_links=2.5, n_samples=5), "n_links: expected an integer >= 1"),
    (dict(n_links=2, n_samples=-1), "n_samples: expected an integer >= 1"),
    (dict(n_links=2, n_samples=np.nan), "n_samples: expected an integer >= 1"),
    (dict(n_links=2, n_samples="5"), "n_samples: expected an integer >= 1"),
])
def test_planar_generator_counts(make, kw, match):
    with pytest.raises(ValueError, match=match):
        make(rng=0, **kw)


@pytest.mark.parametrize("call, name", [
    (lambda v: robocal.kinematics.linear_ideal_position(v), "d"),
    (lambda v: robocal.kinematics.linear_measured_position(v, np.zeros((2, 2))), "d"),
    (lambda v: robocal.kinematics.articulated_ideal_position(v, [100.0, 100.0]), "theta"),
    (lambda v: robocal.kinematics.articulated_measured_position(v, [100.0, 100.0], [0, 0], [0, 0]),
     "theta"),
])
@pytest.mark.parametrize("bad, match", [
    (np.array([[0.0, 1.0], [np.nan, 0.0]]), r"NaN/inf at rows \[1\]"),
    (np.array([[0.0, 1.0], [np.inf, 0.0]]), r"NaN/inf at rows \[1\]"),
    (np.array([[1j, 0.0]]), "expected real numbers.*complex"),
    ([["a", "0"]], "expected real numbers"),
    (np.zeros((3, 3)), "expected shape"),
])
def test_planar_equations(call, name, bad, match):
    if name == "d" and match == "expected shape":
        bad = np.zeros((3, 3))     # linear: any width is a robot; offsets must then match
        with pytest.raises(ValueError, match="offsets: expected shape"):
            robocal.kinematics.linear_measured_position(bad, np.zeros((2, 2)))
        return
    with pytest.raises(ValueError, match=f"^{name}: .*{match}"):
        call(bad)


# --- compensate options --------------------------------------------------------------------

@pytest.mark.parametrize("kw, match", [
    (dict(model=object()), "^model: expected an object with predict"),
    (dict(orientation="fixed"), "^orientation: expected one of"),
    (dict(iterations=0), "^iterations: expected an integer >= 1"),
    (dict(damping=-1.0), "^damping: expected a finite number >= 0"),
])
def test_compensate_options(kw, match):
    args = dict(model=NominalModel(), robot=ROBOT, q_nominal=Q[:2]) | kw
    with pytest.raises(ValueError, match=match):
        robocal.compensate(**args)


def test_compensate_model_returning_the_wrong_shape():
    class Wrong:
        def predict(self, q):
            return ROBOT.fk(q)[:, :3, 3].T
    with pytest.raises(ValueError, match=r"^model: predict returned shape \(3, 2\), expected"):
        robocal.compensate(Wrong(), ROBOT, Q[:2])


# --- measurement files ---------------------------------------------------------------------

HEADER = "q1,q2,q3,q4,q5,q6,x,y,z"
ROW = ",".join(["0.1"] * 6 + ["900.0", "0.0", "400.0"])


@pytest.mark.parametrize("text, match", [
    ("", "no header rows"),
    ("# only a comment\n", "no header rows"),
    (HEADER + "\n", "no data rows"),
    (f"{HEADER}\n{ROW}\n{ROW[:11]}", r"line 3: expected 9 comma-separated cells, found 3"),
    (f"{HEADER}\n{ROW}\n" + ROW.replace("900.0", "9o0.0"), r"line 3, column 'x': not a number"),
    (f"{HEADER}\n" + ROW.replace("0.1", "nan", 1), r"line 2, column 'q1': non-finite"),
    (f"{HEADER}\n" + ROW.replace("400.0", "inf"), r"line 2, column 'z': non-finite"),
    ("a,b,c\n1,2,3\n", "header must name joint columns"),
])
def test_read_measurements_malformed(tmp_path, text, match):
    f = tmp_path / "m.csv"
    f.write_text(text)
    with pytest.raises(ValueError, match=match) as info:
        robocal.read_measurements(f, "rad")
    assert str(f) in str(info.value)


def test_read_measurements_missing_file_and_unit(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.csv"):
        robocal.read_measurements(tmp_path / "missing.csv", "rad")
    (tmp_path / "m.csv").write_text(f"{HEADER}\n{ROW}\n")
    with pytest.raises(ValueError, match=r"^unit: expected 'rad' or 'deg'"):
        robocal.read_measurements(tmp_path / "m.csv", "radians")
    with pytest.raises(ValueError, match=r"^unit: "):
        robocal.read_measurements(tmp_path / "m.csv", None)


def test_write_measurements_never_overwrites_silently(tmp_path):
    f = robocal.write_measurements(tmp_path / "m.csv", Q[:3], POS[:3], "rad")
    before = f.read_bytes()
    with pytest.raises(FileExistsError, match="overwrite=True"):
        robocal.write_measurements(f, Q[:5], POS[:5], "rad")
    with pytest.raises(ValueError, match="measured: NaN/inf"):        # fails before writing
        robocal.write_measurements(f, Q[:3], with_nan(POS[:3], 0), "rad", overwrite=True)
    assert f.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]    # no temporary left


# --- result files -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def result():
    return robocal.calibrate(ROBOT, Q, POS, method="lm")


def test_save_result_never_overwrites_silently(tmp_path, result):
    f = robocal.save_result(result, tmp_path / "r.json")
    before = f.read_bytes()
    with pytest.raises(FileExistsError, match="overwrite=True"):
        robocal.save_result(result, f)
    with pytest.raises(ValueError, match="^result: expected a robocal result dataclass"):
        robocal.save_result({"not": "a result"}, f, overwrite=True)
    unsavable = dataclasses.replace(result, info={"callback": print})
    with pytest.raises(ValueError, match=r"result.info\['callback'\]: cannot save a value"):
        robocal.save_result(unsavable, f, overwrite=True)
    assert f.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]
    np.testing.assert_array_equal(robocal.load_result(f).errors, result.errors)


def test_a_failing_write_leaves_the_old_file(tmp_path, result, monkeypatch):
    f = robocal.save_result(result, tmp_path / "r.json")
    before = f.read_bytes()

    def broken_replace(src, dst):
        raise OSError("disk full (simulated)")
    monkeypatch.setattr(robocal.filecheck.os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        robocal.save_result(result, f, overwrite=True)
    assert f.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


@pytest.mark.parametrize("damage, match", [
    (lambda t: "", "invalid JSON"),
    (lambda t: t[: len(t) // 2], "invalid JSON"),                      # truncated
    (lambda t: t[:-3], "invalid JSON"),
    (lambda t: json.dumps({"format": "something else"}), "format .* expected"),
    (lambda t: json.dumps([1, 2, 3]), "not a robocal result file"),
    (lambda t: re.sub(r'"version": [0-9]+', '"version": 99', t, count=1), "newer robocal"),
])
def test_load_result_damaged_files(tmp_path, result, damage, match):
    good = robocal.save_result(result, tmp_path / "good.json").read_text()
    f = tmp_path / "bad.json"
    f.write_text(damage(good))
    with pytest.raises(ValueError, match=match) as info:
        robocal.load_result(f)
    assert str(f) in str(info.value)


def test_load_result_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.json"):
        robocal.load_result(tmp_path / "nothing.json")


# --- the ipa-robot-accuracy loader (made-up rows, written here; never the real data) -----

IPA_COLUMNS = (("Timestamp",) + data_ipa.GOAL_COLUMNS + data_ipa.JOINT_COLUMNS
               + (data_ipa.TEMPERATURE_COLUMN,) + data_ipa.POSITION_COLUMNS
               + data_ipa.ANGLE_COLUMNS + data_ipa.STD_POSITION_COLUMNS
               + data_ipa.STD_ANGLE_COLUMNS)
IPA_HEADER = ";".join(IPA_COLUMNS)


def ipa_row(k: int) -> str:
    values = [20200101000000 + k, 0.5, -0.2, 0.9, 0.0, 1.5, 0.0, 0.1 * k, -1.5, 0.5, -1.0, 1.5,
              0.2, 21.0, 500.5, -200.25, 900.0, 1.0, 2.0, 3.0] + [0.01] * 6
    return ";".join(repr(float(v)).replace(".", ",") for v in values)


GOOD_IPA = [IPA_HEADER, ipa_row(0), ipa_row(1), ipa_row(2)]


@pytest.mark.parametrize("lines, match", [
    ([], "empty file"),
    ([""], "empty file"),
    ([IPA_HEADER], "no data rows after the header"),
    (GOOD_IPA[:3] + [ipa_row(2)[:40]], r"line 4: expected 26 ';'-separated cells.*truncated"),
    (GOOD_IPA[:2] + [ipa_row(1).replace("-1,5", "x")], r"line 3, column 'shoulder_lift_joint'"),
    (GOOD_IPA[:2] + [ipa_row(1).replace("21,0", "nan")], r"line 3, .*non-finite"),
    ([IPA_HEADER.replace("elbow_joint", "elbow")] + GOOD_IPA[1:], "missing columns"),
])
def test_load_ipa_malformed_copies(tmp_path, lines, match):
    f = tmp_path / data_ipa.SERIES_FILES["C"]
    f.parent.mkdir(parents=True)
    f.write_text("\n".join(lines))
    assert len(robocal.load_ipa(_good_copy(tmp_path / "ok"), "C")) == 3   # the format is right
    with pytest.raises(ValueError, match=match) as info:
        robocal.load_ipa(tmp_path, "C")
    assert str(f) in str(info.value)


def _good_copy(root):
    f = root / data_ipa.SERIES_FILES["C"]
    f.parent.mkdir(parents=True)
    f.write_text("\n".join(GOOD_IPA) + "\n")
    return root


def test_load_ipa_missing_folder_and_series(tmp_path):
    with pytest.raises(FileNotFoundError, match="ipa-robot-accuracy data not found"):
        robocal.load_ipa(tmp_path / "nowhere", "C")
    with pytest.raises(ValueError, match=r"^series: expected one of"):
        robocal.load_ipa(_good_copy(tmp_path), "Z")


# --- tried as a new user would ---------------------------------------------------------------

def _clear(call, *names):
    """Run ``call``; it must raise exactly ValueError whose message starts with a name."""
    with pytest.raises(ValueError) as info:
        call()
    assert type(info.value) is ValueError
    msg = str(info.value)
    assert msg.split(":")[0] in names, msg
    assert "numpy" not in msg and "torch" not in msg and "Traceback" not in msg
    return msg


def test_a_new_user_s_mistakes_give_clear_errors():
    q_list, m_list = Q.tolist(), POS.tolist()
    # lists of lists are accepted as they are (not a mistake)
    assert robocal.calibrate(ROBOT, q_list, m_list).train_mse < 1e-12
    assert robocal.make_dataset(ROBOT, TRUE, q_list[:3], rng=0).q.shape == (3, 6)
    # a single pose where a batch is needed
    msg = _clear(lambda: robocal.calibrate(ROBOT, Q[0], POS[0]), "q")
    assert "(N, 6)" in msg
    _clear(lambda: robocal.compensate(NominalModel(), ROBOT, Q[0]), "q_nominal")
    # ... while fk takes any batch shape, a single pose included
    assert ROBOT.fk(Q[0]).shape == (4, 4)
    # degrees instead of radians
    assert "deg2rad" in _clear(lambda: robocal.calibrate(ROBOT, np.rad2deg(Q), POS), "q")
    # measured transposed
    assert "transposed" in _clear(lambda: robocal.calibrate(ROBOT, Q, POS.T), "measured")
    # method name typo, options typo
    _clear(lambda: robocal.calibrate(ROBOT, Q, POS, method="levenberg"), "method")
    _clear(lambda: robocal.calibrate(ROBOT, Q, POS, method="ga", generation=3), "options")
    # metres instead of millimetres
    _clear(lambda: robocal.calibrate(ROBOT, Q, POS / 1000), "measured")
    # joint values given as text (e.g. straight from a CSV reader)
    _clear(lambda: ROBOT.fk([["0.1", "x", "0", "0", "0", "0"]]), "q")
    # the robot and the joints swapped
    _clear(lambda: robocal.calibrate(Q, ROBOT, POS), "robot")
    # a pose count instead of joints, negative
    _clear(lambda: robocal.make_dataset(ROBOT, TRUE, -5), "n")
    # torch-side: networks with bad data
    _clear(lambda: robocal.train_network(np.full((4, 1), np.nan), np.zeros((4, 1)),
                                         robocal.NetworkConfig(epochs=1)), "x")
    _clear(lambda: robocal.train_network(np.zeros((4, 1)), np.zeros((3, 1)),
                                         robocal.NetworkConfig(epochs=1)), "y")


# --- networks (torch entry points) ---------------------------------------------------------

NET = robocal.NetworkConfig(hidden=(2,), epochs=1, batch_size=4)
XN = np.linspace(0.0, 1.0, 8)[:, None]
NETWORK_CALLS = {
    "train_network": lambda x: robocal.train_network(x, XN, NET, rng=0),
    "train_batched": lambda x: robocal.nn.train_batched(x, XN, NET, rng=0, n_members=2),
    "search_networks": lambda x: robocal.search_networks(x, XN, rng=0, population=2,
                                                         generations=1, elite=1),
}


@pytest.mark.parametrize("bad, match", [
    (np.where(np.arange(8)[:, None] == 3, np.nan, XN),
     r"NaN/inf in rows \[3\]"),
    (XN + 1j, "expected real numbers.*complex"),
    (np.array([["a"]] * 8), "expected real numbers"),
    (np.array([[object()]] * 8, dtype=object), "expected real numbers"),
    (XN[:, 0], r"expected shape \(n, "),
])
@pytest.mark.parametrize("entry", sorted(NETWORK_CALLS))
def test_network_training_data(entry, bad, match):
    with pytest.raises(ValueError, match=f"^x: .*{match}"):
        NETWORK_CALLS[entry](bad)
