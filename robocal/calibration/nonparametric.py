"""Non-parametric calibration: a neural network stands in for the robot.

The ``"nn"`` method of :func:`robocal.calibrate` learns the map from a joint
configuration to the measured flange position without identifying any
geometric parameter. Two choices shape it:

* ``inputs`` -- what the network sees of a configuration ``q``:

  - ``"pose"``: the nominal 6-value pose (x, y, z mm, roll, pitch, yaw rad),
    the paper's input; the angles wrap at +-pi;
  - ``"pose_matrix"``: the nominal position and the first two columns of the
    nominal rotation matrix (9 values, no wrap);
  - ``"joints"``: sin and cos of every joint that moves the flange position;
  - ``"jacobian"``: the nominal identification Jacobian
    d(position)/d(MDH entries) (3 x 4n values): the directions along which
    geometric errors move the flange, so the residual is nearly linear in them.
    It needs the full kinematic model, so a network fed with it is
    *model-informed* (:data:`MODEL_INFORMED`), not non-parametric.

  The first three give the network nothing beyond what the paper's network is
  given (the joints and the nominal pose P_i); ``"joints"`` is the default.

* ``output`` -- what it predicts: ``"pose"`` the measured position ``P_m``
  itself (the paper), or ``"residual"`` the difference ``P_m - P_i`` to the
  nominal model, added back to ``P_i`` when predicting. (It was called
  ``target`` before; ``target`` now means only a goal MSE, the GA's and DE's
  stopping option, and ``targets`` compensation's goal positions.)

The network is :mod:`robocal.nn`'s: by default (:data:`NN_CONFIG`) the
paper's two tanh layers of 50 with a linear output, fitted by full-batch
L-BFGS on the MSE; ``config=robocal.nn.mlp.PAPER_CONFIG`` trains it as the paper
does (MAE, Adam, staircase decay). Either way training stops on the plateau of
a holdout carved from the training poses (``holdout``, ``patience``) and keeps
the best holdout epoch; a validation set given as ``q_val``/``measured_val`` is
only recorded. Units: mm, rad; MSE is the mean over poses of the squared
position distance (mm^2).
"""
from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .. import paper
from ..kinematics.jacobians import joint_jacobian, position_jacobian
from ..kinematics.rotations import pose_to_xyzrpy
from ..kinematics.serial import SerialRobot, check_joints
from ..nn.mlp import LBFGS_CONFIG, NetworkConfig, TrainedNetwork, fit_network, torch_threads
from .compensation import compensate
from .problem import Problem, _mse_mm2
from .results import ResultContract

log = logging.getLogger(__name__)

INPUTS = ("pose", "pose_matrix", "joints", "jacobian")
#: What the network may predict (the ``output`` option and field).
OUTPUTS = ("pose", "residual")
#: The network of the "nn" method unless ``config`` or config fields are given:
#: the paper's 2 x 50 tanh + linear network fitted by full-batch L-BFGS on the
#: MSE, stopped on the plateau of a holdout carved from the training poses
#: (:data:`robocal.nn.mlp.LBFGS_CONFIG`); ``config=robocal.nn.mlp.PAPER_CONFIG`` is the
#: paper's Adam training.
NN_CONFIG = LBFGS_CONFIG
#: Inputs that need the kinematic model beyond the nominal pose P_i the paper's
#: network sees: model-informed, not non-parametric.
MODEL_INFORMED = ("jacobian",)
#: Non-parametric defaults: the network sees the joint values and learns the
#: residual to the nominal pose P_i (what the paper's network is given, no
#: more); ``inputs="pose", output="pose"`` is the paper's mapping P_i -> P_m.
NN_DEFAULTS = MappingProxyType({"inputs": "joints", "output": "residual"})
MIN_POSES = 10


def _choice(name: str, value, valid) -> str:
    if value not in valid:
        raise ValueError(f"{name}: unknown value {value!r}; valid choices are {list(valid)}")
    return value


def position_joints(robot: SerialRobot, q) -> tuple:
    """Indices of the joints that move the flange position at some of ``q`` (N, n) rad.

    A joint whose axis passes through the flange centre at every pose (the
    KR6's axis 6) is left out of the ``"joints"`` inputs.

    >>> from robocal import kr6r900, sample_joints
    >>> position_joints(kr6r900(), sample_joints(kr6r900(), 20, rng=0))
    (0, 1, 2, 3, 4)
    """
    J = joint_jacobian(robot, check_joints(q, robot.n_joints))[..., :3, :]
    moves = np.abs(J).reshape(-1, robot.n_joints).max(axis=0) > 1e-9
    return tuple(int(i) for i in np.flatnonzero(moves))


def nn_features(robot: SerialRobot, q, inputs: str = "jacobian", joints=None) -> np.ndarray:
    """Network inputs for joints ``q`` (N, n) rad (see the module docstring).

    Returns (N, d): d = 6 ("pose", mm and rad), 9 ("pose_matrix", mm and
    unit vectors), 2 * len(joints) ("joints", unitless) or 12 n ("jacobian",
    mm per rad or unitless).

    >>> from robocal import kr6r900
    >>> nn_features(kr6r900(), np.zeros((2, 6)), "pose_matrix").shape
    (2, 9)
    """
    _choice("inputs", inputs, INPUTS)
    q = check_joints(q, robot.n_joints)
    if inputs == "joints":
        sel = q[:, list(range(robot.n_joints) if joints is None else joints)]
        return np.concatenate([np.sin(sel), np.cos(sel)], axis=1)
    if inputs == "jacobian":
        return position_jacobian(robot, q).reshape(len(q), -1)
    T = robot.fk(q)
    if inputs == "pose":
        return pose_to_xyzrpy(T)
    return np.concatenate([T[:, :3, 3], T[:, :3, 0], T[:, :3, 1]], axis=1)


@dataclass(frozen=True, eq=False, repr=False)
class NNCalibrationResult(ResultContract):
    """Outcome of the ``"nn"`` calibration (mm, rad); keeps the result contract of
    :mod:`robocal.calibration.results`.

    Attributes
    ----------
    method : str
        ``"nn"``.
    robot : SerialRobot
        The framed nominal robot the network corrects (a network has no
        calibrated MDH table): with ``output="residual"`` :meth:`predict` is
        ``robot``'s position plus the network's output; it is in the frame of
        the measurements (with the given or estimated frames).
    network : TrainedNetwork
        The trained network with its normalisers (its ``history`` is per
        coordinate, see :class:`robocal.nn.mlp.TrainingHistory`).
    inputs, output : str
        The feature set and what the network predicts (:data:`OUTPUTS`).
    joints : tuple of int
        Joints fed to the ``"joints"`` inputs.
    history : dict of (epochs,) arrays
        "train_mse" (on the rows fitted), "holdout_mse" (on the rows that
        decide the stop) and "val_mse" (on the caller's validation set, NaN
        without one), all mm^2 per pose; "train_loss" (normalised units) and
        "seconds" since the start.
    seconds : float
        Wall time of the calibration.
    info : dict
        Configuration and sizes; "train_mse" the returned network's MSE on all
        the training poses (mm^2 per pose, :attr:`train_mse`).
    """

    method: str
    robot: SerialRobot
    network: TrainedNetwork = field(repr=False)
    inputs: str
    output: str
    joints: tuple
    history: dict = field(repr=False)
    seconds: float
    info: dict = field(default_factory=dict, repr=False)

    @property
    def nominal(self) -> SerialRobot:
        """The framed nominal robot (the same as ``robot``: a network result has no
        calibrated table)."""
        return self.robot

    @property
    def train_mse(self) -> float:
        """MSE of :meth:`predict` on all the training poses (those fitted and those
        held out to stop), mm^2 per pose. Results saved before it was recorded
        (``info["train_mse"]`` missing) give the best epoch's MSE on the fitted rows."""
        if "train_mse" in self.info:
            return float(self.info["train_mse"])
        return float(self.history["train_mse"][self.info.get("best_epoch", -1)])

    @property
    def converged(self) -> bool:
        """True when training stopped on the holdout plateau."""
        return self.info.get("stop_reason") == "plateau"

    def predict(self, q) -> np.ndarray:
        """Predicted measured flange positions: q (..., n) rad -> (..., 3) mm."""
        q = check_joints(q, self.robot.n_joints)
        flat = q.reshape(-1, self.robot.n_joints)
        out = self.network.predict(nn_features(self.robot, flat, self.inputs, self.joints))
        if self.output == "residual":
            out = out + self.robot.fk(flat)[:, :3, 3]
        return out.reshape(q.shape[:-1] + (3,))

    def compensate(self, q_nominal, targets=None, **options) -> np.ndarray:
        """Joint commands (N, n) rad whose predicted positions reach ``targets``.

        See :func:`robocal.compensate`; ``targets`` (N, 3) mm default to the
        positions of ``q_nominal`` on :attr:`nominal` (the framed nominal robot),
        whose Jacobian drives the iteration.
        """
        return compensate(self, self.nominal, q_nominal, targets, **options)

    def _returned_entry(self) -> int:
        return int(self.info.get("best_epoch", -1))

    def _summary_extra(self) -> dict:
        return {"inputs": self.inputs, "output": self.output,
                "epochs": int(len(self.history["train_mse"])),
                "best_epoch": self.info.get("best_epoch"),
                "stop_reason": self.info.get("stop_reason")}


def _config(config, options: dict) -> NetworkConfig:
    fields = {f.name for f in dataclasses.fields(NetworkConfig)}
    unknown = sorted(set(options) - fields)
    if unknown:
        raise ValueError(f"options: unknown option(s) {unknown} for method 'nn'; valid are "
                         f"inputs, output, config, num_threads and {sorted(fields)}")
    base = NN_CONFIG if config is None else config
    if not isinstance(base, NetworkConfig):
        raise ValueError(f"config: expected a NetworkConfig, got {type(base).__name__}")
    return base.replace(**options) if options else base


def train_tracked(x, y, config: NetworkConfig, rng, evaluate) -> tuple:
    """Train the network of ``config`` on ``x`` -> ``y`` (same algorithm and
    stopping rule as :func:`robocal.train_network`) and call ``evaluate(net)``
    after every epoch; returns the :class:`TrainedNetwork` (best holdout epoch's
    weights, its history) and the list of ``evaluate`` results."""
    return fit_network(x, y, config, rng, evaluate)


def _check_size(problem: Problem) -> None:
    if len(problem.q) < MIN_POSES:
        raise ValueError(f"q: the network needs at least {MIN_POSES} training poses, "
                         f"got {len(problem.q)}")


def fit_nn(problem: Problem, rng=None, inputs=NN_DEFAULTS["inputs"],
           output=NN_DEFAULTS["output"], config=None, num_threads=1,
           **options) -> NNCalibrationResult:
    """Train the calibration network on a validated problem (the ``"nn"`` method).

    Parameters
    ----------
    problem : Problem
        Nominal robot, joints (N, n) rad, measured positions (N, 3) mm,
        optional validation set.
    rng : seed or numpy Generator
        Seeds the weights and the batch order (same seed, same numbers).
    inputs : {"jacobian", "joints", "pose_matrix", "pose"}
    output : {"residual", "pose"}
        What the network predicts (:data:`OUTPUTS`).
    config : NetworkConfig, optional
        Defaults to :data:`NN_CONFIG`; ``**options`` override its fields
        (``epochs``, ``hidden``, ``activation``, ``loss``, ``optimizer``, ...).
    num_threads : int
        Torch threads while training.

    Returns
    -------
    NNCalibrationResult
    """
    _choice("inputs", inputs, INPUTS)
    _choice("output", output, OUTPUTS)
    cfg = _config(config, options)
    _check_size(problem)
    robot = problem.robot
    joints = position_joints(robot, problem.q) if inputs == "joints" else ()
    shell = NNCalibrationResult("nn", robot, None, inputs, output, joints, {}, 0.0)
    sets = [(problem.q, problem.measured)]
    if problem.q_val is not None:
        sets.append((problem.q_val, problem.measured_val))
    # per set: features, the offset added to the network output, measured positions
    sets = [(nn_features(robot, qs, inputs, joints),
             robot.fk(qs)[:, :3, 3] if output == "residual" else 0.0, m) for qs, m in sets]
    x, offset, measured = sets[0]
    y = measured - offset
    t0 = time.perf_counter()
    d_out = y.shape[1]

    def evaluate(net):   # the caller's validation set: recorded, never used to stop
        val = (_mse_mm2(net.predict(sets[1][0]) + sets[1][1], sets[1][2]) if len(sets) > 1
               else float("nan"))
        return val, time.perf_counter() - t0

    with torch_threads(num_threads):
        net, records = train_tracked(x, y, cfg, rng, evaluate)
    rec = np.array(records, dtype=float).reshape(-1, 2)
    h = net.history
    # per-coordinate MSE of the network output = per-pose MSE / 3 (the offset is exact)
    history = {"train_mse": d_out * h.train_mse_axis_mm2,
               "holdout_mse": d_out * h.holdout_mse_axis_mm2,
               "val_mse": rec[:, 0], "seconds": rec[:, 1], "train_loss": h.train_loss}
    net = dataclasses.replace(net, history=dataclasses.replace(
        h, val_mse_axis_mm2=rec[:, 0] / d_out))
    info = {"config": cfg, "n_inputs": x.shape[1], "n_train": len(x),
            "n_holdout": h.n_holdout, "best_epoch": h.best_epoch, "stop_reason": h.stop_reason,
            "model_informed": inputs in MODEL_INFORMED,
            "train_mse": _mse_mm2(net.predict(x) + offset, measured)}
    log.debug("nn calibration (%s -> %s): %s, train MSE %.3g mm^2", inputs, output,
              h.stop_reason, info["train_mse"])
    return dataclasses.replace(shell, network=net, history=history,
                               seconds=float(rec[-1, 1]), info=info)


def paper_split(data, n_train: int = paper.SPLIT[0], n_test: int = paper.SPLIT[1], rng=None):
    """The paper's split of a :class:`robocal.Dataset`: (train, test), disjoint, random.

    Raises ``ValueError`` naming ``data`` when it holds fewer than
    ``n_train + n_test`` poses, and ``n_train``/``n_test`` when the training
    set is below the network's minimum or the test set is empty.

    >>> from robocal import kr6r900, make_dataset
    >>> r = kr6r900()
    >>> [len(d) for d in paper_split(make_dataset(r, r, 366, rng=0), rng=1)]
    [315, 51]
    """
    from ..data.simulation import train_test_split
    if int(n_train) < MIN_POSES:
        raise ValueError(f"n_train: the network needs at least {MIN_POSES} training poses, "
                         f"got {n_train}")
    if int(n_test) < 1:
        raise ValueError(f"n_test: expected at least one test pose, got {n_test}")
    if len(data) < n_train + n_test:
        raise ValueError(f"data: {len(data)} poses are too few for a {n_train}/{n_test} "
                         f"split; need {n_train + n_test}")
    return train_test_split(data, int(n_train), int(n_test), rng)
