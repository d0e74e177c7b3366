"""Non-geometric errors of the virtual robot: backlash and gravity compliance.

Two effects that no MDH table can describe are added on top of the true
(geometric) robot of :mod:`robocal.data.simulation`:

* **backlash** -- the load side of each joint trails its motor inside a gap
  of width ``b_i`` (a play operator, :func:`backlash_play`): after a motion
  longer than the gap the joint the robot really reaches is
  ``q_i - s_i b_i / 2``, ``s_i`` the sign of that motion; after a reversal
  shorter than the gap it sits part-way across. This offset is the simulated
  *hidden state* (``Trajectories.state``); a controller knows only its own
  commands, for example the sign of each joint's last commanded motion
  (:func:`robocal.nn.commanded_directions`). The error therefore depends on the
  *history* of the commands, not on the pose alone;
* **compliance** -- joints yield under the gravity torque of a point-mass arm
  (:func:`gravity_torques`): ``delta theta_j = c_j tau_j(q)``
  (:func:`compliance_offsets`), a smooth but non-geometric function of ``q``.

Trajectories are random walks inside the joint limits (:func:`random_walk`);
:func:`make_trajectories` and :func:`make_compliant_dataset` measure them.
Units: millimetres, radians, kilograms, newton metres (torques) and
rad / (N m) (compliances).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import as_real, check_rng
from ..kinematics.serial import SerialRobot, check_joints, joint_frames
from .simulation import TRACKER_NOISE_MM, Dataset, _check_box, measure, sample_joints

GRAVITY = 9.81  # m / s^2, along -z of the base frame
#: Point masses (kg) of the KR6 model at the origins of frames 1..6 and the
#: flange: upper arm and elbow motor lumped at the elbow (frame 3), forearm
#: and wrist at the wrist centre (frame 5), a 3 kg payload at the flange.
KR6_MASSES = (0.0, 0.0, 6.0, 0.0, 4.0, 0.0, 3.0)


def _vector(name: str, value, n: int, unit: str) -> np.ndarray:
    v = np.zeros(n) if value is None else as_real(value, name, f"{n} finite values in {unit}")
    if v.shape != (n,) or not np.isfinite(v).all():
        raise ValueError(f"{name}: expected {n} finite values in {unit}, got {value!r}")
    return v


def _commands(q, initial):
    """Joint commands (..., T, n) rad and the initial motion signs (n,), checked."""
    q = np.asarray(q, dtype=float)
    if q.ndim < 2 or not np.isfinite(q).all():
        raise ValueError(f"q: expected finite joint commands (..., T, n) rad, got shape {q.shape}")
    init = np.broadcast_to(np.asarray(initial, dtype=float), q.shape[-1:])
    if not np.isin(init, (-1.0, 0.0, 1.0)).all():
        raise ValueError(f"initial: expected signs -1, 0 or +1, got {initial!r}")
    return q, init


def motion_signs(q, initial=0.0) -> np.ndarray:
    """Sign of each joint's last non-zero motion along a command sequence.

    Parameters
    ----------
    q : (..., T, n) array
        Joint commands in time order, rad.
    initial : float or (n,) array
        Sign before the first step (-1, 0 or +1; default 0: no backlash offset
        until the joint first moves).

    Returns
    -------
    (..., T, n) array of -1, 0, +1; entry ``t`` is the sign of the last
    non-zero ``q[t'] - q[t'-1]`` with ``t' <= t``.

    >>> motion_signs(np.array([[0.0], [1.0], [1.0], [0.5]]))[:, 0]
    array([ 0.,  1.,  1., -1.])
    """
    q, init = _commands(q, initial)
    step = np.sign(np.diff(q, axis=-2))
    out = np.empty_like(q)
    out[..., 0, :] = init
    for t in range(1, q.shape[-2]):
        s = step[..., t - 1, :]
        out[..., t, :] = np.where(s != 0, s, out[..., t - 1, :])
    return out


def backlash_offsets(signs, backlash) -> np.ndarray:
    """Joint offsets ``-s_i b_i / 2`` (..., n) rad once the gap is crossed.

    ``signs`` (..., n) are motion signs (-1/0/+1), ``backlash`` (n,) the gap
    widths, rad: a joint moving up trails its motor by half the gap. This is
    :func:`backlash_play`'s state after any motion longer than the gap.

    >>> backlash_offsets(np.array([1.0, -1.0, 0.0]), [0.002, 0.002, 0.002]).tolist()
    [-0.001, 0.001, 0.0]
    """
    signs = np.asarray(signs, dtype=float)
    b = _backlash(backlash, signs.shape[-1])
    return -signs * b / 2.0 + 0.0   # + 0.0: no negative zeros


def _backlash(backlash, n: int) -> np.ndarray:
    b = _vector("backlash", backlash, n, "rad")
    if (b < 0).any():
        raise ValueError(f"backlash: expected non-negative widths in rad, got {b.tolist()}")
    return b


def backlash_play(q, backlash, initial=1.0) -> np.ndarray:
    """Backlash state along command sequences: a play (dead-band) operator.

    The load side of joint ``i`` sits anywhere in a gap of width ``b_i``
    around its motor; the motor drags it only once it reaches the gap's
    edge. The offset of the joint the robot reaches from the command is

    ``o_0 = -initial * b / 2``,  ``o_t = clip(o_{t-1} - (q_t - q_{t-1}), -b/2, b/2)``,

    so a motion longer than the gap leaves ``-sign(motion) * b / 2``
    (:func:`backlash_offsets`) and a shorter reversal leaves it part-way.

    Parameters
    ----------
    q : (..., T, n) array
        Joint commands in time order, rad.
    backlash : (n,) array
        Gap widths ``b``, rad (>= 0).
    initial : float or (n,) array
        Direction of the motion that brought the joint to ``q[0]`` (-1, 0 or
        +1; default +1: approached from below). Hidden from a controller that
        only logs the commands from ``q[0]`` on.

    Returns
    -------
    (..., T, n) array, rad: the offsets ``q_reached - q``.

    >>> q = np.array([[0.0], [0.01], [0.009], [0.0]])
    >>> (backlash_play(q, [0.004]) * 1e3).round(3)[:, 0].tolist()
    [-2.0, -2.0, -1.0, 2.0]
    """
    q, init = _commands(q, initial)
    b = _backlash(backlash, q.shape[-1])
    step = np.diff(q, axis=-2)
    out = np.empty_like(q)
    out[..., 0, :] = -init * b / 2.0
    for t in range(1, q.shape[-2]):
        out[..., t, :] = np.clip(out[..., t - 1, :] - step[..., t - 1, :], -b / 2.0, b / 2.0)
    return out


def gravity_torques(robot: SerialRobot, q, masses=KR6_MASSES) -> np.ndarray:
    """Gravity torque about every joint axis of a point-mass arm.

    Parameters
    ----------
    robot : SerialRobot
    q : (..., n) array, rad
    masses : (n + 1,) array, kg
        Point masses at the origins of frames 1..n and of the flange
        (:func:`robocal.kinematics.joint_frames`); gravity is -z of the base frame.

    Returns
    -------
    (..., n) array, N m: ``tau_j = z_j . sum_k (p_k - o_j) x m_k g`` over the
    masses the joint carries, about the MDH z axis of joint ``j``.

    >>> from robocal import kr6r900
    >>> gravity_torques(kr6r900(), np.zeros(6)).round(1)[:3]
    array([ 0. , 89.2, 31.2])
    """
    n = robot.n_joints
    m = _vector("masses", masses, n + 1, "kg")
    q = check_joints(q, n)
    F = joint_frames(robot, q)                       # (..., n+2, 4, 4)
    p = F[..., 1:, :3, 3] / 1000.0                   # masses at frames 1..n, flange (m)
    force = np.array([0.0, 0.0, -GRAVITY]) * m[:, None]
    tau = np.zeros(q.shape)
    for j in range(n):
        o, z = F[..., j + 1, :3, 3] / 1000.0, F[..., j + 1, :3, 2]
        carried = p[..., j:, :] - o[..., None, :]     # masses beyond joint j
        moment = np.cross(carried, force[j:]).sum(axis=-2)
        tau[..., j] = (moment * z).sum(axis=-1)
    return tau


def compliance_offsets(robot: SerialRobot, q, compliance, masses=KR6_MASSES) -> np.ndarray:
    """Joint deflections under gravity, in controller joints: (..., n) rad.

    ``delta theta_j = c_j tau_j(q)`` (``compliance`` (n,) rad/(N m)), mapped
    to joint values through ``robot.joint_sign``.
    """
    c = _vector("compliance", compliance, robot.n_joints, "rad/(N m)")
    if (c < 0).any():
        raise ValueError(f"compliance: expected non-negative values in rad/(N m), got {c.tolist()}")
    return robot.joint_sign * c * gravity_torques(robot, q, masses)


def effective_joints(robot: SerialRobot, q, offsets=None, compliance=None,
                     masses=KR6_MASSES) -> np.ndarray:
    """Joints the robot really reaches: commands + backlash + compliance, (..., n) rad.

    ``offsets`` (..., n) rad are the backlash offsets (:func:`backlash_play`,
    or :func:`backlash_offsets` of motion signs); ``compliance`` (n,)
    rad/(N m) adds the gravity deflection, evaluated at the commands. With
    neither effect the commands are returned unchanged.
    """
    q = check_joints(q, robot.n_joints)
    out = q.copy()
    if offsets is not None:
        offsets = np.asarray(offsets, dtype=float)
        if offsets.shape != q.shape or not np.isfinite(offsets).all():
            raise ValueError(f"offsets: expected finite backlash offsets of shape {q.shape} rad, "
                             f"got {offsets.shape}")
        out = out + offsets
    if compliance is not None:
        out = out + compliance_offsets(robot, q, compliance, masses)
    return out


def random_walk(robot: SerialRobot, n_traj: int, n_steps: int, rng=None, step: float = 0.05,
                p_move: float = 0.5, box=None) -> np.ndarray:
    """Random joint trajectories inside the limits: (n_traj, n_steps, n) rad.

    Each trajectory starts at a uniform sample of the limits (or of ``box``,
    (n, 2) rad inside them); at every step each joint moves with probability
    ``p_move`` by a uniform amount in [-step, step] rad, reflected at the box.
    Joints that stand still keep the sign of their previous motion, so the
    backlash state depends on older history.
    """
    for name, v in (("n_traj", n_traj), ("n_steps", n_steps)):
        if int(v) != v or v < 1:
            raise ValueError(f"{name}: expected a positive integer, got {v}")
    if not (step > 0 and np.isfinite(step)):
        raise ValueError(f"step: expected a positive step in rad, got {step}")
    if not 0 < p_move <= 1:
        raise ValueError(f"p_move: expected a probability in (0, 1], got {p_move}")
    rng = check_rng(rng)
    box = _check_box(robot, box)
    lo, hi = box[:, 0], box[:, 1]
    q = np.empty((int(n_traj), int(n_steps), robot.n_joints))
    q[:, 0] = sample_joints(robot, int(n_traj), rng, box)
    for t in range(1, int(n_steps)):
        moves = rng.random(q[:, 0].shape) < p_move
        nxt = q[:, t - 1] + moves * rng.uniform(-step, step, q[:, 0].shape)
        nxt = np.where(nxt > hi, 2 * hi - nxt, nxt)
        q[:, t] = np.clip(np.where(nxt < lo, 2 * lo - nxt, nxt), lo, hi)
    return q


@dataclass(frozen=True, eq=False)
class Trajectories:
    """Measured command sequences (mm, rad).

    Attributes
    ----------
    q : (M, T, n) commanded joints, rad
    state : (M, T, n) simulated backlash offsets ``q_reached - q``, rad
        (:func:`backlash_play`): the hidden truth of the simulation, not
        something a controller can read (use
        :func:`robocal.nn.commanded_directions` of ``q`` for what it knows)
    ideal : (M, T, 3) nominal flange positions, mm
    measured : (M, T, 3) measured flange positions (true robot, backlash, noise), mm
    """

    q: np.ndarray
    state: np.ndarray
    ideal: np.ndarray
    measured: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """(M, T, 3) mm, measured minus nominal positions."""
        return self.measured - self.ideal

    def subset(self, index) -> "Trajectories":
        """Trajectories ``index`` (ints or a boolean mask over M)."""
        return Trajectories(self.q[index], self.state[index], self.ideal[index],
                            self.measured[index])


def make_trajectories(nominal: SerialRobot, true: SerialRobot, n_traj: int, n_steps: int,
                      backlash, rng=None, noise: float = TRACKER_NOISE_MM, compliance=None,
                      initial=1.0, **walk) -> Trajectories:
    """Random-walk trajectories measured on a true robot with backlash (n,) rad.

    The backlash follows :func:`backlash_play`; ``initial`` is the direction
    of the motion before the first command (default +1: the robot approached
    its start pose from below); ``**walk`` goes to :func:`random_walk`
    (``step``, ``p_move``, ``box``). ``rng`` draws the walks, then the
    tracker noise.

    >>> from robocal import kr6r900
    >>> r = kr6r900()
    >>> make_trajectories(r, r, 2, 5, np.full(6, 1e-3), rng=0).measured.shape
    (2, 5, 3)
    """
    rng = check_rng(rng)
    q = random_walk(nominal, n_traj, n_steps, rng, **walk)
    state = backlash_play(q, backlash, initial)
    q_eff = effective_joints(true, q, state, compliance)
    return Trajectories(q, state, nominal.fk(q)[..., :3, 3],
                        measure(true, q_eff, rng, noise)[..., :3, 3])


def make_compliant_dataset(nominal: SerialRobot, true: SerialRobot, n, compliance, rng=None,
                           noise: float = TRACKER_NOISE_MM, masses=KR6_MASSES) -> Dataset:
    """Like :func:`robocal.make_dataset`, the true robot sagging under gravity.

    ``n`` is a count or joints (N, n) rad; ``compliance`` (n,) rad/(N m).
    Zero compliance gives exactly :func:`robocal.make_dataset`'s numbers.
    """
    rng = check_rng(rng)
    q = sample_joints(nominal, n, rng) if np.ndim(n) == 0 else check_joints(n, nominal.n_joints)
    q_eff = effective_joints(true, q, compliance=compliance, masses=masses)
    return Dataset(q, nominal.fk(q), measure(true, q_eff, rng, noise))
