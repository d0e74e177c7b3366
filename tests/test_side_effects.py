"""No process-wide side effects (issue 12, item 5).

* forward kinematics: a ``workers`` limit on its thread pool, the pool joined
  before the call returns, bitwise the same poses for every limit;
* building and training networks neither reads nor advances torch's global
  generator: the weights come from a generator derived from ``rng``;
* the network search draws every training seed from its ``rng``, not from the
  configuration's ``repr``;
* module-level constants are read-only (a walk over every module of robocal).
"""
import importlib
import pkgutil
import threading
import types

import numpy as np
import pytest
import torch

import robocal
from robocal import nn as N
from robocal.kinematics import _chain, fk_tables, fk_tables_positions
from robocal.nn import search as S

ROBOT = robocal.kr6r900()
# more than one block of _chain._BLOCK (table, pose) pairs, so a pool has work to share
Q = robocal.sample_joints(ROBOT, 2 * _chain._BLOCK + 123, rng=0)
TABLES = ROBOT.mdh + np.stack([robocal.random_errors(ROBOT, rng=s) for s in range(3)])


# --------------------------------------------------------------------------- FK threads
class _Recorder:
    """Stands in for ThreadPoolExecutor in _chain and records every pool it starts."""

    def __init__(self):
        self.sizes = []
        real = _chain.ThreadPoolExecutor

        class Pool(real):
            def __init__(pool, max_workers, **kw):
                self.sizes.append(max_workers)
                super().__init__(max_workers, **kw)
        self.Pool = Pool


@pytest.fixture
def pools(monkeypatch):
    rec = _Recorder()
    monkeypatch.setattr(_chain, "ThreadPoolExecutor", rec.Pool)
    return rec.sizes


@pytest.mark.parametrize("workers", [1, 2, 3, 64])
def test_fk_gives_bitwise_the_same_poses_for_every_workers_value(workers):
    ref = ROBOT.fk(Q)
    np.testing.assert_array_equal(ROBOT.fk(Q, workers=workers), ref)
    np.testing.assert_array_equal(fk_tables(ROBOT, TABLES, Q[:9000], workers=workers),
                                  fk_tables(ROBOT, TABLES, Q[:9000]))
    np.testing.assert_array_equal(fk_tables_positions(ROBOT, TABLES, Q, workers=workers),
                                  fk_tables_positions(ROBOT, TABLES, Q))
    out = np.empty((3, len(Q), 3))
    assert fk_tables_positions(ROBOT, TABLES, Q, out, workers=workers) is out


def test_fk_pool_is_bounded_by_workers_and_does_not_outlive_the_call(pools):
    n_jobs, cpus = 3, _chain.os.cpu_count() or 1   # Q: three blocks of poses for one table
    before = {t.ident for t in threading.enumerate()}
    ROBOT.fk(Q, workers=1)
    assert pools == []                          # one worker: the calling thread, no pool
    ROBOT.fk(Q, workers=2)
    assert pools == [2]
    ROBOT.fk(Q)                                 # default: up to os.cpu_count()
    default = [min(n_jobs, cpus)] if min(n_jobs, cpus) > 1 else []
    assert pools == [2] + default
    ROBOT.fk(Q, workers=100)                    # never more threads than blocks
    ROBOT.fk(Q[:10], workers=8)                 # one block: no pool
    assert pools == [2] + default + [n_jobs]
    left = [t for t in threading.enumerate()
            if t.ident not in before and t.name.startswith("robocal-fk")]
    assert left == []                           # every pool joined before fk returned


@pytest.mark.parametrize("bad, error", [(0, ValueError), (-2, ValueError), (1.5, ValueError),
                                        ("2", TypeError), (True, TypeError)])
def test_fk_refuses_a_bad_workers_value(bad, error):
    for call in (lambda: ROBOT.fk(Q[:3], workers=bad),
                 lambda: fk_tables(ROBOT, TABLES, Q[:3], workers=bad),
                 lambda: fk_tables_positions(ROBOT, TABLES, Q[:3], workers=bad)):
        with pytest.raises(error, match="workers: expected an integer >= 1 or None"):
            call()


# --------------------------------------------------------------------------- torch's generator
@pytest.fixture
def global_torch_state():
    """Restore torch's global generator after a test that seeds it."""
    with torch.random.fork_rng(devices=[]):
        yield


X = np.linspace(0.0, 100.0, 48)[:, None]
Y = np.hstack([np.sqrt(X), 0.01 * X ** 2])
SMALL = N.NetworkConfig(hidden=(6, 4), epochs=4, batch_size=16)


def _params(model) -> list:
    return [p.detach().clone() for p in model.parameters()]


def test_building_and_training_leave_torch_global_generator_alone(global_torch_state):
    torch.manual_seed(123)
    state = torch.random.get_rng_state()
    N.build_mlp(1, 2, SMALL, rng=0)
    N.build_mlp(1, 2, SMALL, torch.Generator().manual_seed(1))
    net = N.train_network(X, Y, SMALL, rng=0)
    nets = N.train_batched(X, Y, [SMALL, SMALL.replace(hidden=(3,), activation="relu")], rng=1)
    nets.member(1)
    N.fit_sequence(np.random.default_rng(2).uniform(-1, 1, (40, 3, 2)),
                   np.random.default_rng(3).normal(size=(40, 3)), rng=4, hidden=4, epochs=3)
    assert torch.equal(torch.random.get_rng_state(), state)
    assert net.history.epochs == 4              # it did train


def test_same_rng_same_weights_whatever_the_global_seed(global_torch_state):
    torch.manual_seed(1)
    a = _params(N.build_mlp(1, 2, SMALL, rng=7))
    pa = N.train_network(X, Y, SMALL, rng=7).predict(X)
    ba = N.train_batched(X, Y, [SMALL, SMALL], rng=[7, 8]).predict(X)
    torch.manual_seed(2)
    torch.rand(10)
    b = _params(N.build_mlp(1, 2, SMALL, rng=7))
    pb = N.train_network(X, Y, SMALL, rng=7).predict(X)
    bb = N.train_batched(X, Y, [SMALL, SMALL], rng=[7, 8]).predict(X)
    assert all(torch.equal(u, v) for u, v in zip(a, b))
    np.testing.assert_array_equal(pa, pb)
    np.testing.assert_array_equal(ba, bb)
    c = _params(N.build_mlp(1, 2, SMALL, rng=8))              # the rng does decide
    assert not torch.equal(a[0], c[0])
    d = _params(N.build_mlp(1, 2, SMALL, N.torch_generator(7)))  # rng=7 is torch_generator(7)
    assert all(torch.equal(u, v) for u, v in zip(a, d))


def test_build_mlp_refuses_a_seed_as_generator():
    with pytest.raises(ValueError, match="generator: expected a torch.Generator"):
        N.build_mlp(1, 2, SMALL, 3)
    with pytest.raises(ValueError, match="generator, rng"):
        N.build_mlp(1, 2, SMALL, torch.Generator(), rng=3)


# --------------------------------------------------------------------------- search seeds
SPACE = S.SearchSpace(layers=(1, 2), neurons=(2, 8), epochs=(3, 8), batch_sizes=(8, 16),
                      base=N.NetworkConfig(patience=2))


def _search(rng, **kw):
    x = np.random.default_rng(0).uniform(-1, 1, (40, 2))
    y = np.stack([np.sin(3 * x[:, 0]), x[:, 0] * x[:, 1]], axis=1)
    return S.search_networks(x[:30], y[:30], x[30:], y[30:], space=SPACE, rng=rng,
                             population=4, generations=1, elite=1, **kw)


def _seeds(res) -> dict:
    return {c: r["seed"] for c, r in res.records.items()}


def test_search_seeds_come_from_the_rng_not_from_repr(monkeypatch):
    a = _search(3)
    seeds = _seeds(a)
    assert len(set(seeds.values())) == len(seeds)       # one seed per configuration
    assert a.best_seed == seeds[a.best]
    b = _search(np.random.default_rng(3))                # the same rng as a Generator
    assert _seeds(b) == seeds and b.best_fitness == a.best_fitness
    np.testing.assert_array_equal(b.history["best"], a.history["best"])
    monkeypatch.setattr(N.NetworkConfig, "__repr__", lambda self: "NetworkConfig(...)")
    c = _search(3)                                       # a repr says nothing about the seed
    assert _seeds(c) == seeds and c.best_fitness == a.best_fitness
    monkeypatch.undo()
    d = _search(4)                                       # another rng, other seeds
    assert set(_seeds(d).values()).isdisjoint(seeds.values())


def test_search_seeds_do_not_depend_on_the_grouping():
    a, b = _search(5), _search(5, max_group=1)
    assert _seeds(a) == _seeds(b)
    for c, r in a.records.items():
        assert b.records[c]["fitness"] == pytest.approx(r["fitness"], rel=1e-7)


def test_config_seed_is_gone():
    assert not hasattr(S, "config_seed") and "config_seed" not in N.__all__


# --------------------------------------------------------------------------- read-only constants
#: Public module-level values allowed to stay mutable: "module.NAME" -> why. None is needed today
#: (caches and state are private, e.g. calibration.core._GENERIC, parallel._threads_state).
MUTABLE_ALLOWED: dict = {}


def _mutable(value, depth=0) -> str | None:
    """What is mutable about ``value`` (a module-level constant), or None."""
    if isinstance(value, (dict, list, set, bytearray)):
        return type(value).__name__
    if isinstance(value, np.ndarray):
        if value.flags.writeable:
            return "writable ndarray"
        return _mutable(list(value.ravel()), depth) if value.dtype == object else None
    if depth < 4 and isinstance(value, (tuple, frozenset, types.MappingProxyType)):
        items = value.values() if isinstance(value, types.MappingProxyType) else value
        for v in items:
            inner = _mutable(v, depth + 1)
            if inner:
                return f"{type(value).__name__} holding a {inner}"
    return None


def mutable_constants(module) -> list:
    """``module.NAME: what`` for every public module-level name bound to a mutable value."""
    return [f"{module.__name__}.{k}: {why}" for k, v in sorted(vars(module).items())
            if not k.startswith("_") and (why := _mutable(v))]


def _modules():
    names = ["robocal"] + [m.name for m in pkgutil.walk_packages(robocal.__path__, "robocal.")]
    out = []
    for name in names:
        try:
            out.append(importlib.import_module(name))
        except ModuleNotFoundError as e:    # an optional dependency (ipywidgets) not installed
            if (e.name or "robocal").startswith("robocal"):
                raise
    return out


def test_the_walk_finds_a_mutable_constant():
    fake = types.ModuleType("fake")
    fake.A, fake.B, fake.C = [1], np.zeros(2), types.MappingProxyType({"k": [1]})
    fake.D, fake.E, fake._private = (1, (2, {3})), np.zeros(2), []
    fake.E.setflags(write=False)
    assert mutable_constants(fake) == ["fake.A: list", "fake.B: writable ndarray",
                                       "fake.C: mappingproxy holding a list",
                                       "fake.D: tuple holding a tuple holding a set"]


def test_no_public_module_level_constant_is_mutable():
    modules = _modules()
    assert len(modules) > 40 and robocal.ga.algorithm in modules
    found = [m for module in modules for m in mutable_constants(module)]
    assert [m for m in found if m.split(":")[0] not in MUTABLE_ALLOWED] == []
    assert set(MUTABLE_ALLOWED) <= {m.split(":")[0] for m in found}   # no stale exception


def test_constants_refuse_writes():
    from robocal.kinematics.ur import UR10_DH
    with pytest.raises(TypeError):
        robocal.ga.PAPER_GA_DEFAULTS["population"] = 3
    with pytest.raises(TypeError):
        N.mlp.ACTIVATIONS["swish"] = torch.nn.SiLU
    with pytest.raises(ValueError, match="read-only"):
        UR10_DH[0, 1] = 0.0
    assert robocal.ga.PAPER_GA_DEFAULTS["population"] == 30 and UR10_DH[0, 1] == 127.3
