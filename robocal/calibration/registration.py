"""Move a finished calibration to a new set-up: base *and* tool re-registered.

:func:`robocal.calibration.reregister_base` fits only the rigid transform of the measuring
frame (6 numbers). When the probe was also mounted again, its offset in the
flange frame changed too; :func:`reregister_frames` fits both on a few poses of
the new set-up -- the base (3 rotation + 3 translation) and the probe position
in the flange frame (3), 9 numbers -- and keeps everything else the calibration
identified (the MDH errors, the joint maps, the network). Units: mm and rad.
"""
from __future__ import annotations

import dataclasses
import warnings

import numpy as np
from scipy.optimize import least_squares

from .._validate import check_int
from ..kinematics.serial import SerialRobot
from .frames import (
    FRAME_COND_LIMIT,
    UndeterminedFramesWarning,
    _jacobian,
    _unpack,
    apply_frames,
    check_registration,
    check_registration_fit,
    initial_frames,
    kabsch,
    probe_positions,
)
from .hybrid import HybridCalibrationResult

#: The parameters :func:`reregister_frames` fits, in its order.
REGISTRATION_PARAMETERS = ("base_rx", "base_ry", "base_rz", "base_x", "base_y", "base_z",
                           "tool_x", "tool_y", "tool_z")


def _flange_poses(result, q) -> np.ndarray:
    """(K, 4, 4): the model's probe position (training frame) with its flange rotation."""
    if isinstance(result, HybridCalibrationResult):
        qq = q if result.joint_map is None else q + result.joint_map.offsets(q)
        T = result._stage_robot().fk(qq)
        T[:, :3, 3] = result._training(q)
        return T
    return result.robot.fk(q)


def reregister_frames(result, q, measured, max_nfev: int = 100):
    """Re-fit the base frame and the probe position of a calibration on new poses.

    The model's prediction ``p(q)`` and its flange rotation ``R_F(q)`` are kept;
    the new measurements are ``m = R_B (p(q) + R_F(q) t) + b_B`` with the new
    base ``(R_B, b_B)`` (6 numbers) and a probe shift ``t`` in the flange frame
    (3 numbers), fitted by least squares (start: Kabsch alternated with the
    linear solve for ``t``).

    Parameters
    ----------
    result : CalibrationResult or HybridCalibrationResult
        A calibration in its own training frame (a hybrid: the one
        ``calibrate(method="hybrid")`` returned, not one already moved by
        :func:`robocal.calibration.reregister_base`).
    q : (K, n) array
        Joints of the registration poses, rad; K >= 4 and varied enough in
        orientation to fix the probe shift.
    measured : (K, 3) array
        Their measured positions in the new frame, mm.
    max_nfev : int
        Most evaluations of the least-squares refinement.

    Returns
    -------
    The same type as ``result``, predicting in the new frame with the shifted
    probe; ``info["registration"]`` (a ``CalibrationResult``) or the hybrid's
    ``info["registration"]`` holds ``base`` (4, 4), ``tool_shift`` (3,) mm and
    the registration ``rms`` (mm). A hybrid's joint map and network are kept
    as they are (its ``parametric`` step stays in the training frame).

    Examples
    --------
    >>> from robocal import ur10, calibrate, sample_joints
    >>> r = ur10(); q = sample_joints(r, 40, rng=0)
    >>> res = calibrate(r, q, r.fk(q)[:, :3, 3], method="lm")
    >>> T = np.eye(4); T[:3, 3] = [10.0, 0, 0]
    >>> new = r.fk(q) @ np.r_[0.0, 0, 5.0, 1.0]              # probe 5 mm along the flange z
    >>> moved = reregister_frames(res, q[:8], new[:8, :3] + [10.0, 0, 0])
    >>> bool(np.abs(moved.predict(q) - new[:, :3] - [10.0, 0, 0]).max() < 1e-6)
    True
    """
    if not hasattr(result, "predict") or not hasattr(result, "robot"):
        raise ValueError(f"result: expected a calibration result, got {type(result).__name__}")
    max_nfev = check_int(max_nfev, "max_nfev", minimum=1)
    if isinstance(result, HybridCalibrationResult) and not np.allclose(result.frame, np.eye(4)):
        raise ValueError("result: this hybrid was already moved (reregister_base); pass the "
                         "result calibrate returned")
    if result.method in ("nn",):
        raise ValueError("result: a pure network has no flange frame to shift the probe in")
    n = result.robot.n_joints
    q, m = check_registration(result, q, measured)      # limits, shapes, unit (as reregister_base)
    if len(q) < 4:
        raise ValueError(f"q, measured: expected (K >= 4, {n}) rad and (K, 3) mm, got q of "
                         f"shape {q.shape}")
    flange = _flange_poses(result, q)
    base0, tool0 = initial_frames(flange, m)
    R0 = base0[:3, :3]

    def residual(x):
        base, tool = _unpack(x, R0)
        return (probe_positions(flange, base, tool) - m).ravel()

    sol = least_squares(residual, np.concatenate([np.zeros(3), base0[:3, 3], tool0]),
                        jac=lambda x: _jacobian(x, R0, flange), method="lm",
                        max_nfev=max_nfev)
    base, shift = _unpack(sol.x, R0)
    J = sol.jac / np.where(np.linalg.norm(sol.jac, axis=0) > 0, np.linalg.norm(sol.jac, axis=0), 1)
    s = np.linalg.svd(J, compute_uv=False)
    if s[-1] <= s[0] / FRAME_COND_LIMIT:
        warnings.warn(f"q: the {len(q)} registration poses do not determine the base and the "
                      f"probe shift (condition number {s[0] / max(s[-1], 1e-300):.3g}); vary "
                      "the flange orientation", UndeterminedFramesWarning, stacklevel=2)
    predicted = probe_positions(flange, np.eye(4), shift)
    check_registration_fit(base, predicted, m)          # the same limit as reregister_base
    rms = float(np.sqrt(np.mean(np.sum(sol.fun.reshape(-1, 3) ** 2, axis=1))))
    reg = {"base": base, "tool_shift": shift, "rms": rms, "n": int(len(q)),
           "parameters": REGISTRATION_PARAMETERS}
    if isinstance(result, HybridCalibrationResult):
        shifted = apply_frames(result._stage_robot(), np.eye(4), shift)
        net = None if result.network is None else dataclasses.replace(result.network,
                                                                      robot=shifted)
        return dataclasses.replace(result, robot=apply_frames(shifted, base, np.zeros(3)),
                                   nominal=apply_frames(result.nominal, base, shift),
                                   network=net, frame=base,
                                   info={**result.info, "registration": reg})
    # nominal moves with robot (the result contract: the same frames, compensation's targets)
    return dataclasses.replace(result, robot=apply_frames(result.robot, base, shift),
                               nominal=apply_frames(result.nominal, base, shift),
                               info={**result.info, "registration": reg})


def reregister_base(result, q, measured):
    """Move a calibration into a new measurement frame from a few measured points.

    A rigid transform ``T`` (Kabsch) maps the result's predictions at ``q``
    onto ``measured``; the identified geometry (and network) are kept. For a
    :class:`HybridCalibrationResult` the network's residual turns with ``T``;
    for a :class:`robocal.CalibrationResult` the robot's base is ``T @ base``.
    Either way ``nominal`` moves with it (``T @ nominal.base``), so compensation's
    default targets are in the new frame too.

    Parameters
    ----------
    result : HybridCalibrationResult or CalibrationResult
    q : (K, n) array
        Joints of the registration points, rad, K >= 3 not all collinear.
    measured : (K, 3) array
        Their measured positions in the new frame, mm.

    Returns
    -------
    The same type as ``result``, predicting in the new frame.

    Raises
    ------
    ValueError
        Joints outside the limits (degrees hinted), fewer than 3 points,
        collinear points, implausible positions (metres, 1e12), and
        registration points the rigid transform misses by more than
        :data:`robocal.calibration.frames.REREGISTER_TOL_MM` (``RegistrationWarning``
        between a tenth of that and it).

    Examples
    --------
    >>> from robocal import ur10, calibrate, sample_joints
    >>> r = ur10(); q = sample_joints(r, 40, rng=0)
    >>> res = calibrate(r, q, r.fk(q)[:, :3, 3], method="lm")
    >>> moved = reregister_base(res, q[:3], r.fk(q[:3])[:, :3, 3] + [10.0, 0, 0])
    >>> bool(np.abs(moved.predict(q) - r.fk(q)[:, :3, 3] - [10.0, 0, 0]).max() < 1e-6)
    True
    """
    if not hasattr(result, "predict") or not hasattr(result, "robot"):
        raise ValueError(f"result: expected a calibration result, got {type(result).__name__}")
    q, m = check_registration(result, q, measured)
    predicted = result.predict(q)
    T = kabsch(predicted, m)
    check_registration_fit(T, predicted, m)
    robot = apply_frames(result.robot, T, np.zeros(3))
    moved = {"robot": robot}
    if isinstance(getattr(result, "nominal", None), SerialRobot) and \
            "nominal" in {f.name for f in dataclasses.fields(result)}:
        moved["nominal"] = apply_frames(result.nominal, T, np.zeros(3))
    if isinstance(result, HybridCalibrationResult):
        return dataclasses.replace(result, frame=T @ result.frame, **moved)
    return dataclasses.replace(result, **moved)
