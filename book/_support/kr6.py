"""Chapter 2's checks of the KR 6 R900 model: Eq. 5 as printed, the URDF chain, the data, identifiability.

Each function returns the values the chapter glues (a dict) or ``(header, rows)``
for :func:`_support.show_table`; ``plot_*`` return a figure.

Examples
--------
>>> import robocal
>>> check = eq5_check(seed=7)
>>> check["kr6_eq5_corrected_vs_mdh"] < 1e-9, round(check["kr6_eq5_printed_det_90"], 3)
(True, -1.0)
"""
from __future__ import annotations

import time

import numpy as np

import robocal

#: the ROS-Industrial URDF chain of the KR 6 R900 sixx: joint origins (mm) and axes
URDF_ORIGINS = ((0, 0, 400), (25, 0, 0), (455, 0, 0), (0, 0, 35), (420, 0, 0), (80, 0, 0))
URDF_AXES = ((0, 0, -1), (0, 1, 0), (0, 1, 0), (-1, 0, 0), (0, 1, 0), (-1, 0, 0))
#: a golden pose: joints (rad) and its flange pose, computed once from the URDF chain
GOLDEN_Q = (0.1, -0.5, 0.8, 0.3, -0.6, 1.0)
GOLDEN_T = ((0.959806849, 0.240641636, -0.144438278, 908.493204924),
            (0.071399162, 0.288349384, 0.954859567, -77.737282429),
            (0.271427657, -0.926793524, 0.259578102, 549.171122923),
            (0, 0, 0, 1))
#: measured points of the identifiability table (flange frame, mm; None: the flange centre)
POINTS = {"flange centre (on axis 6, 80 mm from the wrist)": None,
          "110 mm from the wrist on axis 6": (30.0, 0.0, 0.0),
          "wrist centre": (-80.0, 0.0, 0.0),
          "off-axis reflector (0, 50, 100) mm in the flange frame": (0.0, 50.0, 100.0)}


def eq5_as_printed(alpha, a, theta, d) -> np.ndarray:
    """The paper's Eq. 5 exactly as printed (row 2: + s(alpha), + d s(alpha))."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array([[ct, -st, 0, a], [st * ca, ct * ca, sa, d * sa],
                     [st * sa, ct * sa, ca, d * ca], [0, 0, 0, 1]])


def eq5_corrected(alpha, a, theta, d) -> np.ndarray:
    """Eq. 5 with the signs of the modified convention (row 2: - s(alpha), - d s(alpha))."""
    T = eq5_as_printed(alpha, a, theta, d)
    T[1, 2:4] *= -1
    return T


def eq5_check(seed: int, n: int = 200) -> dict:
    """Printed and corrected Eq. 5 against ``robocal.kinematics.mdh_transform`` on ``n`` random rows."""
    rng = np.random.default_rng(seed)
    samples = np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-500, 500, n),
                               rng.uniform(-np.pi, np.pi, n), rng.uniform(-500, 500, n)])
    mdh = [robocal.kinematics.mdh_transform(*p) for p in samples]
    printed = [eq5_as_printed(*p) for p in samples]
    return {"kr6_eq5_printed_det_90": float(np.linalg.det(eq5_as_printed(np.pi / 2, 0.0, 0.3, 0.0)[:3, :3])),
            "kr6_eq5_printed_orthogonality": float(max(np.abs(P[:3, :3].T @ P[:3, :3] - np.eye(3)).max()
                                                       for P in printed)),
            "kr6_eq5_printed_vs_mdh": float(max(np.abs(P - M).max() for P, M in zip(printed, mdh))),
            "kr6_eq5_corrected_vs_mdh": float(max(np.abs(eq5_corrected(*p) - M).max()
                                                  for p, M in zip(samples, mdh)))}


def mdh_table(robot) -> tuple:
    """``(header, rows)``: the MDH table, angles in degrees for reading."""
    header = ["joint $i$", "$\\alpha_{i-1}$ (deg)", "$a_{i-1}$ (mm)", "$\\theta^0_i$ (deg)", "$d_i$ (mm)",
              "sign $s_i$", "limits (deg)"]
    rows = []
    for i, (row, s, lim) in enumerate(zip(robot.mdh, robot.joint_sign, robot.limits)):
        al, a, th, d = row
        lo, hi = robocal.rad2deg(lim)
        rows.append([i + 1, f"{robocal.rad2deg(al):.0f}", f"{a:.0f}", f"{robocal.rad2deg(th):.0f}",
                     f"{d:.0f}", f"{s:+.0f}", f"{lo:.0f} ... {hi:.0f}"])
    return header, rows


def urdf_chain(q) -> np.ndarray:
    """Flange pose as the URDF writes it: shift to each joint origin, rotate about its axis."""
    T = np.eye(4)
    for origin, axis, angle in zip(URDF_ORIGINS, URDF_AXES, q):
        k = np.array(axis, float)
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        step = np.eye(4)
        step[:3, :3] = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K  # Rodrigues
        step[:3, 3] = origin
        T = T @ step
    return T


def urdf_check(robot, seed: int, n: int = 1000) -> dict:
    """``robot.fk`` against the golden pose and against :func:`urdf_chain` on ``n`` random poses."""
    q = robocal.sample_joints(robot, n, rng=seed)
    return {"kr6_fk_zero": [round(float(v), 9) for v in robot.fk(np.zeros(6))[:3, 3]],
            "kr6_golden_fk_error": float(np.abs(robot.fk(GOLDEN_Q) - np.asarray(GOLDEN_T)).max()),
            "kr6_urdf_vs_mdh": float(np.abs(robot.fk(q) - np.stack([urdf_chain(v) for v in q])).max())}


def population_timing(robot, n_pop: int, n_poses: int, seed: int) -> dict:
    """``fk_tables`` on ``n_pop`` tables x ``n_poses`` poses against one ``fk`` call per pose."""
    rng = np.random.default_rng(seed)
    tables = robot.mdh + np.stack([robocal.random_errors(robot, rng) for _ in range(n_pop)])
    q = robocal.sample_joints(robot, n_poses, rng)
    robocal.kinematics.fk_tables(robot, tables[:2], q[:10])  # warm-up
    start = time.perf_counter()
    poses = robocal.kinematics.fk_tables(robot, tables, q)
    elapsed = time.perf_counter() - start
    start = time.perf_counter()
    for v in q[:200]:
        robot.fk(v)
    loop = (time.perf_counter() - start) / 200
    same = np.allclose(poses[3, :5], robot.with_errors(tables[3] - robot.mdh).fk(q[:5]), atol=1e-10)
    return {"poses": n_pop * n_poses, "population_mposes_per_s": n_pop * n_poses / elapsed / 1e6,
            "loop_kposes_per_s": 1 / loop / 1e3, "agrees": bool(same)}


def draw_arm(ax, robot, q, color="C0", label=None, frames=True, axis_length=80.0):
    """Skeleton of the arm at joints q (rad) on a 3D axis; joint axes in green."""
    pts = robocal.kinematics.skeleton_points(robot, q)
    ax.plot(*pts.T, "-o", color=color, ms=3, lw=3, label=label)
    if frames:
        for T in robocal.kinematics.joint_frames(robot, q)[1:]:
            o, z = T[:3, 3], T[:3, 2]
            ax.plot(*np.stack([o, o + axis_length * z]).T, color="green", lw=1)
    return pts


def _axes3d(ax, title=""):
    ax.set(xlim=(-200, 1000), ylim=(-600, 600), zlim=(0, 1200), xlabel="x (mm)", ylabel="y (mm)",
           zlabel="z (mm)", title=title)
    ax.set_box_aspect((1, 1, 1))


def plot_poses(robot):
    """The arm at q = 0 and at the golden pose, joint axes drawn."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 5.5))
    for k, (q, title) in enumerate([(np.zeros(6), "q = 0"), (GOLDEN_Q, "golden pose")]):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        draw_arm(ax, robot, q)
        _axes3d(ax, title)
    fig.tight_layout()
    return fig


def arms_figure(robot, errors, A1=20.0, A2=-60.0, A3=90.0, A4=0.0, A5=40.0, A6=0.0, error_scale=1.0):
    """The nominal arm and the arm with ``error_scale * errors`` at the joints given (deg)."""
    import matplotlib.pyplot as plt

    q = robocal.deg2rad([A1, A2, A3, A4, A5, A6])
    true = robot.with_errors(error_scale * np.asarray(errors))
    dp = true.fk(q)[:3, 3] - robot.fk(q)[:3, 3]
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    draw_arm(ax, robot, q, "C0", "nominal", frames=False)
    draw_arm(ax, true, q, "C1", f"with errors x{error_scale:g}", frames=False)
    _axes3d(ax, f"|dP| = {np.linalg.norm(dp):.3f} mm, dP = ({dp[0]:.3f}, {dp[1]:.3f}, {dp[2]:.3f}) mm")
    ax.legend(loc="upper left")
    return fig


def arms_widget(robot, errors):
    """:func:`arms_figure` for a few values of A2, A3 and the error size, all drawn now."""
    import functools

    import ipywidgets as widgets

    from . import widgets as support_widgets

    def joint_slider(i, values, value):
        lo, hi = robocal.rad2deg(robot.limits[i])
        return widgets.SelectionSlider(options=[v for v in values if lo <= v <= hi], value=value,
                                       description=f"A{i + 1} (deg)")

    return support_widgets.figure_widget(
        functools.partial(arms_figure, robot, errors),
        A2=joint_slider(1, [-90.0, -60.0, -30.0], -60.0), A3=joint_slider(2, [60.0, 90.0, 120.0], 90.0),
        error_scale=widgets.SelectionSlider(options=[1.0, 30.0, 100.0], value=1.0, description="error size"))


def workspace_errors(robot, errors, n: int, seed: int) -> dict:
    """|P_m - P_i| over ``n`` random poses for ``errors``, and for errors in the paper's GA range."""
    data = robocal.make_dataset(robot, robot.with_errors(errors), n, rng=seed)
    diff = data.measured_position - data.ideal_position
    norm = np.linalg.norm(diff, axis=1)
    paper_like = np.random.default_rng(2020).uniform(*robocal.paper.GA_INIT_RANGE, size=(6, 4))
    paper_data = robocal.make_dataset(robot, robot.with_errors(paper_like), n, rng=seed)
    return {"diff": diff, "kr6_mean_error_norm": float(norm.mean()), "kr6_max_error_norm": float(norm.max()),
            "kr6_mean_error_norm_paper_range": float(np.linalg.norm(paper_data.error, axis=1).mean())}


def plot_workspace_errors(errors: dict):
    """Histograms of the x, y, z differences and of their norm (the "before" of Fig. 2)."""
    import matplotlib.pyplot as plt

    diff = errors["diff"]
    fig, axes = plt.subplots(1, 4, figsize=(11, 2.8))
    for ax, values, name in zip(axes, [*diff.T, np.linalg.norm(diff, axis=1)], ["x", "y", "z", "norm"]):
        ax.hist(values, bins=60, color="C1" if name == "norm" else "C0")
        ax.set(xlabel=f"{'|P_m - P_i|' if name == 'norm' else name + ' difference'} (mm)",
               ylabel="poses" if name == "x" else None)
    fig.suptitle(f"{len(diff)} random poses, one random error set (before calibration)")
    fig.tight_layout()
    return fig


def plot_singular_values(ident):
    """Singular values of the column-normalised identification Jacobian, the rank marked."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    n = len(ident.singular_values)
    ax.semilogy(np.arange(1, n + 1), np.maximum(ident.singular_values, 1e-18), "o-")
    ax.axvline(ident.rank + 0.5, color="grey", ls="--")
    ax.set(xlabel="index", ylabel="singular value (column-normalised J)", title=f"rank {ident.rank} of {n}")
    fig.tight_layout()
    return fig


def null_table(ident) -> tuple:
    """``(header, rows)``: the invisible combinations of ``ident`` and what the free parameters absorb."""
    rows = [["invisible", "  ".join(f"{c:+.4g} {n}" for n, c in d.items())] for d in ident.null_directions]
    rows.append(["held at zero", ", ".join(n for n, f in zip(ident.names, ident.free) if not f)])
    return ["", "parameters"], rows


def point_table(robot, q) -> tuple:
    """``(header, rows)``: the rank and the invisible combinations for each measured point of :data:`POINTS`."""
    rows = []
    for label, point in POINTS.items():
        res = robocal.identifiability(robot, q, point=point)
        nulls = "; ".join(" ".join(f"{c:+.3g}·{n}" for n, c in d.items()) for d in res.null_directions)
        rows.append([label, res.rank, nulls])
    return ["measured point", "rank", "invisible combinations"], rows
