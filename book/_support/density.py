"""Error against data density: many networks, volumes and training-set sizes (the paper's Fig. 7).

:func:`density_study` trains every network configuration on the first ``n``
poses of every volume's training set, for every ``n`` of ``sizes``, and
scores it on that volume's test poses. Every training is one task of
:func:`robocal.parallel.run_tasks` with its own seed, drawn up front from
``rng``, so the study gives the same numbers in one process, on a process
pool or on a Dask cluster (``executor=``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from robocal.calibration.results import position_errors
from robocal.nn import mlp as N
from robocal.parallel import run_tasks, task_seeds

__all__ = ["DensityStudy", "density_study", "retrain"]


@dataclass(frozen=True, eq=False)
class DensityStudy:
    """Outcome of :func:`density_study`; arrays of shape (configs, volumes, sizes).

    Attributes
    ----------
    test_mse : float array
        Per-axis MSE (mm^2, mean over poses and x, y, z) of the network's
        prediction of the measured positions on the volume's test poses.
    train_mse, holdout_mse : float array
        Per-axis MSE (mm^2) at the kept epoch on the rows the network was
        fitted to and on the held-out training rows of its stopping rule.
    epochs, best_epoch : int array
        Epochs run; the epoch whose weights were kept (0-based).
    stop_reason : object array of str
        Why training stopped (:data:`robocal.nn.mlp.STOP_REASONS`).
    seeds : int array
        The training seed of each network (``train_network(..., rng=seed)``).
    histories : object array of TrainingHistory
        The per-epoch record of every training.
    sizes : tuple of int
        Training poses (the first ``n`` of each volume's training set).
    configs : tuple of NetworkConfig
    seconds : float
        Wall time of the study.
    """

    test_mse: np.ndarray
    train_mse: np.ndarray
    holdout_mse: np.ndarray
    epochs: np.ndarray
    best_epoch: np.ndarray
    stop_reason: np.ndarray
    seeds: np.ndarray
    histories: np.ndarray = field(repr=False)
    sizes: tuple = ()
    configs: tuple = field(default=(), repr=False)
    seconds: float = 0.0

    @property
    def shape(self) -> tuple:
        """(configs, volumes, sizes)."""
        return self.test_mse.shape


def _train_and_score(x, y, x_test, y_test, config, seed, num_threads):
    """One task of the study: train on (x, y), score on the test poses (module level: picklable)."""
    net = N.train_network(x, y, config, rng=seed, num_threads=num_threads)
    h = net.history
    return {"test_mse": position_errors(net.predict(x_test), y_test)["mse_axis"],
            "train_mse": float(h.train_mse_axis_mm2[h.best_epoch]),
            "holdout_mse": float(h.holdout_mse_axis_mm2[h.best_epoch]),
            "epochs": int(h.epochs), "best_epoch": int(h.best_epoch),
            "stop_reason": h.stop_reason, "history": h}


def density_study(train_sets, test_sets, configs, sizes, rng=None, *, executor=None,
                  num_threads: int | None = 1, callback=None) -> DensityStudy:
    """Train every configuration on every volume and training-set size; test on each volume.

    The network maps the nominal flange position ``P_i`` to the measured one
    ``P_m`` (the paper's Fig. 7 setting), trained by
    :func:`robocal.train_network` with the configuration's own stopping
    rule (a holdout carved from the training poses; the test poses decide
    nothing).

    Parameters
    ----------
    train_sets, test_sets : sequence of Dataset
        One training and one test set per volume (:func:`robocal.data.make_train_test`).
    configs : sequence of NetworkConfig
        The networks (e.g. random architectures and a reference network).
    sizes : sequence of int
        Training poses: network ``a`` in volume ``v`` at size ``n`` trains on
        ``train_sets[v].subset(range(n))``; every size at most the smallest
        training set.
    rng : seed or numpy Generator
        Seeds the trainings: ``seeds = task_seeds(rng, (configs, volumes,
        sizes))`` (:func:`robocal.parallel.task_seeds`), one per network.
    executor : concurrent.futures.Executor, dask.distributed.Client or None
        Where the trainings run (one task each, see
        :func:`robocal.parallel.run_tasks`); ``None``: here. Same numbers for
        every executor.
    num_threads : int or None
        Torch threads per training.
    callback : callable, optional
        ``callback(index, record)`` after every training, in task order
        (progress bars); ``index`` runs over configs, then volumes, then sizes.

    Returns
    -------
    DensityStudy

    Raises
    ------
    ValueError
        Empty or mismatched inputs, or a size outside ``[2, len(train_sets[v])]``
        (the message names the volume).
    robocal.parallel.TaskError
        A training failed (the message names its configuration, volume and size).

    Examples
    --------
    >>> import robocal
    >>> robot = robocal.kr6r900()
    >>> true = robot.with_errors(robocal.random_errors(robot, rng=0))
    >>> tr, te = robocal.data.make_train_test(robot, true, 40, 20, rng=1)
    >>> config = robocal.nn.mlp.LBFGS_CONFIG.replace(hidden=(4,), epochs=5)
    >>> study = density_study([tr], [te], [config], [20, 40], rng=2)
    >>> study.shape, bool((study.test_mse > 0).all())
    ((1, 1, 2), True)
    """
    t0 = time.perf_counter()
    train_sets, test_sets, configs, sizes, shape = _checked(train_sets, test_sets, configs, sizes)
    seeds = task_seeds(rng, shape)
    tasks, names = [], []
    for a, config in enumerate(configs):
        for i in range(len(train_sets)):
            for j, n in enumerate(sizes):
                tasks.append(_task(train_sets, test_sets, configs, sizes, seeds, (a, i, j), num_threads))
                names.append(f"configs[{a}] ({config.hidden}, {config.activation}), volume {i}, "
                             f"{n} training poses")
    records = run_tasks(_train_and_score, tasks, executor, names=names, num_threads=num_threads,
                        callback=callback)

    def gather(key, dtype):
        out = np.empty(len(records), dtype=dtype)
        out[:] = [r[key] for r in records]
        return out.reshape(shape)

    return DensityStudy(gather("test_mse", float), gather("train_mse", float),
                        gather("holdout_mse", float), gather("epochs", int),
                        gather("best_epoch", int), gather("stop_reason", object), seeds,
                        gather("history", object), sizes, tuple(configs),
                        time.perf_counter() - t0)


def _checked(train_sets, test_sets, configs, sizes):
    """The inputs of :func:`density_study` as lists and a tuple of sizes, checked; and the shape."""
    train_sets, test_sets, configs = list(train_sets), list(test_sets), list(configs)
    if not train_sets or len(test_sets) != len(train_sets):
        raise ValueError(f"train_sets, test_sets: expected one of each per volume (at least one), "
                         f"got {len(train_sets)} and {len(test_sets)}")
    if not configs:
        raise ValueError("configs: expected at least one NetworkConfig")
    for a, c in enumerate(configs):
        if not isinstance(c, N.NetworkConfig):
            raise ValueError(f"configs: item {a} is a {type(c).__name__}, expected a NetworkConfig")
    try:
        sizes = tuple(int(n) for n in sizes)
    except (TypeError, ValueError):
        raise ValueError(f"sizes: expected integers (training poses), got {sizes!r}") from None
    if not sizes:
        raise ValueError("sizes: expected at least one training-set size")
    for i, (tr, te) in enumerate(zip(train_sets, test_sets)):
        if len(te) < 1:
            raise ValueError(f"test_sets: volume {i} has no test poses")
        bad = [n for n in sizes if not 2 <= n <= len(tr)]
        if bad:
            raise ValueError(f"sizes: {bad} outside [2, {len(tr)}], the training poses of volume {i}")
    return train_sets, test_sets, configs, sizes, (len(configs), len(train_sets), len(sizes))


def _task(train_sets, test_sets, configs, sizes, seeds, index, num_threads) -> tuple:
    """Arguments of :func:`_train_and_score` for the network at ``index = (config, volume, size)``."""
    a, i, j = index
    tr, te = train_sets[i].subset(np.arange(sizes[j])), test_sets[i]
    return (tr.ideal_position, tr.measured_position, te.ideal_position, te.measured_position,
            configs[a], int(seeds[a, i, j]), num_threads)


def retrain(train_sets, test_sets, configs, sizes, index, rng=None, *,
            num_threads: int | None = 1) -> dict:
    """One network of :func:`density_study` trained again, alone, exactly as the study trains it.

    ``index`` is ``(config, volume, size)``, indices into the study's arrays;
    the other arguments are those of the study. Returns that training's record:
    ``test_mse``, ``train_mse``, ``holdout_mse`` (mm^2), ``epochs``,
    ``best_epoch``, ``stop_reason`` and ``history``. With the same arguments its
    numbers equal the study's at ``index`` (a check of a published study that
    needs one training, not all of them).

    Examples
    --------
    >>> import robocal
    >>> robot = robocal.kr6r900()
    >>> true = robot.with_errors(robocal.random_errors(robot, rng=0))
    >>> tr, te = robocal.data.make_train_test(robot, true, 40, 20, rng=1)
    >>> config = robocal.nn.mlp.LBFGS_CONFIG.replace(hidden=(4,), epochs=5)
    >>> study = density_study([tr], [te], [config], [20, 40], rng=2)
    >>> one = retrain([tr], [te], [config], [20, 40], (0, 0, 1), rng=2)
    >>> bool(one["test_mse"] == study.test_mse[0, 0, 1])
    True
    """
    train_sets, test_sets, configs, sizes, shape = _checked(train_sets, test_sets, configs, sizes)
    try:
        index = tuple(int(k) for k in index)
    except (TypeError, ValueError):
        raise ValueError(f"index: expected (config, volume, size) indices, got {index!r}") from None
    if len(index) != 3 or not all(0 <= k < m for k, m in zip(index, shape)):
        raise ValueError(f"index: expected (config, volume, size) within the study's shape {shape}, "
                         f"got {index}")
    return _train_and_score(*_task(train_sets, test_sets, configs, sizes, task_seeds(rng, shape),
                                   index, num_threads))
