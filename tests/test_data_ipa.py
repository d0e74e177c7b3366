"""The ipa-robot-accuracy loader: real files (skipped without the data) and malformed copies."""
import numpy as np
import pytest

import robocal
from robocal import estimate_frames, ur10
from robocal.data import ipa as data_ipa
from robocal.kinematics.ur import UR10_ROS_BASE

HAVE_DATA = data_ipa.data_available()
needs_data = pytest.mark.skipif(not HAVE_DATA, reason="ipa-robot-accuracy data not found "
                                "(see robocal.data.ipa)")
HEADER = ("Timestamp;Goal x;Goal y;Goal z;Goal roll;Goal pitch;Goal yaw;shoulder_pan_joint;"
          "shoulder_lift_joint;elbow_joint;wrist_1_joint;wrist_2_joint;wrist_3_joint;"
          "measurement_temperature;measurement_x;measurement_std_x;measurement_y;"
          "measurement_std_y;measurement_z;measurement_std_z;measurement_rx;measurement_std_rx;"
          "measurement_ry;measurement_std_ry;measurement_rz;measurement_std_rz")


def synthetic_row(k: int) -> str:
    """A made-up row (not from the data) with decimal commas."""
    vals = [20200101000000 + k, 0.5, -0.25, 1.0, 0.0, np.pi / 2, 0.0,
            0.1 * k, -1.5, 0.5, -1.0, 1.5, 0.25, 21.5,
            1000.5 + k, 0.01, -2000.25, 0.02, 300.125, 0.03, 90.0, 0.001, 0.0, 0.002, -45.0, 0.003]
    return ";".join(repr(float(v)).replace(".", ",") for v in vals)


def write_series(root, lines, series="C"):
    f = root / data_ipa.SERIES_FILES[series]
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text("\r\n".join(lines) + "\r\n")
    return f


@needs_data
def test_a_series_d_copy_cut_inside_its_last_number_is_refused(tmp_path):
    real = data_ipa.series_file(series="D").read_bytes()
    assert real.endswith(b"\r\n")
    f = tmp_path / data_ipa.SERIES_FILES["D"]
    f.parent.mkdir(parents=True)
    f.write_bytes(real[:-3])                   # "...0,0011484\r\n" -> "...0,001148"
    with pytest.raises(robocal.FileFormatError, match=r"measurements_iso_cubes.csv, line 633: "
                       "the last line has no line break.*cut short"):
        robocal.load_ipa(tmp_path, series="D")
    f.write_bytes(real[:-2] + b"\n")           # another line break is fine
    assert len(robocal.load_ipa(tmp_path, series="D")) == 632


def test_synthetic_file_units_and_conventions(tmp_path):
    write_series(tmp_path, [HEADER] + [synthetic_row(k) for k in range(3)])
    d = robocal.load_ipa(tmp_path, series="c")
    assert len(d) == 3 and d.series == "C"
    np.testing.assert_allclose(d.q[:, 0], [0.0, 0.1, 0.2])
    np.testing.assert_allclose(d.measured_position[1], [1001.5, -2000.25, 300.125])
    np.testing.assert_allclose(d.position_std[0], [0.01, 0.02, 0.03])
    np.testing.assert_allclose(d.orientation_std[0], np.deg2rad([0.001, 0.002, 0.003]))
    np.testing.assert_allclose(d.commanded[0, :3, 3], [500.0, -250.0, 1000.0])   # m -> mm
    # goal rpy (0, pi/2, 0): R = Ry(pi/2)
    np.testing.assert_allclose(d.commanded[0, :3, :3], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-12)
    # measured (90, 0, -45) deg intrinsic XYZ = Rx(90) Rz(-45)
    c = np.sqrt(0.5)
    np.testing.assert_allclose(d.orientation[0], [[c, c, 0], [0, 0, -1], [-c, c, 0]], atol=1e-12)
    assert d.temperature[0] == 21.5
    with pytest.raises(ValueError):
        d.q[0, 0] = 1.0  # read-only


def test_intrinsic_xyz_is_rx_ry_rz():
    a = np.array([0.3, -0.7, 1.1])
    Rx = robocal.kinematics.rpy_to_rotation([a[0], 0, 0])
    Ry = robocal.kinematics.rpy_to_rotation([0, a[1], 0])
    Rz = robocal.kinematics.rpy_to_rotation([0, 0, a[2]])
    np.testing.assert_allclose(data_ipa.intrinsic_xyz_to_rotation(a), Rx @ Ry @ Rz, atol=1e-15)


@pytest.mark.parametrize("bad, where", [
    (lambda rows: rows[:-1] + [rows[-1][:40]], "line 4"),                       # truncated file
    (lambda rows: rows[:1] + [rows[1].replace("1,5", "abc", 1)] + rows[2:], "line 2"),
    (lambda rows: rows[:2] + [rows[2].replace("21,5", "nan")] + rows[3:], "line 3"),
    (lambda rows: rows[:2] + [rows[2].replace("21,5", "")] + rows[3:], "line 3"),
])
def test_malformed_rows_name_line_and_file(tmp_path, bad, where):
    rows = [HEADER] + [synthetic_row(k) for k in range(3)]
    f = write_series(tmp_path, bad(rows))
    with pytest.raises(ValueError, match=where) as e:
        robocal.load_ipa(tmp_path, "C")
    assert str(f) in str(e.value)


@pytest.mark.parametrize("text, msg", [("", "empty file"), (HEADER + "\r\n", "no data rows")])
def test_empty_files(tmp_path, text, msg):
    f = tmp_path / data_ipa.SERIES_FILES["C"]
    f.parent.mkdir(parents=True)
    f.write_text(text)
    with pytest.raises(ValueError, match=msg):
        robocal.load_ipa(tmp_path, "C")


def test_missing_column(tmp_path):
    write_series(tmp_path, [HEADER.replace("elbow_joint", "elbow"), synthetic_row(0)])
    with pytest.raises(ValueError, match="elbow_joint"):
        robocal.load_ipa(tmp_path, "C")


def test_missing_data_says_where_to_get_it(tmp_path, monkeypatch):
    with pytest.raises(FileNotFoundError, match="christianlandgraf/ipa-robot-accuracy"):
        robocal.load_ipa(tmp_path / "nowhere", "C")
    monkeypatch.setenv(data_ipa.ENV_VAR, str(tmp_path / "elsewhere"))
    assert data_ipa.default_data_dir() == tmp_path / "elsewhere"
    assert not robocal.ipa_data_available()
    with pytest.raises(FileNotFoundError, match=data_ipa.ENV_VAR):
        robocal.load_ipa(series="A")
    with pytest.raises(ValueError, match="series"):
        robocal.load_ipa(tmp_path, "E")


def test_env_variable_override(tmp_path, monkeypatch):
    write_series(tmp_path, [HEADER, synthetic_row(0)], series="D")
    monkeypatch.setenv(data_ipa.ENV_VAR, str(tmp_path))
    assert len(robocal.load_ipa(series="D")) == 1


@needs_data
@pytest.mark.parametrize("series", "ABCD")
def test_real_row_counts_and_ranges(series):
    d = robocal.load_ipa(series=series)
    n = data_ipa.SERIES_ROWS[series]
    assert len(d) == n
    assert d.q.shape == (n, 6) and d.measured_position.shape == (n, 3)
    assert d.orientation.shape == (n, 3, 3) and d.commanded.shape == (n, 4, 4)
    assert (series == "A") == (d.position_std is None)
    if d.position_std is not None:
        assert d.position_std.shape == (n, 3) and 0 < np.median(d.position_std) < 0.1  # mm
    assert 15 < d.temperature.min() and d.temperature.max() < 30                  # deg C
    assert robocal.kinematics.within_limits(ur10(), d.q).all()                               # +-2 pi
    assert 1000 < np.abs(d.measured_position).max() < 5000                                 # mm
    R = d.orientation
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)


@needs_data
@pytest.mark.parametrize("series", "ABCD")
def test_commanded_pose_is_the_nominal_ur10_times_a_fixed_tcp(series):
    """Loader units + rpy convention + UR10 model: commanded = Rz(pi) fk(q) X, X constant."""
    d = robocal.load_ipa(series=series)
    X = np.linalg.inv(UR10_ROS_BASE @ ur10().fk(d.q)) @ d.commanded
    Xm = np.median(X, axis=0)
    assert abs(Xm[2, 3] - 109.0) < 0.1        # the planned T-Mac TCP, 109 mm beyond the flange
    dev = np.linalg.norm(X[:, :3, 3] - Xm[:3, 3], axis=1)
    assert dev.max() < 1.0                    # mm (a wrong convention gives ~100 mm)
    assert np.abs(X[:, :3, :3] - Xm[:3, :3]).max() < 0.02


@needs_data
def test_measured_orientation_is_a_fixed_probe_rotation():
    """Intrinsic XYZ angles: base^T-rotated measured orientation = R_F(q) * constant."""
    d = robocal.load_ipa(series="D")
    fit = estimate_frames(ur10(), d.q, d.measured_position)
    Y = np.swapaxes(fit.base[:3, :3] @ ur10().fk(d.q)[:, :3, :3], 1, 2) @ d.orientation
    assert np.abs(Y - np.median(Y, axis=0)).max() < 0.01
