"""The geometric methods of :func:`robocal.calibrate` as masks of the one fit
(:mod:`robocal.calibration.fit`), and what a set of poses determines.

* ``"lm"`` (:func:`fit_lm`): the MDH table errors, the frames held (given or
  estimated);
* ``"geometric"`` (:func:`fit_geometric`): the table, the base and the tool
  jointly, on positions and, when given, orientations weighted by the tracker's
  sigma, optionally with a ridge toward the nominal table chosen inside the
  training poses (:func:`robocal.calibration.fit.choose_ridge`).

Both keep only what the poses determine (the rest stays at nominal and is
reported "undetermined" in ``info["identified"]``), return their best iterate and
take ``fix=[...]`` (names of :func:`parameter_names`) to hold chosen parameters.
Units: millimetres and radians.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_choice, check_int
from ..kinematics.jacobians import pose_jacobian
from ..kinematics.serial import check_joints
from . import fit as F
from .fit import RIDGES, parameter_names
from .problem import Fit

#: Names of the 12 frame parameters, after the 4n MDH errors.
POSE_FRAME_PARAMETERS = F.FRAME_PARAMETER_NAMES
FOLDS = 5


@dataclass(frozen=True, eq=False)
class RidgeChoice:
    """The cross-validated ridge strength of :func:`fit_geometric` (dimensionless).

    Attributes
    ----------
    ridge : float
        The chosen strength.
    candidates : (K,) array
        Strengths tried.
    cv_mse : (K,) array
        Held-out score of each candidate over the training poses, mm^2: the trimmed
        mean (:func:`robocal.calibration.fit.trimmed_mean`) of the poses' held-out
        squared position errors, so one outlier pose cannot decide.
    folds : int
    best : float
        The candidate with the smallest ``cv_mse``.
    rule : str
        "trimmed" (files of earlier versions: "min" or "significant").
    pose_errors : (N, K) array
        Held-out squared position error of every training pose, mm^2.
    """

    ridge: float
    candidates: np.ndarray
    cv_mse: np.ndarray
    folds: int
    best: float = float("nan")
    rule: str = "trimmed"
    pose_errors: np.ndarray = field(default=None, repr=False)


def _ridge(prior) -> float | None:
    """"cv" -> None (choose), "none" -> 0, a float >= 0 -> itself."""
    if isinstance(prior, str) and prior in ("cv", "none"):
        return None if prior == "cv" else 0.0
    if isinstance(prior, (int, float, np.floating, np.integer)) and not isinstance(prior, bool) \
            and np.isfinite(prior) and prior >= 0:
        return float(prior)
    raise ValueError(f"prior: expected 'cv', 'none' or a ridge strength >= 0, got {prior!r}")


def _history(problem, t0):
    hist = {"train_mse": [], "val_mse": [], "seconds": []}

    def monitor(robot):
        d = robot.fk(problem.q)[:, :3, 3] - problem.measured
        hist["train_mse"].append(float(np.mean(np.sum(d * d, axis=1))))
        if problem.q_val is None:
            hist["val_mse"].append(float("nan"))
        else:
            dv = robot.fk(problem.q_val)[:, :3, 3] - problem.measured_val
            hist["val_mse"].append(float(np.mean(np.sum(dv * dv, axis=1))))
        hist["seconds"].append(time.perf_counter() - t0)
    return hist, monitor


def fit_masked(problem, which, rng=None, orientation=None, sigma_position=None,
               sigma_orientation=None, prior="none", ridges=None, folds=None, fix=(),
               max_nfev=200, on_worse="warn", tol=1e-12) -> Fit:
    """The one fit with mask ``which`` ("table", "frames", "all"); see :func:`fit_geometric`."""
    t0 = time.perf_counter()
    robot = problem.robot
    n = robot.n_joints
    max_nfev = check_int(max_nfev, "max_nfev", minimum=1)
    check_choice(on_worse, "on_worse", F.ON_WORSE)
    fixed = F.check_fix(fix, n)
    known = sigma_position is not None
    data = F.make_data(problem.q, problem.measured, orientation,
                       1.0 if sigma_position is None else sigma_position, sigma_orientation)
    active = F.mask(n, which, orientation is not None, fixed)
    start = F.start_state(robot, data, bool(active[4 * n + 6:4 * n + 9].any()))
    ridge, choice = _ridge(prior), None
    if ridge is not None and (folds is not None or ridges is not None):
        raise ValueError(f"folds, ridges: they choose the ridge by cross-validation, with "
                         f"prior='cv'; got prior={prior!r}")
    if ridge is None:
        folds = check_int(FOLDS if folds is None else folds, "folds", minimum=2)
        choice = F.choose_ridge(robot, data, active, start,
                                RIDGES if ridges is None else ridges, folds,
                                0 if rng is None else rng)
        ridge = choice.ridge
    hist, monitor = _history(problem, t0)
    sol = F.solve(robot, data, active, start, ridge, max_nfev, on_worse=on_worse, tol=tol,
                  sigma_known=known,
                  monitor=lambda st: monitor(st.robot(robot)))
    end = sol.state.robot(robot)
    if not hist["train_mse"]:
        monitor(end)
    hist = {**hist, "cost": sol.history["cost"]}
    ident = F.identified(sol, ridge, fixed)
    info = {"base": sol.state.base, "tool": robot.flange @ sol.state.tool,
            "tool_step": sol.state.tool, "ridge": ridge,
            "ridge_choice": choice, "orientation": orientation is not None,
            "identified": ident, "nfev": sol.nfev, "mask": which, "fixed": list(fixed),
            "undetermined": ident.by_status().get("undetermined", []),
            "cost_start": sol.cost_start, "cost": sol.cost}
    names = tuple(np.asarray(parameter_names(n))[active].tolist())
    return Fit(sol.state.errors.reshape(n, 4), hist, names, info, robot=end)


def refit(robot, data, ridge: float = 0.0, which: str = "all", max_nfev: int = 50):
    """The calibrated robot of the one fit on ``data`` (a :class:`robocal.calibration.fit.Data`)
    from ``robot``'s nominal table and frames (the inner fits of cross-validation)."""
    active = F.mask(robot.n_joints, which, data.orientation is not None)
    start = F.start_state(robot, data, bool(active[4 * robot.n_joints + 6:].any()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", F.WorseFitWarning)
        return F.solve(robot, data, active, start, ridge, max_nfev).state.robot(robot)


def fit_lm(problem, rng=None, max_nfev=200, fix=(), sigma_position=None, on_worse="warn",
           tol=1e-12) -> Fit:
    """The MDH table errors with the frames held (``method="lm"``): the one fit with
    the "table" mask on positions, trust-region least squares in the subspace the
    poses determine (the rest stays at nominal, ``info["identified"]``)."""
    fit = fit_masked(problem, "table", rng, None, sigma_position, None, "none", fix=fix,
                     max_nfev=max_nfev, on_worse=on_worse, tol=tol)
    info = {k: v for k, v in fit.info.items() if k not in ("base", "tool", "tool_step")}
    return Fit(fit.errors, fit.history, fit.parameters, info)


def fit_geometric(problem, rng=None, orientation=None, sigma_position=None,
                  sigma_orientation=None, prior="none", ridges=None, folds=None, fix=(),
                  max_nfev=200, on_worse="warn", tol=1e-12) -> Fit:
    """MDH errors, base and full tool pose in one weighted fit (``method="geometric"``).

    Parameters
    ----------
    problem : Problem
        From :func:`robocal.calibration.make_problem` (``calibrate`` builds it):
        robot (framed when ``base=tool="estimate"``: the fit starts from those
        frames and re-estimates them jointly), joints (N, n) rad, measured
        positions (N, 3) mm.
    rng : seed or numpy Generator
        Assigns the poses to the cross-validation folds of ``prior="cv"`` (default 0).
    orientation : (N, 3, 3) array, optional
        Measured orientations of the probe frame in the measuring frame. Without
        it only positions are fitted and the tool rotation is not estimated.
    sigma_position : None, float, (3,) or (N, 3) array
        Standard deviation of each position value, mm (weights ``1/sigma``); the
        reported standard deviations are no smaller than these sigmas imply. None:
        unknown, weights of 1/mm and the noise estimated from the residuals.
    sigma_orientation : float, (3,) or (N, 3) array
        Standard deviation of the orientation, rad; required with ``orientation``.
    prior : "none", "cv" or float
        Ridge toward the nominal table (strength relative to each parameter's own
        information): "none" = 0; "cv" chosen by ``folds``-fold cross-validation
        inside the training poses among ``ridges`` (a trimmed score); a float fixes it.
    fix : list of str
        Parameters held at their start (names of :func:`parameter_names`).
    max_nfev : int
        Most evaluations of the residuals.
    tol : float
        Tolerance of scipy's ``least_squares`` on the cost, the step and the gradient.
    on_worse : "warn" or "raise"
        What a fit ending above its start does (:class:`robocal.calibration.WorseFitWarning`,
        :class:`robocal.calibration.WorseFitError`).

    Returns
    -------
    Fit
        ``errors`` (n, 4) rad/mm; ``robot`` the calibrated robot in the measuring
        frame (``robot.fk(q)`` the predicted probe pose); ``info``: "base", "tool"
        (4, 4), "ridge", "ridge_choice", "orientation", "identified"
        (:class:`IdentifiedParameters`: "determined" or "undetermined" per
        parameter, standard deviations), "undetermined" (names), "std".

    Examples
    --------
    >>> from robocal import ur10, sample_joints, calibrate
    >>> r = ur10(); q = sample_joints(r, 30, rng=0)
    >>> true = r.with_errors(np.full((6, 4), 1e-3))
    >>> E = true.fk(q)
    >>> res = calibrate(r, q, E[:, :3, 3], method="geometric", orientation=E[:, :3, :3],
    ...                 sigma_position=0.01, sigma_orientation=1e-5)
    >>> bool(np.abs(res.robot.fk(q) - E).max() < 1e-6)     # mm and rotation entries
    True
    """
    return fit_masked(problem, "all", rng, orientation, sigma_position, sigma_orientation,
                      prior, ridges, folds, fix, max_nfev, on_worse, tol)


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
        For a fit (``info["identified"]``): "determined", "undetermined" (it has a
        share in directions the poses do not determine: held at nominal along them),
        "fixed" or "not fitted". From :func:`identified_parameters`:
        "determined" (resolution >= 0.9: the data alone fixes it), "combination"
        (it lies partly in an exact null direction: the poses fix only a
        combination of it with the parameters in ``partners``), "weak"
        (resolution < 0.9 from a weak direction: the prior fixes part of it)
        or "not fitted".
    ridge : float
    std : (4n + 12,) array or None
        Standard deviations of a fit's parameters (rad, mm; NaN where not fitted).
    covariance : (4n + 12, 4n + 12) array or None
        Their covariance (rad, mm squared; zero where not fitted), e.g. to carry the
        base rotation's uncertainty over to roll/pitch/yaw.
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
    std: np.ndarray = field(default=None, repr=False)
    covariance: np.ndarray = field(default=None, repr=False)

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
    act = F.mask(n, "all", orientation)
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
