"""Genetic operators for :mod:`robocal.ga`, on whole populations ``(pop, genes)``.

DEAP-like names (selection ``sel_*``, crossover ``cx_*``, mutation ``mut_*``);
minimisation throughout; genes in any units, bounds in the same units.
Every random operator takes ``rng`` (seed or numpy Generator).
"""
from __future__ import annotations

from types import MappingProxyType

import numpy as np

from .._validate import check_array, check_float, check_int, check_rng


def init_uniform(lower, upper, size, rng=None):
    """Initial population ``(size, genes)`` drawn uniformly inside the bounds ``lower``, ``upper``.

    >>> init_uniform([0, 0], [1, 2], 3, rng=0).shape
    (3, 2)
    """
    rng = check_rng(rng)
    lower, upper = check_array(lower, "lower", what="bounds"), check_array(upper, "upper",
                                                                            what="bounds")
    return lower + (upper - lower) * rng.random((check_int(size, "size", minimum=0), lower.size))


def sel_tournament(fitness, k, tournsize=3, rng=None):
    """Indices of ``k`` tournament winners (lowest fitness wins).

    Each tournament draws ``tournsize`` individuals with replacement.

    Examples
    --------
    >>> sel_tournament(np.array([3.0, 1.0, 2.0]), 4, tournsize=3, rng=0).shape
    (4,)
    """
    rng = check_rng(rng)
    fitness = _fitness(fitness)
    k, tournsize = check_int(k, "k", minimum=0), check_int(tournsize, "tournsize", minimum=1)
    entrants = rng.integers(0, fitness.size, size=(k, tournsize))
    return entrants[np.arange(k), np.argmin(fitness[entrants], axis=1)]


def sel_truncation(fitness, k, n_best, rng=None):
    """Indices of ``k`` individuals drawn uniformly (with replacement) from the ``n_best`` best.

    Truncation selection: only the best-performing individuals become parents,
    each equally likely (lowest fitness is best).

    Examples
    --------
    >>> idx = sel_truncation(np.array([3.0, 1.0, 2.0, 0.5]), 6, 2, rng=0)
    >>> sorted(set(idx.tolist())) <= [1, 3]
    True
    """
    rng = check_rng(rng)
    fitness = _fitness(fitness)
    n_best = check_int(n_best, "n_best")
    k = check_int(k, "k", minimum=0)
    if not 1 <= n_best <= fitness.size:
        raise ValueError(f"n_best: expected 1 <= n_best <= {fitness.size}, got {n_best}")
    best = np.argsort(fitness, kind="stable")[:n_best]
    return best[rng.integers(0, n_best, size=int(k))]


def sel_best(fitness, k):
    """Indices of the ``k`` best (lowest) fitness values, best first.

    Examples
    --------
    >>> sel_best(np.array([3.0, 1.0, 2.0]), 2).tolist()
    [1, 2]
    """
    return np.argsort(_fitness(fitness), kind="stable")[: check_int(k, "k", minimum=0)]


def _fitness(fitness) -> np.ndarray:
    """Fitness values (pop,) as floats; NaN is refused (it would win or lose at random),
    +inf is allowed (an infeasible individual)."""
    f = check_array(fitness, "fitness", finite=False, what="fitness values").ravel()
    if np.isnan(f).any() or (f == -np.inf).any():
        raise ValueError(f"fitness: NaN or -inf fitness of individuals "
                         f"{np.flatnonzero(np.isnan(f) | (f == -np.inf))[:10].tolist()}")
    return f


def _blend(a, b, gamma):
    """Children ``(1-g) a + g b`` and ``g a + (1-g) b``."""
    return (1 - gamma) * a + gamma * b, gamma * a + (1 - gamma) * b


def cx_blend(a, b, alpha=0.5, rng=None):
    """Blend crossover BLX-alpha of parents ``a``, ``b`` (pairs, genes), a weight per gene.

    ``alpha`` extends the parents' box on each side (0: stay inside it). Returns two
    children arrays of the parents' shape.

    >>> c1, c2 = cx_blend(np.zeros((2, 3)), np.ones((2, 3)), rng=0)
    >>> c1.shape
    (2, 3)
    """
    rng = check_rng(rng)
    gamma = (1 + 2 * alpha) * rng.random(np.shape(a)) - alpha
    return _blend(np.asarray(a, float), np.asarray(b, float), gamma)


def cx_line(a, b, alpha=0.5, rng=None):
    """Line (extended intermediate) crossover: one weight per pair.

    Children lie on the line through both parents, so recombination follows
    the directions in which the population is spread (useful on badly
    conditioned problems).  Shapes as :func:`cx_blend`.
    """
    rng = check_rng(rng)
    gamma = (1 + 2 * alpha) * rng.random((np.shape(a)[0], 1)) - alpha
    return _blend(np.asarray(a, float), np.asarray(b, float), gamma)


def cx_sbx(a, b, eta=15.0, rng=None):
    """Simulated binary crossover (Deb and Agrawal), per gene.

    ``eta`` is the distribution index: large values keep children close to
    their parents.  Shapes as :func:`cx_blend`; bounds are applied afterwards
    by :func:`repair_reflect`.
    """
    rng = check_rng(rng)
    u = rng.random(np.shape(a))
    beta = np.where(u <= 0.5, (2 * u) ** (1 / (eta + 1)),
                    (1 / (2 * (1 - u))) ** (1 / (eta + 1)))
    a, b = np.asarray(a, float), np.asarray(b, float)
    mid, half = (a + b) / 2, (b - a) / 2
    return mid - beta * half, mid + beta * half


def cx_uniform(a, b, indpb=0.5, rng=None):
    """Uniform (scattered) crossover: each gene swapped between the parents with prob. ``indpb``.

    Children keep the parents' gene values (no blending). Shapes as :func:`cx_blend`.

    Examples
    --------
    >>> c1, c2 = cx_uniform(np.zeros((2, 3)), np.ones((2, 3)), rng=0)
    >>> bool(np.all((c1 == 0) | (c1 == 1))), bool(np.all(c1 + c2 == 1))
    (True, True)
    """
    rng = check_rng(rng)
    a, b = np.asarray(a, float), np.asarray(b, float)
    swap = rng.random(a.shape) < indpb
    return np.where(swap, b, a), np.where(swap, a, b)


def mut_gaussian(x, sigma, indpb=1.0, rng=None):
    """Gaussian mutation: a new ``x`` (pop, genes) with ``N(0, sigma)`` added to each gene
    with probability ``indpb``; ``sigma`` (gene units) broadcasts to ``x``."""
    rng = check_rng(rng)
    x = np.asarray(x, float)
    if not np.all(np.isfinite(sigma)) or np.any(np.asarray(sigma) < 0):
        raise ValueError(f"sigma: expected finite mutation steps >= 0, got {sigma!r}")
    hit = rng.random(x.shape) < indpb
    return x + hit * rng.normal(size=x.shape) * sigma


def mut_correlated(x, population, step, rng=None):
    """Gaussian mutation shaped like the population: ``x + N(0, step^2 Cov(population))``.

    The covariance is sampled through the centred members (never formed), so steps
    follow long narrow valleys instead of fighting them. ``x`` (k, genes) -> (k, genes).
    """
    rng = check_rng(rng)
    pop = np.asarray(population, float)
    centred = (pop - pop.mean(axis=0)) / np.sqrt(max(len(pop) - 1, 1))
    z = rng.normal(size=(np.shape(x)[0], len(pop)))
    return np.asarray(x, float) + step * (z @ centred)


def repair_reflect(x, lower, upper):
    """Reflect genes that left ``[lower, upper]`` back inside (then clip)."""
    x = np.asarray(x, float)
    lower, upper = check_array(lower, "lower", what="bounds"), check_array(upper, "upper",
                                                                            what="bounds")
    x = np.where(x < lower, 2 * lower - x, x)
    x = np.where(x > upper, 2 * upper - x, x)
    return np.clip(x, lower, upper)


def one_fifth_rule(step, success_rate, target=0.2, factor=0.85):
    """Rechenberg's rule: grow the step when more than 1/5 of tries succeed.

    Returns ``step / factor`` above ``target``, ``step * factor`` below it.

    Examples
    --------
    >>> one_fifth_rule(1.0, 0.5) > 1.0, one_fifth_rule(1.0, 0.0) < 1.0
    (True, True)
    """
    success_rate = check_float(success_rate, "success_rate", minimum=0, maximum=1)
    if success_rate > target:
        return step / factor
    if success_rate < target:
        return step * factor
    return step


#: robocal's GA (evolve): crossover name -> operator (read-only).
CROSSOVERS = MappingProxyType({"blend": cx_blend, "line": cx_line, "sbx": cx_sbx,
                               "uniform": cx_uniform})


def mapped(fitness_one, map=map):
    """Batched ``evaluate`` from a one-individual fitness and any ``map``.

    ``map`` may be ``multiprocessing.Pool().map`` or an executor's ``map``
    to score a generation in parallel.

    Examples
    --------
    >>> ev = mapped(lambda x: float(np.sum(x ** 2)))
    >>> ev(np.ones((2, 3))).tolist()
    [3.0, 3.0]
    """
    if not callable(fitness_one):
        raise ValueError(f"fitness_one: expected a callable individual -> float, "
                         f"got {type(fitness_one).__name__}")

    def evaluate(population):
        return np.fromiter(map(fitness_one, list(population)), float,
                           count=len(population))
    return evaluate
