"""A hybrid that falls back to its geometric stage where nothing helps (the ``"hybrid_cv"`` method).

:func:`fit_hybrid_cv` runs the geometric fit of :func:`robocal.calibration.fit_geometric`
(MDH errors, base and tool jointly, from positions and optionally orientations,
ridge chosen inside the training poses), then decides by k-fold cross-validation
*inside the training poses* how complex a correction on top of it the data
supports: no correction at all, or joint error maps
(:func:`robocal.calibration.fit_joint_map`) with 2 to 96 harmonics. In every fold the whole
chain is refitted on the other folds (geometry, frames and map) and scored by
the position error of the fold left out. The best candidate is used only if its
held-out squared errors are *significantly* below those of the geometric model
alone (paired over the training poses: the mean difference exceeds two standard
errors); otherwise the result is the geometric model itself. Then, on one of
those folds held out (a fifth of the training poses), residual networks
(:func:`robocal.calibration.fit_nn` on what geometry and map leave, sizes
``networks``) are tried against no network by the same paired rule; a network
that wins is retrained on all the training poses. Units: mm, rad.
"""
from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..kinematics.serial import SerialRobot, check_joints
from .fit import TRIM, make_data, trimmed_mean
from .geometric import fit_geometric, refit
from .hybrid import HYBRID_CONFIG
from .joint_maps import JointMap, JointRangeWarning, fit_joint_map
from .nonparametric import MIN_POSES, fit_nn
from .results import ResultContract

#: Harmonics tried by :func:`fit_hybrid_cv` (0: no map, the geometric model alone).
HARMONIC_CANDIDATES = (0, 2, 4, 8, 16, 32, 64, 96)
#: Hidden layers of the residual networks tried on top (none is always a candidate).
NETWORK_CANDIDATES = ((32, 32), (64, 64, 64))
#: Ridge of the joint maps (relative to the mean diagonal of the normal equations).
MAP_RIDGE = 1e-2


@dataclass(frozen=True, eq=False)
class HarmonicsChoice:
    """How :func:`fit_hybrid_cv` chose the map's complexity (inside the training poses).

    Attributes
    ----------
    harmonics : int
        Chosen (0: no map).
    candidates : (K,) int array
    cv_mse : (K,) array
        Held-out score of each candidate over the training poses, mm^2: the trimmed
        mean of the poses' squared errors (:func:`robocal.calibration.fit.trimmed_mean`).
    best : int
        The candidate with the smallest ``cv_mse``.
    significant : bool
        Whether ``best`` beats the geometric model (0) by more than 2 standard
        errors of the paired per-pose difference; if not, ``harmonics`` = 0.
    folds : int
    pose_errors : (N, K) array
        Held-out squared position error of every training pose, mm^2.
    """

    harmonics: int
    candidates: np.ndarray
    cv_mse: np.ndarray
    best: int
    significant: bool
    folds: int
    pose_errors: np.ndarray = field(repr=False)


@dataclass(frozen=True, eq=False)
class NetworkChoice:
    """Whether :func:`fit_hybrid_cv` adds a residual network (decided inside the training poses).

    Attributes
    ----------
    hidden : tuple or None
        The chosen hidden layers (None: no network).
    candidates : tuple of tuples
    holdout_mse : (K + 1,) array
        Trimmed position MSE on the held-out fold, mm^2: no network first, then each
        candidate (trained on the other folds).
    significant : bool
        Whether the best candidate beats no network by more than 2 standard
        errors of the paired per-pose difference on the held-out fold.
    holdout : (M,) int array
        Rows of the training poses held out.
    """

    hidden: tuple | None
    candidates: tuple
    holdout_mse: np.ndarray
    significant: bool
    holdout: np.ndarray = field(repr=False)


@dataclass(frozen=True, eq=False, repr=False)
class MappedCalibrationResult(ResultContract):
    """Outcome of ``calibrate(..., method="hybrid_cv")`` (mm, rad); keeps the result
    contract of :mod:`robocal.calibration.results`.

    Attributes
    ----------
    method : str
        "hybrid_cv".
    robot : SerialRobot
        The geometric stage's calibrated robot in the measuring frame (its
        ``base`` the jointly fitted base, its table the nominal one plus the
        fitted MDH errors, its ``flange`` the flange followed by the fitted tool).
    nominal : SerialRobot
        The nominal table in the same frames as ``robot`` (the geometric
        stage's jointly fitted base and tool): ``robot`` less the MDH errors.
        :meth:`compensate` uses its Jacobian and, by default, its positions as
        the targets.
    parametric : CalibrationResult
        The geometric stage (method "geometric"; its ``nominal`` is this
        ``nominal``).
    joint_map : JointMap or None
        The map on top of it (None when the cross-validation chose none).
    choice : HarmonicsChoice
    history : dict of (1,) arrays
        "train_mse" and "val_mse" (mm^2, per-pose squared distance of the whole
        model's predicted positions, :meth:`predict`; "val_mse" NaN without a
        validation set), "seconds" (wall time of the fit), and
        "geometric_train_mse", "geometric_val_mse" (mm^2, of the geometric
        stage alone).
    seconds : float
        Wall time of the calibration.
    info : dict
        "map_ridge", "n_train", "n_val".
    network : NNCalibrationResult or None
        The residual network on top of geometry and map (None: none chosen).
    network_choice : NetworkChoice or None
    """

    method: str
    robot: SerialRobot
    nominal: SerialRobot
    parametric: object = field(repr=False)
    joint_map: JointMap | None = field(repr=False)
    choice: HarmonicsChoice = field(repr=False)
    history: dict = field(repr=False)
    seconds: float
    info: dict = field(default_factory=dict, repr=False)
    network: object = field(default=None, repr=False)
    network_choice: NetworkChoice | None = field(default=None, repr=False)

    @property
    def harmonics(self) -> int:
        """Harmonics of the map used (0: the geometric model alone)."""
        return 0 if self.joint_map is None else self.joint_map.harmonics

    @property
    def train_mse(self) -> float:
        """Training MSE of the whole model (:meth:`predict`), mm^2."""
        return float(self.history["train_mse"][-1])

    def _flat(self, q):
        q = check_joints(q, self.robot.n_joints)
        return q, q.reshape(-1, self.robot.n_joints)

    def predict_map(self, q) -> np.ndarray:
        """Geometry + joint map, without the network: q (..., n) rad -> (..., 3) mm,
        measuring frame."""
        q, flat = self._flat(q)
        p = self.robot.fk(flat)[:, :3, 3] if self.joint_map is None else \
            self.joint_map.predict(self.robot, flat)
        return p.reshape(q.shape[:-1] + (3,))

    def predict(self, q) -> np.ndarray:
        """Predicted probe positions (geometry + map + network): q (..., n) rad ->
        (..., 3) mm, measuring frame."""
        q, flat = self._flat(q)
        p = self.predict_map(flat)
        if self.network is not None:
            p = p + self.network.predict(flat) - self.robot.fk(flat)[:, :3, 3]
        return p.reshape(q.shape[:-1] + (3,))

    def compensate(self, q_nominal, targets=None, **options) -> np.ndarray:
        """Joint commands (N, n) rad whose predicted positions (:meth:`predict`) reach
        ``targets`` (N, 3) mm in the frame of the measurements (default: where
        :attr:`nominal` puts ``q_nominal``); see :func:`robocal.compensate`."""
        from .compensation import compensate
        return compensate(self, self.nominal, q_nominal, targets, **options)

    def _summary_extra(self) -> dict:
        return {"harmonics": self.harmonics,
                "network": None if self.network is None else list(
                    self.network.info["config"].hidden),
                "geometric_train_mse_mm2": float(self.history["geometric_train_mse"][-1])}


def _fit_map(robot, q, measured, harmonics: int, ridge: float = MAP_RIDGE) -> JointMap:
    """:func:`robocal.calibration.fit_joint_map` with 3 Gauss-Newton steps (q (N, n) rad, measured
    (N, 3) mm); the map records its fitted joint range."""
    return fit_joint_map(robot, q, measured, int(harmonics), ridge, iterations=3)


def _candidates(harmonics) -> np.ndarray:
    h = np.asarray(harmonics)
    if h.ndim != 1 or h.size == 0 or not np.issubdtype(h.dtype, np.integer) or np.any(h < 0):
        raise ValueError(f"harmonics: expected a non-empty list of integers >= 0 (0 = no map), "
                         f"got {harmonics!r}")
    return np.unique(np.append(h, 0))


def choose_harmonics(robot, data, ridge, candidates=HARMONIC_CANDIDATES, folds=5, rng=0,
                     map_ridge=MAP_RIDGE) -> HarmonicsChoice:
    """k-fold cross-validation of the map's harmonics inside the training poses.

    ``robot`` is the robot the geometric stage starts from, ``data`` its
    training data, ``ridge`` the geometric stage's ridge (held fixed in the
    folds). Each fold refits geometry and frames, then every map, on the
    other folds and scores the held-out positions. See
    :class:`HarmonicsChoice` for the rule.
    """
    cand = _candidates(candidates)
    N = len(data.q)
    folds = int(folds)
    if folds < 2 or folds > N:
        raise ValueError(f"folds: expected 2 <= folds <= {N} (training poses), got {folds}")
    ids = np.random.default_rng(rng).permutation(np.arange(N) % folds)
    sq = np.zeros((N, len(cand)))
    for f in range(folds):
        fit_rows, held = np.flatnonzero(ids != f), np.flatnonzero(ids == f)
        part = data.rows(fit_rows)
        end = refit(robot, part, ridge)
        for k, h in enumerate(cand):
            if h == 0:
                p = end.fk(data.q[held])[:, :3, 3]
            else:
                jm = _fit_map(end, part.q, part.position, int(h), map_ridge)
                with warnings.catch_warnings():   # held-out poses just outside the fold's range
                    warnings.simplefilter("ignore", JointRangeWarning)
                    p = jm.predict(end, data.q[held])
            sq[held, k] = np.sum((p - data.position[held]) ** 2, axis=1)
    cv = trimmed_mean(sq, axis=0)
    best = int(np.argmin(cv))
    significant = bool(best != 0 and _paired_better(sq[:, 0], sq[:, best]))
    h = int(cand[best]) if significant else 0
    return HarmonicsChoice(h, cand, cv, int(cand[best]), significant, folds, sq)


def _paired_better(sq_base, sq_new) -> bool:
    """Whether ``sq_new`` is below ``sq_base`` by more than 2 standard errors (paired), the
    poses with the largest differences either way left out (:data:`robocal.calibration.fit.TRIM`):
    one outlier pose cannot make a candidate win."""
    diff = np.asarray(sq_base) - np.asarray(sq_new)
    drop = max(1, int(TRIM * len(diff))) if len(diff) > 3 else 0
    diff = diff[np.argsort(np.abs(diff))][:len(diff) - drop]
    return bool(len(diff) > 1 and diff.mean() > 2.0 * diff.std(ddof=1) / np.sqrt(len(diff)))


def _map_problem(problem, robot, jmap, rows):
    """The calibration problem of the network: rows of the training poses, the map's shift
    taken out of the measurements, the geometric robot as its robot."""
    q = problem.q[rows]
    measured = problem.measured[rows]
    if jmap is not None:
        measured = measured - (jmap.predict(robot, q) - robot.fk(q)[:, :3, 3])
    return dataclasses.replace(problem, robot=robot, q=q, measured=measured, q_val=None,
                               measured_val=None)


def choose_network(problem, data, ridge, harmonics, candidates=NETWORK_CANDIDATES, folds=5,
                   rng=0, map_ridge=MAP_RIDGE, **nn_options) -> NetworkChoice:
    """Hold out one fold of the training poses; fit geometry and map on the others, train each
    candidate network on what they leave, and compare with no network on the held-out fold."""
    cands = tuple(tuple(int(h) for h in c) for c in candidates)
    N = len(data.q)
    ids = np.random.default_rng(rng).permutation(np.arange(N) % int(folds))
    held, rest = np.flatnonzero(ids == 0), np.flatnonzero(ids != 0)
    if not cands or len(rest) < MIN_POSES or len(held) < 2:
        return NetworkChoice(None, cands, np.array([np.nan]), False, held)
    part = data.rows(rest)
    robot = problem.robot
    end = refit(robot, part, ridge)
    jmap = _fit_map(end, part.q, part.position, harmonics, map_ridge) if harmonics else None
    with warnings.catch_warnings():       # held-out poses just outside the fold's range
        warnings.simplefilter("ignore", JointRangeWarning)
        base = end.fk(data.q[held])[:, :3, 3] if jmap is None else jmap.predict(end, data.q[held])
    sq = [np.sum((base - data.position[held]) ** 2, axis=1)]
    sub = _map_problem(problem, end, jmap, rest)
    for k, hidden in enumerate(cands):
        net = fit_nn(sub, rng, inputs="joints", output="residual", config=HYBRID_CONFIG,
                     hidden=hidden, **nn_options)
        p = base + net.predict(data.q[held]) - end.fk(data.q[held])[:, :3, 3]
        sq.append(np.sum((p - data.position[held]) ** 2, axis=1))
    mse = trimmed_mean(np.array(sq), axis=1)
    best = int(np.argmin(mse[1:])) + 1
    significant = _paired_better(sq[0], sq[best])
    return NetworkChoice(cands[best - 1] if significant else None, cands, mse, significant, held)


def fit_hybrid_cv(problem, rng=None, orientation=None, sigma_position=None,
                  sigma_orientation=None, prior="cv", harmonics=HARMONIC_CANDIDATES,
                  folds=5, map_ridge=MAP_RIDGE, networks=NETWORK_CANDIDATES, epochs=None,
                  **geometric) -> MappedCalibrationResult:
    """Geometric fit, then joint maps only as far as cross-validation supports them.

    Parameters
    ----------
    problem : Problem
        Built by :func:`robocal.calibrate` (framed robot with
        ``base=tool="estimate"``), joints (N, n) rad, positions (N, 3) mm.
    rng : seed or numpy Generator
        Assigns the training poses to the folds (default seed 0).
    orientation, sigma_position, sigma_orientation, prior
        Of the geometric stage (:func:`robocal.calibration.fit_geometric`):
        measured rotations (N, 3, 3), standard deviations in mm and rad,
        the ridge toward the nominal table ("cv", "none" or a strength).
    harmonics : sequence of int
        Map sizes tried (0, the geometric model alone, is always among them).
    folds : int
        Folds of the cross-validation of the harmonics (default 5).
    map_ridge : float
        Ridge of the maps (:func:`robocal.calibration.fit_joint_map`).
    networks : sequence of tuples of int
        Hidden layers of the residual networks tried on top of geometry and
        map (:data:`NETWORK_CANDIDATES`; ``()`` for none). Each is trained
        with :data:`robocal.calibration.HYBRID_CONFIG` (inputs: sin/cos of the joints,
        stopped on the plateau of a holdout of its own training poses).
    epochs : int, optional
        Most epochs of those networks (default: the config's).
    **geometric
        Further options of the geometric stage (``ridges``, ``rule``, ...).

    Returns
    -------
    MappedCalibrationResult
        ``choice`` says what was tried and chosen; with ``harmonics == 0`` its
        predictions are exactly the geometric stage's.

    Examples
    --------
    >>> from robocal import ur10, sample_joints, calibrate
    >>> r = ur10(); q = sample_joints(r, 60, rng=0)
    >>> m = r.with_errors(np.full((6, 4), 1e-3)).fk(q)[:, :3, 3]
    >>> res = calibrate(r, q, m, method="hybrid_cv", prior="none", harmonics=[2, 4])
    >>> res.harmonics
    0
    """
    from .results import CalibrationResult
    t0 = time.perf_counter()
    seed = 0 if rng is None else rng
    geo = fit_geometric(problem, seed, orientation, sigma_position, sigma_orientation, prior,
                        **geometric)
    data = make_data(problem.q, problem.measured, orientation,
                     1.0 if sigma_position is None else sigma_position, sigma_orientation)
    choice = choose_harmonics(problem.robot, data, geo.info["ridge"], harmonics, folds, seed,
                              map_ridge)
    jmap = None
    if choice.harmonics:
        jmap = _fit_map(geo.robot, problem.q, problem.measured, choice.harmonics, map_ridge)
    nn_options = {} if epochs is None else {"epochs": int(epochs)}
    net_choice = choose_network(problem, data, geo.info["ridge"], choice.harmonics, networks,
                                folds, seed, map_ridge, **nn_options)
    net = None
    if net_choice.hidden is not None:
        net = fit_nn(_map_problem(problem, geo.robot, jmap, np.arange(len(problem.q))), seed,
                     inputs="joints", output="residual", config=HYBRID_CONFIG,
                     hidden=net_choice.hidden, **nn_options)
    hist = {k: np.asarray(v, dtype=float) for k, v in geo.history.items()}
    nominal = SerialRobot(problem.robot.mdh, np.asarray(geo.info["base"], float),
                          np.asarray(geo.info["tool"], float), problem.robot.limits,
                          problem.robot.joint_sign, problem.robot.name)
    sizes = {"n_train": len(problem.q), "n_val": 0 if problem.q_val is None else len(problem.q_val)}
    parametric = CalibrationResult("geometric", geo.robot, nominal, np.array(geo.errors),
                                   hist, float(hist["seconds"][-1]), problem.ident,
                                   tuple(geo.parameters), {**geo.info, **sizes})
    result = MappedCalibrationResult("hybrid_cv", geo.robot, nominal, parametric, jmap, choice,
                                     {}, 0.0, {"map_ridge": map_ridge, **sizes}, net, net_choice)

    def mse_of(q, target):
        if q is None:
            return float("nan")
        d = result.predict(q) - target
        return float(np.mean(np.sum(d * d, axis=1)))

    seconds = time.perf_counter() - t0
    history = {"train_mse": np.array([mse_of(problem.q, problem.measured)]),
               "val_mse": np.array([mse_of(problem.q_val, problem.measured_val)]),
               "seconds": np.array([seconds]),
               "geometric_train_mse": hist["train_mse"][-1:],
               "geometric_val_mse": hist["val_mse"][-1:]}
    return dataclasses.replace(result, history=history, seconds=seconds)
