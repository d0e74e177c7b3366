"""Chapter 4's Fig. 2 as a measured curve: before / after of the paper's network against box and error size.

For every joint-box half-width (a fraction of each joint's range; 1 is the whole
range), every error scale (a multiple of one error table; 0 is a robot without
errors, whose "after" is the network's floor in rebuilding the identity map) and
every seed, :func:`curve` draws the paper's 366 poses, splits them 315 / 51 as the
paper does, trains the paper's pose -> pose network (``calibrate(method="nn")``,
L-BFGS, stopped on its own holdout) and scores the 51 test poses.

Examples
--------
>>> import numpy as np, robocal
>>> r = robocal.kr6r900()
>>> joint_box(r, np.zeros(6), 1.0) is None
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import robocal
from robocal import paper

#: the claim's factor, in the quantity Fig. 2 plots (the RMS of the position error)
CLAIM_FACTOR = 10.0


def joint_box(robot, center, fraction: float):
    """Joint box of ±``fraction`` of each joint's range around ``center``; ``None`` for the whole range."""
    if fraction >= 1.0:
        return None
    lim = robot.limits
    half = fraction * (lim[:, 1] - lim[:, 0])
    return np.clip(np.stack([center - half, center + half], axis=1), lim[:, :1], lim[:, 1:])


def rms(a, b) -> float:
    return robocal.position_errors(np.asarray(a), np.asarray(b))["rms"]


def table1_scale(robot, errors, seed: int, n: int = 1000) -> float:
    """Error scale whose per-axis MSE over the whole range matches Table 1's before row (1000 poses).

    The flange error is linear in a small error table, so the MSE is quadratic in its scale.
    """
    d = robocal.make_dataset(robot, robot.with_errors(errors), n, rng=seed, noise=0.0)
    mse_axis = robocal.position_errors(d.ideal_position, d.measured_position)["mse_axis"]
    return float(np.sqrt(paper.TABLE1_BEFORE[1000] / mse_axis))


@dataclass
class Fig2Curve:
    widths: list
    scales: list
    seeds: list
    before: np.ndarray     # (width, scale, seed) test RMS of P_m - P_i, mm
    after: np.ndarray      # (width, scale, seed) test RMS after the network, mm
    train: np.ndarray      # (width, scale, seed) RMS on the fitted training rows, mm
    stops: np.ndarray      # (width, scale, seed) stop reasons

    @property
    def ratio(self) -> np.ndarray:
        """Before / after in RMS (the claim's reading)."""
        return self.before / self.after

    @property
    def floor(self) -> np.ndarray:
        """(width, seed): the network's test RMS on a robot without errors (tracker noise only)."""
        if 0.0 not in self.scales:
            raise ValueError("scales: the floor needs a scale of 0 (no errors)")
        return self.after[:, self.scales.index(0.0)]


def curve(robot, errors, center, widths, scales, seeds, data_seed: int, n_poses: int = paper.N_POSES_MEASURED,
          n_train: int = paper.SPLIT[0], epochs: int | None = None, progress: bool = True) -> Fig2Curve:
    """Train and score the paper's network for every (width, scale, seed)."""
    widths, scales, seeds = [float(w) for w in widths], [float(c) for c in scales], list(seeds)
    shape = (len(widths), len(scales), len(seeds))
    before, after, train = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    stops = np.empty(shape, dtype=object)
    jobs = [(i, j, k) for i in range(shape[0]) for j in range(shape[1]) for k in range(shape[2])]
    if progress:
        from tqdm.auto import tqdm
        jobs = tqdm(jobs, desc="Fig. 2 curve networks")
    extra = {} if epochs is None else {"epochs": int(epochs)}
    for i, j, k in jobs:
        rng = [data_seed, i, k]
        true = robot.with_errors(scales[j] * np.asarray(errors))
        data = robocal.make_dataset(robot, true, n_poses, rng=rng, box=joint_box(robot, center, widths[i]))
        tr, te = robocal.calibration.paper_split(data, n_train, n_poses - n_train, rng=[data_seed, i, k, 1])
        res = robocal.calibrate(robot, tr.q, tr.measured_position, method="nn", inputs="pose", output="pose",
                                rng=seeds[k], **extra)
        before[i, j, k] = rms(te.ideal_position, te.measured_position)
        after[i, j, k] = rms(res.predict(te.q), te.measured_position)
        train[i, j, k] = rms(res.predict(tr.q), tr.measured_position)
        stops[i, j, k] = res.info["stop_reason"]
    return Fig2Curve(widths, scales, seeds, before, after, train, stops)


def _width_label(w):
    return "whole" if w >= 1 else f"±{100 * w:g} %"


def plot_curve(c: Fig2Curve, flip_ratio_bound: float | None = None):
    """Before / after (RMS, left; MSE on the right axis) against the box, one line per error scale.

    Dashed: each scale's uncorrected error over the no-error floor, the ratio a network at its
    floor would reach; the cross: the whole-range bound on any function of P_i (the wrist flip).
    """
    import matplotlib.pyplot as plt

    x = np.array([min(w, 1.0) for w in c.widths])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
    ax = axes[0]
    has_floor = 0.0 in c.scales
    for j, s in enumerate(c.scales):
        if s == 0.0:
            continue
        r = c.ratio[:, j]
        med = np.median(r, axis=1)
        line, = ax.plot(x, med, "o-", label=f"errors ×{s:.3g}: network (median of {len(c.seeds)} seeds)")
        ax.fill_between(x, r.min(axis=1), r.max(axis=1), color=line.get_color(), alpha=0.2)
        if has_floor:
            bound = np.median(c.before[:, j], axis=1) / np.median(c.floor, axis=1)
            ax.plot(x, bound, "--", color=line.get_color(), lw=1, label=f"errors ×{s:.3g}: uncorrected / floor")
    ax.axhline(CLAIM_FACTOR, color="k", ls=":", label="the claim: 10× in RMS")
    if flip_ratio_bound is not None:
        ax.plot([1.0], [flip_ratio_bound], "kx", ms=10, mew=2, label="whole range: bound for any f(P_i)")
    ax.set(xscale="log", yscale="log", xlabel="joint-box half-width (fraction of each range)",
           ylabel="before / after, test RMS", xticks=x, xticklabels=[_width_label(w) for w in c.widths])
    sec = ax.secondary_yaxis("right", functions=(lambda v: np.square(v), lambda v: np.sqrt(np.abs(v))))
    sec.set_ylabel("before / after, test MSE")
    ax.grid(alpha=0.3, which="both")
    if has_floor:
        f = c.floor
        axes[1].plot(x, np.median(f, axis=1), "o-", color="k", label="test RMS, robot without errors")
        axes[1].fill_between(x, f.min(axis=1), f.max(axis=1), color="k", alpha=0.15)
        axes[1].plot(x, np.median(c.before[:, c.scales.index(0.0)], axis=1), ":", color="grey",
                     label="tracker noise alone (its before)")
        axes[1].set(xscale="log", yscale="log", xlabel="joint-box half-width", ylabel="mm", xticks=x,
                    xticklabels=[_width_label(w) for w in c.widths], title="the network's floor")
        axes[1].grid(alpha=0.3, which="both")
    handles, labels = [], []
    for a in axes:
        h, lab = a.get_legend_handles_labels()
        handles += h
        labels += lab
    fig.legend(handles, labels, fontsize=11, loc="lower center", ncol=2)
    fig.tight_layout(rect=(0, 0.3, 1, 1))
    return fig


def curve_table(c: Fig2Curve) -> tuple:
    """``(header, rows)``: median (range) of before / after in RMS and MSE, per width and scale."""
    header = ["box half-width", "errors ×", "uncorrected RMS (mm)", "after, test RMS (mm)", "after, training RMS (mm)",
              "before / after, RMS (seeds: range)", "before / after, MSE"]
    rows = []
    for i, w in enumerate(c.widths):
        for j, s in enumerate(c.scales):
            r = c.ratio[i, j]
            rows.append([_width_label(w), f"{s:.3g}", f"{np.median(c.before[i, j]):.3g}",
                         f"{np.median(c.after[i, j]):.3g}", f"{np.median(c.train[i, j]):.3g}",
                         f"{np.median(r):.3g} ({r.min():.3g}–{r.max():.3g})", f"{np.median(r) ** 2:.3g}"])
    return header, rows


def values(c: Fig2Curve) -> dict:
    """What the chapter's prose and test read: where the claim holds, per scale, and the floors."""
    from IPython.display import Markdown

    med = np.median(c.ratio, axis=2)          # (width, scale)
    parts, holds = [], {}
    for j, s in enumerate(c.scales):
        if s == 0.0:
            continue
        at = [_width_label(w) for i, w in enumerate(c.widths) if med[i, j] >= CLAIM_FACTOR]
        flips = [_width_label(w) for i, w in enumerate(c.widths)
                 if (c.ratio[i, j] >= CLAIM_FACTOR).any() and (c.ratio[i, j] < CLAIM_FACTOR).any()]
        holds[f"{s:.3g}"] = at
        text = f"errors ×{s:.3g}: " + (f"holds at {', '.join(at)}" if at else "holds at no box")
        if flips:
            text += f" (the seeds disagree at {', '.join(flips)})"
        parts.append(text)
    out = {"fig2c_widths": c.widths, "fig2c_scales": c.scales, "fig2c_n_seeds": len(c.seeds),
           "fig2c_ratio_median": med.tolist(), "fig2c_holds_at": holds,
           "fig2c_stops": sorted({str(s) for s in c.stops.ravel()}),
           "fig2c_where_md": Markdown("; ".join(parts) + "."), "fig2c_where_text": "; ".join(parts)}
    if 0.0 in c.scales:
        f = np.median(c.floor, axis=1)
        out.update(fig2c_floor_mm=f.tolist(), fig2c_floor_min=float(f.min()), fig2c_floor_max=float(f.max()))
        # how closely the network follows "uncorrected / floor", over every box (width < 1) and scale > 0;
        # over the whole range the wrist flip caps the ratio further (drawn apart)
        j = [k for k, s in enumerate(c.scales) if s > 0]
        i = [k for k, w in enumerate(c.widths) if w < 1.0]
        bound = np.median(c.before[np.ix_(i, j)], axis=2) / f[i, None]
        gap = med[np.ix_(i, j)] / bound
        out.update(fig2c_over_bound_min=float(gap.min()), fig2c_over_bound_max=float(gap.max()),
                   fig2c_follow_md=Markdown(
                       f"In every box the measured ratio lies between {gap.min():.2g} and {gap.max():.2g} times "
                       "the dashed line: the ratio is, to that factor, the uncorrected error divided by the "
                       "network's floor"))
    return out
