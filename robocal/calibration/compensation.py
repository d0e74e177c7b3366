"""Compensation, the third step of calibration: commands that land on targets.

A calibration gives a model ``predict(q)`` of where the real flange goes for
joint commands ``q``. To reach a target position ``t`` the controller still
uses the nominal inverse kinematics, which returns ``q_nominal`` with
``nominal.fk(q_nominal) = t``; the real robot then misses by
``predict(q_nominal) - t``. :func:`compensate` corrects the commands by a
Gauss-Newton iteration on the learned map with the *nominal* Jacobian,

    q <- q - J_pos(q)^+ (predict(q) - t)   (+ an orientation step in its null space),

with the position rows ``J_pos`` of the nominal geometric Jacobian; the
second task turns the nominal flange orientation back to the seed's where
the pose allows it, so essentially only the position moves. It works for any model with
``predict`` (parametric or network). Units: mm and rad.
"""
from __future__ import annotations

import logging
import warnings

import numpy as np

from .._validate import bad_rows, check_bool, check_choice, check_float, check_int
from ..kinematics.jacobians import joint_jacobian
from ..kinematics.serial import (
    LIMIT_TOL,
    SerialRobot,
    as_real_array,
    check_joints,
    check_limits,
    check_millimetres,
    check_positions,
)

log = logging.getLogger(__name__)

ORIENTATIONS = ("keep", "free")
SECOND_DAMPING = 0.1  # damping of the orientation task (relative), steps capped at 0.05 rad
#: A compensated target missed by more than this (mm, modelled) warns, or raises with strict=True.
MISS_TOL_MM = 0.01


class CompensationWarning(UserWarning):
    """Compensated commands that miss their targets or leave the joint limits."""


def _targets(robot, q, targets) -> np.ndarray:
    if targets is None:
        return robot.fk(q)[:, :3, 3]
    t = check_positions(targets, len(q), "targets",
                        f"positions ({len(q)}, 3) mm matching q_nominal")
    check_millimetres(robot, q, t, "targets")
    return t


def _tilt(R, R0) -> np.ndarray:
    """Small rotation vector (N, 3) rad taking ``R0`` to ``R`` (world frame)."""
    S = R @ np.swapaxes(R0, -1, -2)
    return 0.5 * np.stack([S[:, 2, 1] - S[:, 1, 2], S[:, 0, 2] - S[:, 2, 0],
                           S[:, 1, 0] - S[:, 0, 1]], axis=-1)


def damped_step(J, rhs, damping: float = 1e-3, max_step: float = np.inf) -> np.ndarray:
    """Damped least-squares solution of ``J dq = rhs`` per row: (N, m, n), (N, m) -> (N, n).

    ``dq = V diag(s / (s^2 + (damping s_max)^2)) U^T rhs``: nearly the
    pseudo-inverse away from singular poses, bounded near them; each row's
    largest joint step is capped at ``max_step`` rad.

    >>> damped_step(np.eye(2)[None], np.array([[1.0, 2.0]]), damping=0.0)
    array([[1., 2.]])
    """
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    lam = damping * s[:, :1]
    dq = np.einsum("nji,nj,nkj,nk->ni", Vt, s / np.maximum(s * s + lam * lam, 1e-300), U, rhs)
    big = np.abs(dq).max(axis=1, keepdims=True)
    return dq * np.minimum(1.0, max_step / np.maximum(big, 1e-300))


def _step(robot, q, R0, err, orientation, damping, max_step) -> np.ndarray:
    """Joint steps (N, n) with the position as the first task.

    "free": the damped minimum-norm solution of ``J_pos dq = err``. "keep"
    adds, inside the null space ``N`` of ``J_pos``, the damped solution of
    ``J_rot N dx = tilt - J_rot dq_pos``, so the orientation is restored
    wherever the pose allows it and the position is never traded for it.
    """
    J = joint_jacobian(robot, q)
    Jp, Jr = J[:, :3], J[:, 3:]
    dq = damped_step(Jp, err, damping, np.inf)
    if orientation == "keep":
        Jp_pinv = np.linalg.pinv(Jp, rcond=1e-10)
        N = np.eye(robot.n_joints) - Jp_pinv @ Jp
        rest = _tilt(robot.fk(q)[:, :3, :3], R0) - np.einsum("nij,nj->ni", Jr, dq)
        dq = dq + np.einsum("nij,nj->ni", N, damped_step(Jr @ N, rest, SECOND_DAMPING, 0.05))
    big = np.abs(dq).max(axis=1, keepdims=True)
    return dq * np.minimum(1.0, max_step / np.maximum(big, 1e-300))


def _check_options(model, robot, orientation, iterations, tol, damping, max_step, miss_tol,
                   strict) -> tuple:
    """Raise ``ValueError`` naming the bad argument of :func:`compensate`."""
    if not callable(getattr(model, "predict", None)):
        raise ValueError(f"model: expected an object with predict(q) -> (N, 3) mm, "
                         f"got {type(model).__name__}")
    if not isinstance(robot, SerialRobot):
        raise ValueError(f"robot: expected a SerialRobot, got {type(robot).__name__}")
    check_choice(orientation, "orientation", ORIENTATIONS)
    return (check_int(iterations, "iterations", minimum=1),
            check_float(tol, "tol", minimum=0, unit="mm"),
            check_float(damping, "damping", minimum=0),
            check_float(max_step, "max_step", minimum=0, strict=True, unit="rad"),
            check_float(miss_tol, "miss_tol", minimum=0, unit="mm"),
            check_bool(strict, "strict"))


def _predict(model, q, shape, k) -> np.ndarray:
    pred = as_real_array(model.predict(q), "model", f"predict(q) -> positions {shape} mm")
    if pred.shape != shape:
        raise ValueError(f"model: predict returned shape {pred.shape}, expected {shape}")
    if not np.isfinite(pred).all():
        raise ValueError(f"model: predict(q) returned NaN/inf positions in rows "
                         f"{bad_rows(pred)} (iteration {k}); the model, not q, is at fault")
    return pred


def _check_result(robot, q, err, miss_tol, strict) -> None:
    """Warn (or raise, ``strict``) for commands outside the limits and missed targets."""
    problems = []
    lim = robot.limits
    outside = np.flatnonzero(~((q >= lim[:, 0] - LIMIT_TOL) & (q <= lim[:, 1] + LIMIT_TOL)).all(axis=1))
    if outside.size:
        problems.append(f"{outside.size} of {len(q)} commands outside the joint limits of "
                        f"{robot.name!r} (rows {outside[:10].tolist()})")
    miss = np.linalg.norm(err, axis=1)
    missed = np.flatnonzero(miss > miss_tol)
    if missed.size:
        problems.append(f"{missed.size} of {len(q)} targets missed by more than {miss_tol:g} mm "
                        f"(largest miss {miss.max():.3g} mm in row {int(np.argmax(miss))}; rows "
                        f"{missed[:10].tolist()}): unreachable or too far from the seeds")
    if problems:
        text = "compensate: " + "; ".join(problems)
        if strict:
            raise ValueError(text)
        warnings.warn(text, CompensationWarning, stacklevel=3)


def compensate(model, robot: SerialRobot, q_nominal, targets=None, iterations: int = 30,
               tol: float = 1e-9, orientation: str = "keep", damping: float = 1e-3,
               max_step: float = 0.2, miss_tol: float = MISS_TOL_MM,
               strict: bool = False) -> np.ndarray:
    """Corrected joint commands whose modelled flange positions reach ``targets``.

    Parameters
    ----------
    model : object with ``predict(q) -> (N, 3)`` mm
        A calibration result (:class:`robocal.CalibrationResult`, the "nn"
        result, ...; each has a ``compensate`` method that passes its own
        ``nominal``) or any map from joints to real flange positions.
    robot : SerialRobot
        Nominal robot in the frame of the model's positions (a result's
        ``nominal``: the nominal table with the frames the result uses), whose
        Jacobian drives the iteration and whose positions are the default targets.
    q_nominal : (N, n) array
        Nominal inverse-kinematics solutions of the targets, rad: the seed,
        and the source of the kept orientation and arm configuration.
    targets : (N, 3) array, optional
        Target flange positions, mm; default ``robot.fk(q_nominal)`` positions.
    iterations : int
        Maximum number of Gauss-Newton steps; with "keep" the first half also
        restore the orientation, the second half correct the position only.
    tol : float
        Stop when every predicted position is within ``tol`` mm of its target.
    orientation : {"keep", "free"}
        "keep" also holds the nominal-model flange orientation of the seed
        (a second task in the null space of the position task); "free" takes
        the minimum-norm joint step on position only.
    damping : float
        Damping of the least-squares step relative to the largest singular
        value of the (scaled) Jacobian; guards poses near a singularity.
    max_step : float
        Largest joint change per iteration, rad.
    miss_tol : float
        A target whose modelled position the returned command misses by more
        than this (mm, default :data:`MISS_TOL_MM`) counts as missed.
    strict : bool
        Raise ``ValueError`` instead of warning for missed targets and
        commands outside the joint limits.

    Returns
    -------
    (N, n) array of joint commands, rad.

    Raises
    ------
    ValueError
        Naming the argument: ``q_nominal`` outside the joint limits (a hint
        when it looks like degrees) or misshaped, bad ``targets`` (NaN rows,
        metres, implausible magnitudes), bad options, a ``model`` whose
        ``predict`` returns the wrong shape or NaN/inf; with ``strict``, the
        failures listed under Warns.

    Warns
    -----
    CompensationWarning
        Commands outside the joint limits (rows named) and targets missed by
        more than ``miss_tol`` mm (how many, the largest miss in mm, rows).

    Examples
    --------
    >>> from robocal import kr6r900, random_errors
    >>> r = kr6r900()
    >>> true = r.with_errors(random_errors(r, rng=0))
    >>> class TrueModel:
    ...     def predict(self, q):
    ...         return true.fk(q)[..., :3, 3]
    >>> q = np.array([[0.1, -1.2, 1.0, 0.3, 0.8, 0.0]])
    >>> q_cmd = compensate(TrueModel(), r, q)
    >>> bool(np.abs(true.fk(q_cmd)[:, :3, 3] - r.fk(q)[:, :3, 3]).max() < 1e-9)
    True
    """
    iterations, tol, damping, max_step, miss_tol, strict = _check_options(
        model, robot, orientation, iterations, tol, damping, max_step, miss_tol, strict)
    q = check_joints(q_nominal, robot.n_joints, "q_nominal")
    if q.ndim != 2 or len(q) == 0:
        raise ValueError(f"q_nominal: expected joints of shape (N, {robot.n_joints}) rad, N >= 1, "
                         f"got shape {q.shape}")
    q = check_limits(robot, q, "q_nominal")
    t = _targets(robot, q, targets)
    q, R0 = q.copy(), robot.fk(q)[:, :3, :3]
    for k in range(iterations):
        err = _predict(model, q, t.shape, k) - t
        if np.abs(err).max(initial=0.0) <= tol:
            break
        # the orientation task runs in the first half only, so the position always converges
        ori = orientation if k < iterations // 2 else "free"
        q -= _step(robot, q, R0, err, ori, damping, max_step)
    else:
        err = _predict(model, q, t.shape, iterations) - t
    log.debug("compensate: %d iterations", k + 1)
    _check_result(robot, q, err, miss_tol, strict)
    return q
