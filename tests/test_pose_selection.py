"""Which poses to measure: D- and I-optimal selection on the identification Jacobian."""
import numpy as np
import pytest

import robocal
from robocal.calibration import observability, select_poses

ROBOT = robocal.kr6r900()
CAND = robocal.sample_joints(ROBOT, 600, rng=0)
FREE = robocal.identifiability(ROBOT, CAND).free
# the column scales the selection uses: unit norms over the candidates
_J = robocal.kinematics.position_jacobian(ROBOT, CAND)[..., FREE]
SCALE = np.sqrt(np.einsum("nkp,nkp->p", _J, _J))


def d_score(q):
    return observability(ROBOT, q, "D", free=FREE, scale=SCALE)


@pytest.mark.parametrize("criterion", ["D", "I"])
def test_selected_sets_beat_random_sets_on_their_criterion(criterion):
    rows = select_poses(ROBOT, CAND, 25, criterion)
    assert len(rows) == 25 and len(set(rows.tolist())) == 25 and np.all(np.diff(rows) > 0)
    chosen = d_score(CAND[rows])
    randoms = [d_score(CAND[np.random.default_rng(s).choice(600, 25, replace=False)])
               for s in range(20)]
    assert chosen > max(randoms)
    np.testing.assert_array_equal(rows, select_poses(ROBOT, CAND, 25, criterion))


def test_exchange_never_worsens_the_greedy_set():
    greedy = select_poses(ROBOT, CAND, 20, exchange_sweeps=0)
    swapped = select_poses(ROBOT, CAND, 20, exchange_sweeps=2)
    assert d_score(CAND[swapped]) >= d_score(CAND[greedy]) - 1e-9


def test_selected_poses_calibrate_better_than_random_ones():
    """Perturb, calibrate on 30 poses, recover: averaged over error draws, selected < random."""
    rows = select_poses(ROBOT, CAND, 30, "I")
    sel, rnd = [], []
    for s in range(6):
        true = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=10 + s))
        m = robocal.measure(true, CAND, rng=20 + s)[:, :3, 3]
        truth = true.fk(CAND)[:, :3, 3]
        rr = np.random.default_rng(30 + s).choice(len(CAND), 30, replace=False)
        for idx, out in ((rows, sel), (rr, rnd)):
            res = robocal.calibrate(ROBOT, CAND[idx], m[idx])
            out.append(np.sqrt(np.mean(np.sum((res.predict(CAND) - truth) ** 2, axis=1))))
    assert np.mean(sel) < np.mean(rnd)


def test_observability_indices():
    q = CAND[:50]
    for c in ("D", "O1", "O3", "condition"):
        assert np.isfinite(observability(ROBOT, q, c))
    assert 0 < observability(ROBOT, q, "condition") <= 1
    # more poses never lower the smallest singular value of the (unnormalised-scale) set
    free = robocal.identifiability(ROBOT, CAND).free
    scale = np.ones(int(free.sum()))
    assert observability(ROBOT, CAND[:80], "O3", free=free, scale=scale) >= \
        observability(ROBOT, CAND[:50], "O3", free=free, scale=scale)


@pytest.mark.parametrize("kwargs, match", [
    ({"n": 0}, "n: expected an integer in \\[1, 600\\]"),
    ({"n": 601}, "n: expected"),
    ({"n": 2.5}, "n: expected"),
    ({"n": 10, "criterion": "A"}, "criterion"),
    ({"n": 10, "exchange_sweeps": -1}, "exchange_sweeps"),
    ({"n": 10, "free": np.ones(5, bool)}, "free"),
])
def test_bad_arguments_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        select_poses(ROBOT, CAND, **kwargs)


def test_bad_candidates_are_named():
    with pytest.raises(ValueError, match="candidates"):
        select_poses(ROBOT, CAND[:, :5], 10)
    bad = CAND.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match="candidates"):
        select_poses(ROBOT, bad, 10)
