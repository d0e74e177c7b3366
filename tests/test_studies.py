"""The book's studies (book/_support: density study, sessions, blocked splits, harmonics CV), reregister_frames
and the joint maps' range warning, on synthetic data (fast)."""
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from _support import density, real_data

import robocal

UR10 = robocal.ur10()


def tracker_data(n, rng=0, map_amp=3e-4, noise=0.01):
    """UR10 poses seen by a 'tracker': geometric errors, a joint error map, a base
    transform, a probe offset and noise. Returns q (n, 6) rad, positions (n, 3) mm."""
    g = np.random.default_rng(rng)
    true = UR10.with_errors(robocal.random_errors(UR10, rng=g))
    q = robocal.sample_joints(UR10, n, rng=g)
    c = np.zeros((6, 3, 2))
    c[1, 2, 0] = c[2, 1, 1] = map_amp            # sin(3 q2), cos(2 q3)
    base = np.eye(4)
    base[:3, :3] = robocal.kinematics.rpy_to_rotation([0.1, -0.05, 0.3])
    base[:3, 3] = [1500.0, -200.0, 300.0]
    framed = robocal.calibration.apply_frames(true, base, [0.5, -0.3, 90.0])
    m = robocal.calibration.JointMap(c).predict(framed, q) + g.normal(0, noise, (n, 3))
    return q, m


@pytest.fixture(scope="module")
def data():
    return tracker_data(700)


class CountingExecutor:
    """Only submit() and result(): what the studies may use."""

    def __init__(self):
        self.pool = ThreadPoolExecutor(2)
        self.submitted = 0

    def submit(self, fn, *args):
        self.submitted += 1
        return self.pool.submit(fn, *args)


def test_density_study_trends(data):
    q, m = data
    s = real_data.pose_density_study(UR10, q, m, [30, 120, 400], np.arange(500, 700), np.arange(400),
                              seeds=[0, 1], models=["frames", "lm", "maps"])
    assert s.values("lm").shape == (3, 2) and s.n_test == 200
    frames, lm, maps = s.curve("frames"), s.curve("lm"), s.curve("maps")
    assert lm[-1] < 0.5 * frames[-1]                   # geometry identified
    assert maps[-1] < 0.7 * lm[-1]                     # the map is real and learned
    assert maps[-1] < maps[0]                          # more data helps the flexible model
    assert np.all(s.values("lm", "p90") >= s.values("lm", "mean"))
    assert s.stops_improving("frames") <= s.stops_improving("maps") == 400
    n = s.poses_to_reach("maps", float(maps[-1]) * 1.0001)
    assert 120 < n <= 400
    assert np.isnan(s.poses_to_reach("lm", 1e-6))
    assert s.poses_to_reach("frames", 1e3) == 30


def test_density_study_executor_same_numbers(data):
    q, m = data
    kw = dict(sizes=[30, 60], test=np.arange(600, 700), pool=np.arange(300), seeds=[0, 1],
              models=["lm"])
    serial = real_data.pose_density_study(UR10, q, m, **kw)
    ex = CountingExecutor()
    pooled = real_data.pose_density_study(UR10, q, m, executor=ex, **kw)
    assert ex.submitted == 4
    np.testing.assert_array_equal(pooled.values("lm"), serial.values("lm"))
    assert serial.values("lm")[0, 0] != serial.values("lm")[0, 1]    # the seeds draw differently


def test_density_study_max_sizes_and_errors(data):
    q, m = data
    s = real_data.pose_density_study(UR10, q, m, [30, 60], np.arange(600, 700), np.arange(600),
                              seeds=[0], models=["lm", "maps"], max_sizes={"maps": 30})
    v = s.values("maps")
    assert np.isfinite(v[0]).all() and np.isnan(v[1]).all()
    assert s.stops_improving("maps") == 30
    with pytest.raises(ValueError, match="pool, test"):
        real_data.pose_density_study(UR10, q, m, [30], np.arange(10), np.arange(100))
    with pytest.raises(ValueError, match="sizes"):
        real_data.pose_density_study(UR10, q, m, [60, 30], np.arange(600, 700))
    with pytest.raises(ValueError, match="models"):
        real_data.pose_density_study(UR10, q, m, [30], np.arange(600, 700), models=["gp"])
    with pytest.raises(ValueError, match="level"):
        s.poses_to_reach("lm", 0.0)


def test_plateau_sessions_and_blocked_splits():
    rng = np.random.default_rng(3)
    t = np.r_[np.full(400, 21.68), [21.74, 21.87, 21.99] * 5, np.full(900, 22.12),
              [21.99, 22.12] * 10, np.full(200, 21.99)]
    lab = real_data.plateau_sessions(t)
    assert np.bincount(lab).tolist() == [407, 918, 210]      # midpoints of the gaps
    assert (np.diff(lab) >= 0).all()
    splits = real_data.blocked_splits(lab)
    assert len(splits) == 3
    for k, (tr, te) in enumerate(splits):
        assert set(lab[te]) == {k} and k not in set(lab[tr])
        assert len(tr) + len(te) == len(t)
    noisy = t + rng.normal(0, 0.001, len(t))
    assert np.array_equal(real_data.plateau_sessions(noisy, tol=0.02), lab)
    with pytest.raises(ValueError, match="plateau"):
        real_data.plateau_sessions(np.linspace(20, 22, 100))
    with pytest.raises(ValueError, match="groups"):
        real_data.blocked_splits([1, 1, 1])


def test_inner_splits_stay_inside_the_training_block():
    train = np.arange(10, 70)
    for tr, va in real_data.inner_splits(train, folds=3, rng=0):
        assert set(tr) | set(va) == set(train) and not set(tr) & set(va)
    labels = np.repeat([0, 1, 2], 30)
    inner = real_data.inner_splits(np.arange(30, 90), labels)
    assert [sorted(set(labels[va])) for _, va in inner] == [[1], [2]]


def test_choose_harmonics_widens_past_the_start_range():
    # a map with harmonics 1 to 12 on joint 2: a start range up to 8 cannot hold the choice
    g = np.random.default_rng(5)
    q = robocal.sample_joints(UR10, 800, rng=g)
    c = np.zeros((6, 12, 2))
    c[1, :, 0] = 2e-4
    m = robocal.calibration.JointMap(c).predict(UR10, q) + g.normal(0, 0.05, (800, 3))
    splits = real_data.random_splits(np.arange(800), 2, rng=0)
    narrow = real_data.choose_split_harmonics(UR10, q, m, splits, candidates=(2, 4, 8), widen=False)
    assert narrow.candidates == (0, 2, 4, 8) and narrow.at_edge
    wide = real_data.choose_split_harmonics(UR10, q, m, splits, candidates=(2, 4, 8))
    assert wide.chosen >= 12 and not wide.at_edge             # found, and inside the range
    assert wide.candidates[-1] > wide.chosen
    assert wide.curve[list(wide.candidates).index(wide.chosen)] < 0.5 * wide.curve[0]
    assert wide.limit == int(0.5 * 3 * 400 // 12)
    assert real_data.harmonics_ladder((2, 4, 8), wide.limit)[:len(wide.candidates)] == \
        list(wide.candidates)


def test_validation_study_reports_every_split(data):
    q, m = data[0][:400], data[1][:400]
    splits = {"a": (np.arange(0, 300), np.arange(300, 400)),
              "b": (np.arange(100, 400), np.arange(0, 100))}
    res = real_data.validation_study(UR10, q, m, splits, folds=2, candidates=(2, 3),
                                   models=["frames", "lm", "maps"], rng=0)
    assert [r.name for r in res] == ["a", "b"]
    for r in res:
        assert r.choice.chosen == 3 or r.choice.chosen > 3          # the true map has H = 3
        assert r.reports["maps"].mean < 0.7 * r.reports["lm"].mean < r.reports["frames"].mean
    with pytest.raises(ValueError, match="share rows"):
        real_data.validation_study(UR10, q, m, {"x": (np.arange(10, 100), np.arange(50))})
    assert all(r.choice.chosen in r.choice.candidates for r in res)


def test_reregister_frames_recovers_base_and_tool(data):
    q, m = data
    res = robocal.calibrate(UR10, q[:400], m[:400], method="lm", base="estimate",
                            tool="estimate")
    T = np.eye(4)
    T[:3, :3] = robocal.kinematics.rpy_to_rotation([0.02, 0.3, -1.0])
    T[:3, 3] = [-800.0, 2500.0, 40.0]
    shift = np.array([1.0, -2.0, 12.0])                  # the probe mounted 12 mm further out
    F = res.robot.fk(q)
    new = (F[:, :3, :3] @ shift + F[:, :3, 3]) @ T[:3, :3].T + T[:3, 3]
    moved = robocal.calibration.reregister_frames(res, q[400:415], new[400:415])
    assert np.abs(moved.predict(q[415:]) - new[415:]).max() < 1e-6
    np.testing.assert_allclose(moved.info["registration"]["tool_shift"], shift, atol=1e-6)
    base_only = robocal.calibration.reregister_base(res, q[400:415], new[400:415])
    assert np.abs(base_only.predict(q[415:]) - new[415:]).max() > 1.0   # base alone cannot
    with pytest.raises(ValueError, match="K >= 4"):
        robocal.calibration.reregister_frames(res, q[:3], new[:3])


def test_reregister_frames_of_a_hybrid():
    q, m = tracker_data(400, rng=1)
    hy = robocal.calibrate(UR10, q, m, method="hybrid", rng=0, base="estimate",
                           tool="estimate", harmonics=3, epochs=5)
    T = np.eye(4)
    T[:3, 3] = [100.0, 0.0, -50.0]
    shift = np.array([0.0, 0.0, 5.0])
    lm = hy.network.robot
    qq = q + hy.joint_map.offsets(q)
    R = lm.fk(qq)[:, :3, :3]
    new = hy.predict(q) + R @ shift + T[:3, 3]
    moved = robocal.calibration.reregister_frames(hy, q[:20], new[:20])
    assert np.abs(moved.predict(q[20:]) - new[20:]).max() < 1e-4
    with pytest.raises(ValueError, match="already moved"):
        robocal.calibration.reregister_frames(robocal.calibration.reregister_base(hy, q[:5], new[:5]), q[:5], new[:5])


def test_joint_map_warns_outside_its_fitted_range():
    q = robocal.sample_joints(UR10, 300, rng=2)
    q[:, 0] = np.clip(q[:, 0], -1.0, 1.0)
    m = UR10.fk(q)[:, :3, 3]
    jmap = robocal.calibration.fit_joint_map(UR10, q, m, 2)
    np.testing.assert_allclose(jmap.joint_range[:, 0], [q[:, 0].min(), q[:, 0].max()])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        jmap.predict(UR10, q)                               # inside: silent
        inside_turned = q.copy()
        inside_turned[:, 0] += 2 * np.pi                    # a full turn away: the same pose
        jmap.predict(UR10, inside_turned)
    far = q[:7].copy()
    far[:, 0] = 2.0
    with pytest.warns(robocal.calibration.JointRangeWarning, match=r"7 of 7 poses.*joint 1: 7 poses"):
        jmap.predict(UR10, far)
    assert jmap.outside_range(far)[:, 0].all() and not jmap.outside_range(far)[:, 1:].any()
    assert robocal.calibration.JointMap(jmap.coefficients).outside_range(far).sum() == 0   # range unknown


def test_saved_joint_map_keeps_its_range(tmp_path):
    q = robocal.sample_joints(UR10, 200, rng=4)
    jmap = robocal.calibration.fit_joint_map(UR10, q, UR10.fk(q)[:, :3, 3], 2)
    path = robocal.save_result(jmap, tmp_path / "map.json")
    back = robocal.load_result(path)
    np.testing.assert_array_equal(back.joint_range, jmap.joint_range)


def test_density_study_whole_pool_fitted_once(data):
    q, m = data
    s = real_data.pose_density_study(UR10, q, m, [30, 100], np.arange(600, 700), np.arange(100),
                              seeds=[0, 1], models=["lm"])
    v = s.values("lm")
    assert v[0, 0] != v[0, 1] and v[1, 0] == v[1, 1]      # 100 = the whole pool


@pytest.mark.parametrize("module", [density, real_data], ids=lambda m: m.__name__)
def test_study_doctests(module):
    import doctest
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
