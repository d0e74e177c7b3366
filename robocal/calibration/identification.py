"""Identifiability of the MDH error parameters from measured flange positions.

Units: millimetres and radians. The identification Jacobian ``J`` maps the
4n table errors (:func:`robocal.kinematics.error_names` order) to the flange position
change, ``dP = J @ delta`` to first order. It is analytic: every Eq. 5 factor
is a rigid motion of the rest of the chain, so for row i

* ``d alpha_{i-1}``: rotation about x_{i-1} through o_{i-1}: ``x_{i-1} x (P - o_{i-1})``
* ``d a_{i-1}``: translation along x_{i-1}: ``x_{i-1}``
* ``d theta_i``: rotation about z_i through o_i: ``z_i x (P - o_i)``
* ``d d_i``: translation along z_i: ``z_i``

with the frames from :func:`robocal.kinematics.joint_frames`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validate import check_float
from ..kinematics.jacobians import position_jacobian
from ..kinematics.serial import SerialRobot, check_joints, error_names


@dataclass(frozen=True, eq=False)
class Identifiability:
    """Rank analysis of the stacked position Jacobian (3N, 4n).

    Attributes
    ----------
    rank : int
    singular_values : (4n,) of the column-normalised Jacobian (dimensionless, descending)
    raw_singular_values : (4n,) of the Jacobian itself (mixed mm, mm/rad)
    null_directions : list of dict name -> coefficient (rad or mm); each is a
        parameter change that leaves every measured position unchanged to first
        order, written as ``1 * dropped parameter - sum(c * kept parameters)``
    basis : (4n, rank) orthonormal basis of the identifiable subspace (the row space
        of J, orthogonal complement of the null directions)
    free : (4n,) bool, a maximal identifiable subset (greedy in table order);
        calibrate these and fix the others at 0
    names : list of the 4n parameter names
    combinations : dict free name -> what it absorbs, e.g. ``{"dd2": "dd2 + 1*dd3"}``
    """

    rank: int
    singular_values: np.ndarray
    raw_singular_values: np.ndarray
    null_directions: list
    basis: np.ndarray
    free: np.ndarray
    names: list
    combinations: dict = field(default_factory=dict)
    absorb: np.ndarray = None  # (4n, 4n): equivalent free errors = absorb @ errors

    @property
    def condition(self) -> float:
        """Condition number of the identification problem on what it determines: the
        largest over the ``rank``-th singular value of the column-normalised Jacobian
        (1 is ideal; inf when nothing is determined)."""
        if self.rank == 0:
            return float("inf")
        return float(self.singular_values[0] / self.singular_values[self.rank - 1])

    def equivalent(self, errors) -> np.ndarray:
        """Errors (..., 4n) -> the equivalent errors with only the ``free`` parameters non-zero.

        Same first-order effect on every measured position, so it is what a
        calibration of the ``free`` set recovers.
        """
        return np.asarray(errors, dtype=float) @ self.absorb.T

    def project(self, errors) -> np.ndarray:
        """Errors (..., 4n) -> orthogonal projection on :attr:`basis` (the minimum-norm
        equivalent, what a pseudo-inverse least-squares fit recovers)."""
        return np.asarray(errors, dtype=float) @ self.basis @ self.basis.T


def _greedy_free(Js: np.ndarray, tol: float) -> np.ndarray:
    """Keep each column (in order) that raises the rank of the kept set."""
    free = np.zeros(Js.shape[1], dtype=bool)
    for k in range(Js.shape[1]):
        trial = free.copy()
        trial[k] = True
        s = np.linalg.svd(Js[:, trial], compute_uv=False)
        if s.size and s[-1] > tol:
            free = trial
    return free


def _fmt(name: str, c: float) -> str:
    return f"{c:+.6g}*{name}"


def identifiability(robot: SerialRobot, q, rtol: float = 1e-9, point=None) -> Identifiability:
    """Rank, singular values, named null directions and identifiable basis.

    Parameters
    ----------
    robot : SerialRobot
    q : (N, n) joint values, rad (the measurement poses)
    rtol : float
        Singular values below ``rtol * largest`` of the column-normalised
        Jacobian count as zero.
    point : (3,) array, optional
        Measured point in the flange frame, mm.

    >>> from robocal import kr6r900, sample_joints
    >>> r = kr6r900()
    >>> identifiability(r, sample_joints(r, 50, rng=0)).rank
    20
    """
    if not isinstance(robot, SerialRobot):
        raise ValueError(f"robot: expected a SerialRobot, got {type(robot).__name__}")
    rtol = check_float(rtol, "rtol", minimum=0, maximum=1, strict=True)
    names = error_names(robot.n_joints)
    J = position_jacobian(robot, q, point).transpose(1, 0, 2).reshape(-1, len(names))
    scale = np.linalg.norm(J, axis=0)
    blind = scale <= 1e-9 * scale.max()  # a parameter the positions cannot see at all
    scale = np.where(blind, 1.0, scale)
    Js = np.where(blind, 0.0, J / scale)
    sv = np.linalg.svd(Js, compute_uv=False)
    tol = rtol * sv[0]
    rank = int((sv > tol).sum())
    free = _greedy_free(Js, tol)
    absorb = np.diag(free.astype(float))
    nulls, combos = [], {}
    for j in np.flatnonzero(~free):
        c = np.linalg.lstsq(Js[:, free], Js[:, j], rcond=None)[0] * scale[j] / scale[free]
        c = np.where(np.abs(c * scale[free] / scale[j]) > 1e-6, c, 0.0)
        absorb[free, j] = c
        d = {names[j]: 1.0}
        d.update({names[k]: -float(ck) for k, ck in zip(np.flatnonzero(free), c) if ck})
        nulls.append(d)
        for k, ck in zip(np.flatnonzero(free), c):
            if ck:
                combos[names[k]] = combos.get(names[k], f"1*{names[k]}") + " " + _fmt(names[j], ck)
    N = np.array([[d.get(nm, 0.0) for nm in names] for d in nulls]).reshape(-1, len(names))
    Vt = np.linalg.svd(N, full_matrices=True)[2] if len(N) else np.eye(len(names))
    basis = Vt[len(N):].T
    return Identifiability(rank, sv, np.linalg.svd(J, compute_uv=False), nulls, basis, free,
                           names, combos, absorb)


# ---------------------------------------------------------------------- (was robocal/pose_selection.py)
# Which poses to measure: optimal experiment design on the identification Jacobian.
#
# A calibration measures few poses (tens, rarely hundreds), so which ones matters.
# The information a set of poses carries about the identifiable error parameters
# is the Gram matrix ``M = sum_k J_k^T J_k`` of their identification Jacobians
# (:func:`robocal.kinematics.position_jacobian`, columns scaled to unit norm over the
# candidates so that mm and rad columns weigh alike). :func:`select_poses` picks
# ``n`` poses from a candidate set that maximise ``log det M`` (D-optimality: the
# smallest volume of the parameters' confidence ellipsoid), greedily by rank-3
# updates, then improves the set by exchanges (Fedorov's algorithm).
# :func:`observability` scores any pose set by the D criterion and the
# observability indices of Borm and Menq (O1, the geometric mean of the singular
# values; O3, the smallest). Units: joints in rad, positions in mm.

CRITERIA = ("D", "O1", "O3", "condition")
SELECTION_CRITERIA = ("D", "I")
_RIDGE = 1e-9          # keeps log det finite while the greedy set is still rank deficient


def _scaled_jacobian(robot: SerialRobot, q, free, point) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3, p) Jacobian of the free parameters with unit column norms over ``q``, and
    the column scales."""
    J = position_jacobian(robot, q, point)
    if free is None:
        free = identifiability(robot, q, point=point).free
    free = np.asarray(free, dtype=bool)
    if free.shape != (J.shape[-1],):
        raise ValueError(f"free: expected a boolean mask of shape ({J.shape[-1]},), "
                         f"got {free.shape}")
    J = J[..., free]
    scale = np.sqrt(np.einsum("nkp,nkp->p", J, J))
    scale = np.where(scale > 0, scale, 1.0)
    return J / scale, scale


def _check_robot(robot) -> None:
    if not isinstance(robot, SerialRobot):
        raise ValueError(f"robot: expected a SerialRobot, got {type(robot).__name__}")


def observability(robot: SerialRobot, q, criterion: str = "D", *, free=None, point=None,
                  scale=None) -> float:
    """How well the poses ``q`` (N, n) rad determine the identifiable error parameters.

    Parameters
    ----------
    robot : SerialRobot
        Nominal robot.
    q : (N, n) array
        Measurement poses, rad.
    criterion : {"D", "O1", "O3", "condition"}
        "D": mean log of the squared singular values of the scaled Jacobian
        (``log det M / p``; larger is better); "O1": their geometric mean over
        sqrt(3N) (Borm and Menq); "O3": the smallest singular value;
        "condition": smallest over largest.
    free : (4n,) bool array, optional
        Parameters scored (default: the identifiable set of ``q`` itself).
    point : (3,) array, optional
        Measured point in the flange frame, mm.
    scale : (p,) array, optional
        Column scales to use (e.g. those of a candidate set, so that subsets are
        compared on one scale); default: unit column norms over ``q``.

    Returns
    -------
    float

    Examples
    --------
    >>> from robocal import kr6r900, sample_joints
    >>> r = kr6r900()
    >>> observability(r, sample_joints(r, 40, rng=0), "O3") > 0
    True
    """
    if criterion not in CRITERIA:
        raise ValueError(f"criterion: unknown value {criterion!r}; valid are {list(CRITERIA)}")
    _check_robot(robot)
    q = check_joints(q, robot.n_joints)
    if q.size == 0:
        raise ValueError(f"q: expected at least one pose (N >= 1, {robot.n_joints}) rad, got "
                         f"shape {q.shape}")
    J = position_jacobian(robot, q.reshape(-1, robot.n_joints), point)
    if free is None:
        free = identifiability(robot, q.reshape(-1, robot.n_joints), point=point).free
    J = J[..., np.asarray(free, dtype=bool)]
    if scale is None:
        scale = np.sqrt(np.einsum("nkp,nkp->p", J, J))
    J = (J / np.where(np.asarray(scale) > 0, scale, 1.0)).reshape(-1, J.shape[-1])
    s = np.linalg.svd(J, compute_uv=False)
    s = np.concatenate([s, np.zeros(J.shape[1] - len(s))])   # 3N < p: the missing ones are 0
    if criterion == "D":
        return float(np.mean(np.log(np.maximum(s, 1e-300) ** 2)))
    if criterion == "O1":
        return float(np.exp(np.mean(np.log(np.maximum(s, 1e-300)))) / np.sqrt(len(J)))
    if criterion == "O3":
        return float(s[-1])
    return float(s[-1] / s[0])


def _gains(A: np.ndarray, Minv: np.ndarray, W: np.ndarray | None = None) -> np.ndarray:
    """What adding each candidate block A_c (N, 3, p) gains.

    D (``W`` None): ``log det(I_3 + A_c Minv A_c^T)``, the rise of ``log det M``.
    I (``W`` the mean information of the candidates): the fall of
    ``trace(M^-1 W)``, ``trace((I_3 + S_c)^-1 A_c Minv W Minv A_c^T)`` (Woodbury).
    """
    S = np.einsum("nkp,pq,nlq->nkl", A, Minv, A)
    S[:, [0, 1, 2], [0, 1, 2]] += 1.0
    if W is None:
        return np.linalg.slogdet(S)[1]
    B = Minv @ W @ Minv
    T = np.einsum("nkp,pq,nlq->nkl", A, B, A)
    return np.einsum("nkk->n", np.linalg.solve(S, T))


def select_poses(robot: SerialRobot, candidates, n: int, criterion: str = "D", *,
                 free=None, point=None, exchange_sweeps: int = 2) -> np.ndarray:
    """Choose ``n`` of the ``candidates`` poses to measure by an optimal-design criterion.

    Greedy selection (each step adds the candidate that improves the
    criterion most, a rank-3 update) followed by up to ``exchange_sweeps``
    sweeps of exchanges (a selected pose is swapped for the candidate that
    does best in its place, when that helps). Deterministic: ties go to the
    lower candidate index.

    Parameters
    ----------
    robot : SerialRobot
        Nominal robot (its Jacobian decides).
    candidates : (N, n_joints) array
        Poses that could be measured, rad (e.g. a grid the robot can reach).
    n : int
        Poses to choose, ``1 <= n <= N``.
    criterion : {"D", "I"}
        "D": maximise ``log det M`` (D-optimality: the parameters' confidence
        ellipsoid); "I": minimise ``trace(M^-1 W)``, the prediction variance
        averaged over the candidates (``W`` their mean information), the
        design for accuracy over the candidate region.
        :func:`observability` scores sets by the other indices too.
    free : (4n_joints,) bool array, optional
        Parameters to identify (default: the identifiable set of all candidates).
    point : (3,) array, optional
        Measured point in the flange frame, mm.
    exchange_sweeps : int
        Exchange sweeps after the greedy pass (0: greedy only).

    Returns
    -------
    (n,) int array
        Row indices into ``candidates``, sorted.

    Examples
    --------
    >>> from robocal import kr6r900, sample_joints
    >>> r = kr6r900()
    >>> cand = sample_joints(r, 300, rng=0)
    >>> rows = select_poses(r, cand, 20)
    >>> len(rows), len(set(rows.tolist()))
    (20, 20)
    >>> observability(r, cand[rows]) > observability(r, cand[:20])
    True
    """
    _check_robot(robot)
    if criterion not in SELECTION_CRITERIA:
        raise ValueError(f"criterion: unknown value {criterion!r} for selection; valid are "
                         f"{list(SELECTION_CRITERIA)}")
    q = check_joints(candidates, robot.n_joints, "candidates")
    if q.ndim != 2 or len(q) == 0:
        raise ValueError(f"candidates: expected joints (N, {robot.n_joints}) rad, got {q.shape}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= len(q):
        raise ValueError(f"n: expected an integer in [1, {len(q)}] (the number of candidates), "
                         f"got {n!r}")
    if isinstance(exchange_sweeps, bool) or not isinstance(exchange_sweeps, (int, np.integer)) \
            or exchange_sweeps < 0:
        raise ValueError(f"exchange_sweeps: expected an integer >= 0, got {exchange_sweeps!r}")
    A, _ = _scaled_jacobian(robot, q, free, point)
    p = A.shape[-1]
    W = np.einsum("nkp,nkq->pq", A, A) / len(A) if criterion == "I" else None
    M = _RIDGE * np.eye(p)
    chosen: list[int] = []
    taken = np.zeros(len(q), dtype=bool)
    for _ in range(int(n)):
        g = _gains(A, np.linalg.inv(M), W)
        g[taken] = -np.inf
        k = int(np.argmax(g))
        chosen.append(k)
        taken[k] = True
        M = M + A[k].T @ A[k]
    for _ in range(int(exchange_sweeps)):
        improved = False
        for slot in range(len(chosen)):
            out = chosen[slot]
            M_out = M - A[out].T @ A[out]
            Minv = np.linalg.inv(M_out)
            g = _gains(A, Minv, W)
            g[taken] = -np.inf
            g[out] = _gains(A[out:out + 1], Minv, W)[0]
            k = int(np.argmax(g))
            if k != out and g[k] > g[out] + 1e-12:
                taken[out], taken[k] = False, True
                chosen[slot] = k
                M = M_out + A[k].T @ A[k]
                improved = True
        if not improved:
            break
    return np.sort(np.asarray(chosen, dtype=int))
