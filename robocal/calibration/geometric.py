"""Geometric calibration from full poses, identifiability-aware (the ``"geometric"`` method).

:func:`fit_geometric` identifies, in *one* weighted least-squares problem,

* the MDH table errors (4n, rad and mm),
* the base frame (the robot's world frame in the measuring frame: a rotation
  vector ``base_rx..rz`` rad about the measuring axes and ``base_x..z`` mm), and
* the full tool pose (the measured frame in the flange frame: ``tool_rx..rz``
  rad about its own axes and ``tool_x..z`` mm),

from measured positions and, when given, measured orientations (a laser
tracker's 6-DoF probe measures both). The model of pose ``i`` is
``E_i = B . F(q_i; mdh + e) . T``; its residuals are

    r_p = (p(E_i) - m_i) / sigma_position                (3 per pose)
    r_o = log(R(E_i) R_i^T)^vee / sigma_orientation      (3 per pose, rotation vector
                                                          in the measuring frame)

so a millimetre and a radian are made commensurate by the measurement
uncertainties, and a pose gives six equations instead of three. The fit is
Gauss-Newton on the analytic Jacobian (:func:`pose_jacobian`), with the MDH
errors pulled toward the nominal table by a ridge term

    lambda * sum_k d_k e_k^2 ,   d_k = (J^T J)_kk  (the column's own weight),

(the frames are not penalised: they have no nominal value). ``lambda`` is
chosen by k-fold cross-validation *inside the training poses*
(:func:`choose_ridge`: the held-out folds' position error), so no test pose is
ever seen. :func:`identified_parameters` says which parameters a set of poses
determines (SVD of the identification Jacobian: exact null directions, and the
data's share of each estimate under the chosen ridge).
Units: millimetres and radians.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .._validate import check_int
from ..kinematics.jacobians import pose_jacobian
from ..kinematics.rotations import rotvec_to_rotation
from ..kinematics.serial import SerialRobot, as_real_array, check_joints, error_names
from .problem import Fit

#: Names of the 12 frame parameters, after the 4n MDH errors.
POSE_FRAME_PARAMETERS = ("base_rx", "base_ry", "base_rz", "base_x", "base_y", "base_z",
                         "tool_rx", "tool_ry", "tool_rz", "tool_x", "tool_y", "tool_z")
#: Ridge strengths tried by :func:`choose_ridge` (relative to each column's own weight).
RIDGES = (0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)
#: Folds of the cross-validation.
FOLDS = "loo"


# --------------------------------------------------------------------------- model
def parameter_names(n_joints: int) -> tuple:
    """The 4n MDH error names (:func:`robocal.kinematics.error_names`) then :data:`POSE_FRAME_PARAMETERS`."""
    return tuple(error_names(n_joints)) + POSE_FRAME_PARAMETERS


def _end_robot(robot: SerialRobot, errors, base, tool) -> SerialRobot:
    """The robot whose ``fk`` is ``base . F(q; mdh + errors) . flange . tool``."""
    e = np.asarray(errors, float).reshape(robot.n_joints, 4)
    return SerialRobot(robot.mdh + e, np.asarray(base, float), robot.flange @ tool,
                       robot.limits, robot.joint_sign, robot.name)




def _rotation_residual(R_pred, R_meas) -> np.ndarray:
    """log(R_pred R_meas^T)^vee, (N, 3) rad, in the measuring frame."""
    return Rotation.from_matrix(R_pred @ np.swapaxes(R_meas, -1, -2)).as_rotvec()


def _mean_rotation(R) -> np.ndarray:
    return Rotation.from_matrix(R).mean().as_matrix()


@dataclass(frozen=True, eq=False)
class _Data:
    q: np.ndarray                # (N, n)
    position: np.ndarray         # (N, 3) mm
    orientation: np.ndarray | None   # (N, 3, 3)
    w_pos: np.ndarray            # (N, 3) 1/mm
    w_ori: np.ndarray | None     # (N, 3) 1/rad

    def rows(self, idx) -> "_Data":
        def pick(a):
            return None if a is None else a[idx]
        return _Data(self.q[idx], self.position[idx], pick(self.orientation),
                     self.w_pos[idx], pick(self.w_ori))


def _residual_jacobian(robot, data: _Data, errors, base, tool, jac=True):
    end = _end_robot(robot, errors, base, tool)
    E = end.fk(data.q)
    rp = (E[:, :3, 3] - data.position) * data.w_pos
    parts = [rp]
    if data.orientation is not None:
        parts.append(_rotation_residual(E[:, :3, :3], data.orientation) * data.w_ori)
    r = np.concatenate(parts, axis=1).ravel()
    if not jac:
        return r, None
    J = pose_jacobian(end, data.q)
    J[:, :3] *= data.w_pos[:, :, None]
    if data.orientation is None:
        J = J[:, :3]
    else:
        J[:, 3:] *= data.w_ori[:, :, None]
    return r, J.reshape(len(r), -1)


def _active(n_joints: int, orientation: bool) -> np.ndarray:
    """Columns fitted: all but the tool rotation when no orientation is measured
    (positions cannot see it)."""
    a = np.ones(4 * n_joints + 12, dtype=bool)
    if not orientation:
        a[4 * n_joints + 6:4 * n_joints + 9] = False
    return a


@dataclass(frozen=True, eq=False)
class _State:
    errors: np.ndarray   # (4n,)
    base: np.ndarray     # (4, 4)
    tool: np.ndarray     # (4, 4)


def _gauss_newton(robot, data: _Data, start: _State, ridge: float, iterations: int,
                  tol: float = 1e-12):
    """Ridge-penalised Gauss-Newton; returns the final state and the penalised cost history."""
    n = robot.n_joints
    act = _active(n, data.orientation is not None)
    mdh = np.zeros(4 * n + 12, dtype=bool)
    mdh[:4 * n] = True
    s = start
    costs = []
    for _ in range(int(iterations)):
        r, J = _residual_jacobian(robot, data, s.errors, s.base, s.tool)
        x_mdh = np.zeros(4 * n + 12)
        x_mdh[:4 * n] = s.errors
        JtJ = J.T @ J
        d = np.where(mdh & act, np.diag(JtJ), 0.0) * ridge
        costs.append(float(r @ r + np.sum(d * x_mdh ** 2)))
        A = (JtJ + np.diag(d))[np.ix_(act, act)]
        g = (J.T @ r + d * x_mdh)[act]
        scale = np.sqrt(np.maximum(np.diag(A), 0.0))
        # a column the poses cannot see (e.g. theta of the last joint with the probe on
        # its axis) would overflow the scaling: leave it unscaled, lstsq gives it no step
        scale = np.where(scale > 1e-12 * max(scale.max(), 1e-300), scale, 1.0)
        step = np.zeros(4 * n + 12)
        step[act] = -np.linalg.lstsq(A / scale / scale[:, None], g / scale,
                                     rcond=1e-12)[0] / scale
        s = _apply_step(s, step, n)
        moved = np.max(np.abs(step * np.sqrt(np.maximum(np.diag(JtJ), 0))))
        if moved < tol * max(1.0, np.sqrt(r @ r)):
            break
    return s, costs


def _apply_step(s: _State, step, n) -> _State:
    k = 4 * n
    base = s.base.copy()
    base[:3, :3] = rotvec_to_rotation(step[k:k + 3]) @ s.base[:3, :3]
    base[:3, 3] = s.base[:3, 3] + step[k + 3:k + 6]
    inc = np.eye(4)
    inc[:3, :3] = rotvec_to_rotation(step[k + 6:k + 9])
    inc[:3, 3] = step[k + 9:k + 12]
    return _State(s.errors + step[:k], base, s.tool @ inc)


def _start(robot, data: _Data) -> _State:
    """Nominal table; the tool rotation from the mean measured orientation."""
    tool = np.eye(4)
    if data.orientation is not None:
        R = robot.fk(data.q)[:, :3, :3]
        tool[:3, :3] = _mean_rotation(np.swapaxes(R, 1, 2) @ data.orientation)
    return _State(np.zeros(4 * robot.n_joints), robot.base.copy(), tool)


# --------------------------------------------------------------------------- inputs
def _weights(sigma, n_rows: int, name: str, unit: str) -> np.ndarray:
    s = as_real_array(sigma, name, f"a standard deviation > 0 in {unit}, a scalar or ({n_rows}, 3)")
    s = np.broadcast_to(s, (n_rows, 3)) if s.ndim == 0 or s.shape in ((3,), (n_rows, 3)) else None
    if s is None:
        raise ValueError(f"{name}: expected a scalar, (3,) or ({n_rows}, 3) standard deviations "
                         f"in {unit}, got shape {np.shape(sigma)}")
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"{name}: standard deviations must be finite and > 0 ({unit})")
    return 1.0 / s


def _check_orientation(orientation, n_rows: int) -> np.ndarray:
    R = as_real_array(orientation, "orientation", f"rotation matrices ({n_rows}, 3, 3)")
    if R.shape != (n_rows, 3, 3):
        raise ValueError(f"orientation: expected measured rotations of shape ({n_rows}, 3, 3) "
                         f"matching q, got {R.shape}")
    err = np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(R)
    bad = np.flatnonzero(~np.isfinite(err) | (err > 1e-6) | (det < 0))
    if bad.size:
        raise ValueError(f"orientation: rows {bad[:10].tolist()} are not rotation matrices "
                         "(R R^T = I, det R = +1)")
    return R


def _data(problem, orientation, sigma_position, sigma_orientation) -> _Data:
    N = len(problem.q)
    w_pos = _weights(sigma_position, N, "sigma_position", "mm")
    if orientation is None:
        return _Data(problem.q, problem.measured, None, w_pos, None)
    if sigma_orientation is None:
        raise ValueError("sigma_orientation: give the orientation's standard deviation (rad) "
                         "with orientation= (it makes radians commensurate with millimetres)")
    R = _check_orientation(orientation, N)
    return _Data(problem.q, problem.measured, R, w_pos,
                 _weights(sigma_orientation, N, "sigma_orientation", "rad"))


# --------------------------------------------------------------------------- ridge by CV
@dataclass(frozen=True, eq=False)
class RidgeChoice:
    """The cross-validated ridge strength of :func:`fit_geometric` (dimensionless).

    Attributes
    ----------
    ridge : float
        The chosen strength (see ``rule``).
    candidates : (K,) array
        Strengths tried.
    cv_mse : (K,) array
        Held-out position MSE of each candidate over the training poses, mm^2.
    folds : int
        Folds (the number of poses for leave-one-pose-out).
    best : float
        The candidate with the smallest ``cv_mse``.
    rule : str
        "min": ``ridge = best``; "significant": the weakest candidate whose
        held-out squared errors are not significantly larger than the best's
        (paired over the poses: mean difference <= 2 standard errors), so a
        prior is used only where the training poses show that it helps.
    pose_errors : (N, K) array
        Held-out squared position error of every training pose, mm^2.
    """

    ridge: float
    candidates: np.ndarray
    cv_mse: np.ndarray
    folds: int
    best: float = float("nan")
    rule: str = "min"
    pose_errors: np.ndarray = field(default=None, repr=False)


def _fold_ids(n_rows: int, folds: int, rng) -> np.ndarray:
    ids = np.arange(n_rows) % folds
    return np.random.default_rng(rng).permutation(ids)


def choose_ridge(robot, data: _Data, candidates=RIDGES, folds=FOLDS, iterations=8,
                 rng=0, rule="significant") -> RidgeChoice:
    """k-fold cross-validation of the ridge strength inside the given (training) poses.

    Each candidate is fitted on k-1 folds (frames included) and scored by the
    position MSE (mm^2, unweighted) of the fold left out; only ``data`` is
    seen. Returns a :class:`RidgeChoice`.
    """
    cand = np.asarray(candidates, float)
    if cand.ndim != 1 or cand.size == 0 or np.any(~np.isfinite(cand)) or np.any(cand < 0):
        raise ValueError(f"ridges: expected a non-empty list of finite strengths >= 0, "
                         f"got {candidates!r}")
    if isinstance(folds, str) and folds == "loo":
        return _choose_ridge_loo(robot, data, cand, iterations, rule)
    folds = int(folds)
    if folds < 2 or folds > len(data.q):
        raise ValueError(f"folds: expected 2 <= folds <= {len(data.q)} (training poses), "
                         f"got {folds}")
    ids = _fold_ids(len(data.q), folds, rng)
    sq = np.zeros((len(data.q), len(cand)))
    for f in range(folds):
        fit_rows, held = np.flatnonzero(ids != f), np.flatnonzero(ids == f)
        part = data.rows(fit_rows)
        state = _start(robot, part)
        for k in np.argsort(-cand):          # strong to weak, warm-started
            state, _ = _gauss_newton(robot, part, state, cand[k], iterations)
            end = _end_robot(robot, state.errors, state.base, state.tool)
            d = end.fk(data.q[held])[:, :3, 3] - data.position[held]
            sq[held, k] = np.sum(d * d, axis=1)
    return _decide(cand, sq, folds, rule)


def _decide(cand, sq, folds, rule) -> RidgeChoice:
    """Apply ``rule`` to the per-pose held-out squared errors ``sq`` (N, K)."""
    if rule not in ("min", "significant"):
        raise ValueError(f"rule: expected 'min' or 'significant', got {rule!r}")
    cv = sq.mean(axis=0)
    best = int(np.argmin(cv))
    choice = best
    if rule == "significant":
        for k in np.argsort(cand):            # weakest first
            diff = sq[:, k] - sq[:, best]
            se = diff.std(ddof=1) / np.sqrt(len(diff)) if len(diff) > 1 else 0.0
            if diff.mean() <= 2.0 * se:
                choice = int(k)
                break
    return RidgeChoice(float(cand[choice]), cand, cv, folds, float(cand[best]), rule, sq)


def _loo_position_errors(robot, data: _Data, state: _State, ridge: float) -> np.ndarray:
    """Leave-one-pose-out position errors (N, 3) mm of the ridge fit, linearised at ``state``:
    the pose's block of the hat matrix ``H = J (J^T J + D)^-1 J^T`` gives
    ``r_(-i) = (I - H_ii)^-1 r_i`` (exact for a linear model)."""
    n = robot.n_joints
    act = _active(n, data.orientation is not None)
    r, J = _residual_jacobian(robot, data, state.errors, state.base, state.tool)
    J = J[:, act]
    JtJ = J.T @ J
    d = np.zeros(len(JtJ))
    d[:act[:4 * n].sum()] = ridge * np.diag(JtJ)[:act[:4 * n].sum()]
    G = np.linalg.pinv(JtJ + np.diag(d), rcond=1e-13, hermitian=True)
    m = 3 if data.orientation is None else 6
    Jb = J.reshape(len(data.q), m, -1)
    H = np.einsum("nik,njk->nij", Jb @ G, Jb)                # (N, m, m) diagonal blocks
    rb = r.reshape(len(data.q), m)
    loo = np.linalg.solve(np.eye(m) - H, rb[..., None])[..., 0]
    return loo[:, :3] / data.w_pos


def _choose_ridge_loo(robot, data: _Data, cand, iterations, rule) -> RidgeChoice:
    """Linearised leave-one-pose-out cross-validation (see :func:`choose_ridge`)."""
    sq = np.zeros((len(data.q), len(cand)))
    state = _start(robot, data)
    for k in np.argsort(-cand):
        state, _ = _gauss_newton(robot, data, state, cand[k], iterations)
        e = _loo_position_errors(robot, data, state, cand[k])
        sq[:, k] = np.sum(e * e, axis=1)
    return _decide(cand, sq, len(data.q), rule)


# --------------------------------------------------------------------------- method
def fit_geometric(problem, rng=None, orientation=None, sigma_position=1.0,
                  sigma_orientation=None, prior="cv", ridges=RIDGES, folds=FOLDS,
                  rule="significant", iterations=20) -> Fit:
    """MDH errors, base and full tool pose in one weighted fit (``method="geometric"``).

    Parameters
    ----------
    problem : Problem
        From :func:`robocal.calibration.make_problem` (``calibrate`` builds it):
        robot (framed when ``base=tool="estimate"``: then the fit starts from
        those frames and re-estimates them jointly), joints (N, n) rad,
        measured positions (N, 3) mm.
    rng : seed or numpy Generator
        Assigns the poses to the cross-validation folds (default seed 0).
    orientation : (N, 3, 3) array, optional
        Measured orientations of the probe frame in the measuring frame
        (e.g. :attr:`robocal.data.IPAData.orientation`). Without it only positions
        are fitted and the tool rotation is not estimated.
    sigma_position : float, (3,) or (N, 3) array
        Standard deviation of each position value, mm (weights ``1/sigma``).
    sigma_orientation : float, (3,) or (N, 3) array
        Standard deviation of the orientation, rad, per axis of the
        rotation-vector residual; required with ``orientation``. The ratio
        ``sigma_position / sigma_orientation`` (mm per rad) is what weighs
        orientations against positions.
    prior : "cv", "none" or float
        Ridge toward the nominal table (strength relative to each parameter's
        own information, ``lambda (J^T J)_kk e_k^2``): "cv" chooses it by
        ``folds``-fold cross-validation inside the training poses among
        ``ridges`` (:func:`choose_ridge`); "none" = 0 (plain least squares,
        minimum-norm in the directions the data does not determine); a float
        fixes it.
    ridges : sequence of float
        Candidates for "cv" (default :data:`RIDGES`).
    folds : int or "loo"
        Folds for "cv" (default "loo": linearised leave-one-pose-out; an integer
        k: k-fold, poses assigned by ``rng``).
    iterations : int
        Most Gauss-Newton iterations.

    Returns
    -------
    Fit
        ``errors`` (n, 4) rad/mm; ``robot`` the calibrated robot in the
        measuring frame, its ``base`` the fitted base and its ``flange`` the
        flange followed by the fitted tool pose, so ``robot.fk(q)`` is the
        predicted probe pose (N, 4, 4); ``info``: "base" (4, 4), "tool"
        (4, 4, the probe frame in the last joint frame: ``robot.flange``, the
        flange frame when the nominal flange is the identity, as on the UR10), "ridge",
        "ridge_choice" (:class:`RidgeChoice` or None), "orientation" (bool),
        "identified" (:class:`IdentifiedParameters` at the solution).

    Examples
    --------
    >>> from robocal import ur10, sample_joints, calibrate
    >>> r = ur10(); q = sample_joints(r, 30, rng=0)
    >>> true = r.with_errors(np.full((6, 4), 1e-3))
    >>> E = true.fk(q)
    >>> res = calibrate(r, q, E[:, :3, 3], method="geometric", orientation=E[:, :3, :3],
    ...                 sigma_position=0.01, sigma_orientation=1e-5, prior="none")
    >>> bool(np.abs(res.robot.fk(q) - E).max() < 1e-8)
    True
    """
    iterations = check_int(iterations, "iterations", minimum=1)
    t0 = time.perf_counter()
    robot = problem.robot
    data = _data(problem, orientation, sigma_position, sigma_orientation)
    choice = None
    if isinstance(prior, str) and prior == "cv":
        choice = choose_ridge(robot, data, ridges, folds, rng=0 if rng is None else rng,
                              rule=rule)
        ridge = choice.ridge
    elif isinstance(prior, str) and prior == "none":
        ridge = 0.0
    elif isinstance(prior, (int, float, np.floating, np.integer)) and not isinstance(prior, bool) \
            and np.isfinite(prior) and prior >= 0:
        ridge = float(prior)
    else:
        raise ValueError(f"prior: expected 'cv', 'none' or a ridge strength >= 0, got {prior!r}")
    state, costs = _gauss_newton(robot, data, _start(robot, data), ridge, iterations)
    end = _end_robot(robot, state.errors, state.base, state.tool)
    d = end.fk(problem.q)[:, :3, 3] - problem.measured
    train = float(np.mean(np.sum(d * d, axis=1)))
    val = float("nan")
    if problem.q_val is not None:
        dv = end.fk(problem.q_val)[:, :3, 3] - problem.measured_val
        val = float(np.mean(np.sum(dv * dv, axis=1)))
    hist = {"train_mse": [train], "val_mse": [val], "seconds": [time.perf_counter() - t0],
            "cost": costs}
    ident = identified_parameters(end, problem.q, orientation is not None,
                                  ridge=ridge, weights=(data.w_pos, data.w_ori))
    info = {"base": state.base, "tool": robot.flange @ state.tool,
            "ridge": ridge, "ridge_choice": choice, "orientation": orientation is not None,
            "identified": ident, "iterations": len(costs)}
    act = _active(robot.n_joints, orientation is not None)
    names = tuple(np.asarray(parameter_names(robot.n_joints))[act].tolist())
    return Fit(state.errors.reshape(robot.n_joints, 4), hist, names, info, robot=end)


# --------------------------------------------------------------------------- what is determined
@dataclass(frozen=True, eq=False)
class IdentifiedParameters:
    """Which parameters a set of poses determines (:func:`identified_parameters`).

    Attributes
    ----------
    names : tuple of str
        The 4n MDH errors then the 12 frame parameters (:func:`parameter_names`).
    rank : int
        Rank of the weighted, column-normalised identification Jacobian (of the
        active columns).
    n_parameters : int
        Active columns (36 with orientation, 33 without: no tool rotation).
    singular_values : (n_parameters,) array
        Of that Jacobian, descending (dimensionless).
    null_directions : list of dict
        Exact redundancies (singular values below ``rtol``): name -> coefficient
        of a unit direction in normalised coordinates, the largest entries.
    resolution : (4n + 12,) array
        Diagonal of the model-resolution matrix ``(J^T J + D)^-1 J^T J`` under
        the ridge ``D`` (1: the data alone fixes that parameter; 0: the prior
        or a redundancy does; NaN: not fitted).
    status : dict name -> str
        "determined" (resolution >= 0.9: the data alone fixes it), "combination"
        (it lies partly in an exact null direction: the poses fix only a
        combination of it with the parameters in ``partners``), "weak"
        (resolution < 0.9 from a weak direction: the prior fixes part of it)
        or "not fitted".
    ridge : float
    partners : dict name -> tuple of str
        For each "combination" parameter, the parameters sharing its null
        directions (e.g. ``dd2`` with ``dd3``, ``dd4``: parallel joints).
    """

    names: tuple
    rank: int
    n_parameters: int
    singular_values: np.ndarray
    null_directions: list
    resolution: np.ndarray
    status: dict
    ridge: float
    partners: dict = field(default_factory=dict)

    def table(self) -> str:
        """A markdown table: parameter | data's share (resolution) | status."""
        rows = ["| parameter | share fixed by the data | status |", "|---|---|---|"]
        for nm, r in zip(self.names, self.resolution):
            st = self.status[nm]
            if st == "combination":
                st += " with " + ", ".join(self.partners.get(nm, ()))
            rows.append(f"| {nm} | {'—' if np.isnan(r) else f'{r:.2f}'} | {st} |")
        return "\n".join(rows)

    def by_status(self) -> dict:
        """status -> list of parameter names."""
        out = {}
        for nm in self.names:
            out.setdefault(self.status[nm], []).append(nm)
        return out


def identified_parameters(robot, q, orientation=True, ridge=0.0, weights=None,
                          sigma_position=1.0, sigma_orientation=1e-3, rtol=1e-6,
                          tol=None) -> IdentifiedParameters:
    """Which MDH and frame parameters the poses ``q`` determine.

    Parameters
    ----------
    robot : SerialRobot
        The (framed or calibrated) robot to linearise at; its ``base`` and
        ``flange`` are the base and tool.
    q : (N, n) array
        The poses, rad.
    orientation : bool
        Whether orientations are measured too (6 equations a pose, tool
        rotation fitted) or positions only.
    ridge : float
        The prior's strength as in :func:`fit_geometric` (0: exact rank only).
    weights : (w_pos (N, 3) 1/mm, w_ori (N, 3) 1/rad or None), optional
        Residual weights; default from ``sigma_position`` (mm) and
        ``sigma_orientation`` (rad).
    rtol : float
        Singular values below ``rtol`` times the largest count as zero.

    Returns
    -------
    IdentifiedParameters

    Examples
    --------
    >>> from robocal import ur10, sample_joints
    >>> r = ur10()
    >>> ip = identified_parameters(r, sample_joints(r, 80, rng=0), orientation=False)
    >>> ip.n_parameters - ip.rank      # redundancies of a position-only fit
    10
    """
    q = check_joints(q, robot.n_joints).reshape(-1, robot.n_joints)
    n = robot.n_joints
    if weights is None:
        weights = (np.full((len(q), 3), 1.0 / sigma_position),
                   np.full((len(q), 3), 1.0 / sigma_orientation) if orientation else None)
    w_pos, w_ori = weights
    J = pose_jacobian(robot, q)
    J[:, :3] *= w_pos[:, :, None]
    if orientation:
        J[:, 3:] *= w_ori[:, :, None]
    else:
        J = J[:, :3]
    J = J.reshape(-1, 4 * n + 12)
    act = _active(n, orientation)
    names = parameter_names(n)
    Ja = J[:, act]
    scale = np.linalg.norm(Ja, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    _, s, vt = np.linalg.svd(Ja / scale, full_matrices=False)
    rank = int(np.sum(s > rtol * s[0]))
    act_names = np.asarray(names)[act]
    nulls = []
    for v in vt[rank:]:
        big = np.argsort(-np.abs(v))[:4]
        nulls.append({str(act_names[k]): float(v[k]) for k in big if abs(v[k]) > 0.05})
    JtJ = (Ja / scale).T @ (Ja / scale)
    d = np.zeros(act.sum())
    d[:act[:4 * n].sum()] = ridge           # MDH columns come first among the active ones
    res = np.full(4 * n + 12, np.nan)
    if ridge > 0:
        res[act] = np.diag(np.linalg.solve(JtJ + np.diag(d), JtJ))
    else:
        res[act] = np.diag(np.linalg.pinv(JtJ, rcond=rtol ** 2) @ JtJ)
    null_part = np.zeros(4 * n + 12)          # share of each parameter in the null space
    if rank < len(s):
        null_part[act] = np.sum(vt[rank:] ** 2, axis=0)
    partners = {}
    for nm, k in zip(names, range(4 * n + 12)):
        if null_part[k] > 1e-6:
            group = set()
            for dct in nulls:
                if nm in dct:
                    group.update(dct)
            partners[nm] = tuple(sorted(group - {nm}, key=names.index))
    status = {}
    for k, (nm, r) in enumerate(zip(names, res)):
        status[nm] = ("not fitted" if np.isnan(r) else "determined" if r >= 0.9
                      else "combination" if null_part[k] > 1e-6 else "weak")
    return IdentifiedParameters(tuple(names), rank, int(act.sum()), s, nulls, res, status,
                                float(ridge), partners)
