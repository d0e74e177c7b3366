"""Direction features and the LSTM sequence model."""
import numpy as np
import pytest

import robocal
from robocal.data import motion_signs
from robocal.nn import commanded_directions, direction_features, fit_sequence, sequence_windows


def test_direction_features_layout():
    q = np.array([[0.0, np.pi / 2], [np.pi, 0.0]])
    s = np.array([[1.0, -1.0], [0.0, 1.0]])
    f = direction_features(q, s)
    assert f.shape == (2, 6)
    assert np.allclose(f[0], [0, 1, 1, 0, 1, -1])
    assert direction_features(q, s, joints=(1,)).shape == (2, 4)


def test_commanded_directions_use_the_commands_only():
    # joint 0 moves up then down; joint 1 never moves: unknown (0), whatever the simulation says
    q = np.array([[0.0, 0.3], [0.1, 0.3], [0.1, 0.3], [0.05, 0.3]])
    assert commanded_directions(q).tolist() == [[0, 0], [1, 0], [1, 0], [-1, 0]]
    robot = robocal.kr6r900()
    tr = robocal.data.make_trajectories(robot, robot, 3, 30, np.full(6, 2e-3), rng=0, initial=1.0)
    d = commanded_directions(tr.q)
    assert (d[:, 0] == 0).all()                  # the approach to the start is not in the log
    moved = d != 0
    # where the gap was crossed, the controller's direction explains the hidden state exactly
    edge = np.isclose(np.abs(tr.state), 1e-3)
    both = moved & edge
    assert both.mean() > 0.7
    assert np.allclose(tr.state[both], -d[both] * 1e-3)


def test_sequence_windows_hold_the_last_k_commands():
    q = np.arange(2 * 6 * 3, dtype=float).reshape(2, 6, 3)
    w = sequence_windows(q, 4)
    assert w.shape == (2, 3, 4, 3)
    assert np.array_equal(w[1, 2], q[1, 2:6])
    assert np.array_equal(w[:, :, -1], q[:, 3:])


def _toy(rng):
    # target: the last-motion sign of joint 0 -- needs history when the joint stands still
    rng = np.random.default_rng(rng)
    steps = rng.uniform(-0.1, 0.1, (60, 30, 2)) * (rng.random((60, 30, 2)) < 0.5)
    q = np.cumsum(steps, axis=1)
    s = motion_signs(q, 1.0)
    w = sequence_windows(q, 6).reshape(-1, 6, 2)
    return w, s[:, 5:, :1].reshape(-1, 1)


def test_lstm_learns_a_direction_and_repeats():
    w, y = _toy(0)
    wv, yv = _toy(5)
    m = fit_sequence(w, y, rng=1, hidden=16, epochs=15, holdout=0.0, windows_val=wv, y_val=yv)
    err = np.sqrt(np.mean((m.predict(w) - y) ** 2))
    assert err < 0.5                                   # vs 1.0 for predicting 0
    h = m.history
    assert h["train_mse"][-1] < h["train_mse"][0] and h["val_mse"][-1] < h["val_mse"][0]
    assert np.isnan(h["holdout_mse"]).all() and m.stop_reason == "no_holdout"
    assert h["val_mse"][-1] == pytest.approx(np.mean((m.predict(wv) - yv) ** 2), rel=1e-5)
    m2 = fit_sequence(w, y, rng=1, hidden=16, epochs=15, holdout=0.0)
    assert np.array_equal(m.predict(w[:10]), m2.predict(w[:10]))   # val set only recorded


def test_lstm_stops_on_the_holdout_plateau_and_keeps_the_best_weights():
    w, y = _toy(1)
    groups = np.repeat(np.arange(60), 25)               # 60 walks of 25 windows
    m = fit_sequence(w, y, rng=2, hidden=8, epochs=400, patience=8, groups=groups)
    h = m.history
    assert m.converged and len(h["train_mse"]) < 400
    assert len(h["train_mse"]) == m.best_epoch + 1 + 8
    assert np.nanargmin(h["holdout_mse"]) == m.best_epoch
    assert h["holdout_mse"][m.best_epoch] < 0.5 * h["holdout_mse"][0]
    assert not np.isnan(h["holdout_mse"]).any() and np.isnan(h["val_mse"]).all()
    # the held-out rows are whole walks: about 15 % of them
    same = fit_sequence(w, y, rng=2, hidden=8, epochs=400, patience=8, groups=groups)
    assert np.array_equal(m.predict(w[:10]), same.predict(w[:10]))


@pytest.mark.parametrize("call, name", [
    (lambda: direction_features(np.zeros((2, 3)), np.full((2, 3), 0.5)), "signs"),
    (lambda: direction_features(np.zeros(3), np.zeros(3)), "q"),
    (lambda: sequence_windows(np.zeros((2, 5, 3)), 6), "k"),
    (lambda: sequence_windows(np.zeros((5, 3)), 2), "q"),
    (lambda: fit_sequence(np.zeros((4, 3, 2)), np.zeros((5, 1))), "y"),
    (lambda: fit_sequence(np.full((4, 3, 2), np.nan), np.zeros((4, 1))), "windows"),
    (lambda: fit_sequence(np.zeros((4, 3, 2)), np.zeros((4, 1)), holdout=0.6), "holdout"),
    (lambda: fit_sequence(np.zeros((4, 3, 2)), np.zeros((4, 1)), patience=0), "patience"),
    (lambda: fit_sequence(np.zeros((4, 3, 2)), np.zeros((4, 1)), groups=np.zeros(3)), "groups"),
    (lambda: fit_sequence(np.zeros((4, 3, 2)), np.zeros((4, 1)), windows_val=np.zeros((2, 3, 2)),
                          y_val=np.zeros((3, 1))), "y_val"),
])
def test_bad_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_predict_checks_the_window_length():
    w, y = _toy(2)
    m = fit_sequence(w[:50], y[:50], rng=0, hidden=4, epochs=1)
    with pytest.raises(ValueError, match="windows"):
        m.predict(w[:5, :3])
