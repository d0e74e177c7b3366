"""The paper's 6-value pose (x, y, z, roll, pitch, yaw) and its converters.

Units: millimetres and radians. Euler convention (fixed axes X-Y-Z):
``R = Rz(yaw) · Ry(pitch) · Rx(roll)``, pitch in [-pi/2, pi/2].
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .._validate import check_array


def rotation_to_rpy(R, exact: bool = False) -> np.ndarray:
    """Rotations (..., 3, 3) -> (roll, pitch, yaw) (..., 3) rad with R = Rz(yaw) Ry(pitch) Rx(roll).

    Roll comes from the last row, which loses digits as pitch nears +-pi/2 (an
    error of about 1e-16 / cos(pitch)); at gimbal lock roll is 0 and yaw carries
    the rotation. ``exact=True`` (the URDF export) is accurate to rounding also
    there: roll from what is left after undoing yaw and pitch (at the lock yaw = 0).
    The two agree to rounding away from the lock; the default keeps the values the
    networks' pose inputs have always had, to the last bit.

    >>> rotation_to_rpy(np.eye(3)) + 0.0
    array([0., 0., 0.])
    """
    R = check_array(R, "R", (..., 3, 3), what="rotations")
    c = np.hypot(R[..., 0, 0], R[..., 1, 0])
    pitch = np.arctan2(-R[..., 2, 0], c)
    if exact:
        yaw = np.where(c > 1e-300, np.arctan2(R[..., 1, 0], R[..., 0, 0]), 0.0)
        rest = np.swapaxes(rpy_to_rotation(np.stack([0 * c, pitch, yaw], -1)), -1, -2) @ R  # Rx(roll)
        return np.stack([np.arctan2(rest[..., 2, 1], rest[..., 1, 1]), pitch, yaw], axis=-1)
    lock = c < 1e-12
    roll = np.where(lock, 0.0, np.arctan2(R[..., 2, 1], R[..., 2, 2]))
    yaw = np.where(lock, np.arctan2(-R[..., 0, 1], R[..., 1, 1]), np.arctan2(R[..., 1, 0], R[..., 0, 0]))
    return np.stack([roll, pitch, yaw], axis=-1)


def rpy_to_rotation(rpy) -> np.ndarray:
    """(roll, pitch, yaw) (..., 3) rad -> R = Rz(yaw) Ry(pitch) Rx(roll) (..., 3, 3).

    >>> rpy_to_rotation([0.0, 0.0, 0.0]) + 0.0
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    rpy = check_array(rpy, "rpy", (..., 3), what="(roll, pitch, yaw)", unit="rad")
    flat = rpy.reshape(-1, 3)
    R = Rotation.from_euler("xyz", flat).as_matrix() if len(flat) else np.zeros((0, 3, 3))
    return R.reshape(rpy.shape[:-1] + (3, 3))


def pose_to_xyzrpy(T) -> np.ndarray:
    """Poses (..., 4, 4) mm -> the paper's (x, y, z mm, roll, pitch, yaw rad) (..., 6).

    >>> pose_to_xyzrpy(np.eye(4)) + 0.0
    array([0., 0., 0., 0., 0., 0.])
    """
    T = check_array(T, "T", (..., 4, 4), what="poses", unit="mm")
    return np.concatenate([T[..., :3, 3], rotation_to_rpy(T[..., :3, :3])], axis=-1)


def xyzrpy_to_pose(p) -> np.ndarray:
    """Inverse of :func:`pose_to_xyzrpy`: (..., 6) mm/rad -> (..., 4, 4) mm.

    >>> xyzrpy_to_pose([1.0, 2.0, 3.0, 0.0, 0.0, 0.0])[:3, 3]
    array([1., 2., 3.])
    """
    p = check_array(p, "p", (..., 6), what="(x, y, z mm, roll, pitch, yaw rad)")
    T = np.zeros(p.shape[:-1] + (4, 4))
    T[..., :3, :3] = rpy_to_rotation(p[..., 3:])
    T[..., :3, 3] = p[..., :3]
    T[..., 3, 3] = 1.0
    return T


def skew(v) -> np.ndarray:
    """Cross-product matrices: (..., 3) -> (..., 3, 3) with ``skew(v) @ w = v x w``.

    >>> skew([1.0, 0.0, 0.0]) @ np.array([0.0, 1.0, 0.0])
    array([0., 0., 1.])
    """
    v = check_array(v, "v", (..., 3), what="vectors")
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def rotvec_to_rotation(w) -> np.ndarray:
    """Rotation vector (3,) rad -> rotation matrix (3, 3).

    >>> np.round(rotvec_to_rotation([0.0, 0.0, np.pi / 2]), 12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    w = check_array(w, "w", (3,), what="a rotation vector", unit="rad")
    return Rotation.from_rotvec(w).as_matrix()


def right_jacobian(w) -> np.ndarray:
    """SO(3) right Jacobian: ``d(exp(w) v)/dw = -exp(w) skew(v) J_r(w)``; (3,) rad -> (3, 3)."""
    w = np.asarray(w, dtype=float)
    th = np.linalg.norm(w)
    K = skew(w)
    if th < 1e-6:
        return np.eye(3) - 0.5 * K + K @ K / 6.0
    return np.eye(3) - (1 - np.cos(th)) / th ** 2 * K + (th - np.sin(th)) / th ** 3 * K @ K
