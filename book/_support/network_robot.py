"""Chapter 4: the paper's network as the robot, in a small joint box and over the whole joint range.

:func:`setup` draws the chapter's two data sets (366 poses in a joint box and over
the whole range, split 315 / 51 as the paper does); :func:`paper_networks` trains
the paper's pose -> pose network on each with Adam and with L-BFGS;
:func:`claim` applies the chapter's reading of "an order of magnitude";
:func:`flip_bound` measures the wrist-flip bound on any function of the nominal
pose; :class:`Variants` trains the other inputs and targets and chooses between
them on held-out training poses; :func:`compensation` lands the robot on fresh
targets. Each returns the glue values the page and its test read, and a
``(header, rows)`` table for :func:`_support.show_table`. (Fig. 2 as a curve
over the box and the error size is :mod:`_support.fig2_curve`.)

Examples
--------
>>> import numpy as np
>>> q = np.array([[0.0, -1.5, 1.5, 1.0, 0.5, -2.0]])
>>> wrist_flip(q).round(4).tolist()
[[0.0, -1.5, 1.5, -2.1416, -0.5, 1.1416]]
>>> verdict_rows({"full": "does not hold (x)"})[1]
[['whole joint range', 'test RMS at least 10× below uncorrected', 'does not hold (x)']]
>>> round(paper_073_values()["nn_073_rms_pose"] ** 2, 12)
0.73
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from IPython.display import Markdown

import robocal
from robocal import paper

from .fig2_curve import CLAIM_FACTOR, joint_box
from .tables import paper_mse_readings

#: the two settings: a small joint box, the whole joint range
SETTINGS = ("box", "full")
#: the two trainings of the paper's network
TRAINERS = ("adam", "lbfgs")
TRAINER_NAMES = {"adam": "Adam (our settings, under-fitted)", "lbfgs": "L-BFGS"}
#: the chapter's reading of "smaller by an order of magnitude"
RULE = "test RMS at least 10× below uncorrected"
#: the other inputs and targets, as options of ``calibrate(method="nn")``
VARIANTS = {"paper": dict(inputs="pose", output="pose"),
            "residual": dict(inputs="pose", output="residual"),
            "matrix": dict(inputs="pose_matrix", output="residual"),
            "joints": dict(inputs="joints", output="residual"),
            "jacobian": dict(inputs="jacobian", output="residual")}
LABELS = {"paper": "pose -> P_m (the paper)", "residual": "pose -> P_m - P_i",
          "matrix": "pose as matrix -> P_m - P_i", "joints": "sin/cos joints -> P_m - P_i",
          "jacobian": "nominal Jacobian -> P_m - P_i", "hybrid": "hybrid: LM + network",
          "lm": "parametric LM (chapter 3)", "before": "no calibration"}
GIVEN = {"paper": "P_i", "residual": "P_i", "matrix": "P_i", "joints": "joints, P_i",
         "jacobian": "nominal kinematic model", "hybrid": "kinematic model, identified",
         "lm": "kinematic model, identified", "before": "—"}
#: the variants that see only what the paper's network sees (or the joints behind it)
NON_PARAMETRIC = ("paper", "residual", "matrix", "joints")


def rms(a, b) -> float:
    """RMS of the 3-D distance between two position sets (N, 3), mm."""
    return float(np.sqrt(np.mean(np.sum((np.asarray(a) - np.asarray(b)) ** 2, axis=-1))))


def _progress(items, desc: str, progress: bool):
    if not progress:
        return items
    from tqdm.auto import tqdm
    return tqdm(items, desc=desc)


# --- the two settings ----------------------------------------------------------------------------

@dataclass
class Setup:
    """The chapter's robots, poses and splits (``box`` and ``full``), with the uncorrected test RMS."""
    robot: object
    true: object
    center: np.ndarray
    box: np.ndarray
    data: dict
    splits: dict
    names: dict
    before: dict
    span: dict
    noise_rms: float
    values: dict = field(default_factory=dict)

    def table(self) -> tuple:
        """``(header, rows)``: per setting the poses, the span of the positions and the error before."""
        rows = [[self.names[w], len(tr), len(te), f"{self.span[w]:.0f}", f"{self.before[w]:.3f}"]
                for w, (tr, te) in self.splits.items()]
        return ["setting", "training poses", "test poses", "largest position span (mm)",
                "|P_m − P_i| on the test poses, RMS (mm)"], rows


def setup(robot, errors, n_poses: int, n_train: int, box_center_deg, box_fraction: float,
          data_seed: int) -> Setup:
    """The true robot (``robot`` with ``errors``), 366 poses in the joint box of ±``box_fraction``
    of each range around ``box_center_deg`` and 366 over the whole range, each split into
    ``n_train`` training and ``n_poses - n_train`` test poses."""
    if not 0 < box_fraction < 1:
        raise ValueError(f"box_fraction: expected a fraction of each joint's range in (0, 1), got {box_fraction!r}")
    if not 0 < n_train < n_poses:
        raise ValueError(f"n_train: expected 0 < n_train < n_poses = {n_poses}, got {n_train!r}")
    true = robot.with_errors(errors)
    n_test = n_poses - n_train
    center = robocal.deg2rad(box_center_deg)
    box = joint_box(robot, center, box_fraction)
    data = {"box": robocal.make_dataset(robot, true, n_poses, rng=data_seed + 2, box=box),
            "full": robocal.make_dataset(robot, true, n_poses, rng=data_seed)}
    splits = {"box": robocal.calibration.paper_split(data["box"], n_train, n_test, rng=data_seed + 3),
              "full": robocal.calibration.paper_split(data["full"], n_train, n_test, rng=data_seed + 1)}
    names = {"box": f"small volume (joint box of ±{100 * box_fraction:.0f} % of the range)",
             "full": "whole joint range"}
    noise_rms = float(np.sqrt(3) * robocal.data.TRACKER_NOISE_MM)   # 3-D RMS of the tracker noise, mm
    before, span = {}, {}
    values = {"nn_noise_rms": noise_rms, "nn_box_fraction": 100 * box_fraction}
    for w, (tr, te) in splits.items():
        before[w] = rms(te.ideal_position, te.measured_position)
        span[w] = float(np.ptp(tr.ideal_position, axis=0).max())
        values.update({f"nn_before_rms_{w}": before[w], f"nn_before_mse_axis_{w}": before[w] ** 2 / 3,
                       f"nn_span_{w}": span[w], f"nn_mm_fraction_{w}": 1 / span[w]})
    return Setup(robot, true, center, box, data, splits, names, before, span, noise_rms, values)


# --- the paper's network, trained twice ----------------------------------------------------------

def paper_network(tr, te, config, seed: int) -> dict:
    """The paper's pose -> pose network on the split ``tr``/``te``: its errors (mm), curve and history.

    The curve is the RMS of the position part after every epoch on the fitted rows, the held-out
    training rows (which decide the stop) and the test poses (recorded only).
    """
    x, y = robocal.pose_to_xyzrpy(tr.ideal), robocal.pose_to_xyzrpy(tr.measured)
    x_test = robocal.pose_to_xyzrpy(te.ideal)
    fit, held = robocal.nn.mlp.training_draws(len(x), config, seed)[1:]

    def monitor(net):
        p = net.predict(x)[:, :3]
        return (rms(p[fit], tr.measured_position[fit]), rms(p[held], tr.measured_position[held]),
                rms(net.predict(x_test)[:, :3], te.measured_position))

    t0 = time.perf_counter()
    net, curve = robocal.nn.mlp.fit_network(x, y, config, rng=seed, monitor=monitor)
    seconds = time.perf_counter() - t0
    h = net.history
    # the rows drawn here must be the network's own held-out rows: same count, same per-axis MSE
    held_mse = robocal.nn.mse_axis_mm2(net.predict(x[held]), y[held])
    if len(held) != h.n_holdout or not np.isclose(held_mse, h.holdout_mse_axis_mm2[h.best_epoch], rtol=1e-6):
        raise RuntimeError("robocal.nn.mlp.training_draws no longer gives the rows fit_network holds out")
    pred_test = net.predict(x_test)[:, :3]
    return {"net": net, "curve": np.array(curve), "seconds": seconds, "stop": h.stop_reason,
            "epochs": h.epochs, "best_epoch": h.best_epoch, "pred_test": pred_test,
            "late_gain": late_gain(h.holdout_mse_axis_mm2, config.patience),
            "train": rms(net.predict(x[fit])[:, :3], tr.measured_position[fit]),
            "val": rms(net.predict(x[held])[:, :3], tr.measured_position[held]),
            "test": rms(pred_test, te.measured_position)}


def late_gain(holdout_mse, window: int) -> float:
    """Relative fall of the best held-out MSE over the last ``window`` epochs of a training.

    Below the stopping rule's ``min_delta`` on a plateau stop; at the epoch cap it is the rate at
    which the training was still improving (0.01: 1 % in the last ``window`` epochs).

    >>> round(late_gain([4.0, 2.0, 1.0, 0.9], 2), 3)
    0.55
    >>> late_gain([1.0, 1.0, 1.0], 5)
    0.0
    """
    h = np.asarray(holdout_mse, dtype=float)
    if len(h) <= window:
        return 0.0
    before, after = np.min(h[:-window]), np.min(h)
    return float(1.0 - after / before)


def stops_md(runs: dict, configs: dict) -> str:
    """One sentence on how the trainings of ``runs`` ended: on the rule, or at the cap still improving."""
    capped = [(w, t) for (w, t), r in runs.items() if r["stop"] != "plateau"]
    if not capped:
        return ("Every training stopped on the rule: its held-out error went `patience` epochs (the table's "
                "column) without a new best, while the error on the fitted rows may still fall.")
    parts = [f"{TRAINER_NAMES[t]} in the {'small volume' if w == 'box' else 'whole range'} reached its cap of "
             f"{configs[t].epochs} epochs with the best held-out error still falling by "
             f"{100 * runs[w, t]['late_gain']:.2g} % over its last {configs[t].patience}"
             for w, t in capped]
    return (f"{len(runs) - len(capped)} of the {len(runs)} trainings stopped on the rule; "
            + "; ".join(parts) + ", so that training is cut by its cap, not converged.")


@dataclass
class PaperNetworks:
    """The paper's network per ``(setting, trainer)``, with the chapter's glue values."""
    setup: Setup
    configs: dict
    runs: dict
    values: dict

    def table(self) -> tuple:
        """``(header, rows)``: before, then each training's RMS on its three sets of poses."""
        s, rows = self.setup, []
        for w in SETTINGS:
            b = s.before[w]
            rows.append([f"**{s.names[w]}**, before (P_m − P_i)", "", "", f"{b:.3f}", f"{b ** 2 / 3:.3f}",
                         "", "", "", ""])
            for t in TRAINERS:
                r = self.runs[w, t]
                rows.append([f"... the paper's network, {TRAINER_NAMES[t]}", f"{r['train']:.3f}",
                             f"{r['val']:.3f}", f"{r['test']:.3f}", f"{r['test'] ** 2 / 3:.3f}",
                             f"{b / r['test']:.2f}", r["stop"], self.configs[t].patience,
                             f"{r['epochs']} ({r['best_epoch']})"])
        return ["RMS of the position error (mm)", "training poses", "held-out training poses", "test poses",
                "test per-axis MSE (mm²)", "before / after (test)", "stop", "patience", "epochs (best)"], rows

    def plot_curves(self):
        """RMS after every epoch on the fitted, held-out and test poses, both trainings, per setting."""
        import matplotlib.pyplot as plt

        s = self.setup
        fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
        for ax, w in zip(axes, SETTINGS):
            for t, color in (("adam", "C0"), ("lbfgs", "C1")):
                r = self.runs[w, t]
                epochs = np.arange(1, len(r["curve"]) + 1)
                ax.loglog(epochs, r["curve"][:, 0], color=color, lw=1, label=f"{t}: fitted training poses")
                ax.loglog(epochs, r["curve"][:, 1], color=color, lw=1, ls=":",
                          label=f"{t}: held-out training poses")
                ax.loglog(epochs, r["curve"][:, 2], color=color, lw=1.5, ls="--", label=f"{t}: test poses")
                ax.plot(r["best_epoch"] + 1, r["curve"][r["best_epoch"], 1], "o", color=color)
            ax.axhline(s.before[w], color="k", lw=1, label="no calibration (test)")
            ax.axhline(s.noise_rms, color="grey", ls="-.", label="tracker noise")
            ax.set_title(s.names[w], fontsize=11)
            ax.set_xlabel("epoch")
        axes[0].set_ylabel("RMS position error (mm)")
        axes[0].legend(fontsize=11, loc="lower left", ncol=2)
        fig.tight_layout()
        return fig

    def plot_fig2(self):
        """The paper's Fig. 2: x, y, z of P_m - P_i and of P_m minus each training's prediction."""
        import matplotlib.pyplot as plt

        s = self.setup
        fig, axes = plt.subplots(2, 3, figsize=(11, 5.5))
        for row, w in enumerate(SETTINGS):
            te = s.splits[w][1]
            diffs = {"before: $P_m - P_i$": te.measured_position - te.ideal_position,
                     "after, Adam": te.measured_position - self.runs[w, "adam"]["pred_test"],
                     "after, L-BFGS": te.measured_position - self.runs[w, "lbfgs"]["pred_test"]}
            lim = np.percentile(np.abs(np.concatenate(list(diffs.values()))), 99)
            bins = np.linspace(-lim, lim, 41)
            for k, ax in enumerate(axes[row]):
                for label, d in diffs.items():
                    ax.hist(np.clip(d[:, k], -lim, lim), bins=bins, alpha=0.5, label=label)
                ax.set_xlabel(f"{'xyz'[k]} difference (mm)")
            axes[row, 0].set_ylabel(f"test poses\n{s.names[w]}", fontsize=11)
        axes[0, 0].legend(fontsize=11, loc="upper left")
        fig.suptitle("Fig. 2 (ours): the paper's network on the 51 test poses")
        fig.tight_layout()
        return fig


def paper_networks(s: Setup, configs: dict, seed: int, progress: bool = True) -> PaperNetworks:
    """The paper's network trained with each of ``configs`` (``{"adam": ..., "lbfgs": ...}``) in
    both settings, from the seed ``seed``."""
    missing = set(TRAINERS) - set(configs)
    if missing:
        raise ValueError(f"configs: expected a network configuration for each of {TRAINERS}, "
                         f"missing {sorted(missing)}")
    runs = {}
    for w, t in _progress([(w, t) for w in SETTINGS for t in TRAINERS], "paper networks", progress):
        runs[w, t] = paper_network(*s.splits[w], configs[t], seed=seed)
    values = {"nn_holdout_pct": 100 * configs["adam"].holdout,
              "nn_adam_patience": configs["adam"].patience, "nn_lbfgs_patience": configs["lbfgs"].patience,
              "nn_adam_cap": configs["adam"].epochs, "nn_lbfgs_cap": configs["lbfgs"].epochs}
    for (w, t), r in runs.items():
        key = f"nn_fig2_{w}_{t}"
        values.update({f"{key}_{k}": r[k] for k in ("train", "val", "test", "seconds")})
        values.update({f"{key}_mse_axis": r["test"] ** 2 / 3, f"{key}_ratio": s.before[w] / r["test"],
                       f"{key}_stop": r["stop"], f"{key}_epochs": r["epochs"], f"{key}_late_gain": r["late_gain"],
                       f"{key}_best_epoch": r["best_epoch"]})
    below = []   # fraction of the epochs both ran at which L-BFGS is below Adam on the test poses
    for w in SETTINGS:
        a, b = runs[w, "adam"]["curve"], runs[w, "lbfgs"]["curve"]
        n = min(len(a), len(b))
        below.append(float(np.mean(b[:n, 2] < a[:n, 2])))
    values["nn_lbfgs_below_adam"] = min(below)
    values["nn_stops_text"] = stops_md(runs, configs)
    values["nn_stops_md"] = Markdown(values["nn_stops_text"])
    return PaperNetworks(s, configs, runs, values)


# --- the claim -----------------------------------------------------------------------------------

def verdict_rows(verdicts: dict) -> tuple:
    """``(header, rows)`` of the claim's verdict per setting."""
    where = {"box": "small volume", "full": "whole joint range"}
    return ["setting", "rule", "verdict"], [[where[w], RULE, v] for w, v in verdicts.items()]


def claim(nets: PaperNetworks) -> dict:
    """The rule (:data:`RULE`) applied to the better training in each setting: verdicts, glue values."""
    values, verdicts = {}, {}
    for w in SETTINGS:
        best_t = min(TRAINERS, key=lambda t: nets.runs[w, t]["test"])
        ratio = nets.setup.before[w] / nets.runs[w, best_t]["test"]
        verdicts[w] = paper.verdict_claim(ratio >= CLAIM_FACTOR, f"{RULE}: ×{ratio:.2g}, {best_t}")
        values.update({f"nn_fig2_best_ratio_{w}": ratio, f"nn_fig2_best_trainer_{w}": best_t,
                       f"verdict_fig2_{w}_mse": paper.verdict_claim(
                           ratio ** 2 >= CLAIM_FACTOR, f"test MSE at least 10× below uncorrected: ×{ratio ** 2:.3g}")})
    values.update({f"verdict_fig2_{w}": verdicts[w] for w in SETTINGS})
    return {"verdicts": verdicts, "values": values, "table": verdict_rows(verdicts)}


def paper_073_values() -> dict:
    """The paper's 0.73 as an RMS position error (mm), read as per-axis and as per-pose mm²."""
    r = paper_mse_readings()
    return {"nn_073_rms_axis": r["per-axis mm^2"]["rms"], "nn_073_rms_pose": r["per-pose mm^2"]["rms"]}


# --- the bound on any function of P_i ------------------------------------------------------------

def wrist_flip(q):
    """The other wrist configuration of the same flange pose, ``(q4 ± π, −q5, q6 ± π)`` (rad)."""
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 6:
        raise ValueError(f"q: expected joint vectors of shape (N, 6), got shape {q.shape}")
    f = q.copy()
    f[:, 3] = np.where(q[:, 3] > 0, q[:, 3] - np.pi, q[:, 3] + np.pi)
    f[:, 4] = -q[:, 4]
    f[:, 5] = np.where(q[:, 5] > 0, q[:, 5] - np.pi, q[:, 5] + np.pi)
    return f


def flip_bound(s: Setup) -> dict:
    """The wrist-flip bound: the RMS below which no function of P_i predicts P_m over the whole range."""
    robot, true = s.robot, s.true
    q_all = s.data["full"].q
    q_flip = wrist_flip(q_all)
    robocal.kinematics.check_limits(robot, q_flip, "q_flip")   # the twins stay inside the limits
    same_pose = float(np.abs(robot.fk(q_flip) - robot.fk(q_all)).max())
    err_a = true.fk(q_all)[:, :3, 3] - robot.fk(q_all)[:, :3, 3]
    err_b = true.fk(q_flip)[:, :3, 3] - robot.fk(q_flip)[:, :3, 3]
    diff = rms(err_a, err_b)
    bound = float(np.sqrt(diff ** 2 / 4 + s.noise_rms ** 2))   # + the tracker noise
    flipped = wrist_flip(s.data["box"].q)
    inside = float(np.mean(np.all((flipped >= s.box[:, 0]) & (flipped <= s.box[:, 1]), axis=1)))
    ratio = s.before["full"] / bound
    values = {"nn_flip_same_pose": same_pose, "nn_flip_error_difference": diff, "nn_flip_bound": bound,
              "nn_flip_box_inside": inside, "nn_flip_ratio_bound": ratio}
    rows = [["largest difference of the two nominal poses (mm, and rotation entries)", f"{same_pose:.1e}"],
            ["RMS difference of the real errors between the two configurations (mm)", f"{diff:.3f}"],
            ["3-D RMS of the tracker noise σ (mm)", f"{s.noise_rms:.3f}"],
            ["lower bound on the RMS of any function of P_i, whole range (mm)", f"{bound:.3f}"],
            ["uncorrected test RMS, whole range (mm)", f"{s.before['full']:.3f}"],
            ["the most any function of P_i can gain there (uncorrected / bound)", f"{ratio:.2g}"],
            ["small-volume poses whose flipped twin lies in the box (fraction)", f"{inside:.2f}"]]
    return {"bound": bound, "ratio": ratio, "values": values, "table": (["quantity", "value"], rows)}


def angle_wrap(s: Setup, within_deg: float = 20.0) -> dict:
    """Fraction of the poses whose roll or yaw lies within ``within_deg`` of ±180° (per setting)."""
    def fraction(d):
        rpy = robocal.pose_to_xyzrpy(d.ideal)[:, 3:]
        return float((np.abs(np.abs(rpy[:, [0, 2]]) - np.pi) < np.deg2rad(within_deg)).any(axis=1).mean())

    return {"nn_wrap_fraction": fraction(s.data["full"]), "nn_wrap_fraction_box": fraction(s.data["box"])}


# --- other inputs and targets --------------------------------------------------------------------

class Variants:
    """The variants of :data:`VARIANTS` and the hybrid method, trained per setting with
    ``calibrate``, beside LM and no calibration; the best non-parametric one chosen on the
    held-out training poses."""

    def __init__(self, s: Setup, seed: int, epochs=None):
        self.setup, self.seed = s, int(seed)
        self.capped = {} if epochs is None else {"epochs": int(epochs)}
        self.results, self.rows, self.chosen = {}, {}, {}

    def run(self, w: str, progress: bool = True) -> None:
        """Train every variant (and the hybrid method) of the setting ``w`` on its training poses."""
        if w not in SETTINGS:
            raise ValueError(f"w: expected one of {SETTINGS}, got {w!r}")
        robot, (tr, te) = self.setup.robot, self.setup.splits[w]
        for v in _progress([*VARIANTS, "hybrid"], f"variants, {w}", progress):
            t0 = time.perf_counter()
            if v == "hybrid":
                res = robocal.calibrate(robot, tr.q, tr.measured_position, method="hybrid", rng=self.seed,
                                        **self.capped)
                info = res.info["nn"]
            else:
                res = robocal.calibrate(robot, tr.q, tr.measured_position, method="nn", rng=self.seed,
                                        **VARIANTS[v], **self.capped)
                info = res.info
            best = info["best_epoch"]
            self.results[w, v] = res
            self.rows[w, v] = {"train": float(np.sqrt(res.history["train_mse"][best])),
                               "val": float(np.sqrt(res.history["holdout_mse"][best])),
                               "test": rms(res.predict(te.q), te.measured_position),
                               "stop": info["stop_reason"], "seconds": time.perf_counter() - t0}

    def finish(self) -> dict:
        """LM and no calibration beside the variants, the choice on held-out poses; the glue values."""
        s = self.setup
        missing = [w for w in SETTINGS if (w, "paper") not in self.rows]
        if missing:
            raise ValueError(f"run the variants of {missing} first (Variants.run)")
        for w, (tr, te) in s.splits.items():
            lm = robocal.calibrate(s.robot, tr.q, tr.measured_position)
            self.results[w, "lm"] = lm
            self.rows[w, "lm"] = {"train": rms(lm.predict(tr.q), tr.measured_position), "val": np.nan,
                                  "test": rms(lm.predict(te.q), te.measured_position), "stop": "-"}
            self.rows[w, "before"] = {"train": rms(tr.ideal_position, tr.measured_position), "val": np.nan,
                                      "test": s.before[w], "stop": "-"}
        values = {}
        for (w, v), r in self.rows.items():
            values.update({f"nn_var_{w}_{v}_{k}": float(r[k]) for k in ("train", "val", "test")})
            values[f"nn_var_{w}_{v}_stop"] = r["stop"]
        self.chosen = {w: min(NON_PARAMETRIC, key=lambda v: self.rows[w, v]["val"]) for w in SETTINGS}
        for w, v in self.chosen.items():
            r = self.rows[w, v]
            values.update({f"nn_best_{w}": LABELS[v], f"nn_best_{w}_key": v, f"nn_best_{w}_train": r["train"],
                           f"nn_best_{w}_test": r["test"], f"nn_best_{w}_ratio": s.before[w] / r["test"],
                           f"nn_best_{w}_mse_axis": r["test"] ** 2 / 3})
        for w in SETTINGS:   # the claim's rule for the same network, input P_i, with the residual output
            ratio = s.before[w] / self.rows[w, "residual"]["test"]
            values[f"nn_residual_ratio_{w}"] = ratio
            values[f"verdict_fig2_{w}_residual"] = paper.verdict_claim(ratio >= CLAIM_FACTOR, f"{RULE}: ×{ratio:.2g}")
        values["nn_variant_stops"] = sorted({r["stop"] for (w, v), r in self.rows.items() if v in VARIANTS})
        return values

    def table(self) -> tuple:
        """``(header, rows)``: per variant what it is given and its RMS per set of poses, both settings."""
        def cells(w, v):
            r = self.rows[w, v]
            mark = " (chosen)" if self.chosen.get(w) == v else ""
            val = "" if np.isnan(r["val"]) else f"{r['val']:.3f}"
            stop = "" if r["stop"] == "-" else r["stop"]
            return [f"{r['train']:.3f}", val, f"**{r['test']:.3f}**{mark}", stop]

        order = [("before", None), (None, "*non-parametric*"), *((v, None) for v in NON_PARAMETRIC),
                 (None, "*model-informed*"), ("jacobian", None), ("hybrid", None), ("lm", None)]
        rows = [[head, "", *[""] * 8] if v is None else [LABELS[v], GIVEN[v], *cells("box", v), *cells("full", v)]
                for v, head in order]
        return ["RMS of the position error (mm)", "given", "small volume: train", "held-out", "**test**", "stop",
                "whole range: train", "held-out", "**test**", "stop"], rows

    def paper_073_table(self) -> tuple:
        """``(header, rows)``: the paper's 0.73 under each reading of its unit beside our best networks."""
        s, rows = self.setup, []
        for reading, r in paper_mse_readings().items():
            rows.append([f"paper, best GA-tuned network, {paper.NETWORK_SEARCH_BEST_MSE} read as {reading}", f"{r['rms']:.2f}",
                         f"{r['axis']:.3g}"])
        for w, v in self.chosen.items():
            t = self.rows[w, v]["test"]
            rows.append([f"ours, {s.names[w]}: {LABELS[v]} (test)", f"{t:.3f}", f"{t ** 2 / 3:.3g}"])
        return ["network", "RMS position error (mm)", "per-axis MSE (mm²)"], rows

    def plot_chosen(self):
        """The training curves of the chosen non-parametric network of each setting."""
        import matplotlib.pyplot as plt

        s = self.setup
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.2), sharey=True)
        for ax, w in zip(axes, SETTINGS):
            v = self.chosen[w]
            res = self.results[w, v]
            h = res.history
            epochs = np.arange(1, len(h["train_mse"]) + 1)
            ax.loglog(epochs, np.sqrt(h["train_mse"]), label="fitted training poses")
            ax.loglog(epochs, np.sqrt(h["holdout_mse"]), label="held-out training poses")
            b = res.info["best_epoch"]
            ax.plot(b + 1, np.sqrt(h["holdout_mse"][b]), "ko", ms=4, label="weights kept")
            ax.axhline(self.rows[w, v]["test"], color="C2", ls="--", label="test RMS of the kept weights")
            ax.axhline(s.noise_rms, color="grey", ls=":", label="tracker noise")
            ax.set_title(f"{s.names[w]}: {LABELS[v]}", fontsize=11)
            ax.set_xlabel("epoch (L-BFGS step)")
        axes[0].set_ylabel("RMS position error (mm)")
        axes[1].legend(fontsize=11)
        fig.tight_layout()
        return fig

    def show(self, variant: str = "joints", workspace: str = "full"):
        """A variant's test differences beside the uncalibrated ones (the chapter's figure widget)."""
        import matplotlib.pyplot as plt

        s = self.setup
        te = s.splits[workspace][1]
        res = self.results[workspace, variant]
        after = te.measured_position - res.predict(te.q)
        fig, axes = plt.subplots(1, 3, figsize=(11, 3), sharey=True)
        lim = np.abs(np.concatenate([te.error, after])).max()
        for k, ax in enumerate(axes):
            ax.hist(te.error[:, k], bins=np.linspace(-lim, lim, 31), alpha=0.6, label="before")
            ax.hist(after[:, k], bins=np.linspace(-lim, lim, 31), alpha=0.6, label="after")
            ax.set_xlabel(f"{'xyz'[k]} difference (mm)")
        axes[0].legend()
        fig.suptitle(f"{LABELS[variant]}, {s.names[workspace]}: test RMS "
                     f"{rms(res.predict(te.q), te.measured_position):.3f} mm", fontsize=11)
        fig.tight_layout()
        return fig


# --- compensation --------------------------------------------------------------------------------

def compensation(s: Setup, variants: Variants, n_targets: int, seed: int) -> dict:
    """Fresh targets over the whole range, commanded naively and compensated with LM and with the
    chosen network of the whole range: landing errors on the true robot, glue values and table."""
    robot = s.robot
    q_nominal = robocal.sample_joints(robot, n_targets, rng=seed)
    targets = robot.fk(q_nominal)[:, :3, 3]
    best = variants.chosen["full"]
    t0 = time.perf_counter()
    commands = {"naive": q_nominal,
                "LM": robocal.compensate(variants.results["full", "lm"], robot, q_nominal),
                "nn": variants.results["full", best].compensate(q_nominal)}
    seconds = time.perf_counter() - t0
    what = {"naive": ("naive (nominal inverse kinematics)", None),
            "LM": ("compensated with the LM calibration", variants.rows["full", "lm"]["test"]),
            "nn": (f"compensated with the network ({LABELS[best]})", variants.rows["full", best]["test"])}
    values, rows = {"nn_comp_seconds": seconds}, []
    for name, q_cmd in commands.items():
        d = np.linalg.norm(s.true.fk(q_cmd)[:, :3, 3] - targets, axis=1)
        values[f"nn_comp_{name}_rms"] = float(np.sqrt(np.mean(d ** 2)))
        values[f"nn_comp_{name}_max"] = float(d.max())
        label, test = what[name]
        rows.append([label, f"{np.sqrt(np.mean(d ** 2)):.3f}", f"{d.max():.3f}",
                     "—" if test is None else f"{test:.3f}"])
    header = ["commands", "RMS landing error (mm)", "max (mm)", "the calibration's test RMS, whole range (mm)"]
    return {"values": values, "table": (header, rows)}
