"""Serial-robot kinematics in the modified Denavit-Hartenberg (Craig) convention.

Units: millimetres and radians everywhere (degrees only in :func:`deg2rad`).

A robot's flange pose is the paper's Eq. 4,

    T = T_base · T_1(q_1) · ... · T_n(q_n) · T_flange,

and every link transform is the paper's Eq. 5 (Craig's modified DH),

    T_i = Rx(alpha_{i-1}) · Tx(a_{i-1}) · Rz(theta_i) · Tz(d_i),
    theta_i = joint_sign_i * q_i + theta_offset_i,

with one table row ``(alpha_{i-1}, a_{i-1}, theta_offset_i, d_i)`` per joint
(columns :data:`MDH_COLUMNS`). Joint limits are *not* enforced by the forward
kinematics (it computes any ``q``); :func:`check_limits` raises for rows
outside them and the data generator never produces such rows.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .._validate import as_real, check_array, check_int, check_rigid
from ._chain import chain_population

MDH_COLUMNS = ("alpha", "a", "theta", "d")
METRE_LIMIT_MM = 5.0  # positions all below this on a large robot look like metres


def deg2rad(deg) -> np.ndarray:
    """Degrees to radians (the only place degrees enter), element-wise."""
    return np.deg2rad(as_real(deg, "deg", "angles in degrees"))


def rad2deg(rad) -> np.ndarray:
    """Radians to degrees, element-wise (for display)."""
    return np.rad2deg(as_real(rad, "rad", "angles in radians"))


#: ``x`` as a float64 array, or ``ValueError`` naming the argument (:func:`robocal._validate.as_real`).
as_real_array = as_real


def _bad_rows(x: np.ndarray, lead: int) -> list:
    """Indices (tuples of the leading dims) of rows holding NaN/inf."""
    bad = ~np.isfinite(x).reshape(x.shape[:lead] + (-1,)).all(axis=-1)
    rows = [tuple(int(i) for i in r) if len(r) > 1 else int(r[0]) for r in np.argwhere(bad)]
    return rows[:10]


def check_joints(q, n_joints: int, name: str = "q") -> np.ndarray:
    """Validate joint values ``q`` of shape ``(..., n_joints)`` in rad; return float array.

    Raises ``ValueError`` naming the argument for a wrong shape or for
    rows holding NaN/inf (the first ten row indices are listed).
    """
    q = as_real_array(q, name, f"joint values of shape (..., {n_joints}) in rad")
    if q.ndim < 1 or q.shape[-1] != n_joints:
        raise ValueError(f"{name}: expected joint values of shape (..., {n_joints}) in rad, "
                         f"got shape {q.shape}")
    if not np.isfinite(q).all():
        rows = _bad_rows(q, q.ndim - 1) if q.ndim > 1 else [0]
        raise ValueError(f"{name}: NaN/inf joint values in rows {rows}")
    return q


def _check_table(mdh, name: str, n_joints: int | None = None) -> np.ndarray:
    t = as_real_array(mdh, name, "an MDH table (..., n, 4) in rad and mm")
    if t.ndim < 2 or t.shape[-1] != 4 or (n_joints is not None and t.shape[-2] != n_joints):
        want = f"(..., {n_joints if n_joints is not None else 'n'}, 4)"
        raise ValueError(f"{name}: expected an MDH table of shape {want} with columns "
                         f"{MDH_COLUMNS} (rad, mm), got shape {t.shape}")
    if not np.isfinite(t).all():
        raise ValueError(f"{name}: NaN/inf in table rows {_bad_rows(t, t.ndim - 1)}")
    return t


def _frozen(x: np.ndarray) -> np.ndarray:
    x = np.array(x, dtype=float)
    x.setflags(write=False)
    return x


@dataclass(frozen=True, eq=False)
class SerialRobot:
    """A serial robot: MDH table, base and flange frames, joint limits.

    Parameters
    ----------
    mdh : (n, 4) array
        Row ``i`` = ``(alpha_{i-1} rad, a_{i-1} mm, theta_offset_i rad, d_i mm)``.
    base : (4, 4) array
        World -> frame 0, mm.
    flange : (4, 4) array
        Frame n -> flange, mm.
    limits : (n, 2) array
        Controller joint limits ``(low, high)`` in rad.
    joint_sign : (n,) array of +-1
        Controller joint value -> MDH angle: ``theta_i = joint_sign_i*q_i + offset_i``.
    name : str

    Examples
    --------
    >>> robot = kr6r900()
    >>> robot.fk(np.zeros(6))[:3, 3].round(9) + 0.0
    array([980.,   0., 435.])
    """

    mdh: np.ndarray
    base: np.ndarray
    flange: np.ndarray
    limits: np.ndarray
    joint_sign: np.ndarray
    name: str = ""

    def __post_init__(self):
        mdh = _check_table(self.mdh, "mdh")
        if mdh.ndim != 2:
            raise ValueError(f"mdh: expected shape (n, 4), got {mdh.shape}")
        n = mdh.shape[0]
        limits = check_array(self.limits, "limits", (n, 2), finite=False,
                             what="joint limits (low, high)", unit="rad")
        if np.isnan(limits).any():
            raise ValueError(f"limits: NaN joint limits in rows {_bad_rows(limits, 1)} "
                             "(expected (low, high) rad, low <= high)")
        crossed = np.flatnonzero(limits[:, 0] > limits[:, 1])
        if crossed.size:
            raise ValueError(f"limits: low > high in rows {crossed[:10].tolist()} "
                             f"(expected (low, high) rad with low <= high, got "
                             f"{limits[crossed[0]].tolist()} in row {int(crossed[0])})")
        sign = as_real(self.joint_sign, "joint_sign", f"{n} values of +1/-1")
        if sign.shape != (n,) or not np.isin(sign, (-1.0, 1.0)).all():
            raise ValueError(f"joint_sign: expected {n} values of +1/-1, got {sign}")
        for field, value in (("mdh", mdh), ("base", check_rigid(self.base, "base")),
                             ("flange", check_rigid(self.flange, "flange")),
                             ("limits", limits), ("joint_sign", sign)):
            object.__setattr__(self, field, _frozen(value))

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return self.mdh.shape[0]

    def fk(self, q, *, workers: int | None = None) -> np.ndarray:
        """Flange poses (Eq. 4) for joint values ``q`` (..., n) rad -> (..., 4, 4) mm.

        ``workers`` limits the threads as in :func:`fk_tables` (bitwise the same poses).

        >>> r = kr6r900()
        >>> q = np.zeros((2, 6))
        >>> bool((r.fk(q, workers=1) == r.fk(q)).all())
        True
        """
        q = check_joints(q, self.n_joints)          # checked once: the table is the robot's
        flat = q.reshape(-1, self.n_joints)
        out = chain_population(self.mdh[None], flat, self.joint_sign, self.base, self.flange,
                               np.empty((1, len(flat), 4, 4)),
                               check_int(workers, "workers", minimum=1, allow_none=True))
        return out[0].reshape(q.shape[:-1] + (4, 4))

    def with_errors(self, errors) -> "SerialRobot":
        """A new robot whose MDH table is ``mdh + errors``; errors (n, 4) or flat (4n,), rad/mm."""
        e = as_real_array(errors, "errors", f"MDH errors ({self.n_joints}, 4) in rad and mm")
        if e.shape == (4 * self.n_joints,):
            e = unflatten_errors(e)
        e = _check_table(e, "errors", self.n_joints)
        if e.ndim != 2:
            raise ValueError(f"errors: expected shape ({self.n_joints}, 4), got {e.shape}")
        return SerialRobot(self.mdh + e, self.base, self.flange, self.limits,
                           self.joint_sign, self.name)


def fk_tables(robot: SerialRobot, tables, q, out=None, *, workers: int | None = None) -> np.ndarray:
    """Population forward kinematics: every table with every joint vector.

    The (table, pose) pairs are cut into blocks of about 16384 that run on a
    thread pool of this call (numpy releases the GIL in its element-wise
    loops); the pool is joined before the function returns.

    Parameters
    ----------
    robot : SerialRobot
        Supplies base, flange and joint signs (its own table is ignored).
    tables : (P, n, 4) array
        Full MDH tables (rad, mm), e.g. ``robot.mdh + errors`` of a GA generation.
    q : (N, n) array
        Joint values, rad.
    out : (P, N, 4, 4) float64 array, optional
        Buffer to fill (saves the allocation when called repeatedly).
    workers : int or None
        Most threads to use: ``None`` (default) up to ``os.cpu_count()``,
        ``1`` computes in the calling thread (no pool), ``k >= 1`` at most
        ``k``. Never more threads than blocks. The result is bitwise the same
        for every value.

    Returns
    -------
    (P, N, 4, 4) array of flange poses, mm.

    Examples
    --------
    >>> r = kr6r900()
    >>> fk_tables(r, np.stack([r.mdh, r.mdh]), np.zeros((3, 6))).shape
    (2, 3, 4, 4)
    """
    return _population(robot, tables, q, out, (4, 4), workers)


def fk_tables_positions(robot: SerialRobot, tables, q, out=None, *,
                        workers: int | None = None) -> np.ndarray:
    """Flange positions only, (P, n, 4) tables x (N, n) rad -> (P, N, 3) mm.

    Same as ``fk_tables(robot, tables, q)[..., :3, 3]`` but cheaper (what a
    position-based calibration needs); ``out`` is a (P, N, 3) buffer and
    ``workers`` limits the threads as in :func:`fk_tables`.

    >>> r = kr6r900()
    >>> fk_tables_positions(r, r.mdh[None], np.zeros((1, 6)), workers=1).round(9) + 0.0
    array([[[980.,   0., 435.]]])
    """
    return _population(robot, tables, q, out, (3,), workers)


def _population(robot, tables, q, out, tail, workers=None):
    workers = check_int(workers, "workers", minimum=1, allow_none=True)
    n = robot.n_joints
    tables = _check_table(tables, "tables", n)
    if tables.ndim != 3:
        raise ValueError(f"tables: expected shape (P, {n}, 4), got {tables.shape}")
    q = check_joints(q, n)
    if q.ndim != 2:
        raise ValueError(f"q: expected shape (N, {n}) rad, got {q.shape}")
    P, N = tables.shape[0], q.shape[0]
    if out is None:
        out = np.empty((P, N) + tail)
    elif out.shape != (P, N) + tail or out.dtype != np.float64:
        raise ValueError(f"out: expected a float64 array of shape {(P, N) + tail}, got {out.shape}")
    return chain_population(tables, q, robot.joint_sign, robot.base, robot.flange, out,
                            workers)


def mdh_transform(alpha, a, theta, d) -> np.ndarray:
    """Eq. 5: ``Rx(alpha) Tx(a) Rz(theta) Tz(d)``, element-wise -> (..., 4, 4); rad, mm.

    >>> mdh_transform(0.0, 10.0, 0.0, 5.0)[:3, 3] + 0.0
    array([10.,  0.,  5.])
    """
    alpha, a, theta, d = np.broadcast_arrays(*(as_real(x, nm, "numbers (rad, mm)") for nm, x in
                                               (("alpha", alpha), ("a", a), ("theta", theta),
                                                ("d", d))))
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    T = np.zeros(alpha.shape + (4, 4))
    T[..., 0, :] = np.stack([ct, -st, 0 * ct, a], axis=-1)
    T[..., 1, :] = np.stack([st * ca, ct * ca, -sa, -sa * d], axis=-1)
    T[..., 2, :] = np.stack([st * sa, ct * sa, ca, ca * d], axis=-1)
    T[..., 3, 3] = 1.0
    return T


def joint_angles(robot: SerialRobot, q) -> np.ndarray:
    """MDH angles ``theta_i = joint_sign_i*q_i + offset_i``: (..., n) rad -> (..., n) rad."""
    q = check_joints(q, robot.n_joints)
    return robot.joint_sign * q + robot.mdh[:, 2]


def joint_frames(robot: SerialRobot, q) -> np.ndarray:
    """World poses of frames 0..n and of the flange: (..., n) rad -> (..., n+2, 4, 4) mm.

    Frame ``i`` (1..n) has its z axis on joint axis ``i`` (Craig). Entry 0 is
    the base frame, the last entry equals ``robot.fk(q)``.

    >>> joint_frames(kr6r900(), np.zeros(6)).shape
    (8, 4, 4)
    """
    q = check_joints(q, robot.n_joints)
    links = mdh_transform(robot.mdh[:, 0], robot.mdh[:, 1], joint_angles(robot, q), robot.mdh[:, 3])
    frames = [np.broadcast_to(robot.base, q.shape[:-1] + (4, 4))]
    for i in range(robot.n_joints):
        frames.append(frames[-1] @ links[..., i, :, :])
    frames.append(frames[-1] @ robot.flange)
    return np.stack(frames, axis=-3)


def skeleton_points(robot: SerialRobot, q) -> np.ndarray:
    """Polyline of the arm for drawing: (..., n) rad -> (..., 2n+2, 3) mm.

    Between consecutive frame origins it passes through ``o_{i-1} + a_{i-1} x_{i-1}``
    (the common normal), so every segment is an ``a`` or a ``d`` of the table;
    it ends at the flange origin.
    """
    F = joint_frames(robot, q)
    pts = [F[..., 0, :3, 3]]
    for i in range(robot.n_joints):
        pts.append(F[..., i, :3, 3] + robot.mdh[i, 1] * F[..., i, :3, 0])
        pts.append(F[..., i + 1, :3, 3])
    pts.append(F[..., -1, :3, 3])
    return np.stack(pts, axis=-2)


def within_limits(robot: SerialRobot, q) -> np.ndarray:
    """Boolean (...,): every joint of the row inside ``robot.limits`` (rad, inclusive)."""
    q = check_joints(q, robot.n_joints)
    return ((q >= robot.limits[:, 0]) & (q <= robot.limits[:, 1])).all(axis=-1)


#: Joint values this far (rad) beyond a limit are round-off, not outside it (``check_limits``).
LIMIT_TOL = 1e-9


def check_limits(robot: SerialRobot, q, name: str = "q") -> np.ndarray:
    """Return ``q`` (float) if every row is inside the joint limits (up to the round-off
    :data:`LIMIT_TOL` rad), else ``ValueError`` listing rows.

    >>> check_limits(kr6r900(), np.zeros(6)).shape
    (6,)
    """
    q = check_joints(q, robot.n_joints, name)
    ok = np.atleast_1d(((q >= robot.limits[:, 0] - LIMIT_TOL)
                        & (q <= robot.limits[:, 1] + LIMIT_TOL)).all(axis=-1))
    if not ok.all():
        rows = [tuple(int(i) for i in r) if len(r) != 1 else int(r[0])
                for r in np.argwhere(~ok)][:10]
        big = float(np.abs(q).max())
        hint = (f"; values up to {big:.0f} look like degrees, convert with robocal.deg2rad"
                if big > 2 * np.pi + 1e-9 else "")
        raise ValueError(f"{name}: joint values outside the joint limits of {robot.name!r} "
                         f"(rad) in rows {rows}{hint}")
    return q


def check_positions(positions, n_rows: int, name: str, expected: str | None = None) -> np.ndarray:
    """``positions`` as a float (n_rows, 3) array in mm, or ``ValueError`` naming ``name``.

    The message says what was ``expected`` (default ``"positions (n_rows, 3) mm"``),
    hints at a transposed array and lists the first rows holding NaN/inf.

    >>> check_positions([[1, 2, 3]], 1, "targets").shape
    (1, 3)
    """
    expected = expected or f"positions ({n_rows}, 3) mm"
    p = as_real_array(positions, name, expected)
    if p.shape != (n_rows, 3):
        hint = f" (transposed? pass {name}.T)" if p.shape == (3, n_rows) else ""
        raise ValueError(f"{name}: expected {expected}, got shape {p.shape}{hint}")
    bad = np.flatnonzero(~np.isfinite(p).all(axis=1))
    if bad.size:
        raise ValueError(f"{name}: NaN/inf positions in rows {bad[:10].tolist()}")
    return p


#: Positions farther than this many reaches from the robot's base are refused (1e9 mm, 1e200).
IMPLAUSIBLE_REACHES = 1000.0
#: ... and farther than this many reaches warn (a wrong unit, or a far measuring device).
FAR_REACHES = 10.0
#: Measured point clouds whose spread differs from the model's by more than this factor
#: (either way) are refused: a unit slip (metres, micrometres), not a calibration error.
SPREAD_FACTOR = 20.0


def reach_mm(robot: SerialRobot) -> float:
    """An upper bound of the flange's distance from frame 0, mm: the sum of every
    ``|a|``, ``|d|`` of the table and the flange offset (at least 1 mm)."""
    return max(float(np.abs(robot.mdh[:, [1, 3]]).sum() + np.linalg.norm(robot.flange[:3, 3])),
               1.0)


def _spread(p: np.ndarray) -> float:
    """RMS distance of points (N, 3) from their centroid, mm (overflow-safe)."""
    scale = float(np.abs(p).max(initial=0.0))
    if not np.isfinite(scale) or scale == 0:
        return scale
    c = (p / scale) - (p / scale).mean(axis=0)
    return scale * float(np.sqrt(np.mean(np.sum(c * c, axis=1))))


def check_millimetres(robot: SerialRobot, q, positions, name: str) -> None:
    """Refuse ``positions`` (N, 3) that cannot be millimetres of ``robot`` at ``q`` (N, n) rad.

    * all below :data:`METRE_LIMIT_MM` in magnitude on a robot whose flange
      reaches more than 50 times that at the same joints: metres, ``ValueError``;
    * a point cloud whose spread (RMS distance from its centroid) is less than
      1/:data:`SPREAD_FACTOR` of the modelled flange positions' spread at the
      same joints (metres measured by a tracker metres away), or more than
      :data:`SPREAD_FACTOR` times it (micrometres, a scaled file): ``ValueError``
      (only where the model's spread exceeds 50 mm);
    * farther than :data:`IMPLAUSIBLE_REACHES` x :func:`reach_mm` from the
      robot's base (1e9, 1e200): ``ValueError`` naming the rows; farther than
      :data:`FAR_REACHES` reaches: ``UserWarning`` with the unit hint.
    """
    if len(q) == 0 or np.size(positions) == 0:
        return
    p = np.asarray(positions, dtype=float)
    reach = reach_mm(robot)
    dist = np.abs(p - robot.base[:3, 3]).max(axis=1)
    far = np.flatnonzero(dist > IMPLAUSIBLE_REACHES * reach)
    if far.size:
        raise ValueError(f"{name}: positions {dist.max():.3g} mm from the robot's base in rows "
                         f"{far[:10].tolist()}, more than {IMPLAUSIBLE_REACHES:g} times the "
                         f"robot's reach ({reach:.0f} mm): not millimetres of this robot "
                         "(check the unit and the file)")
    model = robot.fk(q)[..., :3, 3]
    big = np.abs(model).max()
    if big > 50 * METRE_LIMIT_MM and np.abs(p).max() < METRE_LIMIT_MM:
        raise ValueError(f"{name}: all positions are below {METRE_LIMIT_MM} in magnitude while "
                         f"the robot reaches {big:.0f} mm -- they look like metres; "
                         "expected millimetres")
    ms, ps = _spread(model), _spread(p)
    if len(p) >= 3 and ms > 50.0:
        if ps < ms / SPREAD_FACTOR:
            raise ValueError(f"{name}: the positions spread {ps:.3g} (RMS from their centre) "
                             f"where the robot's flange spreads {ms:.0f} mm at the same joints "
                             f"-- {ms / max(ps, 1e-300):.3g} times less: they look like metres "
                             "(or another unit); expected millimetres")
        if ps > ms * SPREAD_FACTOR:
            raise ValueError(f"{name}: the positions spread {ps:.3g} mm (RMS from their centre) "
                             f"where the robot's flange spreads {ms:.0f} mm at the same joints "
                             f"-- {ps / ms:.3g} times more: a unit slip (micrometres?) or a "
                             "scaled file; expected millimetres")
    if dist.max() > FAR_REACHES * reach:
        warnings.warn(f"{name}: positions up to {dist.max():.0f} mm from the robot's base, more "
                      f"than {FAR_REACHES:g} times its reach ({reach:.0f} mm): check the unit "
                      "(expected millimetres) or pass base='estimate', tool='estimate' for a "
                      "distant measuring device", UserWarning, stacklevel=3)


def error_names(n_joints: int) -> list[str]:
    """Names of the flat error vector, row-major over the (n, 4) table.

    >>> error_names(1)
    ['dalpha1', 'da1', 'dtheta1', 'dd1']
    """
    return [f"d{c}{i + 1}" for i in range(check_int(n_joints, "n_joints", minimum=0))
            for c in MDH_COLUMNS]


def flatten_errors(errors) -> np.ndarray:
    """Error table(s) (..., n, 4) -> flat vectors (..., 4n) in :func:`error_names` order."""
    e = as_real(errors, "errors", "error tables (..., n, 4) rad/mm")
    if e.ndim < 2 or e.shape[-1] != 4:
        raise ValueError(f"errors: expected shape (..., n, 4) rad/mm, got {e.shape}")
    return e.reshape(e.shape[:-2] + (-1,))


def unflatten_errors(flat) -> np.ndarray:
    """Flat error vectors (..., 4n) -> tables (..., n, 4); inverse of :func:`flatten_errors`."""
    f = as_real(flat, "flat", "flat error vectors (..., 4n) rad/mm")
    if f.ndim < 1 or f.shape[-1] % 4:
        raise ValueError(f"flat: expected a flat vector (..., 4n) rad/mm, got {f.shape}")
    return f.reshape(f.shape[:-1] + (-1, 4))


def kr6r900() -> SerialRobot:
    """KUKA KR 6 R900 sixx (KR AGILUS), from ROS-Industrial ``kr6r900sixx_macro.xacro``.

    URDF chain (joint origins in the parent frame, mm; axes): (0,0,400) -z,
    (25,0,0) +y, (455,0,0) +y, (0,0,35) -x, (420,0,0) +y, (80,0,0) -x; the
    controller's joint values are the URDF joint values. Converted to MDH with
    frame 6 at the flange centre (d6 = 80 mm on axis 6); the flange frame
    only re-orients frame 6 to the URDF ``tool0`` (identity at q = 0).
    Limits (deg): +-170, -190/+45, -120/+156, +-185, +-120, +-350.
    (The newer KR 6 R900-2 has 25 mm instead of 35 and 90 mm instead of 80.)

    >>> kr6r900().fk(np.zeros(6))[:3, 3].round(9) + 0.0
    array([980.,   0., 435.])
    """
    h = np.pi / 2
    mdh = np.array([[0.0, 0.0, 0.0, 400.0],
                    [-h, 25.0, 0.0, 0.0],
                    [0.0, 455.0, -h, 0.0],
                    [-h, 35.0, 0.0, 420.0],
                    [h, 0.0, 0.0, 0.0],
                    [-h, 0.0, 0.0, 80.0]])
    flange = np.array([[0.0, 0.0, 1.0, 0.0],
                       [0.0, -1.0, 0.0, 0.0],
                       [1.0, 0.0, 0.0, 0.0],
                       [0.0, 0.0, 0.0, 1.0]])
    limits = deg2rad([[-170, 170], [-190, 45], [-120, 156], [-185, 185], [-120, 120], [-350, 350]])
    return SerialRobot(mdh, np.eye(4), flange, limits, np.array([-1.0, 1, 1, -1, 1, -1]),
                       "KUKA KR 6 R900 sixx")
