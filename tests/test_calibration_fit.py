"""The one parametric fit: recovery within its own uncertainty, what it leaves undetermined,
its best iterate, held parameters, and the default method."""
import dataclasses
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import robocal
from robocal.calibration import WorseFitError, WorseFitWarning, parameter_names
from robocal.calibration import fit as F
from robocal.data import ipa as data_ipa

KR6 = robocal.kr6r900()
NOISE = 0.02          # mm


def fitted_vector(res):
    """The fit's parameters as the truth is written: table errors, then the frames'
    rotation vectors and translations (the simulated truth has identity frames)."""
    n = res.robot.n_joints
    x = np.zeros(4 * n + 12)
    x[:4 * n] = res.errors.ravel()
    if "base" in res.info:
        x[4 * n:4 * n + 3] = Rotation.from_matrix(res.info["base"][:3, :3]).as_rotvec()
        x[4 * n + 3:4 * n + 6] = res.info["base"][:3, 3]
        step = res.info["tool_step"]
        x[4 * n + 6:4 * n + 9] = Rotation.from_matrix(step[:3, :3]).as_rotvec()
        x[4 * n + 9:] = step[:3, 3]
    return x


@pytest.mark.parametrize("n, method", [(40, "geometric"), (40, "lm"), (10, "geometric"),
                                       (10, "lm"), (9, "geometric"), (9, "lm")])
def test_every_parameter_is_within_5_sigma_or_undetermined(n, method):
    """Positions only, simulated KR6, 10 error draws: what the fit calls determined is
    within 5 of its own standard deviations of the truth; nothing wanders."""
    names = parameter_names(6)
    for draw in range(10):
        e = robocal.random_errors(KR6, rng=draw)
        data = robocal.make_dataset(KR6, KR6.with_errors(e), n, rng=100 + draw, noise=NOISE)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", robocal.UndeterminedWarning)
            res = robocal.calibrate(KR6, data.q, data.measured_position, method=method,
                                    sigma_position=NOISE)
        ident = res.info["identified"]
        truth = np.zeros(len(names))
        truth[:24] = e.ravel()
        x = fitted_vector(res)
        det = np.array([ident.status[nm] in ("determined", "weak") for nm in names])
        assert det.sum() >= 10
        z = np.abs(x - truth)[det] / ident.std[det]
        assert z.max() < 5.0, (draw, np.asarray(names)[det][np.argmax(z)], z.max())
        # the undetermined ones stay near nominal: no metre-scale length, no radian offset
        assert np.abs(res.errors[:, [0, 2]]).max() < 0.02
        assert np.abs(res.errors[:, [1, 3]]).max() < 10.0
        # never worse than the start on its own poses
        nominal = robocal.position_errors(KR6.fk(data.q)[:, :3, 3], data.measured_position)
        assert res.train_mse <= nominal["mse"]


def test_clean_poses_with_estimated_frames_stay_physical():
    """40 noise-free poses, positions only, frames estimated then fitted jointly: the
    wrist directions a probe on the last axis cannot see stay at nominal."""
    for draw in range(5):
        e = robocal.random_errors(KR6, rng=draw)
        data = robocal.make_dataset(KR6, KR6.with_errors(e), 40, rng=100 + draw, noise=0.0)
        res = robocal.calibrate(KR6, data.q, data.measured_position, base="estimate",
                                tool="estimate", sigma_position=0.01)
        assert res.method == "geometric"                 # the default with estimated frames
        ident = res.info["identified"]
        det = np.array([ident.status[nm] in ("determined", "weak") for nm in ident.names[:24]])
        z = np.abs(res.errors.ravel() - e.ravel())[det] / ident.std[:24][det]
        assert z.max() < 5.0
        assert np.abs(res.errors).max() < 3 * np.abs(e).max()
        assert "dtheta6" in res.info["undetermined"]


def test_the_urdf_carries_only_what_the_data_determined(tmp_path):
    r = robocal.ur10()
    q = robocal.sample_joints(r, 40, rng=3)
    e = robocal.random_errors(r, rng=4)
    m = r.with_errors(e).fk(q)[:, :3, 3]
    res = robocal.calibrate(r, q, m, method="geometric", sigma_position=0.01)
    und = res.info["undetermined"]
    assert und                                  # positions only: redundancies exist
    text = robocal.to_urdf(res.robot)
    back = robocal.from_urdf(text)
    np.testing.assert_allclose(back.fk(q)[:, :3, 3], res.predict(q), atol=1e-6)
    # every table entry of the exported robot is within the truth's size of nominal
    assert np.abs(res.errors).max() <= 3 * np.abs(e).max()


def test_fix_holds_the_named_parameters():
    data = robocal.make_dataset(KR6, KR6.with_errors(robocal.random_errors(KR6, rng=1)), 40,
                                rng=2, noise=NOISE)
    res = robocal.calibrate(KR6, data.q, data.measured_position, method="geometric",
                            fix=["dd4", "base_x", "dalpha2"], sigma_position=NOISE)
    assert res.errors[3, 3] == 0.0 and res.errors[1, 0] == 0.0
    assert res.info["base"][0, 3] == KR6.base[0, 3]
    assert res.info["identified"].status["dd4"] == "fixed"
    assert "dd4" not in res.parameters
    lm = robocal.calibrate(KR6, data.q, data.measured_position, fix="dd4")
    assert lm.errors[3, 3] == 0.0
    with pytest.raises(ValueError, match=r"fix: unknown parameter name\(s\) \['d4'\].*dd4"):
        robocal.calibrate(KR6, data.q, data.measured_position, fix=["d4"])
    assert parameter_names(6)[:4] == ("dalpha1", "da1", "dtheta1", "dd1")
    assert parameter_names(6)[24:] == F.FRAME_PARAMETER_NAMES


def test_a_fit_ending_above_its_start_is_named():
    data = robocal.make_dataset(KR6, KR6.with_errors(robocal.random_errors(KR6, rng=1)), 30,
                                rng=2, noise=NOISE)
    d = F.make_data(data.q, data.measured_position, sigma_position=NOISE)
    act = F.mask(6, "table", False)
    sol = F.solve(KR6, d, act, F.start_state(KR6, d, False))
    assert sol.cost <= sol.cost_start                # by construction
    pose_cost = np.zeros(30)
    pose_cost[[7, 21]] = [5.0, 9.0]
    worse = dataclasses.replace(sol, cost=2 * sol.cost_start, pose_cost=pose_cost)
    with pytest.warns(WorseFitWarning, match=r"rows \[21, 7"):
        F.worse_than_start(worse)
    with pytest.raises(WorseFitError, match=r"above its start"):
        F.worse_than_start(worse, "raise")
    with pytest.raises(ValueError, match="on_worse"):
        robocal.calibrate(KR6, data.q, data.measured_position, on_worse="ignore")


def test_the_default_method_follows_the_frames():
    data = robocal.make_dataset(KR6, KR6.with_errors(robocal.random_errors(KR6, rng=1)), 30,
                                rng=2, noise=NOISE)
    assert robocal.calibrate(KR6, data.q, data.measured_position).method == "lm"
    assert robocal.calibrate(KR6, data.q, data.measured_position, base="estimate",
                             tool="estimate").method == "geometric"


def test_with_orientations_the_tool_rotation_is_determined():
    r = robocal.ur10()
    q = robocal.sample_joints(r, 40, rng=0)
    e = robocal.random_errors(r, rng=1)
    E = r.with_errors(e).fk(q)
    rng = np.random.default_rng(2)
    pos = E[:, :3, 3] + rng.normal(0, 0.01, (40, 3))
    R = Rotation.from_rotvec(rng.normal(0, 1e-4, (40, 3))).as_matrix() @ E[:, :3, :3]
    res = robocal.calibrate(r, q, pos, method="geometric", orientation=R, sigma_position=0.01,
                            sigma_orientation=1e-4)
    ident = res.info["identified"]
    assert ident.status["tool_rz"] != "not fitted"
    names = parameter_names(6)
    truth = np.zeros(36)
    truth[:24] = e.ravel()
    det = np.array([ident.status[nm] in ("determined", "weak") for nm in names])
    assert det.sum() >= 18
    z = np.abs(fitted_vector(res) - truth)[det] / ident.std[det]
    assert z.max() < 5.0


@pytest.mark.skipif(not data_ipa.data_available(),
                    reason="ipa-robot-accuracy data not found (see robocal.data.ipa)")
def test_real_few_poses_never_diverge_and_tables_stay_physical():
    d = robocal.load_ipa(series="C")
    r = robocal.ur10()
    for n, seed in ((9, 0), (10, 1), (300, 0)):
        rows = np.random.default_rng(seed).permutation(len(d))
        tr, te = rows[:n], rows[n:n + 2000]
        frames = robocal.calibrate(r, d.q[tr], d.measured_position[tr], method="frames",
                                   base="estimate", tool="estimate")
        for method in ("lm", "geometric"):
            res = robocal.calibrate(r, d.q[tr], d.measured_position[tr], method=method,
                                    base="estimate", tool="estimate")
            err = np.linalg.norm(res.predict(d.q[te]) - d.measured_position[te], axis=1).mean()
            base = np.linalg.norm(frames.predict(d.q[te]) - d.measured_position[te], axis=1).mean()
            assert err < 1.2 * base
            assert np.abs(res.errors[:, [0, 2]]).max() < 0.1        # rad
            assert np.abs(res.errors[:, [1, 3]]).max() < 5.0        # mm
