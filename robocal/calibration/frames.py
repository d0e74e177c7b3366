"""Base and tool frames: the tracker-to-base transform and the flange-to-probe offset.

A laser tracker measures a probe (a reflector or Leica T-Mac) on the robot in
the *tracker's* frame, not at the flange and not in the robot's base frame.
Every real calibration therefore also identifies

* ``base`` (4, 4): the robot's world frame in the tracker frame, mm, and
* ``tool`` (3,): the probe point in the flange frame, mm,

so that the model of a measurement is (``F(q)`` = ``robot.fk(q)``)

    m_i = R_B (R_F(q_i) t + p_F(q_i)) + b_B .                    (frames model)

:func:`estimate_frames` solves it by nonlinear least squares over 6 + 3
parameters: closed-form point-set registration (:func:`kabsch`) alternated
with the linear solve for ``t`` as the start, then scipy's ``least_squares``
(trust-region reflective, analytic Jacobian, optional robust loss). Units:
millimetres and radians.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .._validate import check_array, check_bool, check_choice, check_float, check_int
from ..kinematics.rotations import right_jacobian, rotvec_to_rotation, skew
from ..kinematics.serial import (
    SerialRobot,
    check_joints,
    check_limits,
    check_millimetres,
    check_positions,
)
from .problem import Fit

FRAME_PARAMETERS = ("base_rx", "base_ry", "base_rz", "base_x", "base_y", "base_z",
                    "tool_x", "tool_y", "tool_z")
CHI2_3_MEDIAN = 2.365974  # median of a chi-square variable with 3 degrees of freedom
#: Frame estimation whose scaled Jacobian has a condition number above this is undetermined.
FRAME_COND_LIMIT = 1e8
#: Point sets whose second principal spread is below this fraction of the first are collinear.
COLLINEAR_RTOL = 1e-9
LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")


class UndeterminedFramesWarning(UserWarning):
    """The poses do not determine the base and tool frames (a degenerate pose set)."""


def kabsch(points, reference) -> np.ndarray:
    """Closed-form rigid registration (Kabsch/Umeyama without scale).

    The rotation ``R`` and translation ``b`` minimising
    ``sum |R p_i + b - m_i|^2``, from the SVD of the cross-covariance.

    Parameters
    ----------
    points, reference : (N, 3) arrays, mm, N >= 3 not all collinear.

    Returns
    -------
    (4, 4) homogeneous transform mapping ``points`` onto ``reference``, mm.

    >>> p = np.eye(3) * 100.0
    >>> kabsch(p, p + [1.0, 2.0, 3.0])[:3, 3].round(9) + 0.0
    array([1., 2., 3.])
    """
    p, m = _points(points, "points"), _points(reference, "reference")
    if p.shape != m.shape:
        raise ValueError(f"points, reference: expected equal shapes (N, 3) mm, got {p.shape}, {m.shape}")
    if len(p) < 3:
        raise ValueError(f"points: expected at least 3 points (N, 3) mm, not all collinear, "
                         f"got {len(p)}")
    pc, mc = p.mean(axis=0), m.mean(axis=0)
    for name, x, c in (("points", p, pc), ("reference", m, mc)):
        s = np.linalg.svd(x - c, compute_uv=False)
        if s[1] <= COLLINEAR_RTOL * max(s[0], 1e-300) or s[0] == 0:
            raise ValueError(f"{name}: the {len(x)} points are collinear or coincide (principal "
                             f"spreads {s[0]:.3g}, {s[1]:.3g} mm): a rotation about their line "
                             "is undetermined; expected points spanning a plane")
    u, _, vt = np.linalg.svd((p - pc).T @ (m - mc))
    flip = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
    T = np.eye(4)
    T[:3, :3] = vt.T @ flip @ u.T
    T[:3, 3] = mc - T[:3, :3] @ pc
    return T


def _points(x, name) -> np.ndarray:
    return check_array(x, name, (None, 3), what="points", unit="mm", max_abs=1e12)


def probe_positions(flange, base, tool) -> np.ndarray:
    """The frames model: flange poses (N, 4, 4), base (4, 4), tool (3,) -> probe positions (N, 3) mm."""
    flange = check_array(flange, "flange", (None, 4, 4), what="flange poses", unit="mm")
    base = check_array(base, "base", (4, 4), what="a transform", unit="mm")
    tool = check_array(tool, "tool", (3,), what="a probe offset", unit="mm")
    p = flange[:, :3, :3] @ tool + flange[:, :3, 3]
    return p @ base[:3, :3].T + base[:3, 3]


def _solve_tool(flange, base, target) -> np.ndarray:
    """Linear least squares for ``t`` with the base fixed: R_B R_F t = m - R_B p_F - b_B."""
    A = base[:3, :3] @ flange[:, :3, :3]
    rhs = target - flange[:, :3, 3] @ base[:3, :3].T - base[:3, 3]
    return np.linalg.lstsq(A.reshape(-1, 3), rhs.ravel(), rcond=None)[0]


def initial_frames(flange, target, tool_guess=None, rounds=5):
    """Start values: Kabsch registration alternated with the linear tool solve.

    flange (N, 4, 4) mm, target (N, 3) mm -> (base (4, 4), tool (3,)).
    """
    tool = np.zeros(3) if tool_guess is None else np.asarray(tool_guess, float)
    for _ in range(int(rounds)):
        points = flange[:, :3, :3] @ tool + flange[:, :3, 3]
        try:
            base = kabsch(points, target)
        except ValueError:      # collinear start points: a translation only, the fit decides
            base = np.eye(4)
            base[:3, 3] = target.mean(axis=0) - points.mean(axis=0)
        tool = _solve_tool(flange, base, target)
    return base, tool


def _unpack(x, R0):
    base = np.eye(4)
    base[:3, :3] = rotvec_to_rotation(x[:3]) @ R0
    base[:3, 3] = x[3:6]
    return base, x[6:9]


def _jacobian(x, R0, flange):
    """d(residual)/d(rotation vector, base translation, tool): (3N, 9)."""
    R = rotvec_to_rotation(x[:3])
    v = (flange[:, :3, :3] @ x[6:9] + flange[:, :3, 3]) @ R0.T   # R0 (R_F t + p_F)
    J = np.empty((len(flange), 3, 9))
    J[:, :, :3] = -R @ skew(v) @ right_jacobian(x[:3])
    J[:, :, 3:6] = np.eye(3)
    J[:, :, 6:9] = (R @ R0) @ flange[:, :3, :3]
    return J.reshape(-1, 9)


@dataclass(frozen=True, eq=False)
class FrameFit:
    """Result of :func:`estimate_frames` (mm, rad).

    Attributes
    ----------
    base : (4, 4) robot world frame in the measuring frame, mm
    tool : (3,) probe point in the flange frame, mm
    residuals : (N, 3) model minus measured, mm
    rms : float, root mean square of the residual distances, mm (all rows)
    sigma : float, robust per-axis residual scale, mm: ``sqrt(median |r_i|^2 / 2.366)``
    outliers : (K,) int, rows with residual distance > ``k * sigma``
        (and > 1e-9 mm), from the final residuals
    k : float
    covariance : (9, 9) ``s^2 (J^T J)^-1`` over the non-outlier rows, in the
        order :data:`FRAME_PARAMETERS` (rotation as a rotation vector about the
        tracker axes, rad; translations mm)
    std : (9,) square roots of the covariance diagonal
    loss : str, nfev : int, message : str
    """

    base: np.ndarray
    tool: np.ndarray
    residuals: np.ndarray = field(repr=False)
    rms: float
    sigma: float
    outliers: np.ndarray
    k: float
    covariance: np.ndarray = field(repr=False)
    std: np.ndarray
    loss: str = "linear"
    nfev: int = 0
    message: str = ""
    parameters: tuple = FRAME_PARAMETERS

    @property
    def distances(self) -> np.ndarray:
        """(N,) residual distance per row, mm."""
        return np.linalg.norm(self.residuals, axis=1)


def robust_sigma(residuals) -> float:
    """Per-axis residual scale from the median squared distance, mm: (N, 3) -> float."""
    d2 = np.sum(np.asarray(residuals, float) ** 2, axis=1)
    return float(np.sqrt(np.median(d2) / CHI2_3_MEDIAN))


def _covariance(J, r, keep):
    rows = np.repeat(keep, 3)
    Jk, rk = J[rows], r[rows]
    dof = max(rk.size - J.shape[1], 1)
    s2 = float(rk @ rk) / dof
    return s2 * np.linalg.pinv(Jk.T @ Jk)


def _check_inputs(robot, q, measured):
    if not isinstance(robot, SerialRobot):
        raise ValueError(f"robot: expected a SerialRobot, got {type(robot).__name__}")
    q = check_joints(q, robot.n_joints)
    if q.ndim != 2 or len(q) < 3:
        raise ValueError(f"q: expected joint values (N >= 3, {robot.n_joints}) rad, got {q.shape}")
    measured = _points(measured, "measured")
    if len(measured) != len(q):
        raise ValueError(f"measured: expected ({len(q)}, 3) mm matching q, got {measured.shape}")
    check_millimetres(robot, q, measured, "measured")
    return q, measured


def _check_options(loss, f_scale, k, tool_guess, max_nfev, refit):
    check_choice(loss, "loss", LOSSES)
    check_float(f_scale, "f_scale", minimum=0, strict=True, allow_none=True, unit="mm")
    check_float(k, "k", minimum=0, strict=True)
    if tool_guess is not None:
        check_array(tool_guess, "tool_guess", (3,), unit="mm")
    check_int(max_nfev, "max_nfev", minimum=1)
    check_bool(refit, "refit")


def _warn_undetermined(fit: "FrameFit", flange) -> None:
    """Warn when the poses leave some frame parameters undetermined: the condition number
    of the column-scaled frames Jacobian at the estimate above :data:`FRAME_COND_LIMIT`."""
    x = np.concatenate([np.zeros(3), fit.base[:3, 3], fit.tool])
    J = _jacobian(x, fit.base[:3, :3], flange)
    scale = np.linalg.norm(J, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    _, s, vt = np.linalg.svd(J / scale, full_matrices=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    if cond <= FRAME_COND_LIMIT:
        return
    weak = vt[s < s[0] / FRAME_COND_LIMIT] if np.any(s < s[0] / FRAME_COND_LIMIT) else vt[-1:]
    share = np.abs(weak).max(axis=0)
    names = [FRAME_PARAMETERS[i] for i in np.argsort(-share) if share[i] > 0.1]
    warnings.warn(f"q: the {len(flange)} poses do not determine the frames (condition number "
                  f"{cond:.3g} of the frames Jacobian, {len(weak)} undetermined direction(s) "
                  f"involving {names}); the returned base/tool and their std are arbitrary "
                  "along them -- use poses that turn the wrist about several axes",
                  UndeterminedFramesWarning, stacklevel=3)


def estimate_frames(robot, q, measured, rng=None, loss="linear", f_scale=None, k=5.0,
                    tool_guess=None, max_nfev=200, refit=True) -> FrameFit:
    """Identify the base (measuring frame <- robot world) and tool (probe in flange) frames.

    Parameters
    ----------
    robot : SerialRobot
        Kinematic model (nominal or calibrated); not modified.
    q : (N, n) array
        Joint values, rad.
    measured : (N, 3) array
        Measured probe positions in the measuring (tracker) frame, mm.
    rng : ignored
        Accepted for the uniform signature; the fit is deterministic.
    loss : {"linear", "soft_l1", "huber", "cauchy", "arctan"}
        scipy ``least_squares`` loss; a robust one down-weights gross outliers.
    f_scale : float, optional
        Residual scale (mm) where a robust loss starts to bend; default
        3 x the robust sigma of the residuals (of the plain fit, then once
        more of the robust fit).
    k : float
        Outlier threshold: rows with residual distance > ``k * sigma``.
    refit : bool
        With a robust loss, finish with plain least squares over the rows not
        flagged as outliers (the robust loss still bends the inliers' tails;
        the refit removes that bias), re-flagging from its residuals until the
        outlier set is stable (at most 3 refits).
    tool_guess : (3,) array, optional
        Start for the tool point, mm (default 0; the start is refined anyway).

    Returns
    -------
    FrameFit

    Raises
    ------
    ValueError
        Naming the argument: bad joints, fewer than 3 poses, positions with
        NaN/inf or implausible magnitudes (1e12 mm, metres:
        :func:`robocal.kinematics.serial.check_millimetres`), a bad option.

    Warns
    -----
    UndeterminedFramesWarning
        When the poses do not determine all 9 frame parameters (e.g. poses
        that differ only in the last joint): the condition number of the
        column-scaled Jacobian at the estimate exceeds :data:`FRAME_COND_LIMIT`;
        the message names the parameters involved.

    Examples
    --------
    >>> from robocal import ur10
    >>> r = ur10()
    >>> q = np.random.default_rng(0).uniform(-3, 3, (20, 6))
    >>> m = probe_positions(r.fk(q), np.eye(4), [0.0, 0.0, 100.0]) + [1000.0, 0.0, 0.0]
    >>> fit = estimate_frames(r, q, m)
    >>> fit.base[:3, 3].round(6) + 0.0, fit.tool.round(6) + 0.0
    (array([1000.,    0.,    0.]), array([  0.,   0., 100.]))
    """
    q, measured = _check_inputs(robot, q, measured)
    _check_options(loss, f_scale, k, tool_guess, max_nfev, refit)
    flange = robot.fk(q)
    base0, tool0 = initial_frames(flange, measured, tool_guess)
    R0 = base0[:3, :3]
    x0 = np.concatenate([np.zeros(3), base0[:3, 3], tool0])

    def residual(x):
        base, tool = _unpack(x, R0)
        return (probe_positions(flange, base, tool) - measured).ravel()

    def jac(x):
        return _jacobian(x, R0, flange)

    sol = _solve(residual, jac, x0, "linear", 1.0, max_nfev)
    if loss == "linear":
        fit = _frame_fit(sol, R0, flange, k, loss)
    else:
        fit = _robust_fit(sol, residual, jac, R0, flange, loss, f_scale, k, refit, max_nfev)
    _warn_undetermined(fit, flange)
    return fit


def _robust_fit(sol, residual, jac, R0, flange, loss, f_scale, k, refit, max_nfev) -> FrameFit:
    """Robust loss from the plain solution, then plain refits on the inliers."""
    for _ in range(2):   # the scale from the contaminated plain fit, then from the robust one
        scale = f_scale if f_scale is not None else 3.0 * robust_sigma(sol.fun.reshape(-1, 3))
        sol = _solve(residual, jac, sol.x, loss, max(scale, 1e-12), max_nfev)
    fit = _frame_fit(sol, R0, flange, k, loss)
    for _ in range(3 if refit else 0):   # until the outlier set is stable
        keep = np.setdiff1d(np.arange(len(flange)), fit.outliers)
        inl = _solve(lambda x: residual(x).reshape(-1, 3)[keep].ravel(),
                     lambda x: jac(x).reshape(-1, 3, 9)[keep].reshape(-1, 9), sol.x, "linear",
                     1.0, max_nfev)
        sol.x, sol.fun, sol.nfev = inl.x, residual(inl.x), sol.nfev + inl.nfev
        before, fit = fit.outliers, _frame_fit(sol, R0, flange, k, loss)
        if np.array_equal(before, fit.outliers):
            break
    return fit


def _solve(residual, jac, x0, loss, f_scale, max_nfev):
    tol = 1e-15
    return least_squares(residual, x0, jac=jac, method="trf", x_scale="jac", loss=loss,
                         f_scale=f_scale, ftol=tol, xtol=tol, gtol=tol, max_nfev=max_nfev)


def _frame_fit(sol, R0, flange, k, loss) -> FrameFit:
    base, tool = _unpack(sol.x, R0)
    r = sol.fun.reshape(-1, 3)
    d = np.linalg.norm(r, axis=1)
    sigma = robust_sigma(r)
    outliers = np.flatnonzero(d > max(k * sigma, 1e-9))   # round-off never counts
    keep = np.ones(len(r), dtype=bool)
    keep[outliers] = False
    # the covariance in the rotation-vector coordinates about the estimate (x[:3] = 0)
    x = np.concatenate([np.zeros(3), base[:3, 3], tool])
    cov = _covariance(_jacobian(x, base[:3, :3], flange), sol.fun, keep)
    return FrameFit(base, tool, r, float(np.sqrt(np.mean(d * d))), sigma, outliers, float(k),
                    cov, np.sqrt(np.diag(cov)), loss, int(sol.nfev), str(sol.message))


def apply_frames(robot, base, tool) -> SerialRobot:
    """A robot whose ``fk`` gives the probe in the measuring frame: base @ robot.base,
    robot.flange @ Tx/Ty/Tz(tool). base (4, 4) mm, tool (3,) mm; a new robot."""
    shift = np.eye(4)
    shift[:3, 3] = np.asarray(tool, float)
    return SerialRobot(robot.mdh, np.asarray(base, float) @ robot.base, robot.flange @ shift,
                       robot.limits, robot.joint_sign, robot.name)


def fit_frames(problem, rng=None, loss="linear", f_scale=None, k=5.0, tool_guess=None,
               max_nfev=200) -> Fit:
    """``calibrate(..., method="frames")``: base and tool only, the MDH table kept nominal.

    Signature of :data:`robocal.METHODS`: ``(problem, rng, **options)``
    -> ``Fit`` with zero errors (n, 4) and ``robot`` = the framed robot
    (:func:`apply_frames`); ``info["base"]`` (4, 4) and ``info["tool"]`` (3,)
    hold the frames, ``info["frames"]`` the whole :class:`FrameFit`.
    """
    t0 = time.perf_counter()
    robot = problem.robot
    fit = estimate_frames(robot, problem.q, problem.measured, rng, loss, f_scale, k, tool_guess,
                          max_nfev)
    framed = apply_frames(robot, fit.base, fit.tool)
    val = float("nan")
    if problem.q_val is not None:
        dv = framed.fk(problem.q_val)[:, :3, 3] - problem.measured_val
        val = float(np.mean(np.sum(dv * dv, axis=1)))
    hist = {"train_mse": [fit.rms ** 2], "val_mse": [val], "seconds": [time.perf_counter() - t0]}
    info = {"base": fit.base, "tool": fit.tool, "frames": fit, "nfev": fit.nfev,
            "outliers": fit.outliers, "std": dict(zip(FRAME_PARAMETERS, fit.std.tolist()))}
    return Fit(np.zeros((robot.n_joints, 4)), hist, FRAME_PARAMETERS, info, robot=framed)


# ---------------------------------------------------------------------- (was robocal/_checks.py)
# Checks that need the robot model: re-registration inputs and outputs.
#
# The argument checks themselves are in :mod:`robocal._validate` (which imports
# nothing from robocal); this module combines them with kinematics. Units: mm, rad.

#: Re-registration points the rigid transform misses by more than this (mm, largest) warn
#: (a calibrated UR10 re-registered on another series of its data misses by up to ~4 mm) ...
REREGISTER_WARN_MM = 5.0
#: ... and by more than this raise: the points do not belong to this model (order, unit, robot).
REREGISTER_TOL_MM = 20.0


class RegistrationWarning(UserWarning):
    """A re-registration whose rigid transform misses its points by more than expected."""


def check_registration(result, q, measured) -> tuple:
    """Inputs of :func:`robocal.calibration.reregister_base`: q (K >= 3, n) rad inside the limits,
    measured (K, 3) mm plausible for the result's robot; returns them as float arrays."""
    if not hasattr(result, "predict") or not hasattr(result, "robot"):
        raise ValueError(f"result: expected a calibration result, got {type(result).__name__}")
    robot = result.robot
    q = check_joints(q, robot.n_joints, "q")
    if q.ndim != 2 or len(q) < 3:
        raise ValueError(f"q, measured: expected (K >= 3, {robot.n_joints}) rad and "
                         f"(K, 3) mm, got q of shape {q.shape}")
    q = check_limits(robot, q, "q")
    m = check_positions(measured, len(q), "measured", f"positions ({len(q)}, 3) mm like q")
    check_millimetres(robot, q, m - m.mean(axis=0) + robot.fk(q)[:, :3, 3].mean(axis=0),
                      "measured")
    return q, m


def check_registration_fit(T, predicted, measured) -> None:
    """Raise (> :data:`REREGISTER_TOL_MM`) or warn (> :data:`REREGISTER_WARN_MM`) when the
    rigid transform ``T`` leaves the registration points far from their measurements."""
    moved = predicted @ T[:3, :3].T + T[:3, 3]
    miss = np.linalg.norm(moved - measured, axis=1)
    worst = int(np.argmax(miss))
    text = (f"measured: the rigid re-registration misses its {len(miss)} points by up to "
            f"{miss[worst]:.3g} mm (row {worst}; RMS {np.sqrt(np.mean(miss ** 2)):.3g} mm)")
    if miss[worst] > REREGISTER_TOL_MM:
        raise ValueError(text + f", more than {REREGISTER_TOL_MM:g} mm: the points do not match "
                         "the model's predictions at q (rows out of order, another robot or "
                         "unit?)")
    if miss[worst] > REREGISTER_WARN_MM:
        warnings.warn(text + f", more than {REREGISTER_WARN_MM:g} mm: check the points",
                      RegistrationWarning, stacklevel=3)


def _with_frames(robot, base, tool) -> SerialRobot:
    """``robot`` seen from a measuring frame: ``base @ robot.base``, ``robot.flange @ tool``."""
    return SerialRobot(robot.mdh, base @ robot.base, robot.flange @ tool, robot.limits,
                       robot.joint_sign, robot.name)
