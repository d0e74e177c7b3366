"""GA search of network hyperparameters: genome, converged fitness, diversity, executors, bad input."""
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import replace
from functools import partial

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robocal import nn as N
from robocal.ga import algorithm as GA
from robocal.nn import search as S

SPACE = S.SearchSpace()
TINY = S.SearchSpace(layers=(1, 2), neurons=(2, 8), epochs=(4, 30), batch_sizes=(8, 16),
                     base=N.NetworkConfig(patience=3))


def _data(seed=0, n=48):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, (n, 2))
    y = np.stack([np.sin(3 * x[:, 0]) + x[:, 1], x[:, 0] * x[:, 1]], axis=1) * 10.0
    return x, y


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=SPACE.n_genes, max_size=SPACE.n_genes))
def test_decode_encode_round_trip(genes):
    config = SPACE.decode(genes)
    assert SPACE.decode(SPACE.encode(config)) == config
    assert np.all((SPACE.encode(config) >= 0) & (SPACE.encode(config) <= 1))


def test_encode_decode_every_category():
    for act in SPACE.activations:
        for opt in SPACE.optimizers:
            for loss in SPACE.losses:
                c = N.NetworkConfig(hidden=(4, 64, 17), activation=act, optimizer=opt, loss=loss,
                                    batch_size=128, norm_range=(0.0, 1.0), epochs=100,
                                    learning_rate=1e-4)
                assert SPACE.decode(SPACE.encode(c)) == c


def test_gene_layout_and_bounds():
    assert SPACE.gene_names[:4] == ("layers", "neurons1", "neurons2", "neurons3")
    assert SPACE.n_genes == 11
    lo, hi = SPACE.decode(np.zeros(11)), SPACE.decode(np.ones(11))
    assert (len(lo.hidden), lo.hidden[0], lo.epochs, lo.learning_rate) == (1, 4, 100, 1e-4)
    assert (len(hi.hidden), hi.hidden[0], hi.epochs, hi.learning_rate) == (3, 64, 1000, 0.03)


@pytest.mark.parametrize("field, bad", [("activations", ("tanh", "swish")), ("optimizers", ("lbfgs",)),
                                        ("losses", ("l3",)), ("layers", (0, 2)), ("neurons", (8, 4)),
                                        ("batch_sizes", ()), ("norm_ranges", ((1.0, 0.0),)),
                                        ("learning_rate", (0.0, 1.0)), ("epochs", (5, 1))])
def test_bad_search_space(field, bad):
    with pytest.raises(ValueError, match=field):
        S.SearchSpace(**{field: bad})


def test_encode_rejects_configs_outside_the_space():
    with pytest.raises(ValueError, match="config"):
        SPACE.encode(N.NetworkConfig(hidden=(500,)))
    with pytest.raises(ValueError, match="config"):
        SPACE.encode(N.NetworkConfig(activation="linear"))
    with pytest.raises(ValueError, match="genes"):
        SPACE.decode(np.full(SPACE.n_genes, np.nan))


def _search(**kw):
    x, y = _data()
    xv, yv = _data(1, 20)
    args = dict(space=TINY, rng=3, population=6, generations=3, elite=1)
    args.update(kw)
    return S.search_networks(x, y, xv, yv, **args)


def test_search_improves_and_history_is_consistent():
    # with seed 3 the first generation's best survives 3 generations (as seed 0 did before the
    # training seeds came from the rng): 7 of the seeds 0-7 improve, 5 twice
    res = _search(rng=5)
    best, median = res.history["best"], res.history["median"]
    assert len(best) == len(median) == 4
    assert np.all(np.diff(best) <= 0) and best[-1] < best[0]
    assert np.all(best <= median)
    assert res.best_fitness == pytest.approx(best[-1])
    assert res.evaluated[0] == (res.best, res.best_fitness)
    assert all(a[1] <= b[1] for a, b in zip(res.evaluated, res.evaluated[1:]))


def test_networks_train_to_their_stop_and_records_say_why():
    res = _search()
    reasons = {r["stop_reason"] for r in res.records.values()}
    assert reasons <= {"plateau", "max_epochs", "diverged"} and "plateau" in reasons
    for c, r in res.records.items():
        assert 1 <= r["epochs"] <= c.epochs
        if r["stop_reason"] == "plateau":
            assert r["epochs"] == r["best_epoch"] + 1 + c.patience
    assert set(res.records) == {c for c, _ in res.evaluated}
    assert np.all((res.history["converged"] >= 0) & (res.history["converged"] <= 1))


def test_diversity_is_recorded_and_does_not_collapse():
    """Random-reset mutation, distinct children and restarts keep many genotypes alive."""
    res = _search(generations=8, population=8)
    g, d = res.history["genotypes"], res.history["distinct"]
    assert len(g) == len(d) == len(res.history["spread"]) == 9
    assert np.all(d == 8)                  # niching: every individual a distinct configuration
    assert g.min() >= 2 and np.median(g) >= 4
    assert np.all(res.history["spread"] > 0.05)


def test_restart_redraws_all_but_the_elite():
    res = _search(generations=3, population=6, min_genotypes=7)   # always below: restart each time
    assert res.history["restart"].tolist() == [0, 1, 1, 1]
    assert np.all(np.diff(res.history["best"]) <= 0)            # the elite survives the restarts


def test_reset_mutation_and_uniform_crossover_keep_genes_in_bounds():
    rng = np.random.default_rng(0)
    genes = rng.random((50, TINY.n_genes))
    lo, hi = np.zeros(TINY.n_genes), np.ones(TINY.n_genes)
    opts = GA.GAOptions(mutation="reset", categorical=tuple(TINY.categorical), reset_prob=1.0,
                        adapt="fixed", spread_weight=0.0)
    out = GA._mutate(genes, genes, 0.3, lo, hi, opts, rng)
    assert np.all((out >= 0) & (out <= 1))
    cat = TINY.categorical
    num = np.setdiff1d(np.arange(TINY.n_genes), cat)
    assert not np.allclose(out[:, cat], genes[:, cat]) and not np.allclose(out[:, num], genes[:, num])
    same = GA._mutate(genes, genes, 0.0, lo, hi, replace(opts, reset_prob=0.0), rng)
    np.testing.assert_array_equal(same, genes)
    c1, c2 = GA.CROSSOVERS["uniform"](genes[:2], genes[2:4], 0.5, rng)
    assert np.all((c1 == genes[:2]) | (c1 == genes[2:4])) and np.all(c1 + c2 == genes[:2] + genes[2:4])


def test_best_seed_reproduces_the_scored_network():
    res = _search()
    x, y = _data()
    xv, yv = _data(1, 20)
    net = N.train_network(x, y, res.best, rng=res.best_seed)
    err = np.mean(np.sum((net.predict(xv) - yv) ** 2, axis=1))
    assert err == pytest.approx(res.best_fitness, rel=1e-9)


def test_same_seed_same_numbers():
    a, b = _search(), _search()
    assert a.best == b.best
    np.testing.assert_array_equal(a.history["median"], b.history["median"])


# "spawn": a forked child of a process that has used torch's thread pool can deadlock
SPAWN_POOL = partial(ProcessPoolExecutor, mp_context=multiprocessing.get_context("spawn"))


@pytest.mark.parametrize("executor", [ThreadPoolExecutor, SPAWN_POOL], ids=["threads", "processes"])
def test_executor_map_equals_builtin_map(executor):
    ref = _search(generations=1)
    with executor(max_workers=2) as pool:
        par = _search(generations=1, map=pool.map)
    assert par.best == ref.best
    np.testing.assert_array_equal(par.history["best"], ref.history["best"])
    np.testing.assert_array_equal(par.history["median"], ref.history["median"])


def test_validation_split_when_no_validation_set():
    x, y = _data()
    res = S.search_networks(x, y, space=TINY, rng=0, population=4, generations=1, elite=1,
                            val_fraction=0.25)
    assert np.isfinite(res.best_fitness)
    xt, yt, xv, yv = S.split_validation(x, y, 0.25, rng=0)
    assert (len(xt), len(xv)) == (36, 12)


@pytest.mark.parametrize("kwargs, match", [
    (dict(population=1, elite=0), "population"),
    (dict(population=3, elite=3), "population"),
    (dict(generations=-1), "generations"),
    (dict(p_reset=1.5), "p_reset"),
    (dict(x=np.full((10, 2), np.nan)), "x"),
    (dict(y=np.ones((9, 2))), "y"),
    (dict(x_val=np.ones((4, 2)), y_val=None), "x_val, y_val"),
    (dict(x_val=np.ones((4, 3)), y_val=np.ones((4, 2))), "x_val"),
    (dict(x_val=np.ones((4, 2)), y_val=np.ones((5, 2))), "y_val"),
])
def test_bad_input_names_the_argument(kwargs, match):
    x, y = _data(n=10)
    args = dict(x=x, y=y, x_val=x[:3], y_val=y[:3], space=TINY, population=4, generations=1,
                elite=1)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        S.search_networks(**args)


@pytest.mark.parametrize("n, frac, match", [(2, 0.2, "x"), (3, 0.1, "x"), (10, 1.5, "val_fraction")])
def test_too_few_samples_for_the_split(n, frac, match):
    x, y = _data(n=n)
    with pytest.raises(ValueError, match=match):
        S.search_networks(x, y, space=TINY, population=4, generations=1, elite=1, val_fraction=frac)
