"""Checks after a fit: a residual far above the measuring noise, and its likely causes.

A fit always returns *something*; when the data and the model do not belong
together (joints in radians read as degrees, two joint columns or two axes
swapped, positions in metres, data of another robot) it returns a model that
misses by hundreds of millimetres. :func:`check_fit` compares the residual
with the tracker's noise and with a fit of the base and tool frames alone,
and tries those mistakes one by one on a frames-only fit: a mistake whose
undoing brings the residual down by a factor of five or more is named.

>>> from robocal import kr6r900, sample_joints
>>> r = kr6r900(); q = sample_joints(r, 40, rng=0)
>>> check_fit(r, q, r.fk(q)[:, :3, 3], 0.0).ok
True
"""
from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass

import numpy as np

#: The tracker's position noise, mm per axis: the median of the tracker's own standard
#: deviations in series B-D of the ipa-robot-accuracy UR10 data (0.006-0.013 mm).
SIGMA_POSITION_MM = 0.01
#: Its orientation noise, rad (same source: 0.0017-0.0035 deg).
SIGMA_ORIENTATION_RAD = float(np.deg2rad(0.0025))
#: A residual (RMS distance, mm) above which a fit is refused: a geometric calibration
#: of an industrial arm leaves well under one millimetre.
MAX_RMS_MM = 5.0
_ROWS = 200          # rows the cause search uses (evenly spread)
__all__ = ["check_fit", "FitCheck", "frames_only_rms", "likely_causes", "MAX_RMS_MM",
           "ResidualWarning", "rms", "SIGMA_ORIENTATION_RAD", "SIGMA_POSITION_MM"]


class ResidualWarning(UserWarning):
    """A fit whose residual is far above the measuring noise (the data and the model disagree)."""


def rms(d) -> float:
    """RMS of the distances of the rows of ``d`` (N, 3), mm."""
    d = np.asarray(d, float)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=-1))))


def frames_only_rms(robot, q, measured) -> float:
    """RMS residual (mm) of the best base and tool frames for the nominal ``robot``."""
    from .calibration import estimate_frames
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return float(estimate_frames(robot, q, measured).rms)
        except (ValueError, np.linalg.LinAlgError):
            return float("inf")


def _alternatives(robot, q, measured, unit, robots):
    n = q.shape[1]
    if unit == "deg":
        yield "the joint columns look like radians: --unit rad", robot, np.rad2deg(q), measured
    elif unit == "rad":
        yield "the joint columns look like degrees: --unit deg", robot, np.deg2rad(q), measured
    for joints, names in ((True, [f"q{i + 1}" for i in range(n)]), (False, "xyz")):
        for i, j in itertools.combinations(range(len(names)), 2):
            p = np.arange(len(names))
            p[[i, j]] = p[[j, i]]
            yield (f"{'joint' if joints else 'position'} columns {names[i]} and {names[j]} "
                   "swapped: exchange their names in the header",
                   robot, *((q[:, p], measured) if joints else (q, measured[:, p])))
    yield "positions in metres: x, y, z must be millimetres", robot, q, measured * 1000.0
    for name, other in robots.items():
        if other.n_joints == n and other.name != robot.name:
            yield f"data of another robot: --robot {name}", other, q, measured


@dataclass(frozen=True)
class FitCheck:
    """What :func:`check_fit` found (mm): the fit's and a frames-only fit's RMS residual,
    the noise and the limit, and the likely causes as (hint, RMS once undone)."""

    rms: float
    frames_rms: float
    sigma: float
    limit: float
    causes: tuple = ()

    @property
    def ok(self) -> bool:
        return self.rms <= self.limit

    def message(self) -> str:
        head = (f"the fit leaves {self.rms:.3g} mm RMS, {self.rms / self.sigma:.3g} times the "
                f"tracker's noise ({self.sigma:g} mm) and above the {self.limit:g} mm limit "
                f"(a fit of the base and tool frames alone leaves {self.frames_rms:.3g} mm)")
        if not self.causes:
            return head + ("; the data and the model disagree: check --robot, --unit, the "
                           "column order, the axes and that positions are in mm")
        return head + "; likely: " + "; or ".join(
            f"{hint} ({r:.3g} mm RMS once undone)" for hint, r in self.causes)


def likely_causes(robot, q, measured, unit=None, robots=None, factor=5.0) -> tuple:
    """(hint, RMS mm) of the mistakes whose undoing cuts a frames-only fit's residual
    by ``factor`` or more, best first (see the module docstring)."""
    from .kinematics.robot_file import BUILT_IN
    robots = {k: f() for k, f in BUILT_IN.items()} if robots is None else robots
    rows = np.unique(np.linspace(0, len(q) - 1, min(len(q), _ROWS)).astype(int))
    q, measured = np.asarray(q, float)[rows], np.asarray(measured, float)[rows]
    here = frames_only_rms(robot, q, measured)
    found = [(hint, frames_only_rms(r, qq, m))
             for hint, r, qq, m in _alternatives(robot, q, measured, unit, robots)]
    found = [c for c in found if c[1] * factor <= here]
    axes = [c for c in found if c[0].startswith("position columns")]
    if len(axes) > 1:     # a mirror image: any one swap undoes it, so say which are candidates
        pairs = " or ".join(h.split()[2] + "/" + h.split()[4].rstrip(":") for h, _ in axes)
        found = [c for c in found if c not in axes] + [(
            f"two position columns swapped ({pairs}: the positions are a mirror image, which "
            "swap the fit cannot tell): check the order of x, y, z", min(r for _, r in axes))]
    return tuple(sorted(found, key=lambda c: c[1]))


def check_fit(robot, q, measured, fit_rms, sigma=SIGMA_POSITION_MM, limit=MAX_RMS_MM,
              unit=None, robots=None, warn=False) -> FitCheck:
    """Check a fit's residual ``fit_rms`` (mm RMS) of ``robot`` on ``q`` (rad), ``measured`` (mm).

    Parameters
    ----------
    robot : SerialRobot
        The nominal robot the fit started from.
    sigma, limit : float
        The measuring noise (mm per axis) and the largest acceptable RMS (mm).
    unit : {"rad", "deg"}, optional
        The joint unit the file was read with (tries the other one).
    robots : dict name -> SerialRobot, optional
        Other robots to try (default the built-in ones).
    warn : bool
        Also warn with :class:`ResidualWarning` when the residual is above ``limit``.
    """
    if not (np.isfinite(sigma) and sigma > 0 and np.isfinite(limit) and limit > 0):
        raise ValueError(f"sigma, limit: expected numbers > 0 (mm), got {sigma!r}, {limit!r}")
    fit_rms = float(fit_rms) if np.isfinite(fit_rms) else float("inf")
    if fit_rms <= limit:
        return FitCheck(fit_rms, float("nan"), sigma, limit)
    check = FitCheck(fit_rms, frames_only_rms(robot, q, measured), sigma, limit,
                     likely_causes(robot, q, measured, unit, robots))
    if warn:
        warnings.warn(check.message(), ResidualWarning, stacklevel=2)
    return check
