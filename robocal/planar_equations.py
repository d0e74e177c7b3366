"""Position equations of the paper's two planar robots, and their input checks.

Pure functions, one per equation, for the **linear** robot (``N`` prismatic
links alternating along ``x`` and ``y``, each with a constant position error)
and the **articulated** robot (``N`` revolute joints, Eq. 1 of the paper, with
link-length and joint-angle errors, Eqs. 2-3): ideal and measured end points,
and the base plus every link end for drawing. The robot descriptions and the
data generators built on them live in :mod:`robocal.planar`, which re-exports
these functions.

Units: millimetres and radians everywhere; joint arrays are batched ``(..., N)``.
"""
from __future__ import annotations

import numpy as np

from .kinematics import as_real_array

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
    """Ideal end point of the linear robot.

    Parameters
    ----------
    d : array_like, shape (..., N)
        Extensions of the prismatic links, mm. Link ``i`` (0-based) moves along
        ``x`` for even ``i`` and along ``y`` for odd ``i``.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(sum of even links, sum of odd links)``, mm.

    Examples
    --------
    >>> linear_ideal_position([10.0, 20.0, 5.0]).tolist()
    [15.0, 20.0]
    """
    d = _extensions(d)
    return np.stack([d[..., 0::2].sum(-1), d[..., 1::2].sum(-1)], axis=-1)


def linear_measured_position(d, offsets) -> np.ndarray:
    """Measured end point of the linear robot: ideal plus every link's constant error.

    Parameters
    ----------
    d : array_like, shape (..., N)
        Link extensions, mm.
    offsets : array_like, shape (N, 2)
        Constant position error ``(dx_i, dy_i)`` of each link, mm.

    Returns
    -------
    ndarray, shape (..., 2)
        ``ideal + sum_i offsets_i``, mm.

    Examples
    --------
    >>> linear_measured_position([10.0, 20.0], [[0.5, 0.0], [0.0, -1.0]]).tolist()
    [10.5, 19.0]
    """
    ideal = linear_ideal_position(d)
    off = _per_link("offsets", offsets, np.shape(d)[-1], 2)
    return ideal + off.sum(0)


def linear_joint_positions(d, offsets=None) -> np.ndarray:
    """Base and the end of every link of the linear robot, for drawing.

    Parameters
    ----------
    d : array_like, shape (..., N)
        Link extensions, mm.
    offsets : array_like, shape (N, 2), optional
        Per-link constant errors, mm; the end of link ``i`` is displaced by the
        sum of the errors of links ``0..i``. ``None`` draws the ideal robot.

    Returns
    -------
    ndarray, shape (..., N + 1, 2)
        Point 0 is the base (origin), point ``N`` the end point, mm.

    Examples
    --------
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
    """Eq. 1: ideal end point of the planar articulated robot.

    ``x = sum_i l_i cos(sum_{j<=i} theta_j)``, ``y = sum_i l_i sin(sum_{j<=i} theta_j)``.

    Parameters
    ----------
    theta : array_like, shape (..., N)
        Joint angles, rad (each relative to the previous link).
    lengths : array_like, shape (N,)
        Link lengths ``l_i``, mm.

    Returns
    -------
    ndarray, shape (..., 2)
        End point, mm.

    Examples
    --------
    >>> np.round(articulated_ideal_position([0.0, np.pi / 2], [100.0, 50.0]), 9).tolist()
    [100.0, 50.0]
    """
    lengths = _lengths(lengths)
    theta = _joints("theta", theta, lengths.shape[0])
    phi = np.cumsum(theta, axis=-1)
    return np.stack([(lengths * np.cos(phi)).sum(-1), (lengths * np.sin(phi)).sum(-1)], -1)


def articulated_measured_position(theta, lengths, dlengths, dtheta) -> np.ndarray:
    """Eqs. 2-3: measured end point with link-length and joint-angle errors.

    ``x = sum_i (l_i + dl_i) cos(sum_{j<=i} (theta_j + dtheta_j))`` and the same
    with ``sin`` for ``y``. The paper prints ``theta_i`` inside the inner sum; the
    physically meaningful form, used here, sums ``theta_j + dtheta_j`` over
    ``j <= i`` (every joint error rotates all links after it).

    Parameters
    ----------
    theta : array_like, shape (..., N)
        Commanded joint angles, rad.
    lengths, dlengths : array_like, shape (N,)
        Nominal link lengths and their errors, mm.
    dtheta : array_like, shape (N,)
        Joint-angle (zero-offset) errors, rad.

    Returns
    -------
    ndarray, shape (..., 2)
        Measured end point, mm.

    Examples
    --------
    >>> p = articulated_measured_position([0.0], [100.0], [1.0], [np.pi / 2])
    >>> np.round(p, 9).tolist()
    [0.0, 101.0]
    """
    lengths = _lengths(lengths)
    n = lengths.shape[0]
    dl = _per_link("dlengths", dlengths, n)
    dt = _per_link("dtheta", dtheta, n)
    theta = _joints("theta", theta, n)
    return articulated_ideal_position(theta + dt, lengths + dl)


def articulated_joint_positions(theta, lengths, dlengths=None, dtheta=None) -> np.ndarray:
    """Base and the end of every link of the articulated robot, for drawing.

    Parameters
    ----------
    theta : array_like, shape (..., N)
        Joint angles, rad.
    lengths : array_like, shape (N,)
        Link lengths, mm.
    dlengths, dtheta : array_like, shape (N,), optional
        Errors (mm, rad); ``None`` means zero.

    Returns
    -------
    ndarray, shape (..., N + 1, 2)
        Point 0 is the base, point ``N`` the end point (Eq. 1, or Eqs. 2-3), mm.

    Examples
    --------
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
