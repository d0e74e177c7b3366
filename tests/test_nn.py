"""The paper's network: configuration, normaliser, MLP, trainer."""
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from robocal import nn as N

TINY = N.NetworkConfig(hidden=(16, 16), epochs=40, batch_size=16, learning_rate=1e-2,
                       decay_steps=100, decay_rate=0.8)


def _problem(seed=0, n=128):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-50.0, 50.0, (n, 2))
    y = np.stack([x[:, 0] + 0.01 * x[:, 1] ** 2, np.sin(x[:, 0] / 20.0) * 10.0], axis=1)
    return x, y


# ------------------------------------------------------------------ config

@pytest.mark.parametrize("field, bad", [("activation", "tanhh"), ("output_activation", "soft"),
                                        ("loss", "l3"), ("optimizer", "newton"), ("dtype", "int8")])
def test_unknown_names_list_valid_choices(field, bad):
    with pytest.raises(ValueError, match=field) as err:
        N.NetworkConfig(**{field: bad})
    assert "valid choices" in str(err.value)


@pytest.mark.parametrize("field, bad", [("learning_rate", 0.0), ("decay_rate", -1.0),
                                        ("batch_size", 0), ("epochs", 0), ("hidden", (5, 0)),
                                        ("norm_range", (1.0, -1.0))])
def test_bad_numbers(field, bad):
    with pytest.raises(ValueError, match=field):
        N.NetworkConfig(**{field: bad})


def test_config_defaults_are_the_papers_and_replace_validates():
    cfg = N.NetworkConfig()
    assert (cfg.hidden, cfg.activation, cfg.output_activation, cfg.loss, cfg.optimizer) == \
        ((50, 50), "tanh", "linear", "mae", "adam")
    assert cfg.replace(hidden=[8, 4]).hidden == (8, 4)
    with pytest.raises(ValueError, match="optimizer"):
        cfg.replace(optimizer="nope")


def test_staircase_decay():
    cfg = N.NetworkConfig(learning_rate=0.1, decay_rate=0.5, decay_steps=10)
    assert [cfg.learning_rate_at(s) for s in (0, 9, 10, 25)] == [0.1, 0.1, 0.05, 0.025]


# ------------------------------------------------------------------ normaliser

@settings(max_examples=50, deadline=None)
@given(hnp.arrays(float, st.tuples(st.integers(2, 30), st.integers(1, 4)),
                  elements=st.floats(-1e4, 1e4)))
def test_normalizer_round_trip(x):
    norm = N.Normalizer.fit(x)
    z = norm.transform(x)
    assert z.min() >= -1 - 1e-9 and z.max() <= 1 + 1e-9
    np.testing.assert_allclose(norm.inverse(z), x, atol=1e-9 * (1 + np.abs(x).max()))


def test_normalizer_range_and_constant_column():
    norm = N.Normalizer.fit([[0.0, 3.0], [4.0, 3.0]], feature_range=(0.0, 1.0))
    assert norm.transform([[2.0, 3.0]]).tolist() == [[0.5, 0.0]]
    assert norm.inverse([[1.0, 0.0]]).tolist() == [[4.0, 3.0]]
    with pytest.raises(ValueError, match="x"):
        norm.transform([[1.0, 2.0, 3.0]])


# ------------------------------------------------------------------ network

def test_build_mlp_shapes_dtype_and_seed():
    cfg = N.NetworkConfig(hidden=(7, 5), dtype="float32")
    a = N.build_mlp(3, 2, cfg, torch.Generator().manual_seed(1))
    b = N.build_mlp(3, 2, cfg, torch.Generator().manual_seed(1))
    assert [tuple(p.shape) for p in a.parameters()] == [(7, 3), (7,), (5, 7), (5,), (2, 5), (2,)]
    assert all(p.dtype == torch.float32 for p in a.parameters())
    assert all(torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters()))
    assert isinstance(a[-1], torch.nn.Identity) and isinstance(a[1], torch.nn.Tanh)


def test_trainer_lowers_loss_and_records_validation():
    x, y = _problem()
    xv, yv = _problem(seed=1, n=64)
    net = N.train_network(x, y, TINY, rng=0, x_val=xv, y_val=yv)
    h = net.history
    assert h.train_loss.shape == (TINY.epochs,) and h.val_mse_axis_mm2.shape == (TINY.epochs,)
    assert h.train_loss[-1] < 0.2 * h.train_loss[0]
    assert h.val_mse_axis_mm2[-1] < 0.2 * h.val_mse_axis_mm2[0]
    base = N.mse_axis_mm2(np.broadcast_to(y.mean(0), yv.shape), yv)
    assert N.mse_axis_mm2(net.predict(xv), yv) < 0.1 * base


def test_same_seed_same_numbers():
    x, y = _problem()
    a = N.train_network(x, y, TINY.replace(epochs=5), rng=42)
    b = N.train_network(x, y, TINY.replace(epochs=5), rng=42)
    c = N.train_network(x, y, TINY.replace(epochs=5), rng=43)
    np.testing.assert_array_equal(a.predict(x), b.predict(x))
    np.testing.assert_array_equal(a.history.train_loss, b.history.train_loss)
    assert not np.allclose(a.predict(x), c.predict(x))
    assert np.isnan(a.history.val_mse_axis_mm2).all()


def test_threads_restored_and_inputs_untouched():
    x, y = _problem()
    x0, y0 = x.copy(), y.copy()
    before = torch.get_num_threads()
    N.train_network(x, y, TINY.replace(epochs=1), rng=0, num_threads=1)
    assert torch.get_num_threads() == before
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(y, y0)


@pytest.mark.parametrize("kwargs, name", [
    (dict(x=np.zeros((4, 2)), y=np.zeros((5, 2))), "y"),
    (dict(x=np.zeros(4), y=np.zeros((4, 2))), "x"),
    (dict(x=np.array([[0.0, 1.0], [np.nan, 0.0]]), y=np.zeros((2, 2))), r"x: .*rows \[1\]"),
    (dict(x=np.zeros((4, 2)), y=np.zeros((4, 2)), x_val=np.zeros((3, 3)), y_val=np.zeros((3, 2))),
     "x_val"),
])
def test_trainer_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name):
        N.train_network(config=TINY, **kwargs)


def test_mse():
    assert N.mse_axis_mm2([[0.0, 0.0], [1.0, 1.0]], [[1.0, 1.0], [1.0, 3.0]]) == pytest.approx(1.5)
    with pytest.raises(ValueError, match="b"):
        N.mse_axis_mm2([1.0, 2.0], [1.0])
