"""The compiled population trainer against the per-network torch trainer it reproduces."""
import numba
import numpy as np
import pytest
import torch

from robocal import nn as N
from robocal.nn import population as P
from robocal.nn import search as S

SPACE = S.SearchSpace(neurons=(3, 24), epochs=(20, 80), batch_sizes=(8, 16, 64),
                      base=N.NetworkConfig(patience=6))


def _data(seed=0, n=70):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-400.0, 600.0, (n, 3))
    return x, x + 0.4 * np.sin(x[:, ::-1] / 150.0) + rng.normal(0.0, 0.01, x.shape)


def _fitness(net, xv, yv):
    return float(np.mean(np.sum((net.predict(xv) - yv) ** 2, axis=-1)))


def _sample(n=14, seed=11):
    """Genotypes covering every choice of the space (each category cycled), then random ones."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        g = rng.random(SPACE.n_genes)
        for j, k in zip(SPACE.categorical, (3, 5, 4, 3, 3, 3)):
            g[j] = ((i % k) + 0.5) / k
        out.append(SPACE.decode(g))
    return out


def test_every_gene_gives_the_torch_networks_stop_and_fitness():
    x, y = _data()
    xv, yv = _data(1, 30)
    configs = _sample() + [SPACE.base.replace(hidden=(6,), holdout=0.0, epochs=15)]     # no holdout
    seeds = list(range(100, 100 + len(configs)))
    pop = P.train_population(x, y, configs, rng=seeds, x_val=xv, y_val=yv)
    seen = set()
    for c, s, net in zip(configs, seeds, pop):
        ref = N.train_network(x, y, c, rng=s, x_val=xv, y_val=yv)
        same = P.same_training(net, ref)
        assert same["same_stop"], (c, net.history.epochs, ref.history.epochs)
        assert same["max_rel_diff"] < 1e-9, c
        if ref.history.stop_reason != "diverged":
            assert _fitness(net, xv, yv) == pytest.approx(_fitness(ref, xv, yv), rel=1e-9)
            np.testing.assert_allclose(net.history.val_mse_axis_mm2, ref.history.val_mse_axis_mm2,
                                       rtol=1e-9)
        seen |= {c.activation, c.optimizer, c.loss, c.batch_size, c.norm_range, len(c.hidden),
                 ref.history.stop_reason}
    assert seen >= set(SPACE.activations) | set(SPACE.optimizers) | set(SPACE.losses) \
        | set(SPACE.batch_sizes) | set(SPACE.norm_ranges) | {1, 2, 3} \
        | {"plateau", "max_epochs", "no_holdout"}


def test_a_diverging_network_stops_where_torchs_does():
    x, y = _data()
    c = SPACE.base.replace(hidden=(5,), optimizer="sgd", learning_rate=50.0, loss="mse", epochs=30,
                           activation="relu")
    net, ref = P.train_population(x, y, [c], rng=[1])[0], N.train_network(x, y, c, rng=1)
    assert ref.history.stop_reason == "diverged" and P.same_training(net, ref)["same_stop"]
    np.testing.assert_allclose(net.history.train_loss[:-1], ref.history.train_loss[:-1], rtol=1e-9)


def test_threads_and_history_mode_change_no_number():
    x, y = _data(2)
    configs = _sample(6, seed=3)
    a = P.train_population(x, y, configs, rng=7, num_threads=1)
    b = P.train_population(x, y, configs, rng=7, num_threads=2, history=False)
    for u, w in zip(a, b):
        assert (u.history.epochs, u.history.best_epoch) == (w.history.epochs, w.history.best_epoch)
        np.testing.assert_array_equal(u.predict(x), w.predict(x))
        np.testing.assert_array_equal(u.history.holdout_mse_axis_mm2, w.history.holdout_mse_axis_mm2)
        best = u.history.best_epoch
        assert w.history.train_mse_axis_mm2[best] == u.history.train_mse_axis_mm2[best]
        assert np.isnan(np.delete(w.history.train_mse_axis_mm2, best)).all()


def test_uncompiled_configs_train_with_torch_and_ensemble_shapes():
    x, y = _data(3, 40)
    lbfgs = N.mlp.LBFGS_CONFIG.replace(hidden=(4,), epochs=5)
    pop = P.train_population(x, y, [lbfgs, SPACE.base.replace(hidden=(4,), epochs=5)], rng=[1, 2])
    assert not P.compiled(lbfgs) and P.compiled(SPACE.base)
    np.testing.assert_array_equal(pop[0].predict(x), N.train_network(x, y, lbfgs, rng=1).predict(x))
    ens = N.train_batched(x, y, SPACE.base.replace(hidden=(4,), epochs=5), rng=0, n_members=3)
    assert ens.predict(x).shape == (3, 40, 3) and len(ens.stop_reasons) == 3
    mean, std = N.ensemble_spread(ens, x)
    assert mean.shape == std.shape == (40, 3) and (std > 0).all()


@pytest.mark.parametrize("kwargs, match", [
    ({"x": np.full((5, 3), np.nan)}, "x"), ({"y": np.zeros((4, 3))}, "y"),
    ({"x_val": np.zeros((3, 3))}, "x_val, y_val"), ({"configs": ["adam"]}, "configs"),
    ({"rng": [1, 2, 3]}, "rng"), ({"x_val": np.zeros((3, 2)), "y_val": np.zeros((3, 3))}, "x_val")])
def test_bad_input_names_the_argument(kwargs, match):
    args = {"x": np.zeros((5, 3)), "y": np.zeros((5, 3)), "configs": [SPACE.base], "rng": [0]}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        P.train_population(**args)


@numba.njit(error_model="numpy", fastmath={"contract"})
def _exp_log1p(x, y):
    e, em1, lg = np.empty_like(x), np.empty_like(x), np.empty_like(y)
    for i in range(x.shape[0]):
        e[i], em1[i] = P._exp_expm1(x[i])
    for i in range(y.shape[0]):
        lg[i] = P._log1p(y[i])
    return e, em1, lg


def _ulps(a, b):
    """|a - b| in units of the spacing of doubles at b (0 where both are equal or NaN)."""
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    return np.where(same, 0.0, np.abs(a - b) / np.spacing(np.abs(np.where(same, 1.0, b))))


def test_inline_exp_expm1_log1p_keep_libms_numbers_and_limits():
    rng = np.random.default_rng(4)
    x = np.concatenate([rng.uniform(-40.0, 40.0, 4000), rng.uniform(-1e-3, 1e-3, 500),
                        rng.uniform(-745.0, 709.7, 500), rng.uniform(-745.1, -708.4, 200)])
    y = np.concatenate([np.exp(rng.uniform(-60.0, 20.0, 4000)), rng.uniform(0.0, 1.0, 500)])
    e, em1, lg = _exp_log1p(x, y)
    assert _ulps(e, np.exp(x)).max() <= 2 and _ulps(em1, np.expm1(x)).max() <= 3
    assert _ulps(lg, np.log1p(y)).max() <= 3
    edge = np.array([np.nan, np.inf, -np.inf, 709.78, 709.79, -745.13, -745.14, 0.0])
    e, em1, lg = _exp_log1p(edge, np.array([np.nan, np.inf, 0.0, 1e-310]))
    with np.errstate(over="ignore"):                          # overflow and underflow where libm's are
        np.testing.assert_array_equal(e, np.exp(edge))
        np.testing.assert_array_equal(em1, np.expm1(edge))
    np.testing.assert_array_equal(lg, [np.nan, np.inf, 0.0, 1e-310])


@pytest.mark.parametrize("name", list(P.ACT_CODES))
def test_activation_pass_gives_torchs_values_and_slopes(name):
    rng = np.random.default_rng(5)
    z = np.concatenate([rng.normal(0.0, 4.0, 1200), rng.normal(0.0, 1e-5, 60), [30.0, -30.0, 800.0, -800.0]])
    z = z.reshape(4, -1)
    bias = rng.normal(0.0, 0.1, z.shape[1])
    o, dz = z.copy(), np.empty_like(z)
    P._activate(P.ACT_CODES[name], o, dz, bias, True)
    t = torch.tensor(z + bias, requires_grad=True)
    f = {"linear": lambda u: u, "tanh": torch.tanh, "relu": torch.relu, "sigmoid": torch.sigmoid,
         "elu": torch.nn.functional.elu, "softplus": torch.nn.functional.softplus}[name]
    f(t).sum().backward()
    assert _ulps(o, f(t).detach().numpy()).max() <= 3
    # a slope near saturation (1 - tanh^2, (1 - s) s) is a difference of rounded numbers:
    # within a few ulp of 1, as torch's own slope is
    np.testing.assert_allclose(dz, t.grad.numpy(), rtol=1e-15, atol=1e-15)
    nan = np.full((1, 3), np.nan)
    P._activate(P.ACT_CODES[name], nan, np.empty_like(nan), np.zeros(3), True)
    assert np.isnan(nan).all()                                   # a diverged training shows
