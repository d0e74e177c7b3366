"""The hybrid calibration: a geometric stage, joint error maps and a network on what they leave.

One method, one result type (:class:`HybridCalibrationResult`), two ways to choose
how much goes on top of the geometric stage (``select``):

* ``select="fixed"`` (``method="hybrid"``): the stage is Levenberg-Marquardt on the
  MDH table (:func:`robocal.calibration.fit_lm`, after the base and tool frames
  when ``base=tool="estimate"``); a joint error map with ``harmonics`` harmonics
  (``"auto"``: :func:`robocal.calibration.select_harmonics`; 0: none,
  :mod:`robocal.calibration.joint_maps`) and then one residual network
  (:mod:`robocal.calibration.nonparametric`, inputs ``inputs``) are always fitted.
* ``select="cv"`` (``method="hybrid_cv"``, the name users know): the stage is the
  joint frame + table fit (:func:`robocal.calibration.fit_geometric`); k-fold
  cross-validation *inside the training poses* decides which map, if any, the
  data support (every fold refits geometry, frames and map on the other folds and
  scores the poses left out), and one held-out fold decides whether a residual
  network (sizes ``networks``) helps. A candidate is used only when it beats the
  geometric stage alone on the held-out poses by more than two standard errors of
  the paired per-pose difference, the largest differences left out, *and* its
  median fold score is no worse than the stage's: one outlier pose cannot make
  a candidate win, and the choice is never worse than the stage on the folds.

The prediction is ``P_stage(q) + map shift + network`` in the training frame,
moved by ``frame`` (:func:`robocal.calibration.reregister_base`).
Units: millimetres and radians; MSE in mm^2 per pose.
"""
from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from ..kinematics.serial import SerialRobot, check_joints
from ..nn.mlp import NetworkConfig
from .compensation import compensate
from .fit import TRIM, make_data, trimmed_mean
from .frames import apply_frames
from .geometric import fit_geometric, fit_lm, refit
from .joint_maps import RIDGE, JointMap, JointRangeWarning, fit_joint_map, select_harmonics
from .nonparametric import MIN_POSES, NNCalibrationResult, fit_nn
from .problem import Problem, _mse_mm2
from .results import CalibrationResult, ResultContract

#: Network of the hybrid method unless ``config`` or config fields are given:
#: three tanh layers of 64, Adam with a slow decay, at most 300 epochs, stopped
#: on the plateau of a holdout carved from the training poses (chapter 7
#: measures it on the UR10).
HYBRID_CONFIG = NetworkConfig(hidden=(64, 64, 64), epochs=300, learning_rate=3e-3,
                              decay_steps=5000)
LM_OPTIONS = ("max_nfev", "fix", "sigma_position", "on_worse", "tol")
MAP_OPTIONS = ("harmonics", "ridge")
#: The two ways of choosing the corrections (see the module docstring).
SELECT = ("fixed", "cv")
#: The method names of the one hybrid: ``select`` -> the result's ``method``.
METHOD_OF = MappingProxyType({"fixed": "hybrid", "cv": "hybrid_cv"})
#: Harmonics tried by ``select="cv"`` (0: no map, the geometric model alone).
HARMONIC_CANDIDATES = (0, 2, 4, 8, 16, 32, 64, 96)
#: Hidden layers of the residual networks tried on top (none is always a candidate).
NETWORK_CANDIDATES = ((32, 32), (64, 64, 64))
#: Ridge of the cross-validated joint maps (relative to the mean diagonal of the normal equations).
MAP_RIDGE = 1e-2


@dataclass(frozen=True, eq=False)
class HarmonicsChoice:
    """How ``select="cv"`` chose the map's complexity (inside the training poses).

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
        errors of the paired per-pose difference and its median fold score is no
        worse than the geometric model's; if not, ``harmonics`` = 0.
    folds : int
    pose_errors : (N, K) array
        Held-out squared position error of every training pose, mm^2.
    fold_mse : (folds, K) array or None
        Trimmed held-out MSE of every fold and candidate, mm^2 (None in files
        saved before it was recorded).
    """

    harmonics: int
    candidates: np.ndarray
    cv_mse: np.ndarray
    best: int
    significant: bool
    folds: int
    pose_errors: np.ndarray = field(repr=False)
    fold_mse: np.ndarray | None = field(default=None, repr=False)


@dataclass(frozen=True, eq=False)
class NetworkChoice:
    """Whether ``select="cv"`` adds a residual network (decided inside the training poses).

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
class HybridCalibrationResult(ResultContract):
    """Outcome of the hybrid calibration, ``method="hybrid"`` or ``"hybrid_cv"`` (mm, rad);
    keeps the result contract of :mod:`robocal.calibration.results`.

    Attributes
    ----------
    method : str
        ``"hybrid"`` (fixed choice) or ``"hybrid_cv"`` (cross-validated choice).
    robot : SerialRobot
        The geometric stage's calibrated robot (frames included), in the measurement frame.
    nominal : SerialRobot
        The nominal table in the same frames as ``robot``: ``robot`` less the
        stage's MDH errors. :meth:`compensate` uses its Jacobian and, by default,
        its positions as the targets.
    parametric : CalibrationResult
        The geometric stage (method "lm" for "hybrid", "geometric" for "hybrid_cv").
    network : NNCalibrationResult or None
        The residual network (its ``robot`` is the stage's robot of the training
        frame; its ``predict`` adds the network to that robot's ``fk``); None when
        the cross-validation chose none.
    joint_map : JointMap or None
        The joint error map between the two (None: no map).
    history : dict of 1-D arrays
        "train_mse", "val_mse" (mm^2 per pose), "seconds"; "hybrid": the network's
        epochs ("train_mse" on the rows it fitted, "holdout_mse", "train_loss") and
        "lm_train_mse"; "hybrid_cv": one entry each, of the whole model, and
        "geometric_train_mse", "geometric_val_mse" of the stage alone.
    seconds : float
        Wall time of the calibration.
    info : dict
        "n_train", "n_val", "train_mse" (of :meth:`predict` on all training poses,
        mm^2 per pose); "hybrid": "lm", "nn" (the steps' info), "inputs",
        "harmonics"; "hybrid_cv": "map_ridge".
    frame : (4, 4) array
        Rigid transform from the training measurement frame to this result's
        (identity unless :func:`reregister_base` moved it), mm.
    choice : HarmonicsChoice or None
        What the cross-validation tried and chose for the map (None: fixed choice).
    network_choice : NetworkChoice or None
        What it tried and chose for the network (None: fixed choice).
    """

    method: str
    robot: SerialRobot
    nominal: SerialRobot
    parametric: object = field(repr=False)
    network: NNCalibrationResult | None = field(repr=False)
    joint_map: JointMap | None = field(repr=False)
    history: dict = field(repr=False)
    seconds: float
    info: dict = field(default_factory=dict, repr=False)
    frame: np.ndarray = field(default_factory=lambda: np.eye(4), repr=False)
    choice: HarmonicsChoice | None = field(default=None, repr=False)
    network_choice: NetworkChoice | None = field(default=None, repr=False)

    @property
    def harmonics(self) -> int:
        """Harmonics of the map used (0: none)."""
        return 0 if self.joint_map is None else self.joint_map.harmonics

    @property
    def train_mse(self) -> float:
        """MSE of :meth:`predict` on all the training poses, mm^2 per pose (results saved
        before it was recorded in ``info``: the last "train_mse" of the history)."""
        if "train_mse" in self.info:
            return float(self.info["train_mse"])
        return float(self.history["train_mse"][-1])

    def _stage_robot(self) -> SerialRobot:
        """The stage's robot in the training frame (the corrections ride on it)."""
        if self.network is not None:
            return self.network.robot
        if np.array_equal(self.frame, np.eye(4)):
            return self.robot
        return apply_frames(self.robot, np.linalg.inv(self.frame), np.zeros(3))

    def _map_shift(self, flat) -> np.ndarray:
        """What the joint map adds to the stage's robot, (N, 3) mm, training frame."""
        if self.joint_map is None:
            return np.zeros((len(flat), 3))
        stage = self._stage_robot()
        return self.joint_map.predict(stage, flat) - stage.fk(flat)[:, :3, 3]

    def _training(self, flat, network=True) -> np.ndarray:
        """Stage + map (+ network) in the training frame, (N, 3) mm."""
        base = self.network.predict(flat) if network and self.network is not None else \
            self._stage_robot().fk(flat)[:, :3, 3]
        return base + self._map_shift(flat)

    def _moved(self, p, shape) -> np.ndarray:
        return (p @ self.frame[:3, :3].T + self.frame[:3, 3]).reshape(shape + (3,))

    def residual(self, q) -> np.ndarray:
        """Joint map + network correction of the stage's model, q (..., n) rad -> (..., 3) mm,
        in this frame."""
        q = check_joints(q, self.robot.n_joints)
        flat = q.reshape(-1, self.robot.n_joints)
        r = (self._training(flat) - self._stage_robot().fk(flat)[:, :3, 3]) @ self.frame[:3, :3].T
        return r.reshape(q.shape[:-1] + (3,))

    def predict_map(self, q) -> np.ndarray:
        """Stage + joint map, without the network: q (..., n) rad -> (..., 3) mm, this frame."""
        q = check_joints(q, self.robot.n_joints)
        return self._moved(self._training(q.reshape(-1, self.robot.n_joints), False),
                           q.shape[:-1])

    def predict(self, q) -> np.ndarray:
        """Stage + joint map + network: q (..., n) rad -> (..., 3) mm, this frame."""
        q = check_joints(q, self.robot.n_joints)
        return self._moved(self._training(q.reshape(-1, self.robot.n_joints)), q.shape[:-1])

    def compensate(self, q_nominal, targets=None, **options) -> np.ndarray:
        """Joint commands (N, n) rad whose predicted positions (:meth:`predict`) reach
        ``targets`` (N, 3) mm in the frame of the measurements (default: where
        :attr:`nominal` puts ``q_nominal``); see :func:`robocal.compensate`."""
        return compensate(self, self.nominal, q_nominal, targets, **options)

    def _returned_entry(self) -> int:
        return int(self.info.get("nn", {}).get("best_epoch", -1))

    def _summary_extra(self) -> dict:
        net = self.network
        return {"harmonics": self.harmonics,
                "network": None if net is None else list(net.info["config"].hidden),
                "epochs": 0 if net is None else int(len(net.history["train_mse"])),
                "stage": self.parametric.method,
                "stage_train_mse_mm2": float(self.parametric.train_mse)}


#: The name of the one result type in files of earlier versions and in user code.
MappedCalibrationResult = HybridCalibrationResult


def _split_options(options: dict) -> tuple:
    lm = {k: options.pop(k) for k in LM_OPTIONS if k in options}
    jm = {k: options.pop(k) for k in MAP_OPTIONS if k in options}
    return lm, jm, options


def _joint_map(problem: Problem, robot: SerialRobot, harmonics="auto", ridge=RIDGE):
    """Fit the joint map on the LM robot; the problem with the map's shift taken out."""
    if isinstance(harmonics, str) and harmonics == "auto":
        harmonics = select_harmonics(robot, problem.q, problem.measured, ridge=ridge)
    if harmonics == 0:
        return None, dataclasses.replace(problem, robot=robot)
    jmap = fit_joint_map(robot, problem.q, problem.measured, harmonics, ridge)
    val = {} if problem.q_val is None else {
        "measured_val": problem.measured_val - _shift(jmap, robot, problem.q_val)}
    return jmap, dataclasses.replace(problem, robot=robot,
                                     measured=problem.measured - _shift(jmap, robot, problem.q),
                                     **val)


def _shift(jmap, robot, q) -> np.ndarray:
    """What ``jmap`` adds to ``robot``'s positions at ``q`` (N, 3) mm (zero without a map)."""
    if jmap is None:
        return np.zeros((len(q), 3))
    return jmap.predict(robot, q) - robot.fk(q)[:, :3, 3]


def _sizes(problem) -> dict:
    return {"n_train": len(problem.q), "n_val": 0 if problem.q_val is None else len(problem.q_val)}


def _finish(result: HybridCalibrationResult, problem: Problem) -> HybridCalibrationResult:
    """The result with its training MSE (of :meth:`predict`, all training poses) in ``info``."""
    return dataclasses.replace(result, info={
        **result.info, "train_mse": _mse_mm2(result.predict(problem.q), problem.measured)})


def fit_hybrid(problem: Problem, rng=None, inputs="joints", config=None, num_threads=1,
               select="fixed", **options) -> HybridCalibrationResult:
    """Geometric stage, joint map and residual network: the hybrid method.

    Parameters
    ----------
    problem : Problem
        Robot (framed when the frames were estimated), joints (N, n) rad,
        measured positions (N, 3) mm, optional validation set.
    rng : seed or numpy Generator
        Seeds the network (LM is deterministic) and, with ``select="cv"``, the folds;
        same seed, same numbers.
    inputs : {"joints", "jacobian", "pose_matrix", "pose"}
        Network inputs (:func:`robocal.calibration.nn_features`, of the stage's robot).
    config : NetworkConfig, optional
        Defaults to :data:`HYBRID_CONFIG`; ``**options`` override its fields.
        ``max_nfev``, ``fix``, ``sigma_position``, ``on_worse`` and ``tol`` go to the LM
        step; ``harmonics`` (default ``"auto"``: :func:`robocal.calibration.select_harmonics`;
        0 = no map) and ``ridge`` to :func:`robocal.calibration.fit_joint_map`.
    num_threads : int
        Torch threads while training.
    select : {"fixed", "cv"}
        "fixed": the above. "cv": :func:`fit_hybrid_cv` with ``**options`` (``inputs``,
        ``config`` and ``num_threads`` must stay at their defaults).

    Returns
    -------
    HybridCalibrationResult
    """
    if select not in SELECT:
        raise ValueError(f"select: expected one of {list(SELECT)}, got {select!r}")
    if select == "cv":
        if inputs != "joints" or config is not None or num_threads != 1:
            raise ValueError("inputs, config, num_threads: not options of select='cv' (its "
                             "networks use sin/cos of the joints and HYBRID_CONFIG)")
        return fit_hybrid_cv(problem, rng, **options)
    t0 = time.perf_counter()
    lm_opts, map_opts, nn_opts = _split_options(dict(options))
    fit = fit_lm(problem, None, **lm_opts)
    hist = {k: np.asarray(v, dtype=float) for k, v in fit.history.items()}
    parametric = CalibrationResult("lm", problem.robot.with_errors(fit.errors), problem.robot,
                                   np.array(fit.errors), hist, time.perf_counter() - t0,
                                   problem.ident, tuple(fit.parameters), dict(fit.info))
    jmap, lm_problem = _joint_map(problem, parametric.robot, **map_opts)
    net = fit_nn(lm_problem, rng, inputs=inputs, output="residual",
                 config=HYBRID_CONFIG if config is None else config,
                 num_threads=num_threads, **nn_opts)
    history = dict(net.history)
    history["lm_train_mse"] = np.array([parametric.train_mse])
    info = {"lm": parametric.info, "nn": net.info, "inputs": inputs,
            "harmonics": 0 if jmap is None else jmap.harmonics, **_sizes(problem)}
    return _finish(HybridCalibrationResult("hybrid", parametric.robot, problem.robot, parametric,
                                           net, jmap, history, time.perf_counter() - t0, info),
                   problem)


# --------------------------------------------------------------------------- select="cv"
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


def _held_out(robot, q, jmap) -> np.ndarray:
    """Positions of held-out poses (joints just outside the fold's range do not warn)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JointRangeWarning)
        return robot.fk(q)[:, :3, 3] if jmap is None else jmap.predict(robot, q)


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
            jm = None if h == 0 else _fit_map(end, part.q, part.position, int(h), map_ridge)
            p = _held_out(end, data.q[held], jm)
            sq[held, k] = np.sum((p - data.position[held]) ** 2, axis=1)
    fold_mse = np.array([trimmed_mean(sq[ids == f], axis=0) for f in range(folds)])
    cv = trimmed_mean(sq, axis=0)
    best = int(np.argmin(cv))
    significant = bool(best != 0 and _paired_better(sq[:, 0], sq[:, best])
                       and np.median(fold_mse[:, best]) <= np.median(fold_mse[:, 0]))
    h = int(cand[best]) if significant else 0
    return HarmonicsChoice(h, cand, cv, int(cand[best]), significant, folds, sq, fold_mse)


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
    return dataclasses.replace(problem, robot=robot, q=q,
                               measured=problem.measured[rows] - _shift(jmap, robot, q),
                               q_val=None, measured_val=None)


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
    end = refit(problem.robot, part, ridge)
    jmap = _fit_map(end, part.q, part.position, harmonics, map_ridge) if harmonics else None
    base = _held_out(end, data.q[held], jmap)
    sq = [np.sum((base - data.position[held]) ** 2, axis=1)]
    sub = _map_problem(problem, end, jmap, rest)
    for hidden in cands:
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
                  **geometric) -> HybridCalibrationResult:
    """The hybrid with the cross-validated choice (``fit_hybrid(select="cv")``,
    ``method="hybrid_cv"``): geometric fit, then maps and a network only as far as
    cross-validation inside the training poses supports them.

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
    HybridCalibrationResult
        ``choice`` and ``network_choice`` say what was tried and chosen; with
        ``harmonics == 0`` and no network its predictions are exactly the
        geometric stage's.

    Examples
    --------
    >>> from robocal import ur10, sample_joints, calibrate
    >>> r = ur10(); q = sample_joints(r, 60, rng=0)
    >>> m = r.with_errors(np.full((6, 4), 1e-3)).fk(q)[:, :3, 3]
    >>> res = calibrate(r, q, m, method="hybrid_cv", prior="none", harmonics=[2, 4])
    >>> res.harmonics, res.method, type(res).__name__
    (0, 'hybrid_cv', 'HybridCalibrationResult')
    """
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
    sizes = _sizes(problem)
    parametric = CalibrationResult("geometric", geo.robot, nominal, np.array(geo.errors),
                                   hist, float(hist["seconds"][-1]), problem.ident,
                                   tuple(geo.parameters), {**geo.info, **sizes})
    result = HybridCalibrationResult("hybrid_cv", geo.robot, nominal, parametric, net, jmap, {},
                                     0.0, {"map_ridge": map_ridge, **sizes}, choice=choice,
                                     network_choice=net_choice)

    def mse_of(q, target):
        return float("nan") if q is None else _mse_mm2(result.predict(q), target)

    seconds = time.perf_counter() - t0
    history = {"train_mse": np.array([mse_of(problem.q, problem.measured)]),
               "val_mse": np.array([mse_of(problem.q_val, problem.measured_val)]),
               "seconds": np.array([seconds]),
               "geometric_train_mse": hist["train_mse"][-1:],
               "geometric_val_mse": hist["val_mse"][-1:]}
    return _finish(dataclasses.replace(result, history=history, seconds=seconds), problem)
