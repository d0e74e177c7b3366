"""Analytic Jacobians of the serial chain: flange position and pose against the
MDH errors and the frames, and flange position against the joints.

Units: millimetres and radians.
"""
from __future__ import annotations

import numpy as np

from .rotations import skew
from .serial import SerialRobot, check_joints, joint_frames


def _point(point) -> np.ndarray:
    p = np.zeros(3) if point is None else np.asarray(point, dtype=float)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise ValueError(f"point: expected a finite (3,) offset in the flange frame, mm, got {p}")
    return p


def position_jacobian(robot: SerialRobot, q, point=None) -> np.ndarray:
    """Analytic d(flange position)/d(MDH entries).

    Parameters
    ----------
    robot : SerialRobot
    q : (N, n) or (n,) joint values, rad
    point : (3,) array, optional
        Measured point in the flange frame, mm (default: the flange origin).

    Returns
    -------
    (N, 3, 4n) array (mm per rad for angle columns, mm per mm for lengths),
    columns in :func:`robocal.kinematics.error_names` order.

    >>> from robocal import kr6r900
    >>> position_jacobian(kr6r900(), [0.0] * 6).shape
    (1, 3, 24)
    """
    q = check_joints(q, robot.n_joints)
    q = q.reshape(-1, robot.n_joints)
    F = joint_frames(robot, q)  # (N, n+2, 4, 4)
    P = F[:, -1, :3, :3] @ _point(point) + F[:, -1, :3, 3]  # (N, 3)
    return np.ascontiguousarray(_mdh_columns(F, P, robot.n_joints)[:, :3])


def _mdh_columns(F, P, n) -> np.ndarray:
    """d(position of P (N, 3), small rotation)/d(MDH entries) (N, 6, 4n) from the frames F."""
    J = np.zeros((len(P), 6, n, 4))
    for i in range(n):
        x_prev, o_prev = F[:, i, :3, 0], F[:, i, :3, 3]
        z_i, o_i = F[:, i + 1, :3, 2], F[:, i + 1, :3, 3]
        J[:, :3, i, 0], J[:, 3:, i, 0] = np.cross(x_prev, P - o_prev), x_prev
        J[:, :3, i, 1] = x_prev
        J[:, :3, i, 2], J[:, 3:, i, 2] = np.cross(z_i, P - o_i), z_i
        J[:, :3, i, 3] = z_i
    return J.reshape(len(P), 6, 4 * n)


def joint_jacobian(robot: SerialRobot, q) -> np.ndarray:
    """Geometric Jacobian of the flange centre: q (..., n) rad -> (..., 6, n).

    Rows 0-2: d(flange position)/dq_i in mm/rad; rows 3-5: the angular
    velocity of the flange per unit joint rate (world frame, 1/1). For a
    revolute joint with unit axis ``z_i`` through ``o_i`` and sign ``s_i``:
    ``w_i = s_i z_i`` and ``v_i = w_i x (p - o_i)``.

    >>> from robocal import kr6r900
    >>> joint_jacobian(kr6r900(), np.zeros(6)).shape
    (6, 6)
    """
    q = check_joints(q, robot.n_joints)
    F = joint_frames(robot, q)
    z = F[..., 1:robot.n_joints + 1, :3, 2] * robot.joint_sign[:, None]   # (..., n, 3)
    o = F[..., 1:robot.n_joints + 1, :3, 3]
    p = F[..., -1, None, :3, 3]
    v = np.cross(z, p - o)
    return np.concatenate([np.swapaxes(v, -1, -2), np.swapaxes(z, -1, -2)], axis=-2)


def pose_jacobian(robot: SerialRobot, q) -> np.ndarray:
    """d(pose of the robot's end frame)/d(MDH errors, base, tool), analytic.

    Parameters
    ----------
    robot : SerialRobot
        The robot at the linearisation point (its ``base`` and ``flange`` are
        the current base and tool).
    q : (N, n) array
        Joints, rad.

    Returns
    -------
    (N, 6, 4n + 12) array
        Rows 0-2: position (mm per rad or per mm); rows 3-5: the small
        rotation of the end frame about the measuring axes (rad per rad, 0 per
        mm). Columns: :func:`parameter_names` -- the MDH errors, then a left
        rotation vector and translation of the base (measuring axes), then a
        right rotation vector and translation of the tool (end-frame axes).

    >>> from robocal import ur10
    >>> pose_jacobian(ur10(), np.zeros((2, 6))).shape
    (2, 6, 36)
    """
    q = check_joints(q, robot.n_joints).reshape(-1, robot.n_joints)
    F = joint_frames(robot, q)
    n = robot.n_joints
    P, R = F[:, -1, :3, 3], F[:, -1, :3, :3]
    J = np.zeros((len(q), 6, 4 * n + 12))
    k = 4 * n
    J[:, :, :k] = _mdh_columns(F, P, n)
    J[:, :3, k:k + 3] = -skew(P - robot.base[:3, 3])
    J[:, 3:, k:k + 3] = np.eye(3)
    J[:, :3, k + 3:k + 6] = np.eye(3)
    J[:, 3:, k + 6:k + 9] = R
    J[:, :3, k + 9:k + 12] = R
    return J
