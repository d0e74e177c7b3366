"""Joint error maps: a per-joint Fourier series of the joint-angle error.

A geometric model (the MDH table) gives every joint one constant angle
error. Real joints also err by an amount that changes with their own angle
(eccentric encoders and gears, transmission errors, cable forces). A joint
error map models that as

    dq_j(q_j) = sum_{h=1..H} a_jh sin(h q_j) + b_jh cos(h q_j)          (rad)

for every joint ``j``, so the robot reaches ``fk(q + dq(q))`` when it is
commanded ``q``. Because ``dq`` is small, the coefficients come from a few
Gauss-Newton steps of least squares on the residual of the geometric model,

    P_m - fk(q) ~ J_q(q) dq(q),

with the position rows ``J_q`` of the joint Jacobian (mm/rad) and a small
ridge term. Over a joint range shorter than a turn the harmonics act as a
fine 1-D basis of the error curve (harmonic ``h`` has a period of 360/h
degrees). The ``"hybrid"`` calibration fits one between its LM step and its
network. Outside the joint range it was fitted on the series repeats itself
periodically, which means nothing: a fitted map remembers that range and
warns (:class:`JointRangeWarning`) when it is asked for joints more than
:data:`RANGE_MARGIN` beyond it. Units: millimetres and radians.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from .._validate import check_array, check_int
from ..kinematics.jacobians import joint_jacobian
from ..kinematics.serial import SerialRobot, check_joints, check_millimetres, check_positions

#: Most harmonics fitted (fewer on small data, :func:`max_harmonics`).
HARMONICS = 32
#: Harmonics tried by :func:`select_harmonics`.
CANDIDATES = (2, 4, 8, 16, 24, 32)
#: Default ridge weight, relative to the mean diagonal of the normal equations.
RIDGE = 1e-2
#: How far (rad) joints may lie outside the fitted range before the map warns.
RANGE_MARGIN = 0.05


class JointRangeWarning(UserWarning):
    """A joint map is evaluated outside the joint range it was fitted on."""


@dataclass(frozen=True, eq=False)
class JointMap:
    """A fitted joint error map.

    Attributes
    ----------
    coefficients : (n, H, 2) array
        ``a_jh`` (sin) and ``b_jh`` (cos) per joint and harmonic, rad.
    joint_range : (2, n) array or None
        Smallest and largest angle of every joint in the fitting poses, rad
        (:func:`fit_joint_map` records it; None: unknown, no range check).
        :meth:`offsets` and :meth:`predict` warn (:class:`JointRangeWarning`)
        when poses lie more than :data:`RANGE_MARGIN` outside it.
    """

    coefficients: np.ndarray
    joint_range: np.ndarray | None = None

    @property
    def harmonics(self) -> int:
        """Number of harmonics H."""
        return int(self.coefficients.shape[1])

    def beyond_range(self, q) -> np.ndarray:
        """How far (rad) every joint of ``q`` (..., n) lies outside the fitted range,
        0 inside (and everywhere when the range is unknown).

        Angles are compared modulo a turn: the series, and the arm's pose, repeat
        every 2 pi, so ``q + 2 pi`` is as well covered as ``q``.

        >>> m = JointMap(np.zeros((2, 1, 2)), np.array([[0.0, -1.0], [1.0, 1.0]]))
        >>> m.beyond_range(np.array([[0.5, 2 * np.pi], [1.2, -1.01]])).round(2).tolist()
        [[0.0, 0.0], [0.2, 0.01]]
        """
        q = check_joints(q, self.coefficients.shape[0])
        if self.joint_range is None:
            return np.zeros(q.shape)
        lo, hi = np.asarray(self.joint_range, dtype=float)
        width = hi - lo
        d = np.mod(q - lo, 2 * np.pi)                  # 0 .. 2 pi past the range's start
        out = np.minimum(np.maximum(d - width, 0.0), 2 * np.pi - d)
        return np.where(width >= 2 * np.pi, 0.0, out)

    def outside_range(self, q, margin: float = RANGE_MARGIN) -> np.ndarray:
        """Which joints of ``q`` (..., n) rad lie more than ``margin`` rad outside the
        fitted range (modulo a turn, :meth:`beyond_range`): (..., n) bool.

        >>> m = JointMap(np.zeros((2, 1, 2)), np.array([[0.0, -1.0], [1.0, 1.0]]))
        >>> m.outside_range(np.array([[0.5, 0.0], [1.2, -1.01]])).tolist()
        [[False, False], [True, False]]
        """
        return self.beyond_range(q) > margin

    def _warn_outside(self, q) -> None:
        n = self.coefficients.shape[0]
        beyond = self.beyond_range(q).reshape(-1, n)
        out = beyond > RANGE_MARGIN
        if not out.any():
            return
        lo, hi = np.asarray(self.joint_range, dtype=float)
        parts = [f"joint {j + 1}: {int(out[:, j].sum())} poses, up to "
                 f"{beyond[:, j].max():.2f} rad beyond [{lo[j]:.2f}, {hi[j]:.2f}]"
                 for j in np.flatnonzero(out.any(axis=0))]
        warnings.warn(f"joint map: {int(out.any(axis=1).sum())} of {len(out)} poses lie more than "
                      f"{RANGE_MARGIN:g} rad outside the joint range the map was fitted on ("
                      + "; ".join(parts) + "); the map repeats itself periodically there, "
                      "so its correction is meaningless for them", JointRangeWarning,
                      stacklevel=3)

    def offsets(self, q) -> np.ndarray:
        """Joint-angle errors dq(q): q (..., n) rad -> (..., n) rad.

        Warns (:class:`JointRangeWarning`) for joints outside the fitted range.
        """
        q = check_joints(q, self.coefficients.shape[0])
        self._warn_outside(q)
        return joint_error(self.coefficients, q)

    def predict(self, robot: SerialRobot, q) -> np.ndarray:
        """Positions the robot reaches with this map: q (..., n) rad -> (..., 3) mm.

        Warns (:class:`JointRangeWarning`) for joints outside the fitted range.
        """
        q = check_joints(q, robot.n_joints)
        self._warn_outside(q)
        return robot.fk(q + joint_error(self.coefficients, q))[..., :3, 3]


def joint_error(coefficients, q) -> np.ndarray:
    """The map's equation: dq_j = sum_h a_jh sin(h q_j) + b_jh cos(h q_j).

    coefficients (n, H, 2) rad, q (..., n) rad -> (..., n) rad.

    >>> c = np.zeros((2, 3, 2)); c[0, 1, 0] = 1e-3      # 1 mrad * sin(2 q_1)
    >>> joint_error(c, np.array([np.pi / 4, 0.0]))
    array([0.001, 0.   ])
    """
    c = check_array(coefficients, "coefficients", (None, None, 2), what="Fourier coefficients",
                    unit="rad")
    hq = np.arange(1, c.shape[1] + 1) * check_joints(q, c.shape[0])[..., None]
    return (np.sin(hq) * c[:, :, 0] + np.cos(hq) * c[:, :, 1]).sum(axis=-1)


def joint_map_design(robot: SerialRobot, q, harmonics: int) -> np.ndarray:
    """Linearised effect of every map coefficient on the position: (N, 3, n * H * 2) mm/rad.

    Column ``(j, h, k)`` (in that order, matching ``JointMap.coefficients``)
    is ``J_q[:, :, j] * sin(h q_j)`` for k = 0 and ``* cos(h q_j)`` for k = 1.

    >>> from robocal import kr6r900
    >>> joint_map_design(kr6r900(), np.zeros((4, 6)), 2).shape
    (4, 3, 24)
    """
    q = check_joints(q, robot.n_joints)
    return _design_at(robot, q, q, check_int(harmonics, "harmonics", minimum=0))


def _design_at(robot, q, q_real, harmonics) -> np.ndarray:
    """The design with the Jacobian at the reached joints ``q_real`` (Gauss-Newton steps)."""
    Jq = joint_jacobian(robot, q_real)[..., :3, :]                   # (N, 3, n)
    hq = np.arange(1, harmonics + 1) * q[..., None]                  # (N, n, H)
    basis = np.stack([np.sin(hq), np.cos(hq)], axis=-1)              # (N, n, H, 2)
    cols = Jq[:, :, :, None, None] * basis[:, None]                  # (N, 3, n, H, 2)
    return cols.reshape(len(q), 3, -1)


def max_harmonics(n_poses: int, n_joints: int, cap: int = HARMONICS) -> int:
    """Most harmonics ``n_poses`` measured positions support: at most a quarter
    of the 3 N equations become coefficients (``2 n H <= 3 N / 4``), at most ``cap``.

    >>> max_harmonics(2218, 6), max_harmonics(100, 6)
    (32, 6)
    """
    return int(max(0, min(cap, (3 * n_poses) // (8 * n_joints))))


def select_harmonics(robot: SerialRobot, q, measured, candidates=CANDIDATES,
                     ridge: float = RIDGE) -> int:
    """H with the smallest error on every fifth pose when fitted on the others (0: no map).

    Deterministic (no ``rng``): the held-out poses are rows 4, 9, 14, ...
    Candidates above :func:`max_harmonics` of the fitting poses are skipped.
    q (N, n) rad, measured (N, 3) mm in the robot's frame.
    """
    q, measured = _check_data(robot, q, measured)
    held = np.arange(len(q)) % 5 == 4
    fit_q, fit_m, val_q, val_m = q[~held], measured[~held], q[held], measured[held]
    limit = max_harmonics(len(fit_q), robot.n_joints)
    best, best_err = 0, np.mean(np.sum((robot.fk(val_q)[:, :3, 3] - val_m) ** 2, axis=1))
    with warnings.catch_warnings():   # held-out poses just outside the fitting range
        warnings.simplefilter("ignore", JointRangeWarning)
        for h in (int(c) for c in candidates if 0 < c <= limit):
            jmap = fit_joint_map(robot, fit_q, fit_m, h, ridge)
            err = np.mean(np.sum((jmap.predict(robot, val_q) - val_m) ** 2, axis=1))
            if err < best_err:
                best, best_err = h, err
    return best


def _check_data(robot: SerialRobot, q, measured) -> tuple:
    """Joints (N, n) rad and measured positions (N, 3) mm, validated."""
    q = check_joints(q, robot.n_joints)
    if q.ndim != 2:
        raise ValueError(f"q: expected joints (N, {robot.n_joints}) rad, got shape {q.shape}")
    m = check_positions(measured, len(q), "measured")
    check_millimetres(robot, q, m, "measured")
    return q, m


def _check_options(harmonics, ridge) -> None:
    if isinstance(harmonics, bool) or not isinstance(harmonics, (int, np.integer)) \
            or harmonics < 1:
        raise ValueError(f"harmonics: expected an integer >= 1 (the hybrid method also takes 0 "
                         f"for no map or \"auto\"), got {harmonics!r}")
    if not np.isfinite(ridge) or ridge < 0:
        raise ValueError(f"ridge: expected a finite number >= 0, got {ridge!r}")


def _ridge_step(A, b, coef, ridge: float) -> np.ndarray:
    """One Gauss-Newton step of the ridge fit: ``c`` solving (A^T A + lam I) c = A^T (b + A coef),
    lam = ``ridge`` x the mean of diag(A^T A). Solved by Cholesky in whichever of the primal
    (coefficients) or dual (equations) form is smaller, so that maps with more coefficients
    than equations stay cheap; without a ridge, the minimal-norm step."""
    lam = ridge * float(np.einsum("ij,ij->", A, A)) / A.shape[1]
    if lam > 0:
        rhs = b + A @ coef
        try:
            if A.shape[1] <= A.shape[0]:
                return cho_solve(cho_factor(A.T @ A + lam * np.eye(A.shape[1])), A.T @ rhs)
            return A.T @ cho_solve(cho_factor(A @ A.T + lam * np.eye(A.shape[0])), rhs)
        except np.linalg.LinAlgError:
            pass
    # no ridge (or a numerically singular system): the minimal-norm step
    return coef + np.linalg.lstsq(A.T @ A + lam * np.eye(A.shape[1]), A.T @ b - lam * coef,
                                  rcond=None)[0]


def fit_joint_map(robot: SerialRobot, q, measured, harmonics: int | None = None,
                  ridge: float = RIDGE, iterations: int = 3) -> JointMap:
    """Fit a joint error map to what ``robot`` leaves of ``measured``.

    Parameters
    ----------
    robot : SerialRobot
        The (calibrated, framed) robot whose ``fk`` predicts ``measured``.
    q : (N, n) array
        Joint commands, rad.
    measured : (N, 3) array
        Measured positions in the robot's frame, mm.
    harmonics : int, optional
        H; default :func:`max_harmonics` of N.
    ridge : float
        Ridge weight relative to the mean diagonal of ``A^T A``.
    iterations : int
        Gauss-Newton steps (the first is the linear fit at ``q``).

    Returns
    -------
    JointMap

    Examples
    --------
    >>> from robocal import kr6r900, sample_joints
    >>> r = kr6r900(); q = sample_joints(r, 400, rng=0)
    >>> true = np.zeros((6, 4, 2)); true[1, 2, 0] = 2e-4         # 0.2 mrad sin(3 q_2)
    >>> m = JointMap(true).predict(r, q)
    >>> fit = fit_joint_map(r, q, m, harmonics=4, ridge=0.0)
    >>> bool(np.abs(fit.coefficients - true).max() < 1e-6)
    True
    """
    q, m = _check_data(robot, q, measured)
    if harmonics is None:
        harmonics = max(1, max_harmonics(len(q), robot.n_joints))
    _check_options(harmonics, ridge)
    coef = np.zeros(robot.n_joints * harmonics * 2)
    for _ in range(iterations):
        q_real = q + joint_error(coef.reshape(robot.n_joints, harmonics, 2), q)
        A = _design_at(robot, q, q_real, harmonics).reshape(3 * len(q), -1)
        b = (m - robot.fk(q_real)[:, :3, 3]).reshape(-1)
        coef = _ridge_step(A, b, coef, ridge)
    return JointMap(coef.reshape(robot.n_joints, harmonics, 2),
                    np.stack([q.min(axis=0), q.max(axis=0)]))
