"""benchmarks/benchlib.py: peers compute the same robot, the race and rates are sane (no timing asserts)."""
import functools
import random

import benchlib as bench
import numpy as np
import pytest

import robocal


@pytest.fixture(scope="module")
def robot():
    return robocal.kr6r900()


@pytest.fixture(scope="module")
def q(robot):
    return robocal.sample_joints(robot, 300, rng=5)


def test_roboticstoolbox_agrees(robot, q):
    pytest.importorskip("roboticstoolbox")
    T = bench.rtb_ets(robot).eval(q)
    assert np.abs(T - robot.fk(q)).max() < 1e-9


def test_pytorch_kinematics_agrees(robot, q):
    pytest.importorskip("pytorch_kinematics")
    torch = pytest.importorskip("torch")
    T = bench.pk_chain(robot).forward_kinematics(torch.from_numpy(q)).get_matrix().numpy()
    assert T.dtype == np.float64
    assert np.abs(T - robot.fk(q)).max() < 1e-9


def test_peers_agree_on_a_perturbed_robot_with_a_base(robot, q):
    pytest.importorskip("roboticstoolbox")
    pytest.importorskip("pytorch_kinematics")
    base = robocal.xyzrpy_to_pose([100.0, -20.0, 5.0, 0.1, -0.2, 0.3])
    other = robocal.SerialRobot(robot.mdh + robocal.random_errors(robot, rng=2), base,
                                robot.flange, robot.limits, robot.joint_sign, "x")
    dev = bench.check_peer_fk(other, q)
    assert set(dev) == {"roboticstoolbox ETS.eval", "pytorch-kinematics"}
    assert max(dev.values()) < 1e-9


def test_check_peer_fk_raises_for_a_different_robot(robot, q, monkeypatch):
    pytest.importorskip("roboticstoolbox")
    wrong = robot.with_errors(np.full((6, 4), 1e-3))
    real = bench.rtb_ets
    monkeypatch.setattr(bench, "rtb_ets", lambda r: real(wrong))
    with pytest.raises(RuntimeError, match="differ"):
        bench.check_peer_fk(robot, q)


def test_urdf_text_describes_the_chain(robot):
    text = bench.mdh_urdf(robot)
    assert text.count('type="revolute"') == 6 and text.count('type="fixed"') == 1
    offs = bench.chain_offsets(robot)
    assert len(offs) == 7
    # the chain of offsets and z rotations is the robot's forward kinematics
    qk = np.array([0.1, -0.4, 0.3, 0.7, -0.2, 1.1])
    T = np.eye(4)
    for i, s in enumerate(robot.joint_sign):
        T = T @ offs[i] @ robocal.kinematics.mdh_transform(0.0, 0.0, s * qk[i], 0.0)
    assert np.allclose(T @ offs[6], robot.fk(qk), atol=1e-9)


def test_fk_rates_labels_and_ratios(robot, q):
    rates = bench.fk_rates(robot, q, repeat=1)
    expected = [lab for lab, peer in zip(bench.FK_LABELS, (None, "roboticstoolbox",
                                                           "pytorch_kinematics"))
                if peer is None or bench.peer_available(peer)]
    assert list(rates) == expected
    assert all(np.isfinite(v) and v > 0 for v in rates.values())
    if bench.FK_BASELINE in rates:
        assert bench.ratios(rates)[bench.FK_BASELINE] == 1.0
    with pytest.raises(ValueError, match="baseline"):
        bench.ratios({"a": 1.0}, baseline="b")


def test_fk_rates_rejects_bad_joints(robot):
    with pytest.raises(ValueError, match="q"):
        bench.fk_rates(robot, np.zeros((3, 5)))


def test_missing_peer_is_an_import_error_with_the_hint():
    assert not bench.peer_available("surely_not_a_peer_package")
    with pytest.raises(ImportError, match="requirements-bench.txt"):
        bench.require_peer("surely_not_a_peer_package")
    assert set(bench.PEERS) == {"roboticstoolbox", "pytorch_kinematics", "deap", "cma"}


def test_race_targets_and_data():
    assert bench.race_target(100) == pytest.approx(3 * 2.04e-4)
    with pytest.raises(ValueError, match="n_poses"):
        bench.race_target(7)
    p = bench.race_problem(10)
    assert p.q.shape == (10, 6) and p.q_val.shape == (1000, 6)


def _budgeted(method, problem, seed):
    """A tiny budget that does not depend on wall time: a fixed number of generations."""
    if method == "ga":
        return bench.fit_ga_race(problem, seed, generations=15)
    if method == "de":
        return bench.fit_de_race(problem, seed, maxiter=5)
    if method == "cma":
        return bench.fit_cma(problem, seed, maxiter=15)
    return bench.fit_deap(problem, seed, ngen=5, population=40)


@pytest.mark.parametrize("method", ["ga", "de", "cma", "deap"])
def test_methods_same_seed_same_sequence(method):
    if method in ("cma", "deap"):
        pytest.importorskip(method)
    problem = bench.race_problem(10)
    state, np_state = random.getstate(), np.random.get_state()[1].copy()
    a, b = (_budgeted(method, problem, 4) for _ in range(2))
    assert random.getstate() == state                        # no global seeding left behind
    assert np.array_equal(np.random.get_state()[1], np_state)
    va, vb = np.asarray(a.history["val_mse"]), np.asarray(b.history["val_mse"])
    assert len(va) >= 5 and np.array_equal(va, vb)
    train = np.asarray(a.history["train_mse"])
    assert np.all(np.diff(train) <= 0)                       # best so far never gets worse
    assert np.all(np.isfinite(va)) and np.all(np.diff(a.history["seconds"]) >= 0)
    assert a.errors.shape == (6, 4)


def test_stop_at_target_cuts_the_history_at_the_target():
    # capped by generations, not seconds: the same histories under any load; with this seed
    # both reach the target within the cap (GA at generation 191, DE at 177)
    race = functools.partial(bench.optimiser_race, 10, methods=("ga", "de"), max_seconds=None,
                             max_generations=220, rng=2)
    full, cut = race(), race(stop_at_target=True)
    for m in ("ga", "de"):
        hit = np.flatnonzero(full[m].val_mse <= full[m].target)
        assert hit.size, f"{m} never reached the target in 220 generations"
        # same seed: the same sequence, stopped at the first hit
        assert np.array_equal(cut[m].val_mse, full[m].val_mse[:hit[0] + 1])
        assert np.array_equal(cut[m].train_mse, full[m].train_mse[:hit[0] + 1])
        assert cut[m].evaluations < full[m].evaluations
        assert cut[m].time_to_target == cut[m].seconds[-1]


def test_optimiser_race_histories():
    race = bench.optimiser_race(10, max_seconds=None, max_generations=6, rng=1)
    expected = [m for m in bench.RACE_METHODS if m in ("ga", "de") or bench.peer_available(m)]
    assert list(race) == expected
    for r in race.values():
        assert r.target == pytest.approx(3 * 5.06e-4)
        assert r.seconds.shape == r.val_mse.shape == r.train_mse.shape == (6,)
        assert np.all(np.diff(r.train_mse) <= 0) and r.evaluations > 0
        t = r.time_to_target
        assert t is None or (t in r.seconds and r.val_mse[list(r.seconds).index(t)] <= r.target)
    with pytest.raises(ValueError, match="methods"):
        bench.optimiser_race(10, methods=("pso",))
    with pytest.raises(ValueError, match="max_seconds or max_generations"):
        bench.optimiser_race(10, max_seconds=None)
    with pytest.raises(ValueError, match="max_generations"):
        bench.optimiser_race(10, max_generations=0)


def test_a_generation_cap_gives_the_same_race_as_a_longer_one():
    """Generation-capped histories are prefixes of longer ones (no clock involved)."""
    short = bench.optimiser_race(10, methods=("ga", "de"), max_seconds=None,
                                 max_generations=4, rng=3)
    long = bench.optimiser_race(10, methods=("ga", "de"), max_seconds=None,
                                max_generations=9, rng=3)
    for m in ("ga", "de"):
        assert len(short[m].val_mse) == 4 and len(long[m].val_mse) == 9
        assert np.array_equal(short[m].val_mse, long[m].val_mse[:4])
        assert short[m].evaluations < long[m].evaluations


def test_race_time_to_target():
    r = bench.Race("x", np.array([0.1, 0.2, 0.3]), np.array([3.0, 1.0, 0.5]),
                   np.array([3.0, 1.0, 0.5]), 1.0, 3)
    assert r.time_to_target == 0.2
    assert bench.Race("x", r.seconds, r.val_mse, r.train_mse, 0.1, 3).time_to_target is None


def test_training_speedup_tiny():
    out = bench.training_speedup(hidden=((4,),), members=2, epochs=1, repeats=1)
    row = out[(4,)]
    assert row["sequential"] > 0 and row["batched"] > 0
    assert row["ratio"] == pytest.approx(row["sequential"] / row["batched"])
    assert row["max_weight_diff"] < 1e-6


def test_missing_peer_is_left_out_with_a_warning(robot, q, monkeypatch, caplog):
    import peers as bench_peers
    monkeypatch.setattr(bench_peers, "peer_available", lambda name: name not in ("cma", "deap",
                                                                                  "roboticstoolbox"))
    with caplog.at_level("WARNING", logger="peers"):
        race = bench.optimiser_race(10, max_seconds=None, max_generations=2, rng=0)
        rates = bench.fk_rates(robot, q[:20], repeat=1, check=False)
    assert list(race) == ["ga", "de"]
    assert "roboticstoolbox ETS.eval" not in rates and "robocal SerialRobot.fk" in rates
    assert "requirements-bench.txt" in caplog.text and "cma" in caplog.text
    with pytest.raises(ImportError, match="requirements-bench.txt"):
        bench.fit_cma(bench.race_problem(10))


@pytest.mark.parametrize("module", ["benchlib", "peers"])
def test_benchmark_library_doctests(module):
    import doctest
    import importlib
    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
