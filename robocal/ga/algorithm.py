"""One real-coded genetic algorithm loop (minimisation) and its configurations:
robocal's GA, the paper's GA and the network search.

:func:`evolve` is the loop; with its defaults it is robocal's GA, *not* the paper's::

    population = initialise()                          # uniform in the bounds
    fitness    = evaluate(population)
    repeat until a stopping rule fires:
        parents  = selection(population, fitness)      # tournaments
        children = recombination(parents)              # blend / line / SBX
        children = mutation(children, step)            # Gaussian, adaptive step
        fitness_children = evaluate(children)
        population = elitism(population, children)     # keep the best

It departs from the pseudocode of Turković, Švaco and Jerbić (2020, Sect. 2) in
the operator order (the paper mutates the selected individuals, then recombines
them), in keeping an elite, and in its mutation step: per gene a multiplier
times the population's spread, the multiplier growing after a generation whose
best child beat the best so far and shrinking otherwise. Without this feedback
the GA stalls far from the optimum on badly conditioned problems such as robot
calibration, where it searches, by default, Jacobian-whitened identifiable
coordinates (:func:`robocal.calibrate` with ``method="ga"``).

:func:`evolve_paper` is the paper's GA as literally as its text allows, the same
loop in another configuration; what the paper leaves open is a documented choice
of ours (:data:`PAPER_GA_DEFAULTS`). The network search
(:func:`robocal.search_networks`) is a third: the paper's order, random-reset
mutation of categorical genes, niching and restarts.

The operators carry DEAP-like names (``sel_tournament``, ``cx_blend``, ...) but
work on whole populations ``(pop, genes)``: ``evaluate`` receives the whole array
and returns ``(pop,)`` fitness values, so one batched model call (or a parallel
``map``, see :func:`robocal.ga.mapped`) scores a generation. Genes are in whatever units
``evaluate`` expects; bounds have the same units.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .. import paper
from .._validate import check_array, check_choice, check_float, check_int, check_rng
from .operators import (
    CROSSOVERS,
    cx_uniform,  # noqa: F401  (looked up here: tests wrap it)
    init_uniform,
    mut_correlated,
    mut_gaussian,
    one_fifth_rule,
    repair_reflect,
    sel_best,
    sel_tournament,
    sel_truncation,
)

__all__ = ["GAOptions", "GAResult", "evolve", "evolve_paper", "PAPER_GA_DEFAULTS"]


# --------------------------------------------------------------------------- the loop
ADAPTS = ("one_fifth", "elite", "decay", "fixed")
MUTATIONS = ("gaussian", "correlated", "reset")


@dataclass(frozen=True)
class GAOptions:
    """Settings of :func:`evolve`.

    Attributes
    ----------
    population : int
        Individuals per generation (the paper: 30).
    generations, max_seconds, target : int, float, float or None
        Stopping rules; the first to fire wins. ``target`` stops when the
        best fitness is <= target. With none of the three, ``generations``
        defaults to 1000.
    patience, rtol : int or None, float
        Convergence: stop when the best fitness improved by less than
        ``rtol`` (relative) over the last ``patience`` generations, or when
        the step fell below ``min_step`` (relative to the bounds).
        ``patience=None`` switches the rule off.
    elite : int
        Best individuals copied unchanged into the next generation.
    tournsize, crossover, cx_prob, alpha, eta
        Tournament size; crossover ("line", "blend", "sbx", "uniform") and its
        probability and shape parameters (``alpha`` is the swap probability
        of "uniform").
    mut_prob : float
        Per-gene mutation probability.
    mutation : str
        "gaussian" (independent genes, sigma = step x the population's
        spread per gene) or "correlated" (:func:`mut_correlated`).
    step : float
        Initial step multiplier.
    adapt : str
        How the step follows progress: "elite" (default) multiplies it by
        ``1/factor`` after a generation whose best child beat the elite, by
        ``factor`` otherwise (a 1/2 success rule on the elite); "one_fifth"
        is Rechenberg's rule on the fraction of children that beat their
        better parent; "decay" is the fixed schedule ``step * decay**generation``
        times the bound width (no feedback; the plain GA that stalls).
    spread_weight : float
        1 scales the Gaussian sigma by the population spread per gene, 0 by
        the bound width.
    order : str
        "recombine_first" (default: selection, recombination, mutation) or
        "mutate_first" (the paper's pseudocode: selection, mutation, recombination;
        the children of a pair then sit next to each other).
    selection, n_best : str, int or None
        "tournament" (of ``tournsize``) or "truncation" (parents drawn uniformly
        from the ``n_best`` best, default half the population).
    bounded : bool
        ``False``: the bounds only confine the initial population (no repair).
    categorical, reset_prob : tuple of int, float
        Genes that are categories: with ``mutation="reset"`` each of them is
        drawn anew (uniform in its bounds) with probability ``reset_prob``,
        the others get the Gaussian; a step that follows the spread would
        vanish on categories as soon as the population agrees.
    key, retries : callable or None, int
        Niching: ``key(genes)`` names what an individual stands for (e.g. its
        decoded configuration); a child whose key is already in the next
        generation is mutated again (reset probability at least 0.5), up to
        ``retries`` times.
    genotype, min_genotypes : callable or None, int
        Restarts: when the next generation holds fewer than ``min_genotypes``
        distinct ``genotype(genes)``, all children are drawn anew.
    """

    population: int = 30
    generations: int | None = None
    max_seconds: float | None = None
    target: float | None = None
    patience: int | None = 200
    rtol: float = 1e-6
    min_step: float = 1e-14
    elite: int = 2
    tournsize: int = 3
    crossover: str = "blend"
    cx_prob: float = 0.9
    alpha: float = 0.3
    eta: float = 15.0
    mut_prob: float = 1.0
    step: float = 0.05
    adapt: str = "elite"
    mutation: str = "gaussian"
    decay: float = 0.99
    factor: float = 0.85
    spread_weight: float = 1.0
    order: str = "recombine_first"
    selection: str = "tournament"
    n_best: int | None = None
    bounded: bool = True
    categorical: tuple = ()
    reset_prob: float = 0.15
    key: object = None
    retries: int = 5
    genotype: object = None
    min_genotypes: int = 0

    def __post_init__(self):
        ints = {"population": (2, False), "generations": (0, True), "patience": (1, True),
                "elite": (0, False), "tournsize": (1, False), "retries": (0, False),
                "min_genotypes": (0, False), "n_best": (1, True)}
        for name, (low, none) in ints.items():
            object.__setattr__(self, name, check_int(getattr(self, name), name, minimum=low,
                                                     allow_none=none))
        floats = {"max_seconds": (0, None, True, True), "target": (None, None, False, True),
                  "rtol": (0, None, False, False), "min_step": (0, None, False, False),
                  "cx_prob": (0, 1, False, False), "alpha": (0, None, False, False),
                  "eta": (0, None, False, False), "mut_prob": (0, 1, False, False),
                  "step": (0, None, False, False), "decay": (0, 1, True, False),
                  "factor": (0, None, True, False), "spread_weight": (0, 1, False, False),
                  "reset_prob": (0, 1, False, False)}
        for name, (low, high, strict, none) in floats.items():
            object.__setattr__(self, name, check_float(getattr(self, name), name, minimum=low,
                                                       maximum=high, strict=strict,
                                                       allow_none=none))
        check_choice(self.crossover, "crossover", sorted(CROSSOVERS))
        check_choice(self.adapt, "adapt", ADAPTS)
        check_choice(self.mutation, "mutation", MUTATIONS)
        check_choice(self.order, "order", ("recombine_first", "mutate_first"))
        check_choice(self.selection, "selection", ("tournament", "truncation"))
        object.__setattr__(self, "categorical", tuple(int(i) for i in self.categorical))
        for name in ("key", "genotype"):
            if getattr(self, name) is not None and not callable(getattr(self, name)):
                raise ValueError(f"{name}: expected a callable genes -> hashable, or None")


@dataclass(frozen=True)
class GAResult:
    """Outcome of :func:`evolve`.

    Attributes
    ----------
    best : (genes,) array
        Best individual.
    fitness : float
        Its fitness.
    history : dict of per-generation arrays
        Generation 0 is the initial population: "best", "mean", "step",
        "seconds", "restart" (1 where the children were drawn anew), and
        "monitor" when a monitor callable was given.
    generations, evaluations, seconds, stop_reason
        Counts, wall time and why it stopped ("generations", "max_seconds",
        "target", "converged").
    population : (population, genes) array or None
        The last generation (:func:`evolve`).
    """

    best: np.ndarray
    fitness: float
    history: dict = field(repr=False)
    generations: int
    evaluations: int
    seconds: float
    stop_reason: str
    population: np.ndarray | None = field(default=None, repr=False)


def _mutation_sigma(pop, step, width, opts):
    """Per-gene Gaussian sigma: step x (bound width, blended with spread)."""
    if opts.adapt == "fixed":
        return step
    if opts.adapt == "decay":
        return step * width
    spread = pop.std(axis=0)
    scale = opts.spread_weight * spread + (1 - opts.spread_weight) * width
    return step * np.maximum(scale, 1e-300)


def _select(fit, opts, rng):
    """Selection: parent index pairs (pairs, 2), by tournament or truncation."""
    pairs = (opts.population - opts.elite + 1) // 2
    if opts.selection == "truncation":
        n_best = opts.population // 2 if opts.n_best is None else opts.n_best
        return sel_truncation(fit, 2 * pairs, n_best, rng).reshape(pairs, 2)
    return sel_tournament(fit, 2 * pairs, opts.tournsize, rng).reshape(pairs, 2)


def _recombine(pop, pairs, opts, rng):
    """Recombination: children of each pair (crossover with prob. ``cx_prob``)."""
    a, b = pop[pairs[:, 0]], pop[pairs[:, 1]]
    extra = opts.eta if opts.crossover == "sbx" else opts.alpha
    c1, c2 = CROSSOVERS[opts.crossover](a, b, extra, rng)
    if opts.cx_prob < 1:
        keep = rng.random((len(pairs), 1)) < opts.cx_prob
        c1, c2 = np.where(keep, c1, a), np.where(keep, c2, b)
    if opts.order == "mutate_first":          # the paper's layout: a pair's children side by side
        children = np.empty((2 * len(pairs), a.shape[1]))
        children[0::2], children[1::2] = c1, c2
    else:
        children = np.concatenate([c1, c2])
    return children[: opts.population - opts.elite]


def _mutate(children, pop, step, lower, upper, opts, rng, reset_prob=None):
    """Mutation with the current step, then repair into the bounds."""
    if opts.mutation == "correlated":
        children = mut_correlated(children, pop, step, rng)
    elif opts.mutation == "reset":
        cat = np.zeros(children.shape[-1], bool)
        cat[list(opts.categorical)] = True
        p = opts.reset_prob if reset_prob is None else reset_prob
        reset = (rng.random(children.shape) < p) & cat
        children = np.where(reset, lower + (upper - lower) * rng.random(children.shape), children)
        sigma = _mutation_sigma(pop, step, upper - lower, opts)
        children = np.where(cat, children, children + sigma * rng.standard_normal(children.shape))
    else:
        sigma = _mutation_sigma(pop, step, upper - lower, opts)
        children = mut_gaussian(children, sigma, opts.mut_prob, rng)
    return repair_reflect(children, lower, upper) if opts.bounded else children


def _parent_fitness(fit, pairs, n_child):
    """Fitness of the better parent of each child (for the 1/5th rule)."""
    better = np.minimum(fit[pairs[:, 0]], fit[pairs[:, 1]])
    return np.concatenate([better, better])[:n_child]


def _adapt_step(step, child_fit, parent_fit, best, opts):
    """New mutation step after one generation."""
    if opts.adapt == "fixed":
        return step
    if opts.adapt == "decay":
        return step * opts.decay
    if opts.adapt == "elite":
        return step / opts.factor if child_fit.min() < best else step * opts.factor
    return one_fifth_rule(step, float(np.mean(child_fit < parent_fit)), factor=opts.factor)


def _elitism(pop, fit, children, child_fit, elite):
    """Next generation: the ``elite`` best old ones plus all children."""
    keep = sel_best(fit, elite)
    return (np.concatenate([pop[keep], children]),
            np.concatenate([fit[keep], child_fit]))


def _stop_reason(gen, seconds, best, step, opts, generations):
    """Name of the stopping rule that fires now, or None."""
    if opts.target is not None and best[-1] <= opts.target:
        return "target"
    if generations is not None and gen >= generations:
        return "generations"
    if opts.max_seconds is not None and seconds >= opts.max_seconds:
        return "max_seconds"
    if step < opts.min_step:
        return "converged"
    p = opts.patience
    if p is not None and len(best) > p and best[-p - 1] - best[-1] <= opts.rtol * best[-p - 1]:
        return "converged"
    return None


def _check(lower, upper, opts):
    lower = check_array(lower, "lower", what="bounds").ravel()
    upper = check_array(upper, "upper", what="bounds").ravel()
    if lower.size == 0:
        raise ValueError("lower, upper: expected at least one gene, got empty bounds")
    if lower.shape != upper.shape or not np.all(upper > lower):
        raise ValueError("bounds: lower and upper must have the same shape (genes,) "
                         "with upper > lower everywhere")
    if opts.population < opts.elite + 2:
        raise ValueError(f"population={opts.population} must be >= elite + 2 "
                         f"(elite={opts.elite})")
    return lower, upper


def _children(pop, fit, step, lower, upper, opts, rng):
    """Selection, then recombination and mutation in ``opts.order``, then niching
    and the restart rule; returns the children and the parent pairs."""
    pairs = _select(fit, opts, rng)                                       # selection
    if opts.order == "mutate_first":
        parents = _mutate(pop[pairs.ravel()], pop, step, lower, upper, opts, rng)
        children = _recombine(parents, np.arange(len(parents)).reshape(-1, 2), opts, rng)
    else:
        children = _mutate(_recombine(pop, pairs, opts, rng), pop, step, lower, upper, opts, rng)
    keep = sel_best(fit, opts.elite)
    if opts.key is not None:                                              # niching
        taken = {opts.key(g) for g in pop[keep]}
        for i in range(len(children)):
            for _ in range(opts.retries):
                if opts.key(children[i]) not in taken:
                    break
                children[i] = _mutate(children[i:i + 1], pop, step, lower, upper, opts, rng,
                                      max(opts.reset_prob, 0.5))[0]
            taken.add(opts.key(children[i]))
    restart = False
    if opts.genotype is not None:                                         # restart
        kinds = {opts.genotype(g) for g in np.concatenate([pop[keep], children])}
        restart = len(kinds) < opts.min_genotypes
        if restart:
            children = init_uniform(lower, upper, len(children), rng)
    return children, pairs, restart


def evolve(evaluate, lower, upper, rng=None, monitor=None, initial=None, callback=None,
           monitor_every: int = 1, monitor_target: float | None = None, **options):
    """Minimise ``evaluate`` with robocal's genetic algorithm (module docstring).

    Parameters
    ----------
    evaluate : callable
        ``(pop, genes) -> (pop,)`` fitness (lower is better), a whole
        population per call.
    lower, upper : array_like, (genes,)
        Search bounds (gene units).
    rng : seed or numpy Generator
    monitor : callable, optional
        ``best (genes,) -> float`` of the generation's best individual,
        recorded every ``monitor_every`` generations (e.g. a validation error;
        history "monitor" and "monitor_generation").
    monitor_target : float, optional
        Stop once a monitored value is <= ``monitor_target``.
    initial : array_like, (k, genes), optional
        Individuals placed in the initial population (the rest uniform).
    callback : callable, optional
        ``callback(generation, population, fitness)`` after every generation
        (0 = the initial one), e.g. to record the population or show progress.
    **options
        Fields of :class:`GAOptions`.

    Returns
    -------
    GAResult
        ``best``/``fitness``: the best individual ever evaluated.

    Examples
    --------
    >>> sphere = lambda p: np.sum(p ** 2, axis=1)
    >>> res = evolve(sphere, [-1] * 3, [1] * 3, rng=1, target=1e-8)
    >>> res.fitness <= 1e-8
    True
    """
    if not callable(evaluate):
        raise ValueError(f"evaluate: expected a callable (pop, genes) -> (pop,), "
                         f"got {type(evaluate).__name__}")
    unknown = sorted(set(options) - set(GAOptions.__dataclass_fields__))
    if unknown:
        raise ValueError(f"options: unknown option(s) {unknown}; valid are the GAOptions "
                         f"fields {sorted(GAOptions.__dataclass_fields__)}")
    opts = GAOptions(**options)
    lower, upper = _check(lower, upper, opts)
    monitor_every = check_int(monitor_every, "monitor_every", minimum=1)
    monitor_target = check_float(monitor_target, "monitor_target", allow_none=True)
    rng = check_rng(rng)
    generations = opts.generations
    if generations is None and opts.max_seconds is None and opts.target is None:
        generations = 1000
    t0 = time.perf_counter()
    pop = init_uniform(lower, upper, opts.population, rng)
    if initial is not None:
        init = np.atleast_2d(np.asarray(initial, float))[: opts.population]
        pop[: len(init)] = np.clip(init, lower, upper)
    fit = np.asarray(evaluate(pop), float)
    step, evaluations = opts.step, opts.population
    hist = {"best": [fit.min()], "mean": [fit.mean()], "step": [step],
            "seconds": [time.perf_counter() - t0], "restart": [0]}
    mon_gen, mon_val = [], []

    def check(gen):
        """Monitor the generation's best every ``monitor_every``; "monitor_target" or None."""
        if monitor is None or gen % monitor_every:
            return None
        mon_gen.append(gen)
        mon_val.append(float(monitor(pop[int(np.argmin(fit))])))
        return "monitor_target" if monitor_target is not None and mon_val[-1] <= monitor_target else None

    i = int(np.argmin(fit))
    best, best_fit = pop[i].copy(), float(fit[i])             # the best individual ever evaluated
    if callback is not None:
        callback(0, pop, fit)
    gen = 0
    reason = check(0) or _stop_reason(0, 0.0, hist["best"], step, opts, generations)
    while reason is None:
        children, pairs, restart = _children(pop, fit, step, lower, upper, opts, rng)
        hist["restart"].append(int(restart))
        child_fit = np.asarray(evaluate(children), float)                 # evaluation
        evaluations += len(children)
        step = _adapt_step(step, child_fit, _parent_fitness(fit, pairs, len(children)),
                           fit.min(), opts)                              # adapt the step
        pop, fit = _elitism(pop, fit, children, child_fit, opts.elite)    # elitism
        gen += 1
        i = int(np.argmin(fit))
        if fit[i] < best_fit:
            best, best_fit = pop[i].copy(), float(fit[i])
        seconds = time.perf_counter() - t0
        for k, v in (("best", fit[i]), ("mean", fit.mean()), ("step", step), ("seconds", seconds)):
            hist[k].append(v)
        if callback is not None:
            callback(gen, pop, fit)
        reason = check(gen) or _stop_reason(gen, seconds, hist["best"], step, opts, generations)
    history = {k: np.asarray(v) for k, v in hist.items()}
    if monitor is not None:
        history["monitor_generation"] = np.asarray(mon_gen, int)
        history["monitor"] = np.asarray(mon_val, float)
    return GAResult(best=best, fitness=best_fit, history=history, generations=gen,
                    evaluations=evaluations, seconds=time.perf_counter() - t0, stop_reason=reason,
                    population=pop)


# --------------------------------------------------------------------------- the paper's GA
#: Settings of :func:`evolve_paper`. From the paper: ``population`` 30 and
#: ``init_range`` [1e-8, 1e-2] (Sect. 3). Ours, because the paper gives none:
#: ``n_best`` (truncation selection of the best half), ``sigma`` (a fixed Gaussian
#: mutation step in gene units, 1 % of the initialisation width), ``mut_prob``
#: (every gene mutates) and ``cx_indpb`` (uniform crossover of consecutive pairs).
PAPER_GA_DEFAULTS = MappingProxyType({"population": paper.GA_POPULATION,
                                      "init_range": paper.GA_INIT_RANGE, "n_best": 15,
                                      "sigma": 1e-4, "mut_prob": 1.0, "cx_indpb": 0.5})


def evolve_paper(evaluate, genes, rng=None, generations=1000, population=paper.GA_POPULATION,
                 init_range=paper.GA_INIT_RANGE, n_best=None, sigma=1e-4, mut_prob=1.0,
                 cx_indpb=0.5, target=None, max_seconds=None, monitor=None,
                 monitor_every=1, monitor_target=None) -> GAResult:
    """Minimise ``evaluate`` with the paper's GA, read literally (module docstring): a
    configuration of :func:`evolve` (truncation selection, mutation before a uniform
    recombination, a fixed unbounded Gaussian step, no elite).

    Generation ``t`` (the pseudocode of Sect. 2):

    1. selection: ``P'`` -- ``population`` individuals drawn uniformly from the
       ``n_best`` best of ``P(t-1)`` (truncation: "the selected individuals are
       the best performing ones", Sect. 2);
    2. mutation: ``P''`` -- Gaussian noise ``N(0, sigma^2)`` added to each gene
       of ``P'`` with probability ``mut_prob`` (a fixed step: no adaptation);
    3. recombination: ``P'''`` -- uniform crossover of consecutive pairs of
       ``P''`` (each gene swapped with probability ``cx_indpb``);
    4. evaluation of ``P'''``, which becomes ``P(t)`` (no elitism).

    The genes are the unknowns themselves (no encoding, no Jacobian); only the
    initial population is confined to ``init_range``, later generations are
    unbounded.

    Parameters
    ----------
    evaluate : callable
        ``(pop, genes) -> (pop,)`` fitness, lower is better.
    genes : int
        Number of genes (24 for the KR 6's MDH errors).
    generations, population, init_range
        ``T`` of the pseudocode; individuals per generation, even (the paper: 30);
        the uniform initialisation range of every gene (the paper: [1e-8, 1e-2]).
    n_best, sigma, mut_prob, cx_indpb
        Operator settings the paper does not give (:data:`PAPER_GA_DEFAULTS`);
        ``n_best`` defaults to half the population.
    target, max_seconds, monitor, monitor_every, monitor_target
        As for :func:`evolve` (the monitor, e.g. a test error, is evaluated on the
        generation's best individual).

    Returns
    -------
    GAResult
        ``best``/``fitness``: the best individual ever evaluated (the last
        population need not hold it, there being no elitism). ``history``:
        per generation (0 = the initial population) "best" (best fitness of
        that generation, not monotone), "mean", "seconds"; with a monitor
        also "monitor_generation" and "monitor" (the checked generations).
        ``stop_reason``: "generations", "target", "monitor_target" or
        "max_seconds".

    Examples
    --------
    >>> sphere = lambda p: np.sum((p - 0.005) ** 2, axis=1)
    >>> res = evolve_paper(sphere, 3, rng=0, generations=300)
    >>> bool(res.fitness < 1e-3 * res.history["best"][0])
    True
    """
    genes = check_int(genes, "genes", minimum=1)
    population = check_int(population, "population", minimum=2)
    if population % 2:
        raise ValueError(f"population: expected an even number (pairs recombine), got {population}")
    n_best = population // 2 if n_best is None else check_int(n_best, "n_best", minimum=1)
    if n_best > population:
        raise ValueError(f"n_best: expected 1 <= n_best <= population, got {n_best}")
    sigma = check_float(sigma, "sigma", minimum=0)            # named here: evolve calls them
    cx_indpb = check_float(cx_indpb, "cx_indpb", minimum=0, maximum=1)   # step and alpha
    low, high = (float(v) for v in init_range)
    if not (np.isfinite(low) and np.isfinite(high) and high > low):
        raise ValueError(f"init_range: expected finite (low, high) with high > low, "
                         f"got {init_range}")
    res = evolve(evaluate, np.full(genes, low), np.full(genes, high), rng=rng, monitor=monitor,
                 monitor_every=monitor_every, monitor_target=monitor_target,
                 population=population, generations=generations, max_seconds=max_seconds,
                 target=target, patience=None, min_step=0.0, elite=0, selection="truncation",
                 n_best=n_best, order="mutate_first", mutation="gaussian", adapt="fixed",
                 step=sigma, mut_prob=mut_prob, crossover="uniform", alpha=cx_indpb, cx_prob=1.0,
                 bounded=False)
    keep = ("best", "mean", "seconds") + (("monitor_generation", "monitor") if monitor else ())
    return dataclasses.replace(res, history={k: np.asarray(res.history[k], float)
                                             if k != "monitor_generation" else res.history[k]
                                             for k in keep}, population=None)
