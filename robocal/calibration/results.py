"""The result of :func:`robocal.calibrate` for the geometric methods, and the
flange-position errors every result reports.

Units: millimetres and radians; MSE in mm^2 per pose.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validate import check_array
from ..kinematics.serial import SerialRobot
from .frames import _with_frames, apply_frames
from .identification import Identifiability
from .problem import mse


class UndeterminedWarning(UserWarning):
    """The data cannot determine everything the fit claims (rank-deficient poses)."""


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """Outcome of :func:`calibrate` (mm, rad).

    Attributes
    ----------
    method : str
    robot : SerialRobot
        The calibrated robot (nominal table + ``errors``; for "frames" the
        nominal table with re-estimated base and tool frames).
    nominal : SerialRobot
        The robot that was passed in (unchanged).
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
        Method details (generations, stop reason, nfev, ...).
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

    def report(self, q, measured):
        """Accuracy of this model on poses ``q`` (N, n) rad against ``measured``
        (N, 3) mm positions or (N, 4, 4) poses: :func:`robocal.calibration.report.model_report`."""
        from .report import model_report
        return model_report(self, q, measured)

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

    @property
    def framed_nominal(self) -> SerialRobot:
        """The nominal table in the frame of the measurements: ``nominal`` with the
        estimated (``info["frames"]``) or given (``info["frames_given"]``) base and
        tool frames; ``nominal`` itself when none were used. For "geometric", which
        refits base and tool jointly with the table, the nominal table with *those*
        frames (``info["base"]``, ``info["tool"]``: the same frames as ``robot``), so
        that ``robot`` and ``framed_nominal`` differ by ``errors`` alone."""
        if self.method == "geometric" and "base" in self.info and "tool" in self.info:
            r = self.nominal
            return SerialRobot(r.mdh, np.asarray(self.info["base"], float),
                               np.asarray(self.info["tool"], float), r.limits, r.joint_sign,
                               r.name)
        frames = self.info.get("frames")
        if frames is not None:
            return apply_frames(self.nominal, frames.base, frames.tool)
        given = self.info.get("frames_given")
        if given is not None:
            return _with_frames(self.nominal, given["base"], given["tool"])
        return self.nominal

    def compensate(self, q_nominal, targets=None, **options) -> np.ndarray:
        """Joint commands (N, n) rad that make this model land on ``targets``
        (N, 3) mm in the frame of the measurements (default: where the framed
        nominal model puts ``q_nominal``, :attr:`framed_nominal`); see
        :func:`robocal.compensate`."""
        from .compensation import compensate
        return compensate(self, self.framed_nominal, q_nominal, targets, **options)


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
    m = mse(p, q)
    return {"mse": m, "mse_axis": m / 3, "rms": float(np.sqrt(m)), "mean": float(np.mean(d))}
