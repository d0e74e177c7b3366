"""Chapter 7's sections after its lead result: the real UR10 of the ipa-robot-accuracy data.

Each function runs one experiment of the chapter on robocal's public API and
returns what the page shows (a table as ``(header, rows)``, a figure) and the
values the chapter glues (``dict``; keys ``ur10_*``). Without the data the
chapter glues :func:`values_without_data` instead. Units: millimetres and
radians (mrad and degrees only in labels).

Examples
--------
>>> header, rows = frames_table(_Frames())
>>> header
['parameter', 'estimate', 'standard deviation']
>>> rows[0], rows[-1]
(['base_rx', '0.0000 rad', '0.001 rad'], ['tool_z', '93.0000 mm', '0.01 mm'])
>>> splits = random_splits(10, 0.2, 2)
>>> [(len(tr), len(te)) for tr, te in splits]
[(8, 2), (8, 2)]
>>> str(values_without_data()["ur10_lm_rms_test_mean"])
'nan'
"""
from __future__ import annotations

import warnings
from functools import partial

import numpy as np

import robocal
from robocal import paper

#: what each series of the data samples
SERIES = {"A": "grid of positions", "B": "joint configurations", "C": "random poses",
          "D": "ISO 9283 cubes"}
#: the page's note when the data is absent
NO_DATA = ("**The ipa-robot-accuracy data was not found, so this chapter's computations are "
           "skipped.** Get it with `git clone https://github.com/christianlandgraf/ipa-robot-accuracy` "
           "and set `ROBOCAL_IPA_DATA` to that folder (or put it at "
           "`../shared/data/ipa-robot-accuracy` beside this clone), then rebuild the book.")
#: the held-out models of one split, as the tables name them
HELD_OUT = {"frames": "frames only", "lm": "frames + geometric errors (LM)",
            "map": "frames + LM + joint error maps"}
#: numbers the chapter publishes with the data; NaN without it
KEYS = ("ur10_n_poses_total", "ur10_tracker_sigma", "ur10_commanded_tool_z", "ur10_commanded_dev_median",
        "ur10_commanded_dev_max", "ur10_tool_z", "ur10_tool_radial", "ur10_tool_short",
        "ur10_frames_std_max_mm", "ur10_frames_std_max_mrad", "ur10_frames_train_rms",
        "ur10_frames_rms_test", "ur10_lm_rms_test", "ur10_map_rms_test", "ur10_frames_rms_test_mean",
        "ur10_lm_rms_test_mean", "ur10_map_rms_test_mean", "ur10_lm_over_map", "ur10_lm_mean_test",
        "ur10_lm_mean_over_rms", "ur10_map_amp_max", "ur10_map_amp_j6", "ur10_map_split_dev_max",
        "ur10_map_min_period", "ur10_curve_lm_366", "ur10_curve_lm_all", "ur10_curve_map_366",
        "ur10_curve_map_all", "ur10_curve_n_all", "ur10_hybrid_rms_test", "ur10_hybrid_rms_train",
        "ur10_hybrid_map_rms_test", "ur10_hybrid_map_rms_train", "ur10_hybrid_lm_rms_test",
        "ur10_hybrid_lm_rms_train", "ur10_hybrid_lm_over_hybrid", "ur10_hybrid_epochs_run",
        "ur10_hybrid_best_epoch", "ur10_hybrid_over_tracker", "ur10_temp_range", "ur10_temp_rms_before",
        "ur10_temp_rms_after", "ur10_register_last_n", "ur10_register_hybrid_vs_lm", "ur10_tool_z_D",
        "ur10_tool_z_D_halves_diff", "ur10_register_hybrid_last_max", "ur10_register_own_max")


def values_without_data() -> dict:
    """Every number of :data:`KEYS` as NaN, and the hybrid's stop reason as "not run"."""
    return {**{k: float("nan") for k in KEYS}, "ur10_hybrid_stop_reason": "not run"}


def quiet_warnings() -> None:
    """Keep the page free of warnings the chapter measures instead of repeating.

    Joint maps applied beyond the joint range they were fitted on (the few-pose table
    counts those poses, the re-registration measures what extrapolation costs) and the
    note on repeated poses of series D.
    """
    warnings.filterwarnings("ignore", category=robocal.calibration.JointRangeWarning)
    warnings.filterwarnings("ignore", message="q: .* duplicated poses")


def _rms(predicted, measured) -> dict:
    return robocal.position_errors(predicted, measured)


# --------------------------------------------------------------------------- the data

def load_all(data_path=None) -> dict:
    """The four series ``{"A": IpaData, ...}`` of the data (``robocal.load_ipa``)."""
    return {s: robocal.load_ipa(data_path, series=s) for s in "ABCD"}


def data_table(data: dict) -> tuple:
    """``(header, rows)``: poses, what each series samples, temperature, tracker σ, span."""
    header = ["series", "poses", "what", "temperature (°C)", "median tracker σ (mm)",
              "span of the probe positions (mm)"]
    rows = []
    for s, d in data.items():
        sd = "—" if d.position_std is None else f"{np.median(d.position_std):.4f}"
        span = np.ptp(d.measured_position, axis=0)
        rows.append([s, f"{len(d):,}", SERIES.get(s, ""), f"{d.temperature.min():.1f} – {d.temperature.max():.1f}",
                     sd, f"{span[0]:.0f} × {span[1]:.0f} × {span[2]:.0f}"])
    return header, rows


def data_values(data: dict, series: str) -> dict:
    """Rows per series, their total and the median tracker σ per axis of ``series`` (mm)."""
    return {"ur10_rows": [len(data[s]) for s in "ABCD"],
            "ur10_n_poses_total": float(sum(len(data[s]) for s in "ABCD")),
            "ur10_tracker_sigma": float(np.median(data[series].position_std))}


def plot_series(d, series: str):
    """The probe positions (tracker frame), the temperature log and the tracker's σ of one series."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(11, 3.3))
    p = d.measured_position
    ax[0].scatter(p[:, 0], p[:, 1], s=2, c=p[:, 2], cmap="viridis")
    ax[0].set(xlabel="x (mm)", ylabel="y (mm)", title=f"series {series}: probe, tracker frame")
    ax[0].set_aspect("equal")
    ax[1].plot(d.temperature, ".", ms=2)
    ax[1].set(xlabel="pose (file order)", ylabel="temperature (°C)", title="temperature")
    ax[2].hist(np.linalg.norm(d.position_std, axis=1), bins=60)
    ax[2].set(xlabel="|σ| of the position (mm)", ylabel="poses", title="tracker's own σ")
    fig.tight_layout()
    return fig


def commanded_check(robot, d) -> tuple:
    """``(X, values)``: the fixed tool transform X with commanded = Rz(π)·fk(q)·X (median over
    the poses), and the spread of its translation over the poses (mm)."""
    X = np.linalg.inv(robocal.kinematics.ur.UR10_ROS_BASE @ robot.fk(d.q)) @ d.commanded
    Xm = np.median(X, axis=0)
    dev = np.linalg.norm(X[:, :3, 3] - Xm[:3, 3], axis=1)
    return Xm, {"ur10_commanded_tool_z": float(Xm[2, 3]), "ur10_commanded_dev_median": float(np.median(dev)),
                "ur10_commanded_dev_max": float(dev.max())}


# --------------------------------------------------------------------------- registration

def random_splits(n: int, test_fraction: float, n_seeds: int) -> list:
    """``[(train, test), ...]``: split ``k`` is ``default_rng(k).permutation(n)``, its first
    ``round(test_fraction * n)`` rows held out."""
    if not 0 < test_fraction < 1:
        raise ValueError(f"test_fraction: expected a share in (0, 1), got {test_fraction}")
    n_test = int(round(test_fraction * n))
    out = []
    for seed in range(n_seeds):
        idx = np.random.default_rng(seed).permutation(n)
        out.append((idx[n_test:], idx[:n_test]))
    return out


class _Frames:      # a stand-in for robocal.estimate_frames' result in the doctest above
    base = np.eye(4)
    tool = np.array([0.0, 0.0, 93.0])
    std = np.array([1e-3] * 3 + [0.01] * 6)


def frames_table(frames) -> tuple:
    """``(header, rows)`` of the nine frame parameters, their estimates and standard deviations.

    The rotation's estimate is the origin of its own local coordinates (0); its σ is that of
    a small rotation about it.
    """
    names = robocal.calibration.frames.FRAME_PARAMETERS
    est = np.concatenate([np.zeros(3), frames.base[:3, 3], frames.tool])
    rows = []
    for name, v, s in zip(names, est, frames.std):
        unit = "rad" if name.startswith("base_r") else "mm"
        rows.append([name, f"{v:.4f} {unit}", f"{s:.2g} {unit}"])
    return ["parameter", "estimate", "standard deviation"], rows


def frames_values(frames, commanded_tool_z: float) -> dict:
    """The probe offset, how well the frames are pinned down and what they leave (mm, mrad)."""
    is_rot = np.array([n.startswith("base_r") for n in robocal.calibration.frames.FRAME_PARAMETERS])
    return {"ur10_tool": frames.tool.tolist(), "ur10_tool_z": float(frames.tool[2]),
            "ur10_tool_radial": float(np.hypot(*frames.tool[:2])),
            "ur10_tool_short": float(commanded_tool_z - frames.tool[2]),
            "ur10_frames_std_max_mm": float(frames.std[~is_rot].max()),
            "ur10_frames_std_max_mrad": float(1e3 * frames.std[is_rot].max()),
            "ur10_n_outliers": int(frames.outliers.size), "ur10_frames_train_rms": float(frames.rms),
            "ur10_base_distance_m": float(np.linalg.norm(frames.base[:3, 3]) / 1000)}


# --------------------------------------------------------------------------- held-out splits

def held_out(robot, q, measured, train, test) -> dict:
    """Frames, then LM, then joint maps fitted on ``train``; their position errors on ``test``.

    Returns ``{"frames", "lm", "map": position_errors, "harmonics": H, "joint_map", "model": LM}``;
    the harmonics are chosen on the training poses (``select_harmonics``), H = 0 keeps LM.
    """
    qt, mt = q[train], measured[train]
    fr = robocal.estimate_frames(robot, qt, mt)
    framed = robocal.calibration.apply_frames(robot, fr.base, fr.tool)
    lm = robocal.calibrate(framed, qt, mt, method="lm")
    h = robocal.calibration.select_harmonics(lm.robot, qt, mt)
    jmap = robocal.calibration.fit_joint_map(lm.robot, qt, mt, max(h, 1))
    mapped = jmap.predict(lm.robot, q[test]) if h else lm.predict(q[test])
    return {"frames": _rms(framed.fk(q[test])[:, :3, 3], measured[test]),
            "lm": _rms(lm.predict(q[test]), measured[test]), "map": _rms(mapped, measured[test]),
            "harmonics": h, "joint_map": jmap, "model": lm}


def held_out_study(robot, d, splits, executor=None) -> list:
    """:func:`held_out` on every split (one task each; an ``executor`` runs them elsewhere)."""
    return robocal.parallel.run_tasks(partial(held_out, robot, d.q, d.measured_position), splits,
                                      executor, names=[f"split {s}" for s in range(len(splits))])


def held_out_table(runs: list, series: str) -> tuple:
    """``(header, rows)``: RMS of split 0, mean (min – max) over the splits, mean distance of split 0."""
    header = [f"held-out error, series {series}", "RMS (mm), split 0",
              f"RMS over {len(runs)} splits: mean (min – max)", "mean distance (mm), split 0"]
    rows = []
    for key, name in HELD_OUT.items():
        v = [r[key]["rms"] for r in runs]
        rows.append([name, f"{v[0]:.3f}", f"{np.mean(v):.3f} ({np.min(v):.3f} – {np.max(v):.3f})",
                     f"{runs[0][key]['mean']:.3f}"])
    return header, rows


def held_out_values(runs: list, test_fraction: float) -> dict:
    """Split 0's and the splits' mean RMS per model, the maps' gain and the harmonics."""
    rms = {k: [r[k]["rms"] for r in runs] for k in HELD_OUT}
    out = {"ur10_test_percent": 100 * test_fraction, "ur10_n_seeds": len(runs)}
    for k, v in rms.items():
        out[f"ur10_{k}_rms_test"] = float(v[0])
        out[f"ur10_{k}_rms_test_mean"] = float(np.mean(v))
    out.update(ur10_lm_over_map=float(np.mean(rms["lm"]) / np.mean(rms["map"])),
               ur10_map_harmonics=[int(r["harmonics"]) for r in runs],
               ur10_lm_mean_test=float(runs[0]["lm"]["mean"]),
               ur10_lm_mean_over_rms=float(runs[0]["lm"]["mean"] / runs[0]["lm"]["rms"]))
    return out


def joint_map_curves(runs: list, q, n_grid: int = 400) -> tuple:
    """``(grids, curves)``: each joint's range (rad, ``(6, n_grid)``) and every split's map
    along it, the other joints at their median (mrad, ``(splits, 6, n_grid)``)."""
    grids = np.linspace(q.min(axis=0), q.max(axis=0), n_grid).T
    curves = np.zeros((len(runs), q.shape[1], n_grid))
    for j in range(q.shape[1]):
        qg = np.tile(np.median(q, axis=0), (n_grid, 1))
        qg[:, j] = grids[j]
        for k, r in enumerate(runs):
            curves[k, j] = 1e3 * r["joint_map"].offsets(qg)[:, j]
    return grids, curves


def plot_joint_maps(runs: list, q, series: str):
    """Every split's joint error map, one panel per joint; the legend below the panels."""
    import matplotlib.pyplot as plt

    grids, curves = joint_map_curves(runs, q)
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.6), sharey=True)
    for j, ax in enumerate(axes.ravel()):
        for k in range(len(runs)):
            ax.plot(np.degrees(grids[j]), curves[k, j], lw=1, color=f"C{k}", label=f"split {k}")
        ax.set(xlabel=f"joint {j + 1} (deg)", title=f"joint {j + 1}")
    for ax in axes[:, 0]:
        ax.set_ylabel("angle error (mrad)")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), fontsize=11, loc="lower center", ncol=3)
    fig.suptitle(f"series {series}: joint error maps, H = {sorted({int(r['harmonics']) for r in runs})} harmonics")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def joint_map_values(runs: list, q) -> dict:
    """Largest amplitude on joints 1-5 and on joint 6, the splits' largest departure from their
    mean curve (mrad) and the finest harmonic's period (degrees)."""
    _, curves = joint_map_curves(runs, q)
    mean_curve = curves.mean(axis=0)
    amp = np.abs(mean_curve).max(axis=1)
    return {"ur10_map_amp_max": float(amp[:5].max()), "ur10_map_amp_j6": float(amp[5]),
            "ur10_map_split_dev_max": float(np.abs(curves - mean_curve).max()),
            "ur10_map_min_period": 360.0 / max(1, max(int(r["harmonics"]) for r in runs))}


# --------------------------------------------------------------------------- learning curve

def learning_curve(robot, d, split, sizes, run_all: dict) -> dict:
    """``{n: held_out(...)}`` on the first ``n`` training poses of ``split`` (same test poses);
    at ``n`` = all of them, ``run_all`` (that split's run, not computed again)."""
    train, test = split
    return {n: run_all if n == len(train) else held_out(robot, d.q, d.measured_position, train[:n], test)
            for n in sizes if n <= len(train)}


def learning_curve_values(curve: dict, n_paper: int) -> dict:
    """The curve's sizes and RMS, and the RMS at the size nearest ``n_paper`` and at the largest."""
    near = min(curve, key=lambda n: abs(n - n_paper))
    top = max(curve)
    return {"ur10_curve_n": list(curve), "ur10_curve_lm_rms": [curve[n]["lm"]["rms"] for n in curve],
            "ur10_curve_map_rms": [curve[n]["map"]["rms"] for n in curve],
            "ur10_curve_lm_366": curve[near]["lm"]["rms"], "ur10_curve_map_366": curve[near]["map"]["rms"],
            "ur10_curve_lm_all": curve[top]["lm"]["rms"], "ur10_curve_map_all": curve[top]["map"]["rms"],
            "ur10_curve_n_all": float(top)}


def learning_curve_figure(curve: dict, d, test, n: int):
    """The learning curve (``n`` marked) and the histogram of LM's held-out errors at ``n`` poses."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 3.6))
    ns = list(curve)
    for key, label in (("frames", "frames only"), ("lm", "frames + LM"), ("map", "frames + LM + joint maps")):
        ax[0].semilogx(ns, [curve[k][key]["rms"] for k in ns], "o-", label=label)
    ax[0].axvline(n, color="grey", ls=":")
    ax[0].set(xlabel="training poses", ylabel="held-out RMS (mm)", title="learning curve")
    ax[0].legend(fontsize=11, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2)
    err = np.linalg.norm(curve[n]["model"].predict(d.q[test]) - d.measured_position[test], axis=1)
    ax[1].hist(err, bins=50)
    ax[1].set(xlabel="held-out error |P - m| (mm)", ylabel="poses", title=f"frames + LM, {n} training poses")
    fig.tight_layout()
    return fig


def learning_curve_widget(curve: dict, d, test, start: int = 366):
    """A slider over the curve's sizes above :func:`learning_curve_figure` (``start`` if present)."""
    import ipywidgets as widgets

    from .widgets import figure_widget

    first = start if start in curve else list(curve)[0]
    return figure_widget(partial(learning_curve_figure, curve, d, test),
                         n=widgets.SelectionSlider(options=list(curve), value=first, description="poses"))


# --------------------------------------------------------------------------- the hybrid

HYBRID_PARTS = {"lm": "frames + geometric (LM)", "map_rms": "frames + LM + joint maps",
                "rms": "frames + LM + joint maps + network (hybrid)"}


def hybrid_fit(robot, d, split, epochs: int):
    """``calibrate(method="hybrid")`` on the split's training poses, frames estimated, ``rng=0``;
    the held-out poses are only recorded along the network's training."""
    train, test = split
    return robocal.calibrate(robot, d.q[train], d.measured_position[train], method="hybrid", rng=0,
                             base="estimate", tool="estimate", epochs=epochs,
                             q_val=d.q[test], measured_val=d.measured_position[test])


def _hybrid_predictors(hybrid) -> dict:
    return {"lm": hybrid.parametric.predict, "map_rms": hybrid.predict_map, "rms": hybrid.predict}


def hybrid_errors(hybrid, d, split) -> dict:
    """``{part: {"train", "test": position_errors}}`` of LM, LM + maps and the hybrid."""
    train, test = split
    return {k: {part: _rms(f(d.q[rows]), d.measured_position[rows]) for part, rows in
                (("train", train), ("test", test))} for k, f in _hybrid_predictors(hybrid).items()}


def hybrid_table(errs: dict, frames_run: dict, series: str) -> tuple:
    """``(header, rows)``: training RMS, held-out RMS and mean distance of each stage."""
    header = [f"series {series}, split 0", "training RMS (mm)", "held-out RMS (mm)", "held-out mean distance (mm)"]
    rows = [["frames only", "—", f"{frames_run['rms']:.3f}", f"{frames_run['mean']:.3f}"]]
    rows += [[HYBRID_PARTS[k], f"{v['train']['rms']:.3f}", f"{v['test']['rms']:.3f}", f"{v['test']['mean']:.3f}"]
             for k, v in errs.items()]
    return header, rows


def hybrid_values(hybrid, errs: dict, d) -> dict:
    """Each stage's RMS (training and held-out), the network's stop and how far above the
    tracker's noise (√3 × its median σ per axis) the hybrid stays."""
    info = hybrid.network.info
    out = {}
    for key, e in errs.items():
        key = key if key != "lm" else "lm_rms"
        out[f"ur10_hybrid_{key}_test"] = e["test"]["rms"]
        out[f"ur10_hybrid_{key}_train"] = e["train"]["rms"]
    out.update(ur10_hybrid_lm_over_hybrid=errs["lm"]["test"]["rms"] / errs["rms"]["test"]["rms"],
               ur10_hybrid_over_tracker=float(errs["rms"]["test"]["rms"] / (np.sqrt(3) * np.median(d.position_std))),
               ur10_hybrid_harmonics=int(hybrid.info["harmonics"]), ur10_hybrid_stop_reason=str(info["stop_reason"]),
               ur10_hybrid_epochs_run=float(len(hybrid.history["train_mse"])),
               ur10_hybrid_best_epoch=float(info["best_epoch"]))
    return out


def plot_hybrid(hybrid, errs: dict, d, test):
    """The residual network's training curves (RMS) and the held-out errors of each stage."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.4))
    for key, label in (("train_mse", "training (rows fitted)"), ("holdout_mse", "holdout (decides the stop)"),
                       ("val_mse", "held-out test poses (recorded only)")):
        ax[0].semilogy(np.sqrt(hybrid.history[key]), label=label)
    ax[0].axvline(hybrid.network.info["best_epoch"], color="grey", ls=":", label="epoch kept")
    ax[0].axhline(errs["map_rms"]["test"]["rms"], color="k", ls="--", lw=0.8, label="LM + maps, held-out")
    ax[0].set(xlabel="epoch", ylabel="RMS of the hybrid (mm)", title="hybrid: the residual network's training")
    for (k, predict), label in zip(_hybrid_predictors(hybrid).items(), ("frames + geometric (LM)", "+ joint maps",
                                                                          "hybrid")):
        ax[1].hist(np.linalg.norm(predict(d.q[test]) - d.measured_position[test], axis=1), bins=50, alpha=0.6,
                   label=label)
    ax[1].set(xlabel="held-out error (mm)", ylabel="poses")
    for a in ax:
        a.legend(fontsize=11, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=2)
    fig.tight_layout()
    return fig


def _rms_distance(r) -> float:
    return float(np.sqrt(np.mean(np.sum(r ** 2, axis=1))))


def temperature_check(d, split, lm) -> dict:
    """A linear temperature term per axis fitted to LM's training residual; LM's held-out RMS
    before and after subtracting it, and the series' temperature range (°C)."""
    train, test = split
    t = d.temperature - d.temperature[train].mean()
    r_train = d.measured_position[train] - lm.predict(d.q[train])
    r_test = d.measured_position[test] - lm.predict(d.q[test])
    coef, *_ = np.linalg.lstsq(np.column_stack([np.ones(len(train)), t[train]]), r_train, rcond=None)
    corrected = r_test - np.column_stack([np.ones(len(test)), t[test]]) @ coef
    return {"ur10_temp_range": float(np.ptp(d.temperature)), "ur10_temp_rms_before": _rms_distance(r_test),
            "ur10_temp_rms_after": _rms_distance(corrected), "ur10_temp_slope": coef[1].tolist()}


def temperature_table(values: dict) -> tuple:
    """``(header, rows)`` of :func:`temperature_check`."""
    slope = ", ".join(f"{v:+.4f}" for v in values["ur10_temp_slope"])
    return (["temperature range (°C)", "slope x, y, z (mm/°C)", "held-out LM RMS (mm)", "with the term (mm)"],
            [[f"{values['ur10_temp_range']:.2f}", slope, f"{values['ur10_temp_rms_before']:.4f}",
              f"{values['ur10_temp_rms_after']:.4f}"]])


def paper_readings() -> tuple:
    """``(header, rows, values)``: the paper's best network MSE (``robocal.paper``) as an RMS
    distance (mm) under each reading of its unit, and the glue keys ``ur10_paper_rms_*``."""
    from .tables import paper_mse_readings

    best = paper.NETWORK_SEARCH_BEST_MSE
    readings = {r: v["rms"] for r, v in paper_mse_readings().items()}
    named = (("per_axis", "per-axis mm^2", f"per-axis mean squared error, mm²: √(3 × {best})"),
             ("per_pose", "per-pose mm^2", f"per-pose mean squared distance, mm²: √{best}"),
             ("rms", "RMS mm", "RMS, mm"))
    rows = [[text, f"{readings[name]:.2f}"] for _, name, text in named]
    values = {f"ur10_paper_rms_{key}": float(readings[name]) for key, name, _ in named}
    return [f"reading of the paper's {best} (Sect. 3)", "as an RMS distance (mm)"], rows, values


# --------------------------------------------------------------------------- re-registration

def reregistration_study(robot, data: dict, series: str, hybrid, sizes) -> dict:
    """The calibration of ``series`` moved to each other series by ``reregister_base`` on
    ``k`` random points (``k`` in ``sizes``), tested on that series' other poses.

    Returns ``{s: {"lm": [rms per k], "hybrid": [...], "frames_own": rms, "tool": probe offset}}``;
    ``frames_own`` is the nominal UR10 with frames fitted on those held-out poses themselves.
    """
    cross = {}
    for s in (s for s in data if s != series):
        e = data[s]
        perm = np.random.default_rng(1).permutation(len(e))
        held = perm[max(sizes):]
        own = robocal.calibrate(robot, e.q[held], e.measured_position[held], method="frames",
                                base="estimate", tool="estimate")
        cross[s] = {"frames_own": _rms(own.predict(e.q[held]), e.measured_position[held])["rms"],
                    "tool": own.info["frames"].tool}
        for name, model in (("lm", hybrid.parametric), ("hybrid", hybrid)):
            moved = [robocal.calibration.reregister_base(model, e.q[perm[:k]], e.measured_position[perm[:k]])
                     for k in sizes]
            cross[s][name] = [_rms(m.predict(e.q[held]), e.measured_position[held])["rms"] for m in moved]
    return cross


def reregistration_table(cross: dict, sizes) -> tuple:
    """``(header, rows)``: held-out RMS per series and model against the registration points,
    and the probe offset and RMS of the series' own frames fit."""
    header = ["series", "model", *(f"{k} points" for k in sizes), "own frames fit (nominal geometry)",
              "its probe offset (mm)"]
    rows = []
    for s, c in cross.items():
        for name in ("lm", "hybrid"):
            own = [f"{c['frames_own']:.3f}", ", ".join(f"{v:.1f}" for v in c["tool"])] if name == "lm" else ["", ""]
            rows.append([s, name, *(f"{v:.3f}" for v in c[name]), *own])
    return header, rows


def tool_halves(robot, e, rng=2) -> float:
    """How far apart two disjoint random halves of a series put the probe offset along the
    flange axis (mm): how well its poses determine it."""
    halves = np.array_split(np.random.default_rng(rng).permutation(len(e)), 2)
    z = [robocal.estimate_frames(robot, e.q[h], e.measured_position[h]).tool[2] for h in halves]
    return float(abs(z[0] - z[1]))


def reregistration_values(cross: dict, sizes, halves_diff: float) -> dict:
    """Every series' curves, the largest last-size hybrid and own-fit RMS, the maps' and
    network's largest effect against LM, and series D's probe offset."""
    out = {"ur10_register_n": list(sizes), "ur10_register_last_n": float(sizes[-1])}
    for s, c in cross.items():
        out[f"ur10_register_{s}_hybrid_rms"] = c["hybrid"]
        out[f"ur10_register_{s}_lm_rms"] = c["lm"]
        out[f"ur10_register_{s}_frames_own_rms"] = c["frames_own"]
    out.update(ur10_register_hybrid_vs_lm=float(max(abs(c["hybrid"][-1] - c["lm"][-1]) for c in cross.values())),
               ur10_register_hybrid_last_max=float(max(c["hybrid"][-1] for c in cross.values())),
               ur10_register_own_max=float(max(c["frames_own"] for c in cross.values())),
               ur10_tool_z_D=float(cross["D"]["tool"][2]) if "D" in cross else float("nan"),
               ur10_tool_z_D_halves_diff=halves_diff)
    return out


def plot_reregistration(cross: dict, sizes, series: str):
    """Held-out RMS against the registration points per series (hybrid and LM); legend outside."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.6))
    for i, (s, c) in enumerate(cross.items()):
        ax.semilogx(sizes, c["hybrid"], "o-", color=f"C{i}", label=f"{s}: hybrid")
        ax.semilogx(sizes, c["lm"], "x:", color=f"C{i}", label=f"{s}: LM")
    ax.set(xlabel="registration points", ylabel="held-out RMS (mm)", title=f"calibrated on {series}, base re-registered")
    ax.set_xticks(list(sizes), [str(k) for k in sizes])
    ax.minorticks_off()
    ax.legend(fontsize=11, loc="upper left", bbox_to_anchor=(1.02, 1))
    fig.tight_layout()
    return fig
