"""Chapter 8's experiments: backlash and a sequence model, gravity compliance and the hybrid, a GP's error bars.

:func:`backlash_study`, :func:`compliance_study` and :func:`gp_study` each run one
section and return a dataclass holding what the chapter draws and a ``values``
dict of what it glues; ``*_table`` return ``(header, rows)`` for
:func:`_support.show_table`; ``plot_*`` draw the figures.

Examples
--------
>>> bool(np.isclose(rms(np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 0.0]])), np.sqrt(12.5)))
True
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

import robocal
from robocal import paper

#: joints whose angles move the flange centre (joint 6 does not)
POSITION_JOINTS = (0, 1, 2, 3, 4)
#: the walks' region: +-0.5 rad around the arm-up pose
WALK_BOX = np.array([[-0.5, 0.5], [-np.pi / 2 - 0.5, -np.pi / 2 + 0.5], [np.pi / 2 - 0.5, np.pi / 2 + 0.5],
                     [-0.5, 0.5], [-0.5, 0.5], [-0.5, 0.5]])
MODELS = ("memoryless", "direction features", "LSTM")
KEYS = {"before": "before", "LM": "lm", "memoryless": "memoryless", "direction features": "direction",
        "LSTM": "lstm"}


def rms(err) -> float:
    """RMS of the 3-D distance of position errors ``(N, 3)``, mm (``robocal.position_errors``)."""
    err = np.asarray(err, float)
    return robocal.position_errors(err, np.zeros_like(err))["rms"]


def _progress(items, desc, progress):
    if not progress:
        return items
    from tqdm.auto import tqdm
    return tqdm(items, desc=desc)


# --- backlash ------------------------------------------------------------------------------------

def _flat(tr, window, n_steps):
    # poses from the window-th command on (every model sees the same poses), flattened; the
    # directions come from the command log tr.q only, never from the hidden tr.state
    s = slice(window - 1, None)
    return {"q": tr.q[:, s].reshape(-1, 6),
            "directions": robocal.nn.commanded_directions(tr.q)[:, s].reshape(-1, 6),
            "measured": tr.measured[:, s].reshape(-1, 3),
            "windows": robocal.nn.sequence_windows(tr.q, window).reshape(-1, window, 6),
            "walk": np.repeat(np.arange(len(tr.q)), n_steps - window + 1),
            "state": tr.state[:, s].reshape(-1, 6)}


@dataclass
class BacklashStudy:
    A: dict          # training poses (flattened walks)
    B: dict          # held-out poses
    res_a: np.ndarray
    res_b: np.ndarray
    fitted: dict
    inputs_b: dict
    runs: dict
    rms_test: dict
    rms_train: dict
    n_per: int
    values: dict


def backlash_study(robot, true, backlash_mrad, n_traj_train, n_traj_test, n_steps, window, net_epochs,
                   lstm_epochs, batch_size, rng, data_seed, progress=True) -> BacklashStudy:
    """LM, then three models of what it leaves on random walks with backlash of ``backlash_mrad``."""
    backlash = np.r_[np.full(5, backlash_mrad), 0.0] * 1e-3
    walk = dict(box=WALK_BOX, step=0.05, p_move=0.5)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="q: .* duplicated poses")  # a walk may stand still
        train_tr = robocal.data.make_trajectories(robot, true, n_traj_train, n_steps, backlash, rng, **walk)
        test_tr = robocal.data.make_trajectories(robot, true, n_traj_test, n_steps, backlash, rng, **walk)
        A, B = _flat(train_tr, window, n_steps), _flat(test_tr, window, n_steps)
        lm = robocal.calibrate(robot, A["q"], A["measured"])
    res_a, res_b = A["measured"] - lm.predict(A["q"]), B["measured"] - lm.predict(B["q"])
    config = robocal.NetworkConfig(hidden=(64, 64), batch_size=batch_size, epochs=net_epochs)
    features = {"memoryless": lambda D: robocal.calibration.nn_features(robot, D["q"], "joints", POSITION_JOINTS),
                "direction features": lambda D: robocal.nn.direction_features(D["q"], D["directions"],
                                                                               POSITION_JOINTS),
                "LSTM": lambda D: D["windows"]}
    rms_test = {"before": rms(B["measured"] - robot.fk(B["q"])[:, :3, 3]), "LM": rms(res_b)}
    rms_train = {"before": rms(A["measured"] - robot.fk(A["q"])[:, :3, 3]), "LM": rms(res_a)}
    fitted, runs = {}, {}
    for name in _progress(MODELS, "backlash models", progress):
        xa, xb = features[name](A), features[name](B)
        t0 = time.perf_counter()
        if name == "LSTM":
            model = robocal.nn.fit_sequence(xa, res_a, rng=data_seed, joints=POSITION_JOINTS, epochs=lstm_epochs,
                                            batch_size=batch_size, groups=A["walk"], windows_val=xb, y_val=res_b)
            h = model.history
            runs[name] = {"curves": {k: h[k] for k in ("train_mse", "holdout_mse", "val_mse")},
                          "stop": model.stop_reason, "epochs": len(h["train_mse"]), "best": model.best_epoch}
        else:
            model = robocal.train_network(xa, res_a, config, rng=data_seed, x_val=xb, y_val=res_b)
            h = model.history
            runs[name] = {"curves": {"train_mse": h.train_mse_axis_mm2, "holdout_mse": h.holdout_mse_axis_mm2,
                                     "val_mse": h.val_mse_axis_mm2},
                          "stop": h.stop_reason, "epochs": h.epochs, "best": h.best_epoch}
        runs[name]["seconds"] = time.perf_counter() - t0
        fitted[name] = model
        rms_test[name] = rms(res_b - model.predict(xb))
        rms_train[name] = rms(res_a - model.predict(xa))
    inputs_b = {name: features[name](B) for name in MODELS}

    def explained(D):   # does the controller's direction describe the hidden state?
        return np.all(np.isclose(D["state"][:, :5], -D["directions"][:, :5] * backlash[:5] / 2), axis=1)

    ok_a, ok_b = explained(A), explained(B)
    err_dir = np.sum((res_b - fitted["direction features"].predict(inputs_b["direction features"])) ** 2, 1)
    v = {"bl_window": int(window), "bl_n_train": int(len(A["q"])), "bl_n_test": int(len(B["q"])),
         "bl_explained_train": float(ok_a.mean()), "bl_explained_test": float(ok_b.mean()),
         "bl_direction_rms_explained": float(np.sqrt(err_dir[ok_b].mean())),
         "bl_direction_rms_unexplained": float(np.sqrt(err_dir[~ok_b].mean())) if (~ok_b).any() else None}
    for name, key in KEYS.items():
        v[f"bl_rms_{key}"] = rms_test[name]
        v[f"bl_rms_train_{key}"] = rms_train[name]
    for name in MODELS:
        for k in ("seconds", "stop", "epochs", "best"):
            v[f"bl_{k}_{KEYS[name]}"] = runs[name][k]
    holds = rms_test["LSTM"] <= 0.5 * rms_test["memoryless"] and rms_test["LSTM"] < rms_test["LM"]
    v["verdict_ch8_lstm"] = paper.verdict_claim(holds, "LSTM held-out RMS at most half the memoryless "
                                                "network's and below LM's")
    return BacklashStudy(A, B, res_a, res_b, fitted, inputs_b, runs, rms_test, rms_train,
                         n_steps - window + 1, v)


def backlash_table(bl: BacklashStudy) -> tuple:
    header = [f"{bl.values['bl_n_test']} held-out poses ({bl.values['bl_n_train']} for training)",
              "training RMS (mm)", "held-out RMS (mm)", "stop (epochs run, epoch kept)"]
    label = {"before": "before calibration", "LM": "LM (geometry only)", "memoryless": "LM + memoryless network",
             "direction features": "LM + network with the commanded directions",
             "LSTM": "LM + LSTM over the last commands"}
    rows = []
    for name in KEYS:
        r = bl.runs.get(name)
        stop = f"{r['stop']} ({r['epochs']}, {r['best']})" if r else "—"
        rows.append([label[name], f"{bl.rms_train[name]:.3f}", f"{bl.rms_test[name]:.3f}", stop])
    return header, rows


def plot_backlash(bl: BacklashStudy, backlash_mrad: float):
    """Training and held-out RMS of every model, and the networks' training curves."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.4))
    names = list(bl.rms_test)
    pos = np.arange(len(names))
    ax[0].bar(pos - 0.2, [bl.rms_train[n] for n in names], 0.4, color="0.7", label="training")
    ax[0].bar(pos + 0.2, [bl.rms_test[n] for n in names], 0.4, color="C0", label="held-out")
    ax[0].set_xticks(pos, names, rotation=15)
    ax[0].set_ylabel("RMS (mm)")
    ax[0].set_title(f"backlash {backlash_mrad:g} mrad on joints 1-5")
    ax[0].legend(fontsize=11)
    for i, (name, r) in enumerate(bl.runs.items()):
        c = r["curves"]
        ax[1].semilogy(np.sqrt(3 * np.asarray(c["train_mse"])), color=f"C{i}", lw=1, label=f"{name}: training")
        ax[1].semilogy(np.sqrt(3 * np.asarray(c["holdout_mse"])), color=f"C{i}", ls="--", lw=1,
                       label=f"{name}: holdout (stop)")
        ax[1].semilogy(np.sqrt(3 * np.asarray(c["val_mse"])), color=f"C{i}", ls=":", lw=1.5,
                       label=f"{name}: held-out (recorded)")
        ax[1].axvline(r["best"], color=f"C{i}", lw=0.6, alpha=0.6)
    ax[1].axhline(bl.rms_test["LM"], color="k", lw=0.8, label="LM, held-out")
    ax[1].set(xlabel="epoch", ylabel="RMS (mm)", title="training curves (vertical: epoch kept)")
    ax[1].legend(fontsize=11, ncol=1, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    return fig


def trajectory_widget(bl: BacklashStudy, n_shown: int):
    """One held-out walk: the residual LM leaves and what each model predicts (all pictures drawn now)."""
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    from . import widgets as support_widgets

    def show(trajectory=0, axis=0):
        rows = slice(trajectory * bl.n_per, (trajectory + 1) * bl.n_per)
        fig, ax = plt.subplots(figsize=(8, 3.6))
        ax.plot(bl.res_b[rows, axis], "k.-", label="LM residual (truth)")
        for name, color in zip(MODELS, ("C0", "C1", "C2")):
            ax.plot(bl.fitted[name].predict(bl.inputs_b[name][rows])[:, axis], color=color, label=name)
        ax.set_xlabel("command")
        ax.set_ylabel(f"{'xyz'[axis]} error (mm)")
        fig.legend(fontsize=11, ncol=4, loc="lower center")
        fig.tight_layout(rect=(0, 0.1, 1, 1))
        return fig

    return support_widgets.figure_widget(show, trajectory=widgets.IntSlider(0, 0, n_shown - 1),
                                         axis=widgets.Dropdown(options=[("x", 0), ("y", 1), ("z", 2)], value=0))


# --- compliance ----------------------------------------------------------------------------------

@dataclass
class ComplianceStudy:
    train: object
    test: object
    hybrid: object
    rms_test: dict
    rms_train: dict
    values: dict


def compliance_study(robot, true, compliance, n_train, n_test, hybrid_epochs, rng, data_seed) -> ComplianceStudy:
    """LM and the hybrid on poses whose joints 2 and 3 yield under gravity."""
    c = np.array([0.0, compliance, compliance, 0.0, 0.0, 0.0])
    train = robocal.data.make_compliant_dataset(robot, true, n_train, c, rng)
    test = robocal.data.make_compliant_dataset(robot, true, n_test, c, rng)
    tau = robocal.data.gravity_torques(robot, test.q)
    t0 = time.perf_counter()
    lm = robocal.calibrate(robot, train.q, train.measured_position)
    lm_seconds = time.perf_counter() - t0
    t0 = time.perf_counter()
    hybrid = robocal.calibrate(robot, train.q, train.measured_position, method="hybrid", rng=data_seed,
                               epochs=hybrid_epochs, q_val=test.q, measured_val=test.measured_position)
    hybrid_seconds = time.perf_counter() - t0
    geometric = robocal.make_dataset(robot, true, test.q, rng=0, noise=0.0)  # same poses, no sag
    r_test = {"before": rms(test.error), "sag": rms(test.measured_position - geometric.measured_position),
              "lm": rms(lm.predict(test.q) - test.measured_position),
              "map": rms(hybrid.predict_map(test.q) - test.measured_position),
              "hybrid": rms(hybrid.predict(test.q) - test.measured_position)}
    r_train = {"before": rms(train.error), "lm": rms(lm.predict(train.q) - train.measured_position),
               "map": rms(hybrid.predict_map(train.q) - train.measured_position),
               "hybrid": rms(hybrid.predict(train.q) - train.measured_position)}
    info = hybrid.network.info
    v = {**{f"cp_rms_{k}": x for k, x in r_test.items()}, **{f"cp_rms_train_{k}": x for k, x in r_train.items()},
         "cp_stop": str(info["stop_reason"]), "cp_epochs_run": int(len(hybrid.history["train_mse"])),
         "cp_best_epoch": int(info["best_epoch"]), "cp_harmonics": int(hybrid.info["harmonics"]),
         "cp_compliance": float(compliance), "cp_tau_max": float(np.abs(tau[:, 1]).max()),
         "cp_n_train": int(n_train), "cp_n_test": int(n_test), "cp_seconds_lm": lm_seconds,
         "cp_seconds_hybrid": hybrid_seconds, "cp_lm_over_hybrid": r_test["lm"] / r_test["hybrid"],
         "verdict_ch8_compliance": paper.verdict_claim(
             r_test["hybrid"] <= 0.5 * r_test["lm"],
             "a non-parametric correction after LM at least halves LM's held-out RMS")}
    return ComplianceStudy(train, test, hybrid, r_test, r_train, v)


def compliance_table(cp: ComplianceStudy) -> tuple:
    label = {"before": "before calibration", "sag": "of which gravity sag alone", "lm": "LM (MDH table)",
             "map": f"LM + joint maps ({cp.values['cp_harmonics']} harmonics)",
             "hybrid": "hybrid (LM + joint maps + residual network)"}
    rows = [[label[k], f"{cp.rms_train[k]:.3f}" if k in cp.rms_train else "", f"{cp.rms_test[k]:.3f}"]
            for k in label]
    return [f"{cp.values['cp_n_test']} held-out poses", "training RMS (mm)", "held-out RMS (mm)"], rows


def plot_compliance(cp: ComplianceStudy):
    import matplotlib.pyplot as plt

    h, info = cp.hybrid.history, cp.hybrid.network.info
    fig, ax = plt.subplots(figsize=(8, 3.6))
    for key, label in (("train_mse", "training"), ("holdout_mse", "holdout (stop)"),
                       ("val_mse", "held-out (recorded)")):
        ax.semilogy(np.sqrt(h[key]), label=label)
    ax.axvline(info["best_epoch"], color="grey", ls=":", label="epoch kept")
    ax.axhline(cp.rms_test["lm"], color="k", lw=0.8, label="LM, held-out")
    ax.set(xlabel="epoch", ylabel="RMS of the hybrid (mm)", title="compliance: the hybrid's network")
    ax.legend(fontsize=11, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    return fig


# --- a GP's error bars ---------------------------------------------------------------------------

def gp_study(robot, cp: ComplianceStudy, sizes, n_members, ensemble_epochs, data_seed, progress=True) -> list:
    """GP and deep ensemble on the first ``n`` compliance training poses, per ``n`` in ``sizes``."""
    x_test = robocal.calibration.nn_features(robot, cp.test.q, "joints", POSITION_JOINTS)
    config = robocal.NetworkConfig(hidden=(64, 64), epochs=ensemble_epochs)
    rows = []
    for n in _progress(sizes, "training sizes", progress):
        sub = cp.train.subset(np.arange(n))
        x = robocal.calibration.nn_features(robot, sub.q, "joints", POSITION_JOINTS)
        mean, std = robocal.nn.fit_gp(x, sub.error).predict(x_test)
        cov = robocal.nn.coverage(cp.test.error, mean, std)
        ens = robocal.nn.train_batched(x, sub.error, config, rng=data_seed, n_members=n_members)
        e_mean, e_std = robocal.nn.ensemble_spread(ens, x_test)
        e_train, _ = robocal.nn.ensemble_spread(ens, x)
        e_cov = robocal.nn.coverage(cp.test.error, e_mean, e_std)
        rows.append({"n": int(n), "rms": rms(mean - cp.test.error), "sigma": float(np.sqrt(np.mean(std ** 2))),
                     "cov1": cov[1.0][0], "cov2": cov[2.0][0], "ens_rms": rms(e_mean - cp.test.error),
                     "ens_train_rms": rms(e_train - sub.error), "ens_cov1": e_cov[1.0][0],
                     "ens_cov2": e_cov[2.0][0],
                     "ens_converged": sum(h.stop_reason == "plateau" for h in ens.histories)})
    return rows


def gp_table(rows, n_members) -> tuple:
    header = ["training poses", "GP held-out RMS (mm)", "GP σ (mm)", "GP 1σ / 2σ coverage",
              "ensemble training RMS (mm)", "ensemble held-out RMS (mm)", "ensemble 1σ / 2σ", "members on plateau"]
    return header, [[r["n"], f"{r['rms']:.3f}", f"{r['sigma']:.3f}", f"{r['cov1']:.0%} / {r['cov2']:.0%}",
                     f"{r['ens_train_rms']:.3f}", f"{r['ens_rms']:.3f}", f"{r['ens_cov1']:.0%} / {r['ens_cov2']:.0%}",
                     f"{r['ens_converged']}/{n_members}"] for r in rows]


def gp_values(rows, n_members) -> dict:
    v = {f"gp_{k}": [r[k] for r in rows] for k in ("rms", "sigma", "cov1", "cov2", "ens_rms", "ens_train_rms",
                                                   "ens_cov1", "ens_cov2", "ens_converged")}
    first, last = rows[0], rows[-1]
    v.update(gp_sizes=[r["n"] for r in rows], gp_n_members=int(n_members),
             gp_ens_rms_over_gp_last=last["ens_rms"] / last["rms"], gp_ens_cov1_last=last["ens_cov1"],
             gp_ens_cov2_last=last["ens_cov2"], gp_cov1_first=first["cov1"], gp_cov2_first=first["cov2"],
             gp_cov1_last=last["cov1"], gp_cov2_last=last["cov2"], gp_n_first=first["n"], gp_n_last=last["n"],
             gp_ens_all_converged=bool(all(r["ens_converged"] == n_members for r in rows)))
    return v


def plot_gp(rows):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4.4))
    sizes = [r["n"] for r in rows]
    ax[0].plot(sizes, [r["rms"] for r in rows], "o-", label="GP RMS")
    ax[0].plot(sizes, [r["sigma"] * np.sqrt(3) for r in rows], "s--", label="GP predicted (√3 σ)")
    ax[0].plot(sizes, [r["ens_rms"] for r in rows], "^-", label="ensemble RMS")
    ax[0].set(xscale="log", xlabel="training poses", ylabel="mm")
    ax[0].legend(fontsize=11)
    for k, style, nominal in [("cov1", "o-", 0.683), ("cov2", "s-", 0.954)]:
        ax[1].plot(sizes, [r[k] for r in rows], style, color="C0", label=f"GP {k[-1]}σ")
        ax[1].plot(sizes, [r["ens_" + k] for r in rows], style, color="C1", label=f"ensemble {k[-1]}σ")
        ax[1].axhline(nominal, color="0.5", lw=0.8, ls=":")
    ax[1].set(xscale="log", ylim=(0, 1), xlabel="training poses", ylabel="coverage")
    h, lab = ax[1].get_legend_handles_labels()
    fig.legend(h, lab, fontsize=11, ncol=4, loc="lower center")
    for a in ax:
        a.minorticks_off()
        a.set_xticks(sizes, [str(n) for n in sizes])
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig
