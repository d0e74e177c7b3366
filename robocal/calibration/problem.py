"""The parametric calibration methods behind :func:`robocal.calibrate`.

Each method takes a validated :class:`Problem` (nominal robot, training
joints and measured flange positions, optional validation set) and returns a
:class:`Fit`: the identified MDH error table and a per-iteration history.
Units: millimetres and radians; MSE in mm^2 (mean over poses of the squared
flange position distance).

* ``lm``, ``geometric`` -- the one least-squares fit, :mod:`robocal.calibration.fit`
  (its methods in :mod:`robocal.calibration.geometric`).
* ``ga``  -- the genetic algorithm of :mod:`robocal.ga`, a whole population
  scored by one batched forward-kinematics call.
* ``de``  -- ``scipy.optimize.differential_evolution`` on the same objective.

The two population methods search, by default, the *identifiable
coordinates*: the error table is ``errors = M @ z`` where the columns of
``M`` are the identifiable directions of the (bound-scaled) Jacobian at the
nominal robot divided by their singular values, so every gene moves the
positions about equally; building ``M`` needs the identification Jacobian.
``encoding="raw"`` searches the 4n table errors directly inside the bounds
box: the paper's genes, though not the paper's GA (that is
:func:`robocal.ga.evolve_paper`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import differential_evolution

from .._validate import check_array, check_int
from ..ga import algorithm as ga
from ..kinematics.jacobians import position_jacobian
from ..kinematics.serial import SerialRobot, error_names, fk_tables_positions
from .identification import Identifiability


@dataclass(frozen=True, eq=False)
class Problem:
    """A validated calibration problem (mm, rad)."""

    robot: SerialRobot
    q: np.ndarray                  # (N, n) rad
    measured: np.ndarray           # (N, 3) mm, measured flange positions
    ident: Identifiability
    q_val: np.ndarray | None = None
    measured_val: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Fit:
    """What a method returns: errors (n, 4), history lists, names, extras.

    ``robot`` is the calibrated robot when it is more than the nominal table
    plus ``errors`` (e.g. re-estimated base and tool frames); None means
    ``problem.robot.with_errors(errors)``.
    """

    errors: np.ndarray
    history: dict
    parameters: tuple
    info: dict = field(default_factory=dict)
    robot: SerialRobot | None = None


def mse_mm2(predicted, measured) -> float:
    """Mean squared position error, mm^2 per pose: mean over poses of ``|p - m|^2``.

    The MSE of every calibration result (``train_mse``, ``history["val_mse"]``) is this
    one; :func:`robocal.nn.mse_axis_mm2` is the per-coordinate mean (a third of it for
    3-D positions), as Keras computes it.

    Parameters
    ----------
    predicted, measured : (..., 3) arrays
        Flange positions, mm; equal shapes (never broadcast).

    >>> mse_mm2(np.zeros((2, 3)), np.array([[1.0, 0, 0], [0, 0, 3.0]]))
    5.0
    """
    p = check_array(predicted, "predicted", (..., 3), what="positions", unit="mm")
    m = check_array(measured, "measured", (..., 3), what="positions", unit="mm")
    if p.shape != m.shape:
        raise ValueError(f"predicted, measured: expected equal shapes (..., 3) mm, got "
                         f"{p.shape}, {m.shape}")
    return _mse_mm2(p, m)


def _mse_mm2(predicted, measured) -> float:
    """:func:`mse_mm2` without the checks, for arrays the caller has checked or built
    (a diverged network's NaN predictions give NaN, not an error)."""
    d = np.asarray(predicted, float) - np.asarray(measured, float)
    return float(np.mean(np.sum(d * d, axis=-1)))


def population_mse(robot, errors, q, measured) -> np.ndarray:
    """Training MSE (mm^2) of every error table of a population.

    errors (P, n, 4) rad/mm, q (N, n) rad, measured (N, 3) mm -> (P,).
    """
    pos = fk_tables_positions(robot, robot.mdh + errors, q)
    d = pos - measured
    return np.einsum("pnk,pnk->p", d, d) / len(q)


def _val_mse(problem, errors) -> float:
    """Validation MSE (mm^2) of one error table, NaN without a validation set."""
    if problem.q_val is None:
        return float("nan")
    return float(population_mse(problem.robot, errors[None], problem.q_val,
                                problem.measured_val)[0])


# --------------------------------------------------------------------------- encodings
def bounds_table(robot, bounds=(0.02, 2.0)):
    """Lower and upper error tables (n, 4) from ``bounds``.

    ``bounds`` is either ``(angle_rad, length_mm)`` for the symmetric box
    ``+-angle`` on alpha and theta and ``+-length`` on a and d (default
    +-0.02 rad, +-2 mm), or an array (2, n, 4) of lower and upper tables.
    """
    b = np.asarray(bounds, float)
    n = robot.n_joints
    if b.shape == (2,):
        half = np.tile([b[0], b[1], b[0], b[1]], (n, 1))
        lower, upper = -half, half
    elif b.shape == (2, n, 4):
        lower, upper = b
    else:
        raise ValueError(f"bounds: expected (angle rad, length mm) or an array (2, {n}, 4) "
                         f"of lower/upper error tables, got shape {b.shape}")
    if not np.all(np.isfinite(b)) or not np.all(upper > lower):
        raise ValueError("bounds: need finite bounds with upper > lower for every parameter")
    return lower, upper


@dataclass(frozen=True, eq=False)
class Encoding:
    """Genes <-> error tables: ``errors = centre + genes @ matrix.T``."""

    name: str
    matrix: np.ndarray   # (4n, genes)
    centre: np.ndarray   # (4n,)
    lower: np.ndarray    # (genes,)
    upper: np.ndarray    # (genes,)

    def decode(self, genes) -> np.ndarray:
        """Genes (P, genes) -> error tables (P, n, 4)."""
        flat = self.centre + np.asarray(genes, float) @ self.matrix.T
        return flat.reshape(len(flat), -1, 4)


def make_encoding(problem: Problem, bounds=(0.02, 2.0), encoding="identifiable") -> Encoding:
    """Raw table errors, or bound-scaled whitened identifiable coordinates."""
    lower, upper = (t.ravel() for t in bounds_table(problem.robot, bounds))
    centre, half = (upper + lower) / 2, (upper - lower) / 2
    if encoding == "raw":
        return Encoding("raw", np.eye(centre.size), np.zeros_like(centre), lower, upper)
    if encoding != "identifiable":
        raise ValueError(f"encoding: expected 'identifiable' or 'raw', got {encoding!r}")
    J = position_jacobian(problem.robot, problem.q).reshape(-1, centre.size)
    _, s, vt = np.linalg.svd(J * half / np.sqrt(len(problem.q)), full_matrices=False)
    r = problem.ident.rank
    v, s = vt[:r].T, s[:r]
    reach = s * np.abs(v).sum(axis=0)   # |z_k| over the bounds box
    return Encoding("identifiable", half[:, None] * v / s, centre, -reach, reach)


def _decoded_names(enc: Encoding, robot) -> tuple:
    if enc.name == "raw":
        return tuple(error_names(robot.n_joints))
    return tuple(f"z{k + 1}" for k in range(enc.matrix.shape[1]))


def _objective(problem, enc):
    def evaluate(genes):
        return population_mse(problem.robot, enc.decode(genes), problem.q, problem.measured)
    return evaluate


# --------------------------------------------------------------------------- ga
def fit_ga(problem: Problem, rng=None, bounds=(0.02, 2.0), encoding="identifiable",
           **options) -> Fit:
    """The genetic algorithm; ``options`` are :class:`robocal.GAOptions` fields."""
    enc = make_encoding(problem, bounds, encoding)
    monitor = None
    if problem.q_val is not None:
        def monitor(best):
            return _val_mse(problem, enc.decode(best[None])[0])
    res = ga.evolve(_objective(problem, enc), enc.lower, enc.upper, rng=rng,
                    monitor=monitor, **options)
    h = res.history
    hist = {"train_mse": h["best"], "val_mse": h.get("monitor", np.full(len(h["best"]), np.nan)),
            "seconds": h["seconds"], "mean_mse": h["mean"], "step": h["step"]}
    return Fit(enc.decode(res.best[None])[0], hist, _decoded_names(enc, problem.robot),
               {"generations": res.generations, "evaluations": res.evaluations,
                "stop_reason": res.stop_reason, "encoding": enc.name, "genes": res.best})


# --------------------------------------------------------------------------- de
def run_de(evaluate, enc: Encoding, rng, callback, maxiter=1000, popsize=15, tol=0.01,
           polish=False, **options):
    """scipy's differential evolution on the population objective ``evaluate``
    ((pop, genes) -> (pop,)) inside ``enc``'s bounds: vectorised, deferred updating;
    ``callback(intermediate_result)`` raises StopIteration to stop. Returns scipy's result."""
    def func(x):
        return evaluate(x.T) if x.ndim == 2 else evaluate(x[None])[0]

    return differential_evolution(func, list(zip(enc.lower, enc.upper)),
                                  rng=np.random.default_rng(rng), maxiter=maxiter,
                                  popsize=popsize, tol=tol, polish=polish, callback=callback,
                                  vectorized=True, updating="deferred", **options)


def fit_de(problem: Problem, rng=None, bounds=(0.02, 2.0), encoding="identifiable",
           max_seconds=None, target=None, maxiter=1000, popsize=15, tol=0.01,
           polish=False, **options) -> Fit:
    """``scipy.optimize.differential_evolution``, vectorised, same objective as ``ga``.

    ``max_seconds`` and ``target`` stop it from the callback; other
    ``options`` go to scipy (strategy, mutation, recombination, ...).
    """
    maxiter = check_int(maxiter, "maxiter", minimum=1)
    popsize = check_int(popsize, "popsize", minimum=1)
    enc = make_encoding(problem, bounds, encoding)
    evaluate = _objective(problem, enc)
    hist = {"train_mse": [], "val_mse": [], "seconds": []}
    t0 = time.perf_counter()

    def callback(intermediate_result):
        hist["train_mse"].append(float(intermediate_result.fun))
        hist["val_mse"].append(_val_mse(problem, enc.decode(intermediate_result.x[None])[0]))
        hist["seconds"].append(time.perf_counter() - t0)
        if target is not None and intermediate_result.fun <= target:
            raise StopIteration
        if max_seconds is not None and hist["seconds"][-1] >= max_seconds:
            raise StopIteration

    sol = run_de(evaluate, enc, rng, callback, maxiter, popsize, tol, polish, **options)
    return Fit(enc.decode(sol.x[None])[0], hist, _decoded_names(enc, problem.robot),
               {"generations": len(hist["train_mse"]), "nfev": int(sol.nfev),
                "message": str(sol.message), "encoding": enc.name})
