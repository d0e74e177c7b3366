"""Accuracy reports a user can hand on: distance statistics of predicted against measured positions.

:func:`accuracy_report` summarises position errors ``e_j = predicted_j -
measured_j`` (mm) over N poses: the distance statistics (mean, RMS, 90th
percentile, maximum), the per-axis bias and spread, and two figures in the
style of ISO 9283. ISO 9283 defines positioning accuracy AP as the distance
from the barycentre of repeated attained positions of *one* pose to its
command, and repeatability RP as ``l_mean + 3 S_l`` of the distances ``l`` from
that barycentre; over N *distinct* poses this report applies the same formulas
to the error vectors: ``ap`` is ``|mean(e)|`` (the systematic offset left) and
``rp`` is ``mean(l) + 3 std(l)`` with ``l_j = |e_j - mean(e)|`` (the scatter
around it). Every calibration result has ``result.report(q, measured)``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .._validate import check_array

#: Positions above this magnitude (mm, a million kilometres) are refused as implausible.
PLAUSIBLE_MM = 1e12


@dataclass(frozen=True)
class AccuracyReport:
    """Position-error statistics, mm (see the module docstring).

    Attributes
    ----------
    n : int
        Poses.
    mean, rms, p90, max, std : float
        Of the error distances ``|e_j|``: mean, root mean square, 90th
        percentile, largest, standard deviation.
    bias : tuple of 3 float
        Mean error vector (x, y, z).
    axis_std, axis_rms : tuple of 3 float
        Per-axis standard deviation and root mean square of the errors.
    ap, rp : float
        ISO 9283 style accuracy ``|bias|`` and repeatability-like scatter
        ``mean(l) + 3 std(l)``, ``l_j = |e_j - bias|``.
    mse_mm2 : float
        Mean squared distance (per pose), mm^2; ``mse_mm2 / 3`` is the per-axis MSE.
    """

    n: int
    mean: float
    rms: float
    p90: float
    max: float
    std: float
    bias: tuple
    axis_std: tuple
    axis_rms: tuple
    ap: float
    rp: float
    mse_mm2: float

    def as_dict(self) -> dict:
        """The fields as a plain dict (JSON-ready)."""
        return asdict(self)

    def lines(self, label: str = "") -> list:
        """A short human-readable report, one statistic a line."""
        head = f"{label}: " if label else ""
        return [f"{head}{self.n} poses; distance mean {self.mean:.4f}, RMS {self.rms:.4f}, "
                f"p90 {self.p90:.4f}, max {self.max:.4f} mm",
                "  bias (x, y, z) " + ", ".join(f"{b:+.4f}" for b in self.bias)
                + " mm; per-axis RMS " + ", ".join(f"{v:.4f}" for v in self.axis_rms) + " mm",
                f"  ISO 9283 style: AP {self.ap:.4f} mm, RP {self.rp:.4f} mm"]


def accuracy_report(predicted, measured) -> AccuracyReport:
    """Statistics of ``predicted - measured`` positions, both (N, 3) mm.

    Parameters
    ----------
    predicted, measured : (N, 3) array_like
        Positions in mm (e.g. ``result.predict(q_test)`` and the test
        measurements); N >= 1, finite, same shape.

    Returns
    -------
    AccuracyReport

    Examples
    --------
    >>> r = accuracy_report([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [[3.0, 4.0, 0.0], [0.0, 0.0, 0.0]])
    >>> r.n, r.mean, r.rms, r.max, r.bias
    (2, 2.5, 3.5355339059327378, 5.0, (-1.5, -2.0, 0.0))
    """
    p, m = (check_array(a, name, (None, 3), what="positions", unit="mm", min_rows=1,
                        max_abs=PLAUSIBLE_MM)
            for name, a in (("predicted", predicted), ("measured", measured)))
    if p.shape != m.shape:
        raise ValueError(f"measured: expected the shape of predicted {p.shape}, got {m.shape}")
    e = p - m
    d = np.linalg.norm(e, axis=1)
    bias = e.mean(axis=0)
    spread = np.linalg.norm(e - bias, axis=1)
    return AccuracyReport(
        n=int(len(d)), mean=float(d.mean()), rms=float(np.sqrt(np.mean(d * d))),
        p90=float(np.percentile(d, 90)), max=float(d.max()), std=float(d.std()),
        bias=tuple(float(v) for v in bias), axis_std=tuple(float(v) for v in e.std(axis=0)),
        axis_rms=tuple(float(v) for v in np.sqrt(np.mean(e * e, axis=0))),
        ap=float(np.linalg.norm(bias)), rp=float(spread.mean() + 3 * spread.std()),
        mse_mm2=float(np.mean(d * d)))


def model_report(model, q, measured) -> AccuracyReport:
    """:func:`accuracy_report` of ``model.predict(q)`` against ``measured``: what every
    calibration result's ``report(q, measured)`` returns.

    Parameters
    ----------
    model : calibration result
        Anything with ``predict(q) -> (N, 3)`` mm.
    q : (N, n) array
        Joint angles, rad.
    measured : (N, 3) or (N, 4, 4) array
        Measured positions, mm, or measured poses (their positions are used).

    Examples
    --------
    >>> import robocal
    >>> r = robocal.kr6r900(); q = robocal.sample_joints(r, 20, rng=0)
    >>> res = robocal.calibrate(r, q, r.fk(q)[:, :3, 3], method="lm")
    >>> model_report(res, q, r.fk(q)).max < 1e-6
    True
    """
    m = np.asarray(measured, dtype=float)
    return accuracy_report(model.predict(q), m[:, :3, 3] if m.ndim == 3 else m)
