"""The result of :func:`robocal.calibrate` for the geometric methods, the
contract every calibration result keeps, and the flange-position errors every
result reports.

The result contract
-------------------
Every method of :data:`robocal.METHODS` returns a frozen dataclass
(:class:`CalibrationResult` for lm, ga, de, frames and geometric;
:class:`robocal.NNCalibrationResult`, :class:`robocal.HybridCalibrationResult` for
both choices of the hybrid) that answers the same questions the
same way, in the frame of the measurements (positions mm, joints rad):

* ``predict(q)``: (N, n) rad -> (N, 3) mm, where the model puts the measured point;
* ``compensate(q, targets=None)``: commands (N, n) rad whose ``predict`` lands
  on ``targets`` (N, 3) mm, by default on ``nominal``'s positions at ``q`` (where
  the commands were meant to go); see :func:`robocal.compensate`;
* ``robot``: the calibrated robot, framed (its ``fk`` is in the measuring frame);
  for the network, which has no table, the framed nominal robot it corrects;
* ``nominal``: the nominal MDH table in the frames the result uses (given,
  estimated or fitted): ``robot`` less the identified table errors;
* ``history``: a dict of 1-D arrays with at least "train_mse" and "val_mse"
  (mm^2 per pose, NaN without a validation set) and "seconds";
* ``train_mse``: mm^2 per pose of ``predict`` on the training poses;
* ``summary()``: a dict of plain values; ``repr``: one short line;
* :func:`robocal.save_result` / :func:`robocal.load_result` round trip.

Units: millimetres and radians; MSE in mm^2 per pose.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validate import check_array
from ..kinematics.serial import SerialRobot
from .frames import _with_frames, apply_frames
from .identification import Identifiability
from .problem import _mse_mm2


class UndeterminedWarning(UserWarning):
    """The data cannot determine everything the fit claims (rank-deficient poses)."""


class ResultContract:
    """What every calibration result shares: ``summary()``, a one-line ``repr``, ``report``.

    Mixed into the result dataclasses (declared with ``repr=False``); a result
    provides ``method``, ``robot``, ``nominal``, ``history``, ``seconds``,
    ``info``, ``train_mse`` and ``predict``.

    Examples
    --------
    >>> from robocal import ur10, sample_joints, calibrate
    >>> r = ur10(); q = sample_joints(r, 30, rng=0)
    >>> res = calibrate(r, q, r.fk(q)[:, :3, 3])
    >>> s = res.summary()
    >>> s["method"], s["n_train"], round(s["train_mse_mm2"], 6), len(repr(res)) < 300
    ('lm', 30, 0.0, True)
    """

    def _summary_extra(self) -> dict:
        return {}

    def _returned_entry(self) -> int:
        """Index of the ``history`` entry that describes the returned model (the last)."""
        return -1

    def summary(self) -> dict:
        """Plain values that describe the result (no arrays).

        Keys: "method", "type", "robot" (name), "n_joints", "n_train" (training
        poses, None where the result does not know), "train_mse_mm2" and
        "val_mse_mm2" (mm^2 per pose, NaN without a validation set),
        "train_rms_mm", "seconds", "frames" ("none", "given", "estimated" or
        "fitted"), and method-specific entries.
        """
        val = self.history.get("val_mse") if isinstance(self.history, dict) else None
        val = float(np.asarray(val, float)[self._returned_entry()]) \
            if val is not None and len(val) else float("nan")
        train = float(self.train_mse)
        n = self.info.get("n_train") if isinstance(self.info, dict) else None
        out = {"method": self.method, "type": type(self).__name__, "robot": self.robot.name,
               "n_joints": int(self.robot.n_joints),
               "n_train": None if n is None else int(n),
               "train_mse_mm2": train, "val_mse_mm2": val,
               "train_rms_mm": float(np.sqrt(train)), "seconds": float(self.seconds),
               "frames": _frames_kind(self)}
        out.update(self._summary_extra())
        return out

    def __repr__(self) -> str:
        try:
            s = self.summary()
        except (AttributeError, KeyError, IndexError, TypeError, ValueError):
            # a result still being built (an empty history): name what is there
            return f"{type(self).__name__}(method={getattr(self, 'method', None)!r})"
        n = "?" if s["n_train"] is None else s["n_train"]
        return (f"{s['type']}(method={s['method']!r}, robot={s['robot']!r}, poses={n}, "
                f"train_mse_mm2={s['train_mse_mm2']:.4g}, frames={s['frames']!r}, "
                f"seconds={s['seconds']:.3g})")

    def to_dict(self) -> dict:
        """JSON values, as a result file stores them (:mod:`robocal.calibration.persistence`)."""
        from .persistence import to_dict
        return to_dict(self)

    @classmethod
    def from_dict(cls, d: dict, where: str = "result"):
        """Inverse of :meth:`to_dict`, each field checked once; ``ValueError`` naming the
        field path (from ``where``) of what is wrong."""
        from .persistence import from_dict
        return from_dict(d, where, cls.__name__)

    def report(self, q, measured):
        """Accuracy of this model on poses ``q`` (N, n) rad against ``measured``
        (N, 3) mm positions or (N, 4, 4) poses: :func:`robocal.calibration.report.model_report`."""
        from .report import model_report
        return model_report(self, q, measured)


def _frames_kind(result) -> str:
    """"none", "given", "estimated" or "fitted": where the result's frames come from."""
    if result.method in ("frames", "geometric", "hybrid_cv"):
        return "fitted"
    info = dict(result.info) if isinstance(result.info, dict) else {}
    part = getattr(result, "parametric", None)
    if part is not None and isinstance(part.info, dict):
        info = {**part.info, **info}
    if "frames" in info:
        return "estimated"
    if "frames_given" in info:
        return "given"
    return "none"


@dataclass(frozen=True, eq=False, repr=False)
class CalibrationResult(ResultContract):
    """Outcome of :func:`calibrate` (mm, rad); keeps the result contract of
    :mod:`robocal.calibration.results`.

    Attributes
    ----------
    method : str
    robot : SerialRobot
        The calibrated robot in the frame of the measurements (nominal table +
        ``errors`` in the given or estimated frames; for "frames" the nominal
        table with the fitted base and tool frames; for "geometric" with its
        jointly fitted ones).
    nominal : SerialRobot
        The nominal table in the same frames as ``robot``: ``robot`` less
        ``errors`` (for "frames", ``robot`` itself). Compensation's default
        targets are its positions. (It was the unframed robot passed in before
        result-file version 3; such files are converted when loaded.)
    errors : (n, 4) ndarray
        Identified MDH table errors (rad for alpha/theta, mm for a/d).
    history : dict of (iterations,) arrays
        "train_mse" (mm^2) per iteration or generation, "val_mse" (NaN
        without a validation set), "seconds" since the start, and
        method-specific extras.
    seconds : float
        Wall time of the whole calibration.
    identifiability : Identifiability
        Rank, null directions and identified combinations for the training
        poses (``.combinations``, ``.free``).
    parameters : tuple of str
        What the method fitted: the ``free`` error names (lm), the table
        errors ("raw" encoding) or identifiable coordinates z1.. (ga, de).
    info : dict
        Method details (generations, stop reason, nfev, ...); "n_train" and
        "n_val" the numbers of poses.

    Examples
    --------
    >>> from robocal import ur10, sample_joints, calibrate
    >>> r = ur10(); q = sample_joints(r, 30, rng=0)
    >>> res = calibrate(r, q, r.fk(q)[:, :3, 3])
    >>> res.summary()["n_train"], res.summary()["frames"]
    (30, 'none')
    """

    method: str
    robot: SerialRobot
    nominal: SerialRobot
    errors: np.ndarray
    history: dict = field(repr=False)
    seconds: float
    identifiability: Identifiability = field(repr=False)
    parameters: tuple = ()
    info: dict = field(default_factory=dict, repr=False)

    def predict(self, q) -> np.ndarray:
        """Calibrated flange positions: q (..., n) rad -> (..., 3) mm."""
        return self.robot.fk(q)[..., :3, 3]

    @property
    def train_mse(self) -> float:
        """Final training MSE, mm^2."""
        return float(self.history["train_mse"][-1])

    @property
    def combinations(self) -> dict:
        """Identified parameter combinations (free name -> what it absorbs)."""
        return dict(self.identifiability.combinations)

    def compensate(self, q_nominal, targets=None, **options) -> np.ndarray:
        """Joint commands (N, n) rad that make this model land on ``targets``
        (N, 3) mm in the frame of the measurements (default: where
        :attr:`nominal` puts ``q_nominal``), driven by ``nominal``'s Jacobian; see
        :func:`robocal.compensate`."""
        from .compensation import compensate
        return compensate(self, self.nominal, q_nominal, targets, **options)

    def _summary_extra(self) -> dict:
        return {"parameters": len(self.parameters)}


def legacy_framed_nominal(result: CalibrationResult) -> SerialRobot:
    """What ``framed_nominal`` was for a result whose ``nominal`` is the unframed robot
    passed in (files saved before format version 3): ``nominal`` with the estimated
    (``info["frames"]``) or given (``info["frames_given"]``) frames, for "geometric"
    with its jointly fitted ``info["base"]``, ``info["tool"]``."""
    r, info = result.nominal, result.info
    if result.method == "geometric" and "base" in info and "tool" in info:
        return SerialRobot(r.mdh, np.asarray(info["base"], float),
                           np.asarray(info["tool"], float), r.limits, r.joint_sign, r.name)
    frames = info.get("frames")
    if frames is not None:
        return apply_frames(r, frames.base, frames.tool)
    given = info.get("frames_given")
    if given is not None:
        return _with_frames(r, given["base"], given["tool"])
    return r


def position_errors(predicted, measured) -> dict:
    """Error measures of predicted against measured flange positions (..., 3) mm.

    * ``mse`` -- mean over poses of the squared distance, mm^2;
    * ``mse_axis`` -- mean over poses *and* x, y, z of the squared
      difference (``mse / 3``, what MATLAB's ``mse``/``immse`` give), mm^2;
    * ``rms`` -- root of ``mse``, mm;  ``mean`` -- mean distance, mm.

    >>> position_errors(np.zeros((1, 3)), np.array([[3.0, 4.0, 0.0]]))
    {'mse': 25.0, 'mse_axis': 8.333333333333334, 'rms': 5.0, 'mean': 5.0}
    """
    p = check_array(predicted, "predicted", (..., 3), what="positions", unit="mm")
    q = check_array(measured, "measured", (..., 3), what="positions", unit="mm")
    if p.shape != q.shape:     # never broadcast (N, 3) against (3,) or (N, 1)
        raise ValueError(f"predicted, measured: expected positions of equal shapes (..., 3) mm, "
                         f"got {p.shape} and {q.shape} (no broadcasting)")
    if p.size == 0:
        raise ValueError("predicted, measured: expected at least one position, got none")
    d = np.linalg.norm(p - q, axis=-1)
    m = _mse_mm2(p, q)
    return {"mse": m, "mse_axis": m / 3, "rms": float(np.sqrt(m)), "mean": float(np.mean(d))}
