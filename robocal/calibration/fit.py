"""The one parametric fit: MDH table errors, base and tool in one masked least squares.

Every geometric method of :func:`robocal.calibrate` is this fit with a mask:
``"lm"`` fits the table with the frames held, ``"geometric"`` the table, the
base and the tool jointly (``"frames"`` estimates the frames alone,
:func:`robocal.calibration.estimate_frames`, and is the start of the joint fit).
The parameters (:func:`parameter_names`) are the 4n MDH errors, then a left
rotation vector and translation of the base (measuring axes), then a right
rotation vector and translation of the tool (its own axes). The model of pose
``i`` is ``E_i = B . F(q_i; mdh + e) . flange . T``; its residuals are

    r_p = (p(E_i) - m_i) / sigma_position                (3 per pose, mm / mm)
    r_o = log(R(E_i) R_i^T)^vee / sigma_orientation      (3 per pose when orientations
                                                          are measured, rad / rad)
    r_k = sqrt(ridge) * |J_k| * x_k                      (optional ridge toward the
                                                          nominal table, one per MDH error)

The fit is right by construction:

* **Only what the poses determine moves.** The weighted, column-scaled Jacobian is
  decomposed (SVD) at the start (the nominal table); directions whose singular
  value is below :data:`RTOL` times the largest are not fitted: the solution stays
  at nominal along them, and every parameter that has a share in them is reported
  "undetermined" (:class:`~robocal.calibration.IdentifiedParameters`). A broad
  prior on the table (:data:`PRIOR_RAD`, :data:`PRIOR_MM`, weighed at the noise)
  keeps weakly determined directions from wandering; parameters the poses fix only
  loosely are reported "weak".
* **The best iterate is returned** (scipy's trust-region ``least_squares`` keeps a
  step only when it lowers the cost); a fit that ends worse than its start warns
  (:class:`WorseFitWarning`) or raises (:class:`WorseFitError`, ``on_worse="raise"``),
  naming the poses with the largest residuals.
* **Uncertainty** of every parameter comes from the covariance in the fitted
  subspace, scaled by the residual's variance factor.

Units: millimetres and radians.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from .._validate import check_choice, check_int
from ..kinematics.jacobians import pose_jacobian
from ..kinematics.rotations import right_jacobian
from ..kinematics.serial import SerialRobot, as_real_array, error_names

#: Names of the 12 frame parameters, after the 4n MDH errors.
FRAME_PARAMETER_NAMES = ("base_rx", "base_ry", "base_rz", "base_x", "base_y", "base_z",
                         "tool_rx", "tool_ry", "tool_rz", "tool_x", "tool_y", "tool_z")
#: Directions with a singular value below RTOL times the largest (column-scaled,
#: weighted Jacobian at the start) are not fitted.
RTOL = 1e-7
#: A determined parameter whose standard deviation exceeds this (rad, mm) is reported
#: "weak": the poses fix it only loosely, the prior (:data:`PRIOR_RAD`) holds the rest.
LIMIT_RAD, LIMIT_MM = 1e-2, 10.0
#: The prior of the MDH errors: a real robot's table is within about these of nominal
#: (1 sigma, rad and mm). One residual row per error, ``x_k / PRIOR * noise``, keeps the
#: weakly determined directions from wandering; negligible where the poses determine them.
PRIOR_RAD, PRIOR_MM = 1e-2, 5.0
#: A parameter with more than this share (of its unit vector, column-scaled) outside
#: the fitted subspace is reported "undetermined".
NULL_SHARE = 1e-3
#: Fewer redundant equations than this: the variance factor is at least 1 (the given sigmas).
MIN_DOF = 10
#: The masks of the geometric method names.
MASKS = ("table", "frames", "all")
ON_WORSE = ("warn", "raise")


class WorseFitWarning(UserWarning):
    """A fit ended with a larger cost than its start (the start is returned)."""


class WorseFitError(ValueError):
    """A fit ended with a larger cost than its start (``on_worse="raise"``)."""


def parameter_names(n_joints: int) -> tuple:
    """Every parameter of the fit, in order: the 4n MDH errors
    (:func:`robocal.kinematics.error_names`) then :data:`FRAME_PARAMETER_NAMES`.
    ``calibrate(..., fix=[...])`` takes these names.

    >>> parameter_names(2)[:5], len(parameter_names(6))
    (('dalpha1', 'da1', 'dtheta1', 'dd1', 'dalpha2'), 36)
    """
    n_joints = check_int(n_joints, "n_joints", minimum=1)
    return tuple(error_names(n_joints)) + FRAME_PARAMETER_NAMES


def _is_angle(n_joints: int) -> np.ndarray:
    a = np.zeros(4 * n_joints + 12, dtype=bool)
    a[0:4 * n_joints:4] = a[2:4 * n_joints:4] = True
    k = 4 * n_joints
    a[k:k + 3] = a[k + 6:k + 9] = True
    return a


# --------------------------------------------------------------------------- data
@dataclass(frozen=True, eq=False)
class Data:
    """Weighted measurements: joints (N, n) rad, positions (N, 3) mm, optional
    orientations (N, 3, 3), weights 1/sigma (N, 3) 1/mm and 1/rad."""

    q: np.ndarray
    position: np.ndarray
    orientation: np.ndarray | None
    w_pos: np.ndarray
    w_ori: np.ndarray | None

    def rows(self, idx) -> "Data":
        def pick(a):
            return None if a is None else a[idx]
        return Data(self.q[idx], self.position[idx], pick(self.orientation),
                    self.w_pos[idx], pick(self.w_ori))

    @property
    def per_pose(self) -> int:
        return 3 if self.orientation is None else 6


def _weights(sigma, n_rows: int, name: str, unit: str) -> np.ndarray:
    s = as_real_array(sigma, name, f"a standard deviation > 0 in {unit}, a scalar or ({n_rows}, 3)")
    if not (s.ndim == 0 or s.shape in ((3,), (n_rows, 3))):
        raise ValueError(f"{name}: expected a scalar, (3,) or ({n_rows}, 3) standard deviations "
                         f"in {unit}, got shape {np.shape(sigma)}")
    s = np.broadcast_to(s, (n_rows, 3))
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"{name}: standard deviations must be finite and > 0 ({unit})")
    return 1.0 / s


def _check_orientation(orientation, n_rows: int) -> np.ndarray:
    R = as_real_array(orientation, "orientation", f"rotation matrices ({n_rows}, 3, 3)")
    if R.shape != (n_rows, 3, 3):
        raise ValueError(f"orientation: expected measured rotations of shape ({n_rows}, 3, 3) "
                         f"matching q, got {R.shape}")
    err = np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max(axis=(1, 2))
    bad = np.flatnonzero(~np.isfinite(err) | (err > 1e-6) | (np.linalg.det(R) < 0))
    if bad.size:
        raise ValueError(f"orientation: rows {bad[:10].tolist()} are not rotation matrices "
                         "(R R^T = I, det R = +1)")
    return R


def make_data(q, position, orientation=None, sigma_position=1.0, sigma_orientation=None) -> Data:
    """Check and weight the measurements of a fit (``q`` and ``position`` already checked)."""
    N = len(q)
    w_pos = _weights(sigma_position, N, "sigma_position", "mm")
    if orientation is None:
        return Data(q, position, None, w_pos, None)
    if sigma_orientation is None:
        raise ValueError("sigma_orientation: give the orientation's standard deviation (rad) "
                         "with orientation= (it makes radians commensurate with millimetres)")
    return Data(q, position, _check_orientation(orientation, N), w_pos,
                _weights(sigma_orientation, N, "sigma_orientation", "rad"))


# --------------------------------------------------------------------------- model
@dataclass(frozen=True, eq=False)
class State:
    """A point of the fit: table errors (4n,), base (4, 4), tool (4, 4) after the flange."""

    errors: np.ndarray
    base: np.ndarray
    tool: np.ndarray

    def robot(self, robot: SerialRobot) -> SerialRobot:
        """The robot whose ``fk`` is ``base . F(q; mdh + errors) . flange . tool``."""
        return SerialRobot(robot.mdh + self.errors.reshape(robot.n_joints, 4), self.base,
                           robot.flange @ self.tool, robot.limits, robot.joint_sign, robot.name)


def start_state(robot: SerialRobot, data: Data, rotate_tool: bool) -> State:
    """Nominal table and the robot's frames; the tool rotation from the mean measured
    orientation when it is fitted."""
    tool = np.eye(4)
    if data.orientation is not None and rotate_tool:
        R = robot.fk(data.q)[:, :3, :3]
        tool[:3, :3] = Rotation.from_matrix(np.swapaxes(R, 1, 2) @ data.orientation).mean().as_matrix()
    return State(np.zeros(4 * robot.n_joints), robot.base.copy(), tool)


def _moved(start: State, x: np.ndarray, n: int) -> State:
    """``start`` moved by the full parameter vector ``x`` (4n + 12)."""
    k = 4 * n
    base = start.base.copy()
    base[:3, :3] = Rotation.from_rotvec(x[k:k + 3]).as_matrix() @ start.base[:3, :3]
    base[:3, 3] = start.base[:3, 3] + x[k + 3:k + 6]
    inc = np.eye(4)
    inc[:3, :3] = Rotation.from_rotvec(x[k + 6:k + 9]).as_matrix()
    inc[:3, 3] = x[k + 9:k + 12]
    return State(start.errors + x[:k], base, start.tool @ inc)


def residuals(robot: SerialRobot, data: Data, state: State) -> np.ndarray:
    """Weighted residuals (N, 3) or (N, 6): positions, then orientations when measured."""
    E = state.robot(robot).fk(data.q)
    r = (E[:, :3, 3] - data.position) * data.w_pos
    if data.orientation is None:
        return r
    o = Rotation.from_matrix(E[:, :3, :3] @ np.swapaxes(data.orientation, 1, 2)).as_rotvec()
    return np.concatenate([r, o * data.w_ori], axis=1)


def jacobian(robot: SerialRobot, data: Data, state: State, x=None) -> np.ndarray:
    """Weighted d(residuals)/d(parameters) (N * per_pose, 4n + 12); with ``x`` (the
    parameters that moved ``start`` to ``state``) the rotation columns are those of
    the rotation vectors in ``x`` (exact chain rule), else of a local increment."""
    n = robot.n_joints
    J = pose_jacobian(state.robot(robot), data.q)
    J[:, :3] *= data.w_pos[:, :, None]
    if data.orientation is None:
        J = J[:, :3]
    else:
        J[:, 3:] *= data.w_ori[:, :, None]
    if x is not None:
        k = 4 * n
        J[..., k:k + 3] = J[..., k:k + 3] @ right_jacobian(-x[k:k + 3])       # left Jacobian
        J[..., k + 6:k + 9] = J[..., k + 6:k + 9] @ right_jacobian(x[k + 6:k + 9])
    return J.reshape(-1, 4 * n + 12)


# --------------------------------------------------------------------------- the fit
@dataclass(frozen=True, eq=False)
class Solution:
    """What :func:`solve` returns (internal to the calibration methods)."""

    state: State
    start: State
    x: np.ndarray              # (4n + 12,) parameters from the start
    active: np.ndarray         # (4n + 12,) bool: the mask
    basis: np.ndarray          # (4n + 12, r): x = basis @ z
    singular_values: np.ndarray  # of the active, column-scaled Jacobian at the start
    share_out: np.ndarray      # (4n + 12,) share of each parameter outside the subspace
    std: np.ndarray            # (4n + 12,) standard deviations (NaN where not fitted)
    cost_start: float
    cost: float
    variance_factor: float
    nfev: int
    history: dict
    pose_cost: np.ndarray      # (N,) squared weighted residual of every pose at the end
    covariance: np.ndarray = None  # (4n + 12, 4n + 12) of the parameters (zero where not fitted)


def _subspace(J: np.ndarray, active: np.ndarray, rtol: float):
    """The fitted directions of the active columns: basis (p, r) in parameter units,
    singular values and each parameter's share outside the subspace."""
    p = len(active)
    Ja = J[:, active]
    scale = np.linalg.norm(Ja, axis=0)
    scale = np.where(scale > 1e-300, scale, 1.0)
    s_all = np.zeros(int(active.sum()))
    if Ja.size:
        # every right singular vector (null ones too), never the (m, m) left factor
        _, s, vt = np.linalg.svd(Ja / scale, full_matrices=Ja.shape[0] < Ja.shape[1])
        s_all[:len(s)] = s
    else:
        vt = np.zeros((0, 0))
    keep = s_all > rtol * max(s_all.max(initial=0.0), 1e-300)
    basis = np.zeros((p, int(keep.sum())))
    basis[active] = (vt[keep] / scale).T
    share = np.zeros(p)
    share[active] = np.sum(vt[~keep] ** 2, axis=0) if (~keep).any() else 0.0
    return basis, s_all, share, scale


def solve(robot: SerialRobot, data: Data, active, start: State, ridge: float = 0.0,
          max_nfev: int = 200, rtol: float = RTOL, on_worse: str = "warn",
          monitor=None, tol: float = 1e-12, sigma_known: bool = False) -> Solution:
    """The masked least-squares fit from ``start`` over the ``active`` parameters.

    ``ridge`` (>= 0) pulls the MDH errors toward the nominal table with one residual
    row each, ``sqrt(ridge) |J_k| e_k`` (relative to each column's own weight).
    ``monitor(state)`` is called at every improvement (for a history). The covariance
    is scaled by the residual's variance factor, no smaller than 1 (the given sigmas)
    when ``sigma_known`` or when fewer than :data:`MIN_DOF` equations are redundant.
    """
    n = robot.n_joints
    active = np.asarray(active, bool)
    J0 = jacobian(robot, data, start, np.zeros(4 * n + 12))
    basis, s, share, _ = _subspace(J0, active, rtol)
    # the prior is weighed at the noise: the given sigmas, or without them the noise a
    # first fit without the prior shows
    sol = None
    passes = (1.0,) if sigma_known else (0.0, None)
    for i, noise in enumerate(passes):
        if noise is None:
            noise = float(np.sqrt(sol.variance_factor))
        prior = np.zeros(4 * n + 12)
        prior[:4 * n] = noise / np.where(_is_angle(n)[:4 * n], PRIOR_RAD, PRIOR_MM)
        sol = _solve_in(robot, data, active, start, ridge, max_nfev, tol, sigma_known,
                        monitor if i == len(passes) - 1 else None, basis, s, share, J0,
                        np.where(active, prior, 0.0))
    if sol.cost > sol.cost_start * (1 + 1e-12):      # cannot happen by construction; checked
        _worse(on_worse, sol.cost_start, sol.cost, sol.pose_cost)
    return sol


def _solve_in(robot, data, active, start, ridge, max_nfev, tol, sigma_known, monitor, basis, s,
              share, J0, prior) -> Solution:
    n = robot.n_joints
    col = np.linalg.norm(J0, axis=0)
    mdh = np.zeros(4 * n + 12, dtype=bool)
    mdh[:4 * n] = True
    w_ridge = np.sqrt(ridge * np.where(mdh & active, col, 0.0) ** 2 + prior ** 2)
    ridge_rows = np.flatnonzero(w_ridge > 0)
    best = {"cost": np.inf, "z": None}
    hist = {"cost": [], "seconds": []}
    t0 = time.perf_counter()

    def fun(z):
        x = basis @ z
        st = _moved(start, x, n)
        r = np.concatenate([residuals(robot, data, st).ravel(), w_ridge[ridge_rows] * x[ridge_rows]])
        c = 0.5 * float(r @ r)
        if np.isfinite(c) and c < best["cost"]:
            best.update(cost=c, z=np.array(z))
            hist["cost"].append(c)
            hist["seconds"].append(time.perf_counter() - t0)
            if monitor is not None:
                monitor(st)
        return r

    def jac(z):
        x = basis @ z
        Jd = jacobian(robot, data, _moved(start, x, n), x) @ basis
        return np.concatenate([Jd, w_ridge[ridge_rows, None] * basis[ridge_rows]])

    z0 = np.zeros(basis.shape[1])
    r0 = fun(z0)
    cost_start = 0.5 * float(r0 @ r0)
    nfev = 1
    if basis.shape[1]:
        sol = least_squares(fun, z0, jac=jac, method="trf", x_scale="jac", ftol=tol,
                            xtol=tol, gtol=tol, max_nfev=max_nfev)
        nfev += int(sol.nfev)
    z = best["z"]
    x = basis @ z
    state = _moved(start, x, n)
    rd = residuals(robot, data, state)
    pose_cost = np.sum(rd * rd, axis=1)
    m, r_dim = rd.size, basis.shape[1]
    factor = float(pose_cost.sum() / (m - r_dim)) if m > r_dim else 1.0
    if sigma_known or m - r_dim < MIN_DOF:     # the given sigmas are the floor
        factor = max(factor, 1.0)
    std = np.full(4 * n + 12, np.nan)
    cov = np.zeros((4 * n + 12, 4 * n + 12))
    if r_dim:
        A = jac(z)
        cov_z = np.linalg.pinv(A.T @ A, rcond=1e-15, hermitian=True)
        cov = basis @ cov_z @ basis.T * factor
        std[active] = np.sqrt(np.maximum(np.diag(cov)[active], 0.0))
    return Solution(state, start, x, active, basis, s, share, std, cost_start, best["cost"],
                    factor, nfev, hist, pose_cost, cov)


def _worse(on_worse: str, start: float, end: float, pose_cost) -> None:
    worst = np.argsort(-pose_cost)[:5]
    msg = (f"the fit ended with cost {end:.6g} above its start {start:.6g} (weighted squared "
           f"residuals / 2); the poses with the largest residuals are rows {worst.tolist()}")
    if on_worse == "raise":
        raise WorseFitError(msg)
    warnings.warn(msg + "; the start is returned", WorseFitWarning, stacklevel=4)


def worse_than_start(sol: Solution, on_worse: str = "warn") -> None:
    """Warn (or raise) when ``sol`` ends above its start (public check for callers that
    compose fits)."""
    if sol.cost > sol.cost_start * (1 + 1e-12):
        _worse(on_worse, sol.cost_start, sol.cost, sol.pose_cost)


def mask(n_joints: int, which: str, orientation: bool, fix=()) -> np.ndarray:
    """The active parameters of ``which`` ("table", "frames" or "all"): the tool rotation
    only with measured orientations (positions cannot see it), less ``fix`` (names of
    :func:`parameter_names`)."""
    check_choice(which, "mask", MASKS)
    names = parameter_names(n_joints)
    k = 4 * n_joints
    a = np.zeros(len(names), dtype=bool)
    if which in ("table", "all"):
        a[:k] = True
    if which in ("frames", "all"):
        a[k:] = True
        if not orientation:
            a[k + 6:k + 9] = False
    for name in check_fix(fix, n_joints):
        a[names.index(name)] = False
    return a


def check_fix(fix, n_joints: int) -> tuple:
    """``fix``: parameter names of :func:`parameter_names` to hold at their start values."""
    if fix is None:
        return ()
    if isinstance(fix, str):
        fix = (fix,)
    try:
        fix = tuple(fix)
    except TypeError:
        raise ValueError(f"fix: expected a list of parameter names, got {fix!r}") from None
    names = parameter_names(n_joints)
    bad = [f for f in fix if not isinstance(f, str) or f not in names]
    if bad:
        raise ValueError(f"fix: unknown parameter name(s) {bad}; valid are {list(names)}")
    return fix


def resolution(sol: Solution, fixed=()) -> dict:
    """Status of every parameter: "determined", "weak" (determined, with a standard
    deviation above :data:`LIMIT_RAD` / :data:`LIMIT_MM`), "undetermined" (a share in the
    directions the poses do not determine: held at its start along them), "fixed" or
    "not fitted"."""
    names = parameter_names(len(sol.x) // 4 - 3)
    limit = np.where(_is_angle(len(names) // 4 - 3), LIMIT_RAD, LIMIT_MM)
    out = {}
    for k, nm in enumerate(names):
        if nm in fixed:
            out[nm] = "fixed"
        elif not sol.active[k]:
            out[nm] = "not fitted"
        else:
            out[nm] = ("undetermined" if sol.share_out[k] > NULL_SHARE
                       else "weak" if sol.std[k] > limit[k] else "determined")
    return out


def identified(sol: Solution, ridge: float, fixed=()):
    """The :class:`~robocal.calibration.IdentifiedParameters` of a solution."""
    from .geometric import IdentifiedParameters
    n = len(sol.x) // 4 - 3
    names = parameter_names(n)
    status = resolution(sol, fixed)
    res = np.where(sol.active, 1.0 - sol.share_out, np.nan)
    nulls, partners = [], {}
    act = np.flatnonzero(sol.active)
    und = [names[k] for k in act if status[names[k]] == "undetermined"]
    if und:
        nulls.append({nm: float(sol.share_out[names.index(nm)]) for nm in und})
        for nm in und:
            partners[nm] = tuple(u for u in und if u != nm)
    return IdentifiedParameters(names, int(sol.basis.shape[1]), int(sol.active.sum()),
                                sol.singular_values, nulls, res, status, float(ridge), partners,
                                std=sol.std, covariance=sol.covariance)


# --------------------------------------------------------------------------- ridge by CV
RIDGES = (0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)
#: Share of the worst held-out poses left out of a candidate's score (at least one
#: pose): one outlier pose cannot decide the choice.
TRIM = 0.1


def trimmed_mean(sq, axis=0):
    """Mean of ``sq`` without its largest :data:`TRIM` share (at least one value when
    there are more than three) along ``axis``."""
    s = np.sort(np.asarray(sq, float), axis=axis)
    n = s.shape[axis]
    drop = max(1, int(TRIM * n)) if n > 3 else 0
    return np.take(s, np.arange(n - drop), axis=axis).mean(axis=axis)


def fold_ids(n_rows: int, folds: int, rng) -> np.ndarray:
    """Poses assigned to ``folds`` folds of (nearly) equal size, seeded."""
    return np.random.default_rng(rng).permutation(np.arange(n_rows) % folds)


def choose_ridge(robot, data: Data, active, start: State, candidates=RIDGES, folds=5, rng=0,
                 max_nfev: int = 50):
    """k-fold cross-validation of the ridge inside the given (training) poses, scored by
    the trimmed mean (:func:`trimmed_mean`) of the held-out squared position errors (mm^2).
    Returns a :class:`~robocal.calibration.RidgeChoice`."""
    from .geometric import RidgeChoice
    cand = np.asarray(candidates, float)
    if cand.ndim != 1 or cand.size == 0 or np.any(~np.isfinite(cand)) or np.any(cand < 0):
        raise ValueError(f"ridges: expected a non-empty list of finite strengths >= 0, "
                         f"got {candidates!r}")
    folds = check_int(folds, "folds", minimum=2)
    if folds > len(data.q):
        raise ValueError(f"folds: expected 2 <= folds <= {len(data.q)} (training poses), got {folds}")
    ids = fold_ids(len(data.q), folds, rng)
    sq = np.zeros((len(data.q), len(cand)))
    for f in range(folds):
        part, held = data.rows(ids != f), np.flatnonzero(ids == f)
        for k, lam in enumerate(cand):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", WorseFitWarning)
                sol = solve(robot, part, active, start, lam, max_nfev)
            d = sol.state.robot(robot).fk(data.q[held])[:, :3, 3] - data.position[held]
            sq[held, k] = np.sum(d * d, axis=1)
    score = trimmed_mean(sq, axis=0)
    best = int(np.argmin(score))
    return RidgeChoice(float(cand[best]), cand, score, folds, float(cand[best]), "trimmed", sq)
