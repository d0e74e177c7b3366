"""A virtual robot that produces calibration data (millimetres, radians).

The *nominal* model gives the ideal flange poses ``P_i``; the *true* robot
(nominal plus kinematic errors) gives the measured poses ``P_m``, to whose
positions laser-tracker noise is added (default sigma 0.018 mm per axis, the
paper's FARO ION). Joint samples always lie inside the joint limits.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import paper
from .._validate import check_int, check_rng
from ..kinematics.serial import SerialRobot, as_real_array, check_joints

TRACKER_NOISE_MM = paper.TRACKER_ERROR_MM  # FARO ION, the paper's laser tracker
#: The paper's range [1e-8, 1e-2] (Sect. 3): the range in which its GA *initialises*
#: its individuals (24 numbers each). The paper does not state the size of the errors
#: of its simulated robot; this is no error model (``robocal.paper.GA_INIT_RANGE``).
PAPER_ERROR_RANGE = paper.GA_INIT_RANGE
PAPER_SPLIT = paper.SPLIT  # the paper's 366 poses: training / test


def _check_box(robot: SerialRobot, box) -> np.ndarray:
    lim = robot.limits
    if box is None:
        return lim
    box = as_real_array(box, "box", f"(low, high) rad of shape {lim.shape}")
    if box.shape != lim.shape or not np.isfinite(box).all() or (box[:, 0] > box[:, 1]).any():
        raise ValueError(f"box: expected finite (low, high) rad of shape {lim.shape}, got {box}")
    if (box[:, 0] < lim[:, 0] - 1e-12).any() or (box[:, 1] > lim[:, 1] + 1e-12).any():
        raise ValueError(f"box: must lie inside the joint limits {lim.tolist()} rad, got {box.tolist()}")
    return box


def _count(name: str, n) -> int:
    """A sample count: a non-negative integer (``ValueError`` naming ``name`` otherwise)."""
    ok = isinstance(n, (int, np.integer, float, np.floating)) and not isinstance(n, bool)
    if not ok or not np.isfinite(n) or int(n) != n or n < 0:
        raise ValueError(f"{name}: expected a non-negative integer number of samples, got {n!r}")
    return int(n)


def _scale(name: str, v, unit: str) -> float:
    """A finite scale >= 0 (a standard deviation or half-width) in ``unit``."""
    v = as_real_array(v, name, f"a standard deviation >= 0 in {unit}")
    if v.ndim != 0 or not np.isfinite(v) or v < 0:
        raise ValueError(f"{name}: expected a finite standard deviation >= 0 in {unit}, got {v}")
    return float(v)


def sample_joints(robot: SerialRobot, n: int, rng=None, box=None) -> np.ndarray:
    """Uniform joint samples inside the limits (or inside ``box``).

    Parameters
    ----------
    robot : SerialRobot
    n : int
        Number of samples.
    rng : seed or np.random.Generator
    box : (n_joints, 2) array, optional
        Sub-box (low, high) rad inside the limits, e.g. one arm configuration;
        a joint with low == high is held fixed.

    Returns
    -------
    (n, n_joints) array, rad.

    >>> from robocal import kr6r900
    >>> sample_joints(kr6r900(), 3, rng=0).shape
    (3, 6)
    """
    n = _count("n", n)
    box = _check_box(robot, box)
    rng = check_rng(rng)
    return rng.uniform(box[:, 0], box[:, 1], size=(int(n), robot.n_joints))


def random_errors(robot: SerialRobot, rng=None, angle: float = 0.0015, length: float = 0.5,
                  distribution: str = "normal") -> np.ndarray:
    """A random error table (n, 4) for :meth:`SerialRobot.with_errors`.

    Parameters
    ----------
    angle : float
        Scale of the alpha and theta errors, rad (standard deviation for
        ``"normal"``, half-width for ``"uniform"``). Default 0.0015 rad.
    length : float
        Scale of the a and d errors, mm. Default 0.5 mm.
    distribution : {"normal", "uniform"}

    Notes
    -----
    The paper does not give the size of its simulated robot's errors (its
    [1e-8, 1e-2], ``PAPER_ERROR_RANGE``, is the initialisation range of its
    GA's individuals); the defaults here are typical of a real industrial arm.
    :func:`make_scaled_dataset` scales a table to a given before-calibration error.

    Examples
    --------
    >>> from robocal import kr6r900
    >>> random_errors(kr6r900(), rng=0).shape
    (6, 4)
    """
    rng = check_rng(rng)
    angle, length = _scale("angle", angle, "rad"), _scale("length", length, "mm")
    scale = np.array([angle, length, angle, length], dtype=float)
    shape = (robot.n_joints, 4)
    if distribution == "normal":
        return rng.normal(size=shape) * scale
    if distribution == "uniform":
        return rng.uniform(-1.0, 1.0, size=shape) * scale
    raise ValueError(f"distribution: expected 'normal' or 'uniform', got {distribution!r}")


@dataclass(frozen=True, eq=False)
class Dataset:
    """Calibration data: joints, ideal (nominal) and measured (true + noise) poses.

    Attributes
    ----------
    q : (N, n) rad
    ideal : (N, 4, 4) mm, nominal-model flange poses ``P_i``
    measured : (N, 4, 4) mm, true-robot flange poses ``P_m`` with tracker noise on positions
    """

    q: np.ndarray
    ideal: np.ndarray
    measured: np.ndarray

    def __post_init__(self):
        N = len(self.q)
        if self.ideal.shape != (N, 4, 4) or self.measured.shape != (N, 4, 4):
            raise ValueError(f"Dataset: ideal/measured must be ({N}, 4, 4), got "
                             f"{self.ideal.shape}, {self.measured.shape}")

    def __len__(self) -> int:
        return len(self.q)

    @property
    def ideal_position(self) -> np.ndarray:
        """(N, 3) mm, nominal flange positions."""
        return self.ideal[:, :3, 3]

    @property
    def measured_position(self) -> np.ndarray:
        """(N, 3) mm, measured flange positions."""
        return self.measured[:, :3, 3]

    @property
    def error(self) -> np.ndarray:
        """(N, 3) mm, ``P_m - P_i`` positions."""
        return self.measured_position - self.ideal_position

    def subset(self, index) -> "Dataset":
        """Rows ``index`` (array of ints or a boolean mask) as a new data set."""
        return Dataset(self.q[index], self.ideal[index], self.measured[index])


def measure(true: SerialRobot, q, rng=None, noise: float = TRACKER_NOISE_MM) -> np.ndarray:
    """Tracker measurement: true flange poses (N, 4, 4) mm with N(0, noise^2) added per position axis."""
    noise = _scale("noise", noise, "mm")
    rng = check_rng(rng)
    T = true.fk(q)
    T[..., :3, 3] += rng.normal(scale=noise, size=T.shape[:-2] + (3,)) if noise else 0.0
    return T


def make_dataset(nominal: SerialRobot, true: SerialRobot, n, rng=None,
                 noise: float = TRACKER_NOISE_MM, box=None) -> Dataset:
    """Sample ``n`` joint vectors and return ideal and measured poses.

    ``n`` may also be a joint array (N, n_joints) rad to measure given poses.

    >>> from robocal import kr6r900
    >>> r = kr6r900()
    >>> len(make_dataset(r, r.with_errors(random_errors(r, rng=1)), 5, rng=2))
    5
    """
    if nominal.n_joints != true.n_joints:
        raise ValueError("true: must have as many joints as nominal")
    rng = check_rng(rng)
    q = _poses(nominal, n, rng, box)
    return Dataset(q, nominal.fk(q), measure(true, q, rng, noise))


def _poses(nominal, n, rng, box) -> np.ndarray:
    """``n`` joint vectors sampled inside the limits (or ``box``), or ``n`` itself (N, n) rad."""
    if not (isinstance(n, (list, tuple)) or (isinstance(n, np.ndarray) and n.ndim > 0)):
        return sample_joints(nominal, n, rng, box)     # a count (validated there)
    q = check_joints(n, nominal.n_joints, "n")
    if q.ndim != 2 or len(q) == 0:
        raise ValueError(f"n: expected a count or joints (N, {nominal.n_joints}) rad, got {q.shape}")
    return q


def train_test_split(data: Dataset, n_train: int, n_test: int | None = None, rng=None):
    """Random disjoint split into (train, test); ``n_test`` defaults to the rest.

    The paper's split is ``train_test_split(data366, 315, 51)``.
    """
    N = len(data)
    n_test = N - n_train if n_test is None else n_test
    if n_train < 0 or n_test < 0 or n_train + n_test > N:
        raise ValueError(f"n_train, n_test: need n_train + n_test <= {N}, got {n_train} + {n_test}")
    perm = check_rng(rng).permutation(N)
    return data.subset(perm[:n_train]), data.subset(perm[n_train:n_train + n_test])


def make_train_test(nominal: SerialRobot, true: SerialRobot, n_train: int, n_test: int, rng=None,
                    noise: float = TRACKER_NOISE_MM, box=None):
    """Independent training and test sets (separately sampled poses), e.g. 10/100/1000 + 1000.

    Returns ``(train, test)`` :class:`Dataset` objects; same arguments as :func:`make_dataset`.

    >>> from robocal import kr6r900
    >>> r = kr6r900()
    >>> [len(d) for d in make_train_test(r, r, 10, 100, rng=0)]
    [10, 100]
    """
    rng = check_rng(rng)
    n_train, n_test = check_int(n_train, "n_train", minimum=1), check_int(n_test, "n_test", 0)
    train = make_dataset(nominal, true, n_train, rng, noise, box)
    return train, make_dataset(nominal, true, n_test, rng, noise, box)


# --- error magnitude matched to a "before calibration" value --------------------------

#: Readings of a "mean squared error" of position differences d = P_m - P_i (N, 3) mm:
#: the mean over poses and axes of d^2 (mm^2), the mean over poses of ``|d|^2`` (mm^2),
#: and the root of the latter (mm). The same strings as ``robocal.paper.MSE_UNIT_READINGS``.
MSE_READINGS = paper.MSE_UNIT_READINGS


def error_measure(diff, reading: str = "per-axis mm^2") -> float:
    """One number for position differences ``diff`` (N, 3) mm under a :data:`MSE_READINGS` reading.

    >>> d = np.array([[1.0, 2.0, 2.0], [0.0, 0.0, 3.0]])
    >>> [error_measure(d, r) for r in MSE_READINGS]
    [3.0, 9.0, 3.0]
    """
    d = as_real_array(diff, "diff", "position differences (N, 3) mm")
    if d.ndim != 2 or d.shape[1] != 3 or len(d) == 0:
        raise ValueError(f"diff: expected position differences (N, 3) mm, got shape {d.shape}")
    per_pose = float(np.mean(np.sum(d * d, axis=1)))
    if reading == "per-axis mm^2":
        return per_pose / 3
    if reading == "per-pose mm^2":
        return per_pose
    if reading == "RMS mm":
        return float(np.sqrt(per_pose))
    raise ValueError(f"reading: expected one of {MSE_READINGS}, got {reading!r}")


def make_scaled_dataset(nominal: SerialRobot, errors, n, before: float,
                        reading: str = "per-axis mm^2", rng=None,
                        noise: float = TRACKER_NOISE_MM, box=None):
    """A data set whose *before-calibration* error is exactly ``before`` under ``reading``.

    Samples ``n`` poses and the tracker noise once (with ``rng``, in the order of
    :func:`make_dataset`, so ``scale == 1`` reproduces ``make_dataset`` with the
    same seed), then finds the factor ``scale`` for which the true robot
    ``nominal.with_errors(scale * errors)`` gives measured positions with
    ``error_measure(measured - ideal, reading) == before`` (Brent's method on
    the scale, relative tolerance 1e-12). The *direction* of the error table is
    kept, only its size changes.

    ``errors`` (n_joints, 4) rad/mm, e.g. from :func:`random_errors`; ``n``, ``rng``,
    ``noise`` and ``box`` as for :func:`make_dataset`. Returns ``(data, true robot,
    scale)``; ``ValueError`` when ``before`` lies below what the noise alone gives or
    cannot be reached.

    >>> from robocal import kr6r900
    >>> r = kr6r900()
    >>> data, true, s = make_scaled_dataset(r, random_errors(r, rng=1), 50, 7.92, rng=2)
    >>> round(error_measure(data.error), 9)
    7.92
    """
    from scipy.optimize import brentq

    errors = as_real_array(errors, "errors", f"an error table ({nominal.n_joints}, 4) rad/mm")
    if errors.shape != (nominal.n_joints, 4) or not np.isfinite(errors).all() or not errors.any():
        raise ValueError(f"errors: expected a finite, non-zero table ({nominal.n_joints}, 4), "
                         f"got shape {errors.shape}")
    before = float(before)
    if not (np.isfinite(before) and before > 0):
        raise ValueError(f"before: expected a value > 0, got {before!r}")
    noise = _scale("noise", noise, "mm")
    rng = check_rng(rng)
    q = _poses(nominal, n, rng, box)
    ideal = nominal.fk(q)
    shift = rng.normal(scale=noise, size=(len(q), 3)) if noise else np.zeros((len(q), 3))

    def measured(scale):
        T = nominal.with_errors(scale * errors).fk(q)
        T[..., :3, 3] += shift
        return T

    def gap(scale):
        return error_measure(measured(scale)[:, :3, 3] - ideal[:, :3, 3], reading) - before

    if gap(0.0) >= 0:
        raise ValueError(f"before: {before} is not above what the noise alone gives "
                         f"({gap(0.0) + before:.3g}, {reading})")
    hi = 1.0
    while gap(hi) < 0:
        hi *= 2.0
        if hi > 1e6:
            raise ValueError(f"before: {before} ({reading}) cannot be reached by scaling errors")
    scale = brentq(gap, 0.0 if hi == 1.0 else hi / 2, hi, xtol=1e-15, rtol=1e-12)
    return Dataset(q, ideal, measured(scale)), nominal.with_errors(scale * errors), float(scale)
