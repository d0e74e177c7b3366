"""Batched training of many networks: same numbers as one after another, same stopping rule."""
import numpy as np
import pytest
import torch

from robocal.nn import batched as NB
from robocal.nn import mlp as N

BASE = N.NetworkConfig(hidden=(12, 12), epochs=4, batch_size=16, learning_rate=1e-2,
                       decay_steps=7, decay_rate=0.8)


def _data(seed=0, n=80):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-100.0, 100.0, (n, 3))
    return x, x + 5.0 * np.sin(x[:, ::-1] / 30.0)


def _max_weight_diff(a: N.TrainedNetwork, b: N.TrainedNetwork) -> float:
    return max(float((p - q).detach().abs().max()) for p, q in
               zip(a.model.parameters(), b.model.parameters()))


def test_batched_equals_sequential_same_config():
    x, y = _data()
    xv, yv = _data(1, 30)
    seeds = [3, 4, 5]
    bat = NB.train_batched(x, y, BASE, rng=seeds, x_val=xv, y_val=yv)
    seq = NB.train_sequential(x, y, BASE, rng=seeds, x_val=xv, y_val=yv)
    for i, net in enumerate(seq):
        assert _max_weight_diff(bat.member(i), net) < 1e-9
        np.testing.assert_allclose(bat.histories[i].train_loss, net.history.train_loss, rtol=1e-9)
        np.testing.assert_allclose(bat.histories[i].val_mse_axis_mm2, net.history.val_mse_axis_mm2, rtol=1e-9)
    np.testing.assert_allclose(bat.predict(xv)[2], seq[2].predict(xv), atol=1e-8)


def test_members_equal_train_network_with_everything_different():
    """Different data sizes, widths, optimizers, losses, batch sizes, epochs, rates, ranges."""
    xs, ys = zip(*[_data(s, n) for s, n in [(0, 70), (1, 33), (2, 51), (3, 64)]])
    configs = [BASE,
               BASE.replace(hidden=(5, 20), optimizer="sgd", loss="mse", batch_size=8, epochs=6,
                            learning_rate=0.05),
               BASE.replace(hidden=(3, 4), optimizer="rmsprop", loss="huber", norm_range=(0, 1)),
               BASE.replace(optimizer="adamw", epochs=2, batch_size=32, decay_rate=0.5)]
    seeds = [11, 12, 13, 14]
    bat = NB.train_batched(list(xs), list(ys), configs, rng=seeds, x_val=list(xs), y_val=list(ys))
    for i in range(4):
        ref = N.train_network(xs[i], ys[i], configs[i], rng=seeds[i], x_val=xs[i], y_val=ys[i])
        assert _max_weight_diff(bat.member(i), ref) < 1e-9
        assert len(bat.histories[i].train_loss) == configs[i].epochs
        np.testing.assert_allclose(bat.histories[i].val_mse_axis_mm2, ref.history.val_mse_axis_mm2, rtol=1e-8)
    preds = bat.predict(list(xs))
    assert [p.shape for p in preds] == [(len(a), 3) for a in xs]


@pytest.mark.parametrize("activation", ["sigmoid", "softplus", "relu"])
def test_padding_is_exact_for_activations_nonzero_at_zero(activation):
    x, y = _data()
    configs = [BASE.replace(hidden=(4, 9), activation=activation),
               BASE.replace(hidden=(12, 3), activation=activation)]
    bat = NB.train_batched(x, y, configs, rng=[0, 1])
    for i, c in enumerate(configs):
        assert _max_weight_diff(bat.member(i), N.train_network(x, y, c, rng=[0, 1][i])) < 1e-9


def test_trainer_lowers_the_loss():
    x, y = _data()
    bat = NB.train_batched(x, y, BASE.replace(epochs=30), rng=0, n_members=3, x_val=x, y_val=y)
    for h in bat.histories:
        assert h.train_loss[-1] < 0.3 * h.train_loss[0]
        assert h.val_mse_axis_mm2[-1] < 0.1 * h.val_mse_axis_mm2[0]


def test_same_seed_same_numbers_and_seeds_differ():
    x, y = _data()
    a = NB.train_batched(x, y, BASE, rng=7, n_members=2)
    b = NB.train_batched(x, y, BASE, rng=7, n_members=2)
    assert all(torch.equal(p, q) for p, q in zip(a.weights, b.weights))
    assert not torch.equal(a.weights[0][0], a.weights[0][1])


def test_member_is_an_ordinary_trained_network():
    x, y = _data()
    bat = NB.train_batched(x, y, [BASE, BASE.replace(hidden=(4, 6))], rng=[1, 2])
    net = bat.member(1)
    assert [tuple(p.shape) for p in net.model.parameters()] == [(4, 3), (4,), (6, 4), (6,), (3, 6), (3,)]
    np.testing.assert_allclose(net.predict(x), bat.predict(x)[1], atol=1e-9)


def test_batch_key_and_mixed_output_activations_rejected():
    assert NB.batch_key(BASE) == ("linear", "float64")
    assert NB.batch_key(BASE.replace(activation="relu", hidden=(3,))) == NB.batch_key(BASE)
    x, y = _data()
    with pytest.raises(ValueError, match="configs"):
        NB.train_batched(x, y, [BASE, BASE.replace(output_activation="tanh")], rng=[0, 1])
    with pytest.raises(ValueError, match="configs"):
        NB.train_batched(x, y, [BASE, BASE.replace(dtype="float32")], rng=[0, 1])


def test_mixed_depths_and_activations_equal_train_network():
    """Shallower members pass through fixed identity layers: exact, and untrained."""
    x, y = _data()
    xv, yv = _data(1, 30)
    configs = [BASE.replace(hidden=(7,), activation="relu"), BASE.replace(hidden=(4, 9, 5)),
               BASE.replace(hidden=(12, 3), activation="softplus", optimizer="adamw"),
               BASE.replace(hidden=(20,), activation="elu", optimizer="sgd", learning_rate=0.05)]
    seeds = [21, 22, 23, 24]
    bat = NB.train_batched(x, y, configs, rng=seeds, x_val=xv, y_val=yv)
    for i, c in enumerate(configs):
        ref = N.train_network(x, y, c, rng=seeds[i], x_val=xv, y_val=yv)
        net = bat.member(i)
        assert [tuple(p.shape) for p in net.model.parameters()] == \
            [tuple(p.shape) for p in ref.model.parameters()]
        assert _max_weight_diff(net, ref) < 1e-9
        np.testing.assert_allclose(bat.histories[i].val_mse_axis_mm2, ref.history.val_mse_axis_mm2, rtol=1e-8)
        np.testing.assert_allclose(bat.predict(xv)[i], ref.predict(xv), atol=1e-8)


@pytest.mark.parametrize("kwargs, match", [
    (dict(x=np.full((10, 3), np.nan)), "x"),
    (dict(y=np.ones((9, 3))), "y"),
    (dict(x=np.ones((10, 3, 2, 1))), "x"),
    (dict(x=np.ones((1, 3)), y=np.ones((1, 3))), "x"),
    (dict(x_val=np.ones((4, 3))), "x_val, y_val"),
    (dict(x_val=np.ones((4, 2)), y_val=np.ones((4, 3))), "x_val"),
    (dict(y_val=np.ones((4, 3)), x_val=np.ones((5, 3))), "y_val"),
    (dict(rng=[1, 2, 3]), "configs|rng"),
])
def test_bad_input_names_the_argument(kwargs, match):
    x, y = _data(n=10)
    args = dict(x=x, y=y, configs=[BASE, BASE], rng=[0, 1], x_val=None, y_val=None)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        NB.train_batched(**args)


def test_nan_rows_are_reported():
    x, y = _data(n=10)
    x[3, 1] = np.inf
    with pytest.raises(ValueError, match=r"x.*rows \[3\]"):
        NB.train_batched(x, y, BASE, rng=0, n_members=2)


# --------------------------------------------------------------------------- the stopping rule
STOP = BASE.replace(epochs=80, patience=4, min_learning_rate=1e-4)


def _same_training(bat, seq, rtol=1e-8):
    for i, net in enumerate(seq):
        h, g = bat.histories[i], net.history
        assert (h.stop_reason, h.best_epoch, h.epochs, h.n_holdout) == \
            (g.stop_reason, g.best_epoch, g.epochs, g.n_holdout)
        assert _max_weight_diff(bat.member(i), net) < 1e-9
        for key in ("train_loss", "train_mse_axis_mm2", "holdout_mse_axis_mm2", "val_mse_axis_mm2"):
            np.testing.assert_allclose(getattr(h, key), getattr(g, key), rtol=rtol)


def test_stopping_rule_equals_train_network_member_by_member():
    """Members stopping at different epochs for different reasons (which also compacts
    the stack) end exactly as train_network ends each of them."""
    x, y = _data()
    xv, yv = _data(1, 30)
    configs = [STOP, STOP.replace(patience=2, hidden=(5,), activation="relu"),
               STOP.replace(holdout=0.0, epochs=15, optimizer="sgd", activation="elu"),
               STOP.replace(batch_size=8, loss="mse", optimizer="rmsprop", holdout=0.3),
               STOP.replace(epochs=6, patience=100, activation="sigmoid")]
    seeds = [3, 4, 5, 6, 7]
    bat = NB.train_batched(x, y, configs, rng=seeds, x_val=xv, y_val=yv)
    seq = NB.train_sequential(x, y, configs, rng=seeds, x_val=xv, y_val=yv)
    _same_training(bat, seq)
    reasons = bat.stop_reasons
    assert reasons[2] == "no_holdout" and reasons[4] == "max_epochs"
    assert "plateau" in reasons
    assert len(set(bat.epochs_run)) >= 3            # members really stopped apart
    assert bat.histories[3].n_holdout == round(0.3 * len(x))


def test_best_weights_restored_and_holdout_rows_not_fitted():
    x, y = _data()
    bat = NB.train_batched(x, y, STOP.replace(patience=3), rng=[0, 1])
    for i, h in enumerate(bat.histories):
        assert h.stop_reason == "plateau"
        assert h.epochs == h.best_epoch + 1 + 3      # stopped `patience` epochs after the best
        assert h.holdout_mse_axis_mm2[h.best_epoch] == np.nanmin(h.holdout_mse_axis_mm2)
        # the member predicts with the best epoch's weights: over all its rows, the
        # row-weighted mean of that epoch's fitted and held-out MSE
        err = N.mse_axis_mm2(bat.member(i).predict(x), y)
        n_h = h.n_holdout
        expect = (h.train_mse_axis_mm2[h.best_epoch] * (len(x) - n_h) + h.holdout_mse_axis_mm2[h.best_epoch] * n_h) / len(x)
        assert err == pytest.approx(expect, rel=1e-9)


def test_diverging_member_is_stopped_alone():
    x, y = _data()
    configs = [STOP.replace(optimizer="sgd", loss="mse", learning_rate=1e8, min_learning_rate=1e8),
               STOP]
    bat = NB.train_batched(x, y, configs, rng=[1, 2])
    seq = NB.train_sequential(x, y, configs, rng=[1, 2])
    assert seq[0].history.stop_reason == bat.histories[0].stop_reason == "diverged"
    assert bat.histories[1].stop_reason == seq[1].history.stop_reason != "diverged"
    assert _max_weight_diff(bat.member(1), seq[1]) < 1e-9


def test_learning_rate_floor_keeps_training_alive():
    """With a decay that would freeze the rate, the floor keeps the members learning."""
    x, y = _data()
    frozen = STOP.replace(decay_steps=1, decay_rate=0.1, epochs=40, patience=40, holdout=0.0)
    floor = NB.train_batched(x, y, frozen.replace(min_learning_rate=1e-3), rng=[0])
    none = NB.train_batched(x, y, frozen.replace(min_learning_rate=0.0), rng=[0])
    a, b = floor.histories[0].train_mse_axis_mm2, none.histories[0].train_mse_axis_mm2
    assert b[-1] == pytest.approx(b[5], rel=1e-6)     # rate ~0 after a few steps: nothing moves
    assert a[-1] < 0.5 * a[5]
    _same_training(floor, NB.train_sequential(x, y, frozen.replace(min_learning_rate=1e-3), rng=[0]))


def test_lbfgs_members_are_refused_with_a_pointer():
    x, y = _data()
    with pytest.raises(ValueError, match="lbfgs.*train_sequential"):
        NB.train_batched(x, y, [BASE, N.LBFGS_CONFIG.replace(hidden=(12, 12))], rng=[0, 1])


def test_batched_training_is_deterministic_with_stops():
    x, y = _data()
    configs = [STOP, STOP.replace(patience=2), STOP.replace(activation="softplus")]
    a = NB.train_batched(x, y, configs, rng=5)
    b = NB.train_batched(x, y, configs, rng=5)
    assert all(torch.equal(p, q) for p, q in zip(a.weights + a.biases, b.weights + b.biases))
    assert a.stop_reasons == b.stop_reasons
