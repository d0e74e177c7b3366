"""Hybrid calibration: a geometric model plus a network on what it leaves.

The ``"hybrid"`` method of :func:`robocal.calibrate` first identifies the MDH
table errors by Levenberg-Marquardt (:func:`robocal.calibration.fit_lm`,
after the base and tool frames when ``base=tool="estimate"``), then fits a
joint error map to what LM leaves (:mod:`robocal.calibration.joint_maps`: each joint's
angle error as a Fourier series of its own angle; ``harmonics=0`` skips it),
then trains the network of :mod:`robocal.calibration.nonparametric` on the rest:
``P_m - P_map(q)``. The prediction is ``P_map(q) + net(q)`` in the measurement
frame, with ``P_map(q) = P_LM(q + dq(q))``. The network inputs default to
sin/cos of the joints that move the flange (``inputs="joints"``), the best of
the feature sets on the real UR10.

:func:`robocal.calibration.reregister_base` (in :mod:`robocal.calibration.registration`)
moves a finished calibration into a new measurement frame.
Units: millimetres and radians; MSE in mm^2.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from ..kinematics.serial import SerialRobot, check_joints
from ..nn.mlp import NetworkConfig
from .compensation import compensate
from .geometric import fit_lm
from .joint_maps import RIDGE, JointMap, fit_joint_map, select_harmonics
from .nonparametric import NNCalibrationResult, fit_nn
from .problem import Problem, _mse_mm2
from .results import ResultContract

#: Network of the hybrid method unless ``config`` or config fields are given:
#: three tanh layers of 64, Adam with a slow decay, at most 300 epochs, stopped
#: on the plateau of a holdout carved from the training poses (chapter 7
#: measures it on the UR10).
HYBRID_CONFIG = NetworkConfig(hidden=(64, 64, 64), epochs=300, learning_rate=3e-3,
                              decay_steps=5000)
LM_OPTIONS = ("max_nfev", "fix", "sigma_position", "on_worse", "tol")
MAP_OPTIONS = ("harmonics", "ridge")


@dataclass(frozen=True, eq=False, repr=False)
class HybridCalibrationResult(ResultContract):
    """Outcome of the ``"hybrid"`` calibration (mm, rad); keeps the result contract
    of :mod:`robocal.calibration.results`.

    Attributes
    ----------
    method : str
        ``"hybrid"``.
    robot : SerialRobot
        The LM-calibrated robot (frames included), in the measurement frame.
    nominal : SerialRobot
        The robot the LM step started from, in the frame of the measurements
        (the framed nominal robot when the frames were given or estimated):
        ``robot`` less the LM errors.
    parametric : CalibrationResult
        The LM step's result.
    network : NNCalibrationResult
        The residual network (its ``robot`` is the LM robot of the training
        frame; its ``predict`` adds the network to that robot's ``fk``).
    joint_map : JointMap or None
        The joint error map between the two steps (None with ``harmonics=0``).
    frame : (4, 4) array
        Rigid transform from the training measurement frame to this result's
        (identity unless :func:`reregister_base` moved it), mm.
    history : dict of (epochs,) arrays
        The network's "train_mse" (on the rows it fitted), "holdout_mse",
        "val_mse" (of the hybrid prediction), all mm^2 per pose, "train_loss",
        "seconds"; "lm_train_mse" the LM step's final MSE (mm^2 per pose).
    seconds : float
        Wall time of the calibration.
    info : dict
        "lm", "nn" (the steps' info), "inputs", "harmonics", "n_train", "n_val",
        "train_mse" (of :meth:`predict` on all training poses, mm^2 per pose).
    """

    method: str
    robot: SerialRobot
    nominal: SerialRobot
    parametric: object = field(repr=False)
    network: NNCalibrationResult = field(repr=False)
    joint_map: JointMap | None = field(repr=False)
    frame: np.ndarray = field(repr=False)
    history: dict = field(repr=False)
    seconds: float
    info: dict = field(default_factory=dict, repr=False)

    @property
    def train_mse(self) -> float:
        """MSE of :meth:`predict` on all the training poses, mm^2 per pose (results saved
        before it was recorded, without ``info["train_mse"]``: the network's last epoch
        on the rows it fitted)."""
        if "train_mse" in self.info:
            return float(self.info["train_mse"])
        return float(self.history["train_mse"][-1])

    def _map_shift(self, flat) -> np.ndarray:
        """What the joint map adds to the LM robot, (N, 3) mm, training frame."""
        if self.joint_map is None:
            return np.zeros((len(flat), 3))
        lm = self.network.robot
        return self.joint_map.predict(lm, flat) - lm.fk(flat)[:, :3, 3]

    def residual(self, q) -> np.ndarray:
        """Joint map + network correction of the LM model, q (..., n) rad -> (..., 3) mm,
        in this frame."""
        q = check_joints(q, self.robot.n_joints)
        flat = q.reshape(-1, self.robot.n_joints)
        lm = self.network.robot.fk(flat)[:, :3, 3]
        r = (self.network.predict(flat) - lm + self._map_shift(flat)) @ self.frame[:3, :3].T
        return r.reshape(q.shape[:-1] + (3,))

    def predict_map(self, q) -> np.ndarray:
        """LM + joint map, without the network: q (..., n) rad -> (..., 3) mm, this frame."""
        q = check_joints(q, self.robot.n_joints)
        flat = q.reshape(-1, self.robot.n_joints)
        p = self.network.robot.fk(flat)[:, :3, 3] + self._map_shift(flat)
        p = p @ self.frame[:3, :3].T + self.frame[:3, 3]
        return p.reshape(q.shape[:-1] + (3,))

    def predict(self, q) -> np.ndarray:
        """LM prediction + joint map + network: q (..., n) rad -> (..., 3) mm."""
        q = check_joints(q, self.robot.n_joints)
        flat = q.reshape(-1, self.robot.n_joints)
        p = self.network.predict(flat) + self._map_shift(flat)
        p = p @ self.frame[:3, :3].T + self.frame[:3, 3]
        return p.reshape(q.shape[:-1] + (3,))

    def compensate(self, q_nominal, targets=None, **options) -> np.ndarray:
        """Joint commands (N, n) rad whose predicted positions reach ``targets``
        (N, 3) mm in the frame of the measurements (default: where :attr:`nominal`
        puts ``q_nominal``); see :func:`robocal.compensate`."""
        return compensate(self, self.nominal, q_nominal, targets, **options)

    def _returned_entry(self) -> int:
        return int(self.info.get("nn", {}).get("best_epoch", -1))

    def _summary_extra(self) -> dict:
        return {"harmonics": int(self.info.get("harmonics", 0)),
                "lm_train_mse_mm2": float(self.parametric.train_mse),
                "epochs": int(len(self.network.history["train_mse"]))}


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

    def shift(q):
        return jmap.predict(robot, q) - robot.fk(q)[:, :3, 3]

    val = {} if problem.q_val is None else {
        "measured_val": problem.measured_val - shift(problem.q_val)}
    return jmap, dataclasses.replace(problem, robot=robot,
                                     measured=problem.measured - shift(problem.q), **val)


def _parametric(problem: Problem, fit, seconds: float):
    from .results import CalibrationResult
    hist = {k: np.asarray(v, dtype=float) for k, v in fit.history.items()}
    return CalibrationResult("lm", problem.robot.with_errors(fit.errors), problem.robot,
                             np.array(fit.errors), hist, seconds, problem.ident,
                             tuple(fit.parameters), dict(fit.info))


def fit_hybrid(problem: Problem, rng=None, inputs="joints", config=None, num_threads=1,
               **options) -> HybridCalibrationResult:
    """LM on the MDH table, then a network on the LM residual (the ``"hybrid"`` method).

    Parameters
    ----------
    problem : Problem
        Robot (framed when the frames were estimated), joints (N, n) rad,
        measured positions (N, 3) mm, optional validation set.
    rng : seed or numpy Generator
        Seeds the network (LM is deterministic); same seed, same numbers.
    inputs : {"joints", "jacobian", "pose_matrix", "pose"}
        Network inputs (:func:`robocal.calibration.nn_features`, of the LM robot).
    config : NetworkConfig, optional
        Defaults to :data:`HYBRID_CONFIG`; ``**options`` override its fields.
        ``max_nfev``, ``fix``, ``sigma_position`` and ``on_worse`` go to the LM step; ``harmonics``
        (default ``"auto"``: :func:`robocal.calibration.select_harmonics`; 0 = no map) and
        ``ridge`` to :func:`robocal.calibration.fit_joint_map`.
    num_threads : int
        Torch threads while training.

    Returns
    -------
    HybridCalibrationResult
    """
    t0 = time.perf_counter()
    lm_opts, map_opts, nn_opts = _split_options(dict(options))
    fit = fit_lm(problem, None, **lm_opts)
    parametric = _parametric(problem, fit, time.perf_counter() - t0)
    jmap, lm_problem = _joint_map(problem, parametric.robot, **map_opts)
    net = fit_nn(lm_problem, rng, inputs=inputs, output="residual",
                 config=HYBRID_CONFIG if config is None else config,
                 num_threads=num_threads, **nn_opts)
    history = dict(net.history)
    history["lm_train_mse"] = np.array([parametric.train_mse])
    info = {"lm": parametric.info, "nn": net.info, "inputs": inputs,
            "harmonics": 0 if jmap is None else jmap.harmonics, "n_train": len(problem.q),
            "n_val": 0 if problem.q_val is None else len(problem.q_val)}
    result = HybridCalibrationResult("hybrid", parametric.robot, problem.robot, parametric, net,
                                     jmap, np.eye(4), history, time.perf_counter() - t0, info)
    return dataclasses.replace(result, info={
        **info, "train_mse": _mse_mm2(result.predict(problem.q), problem.measured)})
