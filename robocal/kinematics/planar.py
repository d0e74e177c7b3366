"""The paper's two planar robots: position equations, robot descriptions, data generators.

Pure functions, one per equation, for the **linear** robot (``N`` prismatic
links alternating along ``x`` and ``y``, each with a constant position error)
and the **articulated** robot (``N`` revolute joints, Eq. 1 of the paper, with
link-length and joint-angle errors, Eqs. 2-3): ideal and measured end points,
and the base plus every link end for drawing. A network is later asked to learn
the map from the ideal position to the measured one.

Units: millimetres and radians everywhere; joint arrays are batched ``(..., N)``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validate import check_rng
from .serial import as_real_array

# ---------------------------------------------------------------- validation


def _finite(name: str, a) -> np.ndarray:
    """``a`` as a float array; ValueError naming ``name`` and the rows with NaN/inf."""
    arr = as_real_array(a, name, "mm or rad")
    bad = ~np.isfinite(arr)
    if bad.any():
        rows = np.unique(np.argwhere(bad)[:, 0]).tolist() if arr.ndim else [0]
        raise ValueError(f"{name}: expected finite values (mm or rad); "
                         f"NaN/inf at rows {rows[:10]}")
    return arr


def _joints(name: str, q, n_links: int) -> np.ndarray:
    """Check a joint array of shape ``(..., n_links)``."""
    arr = _finite(name, q)
    if arr.ndim < 1 or arr.shape[-1] != n_links:
        raise ValueError(f"{name}: expected shape (..., {n_links}) (one value per link), "
                         f"got {arr.shape}")
    return arr


def _per_link(name: str, v, n_links: int, width: int | None = None) -> np.ndarray:
    """Check a per-link parameter of shape ``(n_links,)`` or ``(n_links, width)``."""
    arr = _finite(name, v)
    want = (n_links,) if width is None else (n_links, width)
    if arr.shape != want:
        raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    return arr


def _extensions(d) -> np.ndarray:
    """Check prismatic extensions, shape ``(..., N)`` with ``N >= 1``, mm."""
    d = _finite("d", d)
    if d.ndim < 1 or d.shape[-1] < 1:
        raise ValueError(f"d: expected shape (..., N) with N >= 1 (mm), got {d.shape}")
    return d


def _lengths(lengths) -> np.ndarray:
    """Check link lengths, shape ``(N,)`` with ``N >= 1``, mm."""
    arr = _finite("lengths", lengths)
    if arr.ndim != 1 or arr.shape[0] < 1:
        raise ValueError(f"lengths: expected shape (N,) with N >= 1 (mm), got {arr.shape}")
    return arr


# ---------------------------------------------------------------- linear robot


def linear_ideal_position(d) -> np.ndarray:
    """Ideal end point ``(..., 2)`` mm of the linear robot for extensions ``d`` ``(..., N)`` mm.

    Link ``i`` (0-based) moves along ``x`` for even ``i``, along ``y`` for odd ``i``.

    >>> linear_ideal_position([10.0, 20.0, 5.0]).tolist()
    [15.0, 20.0]
    """
    return _linear(_extensions(d))


def _linear(d):
    return np.stack([d[..., 0::2].sum(-1), d[..., 1::2].sum(-1)], axis=-1)


def linear_measured_position(d, offsets) -> np.ndarray:
    """Measured end point ``(..., 2)`` mm: the ideal one plus every link's constant error.

    ``d`` ``(..., N)`` mm; ``offsets`` ``(N, 2)``: the error ``(dx_i, dy_i)`` of each link, mm.

    >>> linear_measured_position([10.0, 20.0], [[0.5, 0.0], [0.0, -1.0]]).tolist()
    [10.5, 19.0]
    """
    d = _extensions(d)
    return _linear(d) + _per_link("offsets", offsets, d.shape[-1], 2).sum(0)


def linear_joint_positions(d, offsets=None) -> np.ndarray:
    """Base and the end of every link of the linear robot, ``(..., N + 1, 2)`` mm, for drawing.

    ``offsets`` ``(N, 2)`` mm, optional: the end of link ``i`` is displaced by the sum
    of the errors of links ``0..i``; ``None`` draws the ideal robot.

    >>> linear_joint_positions([3.0, 4.0]).tolist()
    [[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]]
    """
    d = _extensions(d)
    n = d.shape[-1]
    steps = np.zeros(d.shape + (2,))
    steps[..., 0::2, 0] = d[..., 0::2]
    steps[..., 1::2, 1] = d[..., 1::2]
    if offsets is not None:
        steps = steps + _per_link("offsets", offsets, n, 2)
    base = np.zeros(d.shape[:-1] + (1, 2))
    return np.concatenate([base, np.cumsum(steps, axis=-2)], axis=-2)


# ---------------------------------------------------------------- articulated robot


def articulated_ideal_position(theta, lengths) -> np.ndarray:
    """Eq. 1: ideal end point ``(..., 2)`` mm of the planar articulated robot.

    ``x = sum_i l_i cos(sum_{j<=i} theta_j)``, ``y`` the same with ``sin``; ``theta``
    ``(..., N)`` rad (each relative to the previous link), ``lengths`` ``(N,)`` mm.

    >>> np.round(articulated_ideal_position([0.0, np.pi / 2], [100.0, 50.0]), 9).tolist()
    [100.0, 50.0]
    """
    lengths = _lengths(lengths)
    return _articulated(_joints("theta", theta, lengths.shape[0]), lengths)


def _articulated(theta, lengths):
    phi = np.cumsum(theta, axis=-1)
    return np.stack([(lengths * np.cos(phi)).sum(-1), (lengths * np.sin(phi)).sum(-1)], -1)


def articulated_measured_position(theta, lengths, dlengths, dtheta) -> np.ndarray:
    """Eqs. 2-3: measured end point ``(..., 2)`` mm with link-length and joint-angle errors.

    ``x = sum_i (l_i + dl_i) cos(sum_{j<=i} (theta_j + dtheta_j))``, ``y`` with ``sin``;
    ``theta`` ``(..., N)`` rad, ``lengths``, ``dlengths`` ``(N,)`` mm, ``dtheta`` ``(N,)`` rad.
    The paper prints ``theta_i`` inside the inner sum; the physically meaningful form,
    used here, sums ``theta_j + dtheta_j`` over ``j <= i`` (every joint error rotates
    all links after it).

    >>> p = articulated_measured_position([0.0], [100.0], [1.0], [np.pi / 2])
    >>> np.round(p, 9).tolist()
    [0.0, 101.0]
    """
    lengths = _lengths(lengths)
    n = lengths.shape[0]
    dl = _per_link("dlengths", dlengths, n)
    dt = _per_link("dtheta", dtheta, n)
    return _articulated(_joints("theta", theta, n) + dt, lengths + dl)


def articulated_joint_positions(theta, lengths, dlengths=None, dtheta=None) -> np.ndarray:
    """Base and the end of every link ``(..., N + 1, 2)`` mm of the articulated robot, for drawing.

    ``dlengths`` (mm), ``dtheta`` (rad), each ``(N,)``: errors, ``None`` meaning zero.

    >>> np.round(articulated_joint_positions([0.0, np.pi / 2], [1.0, 1.0]), 9).tolist()
    [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    """
    lengths = _lengths(lengths)
    n = lengths.shape[0]
    theta = _joints("theta", theta, n)
    if dlengths is not None:
        lengths = lengths + _per_link("dlengths", dlengths, n)
    if dtheta is not None:
        theta = theta + _per_link("dtheta", dtheta, n)
    phi = np.cumsum(theta, axis=-1)
    steps = lengths[..., None] * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    base = np.zeros(theta.shape[:-1] + (1, 2))
    return np.concatenate([base, np.cumsum(steps, axis=-2)], axis=-2)


# ---------------------------------------------------------------- robot descriptions


def _positive_int(name: str, n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"{name}: expected an integer >= 1, got {n!r}")
    return int(n)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _ranges(name: str, r, n: int) -> np.ndarray:
    """A (low, high) range, or one per link, as an array of shape (n, 2)."""
    arr = _finite(name, r)
    if arr.shape not in ((2,), (n, 2)):
        raise ValueError(f"{name}: expected (low, high) or shape ({n}, 2), got {arr.shape}")
    arr = np.broadcast_to(arr, (n, 2))
    if np.any(arr[:, 0] > arr[:, 1]):
        raise ValueError(f"{name}: expected low <= high, got {arr.tolist()}")
    return _frozen(arr)


@dataclass(frozen=True, eq=False)
class LinearPlanarRobot:
    """Planar robot of ``N`` prismatic links, alternating along ``x`` and ``y``.

    Attributes
    ----------
    offsets : ndarray, shape (N, 2)
        Constant position error ``(dx_i, dy_i)`` of every link, mm (zeros = ideal).
    stroke : ndarray, shape (N, 2)
        Extension range ``(low, high)`` of every link, mm; a single ``(low, high)``
        is used for all links.

    Examples
    --------
    >>> robot = LinearPlanarRobot(offsets=[[1.0, 0.0], [0.0, 2.0]], stroke=(0.0, 100.0))
    >>> robot.n_links, robot.measured([10.0, 20.0]).tolist()
    (2, [11.0, 22.0])
    """

    offsets: np.ndarray
    stroke: np.ndarray = field(default=(0.0, 200.0))

    def __post_init__(self):
        off = _finite("offsets", self.offsets)
        if off.ndim != 2 or off.shape[1] != 2 or off.shape[0] < 1:
            raise ValueError(f"offsets: expected shape (N, 2) with N >= 1 (mm), got {off.shape}")
        object.__setattr__(self, "offsets", _frozen(off))
        object.__setattr__(self, "stroke", _ranges("stroke", self.stroke, off.shape[0]))

    @property
    def n_links(self) -> int:
        return self.offsets.shape[0]

    def ideal(self, d) -> np.ndarray:
        """Ideal end point ``(..., 2)`` mm for extensions ``d`` ``(..., N)`` mm."""
        return _linear(_joints("d", d, self.n_links))

    def measured(self, d) -> np.ndarray:
        """Measured end point ``(..., 2)`` mm (ideal plus summed link errors)."""
        return _linear(_joints("d", d, self.n_links)) + self.offsets.sum(0)

    def joint_positions(self, d, measured: bool = False) -> np.ndarray:
        """Base and link ends ``(..., N + 1, 2)`` mm, ideal or with the errors."""
        d = _joints("d", d, self.n_links)
        return linear_joint_positions(d, self.offsets if measured else None)

    def sample_joints(self, n_samples: int, rng=None) -> np.ndarray:
        """Extensions ``(n_samples, N)`` mm, uniform within ``stroke``."""
        rng = check_rng(rng)
        shape = (_positive_int("n_samples", n_samples), self.n_links)
        return rng.uniform(self.stroke[:, 0], self.stroke[:, 1], shape)


@dataclass(frozen=True, eq=False)
class ArticulatedPlanarRobot:
    """Planar robot of ``N`` revolute joints (Eqs. 1-3 of the paper).

    Attributes
    ----------
    lengths : ndarray, shape (N,)
        Nominal link lengths, mm.
    dlengths : ndarray, shape (N,)
        Link-length errors, mm (default zeros).
    dtheta : ndarray, shape (N,)
        Joint-angle errors, rad (default zeros).
    angle_range : ndarray, shape (N, 2)
        Range of every joint angle, rad; a single ``(low, high)`` for all joints.

    Examples
    --------
    >>> robot = ArticulatedPlanarRobot(lengths=[100.0, 100.0], dlengths=[1.0, 0.0])
    >>> np.round(robot.measured([0.0, 0.0]), 9).tolist()
    [201.0, 0.0]
    """

    lengths: np.ndarray
    dlengths: np.ndarray | None = None
    dtheta: np.ndarray | None = None
    angle_range: np.ndarray = field(default=(0.0, np.pi / 2))

    def __post_init__(self):
        lengths = _lengths(self.lengths)
        n = lengths.shape[0]
        dl = np.zeros(n) if self.dlengths is None else _per_link("dlengths", self.dlengths, n)
        dt = np.zeros(n) if self.dtheta is None else _per_link("dtheta", self.dtheta, n)
        object.__setattr__(self, "lengths", _frozen(lengths))
        object.__setattr__(self, "dlengths", _frozen(dl))
        object.__setattr__(self, "dtheta", _frozen(dt))
        object.__setattr__(self, "angle_range", _ranges("angle_range", self.angle_range, n))

    @property
    def n_links(self) -> int:
        return self.lengths.shape[0]

    def ideal(self, theta) -> np.ndarray:
        """Eq. 1: ideal end point ``(..., 2)`` mm for joint angles ``(..., N)`` rad."""
        return _articulated(_joints("theta", theta, self.n_links), self.lengths)

    def measured(self, theta) -> np.ndarray:
        """Eqs. 2-3: measured end point ``(..., 2)`` mm."""
        return _articulated(_joints("theta", theta, self.n_links) + self.dtheta,
                            self.lengths + self.dlengths)

    def joint_positions(self, theta, measured: bool = False) -> np.ndarray:
        """Base and link ends ``(..., N + 1, 2)`` mm, ideal or with the errors."""
        if measured:
            return articulated_joint_positions(theta, self.lengths, self.dlengths, self.dtheta)
        return articulated_joint_positions(theta, self.lengths)

    def sample_joints(self, n_samples: int, rng=None) -> np.ndarray:
        """Joint angles ``(n_samples, N)`` rad, uniform within ``angle_range``."""
        rng = check_rng(rng)
        lo, hi = self.angle_range[:, 0], self.angle_range[:, 1]
        return rng.uniform(lo, hi, (_positive_int("n_samples", n_samples), self.n_links))


# ---------------------------------------------------------------- data generators


def _scale(name: str, s) -> float:
    s = float(_finite(name, s))
    if s < 0:
        raise ValueError(f"{name}: expected a standard deviation >= 0, got {s}")
    return s


@dataclass(frozen=True, eq=False)
class PlanarData:
    """Samples of a planar robot: joints, ideal and measured end points.

    Attributes
    ----------
    robot : LinearPlanarRobot or ArticulatedPlanarRobot
        The robot, with the errors that produced ``measured``.
    joints : ndarray, shape (n, N)
        Extensions (mm) or joint angles (rad).
    ideal, measured : ndarray, shape (n, 2)
        End points, mm.
    """

    robot: LinearPlanarRobot | ArticulatedPlanarRobot
    joints: np.ndarray
    ideal: np.ndarray
    measured: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """Measured minus ideal end point, shape (n, 2), mm."""
        return self.measured - self.ideal


def sample_data(robot, n_samples: int, rng=None) -> PlanarData:
    """Draw ``n_samples`` random joint vectors of ``robot`` and both end points.

    Examples
    --------
    >>> data = sample_data(LinearPlanarRobot(offsets=[[1.0, 2.0]]), 5, rng=0)
    >>> data.ideal.shape, np.round(data.error[0], 9).tolist()
    ((5, 2), [1.0, 2.0])
    """
    q = robot.sample_joints(n_samples, rng)
    return PlanarData(robot, q, robot.ideal(q), robot.measured(q))


def correction_baselines(train: PlanarData, test: PlanarData) -> dict:
    """Test MSE (mm^2 per coordinate) of the two corrections that need no network.

    ``"uncorrected"`` predicts the ideal position; ``"constant"`` adds the mean
    training error (measured minus ideal) to it -- what a network that learned
    only an offset would achieve. Both are scored against ``test.measured``.

    Examples
    --------
    >>> robot = LinearPlanarRobot(offsets=[[1.0, 2.0]])
    >>> b = correction_baselines(sample_data(robot, 20, rng=0), sample_data(robot, 10, rng=1))
    >>> round(b["uncorrected"], 9), round(b["constant"], 9)
    (2.5, 0.0)
    """
    for name, d in (("train", train), ("test", test)):
        if not isinstance(d, PlanarData):
            raise ValueError(f"{name}: expected PlanarData, got {type(d).__name__}")
    if train.ideal.shape[1:] != test.ideal.shape[1:]:
        raise ValueError(f"test: expected points of shape {train.ideal.shape[1:]}, "
                         f"got {test.ideal.shape[1:]}")
    offset = train.error.mean(axis=0)
    return {"uncorrected": float(np.mean((test.ideal - test.measured) ** 2)),
            "constant": float(np.mean((test.ideal + offset - test.measured) ** 2))}


def random_linear_robot(n_links: int, rng=None, *, error_scale: float = 1.0,
                        stroke=(0.0, 200.0)) -> LinearPlanarRobot:
    """Linear robot whose link errors ``(dx_i, dy_i)`` are normal with std ``error_scale`` mm.

    Examples
    --------
    >>> random_linear_robot(3, rng=0).offsets.shape
    (3, 2)
    """
    n = _positive_int("n_links", n_links)
    rng = check_rng(rng)
    offsets = rng.normal(0.0, _scale("error_scale", error_scale), (n, 2))
    return LinearPlanarRobot(offsets=offsets, stroke=stroke)


def random_articulated_robot(n_links: int, rng=None, *, length=200.0, length_error: float = 1.0,
                             angle_error: float = np.deg2rad(0.1),
                             angle_range=(0.0, np.pi / 2)) -> ArticulatedPlanarRobot:
    """Articulated robot with normal errors: ``dl_i`` std ``length_error`` mm, ``dtheta_j``
    std ``angle_error`` rad; ``length`` (mm) is one value for all links or one per link.

    Examples
    --------
    >>> random_articulated_robot(2, rng=0, length=[300.0, 200.0]).lengths.tolist()
    [300.0, 200.0]
    """
    n = _positive_int("n_links", n_links)
    rng = check_rng(rng)
    lengths = _finite("length", length)
    if lengths.shape not in ((), (n,)):
        raise ValueError(f"length: expected one value or shape ({n},) (mm), got {lengths.shape}")
    lengths = np.broadcast_to(lengths, (n,))
    dl = rng.normal(0.0, _scale("length_error", length_error), n)
    dt = rng.normal(0.0, _scale("angle_error", angle_error), n)
    return ArticulatedPlanarRobot(lengths=lengths, dlengths=dl, dtheta=dt, angle_range=angle_range)


def linear_data(n_links: int, n_samples: int, rng=None, *, error_scale: float = 1.0,
                offsets=None, stroke=(0.0, 200.0)) -> PlanarData:
    """Random linear robot (or one with the given ``offsets`` (N, 2) mm) and samples of it.

    Examples
    --------
    >>> data = linear_data(2, 100, rng=1)
    >>> data.joints.shape, data.measured.shape
    ((100, 2), (100, 2))
    """
    n = _positive_int("n_links", n_links)
    rng = check_rng(rng)
    if offsets is None:
        robot = random_linear_robot(n, rng, error_scale=error_scale, stroke=stroke)
    else:
        robot = LinearPlanarRobot(offsets=_per_link("offsets", offsets, n, 2), stroke=stroke)
    return sample_data(robot, n_samples, rng)


def articulated_data(n_links: int, n_samples: int, rng=None, *, length=200.0,
                     length_error: float = 1.0, angle_error: float = np.deg2rad(0.1),
                     dlengths=None, dtheta=None, angle_range=(0.0, np.pi / 2)) -> PlanarData:
    """Random articulated robot (errors drawn, or given as ``dlengths`` mm / ``dtheta`` rad,
    each shape (N,)) and ``n_samples`` samples of it.

    Examples
    --------
    >>> data = articulated_data(3, 50, rng=2)
    >>> data.joints.shape, float(np.abs(data.error).max()) < 20.0
    ((50, 3), True)
    """
    rng = check_rng(rng)
    robot = random_articulated_robot(n_links, rng, length=length, length_error=length_error,
                                     angle_error=angle_error, angle_range=angle_range)
    if dlengths is not None or dtheta is not None:
        robot = ArticulatedPlanarRobot(
            lengths=robot.lengths, angle_range=robot.angle_range,
            dlengths=robot.dlengths if dlengths is None else dlengths,
            dtheta=robot.dtheta if dtheta is None else dtheta)
    return sample_data(robot, n_samples, rng)
