"""Performance against peers, measured side by side in one run (appendix).

* Forward kinematics: the same robot (MDH table, joint signs, base and
  flange frames) built in roboticstoolbox-python (``DHRobot`` of
  ``RevoluteMDH`` links, evaluated by its C ``ETS.eval``) and in
  pytorch-kinematics (a float64 ``SerialChain``); :func:`check_peer_fk`
  first proves the peers compute the same poses, then :func:`fk_rates`
  times full 4x4 poses on the same joints.
* The optimiser race (:func:`optimiser_race`, from :mod:`peers`).
* Network training: the compiled population trainer against the per-network torch loop
  (:func:`training_speedup`).

Peers are optional (``pip install -r requirements-bench.txt``) and imported
lazily; a missing one is left out with a logging warning.  Units:
millimetres and radians; rates in full poses per second.
"""
from __future__ import annotations

import dataclasses
import os
import time

import numpy as np
from peers import (
    PAPER_TABLE1,
    PEERS,
    PIP_HINT,
    RACE_METHODS,
    Race,
    available,
    fit_cma,
    fit_de_race,
    fit_deap,
    fit_ga_race,
    optimiser_race,
    peer_available,
    race_from,
    race_problem,  # noqa: F401
    race_target,
    require_peer,
)

from robocal._validate import check_int, check_rng
from robocal.kinematics.rotations import rotation_to_rpy
from robocal.kinematics.serial import SerialRobot, check_joints, mdh_transform

__all__ = ['fk_rates', 'optimiser_race', 'peer_available', 'training_speedup']


FK_LABELS = ("robocal SerialRobot.fk", "roboticstoolbox ETS.eval", "pytorch-kinematics")
FK_BASELINE = "roboticstoolbox ETS.eval"
_FK_PEER = dict(zip(FK_LABELS, (None, "roboticstoolbox", "pytorch_kinematics")))


# --------------------------------------------------------------------------- the robot in peers
def rtb_ets(robot: SerialRobot):
    """The robot as a roboticstoolbox ETS (``DHRobot`` of ``RevoluteMDH`` links, ``.ets()``).

    Joint sign -1 is a flipped joint, the MDH theta the joint offset, base and
    flange the robot's base and tool.  Lengths stay in mm.
    """
    rtb = require_peer("roboticstoolbox")
    from spatialmath import SE3
    links = [rtb.RevoluteMDH(alpha=al, a=a, offset=th, d=d, flip=bool(s < 0))
             for (al, a, th, d), s in zip(robot.mdh, robot.joint_sign)]
    arm = rtb.DHRobot(links, base=SE3(robot.base, check=False),
                      tool=SE3(robot.flange, check=False), name=robot.name or "robot")
    return arm.ets()


def chain_offsets(robot: SerialRobot) -> list:
    """Fixed transforms of a URDF-like chain: joint ``i`` origin (4, 4) mm, then the flange.

    Joint ``i`` rotates about its z axis by ``joint_sign_i * q_i``; its origin is
    ``Tz(d_{i-1}) Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(offset_i)`` (the base in front
    of the first), and the last entry is ``Tz(d_n) @ flange``.
    """
    out, pre = [], robot.base
    for alpha, a, theta, d in robot.mdh:
        out.append(pre @ mdh_transform(alpha, a, theta, 0.0))
        pre = mdh_transform(0.0, 0.0, 0.0, d)
    return out + [pre @ robot.flange]


def _origin(T) -> str:
    xyz = " ".join(repr(float(v)) for v in T[:3, 3])
    rpy = " ".join(repr(float(v)) for v in rotation_to_rpy(T[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def mdh_urdf(robot: SerialRobot) -> str:
    """URDF text of the robot (lengths in mm as given): links ``base``, ``link1``.. and ``flange``.

    Note: pytorch-kinematics parses URDF ``rpy`` in float32 (about 1e-7 mm
    off), which is why :func:`pk_chain` builds its frames directly.

    >>> from robocal import kr6r900
    >>> mdh_urdf(kr6r900()).count("<joint ")
    7
    """
    offs, n = chain_offsets(robot), robot.n_joints
    parts = ['<robot name="robocal">', '<link name="base"/>']
    for i in range(n):
        parent = "base" if i == 0 else f"link{i}"
        parts += [f'<link name="link{i + 1}"/>',
                  f'<joint name="joint{i + 1}" type="revolute"><parent link="{parent}"/>'
                  f'<child link="link{i + 1}"/>{_origin(offs[i])}'
                  f'<axis xyz="0 0 {int(robot.joint_sign[i])}"/>'
                  f'<limit lower="{robot.limits[i, 0]!r}" upper="{robot.limits[i, 1]!r}" '
                  'effort="1" velocity="1"/></joint>']
    parts += ['<link name="flange"/>',
              f'<joint name="flange_fixed" type="fixed"><parent link="link{n}"/>'
              f'<child link="flange"/>{_origin(offs[n])}</joint>', '</robot>']
    return "\n".join(parts)


def pk_chain(robot: SerialRobot):
    """The robot as a float64 pytorch-kinematics ``SerialChain`` ending at frame "flange"."""
    pk = require_peer("pytorch_kinematics")
    import torch
    f64 = torch.float64

    def transform(T):
        return pk.Transform3d(matrix=torch.as_tensor(T, dtype=f64)[None], dtype=f64)

    offs = chain_offsets(robot)
    names = ["base"] + [f"link{i + 1}" for i in range(robot.n_joints)] + ["flange"]
    frames = [pk.Frame(names[0], pk.Link(names[0]), pk.Joint(names[0], dtype=f64))]
    for i, name in enumerate(names[1:]):
        kind = "revolute" if i < robot.n_joints else "fixed"
        axis = (0.0, 0.0, float(robot.joint_sign[i]) if kind == "revolute" else 1.0)
        joint = pk.Joint(f"joint{i + 1}", offset=transform(offs[i]), joint_type=kind,
                         axis=axis, dtype=f64)
        frames.append(pk.Frame(name, pk.Link(name), joint))
        frames[-2].children = [frames[-1]]
    return pk.SerialChain(pk.Chain(frames[0], dtype=f64), "flange", dtype=f64)


# --------------------------------------------------------------------------- FK
def _fk_functions(robot: SerialRobot, q: np.ndarray) -> dict:
    """label -> zero-argument callable returning (N, 4, 4) poses, installed peers only."""
    fns = {FK_LABELS[0]: lambda: robot.fk(q)}
    labels = available(FK_LABELS[1:], _FK_PEER)
    if FK_LABELS[1] in labels:
        ets = rtb_ets(robot)
        fns[FK_LABELS[1]] = lambda: ets.eval(q)
    if FK_LABELS[2] in labels:
        import torch
        chain = pk_chain(robot)
        fns[FK_LABELS[2]] = lambda: chain.forward_kinematics(torch.from_numpy(q)).get_matrix()
    return fns


def _checked(robot, q) -> np.ndarray:
    q = np.ascontiguousarray(check_joints(q, robot.n_joints), dtype=np.float64)
    if q.ndim != 2 or len(q) == 0:
        raise ValueError(f"q: expected joint values (N, {robot.n_joints}) rad, N >= 1, "
                         f"got shape {q.shape}")
    return q


def peer_poses(robot: SerialRobot, q) -> dict:
    """label -> flange poses (N, 4, 4) mm of every installed implementation at q (N, n) rad."""
    q = _checked(robot, q)
    return {k: np.asarray(fn(), dtype=float) for k, fn in _fk_functions(robot, q).items()}


def check_peer_fk(robot: SerialRobot, q, atol: float = 1e-9) -> dict:
    """label -> largest |peer pose - robocal pose| (mm, entries of the 4x4) at q (N, n) rad.

    Raises ``RuntimeError`` if a peer differs by more than ``atol`` mm: a
    benchmark of a different robot would mean nothing.
    """
    poses = peer_poses(robot, q)
    ref = poses.pop(FK_LABELS[0])
    dev = {k: float(np.abs(v - ref).max()) for k, v in poses.items()}
    bad = {k: v for k, v in dev.items() if not v <= atol}
    if bad:
        raise RuntimeError(f"peer forward kinematics differ from robocal's by more than "
                           f"{atol} mm: {bad}")
    return dev


def fk_rates(robot: SerialRobot, q, *, repeat: int = 5, check: bool = True) -> dict:
    """label -> full 4x4 flange poses per second at joints q (N, n) rad (best of ``repeat``).

    The implementations run in turn within each repetition (same joints,
    float64, current thread settings, see :func:`thread_settings`); robocal
    first, peers that are not installed are left out.  ``check`` first runs
    :func:`check_peer_fk` on the first 300 poses.

    >>> from robocal import kr6r900, sample_joints
    >>> r = kr6r900()
    >>> list(fk_rates(r, sample_joints(r, 50, rng=0), repeat=1))[0]
    'robocal SerialRobot.fk'
    """
    q = _checked(robot, q)
    repeat = check_int(repeat, "repeat", minimum=1)
    if check:
        check_peer_fk(robot, q[:300])
    fns = _fk_functions(robot, q)
    best = dict.fromkeys(fns, np.inf)
    for fn in fns.values():
        fn()  # warm-up
    for _ in range(max(1, int(repeat))):
        for label, fn in fns.items():
            t = time.perf_counter()
            fn()
            best[label] = min(best[label], time.perf_counter() - t)
    return {label: len(q) / t for label, t in best.items()}


def best_rate(fn, count: int, *, repeat: int = 5) -> float:
    """``count`` / the best wall time (s) of ``repeat`` calls of ``fn()`` after one warm-up."""
    fn()
    best = np.inf
    for _ in range(max(1, int(repeat))):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return count / best


def ratios(rates: dict, baseline: str = FK_BASELINE) -> dict:
    """label -> rate / rates[baseline] (``ValueError`` naming a missing baseline)."""
    if baseline not in rates:
        raise ValueError(f"baseline: {baseline!r} not among the measured labels {list(rates)} "
                         f"({PIP_HINT})")
    return {k: v / rates[baseline] for k, v in rates.items()}


def thread_settings() -> dict:
    """Threads each implementation may use: torch's (pytorch-kinematics), the CPU count
    (robocal's FK thread pool uses up to that many); roboticstoolbox's C loop runs in one."""
    import torch
    cpus = os.cpu_count() or 1
    return {"torch_threads": int(torch.get_num_threads()), "cpu_count": cpus,
            "robocal_fk_workers": cpus, "roboticstoolbox_threads": 1}


# --------------------------------------------------------------------------- training
def _compare(x, y, config, seeds, repeats):
    """(per-network torch s, compiled population s, largest weight difference), timed in alternation."""
    from robocal.nn.mlp import train_network
    from robocal.nn.population import train_population
    warm = dataclasses.replace(config, epochs=1)
    train_network(x, y, warm, rng=seeds[0])                       # untimed warm-up of torch
    train_population(x, y, warm, rng=seeds[:2])                   # ... and of the compiled kernel
    seq_t = bat_t = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        seq = [train_network(x, y, config, rng=s) for s in seeds]
        seq_t = min(seq_t, time.perf_counter() - t)
        t = time.perf_counter()
        bat = train_population(x, y, config, rng=seeds, num_threads=os.cpu_count() or 1)
        bat_t = min(bat_t, time.perf_counter() - t)
    diff = max(float((p - r).detach().abs().max()) for a, b in zip(seq, bat)
               for p, r in zip(a.model.parameters(), b.model.parameters()))
    return seq_t, bat_t, diff


def training_speedup(*, hidden=((50, 50), (16, 16)), members: int = 30, epochs: int = 20,
                     repeats: int = 3, dtype: str = "float64", rng=0) -> dict:
    """The compiled population trainer against the per-network torch loop, per hidden layout.

    ``members`` paper networks (tanh, Adam, MAE, batch 32, ``epochs`` epochs)
    on the paper's 315 training poses of the KR6 R900 (ideal -> measured
    flange positions, mm); member seeds drawn from ``rng``; torch on one
    thread, the compiled trainer on every CPU; best of ``repeats`` alternated
    runs. Returns hidden -> {"sequential" s (torch, one network after
    another), "batched" s (:func:`robocal.nn.train_population`), "ratio"
    sequential/batched, "max_weight_diff"}.
    """
    from robocal.data.simulation import PAPER_SPLIT, make_dataset, random_errors
    from robocal.kinematics.serial import kr6r900
    from robocal.nn.mlp import NetworkConfig
    members, epochs = check_int(members, "members", minimum=1), check_int(epochs, "epochs", 1)
    repeats, rng = check_int(repeats, "repeats", minimum=1), check_rng(rng)
    robot = kr6r900()
    data = make_dataset(robot, robot.with_errors(random_errors(robot, rng=1)), PAPER_SPLIT[0],
                        rng=2)
    seeds = [int(s) for s in np.random.default_rng(rng).integers(2**31, size=members)]
    out = {}
    for h in hidden:
        config = NetworkConfig(hidden=tuple(h), epochs=epochs, dtype=dtype)
        seq_t, bat_t, diff = _compare(data.ideal_position, data.measured_position, config,
                                      seeds, max(1, int(repeats)))
        out[tuple(h)] = {"sequential": seq_t, "batched": bat_t, "ratio": seq_t / bat_t,
                         "max_weight_diff": diff}
    return out
