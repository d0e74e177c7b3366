"""Seeded tasks on executors: one process, threads, a process pool and a 2-worker Dask cluster
give bitwise the same search, sweep and density study; failing tasks are named; bad executors refused."""
import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
import torch
from _support import density

import robocal
from robocal import nn as N
from robocal.nn import search as S
from robocal.parallel import TaskError, run_tasks, sweep, task_seeds

TINY = S.SearchSpace(layers=(1, 2), neurons=(2, 8), epochs=(4, 30), batch_sizes=(8, 16),
                     base=N.NetworkConfig(patience=3))
FIT = N.NetworkConfig(hidden=(6,), epochs=15, batch_size=16, patience=3)


def _data(seed=0, n=48):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, (n, 2))
    y = np.stack([np.sin(3 * x[:, 0]) + x[:, 1], x[:, 0] * x[:, 1]], axis=1) * 10.0
    return x, y


def _search(executor=None, **kw):
    x, y = _data()
    xv, yv = _data(1, 20)
    args = dict(space=TINY, rng=3, population=6, generations=1, elite=1)
    args.update(kw)
    return S.search_networks(x, y, xv, yv, executor=executor, **args)


def fit_predict(n, x, y, rng=None):
    """A sweep task: train on the first n rows with seed rng, predict all rows (module level)."""
    return N.train_network(x[:n], y[:n], FIT, rng=rng).predict(x)


@pytest.fixture(scope="module")
def executors():
    """Thread pool, spawn process pool (2) and a 2-worker Dask LocalCluster, started once."""
    distributed = pytest.importorskip("distributed")
    pools = {"threads": ThreadPoolExecutor(2),
             "processes": ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"))}
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    pools["dask"] = distributed.Client(cluster)
    yield pools
    pools["dask"].close()
    cluster.close()
    pools["threads"].shutdown()
    pools["processes"].shutdown()


KINDS = ["threads", "processes", "dask"]


@pytest.fixture(scope="module")
def reference():
    return {"search": _search(), "grouped": _search(max_group=2),
            "sweep": sweep(fit_predict, [10, 30, 48], args=_data(), rng=4)}


@pytest.mark.parametrize("kind", KINDS)
def test_search_is_bitwise_the_same_on_every_executor(executors, reference, kind):
    ref, par = reference["search"], _search(executors[kind])
    assert par.best == ref.best and par.best_seed == ref.best_seed
    for key in ("best", "median", "new", "distinct"):
        np.testing.assert_array_equal(par.history[key], ref.history[key])
    assert par.evaluated == ref.evaluated          # every configuration, same fitness to the bit
    np.testing.assert_array_equal(par.population, ref.population)


def test_smaller_groups_are_independent_of_the_executor_too(executors, reference):
    assert _search(executors["dask"], max_group=2).evaluated == reference["grouped"].evaluated


def test_smaller_groups_change_numbers_only_at_rounding_level(reference):
    a, b = dict(reference["search"].evaluated), dict(reference["grouped"].evaluated)
    assert set(a) == set(b)
    np.testing.assert_allclose([b[c] for c in a], list(a.values()), rtol=1e-6)


@pytest.mark.parametrize("kind", KINDS)
def test_sweep_is_bitwise_the_same_on_every_executor(executors, reference, kind):
    par = sweep(fit_predict, [10, 30, 48], args=_data(), rng=4, executor=executors[kind])
    for p, r in zip(par, reference["sweep"]):
        np.testing.assert_array_equal(p, r)


def test_sweep_seeds_are_drawn_up_front():
    x, y = _data()
    seeds = task_seeds(4, 3)
    ref = sweep(fit_predict, [10, 30, 48], args=(x, y), rng=4)
    np.testing.assert_array_equal(ref[1], fit_predict(30, x, y, rng=int(seeds[1])))
    assert not np.array_equal(ref[0], sweep(fit_predict, [10], args=(x, y), rng=5)[0])


def _density(executor=None):
    robot = robocal.kr6r900()
    true = robot.with_errors(robocal.random_errors(robot, rng=0))
    sets = [robocal.data.make_train_test(robot, true, 30, 15, rng=s) for s in (1, 2)]
    configs = [robocal.nn.mlp.LBFGS_CONFIG.replace(hidden=(4,), epochs=6, patience=2),
               robocal.nn.mlp.LBFGS_CONFIG.replace(hidden=(3, 3), activation="relu", epochs=6, patience=2)]
    return sets, configs, density.density_study([s[0] for s in sets], [s[1] for s in sets], configs,
                                                [12, 30], rng=9, executor=executor)


def test_density_study_equals_its_trainings_one_by_one():
    sets, configs, study = _density()
    assert study.shape == (2, 2, 2) and study.sizes == (12, 30)
    np.testing.assert_array_equal(study.seeds, task_seeds(9, (2, 2, 2)))
    a, i, j = 1, 1, 0
    tr, te = sets[i][0].subset(np.arange(12)), sets[i][1]
    net = N.train_network(tr.ideal_position, tr.measured_position, configs[a], rng=int(study.seeds[a, i, j]))
    mse = robocal.position_errors(net.predict(te.ideal_position), te.measured_position)["mse_axis"]
    assert study.test_mse[a, i, j] == mse
    h = net.history
    assert study.train_mse[a, i, j] == h.train_mse_axis_mm2[h.best_epoch]
    assert study.epochs[a, i, j] == h.epochs and study.stop_reason[a, i, j] == h.stop_reason
    np.testing.assert_array_equal(study.histories[a, i, j].holdout_mse_axis_mm2, h.holdout_mse_axis_mm2)


def test_density_study_is_bitwise_the_same_on_dask(executors):
    ref, par = _density()[2], _density(executors["dask"])[2]
    for key in ("test_mse", "train_mse", "holdout_mse", "epochs", "best_epoch", "stop_reason"):
        np.testing.assert_array_equal(getattr(par, key), getattr(ref, key))


@pytest.mark.parametrize("kind", [None] + KINDS)
def test_a_failing_task_is_named_and_earlier_results_kept(executors, kind):
    ex = None if kind is None else executors[kind]
    with pytest.raises(TaskError, match=r"minus one \(task 2 of 3\) failed: ValueError: math domain") as info:
        run_tasks(math.sqrt, [(4.0,), (-1.0,), (9.0,)], ex, names=["four", "minus one", "nine"])
    assert isinstance(info.value.__cause__, ValueError)
    assert info.value.index == 1 and info.value.name == "minus one" and info.value.results == [2.0]


def test_a_failing_network_group_names_its_generation():
    x, y = _data()
    with pytest.raises(TaskError, match=r"generation 0, group 1 of \d+ \(\d+ networks, batch size"):
        S.search_networks(x, y, x[:5], y[:5], space=TINY, rng=0,
                          population=4, generations=0, elite=1, executor=_Raising())


class _Raising:
    """An executor whose tasks raise (to test the error naming without a pool)."""

    def submit(self, fn, *args):
        from concurrent.futures import Future
        f = Future()
        f.set_exception(RuntimeError("worker lost"))
        return f


@pytest.mark.parametrize("bad", [map, object(), "tcp://host:8786"])
def test_an_executor_without_submit_is_refused(bad):
    with pytest.raises(TypeError, match=r"executor: expected None or an object with a submit"):
        run_tasks(math.sqrt, [(1.0,)], bad)
    with pytest.raises(TypeError, match="executor"):
        _search(bad)


def test_executor_and_map_together_are_refused():
    with ThreadPoolExecutor(1) as pool:
        with pytest.raises(ValueError, match="executor, map"):
            _search(pool, map=pool.map)


def test_bad_tasks_and_names_are_refused():
    with pytest.raises(ValueError, match="tasks: task 1 is a float"):
        run_tasks(math.sqrt, [(1.0,), 2.0])
    with pytest.raises(ValueError, match="names: expected 2 names"):
        run_tasks(math.sqrt, [(1.0,), (2.0,)], names=["a"])
    with pytest.raises(ValueError, match="max_group"):
        _search(max_group=0)


@pytest.mark.parametrize("kind", [None] + KINDS)
def test_tasks_run_with_one_torch_thread_and_the_caller_keeps_its_own(executors, kind):
    ex = None if kind is None else executors[kind]
    old = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        assert run_tasks(torch.get_num_threads, [()] * 3, ex) == [1, 1, 1]
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(old)


@pytest.mark.parametrize("kind", ["processes", "dask"])
def test_pool_and_cluster_tasks_run_in_other_processes(executors, kind):
    import os
    pids = run_tasks(os.getpid, [()] * 2, executors[kind])
    assert os.getpid() not in pids


def test_a_lambda_on_a_process_pool_gets_the_module_level_hint(executors):
    with pytest.raises(TaskError, match=r"task 0 \(task 1 of 1\) failed: .*define it at module level"):
        run_tasks(lambda v: v, [(1,)], executors["processes"])


def test_an_executor_whose_submit_raises_names_the_task():
    from concurrent.futures import ThreadPoolExecutor

    from robocal.parallel import TaskError, run_tasks
    pool = ThreadPoolExecutor(1)
    pool.shutdown()
    with pytest.raises(TaskError, match=r"^executor: submitting task 0 \(of 2\) raised "
                                        r"RuntimeError") as info:
        run_tasks(abs, [(-1,), (-2,)], executor=pool)
    assert info.value.index == 0 and isinstance(info.value.__cause__, RuntimeError)
