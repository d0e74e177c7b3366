"""The one fit reports the fit of what it returns (its best iterate, never a rejected step)."""
import numpy as np
import pytest

import robocal
from robocal.data import ipa as data_ipa

ROBOT = robocal.kr6r900()
HAVE_DATA = data_ipa.data_available()


def fitted_mse(res, q, measured):
    return robocal.position_errors(res.predict(q), measured)["mse"]


@pytest.mark.parametrize("method", ["lm", "geometric"])
def test_simulated_history_ends_at_the_returned_fit(method):
    true = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1))
    data = robocal.make_dataset(ROBOT, true, 60, rng=2)
    res = robocal.calibrate(ROBOT, data.q, data.measured_position, method=method)
    assert res.train_mse == pytest.approx(fitted_mse(res, data.q, data.measured_position),
                                          rel=1e-9, abs=1e-20)
    # the history records improvements of the objective only: its last entry is its best
    cost = res.history["cost"]
    assert np.all(np.diff(cost) < 0) and len(cost) == len(res.history["train_mse"])
    assert res.info["cost"] <= res.info["cost_start"]


@pytest.mark.parametrize("max_nfev", [-5, 1.5, "3", True])
def test_max_nfev_must_be_a_count(max_nfev):
    data = robocal.make_dataset(ROBOT, ROBOT, 40, rng=2)
    with pytest.raises((ValueError, TypeError), match="max_nfev"):
        robocal.calibrate(ROBOT, data.q, data.measured_position, max_nfev=max_nfev)


@pytest.mark.skipif(not HAVE_DATA, reason="ipa-robot-accuracy data not found (see robocal.data.ipa)")
@pytest.mark.parametrize("series", ["B", "C", "D"])
@pytest.mark.parametrize("n", [50, 120, 300])
def test_real_subsets_report_their_own_fit(series, n):
    """Real UR10 subsets with estimated frames (where the old code reported up to 1e9 mm^2)."""
    d = robocal.load_ipa(series=series)
    rows = np.sort(np.random.default_rng(n).choice(len(d), size=min(n, len(d)), replace=False))
    q, m = d.q[rows], d.measured_position[rows]
    for method in ("lm", "geometric"):
        res = robocal.calibrate(robocal.ur10(), q, m, base="estimate", tool="estimate",
                                method=method, rng=0)
        assert res.train_mse == pytest.approx(fitted_mse(res, q, m), rel=1e-6)
        assert res.train_mse < 5.0          # mm^2 per pose: a real fit, not a diverged step
