"""Peer packages and the optimiser race on the paper's Table 1 data (appendix).

The peers (``pip install -r requirements-bench.txt``) are optional and
imported lazily: :func:`peer_available` says whether one is installed,
:func:`require_peer` imports it or raises ``ImportError`` with the pip hint.

The race times robocal's GA, scipy's differential evolution, CMA-ES (the
``cma`` package) and DEAP's ``eaSimple`` to the paper's Table 1 accuracy on
the same data, the same objective (training distance MSE, mm^2) and the same
genes (the identifiable coordinates of
:func:`robocal.calibration.problem.make_encoding`, same bounds).  Every
method records, per generation or iteration, the wall time, the best
training MSE so far and the validation MSE of that best individual.  A run
is capped by wall time (``max_seconds``, the race's budget) or by a number
of generations (``max_generations``, which, unlike time, gives the same
history on any machine under any load: the tests use it).
Units: millimetres and radians, MSE in mm^2 (distance, i.e. 3x per axis).
"""
from __future__ import annotations

import importlib
import importlib.util
import logging
import random
import time
from dataclasses import dataclass

import numpy as np

from robocal import paper
from robocal.calibration.core import make_problem
from robocal.calibration.problem import (
    Fit,
    Problem,
    _decoded_names,
    _objective,
    _val_mse,
    make_encoding,
    run_de,
)
from robocal.data.simulation import make_dataset, random_errors
from robocal.kinematics.serial import kr6r900

log = logging.getLogger(__name__)

PEERS = ("roboticstoolbox", "pytorch_kinematics", "deap", "cma")
PIP_HINT = "pip install -r requirements-bench.txt"
#: the paper's Table 1 after-calibration MSE, per axis, mm^2, by training poses
PAPER_TABLE1 = paper.TABLE1_AFTER
RACE_METHODS = ("ga", "de", "cma", "deap")
_RACE_PEER = {"cma": "cma", "deap": "deap"}


def peer_available(name: str) -> bool:
    """True if the peer package ``name`` (an import name of :data:`PEERS`) is installed.

    >>> peer_available("numpy")
    True
    """
    return importlib.util.find_spec(name) is not None


def require_peer(name: str):
    """Import and return the peer module ``name``, or ``ImportError`` with the pip hint."""
    if not peer_available(name):
        raise ImportError(f"the benchmark peer {name!r} is not installed; {PIP_HINT}")
    return importlib.import_module(name)


def available(names, needs) -> list:
    """``names`` whose peer (``needs[name]``, None for none) is installed; warn for the rest."""
    kept = []
    for name in names:
        peer = needs.get(name)
        if peer is None or peer_available(peer):
            kept.append(name)
        else:
            log.warning("%s left out: peer %r not installed (%s)", name, peer, PIP_HINT)
    return kept


# --------------------------------------------------------------------------- data
def race_target(n_poses: int) -> float:
    """Validation target, mm^2 (distance MSE): 3 x the paper's per-axis Table 1 MSE."""
    if n_poses not in PAPER_TABLE1:
        raise ValueError(f"n_poses: expected one of {sorted(PAPER_TABLE1)}, got {n_poses!r}")
    return 3.0 * PAPER_TABLE1[n_poses]


def race_problem(n_poses: int) -> Problem:
    """The Table 1 problem: KR6 R900, true robot ``random_errors(rng=1)``, ``n_poses``
    training poses (rng=n_poses) with 0.018 mm noise, 1000 noise-free validation poses.

    >>> race_problem(10).q.shape
    (10, 6)
    """
    race_target(n_poses)
    robot = kr6r900()
    true = robot.with_errors(random_errors(robot, rng=1))
    test = make_dataset(robot, true, 1000, rng=3, noise=0.0)
    train = make_dataset(robot, true, n_poses, rng=n_poses, noise=0.018)
    return make_problem(robot, train.q, train.measured_position, test.q, test.measured_position)


# --------------------------------------------------------------------------- peers' optimisers
class _Recorder:
    """Per-iteration history: seconds, best-so-far training MSE, its validation MSE."""

    def __init__(self, problem, enc, val_target, max_seconds, max_generations=None):
        self.problem, self.enc = problem, enc
        self.val_target, self.max_seconds = val_target, max_seconds
        self.max_generations = max_generations
        self.hist = {"train_mse": [], "val_mse": [], "seconds": []}
        self.best_x, self.best_f, self.t0 = None, np.inf, time.perf_counter()
        self.evaluations = 0

    def scored(self, evaluate):
        """``evaluate`` that also keeps the best individual seen (the best so far)."""
        def wrapped(genes):
            f = evaluate(genes)
            self.evaluations += len(f)
            self.offer(genes, f)
            return f
        return wrapped

    def offer(self, genes, fitness):
        """Keep the best of a batch (genes (P, g), fitness (P,))."""
        i = int(np.argmin(fitness))
        if fitness[i] < self.best_f:
            self.best_x, self.best_f = np.array(genes[i], float), float(fitness[i])

    def record(self) -> bool:
        """Append one row; True when a stopping rule (time, generations, validation
        target) fires."""
        val = _val_mse(self.problem, self.enc.decode(self.best_x[None])[0])
        self.hist["train_mse"].append(self.best_f)
        self.hist["val_mse"].append(val)
        self.hist["seconds"].append(time.perf_counter() - self.t0)
        return ((self.val_target is not None and val <= self.val_target)
                or (self.max_seconds is not None and self.hist["seconds"][-1] >= self.max_seconds)
                or (self.max_generations is not None
                    and len(self.hist["seconds"]) >= self.max_generations))

    def stop_reason(self) -> str:
        """Which of :meth:`record`'s rules stopped the run."""
        if self.val_target is not None and self.hist["val_mse"][-1] <= self.val_target:
            return "val_target"
        if self.max_generations is not None and len(self.hist["seconds"]) >= self.max_generations:
            return "max_generations"
        return "max_seconds"

    def fit(self, info) -> Fit:
        names = _decoded_names(self.enc, self.problem.robot)
        return Fit(self.enc.decode(self.best_x[None])[0], self.hist, names,
                   {**info, "encoding": self.enc.name, "evaluations": self.evaluations,
                    "generations": len(self.hist["seconds"])})


class _Stop(Exception):
    pass


def fit_ga_race(problem: Problem, rng=None, *, max_seconds=None, val_target=None,
                max_generations=None, bounds=(0.02, 2.0), encoding="identifiable",
                **options) -> Fit:
    """robocal's GA (:func:`robocal.evolve`, as ``calibrate(method="ga")`` runs it:
    same genes, objective and options) with the race's history and a ``val_target`` stop."""
    from robocal.ga import algorithm as ga
    enc = make_encoding(problem, bounds, encoding)
    rec = _Recorder(problem, enc, val_target, max_seconds, max_generations)

    def monitor(_best):
        if rec.record():
            raise _Stop
        return rec.hist["val_mse"][-1]

    try:
        res = ga.evolve(rec.scored(_objective(problem, enc)), enc.lower, enc.upper, rng=rng,
                        monitor=monitor, max_seconds=max_seconds, **options)
        info = {"stop_reason": res.stop_reason}
    except _Stop:
        info = {"stop_reason": rec.stop_reason()}
    return rec.fit(info)


def fit_de_race(problem: Problem, rng=None, *, max_seconds=None, val_target=None,
                max_generations=None, bounds=(0.02, 2.0), encoding="identifiable",
                maxiter=1000, popsize=15, tol=0.01) -> Fit:
    """scipy's differential evolution with :func:`robocal.calibration.fit_de`'s
    settings (vectorised, deferred updating, no polish), the race's history and a
    ``val_target`` stop."""
    enc = make_encoding(problem, bounds, encoding)
    rec = _Recorder(problem, enc, val_target, max_seconds, max_generations)
    evaluate = rec.scored(_objective(problem, enc))

    def callback(intermediate_result):
        if rec.record():
            raise StopIteration

    sol = run_de(evaluate, enc, rng, callback, maxiter, popsize, tol, polish=False)
    return rec.fit({"message": str(sol.message)})


def fit_cma(problem: Problem, rng=None, *, max_seconds=None, val_target=None,
            max_generations=None, popsize=None, sigma0=0.25, maxiter=100000,
            bounds=(0.02, 2.0), encoding="identifiable") -> Fit:
    """CMA-ES (``cma.CMAEvolutionStrategy``, ask/tell) on the GA's genes and objective.

    Starts at the centre of the bounds (the nominal robot) with a step of
    ``sigma0`` x the bound width per gene; cma's own stopping rules, plus
    ``max_seconds``, ``max_generations`` and ``val_target`` (validation MSE, mm^2).  A generation
    is scored in one batched call.  numpy's global random state, which cma
    draws from, is restored afterwards.
    """
    cma = require_peer("cma")
    enc = make_encoding(problem, bounds, encoding)
    evaluate = _objective(problem, enc)
    seed = int(np.random.default_rng(rng).integers(1, 2**31 - 1))
    opts = {"bounds": [list(enc.lower), list(enc.upper)], "CMA_stds": list(enc.upper - enc.lower),
            "seed": seed, "maxiter": maxiter, "verbose": -9, "verb_log": 0, "verb_disp": 0}
    if popsize is not None:
        opts["popsize"] = int(popsize)
    saved = np.random.get_state()
    try:
        rec = _Recorder(problem, enc, val_target, max_seconds, max_generations)
        evaluate = rec.scored(evaluate)
        es = cma.CMAEvolutionStrategy((enc.lower + enc.upper) / 2, sigma0, opts)
        while not es.stop():
            x = np.array(es.ask())
            es.tell(list(x), list(evaluate(x)))
            if rec.record():
                break
        return rec.fit({"stop": {k: str(v) for k, v in es.stop().items()}})
    finally:
        np.random.set_state(saved)


def _deap_toolbox(deap, evaluate, enc, sigma, indpb, tournsize):
    """A textbook DEAP toolbox on real genes: cxBlend, mutGaussian, selTournament,
    children clipped into the bounds, each generation scored in one batched map."""
    base, tools = deap.base, deap.tools
    lower, upper = enc.lower, enc.upper

    class Fitness(base.Fitness):
        weights = (-1.0,)

    class Individual(list):
        def __init__(self, genes=()):
            super().__init__(genes)
            self.fitness = Fitness()

    def clipped(op):
        def wrapper(*args, **kwargs):
            children = op(*args, **kwargs)
            for child in children:
                child[:] = np.clip(child, lower, upper).tolist()
            return children
        return wrapper

    def batch_map(_func, individuals):
        individuals = list(individuals)
        return [(float(f),) for f in evaluate(np.array(individuals, float))] if individuals else []

    tb = base.Toolbox()
    tb.register("evaluate", lambda ind: None)   # scored by batch_map
    tb.register("map", batch_map)
    tb.register("mate", clipped(tools.cxBlend), alpha=0.5)
    tb.register("mutate", clipped(tools.mutGaussian), mu=0.0,
                sigma=list(sigma * (upper - lower)), indpb=indpb)
    tb.register("select", tools.selTournament, tournsize=tournsize)
    return tb, Individual


def fit_deap(problem: Problem, rng=None, *, max_seconds=None, val_target=None,
             max_generations=None, population=300, cxpb=0.5, mutpb=0.2, sigma=0.1,
             indpb=0.2, tournsize=3, ngen=100000, bounds=(0.02, 2.0),
             encoding="identifiable") -> Fit:
    """DEAP's ``algorithms.eaSimple`` on the GA's genes and objective.

    DEAP's textbook setup: uniform initial population of ``population``,
    ``cxBlend`` (alpha 0.5) with probability ``cxpb``, ``mutGaussian``
    (sigma = ``sigma`` x bound width, per-gene probability ``indpb``) with
    probability ``mutpb``, ``selTournament`` of ``tournsize``, no elitism; a
    hall of fame keeps the best so far.  DEAP draws from Python's global
    ``random``; it is seeded from ``rng`` and restored afterwards.
    """
    deap = require_peer("deap")
    for sub in ("base", "tools", "algorithms"):
        importlib.import_module(f"deap.{sub}")
    enc = make_encoding(problem, bounds, encoding)
    evaluate = _objective(problem, enc)
    gen_rng = np.random.default_rng(rng)
    rec = _Recorder(problem, enc, val_target, max_seconds, max_generations)
    tb, Individual = _deap_toolbox(deap, rec.scored(evaluate), enc, sigma, indpb, tournsize)
    saved = random.getstate()
    random.seed(int(gen_rng.integers(2**63)))
    try:
        rec.t0 = time.perf_counter()
        start = gen_rng.uniform(enc.lower, enc.upper, (population, enc.lower.size))
        pop = [Individual(row.tolist()) for row in start]
        hof = deap.tools.HallOfFame(1)

        def observe(_population):
            if rec.record():
                raise _Stop
            return 0.0

        stats = deap.tools.Statistics()
        stats.register("observe", observe)
        try:
            deap.algorithms.eaSimple(pop, tb, cxpb, mutpb, ngen, stats=stats, halloffame=hof,
                                     verbose=False)
        except _Stop:
            pass
        return rec.fit({})
    finally:
        random.setstate(saved)


# --------------------------------------------------------------------------- the race
@dataclass(frozen=True, eq=False)
class Race:
    """One method's run: per-iteration ``seconds``, ``val_mse`` and best-so-far
    ``train_mse`` (mm^2, distance MSE), the validation ``target`` (mm^2) and the
    number of objective ``evaluations``."""

    method: str
    seconds: np.ndarray
    val_mse: np.ndarray
    train_mse: np.ndarray
    target: float
    evaluations: int

    @property
    def time_to_target(self) -> float | None:
        """Seconds until ``val_mse`` first fell to ``target``; None if it never did."""
        hit = np.flatnonzero(self.val_mse <= self.target)
        return float(self.seconds[hit[0]]) if hit.size else None


_FITS = {"ga": fit_ga_race, "de": fit_de_race, "cma": fit_cma, "deap": fit_deap}


def optimiser_race(n_poses: int, *, methods=RACE_METHODS, max_seconds: float | None = 30.0,
                   max_generations: int | None = None, rng=0,
                   stop_at_target: bool = False) -> dict:
    """Time each optimiser to the paper's Table 1 accuracy for ``n_poses`` (10, 100, 1000).

    Parameters
    ----------
    n_poses : int
        Training poses; the data is :func:`race_problem`'s.
    methods : sequence of {"ga", "de", "cma", "deap"}
        Peers that are not installed are left out with a warning.
    max_seconds : float or None
        Wall-time budget of each method (s); each also stops by its own rules.
    max_generations : int or None
        Generations (iterations) each method may record; unlike ``max_seconds``,
        a cap that gives the same histories on any machine (None: no cap).
    rng : seed
        Method ``k`` of :data:`RACE_METHODS` gets the ``k``-th seed drawn from it,
        so a subset of methods runs exactly as in the full race.
    stop_at_target : bool
        Stop each method as soon as its validation MSE reaches the target
        (the time to target is the same; the rest of the history is cut).

    Returns
    -------
    dict method -> :class:`Race`

    Examples
    --------
    >>> race = optimiser_race(10, methods=("ga",), max_seconds=None, max_generations=3)
    >>> round(race["ga"].target, 9), race["ga"].seconds.shape == race["ga"].val_mse.shape
    (0.001518, True)
    """
    unknown = [m for m in methods if m not in RACE_METHODS]
    if unknown:
        raise ValueError(f"methods: expected names from {RACE_METHODS}, got {unknown}")
    if max_seconds is None and max_generations is None:
        raise ValueError("optimiser_race: give max_seconds or max_generations (or both); "
                         "without either DEAP and CMA-ES run for 100000 generations")
    if max_generations is not None and (int(max_generations) != max_generations
                                        or max_generations < 1):
        raise ValueError(f"max_generations: expected a whole number >= 1, got {max_generations!r}")
    problem, target = race_problem(n_poses), race_target(n_poses)
    seeds = np.random.default_rng(rng).integers(2**63, size=len(RACE_METHODS))
    out = {}
    for method in available(methods, _RACE_PEER):
        fit = _FITS[method](problem, int(seeds[RACE_METHODS.index(method)]),
                            max_seconds=max_seconds, max_generations=max_generations,
                            val_target=target if stop_at_target else None)
        out[method] = race_from(method, fit.history, target, fit.info["evaluations"])
    return out


def race_from(method: str, history: dict, target: float, evaluations: int = 0) -> Race:
    """A :class:`Race` from a calibration history ("seconds", "val_mse", "train_mse"
    lists or arrays, mm^2) and a validation ``target`` (mm^2, distance MSE)."""
    h = {k: np.asarray(history[k], float) for k in ("seconds", "val_mse", "train_mse")}
    return Race(method, h["seconds"], h["val_mse"], np.minimum.accumulate(h["train_mse"]),
                float(target), int(evaluations))
