"""A genetic algorithm that tunes the network's hyperparameters (the paper's Fig. 6).

The genome is mixed -- integers (hidden layers, neurons per layer, the epochs
cap), categories (activation, optimizer, loss, batch size, normalisation
range) and a log-scaled real (learning rate). A genome is a point of
``[0, 1]^k`` that :class:`SearchSpace` decodes into a
:class:`robocal.NetworkConfig`:

* a category of ``K`` choices is ``min(floor(u K), K - 1)``;
* an integer in ``[lo, hi]`` is ``round(lo (hi / lo)^u)`` (log-uniform);
* the learning rate is ``lo (hi / lo)^u``, rounded to 3 significant digits.

:meth:`SearchSpace.encode` is the inverse on decoded configurations.

The fitness of a genome is the validation MSE (mm^2, mean squared distance
over the output columns) of its network trained *to convergence* -- the
stopping rule of :func:`robocal.train_network` (a holdout carved from the
training rows, patience, best weights restored; the ``epochs`` gene is the
cap) -- on validation rows the caller carves from the training data, never
a test error. A generation's new networks train in the compiled trainer
(:func:`robocal.nn.train_population`, the networks ``train_network`` gives,
several at a time). ``executor=`` (a ``concurrent.futures`` executor or a
``dask.distributed.Client``) spreads them over processes or a cluster in
tasks of at most ``max_group`` networks (:func:`robocal.parallel.run_tasks`);
a ``map``-like callable (``map=pool.map``) works too. Each configuration
trains with its own seed, drawn from the search's ``rng`` (a stream of seeds
split off it, :func:`robocal.parallel.task_seeds`) when the configuration
first appears, in population order, before any task is sent out; so its
fitness depends neither on the executor nor on the grouping, the same ``rng``
gives the same search and another ``rng`` another one, and configurations
seen before are not trained again.

The search is :func:`robocal.ga.evolve`, the package's one GA loop, in a
configuration that keeps the paper's operator order (Sect. 2 pseudocode:
selection, mutation, recombination) and does not collapse onto copies of its
best individual, which a mutation tied to the population's spread does on a
genome of categories:

* **categorical genes mutate by random reset** (a new uniformly drawn choice
  with probability ``p_reset``), numeric genes by a Gaussian of fixed width
  ``sigma`` (in gene units) -- neither shrinks as the population agrees;
* **niching by uniqueness**: a child that decodes to a configuration already in
  the population or among its siblings is mutated again (up to ``retries``
  times), so a generation holds distinct networks;
* **restarts**: when the population holds fewer than ``min_genotypes``
  distinct categorical genotypes (layers, activation, optimizer, loss, batch
  size, range), all children are drawn anew.

Per generation the history records the diversity: distinct categorical
genotypes, distinct configurations and the mean spread (standard deviation)
of the genes.
"""
from __future__ import annotations

import logging
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_float, check_int, check_rng
from ..ga.algorithm import evolve
from ..parallel import _check_executor, run_tasks, task_seeds
from . import mlp as N
from .population import train_population

log = logging.getLogger(__name__)

PENALTY = 1e12  # fitness (mm^2) of a network whose validation error is NaN/inf


def _log_int(u: float, lo: int, hi: int) -> int:
    return int(min(hi, max(lo, round(lo * (hi / lo) ** u))))


def _log_int_gene(v: int, lo: int, hi: int) -> float:
    return 0.0 if hi == lo else math.log(v / lo) / math.log(hi / lo)


def _category(u: float, k: int) -> int:
    return min(int(u * k), k - 1)


@dataclass(frozen=True)
class SearchSpace:
    """The hyperparameters the GA tunes and their ranges.

    Attributes
    ----------
    layers, neurons, epochs : (int, int)
        Inclusive ranges of hidden layers, neurons per hidden layer and epochs
        (neurons and epochs log-uniform).
    activations, optimizers, losses : tuple of str
        Names from :data:`robocal.nn.mlp.ACTIVATIONS`, ``OPTIMIZERS``, ``LOSSES``.
    batch_sizes : tuple of int
    norm_ranges : tuple of (float, float)
        Min-max normalisation targets.
    learning_rate : (float, float)
        Range of the initial learning rate (log-uniform).
    base : NetworkConfig
        Everything not searched (output activation, decay and its floor, the
        stopping rule's holdout, patience and min_delta, dtype).

    Examples
    --------
    >>> space = SearchSpace(layers=(1, 2))
    >>> space.n_genes
    10
    >>> space.decode(space.encode(N.NetworkConfig(hidden=(8,), epochs=500))).hidden
    (8,)
    """

    layers: tuple = (1, 3)
    neurons: tuple = (4, 64)
    activations: tuple = ("tanh", "relu", "sigmoid", "elu", "softplus")
    optimizers: tuple = ("adam", "adamw", "rmsprop", "sgd")
    losses: tuple = ("mae", "mse", "huber")
    batch_sizes: tuple = (16, 32, 64, 128)
    norm_ranges: tuple = ((-1.0, 1.0), (0.0, 1.0), (-0.5, 0.5))
    epochs: tuple = (100, 1000)
    learning_rate: tuple = (1e-4, 3e-2)
    base: N.NetworkConfig = N.NetworkConfig()

    def __post_init__(self):
        for name, valid in (("activations", N.ACTIVATIONS), ("optimizers", N.OPTIMIZERS),
                            ("losses", N.LOSSES)):
            values = tuple(getattr(self, name))
            if not values:
                raise ValueError(f"{name}: expected at least one choice")
            for v in values:
                if v not in valid:
                    raise ValueError(f"{name}: unknown value {v!r}; valid choices are {sorted(valid)}")
            object.__setattr__(self, name, values)
        if "lbfgs" in self.optimizers:
            raise ValueError("optimizers: 'lbfgs' (full-batch, line search) is not batched; "
                             "the search trains mini-batch optimizers only")
        for name in ("layers", "neurons", "epochs"):
            lo, hi = (int(v) for v in getattr(self, name))
            if not 1 <= lo <= hi:
                raise ValueError(f"{name}: expected integers 1 <= low <= high, got {getattr(self, name)!r}")
            object.__setattr__(self, name, (lo, hi))
        sizes = tuple(int(b) for b in self.batch_sizes)
        if not sizes or min(sizes) < 1:
            raise ValueError(f"batch_sizes: expected integers >= 1, got {self.batch_sizes!r}")
        object.__setattr__(self, "batch_sizes", sizes)
        ranges = tuple((float(a), float(b)) for a, b in self.norm_ranges)
        if not ranges or any(not a < b for a, b in ranges):
            raise ValueError(f"norm_ranges: expected (low, high) pairs with low < high, got {self.norm_ranges!r}")
        object.__setattr__(self, "norm_ranges", ranges)
        lo, hi = (float(v) for v in self.learning_rate)
        if not (np.isfinite([lo, hi]).all() and 0 < lo <= hi):
            raise ValueError(f"learning_rate: expected 0 < low <= high, got {self.learning_rate!r}")
        object.__setattr__(self, "learning_rate", (lo, hi))

    @property
    def gene_names(self) -> tuple:
        """Names of the genes, in order."""
        return (("layers",) + tuple(f"neurons{i + 1}" for i in range(self.layers[1]))
                + ("activation", "optimizer", "loss", "batch_size", "norm_range", "epochs",
                   "learning_rate"))

    @property
    def n_genes(self) -> int:
        return len(self.gene_names)

    @property
    def categorical(self) -> np.ndarray:
        """Indices of the categorical genes (layers, activation, optimizer, loss,
        batch size, normalisation range)."""
        k = 1 + self.layers[1]
        return np.array([0, k, k + 1, k + 2, k + 3, k + 4])

    def genotype(self, config: N.NetworkConfig) -> tuple:
        """The categorical genotype of a configuration: (layers, activation,
        optimizer, loss, batch size, normalisation range)."""
        return (len(config.hidden), config.activation, config.optimizer, config.loss,
                config.batch_size, config.norm_range)

    def decode(self, genes) -> N.NetworkConfig:
        """Genome (n_genes,) in [0, 1] -> NetworkConfig."""
        u = np.asarray(genes, dtype=float)
        if u.shape != (self.n_genes,) or not np.isfinite(u).all():
            raise ValueError(f"genes: expected {self.n_genes} finite values in [0, 1], got shape {u.shape}")
        u = np.clip(u, 0.0, 1.0)
        n_layers = self.layers[0] + _category(u[0], self.layers[1] - self.layers[0] + 1)
        hidden = tuple(_log_int(u[1 + i], *self.neurons) for i in range(n_layers))
        a, o, loss_u, b, r, e, lr = u[1 + self.layers[1]:]
        rate = self.learning_rate[0] * (self.learning_rate[1] / self.learning_rate[0]) ** lr
        return self.base.replace(
            hidden=hidden, activation=self.activations[_category(a, len(self.activations))],
            optimizer=self.optimizers[_category(o, len(self.optimizers))],
            loss=self.losses[_category(loss_u, len(self.losses))],
            batch_size=self.batch_sizes[_category(b, len(self.batch_sizes))],
            norm_range=self.norm_ranges[_category(r, len(self.norm_ranges))],
            epochs=_log_int(e, *self.epochs), learning_rate=float(f"{rate:.3g}"))

    def decode_population(self, population) -> list:
        """(pop, n_genes) -> list of NetworkConfig."""
        pop = np.atleast_2d(np.asarray(population, dtype=float))
        return [self.decode(g) for g in pop]

    def encode(self, config: N.NetworkConfig) -> np.ndarray:
        """NetworkConfig inside the space -> genome (n_genes,); ``decode`` inverts it.

        Unused neuron genes (layers beyond the config's) are 0.5.
        """
        def cat(name, value, choices):
            if value not in choices:
                raise ValueError(f"config: {name} {value!r} is not in the search space {choices}")
            return (choices.index(value) + 0.5) / len(choices)

        def rng_int(name, v, lo, hi):
            if not lo <= v <= hi:
                raise ValueError(f"config: {name} {v} is outside the search space [{lo}, {hi}]")
            return _log_int_gene(v, lo, hi)

        n = len(config.hidden)
        layers = cat("number of layers", n, tuple(range(self.layers[0], self.layers[1] + 1)))
        neurons = [rng_int("neurons", h, *self.neurons) for h in config.hidden]
        neurons += [0.5] * (self.layers[1] - n)
        lo, hi = self.learning_rate
        if not lo <= config.learning_rate <= hi:
            raise ValueError(f"config: learning_rate {config.learning_rate} is outside [{lo}, {hi}]")
        lr = 0.0 if hi == lo else math.log(config.learning_rate / lo) / math.log(hi / lo)
        return np.array([layers, *neurons, cat("activation", config.activation, self.activations),
                         cat("optimizer", config.optimizer, self.optimizers),
                         cat("loss", config.loss, self.losses),
                         cat("batch_size", config.batch_size, self.batch_sizes),
                         cat("norm_range", config.norm_range, self.norm_ranges),
                         rng_int("epochs", config.epochs, *self.epochs), lr])

    def random_config(self, rng=None) -> N.NetworkConfig:
        """A configuration drawn uniformly in genome space (as the paper's random architecture)."""
        return self.decode(np.random.default_rng(rng).random(self.n_genes))


# --------------------------------------------------------------------------- fitness
def train_fitness(task) -> list:
    """Train configurations to convergence and score them.

    ``task`` = ``(x, y, x_val, y_val, configs, seeds, num_threads)``. Returns
    one dict per configuration: ``fitness`` (validation MSE, mean squared
    distance, mm^2; :data:`PENALTY` when not finite), ``train_mse`` (the fitted
    rows, same unit), ``epochs`` run, ``best_epoch``, ``stop_reason`` and the
    training ``seed``. A module-level function, so a process pool can run it.
    """
    x, y, x_val, y_val, configs, seeds, threads = task
    nets = train_population(x, y, list(configs), rng=list(seeds), num_threads=threads,
                            history=False)
    out = []
    for net, seed in zip(nets, seeds):
        h = net.history
        e = float(np.mean(np.sum((net.predict(x_val) - y_val) ** 2, axis=-1)))
        best = h.best_epoch if 0 <= h.best_epoch < h.epochs else h.epochs - 1
        train = float(h.train_mse_axis_mm2[best]) * y.shape[1]
        out.append({"fitness": e if np.isfinite(e) else PENALTY,
                    "train_mse": train if np.isfinite(train) else PENALTY,
                    "epochs": h.epochs, "best_epoch": int(h.best_epoch),
                    "stop_reason": h.stop_reason, "seed": int(seed)})
    return out


def split_validation(x, y, val_fraction: float = 0.2, rng=None):
    """Random split of (x, y) into training and validation parts.

    Returns ``(x_train, y_train, x_val, y_val)``; needs at least 2 training and
    1 validation sample, else ``ValueError`` naming ``val_fraction`` or ``x``.
    """
    x, y = N.check_matrix("x", x), N.check_matrix("y", y)
    if len(y) != len(x):
        raise ValueError(f"y: expected {len(x)} rows like x, got {len(y)}")
    if not 0 < val_fraction < 1:
        raise ValueError(f"val_fraction: expected a fraction in (0, 1), got {val_fraction}")
    n_val = int(round(val_fraction * len(x)))
    if n_val < 1 or len(x) - n_val < 2:
        raise ValueError(f"x: {len(x)} samples are too few for val_fraction={val_fraction}; "
                         "need at least 2 training and 1 validation sample")
    perm = np.random.default_rng(rng).permutation(len(x))
    tr, va = perm[n_val:], perm[:n_val]
    return x[tr], y[tr], x[va], y[va]


class _Fitness:
    """Decode, train the new configurations as tasks, cache: a population's fitness at once."""

    def __init__(self, space, data, seeds, map_fn, executor, threads, max_group):
        self.space, self.data, self.seeds, self.map = space, data, seeds, map_fn
        self.executor, self.threads, self.max_group = executor, threads, max_group
        self.cache: dict = {}
        self.seed: dict = {}      # NetworkConfig -> its training seed
        self.new: list = []       # networks trained per call

    def __call__(self, genes) -> np.ndarray:
        configs = self.space.decode_population(genes)
        todo = list(dict.fromkeys(c for c in configs if c not in self.cache))  # first seen first
        # one seed per new configuration, drawn here (in this process, in population order)
        # from the search's seed stream: independent of executors and grouping
        self.seed.update(zip(todo, (int(s) for s in task_seeds(self.seeds, len(todo)))))
        step = max(1, len(todo)) if self.max_group is None else self.max_group
        groups = [tuple(todo[i:i + step]) for i in range(0, len(todo), step)]
        tasks = [(*self.data, g, tuple(self.seed[c] for c in g), self.threads) for g in groups]
        if self.map is not None:
            results = self.map(train_fitness, tasks)
        else:
            names = [f"generation {len(self.new)}, group {k + 1} of {len(groups)} ({len(g)} networks, "
                     f"batch sizes {sorted({c.batch_size for c in g})}, first {g[0]!r})"
                     for k, g in enumerate(groups)]
            results = run_tasks(train_fitness, [(t,) for t in tasks], self.executor, names=names,
                                num_threads=1)
        for group, records in zip(groups, results):
            self.cache.update(zip(group, records))
        self.new.append(len(todo))
        return np.array([self.cache[c]["fitness"] for c in configs])


# --------------------------------------------------------------------------- the search
@dataclass(frozen=True, eq=False)
class SearchResult:
    """Outcome of :func:`search_networks`.

    Attributes
    ----------
    best : NetworkConfig
        Lowest validation error found.
    best_fitness : float
        Its validation MSE, mm^2 (mean squared distance).
    best_seed : int
        Its training seed: ``train_network(x_train, y_train, best, rng=best_seed)``
        reproduces the network the search scored.
    history : dict of (generations + 1,) arrays
        "best" and "median" validation MSE of the population (mm^2), "new"
        (networks trained in that generation), "seconds" since the start, and
        the diversity: "genotypes" (distinct categorical genotypes, see
        :meth:`SearchSpace.genotype`), "distinct" (distinct configurations),
        "spread" (mean over genes of the population's standard deviation, gene
        units), "restart" (1 where the population was re-drawn),
        "converged" (fraction of the population whose training stopped on
        the holdout plateau).
    evaluated : tuple of (NetworkConfig, float)
        Every distinct configuration scored, best first.
    records : dict
        NetworkConfig -> its training record (fitness, train_mse, epochs,
        best_epoch, stop_reason, seed; see :func:`train_fitness`).
    population : (population, n_genes) array
        The last generation's genomes (in [0, 1]).
    seconds : float
    """

    best: N.NetworkConfig
    best_fitness: float
    best_seed: int
    history: dict = field(repr=False)
    evaluated: tuple = field(repr=False)
    records: dict = field(repr=False)
    population: np.ndarray = field(repr=False)
    seconds: float = 0.0

    @property
    def generations(self) -> int:
        return len(self.history["best"]) - 1


def _search_data(x, y, x_val, y_val, val_fraction, rng):
    if x_val is None and y_val is None:
        return split_validation(x, y, val_fraction, rng)
    if x_val is None or y_val is None:
        raise ValueError("x_val, y_val: give both or neither")
    x, y = N.check_matrix("x", x), N.check_matrix("y", y)
    if len(y) != len(x) or len(x) < 2:
        raise ValueError(f"x: expected at least 2 samples with as many rows in y, got {len(x)}, {len(y)}")
    x_val = N.check_matrix("x_val", x_val, x.shape[1])
    y_val = N.check_matrix("y_val", y_val, y.shape[1])
    if len(y_val) != len(x_val) or len(x_val) < 1:
        raise ValueError(f"y_val: expected {len(x_val)} rows like x_val (at least 1), got {len(y_val)}")
    return x, y, x_val, y_val


def _diversity(space, pop, configs) -> tuple[int, int, float]:
    return (len({space.genotype(c) for c in configs}), len(set(configs)),
            float(np.mean(pop.std(axis=0))))


def search_networks(x, y, x_val=None, y_val=None, space: SearchSpace = SearchSpace(), rng=None, *,
                    population: int = 16, generations: int = 8, executor=None, map=None,
                    max_group: int | None = None, initial=(),
                    val_fraction: float = 0.2, num_threads: int | None = None, elite: int = 2,
                    tournsize: int = 3, p_reset: float = 0.15, sigma: float = 0.1,
                    retries: int = 5, min_genotypes: int | None = None,
                    max_seconds: float | None = None, callback=None) -> SearchResult:
    """GA search of network hyperparameters minimising the validation MSE.

    :func:`robocal.ga.evolve` with, per generation: tournament **selection** of
    parents, **mutation** (random reset of categorical genes, fixed Gaussian on
    the numeric ones), uniform **recombination**, duplicate children mutated
    again, a restart when the genotypes run out, then the ``elite`` best of
    the old population join the children. Every network trains to
    convergence (the stopping rule of ``space.base``; the epochs gene caps it).

    Parameters
    ----------
    x, y : array_like, (n, d_in) and (n, d_out)
        Training data in data units (mm).
    x_val, y_val : array_like, optional
        Validation data scoring the genomes; without them ``val_fraction`` of
        (x, y) is split off (seeded by ``rng``). Never pass the test set.
    space : SearchSpace
    rng : seed or numpy Generator
        Seeds the GA, the split and every training: each new configuration
        gets the next seed of a stream drawn from ``rng``
        (:func:`robocal.parallel.task_seeds`; ``records[c]["seed"]``).
    population, generations : int
        GA sizes (the paper: 30 individuals, 500 generations).
    executor : concurrent.futures.Executor, dask.distributed.Client or None
        Where a generation's new networks train (tasks of ``max_group``, see
        :func:`robocal.parallel.run_tasks`); ``None``: in this process. For a
        process pool use ``ProcessPoolExecutor(mp_context=multiprocessing.get_context("spawn"))``
        (spawn, not fork: a forked child of a process that has run torch can
        hang); a Dask cluster: ``Client(LocalCluster(n_workers=2,
        threads_per_worker=1))`` or ``Client("tcp://host:8786")``. The result
        is the same for every executor (each network's seed is drawn from
        ``rng`` before the tasks go out, results are collected in task order). A failing
        group raises :class:`robocal.parallel.TaskError` naming the generation
        and the group.
    map : callable, optional
        Instead of ``executor``: a ``map(function, tasks)``-like callable
        (e.g. ``pool.map``); not both.
    max_group : int, optional
        At most this many networks per task (default: one task per
        generation). Smaller groups give an executor more tasks to spread;
        the results depend neither on it nor on the executor.
    initial : sequence of NetworkConfig
        Configurations placed in the first population.
    num_threads : int or None
        Networks a task trains side by side (threads of
        :func:`robocal.nn.train_population`); ``None``: one per CPU.
    elite, tournsize : int
        Individuals kept unchanged; tournament size of the selection.
    p_reset, sigma : float
        Per-gene probability of re-drawing a categorical gene; width of the
        Gaussian mutation of the numeric genes (gene units, [0, 1]).
    retries : int
        Extra mutations of a child that duplicates another configuration.
    min_genotypes : int, optional
        Restart (draw all children anew) when fewer distinct categorical
        genotypes remain; default ``max(2, population // 4)``.
    max_seconds : float, optional
        Stop after the generation that passes this wall time.
    callback : callable, optional
        ``callback(generation, history)`` after every generation (progress bars).

    Returns
    -------
    SearchResult

    Examples
    --------
    >>> x = np.linspace(0, 100, 40)[:, None]
    >>> space = SearchSpace(layers=(1, 1), epochs=(2, 4))
    >>> res = search_networks(x, x ** 0.5, space=space, rng=0, population=4, generations=1, elite=1)
    >>> len(res.history["median"]), res.best_fitness >= 0
    (2, True)
    """
    t0 = time.perf_counter()
    rng = check_rng(rng)
    population, generations, elite, retries = (check_int(v, k, minimum=0) for k, v in (
        ("population", population), ("generations", generations), ("elite", elite),
        ("retries", retries)))
    p_reset, sigma = check_float(p_reset, "p_reset"), check_float(sigma, "sigma")
    max_seconds = check_float(max_seconds, "max_seconds", 0, strict=True, allow_none=True)
    data = _search_data(x, y, x_val, y_val, check_float(val_fraction, "val_fraction"), rng)
    if population < max(2, elite + 2):
        raise ValueError(f"population: expected at least max(2, elite + 2) = {max(2, elite + 2)} "
                         f"individuals (elite {elite}), got {population}")
    if not (0 <= p_reset <= 1 and sigma > 0):
        raise ValueError(f"p_reset, sigma: expected 0 <= p_reset <= 1 and sigma > 0, "
                         f"got {p_reset}, {sigma}")
    min_genotypes = max(2, population // 4) if min_genotypes is None else int(min_genotypes)
    if executor is not None and map is not None:
        raise ValueError("executor, map: give one of them (executor=pool, or map=pool.map), not both")
    if executor is not None:
        _check_executor(executor)
    if max_group is not None and (int(max_group) != max_group or max_group < 1):
        raise ValueError(f"max_group: expected None or an integer >= 1, got {max_group!r}")
    threads = os.cpu_count() or 1 if num_threads is None else check_int(num_threads, "num_threads",
                                                                         minimum=1)
    seeds = np.random.default_rng(int(rng.integers(2**62)))   # the training seeds' own stream
    fitness = _Fitness(space, data, seeds, map, executor, threads,
                       None if max_group is None else int(max_group))
    hist = {k: [] for k in ("best", "median", "new", "seconds", "genotypes", "distinct",
                            "spread", "converged")}

    def record(gen, pop, fit):
        configs = space.decode_population(pop)
        n_geno, n_distinct, spread = _diversity(space, pop, configs)
        conv = np.mean([fitness.cache[c]["stop_reason"] == "plateau" for c in configs])
        for k, v in (("best", fit.min()), ("median", np.median(fit)), ("new", fitness.new[-1]),
                     ("seconds", time.perf_counter() - t0), ("genotypes", n_geno),
                     ("distinct", n_distinct), ("spread", spread), ("converged", conv)):
            hist[k].append(v)
        log.info("generation %d: %d new networks, best %.4g, %d genotypes", gen,
                 fitness.new[-1], fit.min(), n_geno)
        if callback is not None:
            callback(gen, hist)

    k = space.n_genes
    res = evolve(fitness, np.zeros(k), np.ones(k), rng=rng, callback=record,
                 initial=[space.encode(c) for c in initial][:population] or None,
                 population=population, generations=generations, max_seconds=max_seconds,
                 patience=None, elite=elite, tournsize=tournsize, order="mutate_first",
                 crossover="uniform", alpha=0.5, cx_prob=1.0, mutation="reset", adapt="fixed",
                 step=sigma, spread_weight=0.0, categorical=tuple(space.categorical),
                 reset_prob=p_reset, key=space.decode, retries=retries,
                 genotype=lambda g: space.genotype(space.decode(g)), min_genotypes=min_genotypes)
    best = space.decode(res.best)
    seen = sorted(((c, r["fitness"]) for c, r in fitness.cache.items()), key=lambda kv: kv[1])
    history = {k: np.asarray(v) for k, v in hist.items()}
    history["restart"] = res.history["restart"]
    return SearchResult(best, float(fitness.cache[best]["fitness"]), fitness.seed[best], history,
                        tuple(seen), dict(fitness.cache), res.population, time.perf_counter() - t0)
