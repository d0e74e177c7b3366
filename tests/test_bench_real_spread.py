"""benchmarks/bench_real_spread.py: its swappable solvers reproduce the geometric fit they
stand in for (so its comparisons of TSVD, priors and subsets are about the solver only)."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

import robocal
from robocal.calibration import geometric as cp
from robocal.calibration.core import _estimated_frames

ROOT = Path(__file__).resolve().parents[1]
SP, SO = 0.01, 4e-5


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location(
        "bench_real_spread", ROOT / "benchmarks" / "bench_real_spread.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def case():
    """A UR10 with MDH errors, measured in a tracker frame with a probe, with noise."""
    r = robocal.ur10()
    true = r.with_errors(robocal.random_errors(r, rng=3))
    base = robocal.xyzrpy_to_pose([2000.0, -500.0, 100.0, 0.1, -0.2, 1.5])
    tool = robocal.xyzrpy_to_pose([0.5, -1.0, 80.0, 0.05, 1.2, -0.1])
    true = robocal.SerialRobot(true.mdh, base, r.flange @ tool, r.limits, r.joint_sign)
    q = robocal.sample_joints(r, 40, rng=4, box=np.tile([-2.5, 2.5], (6, 1)))
    E = true.fk(q)
    g = np.random.default_rng(5)
    pos = E[:, :3, 3] + 0.3 * g.standard_normal((40, 3))      # model-error-like noise, mm
    framed, _ = _estimated_frames(r, q, pos, "estimate", "estimate")
    data = cp._Data(q, pos, E[:, :3, :3], np.full((40, 3), 1 / SP), np.full((40, 3), 1 / SO))
    return r, framed, data


def test_plain_solver_is_the_geometric_fit(bench, case):
    r, framed, data = case
    ref = robocal.calibrate(r, data.q, data.position, method="geometric", prior="none",
                            orientation=data.orientation, sigma_position=SP,
                            sigma_orientation=SO, base="estimate", tool="estimate")
    st = bench.fit(framed, data)
    qt = robocal.sample_joints(r, 50, rng=6)
    assert np.abs(bench.predict(framed, st, qt) - ref.predict(qt)).max() < 1e-6   # mm
    # and its leave-one-pose-out errors are the package's
    loo = cp._loo_position_errors(framed, data, st, 0.0)
    assert bench.loo_sq(framed, data, st, "tsvd", 36) == pytest.approx(
        np.sum(loo * loo, axis=1), rel=1e-6)


def test_prior_and_truncation_limits(bench, case):
    r, framed, data = case
    plain = bench.fit(framed, data)
    loose = np.full(36, np.inf)
    loose[:24] = 1e6
    assert np.abs(bench.fit(framed, data, "prior", loose).errors - plain.errors).max() < 1e-6
    tight = np.full(36, np.inf)
    tight[:24] = 1e-9                        # mm / rad: the prior pins the table
    assert np.abs(bench.fit(framed, data, "prior", tight).errors).max() < 1e-6
    # fewer kept directions fit the training poses worse, never better
    rss = [np.sum(bench.linearise(framed, data, bench.fit(framed, data, "tsvd", k))[0] ** 2)
           for k in (20, 26, 36)]
    assert rss[0] >= rss[1] >= rss[2] * (1 - 1e-9)
