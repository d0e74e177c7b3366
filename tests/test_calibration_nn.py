"""The "nn" calibration: a network learns where the real flange goes (mm, rad)."""
import numpy as np
import pytest

import robocal
from robocal.calibration import nn_features, paper_split, position_joints


def calibrate_nn(robot, q, measured, **options):
    """The network method through the one entry point, calibrate(method=\"nn\")."""
    return robocal.calibrate(robot, q, measured, method="nn", **options)


ROBOT = robocal.kr6r900()
TRUE = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1))
FAST = {"epochs": 40}


@pytest.fixture(scope="module")
def split():
    data = robocal.make_dataset(ROBOT, TRUE, 150, rng=2)
    return paper_split(data, 120, 30, rng=3)


def rms(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))))


def test_lowers_test_error(split):
    train, test = split
    before = rms(test.ideal_position, test.measured_position)
    # the non-parametric default (sin/cos of the joints -> residual) helps ...
    res = calibrate_nn(ROBOT, train.q, train.measured_position, rng=0)
    after = rms(res.predict(test.q), test.measured_position)
    assert after < 0.85 * before
    assert res.method == "nn" and res.robot is ROBOT and res.nominal is ROBOT
    assert res.seconds > 0 and res.converged and not res.info["model_informed"]
    # ... and the model-informed Jacobian inputs help far more
    informed = calibrate_nn(ROBOT, train.q, train.measured_position, rng=0, inputs="jacobian")
    assert rms(informed.predict(test.q), test.measured_position) < 0.4 * before
    assert informed.info["model_informed"]


@pytest.fixture(scope="module")
def paper_data():
    """The paper's 366 poses, 315 for training and 51 for testing."""
    return paper_split(robocal.make_dataset(ROBOT, TRUE, 366, rng=4), rng=5)


def check_stop_rule(res, cap):
    """The stop is the rule's or the cap's, as the history shows, and the kept weights are the holdout best."""
    hold, best = res.history["holdout_mse"], res.info["best_epoch"]
    cfg = res.info["config"]
    assert res.info["n_holdout"] == round(cfg.holdout * res.info["n_train"])
    # the kept weights: below every earlier epoch, and no later epoch better by min_delta
    assert (hold[:best] > hold[best]).all()
    assert (hold[best + 1:] >= hold[best] * (1 - cfg.min_delta)).all()
    if res.info["stop_reason"] == "plateau":             # `patience` epochs without such a gain
        assert len(hold) - best - 1 == cfg.patience
    else:
        assert res.info["stop_reason"] == "max_epochs" and len(hold) == cap


def test_default_network_converges_over_seeds(paper_data):
    """The default network (joints -> residual) stops on its plateau, far before its cap, on every seed."""
    train, test = paper_data
    for seed in range(3):
        res = calibrate_nn(ROBOT, train.q, train.measured_position, rng=seed)
        cap = res.info["config"].epochs
        assert res.info["stop_reason"] == "plateau", seed
        assert res.info["best_epoch"] < 0.05 * cap, seed
        check_stop_rule(res, cap)
        before = rms(test.ideal_position, test.measured_position)
        assert rms(res.predict(test.q), test.measured_position) < 0.5 * before, seed


def test_paper_mapping_over_seeds(paper_data):
    """The paper's mapping P_i -> P_m (2 x 50 tanh) over the whole range, three seeds.

    Where it stops is not asked: its held-out curve has long flat stretches, and whether
    one of them outlasts `patience` can hinge on rounding (inputs changed in their last
    digit moved seed 0 from a plateau at epoch 277 to the cap). What holds on every seed
    is the rule itself and the finding: it ends near the uncorrected error.
    """
    train, test = paper_data
    before = rms(test.ideal_position, test.measured_position)
    cap = 600
    for seed in range(3):
        res = calibrate_nn(ROBOT, train.q, train.measured_position, inputs="pose", output="pose",
                           hidden=(50, 50), epochs=cap, rng=seed)
        check_stop_rule(res, cap)
        assert 0.85 * before < rms(res.predict(test.q), test.measured_position) < 1.05 * before, seed


def test_paper_adam_training_does_not_freeze():
    """The staircase decay is floored: the learning rate never falls below min_learning_rate."""
    cfg = robocal.nn.mlp.PAPER_CONFIG
    assert cfg.learning_rate_at(10**7) == cfg.min_learning_rate > 0
    assert (cfg.hidden, cfg.activation, cfg.loss, cfg.optimizer) == ((50, 50), "tanh", "mae",
                                                                    "adam")


def test_history_per_epoch(split):
    train, test = split
    res = calibrate_nn(ROBOT, train.q, train.measured_position, rng=0, q_val=test.q,
                       measured_val=test.measured, **FAST)
    n = len(res.history["train_mse"])
    assert 1 <= n <= FAST["epochs"]
    for key in ("train_mse", "holdout_mse", "val_mse", "seconds", "train_loss"):
        assert res.history[key].shape == (n,)
    assert np.isfinite(res.history["val_mse"]).all()
    assert np.isfinite(res.history["holdout_mse"]).all()
    best = res.info["best_epoch"]
    assert res.history["train_mse"][best] < res.history["train_mse"][0]
    # the recorded validation MSE at the kept epoch is the mean squared distance of predict()
    assert res.history["val_mse"][best] == pytest.approx(
        robocal.position_errors(res.predict(test.q), test.measured_position)["mse"], rel=1e-9)
    # train_mse: the returned network on all the training poses (fitted and held out)
    assert res.train_mse == pytest.approx(
        robocal.position_errors(res.predict(train.q), train.measured_position)["mse"], rel=1e-9)
    no_val = calibrate_nn(ROBOT, train.q, train.measured_position, rng=0, **FAST)
    assert np.isnan(no_val.history["val_mse"]).all()


def test_same_seed_same_numbers(split):
    train, test = split
    a = calibrate_nn(ROBOT, train.q, train.measured_position, rng=5, **FAST)
    b = calibrate_nn(ROBOT, train.q, train.measured_position, rng=5, **FAST)
    c = calibrate_nn(ROBOT, train.q, train.measured_position, rng=6, **FAST)
    np.testing.assert_array_equal(a.predict(test.q), b.predict(test.q))
    np.testing.assert_array_equal(a.history["train_mse"], b.history["train_mse"])
    assert not np.array_equal(a.predict(test.q), c.predict(test.q))


def test_does_not_mutate_inputs(split):
    train, _ = split
    q, m = train.q.copy(), train.measured_position.copy()
    calibrate_nn(ROBOT, q, m, rng=0, epochs=2)
    np.testing.assert_array_equal(q, train.q)
    np.testing.assert_array_equal(m, train.measured_position)


@pytest.mark.parametrize("inputs", ["pose", "pose_matrix", "joints", "jacobian"])
@pytest.mark.parametrize("output", ["pose", "residual"])
def test_every_variant_predicts_positions(split, inputs, output):
    train, test = split
    res = calibrate_nn(ROBOT, train.q, train.measured_position, rng=0, inputs=inputs,
                       output=output, epochs=3)
    assert res.predict(test.q).shape == (len(test), 3)
    assert res.predict(test.q[0]).shape == (3,)
    assert res.predict(test.q[:4].reshape(2, 2, 6)).shape == (2, 2, 3)
    assert np.isfinite(res.predict(test.q)).all()


def test_residual_beats_pose_to_pose(split):
    """The paper's pose -> pose network cannot resolve millimetres on a metre."""
    train, test = split
    fits = {t: calibrate_nn(ROBOT, train.q, train.measured_position, rng=0, output=t,
                            inputs="pose", epochs=100) for t in ("pose", "residual")}
    err = {t: rms(f.predict(test.q), test.measured_position) for t, f in fits.items()}
    assert err["residual"] < 0.5 * err["pose"]


def test_features():
    q = robocal.sample_joints(ROBOT, 7, rng=0)
    assert position_joints(ROBOT, q) == (0, 1, 2, 3, 4)   # axis 6 passes through the flange
    assert nn_features(ROBOT, q, "pose").shape == (7, 6)
    f = nn_features(ROBOT, q, "joints", (0, 1, 2, 3, 4))
    np.testing.assert_allclose(f[:, :5] ** 2 + f[:, 5:] ** 2, 1.0)
    assert nn_features(ROBOT, q, "jacobian").shape == (7, 72)
    m = nn_features(ROBOT, q, "pose_matrix")
    np.testing.assert_allclose(m[:, :3], ROBOT.fk(q)[:, :3, 3])
    np.testing.assert_allclose(np.linalg.norm(m[:, 3:6], axis=1), 1.0)


def test_through_its_public_name(split):
    train, _ = split
    res = calibrate_nn(ROBOT, train.q, train.measured_position, rng=0, epochs=2,
                               config=robocal.NetworkConfig(hidden=(8,)))
    assert res.info["config"].hidden == (8,)
    assert res.info["config"].epochs == 2


def test_calibrate_dispatches_to_fit_nn(split):
    """calibrate(method="nn") is fit_nn on the checked problem: the same network."""
    train, test = split
    a = robocal.calibrate(ROBOT, train.q, train.measured_position, method="nn", rng=0, **FAST)
    problem = robocal.calibration.make_problem(ROBOT, train.q, train.measured_position)
    b = robocal.calibration.fit_nn(problem, 0, **FAST)
    assert robocal.METHODS["nn"] is robocal.calibration.fit_nn
    np.testing.assert_array_equal(a.predict(test.q), b.predict(test.q))


# ----------------------------------------------------------------------------- bad input
def test_nan_rows_named(split):
    train, _ = split
    m = train.measured_position.copy()
    m[[3, 7]] = np.nan
    with pytest.raises(ValueError, match=r"measured.*\[3, 7\]"):
        calibrate_nn(ROBOT, train.q, m)
    q = train.q.copy()
    q[5, 2] = np.inf
    with pytest.raises(ValueError, match=r"q.*5"):
        calibrate_nn(ROBOT, q, train.measured_position)


def test_mismatched_shapes(split):
    train, test = split
    with pytest.raises(ValueError, match="measured"):
        calibrate_nn(ROBOT, train.q, train.measured_position[:-1])
    with pytest.raises(ValueError, match="q"):
        calibrate_nn(ROBOT, train.q[:, :5], train.measured_position)
    with pytest.raises(ValueError, match="q_val, measured_val"):
        calibrate_nn(ROBOT, train.q, train.measured_position, q_val=test.q)
    with pytest.raises(ValueError, match="measured_val"):
        calibrate_nn(ROBOT, train.q, train.measured_position, q_val=test.q,
                     measured_val=test.measured_position[:3])


def test_too_few_samples():
    data = robocal.make_dataset(ROBOT, TRUE, 40, rng=0)
    with pytest.raises(ValueError, match="data: 40 poses are too few for a 315/51 split"):
        paper_split(data)
    with pytest.raises(ValueError, match="n_train"):
        paper_split(data, 5, 10)
    with pytest.raises(ValueError, match="n_test"):
        paper_split(data, 30, 0)
    with pytest.raises(ValueError, match="q"):
        calibrate_nn(ROBOT, data.q[:9], data.measured_position[:9])


@pytest.mark.parametrize("name, value", [("inputs", "quaternion"), ("output", "delta"),
                                         ("activation", "swish"), ("optimizer", "newton"),
                                         ("loss", "hinge")])
def test_unknown_option_values(split, name, value):
    train, _ = split
    with pytest.raises(ValueError, match=name):
        calibrate_nn(ROBOT, train.q, train.measured_position, **{name: value})


def test_unknown_option_name(split):
    train, _ = split
    with pytest.raises(ValueError, match="epoch"):
        calibrate_nn(ROBOT, train.q, train.measured_position, epoch=3)
    with pytest.raises(ValueError, match="config"):
        calibrate_nn(ROBOT, train.q, train.measured_position, config={"epochs": 3})
