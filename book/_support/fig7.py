"""Chapter 6's experiment: the paper's Fig. 7, random architectures against volume and data size.

:func:`make_volumes` draws nested joint boxes and their data, :func:`architectures`
the random networks, :func:`run` trains every (network, volume, size) through
:func:`_support.density.density_study` and fits the parametric reference;
``*_table`` return ``(header, rows)`` for :func:`_support.show_table`, ``plot_*``
the figures and :func:`values` the numbers the chapter glues.

Examples
--------
>>> import numpy as np, robocal
>>> robot = robocal.kr6r900()
>>> b = joint_box(robot, np.zeros(6), 0.05)
>>> b.shape, bool(np.all(b[:, 0] < b[:, 1]))
((6, 2), True)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import robocal
from robocal import paper

from . import density as _density


def joint_box(robot, center, fraction: float) -> np.ndarray:
    """Joint box of ±``fraction`` of every joint's range around ``center`` (rad), clipped to the limits."""
    lim = robot.limits
    half = fraction * (lim[:, 1] - lim[:, 0])
    return np.clip(np.stack([center - half, center + half], axis=1), lim[:, :1], lim[:, 1:])


def mse_axis(predicted, measured) -> float:
    """The book's comparison unit: mean over poses and x, y, z of the squared difference, mm²."""
    return robocal.position_errors(predicted, measured)["mse_axis"]


@dataclass
class Volumes:
    """Training and test sets per volume, the uncorrected MSE and the poses' density."""

    volumes: list
    sizes: list
    train: dict
    test: dict
    uncorrected: np.ndarray
    span: np.ndarray

    def density(self, n: int) -> np.ndarray:
        """Training poses per m³ of the box that holds the flange positions, ``n`` poses."""
        return n / np.prod(self.span / 1000.0, axis=1)


def make_volumes(robot, true, volumes, sizes, n_test, center, rng) -> Volumes:
    """One training set (the largest size; smaller ones are its first rows) and one test set per volume."""
    rng = np.random.default_rng(rng)
    train, test = {}, {}
    for v in volumes:
        train[v], test[v] = robocal.data.make_train_test(robot, true, max(sizes), n_test, rng=rng,
                                                         box=joint_box(robot, center, v))
    unc = np.array([mse_axis(test[v].ideal_position, test[v].measured_position) for v in volumes])
    span = np.array([np.ptp(test[v].ideal_position, axis=0) for v in volumes])
    return Volumes(list(volumes), list(sizes), train, test, unc, span)


def volume_table(vol: Volumes) -> tuple:
    n = max(vol.sizes)
    header = ["volume (± fraction of each range)", "flange positions span x, y, z (mm)",
              f"poses per m³ at {n} poses", "uncorrected MSE (mm², per axis)"]
    rows = [[v, f"{s[0]:.0f}, {s[1]:.0f}, {s[2]:.0f}", f"{d:.3g}", f"{u:.3g}"]
            for v, s, d, u in zip(vol.volumes, vol.span, vol.density(n), vol.uncorrected)]
    return header, rows


def architectures(n_draws: int, arch_seed: int, fit, paper_network: bool = True) -> tuple:
    """``(configs, names)``: random architectures of chapter 5's space, all fitted by ``fit``.

    Of each draw the hidden layers, the activation and the normalisation range are
    kept; training (optimizer, epochs, loss) is ``fit``'s. ``paper_network`` appends
    the paper's 2 x 50 tanh network.
    """
    space = robocal.SearchSpace()
    rng = np.random.default_rng(arch_seed)
    drawn = [space.random_config(rng) for _ in range(n_draws)]
    archs = [fit.replace(hidden=d.hidden, activation=d.activation, norm_range=d.norm_range) for d in drawn]
    names = [f"draw {i + 1}" for i in range(n_draws)]
    if paper_network:
        archs.append(fit)
        names.append("paper 2 x 50 tanh")
    return archs, names


def architecture_table(archs, names) -> tuple:
    rows = [[n, " × ".join(map(str, a.hidden)), a.activation, f"[{a.norm_range[0]:g}, {a.norm_range[1]:g}]"]
            for n, a in zip(names, archs)]
    return ["network", "hidden layers", "activation", "normalisation range"], rows


@dataclass
class Fig7Study:
    """Every network's scores (``(arch, volume, size)`` arrays) and the LM reference ``(volume, size)``."""

    vol: Volumes
    n_draws: int
    paper_network: bool
    claim_factor: float
    study: object
    lm: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        """Test MSE over the volume's uncorrected MSE, per random draw."""
        return self.study.test_mse[:self.n_draws] / self.vol.uncorrected[None, :, None]

    @property
    def train_ratio(self) -> np.ndarray:
        return self.study.train_mse[:self.n_draws] / self.vol.uncorrected[None, :, None]


def run(robot, vol: Volumes, archs, n_draws: int, paper_network: bool, claim_factor: float,
        train_seed: int, dask_workers: int = 0, progress: bool = True) -> Fig7Study:
    """Train every (architecture, volume, size) and fit LM on the same training poses."""
    executor = cluster = None
    if dask_workers:
        from dask.distributed import Client, LocalCluster
        cluster = LocalCluster(n_workers=dask_workers, threads_per_worker=1, dashboard_address=None)
        executor = Client(cluster)
    total = len(archs) * len(vol.volumes) * len(vol.sizes)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=total, desc="networks")
    try:
        study = _density.density_study([vol.train[v] for v in vol.volumes], [vol.test[v] for v in vol.volumes],
                                       archs, vol.sizes, rng=train_seed, executor=executor,
                                       callback=(lambda i, r: bar.update(1)) if bar else None)
    finally:
        if bar:
            bar.close()
        if executor is not None:
            executor.close()
            cluster.close()
    lm = np.array([[mse_axis(robocal.calibrate(robot, vol.train[v].q[:n], vol.train[v].measured_position[:n])
                             .predict(vol.test[v].q), vol.test[v].measured_position) for n in vol.sizes]
                   for v in vol.volumes])
    return Fig7Study(vol, n_draws, paper_network, float(claim_factor), study, lm)


def lm_table(f7: Fig7Study) -> tuple:
    header = ["volume", *(f"LM, {n} poses" for n in f7.vol.sizes)]
    return header, [[v, *(f"{m:.2g}" for m in row)] for v, row in zip(f7.vol.volumes, f7.lm)]


def stop_table(f7: Fig7Study) -> tuple:
    reasons, counts = np.unique(f7.study.stop_reason.astype(str), return_counts=True)
    return ["stop reason", "networks"], [[r, int(c)] for r, c in zip(reasons, counts)]


def _volume_title(v):
    return f"volume ±{v:g} of each joint range" if v < 1 else "whole joint range"


def plot_fig7(f7: Fig7Study):
    """Test MSE against training-set size, one panel per volume; the legend below the panels."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    vol, sizes, R = f7.vol, f7.vol.sizes, slice(0, f7.n_draws)
    test, train = f7.study.test_mse, f7.study.train_mse
    fig, axes = plt.subplots(1, len(vol.volumes), figsize=(min(11.0, 3.3 * len(vol.volumes)), 4.4), sharey=True, squeeze=False)
    for ax, i, v in zip(axes[0], range(len(vol.volumes)), vol.volumes):
        for a in range(f7.n_draws):
            ax.loglog(sizes, test[a, i], color="C0", lw=0.6, alpha=0.35)
        q1, med, q3 = np.percentile(test[R, i], [25, 50, 75], axis=0)
        ax.fill_between(sizes, q1, q3, color="C0", alpha=0.2, label="random draws: quartiles")
        ax.loglog(sizes, med, "o-", color="C0", lw=2.5, label=f"random draws: median test ({f7.n_draws})")
        ax.loglog(sizes, np.median(train[R, i], axis=0), "o--", color="C0", lw=1.5, label="random draws: median training")
        if f7.paper_network:
            ax.loglog(sizes, test[-1, i], "s-", color="C1", label="paper 2 × 50 tanh: test")
            ax.loglog(sizes, train[-1, i], "s--", color="C1", lw=1, label="paper 2 × 50 tanh: training")
        ax.loglog(sizes, f7.lm[i], "x", color="C2", ms=9, mew=2, label="LM (MDH errors)")
        ax.axhline(vol.uncorrected[i], color="k", lw=1.5, label="no correction")
        ax.axhline(vol.uncorrected[i] / f7.claim_factor, color="k", ls=":", lw=1.2,
                   label=f"{f7.claim_factor:.0f}× below no correction")
        ax.set(xlabel="training poses", title=_volume_title(v))
        ax.set_xticks(sizes)
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
    axes[0, 0].set_ylabel("test MSE, per axis (mm²)")
    h, lab = axes[0, 0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=3, fontsize=11)
    fig.tight_layout(rect=(0, 0.22, 1, 1))
    return fig


def plot_density(f7: Fig7Study):
    """Median test / uncorrected against the poses' density, one line per volume (density apart from box size)."""
    import matplotlib.pyplot as plt

    vol = f7.vol
    med = np.median(f7.ratio, axis=0)           # (volume, size)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for i, v in enumerate(vol.volumes):
        ax.loglog([vol.density(n)[i] for n in vol.sizes], med[i], "o-", label=_volume_title(v))
    ax.axhline(1 / f7.claim_factor, color="k", ls=":", lw=1.2, label=f"{f7.claim_factor:.0f}× below no correction")
    ax.set(xlabel="training poses per m³ of the flange-position box", ylabel="median draw: test / uncorrected MSE")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=11, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    return fig


def plot_convergence(f7: Fig7Study):
    """Holdout (solid) and training (dashed) MSE per epoch, smallest volume, largest set."""
    import matplotlib.pyplot as plt

    unc = f7.vol.uncorrected[0]
    n_archs = f7.study.test_mse.shape[0]
    fig, ax = plt.subplots(figsize=(7, 4))
    for a, h in enumerate(f7.study.histories[:, 0, -1]):
        color = "C1" if (f7.paper_network and a == n_archs - 1) else "C0"
        e = np.arange(1, len(h.holdout_mse_axis_mm2) + 1)
        ax.semilogy(e, h.holdout_mse_axis_mm2 / unc, color=color, lw=0.9, alpha=0.7)
        ax.semilogy(e, h.train_mse_axis_mm2 / unc, color=color, lw=0.6, ls="--", alpha=0.5)
        ax.plot(h.best_epoch + 1, h.holdout_mse_axis_mm2[h.best_epoch] / unc, "o", color=color, ms=3)
    ax.axhline(1.0, color="k", lw=1)
    ax.axhline(1 / f7.claim_factor, color="k", ls=":", lw=1)
    ax.set(xlabel="L-BFGS epoch", ylabel="MSE / uncorrected MSE",
           title=f"volume ±{f7.vol.volumes[0]:g}, {max(f7.vol.sizes)} poses (blue: random draws, orange: paper)")
    fig.tight_layout()
    return fig


def claim_table(f7: Fig7Study) -> tuple:
    """``(header, rows)``: the claim by volume at the largest size, under both readings."""
    last, k, k2 = len(f7.vol.sizes) - 1, f7.claim_factor, f7.claim_factor ** 2
    r = f7.ratio[:, :, last]
    med = np.median(r, axis=0)
    header = ["volume", "uncorrected (mm²)", "median draw / uncorrected", "median training / uncorrected",
              f"draws ≥ {k:.0f}× below", "draws below uncorrected", "best draw / uncorrected",
              f"claim ({k:.0f}× MSE)", f"claim ({k2:.0f}× MSE = {k:.0f}× RMS)"]
    rows = [[v, f"{f7.vol.uncorrected[i]:.3g}", f"{med[i]:.3g}", f"{np.median(f7.train_ratio[:, i, last]):.3g}",
             f"{(r[:, i] <= 1 / k).mean():.0%}", f"{(r[:, i] < 1).mean():.0%}", f"{r[:, i].min():.3g}",
             paper.verdict_claim(bool(med[i] <= 1 / k)), paper.verdict_claim(bool(med[i] <= 1 / k2))]
            for i, v in enumerate(f7.vol.volumes)]
    return header, rows


def density_comparison(f7: Fig7Study) -> list:
    """Pairs of boxes compared at one density both reach: ``(small box, large box, density, ratios)``.

    For each pair of volumes whose lines (median test / uncorrected against
    density, over the sizes) overlap in density, both are interpolated (log-log)
    at the geometric middle of the overlap. Pairs that share no density are left out.
    """
    vol = f7.vol
    med = np.median(f7.ratio, axis=0)
    out = []
    for i in range(len(vol.volumes)):
        for j in range(i + 1, len(vol.volumes)):
            di = np.array([vol.density(n)[i] for n in vol.sizes])
            dj = np.array([vol.density(n)[j] for n in vol.sizes])
            lo, hi = max(di.min(), dj.min()), min(di.max(), dj.max())
            if lo > hi:
                continue
            d = float(np.sqrt(lo * hi))
            ri = float(np.exp(np.interp(np.log(d), np.log(di), np.log(med[i]))))
            rj = float(np.exp(np.interp(np.log(d), np.log(dj), np.log(med[j]))))
            out.append((vol.volumes[i], vol.volumes[j], d, ri, rj))
    return out


def density_sentence(pairs) -> str:
    """What :func:`density_comparison` says, in words."""
    if not pairs:
        return ("No two boxes of this grid reach the same density, so this grid cannot separate density "
                "from the size of the box.")
    smaller_better = [p for p in pairs if p[3] < p[4]]
    parts = "; ".join(f"±{a:g} against ±{b:g} at {d:.3g} poses per m³: {ra:.2g} against {rb:.2g}"
                      for a, b, d, ra, rb in pairs)
    if len(smaller_better) == len(pairs):
        return ("The lines do not collapse: at the same density the smaller box ends closer to the rule's "
                f"level ({parts}), so density alone does not decide.")
    if not smaller_better:
        return f"At the same density the larger box does as well or better ({parts}): density decides more than the box."
    return f"At the same density the boxes differ both ways ({parts}): density does not decide alone."


def values(f7: Fig7Study, fit) -> dict:
    """The numbers the chapter's prose and its test read, under their glue keys."""
    from IPython.display import Markdown

    vol, study, R = f7.vol, f7.study, slice(0, f7.n_draws)
    sizes, volumes, k = vol.sizes, vol.volumes, f7.claim_factor
    last, small, full = len(sizes) - 1, int(np.argmin(volumes)), int(np.argmax(volumes))
    ratio, train_ratio = f7.ratio, f7.train_ratio
    med_ratio = np.median(ratio[:, :, last], axis=0)
    med_first = np.median(ratio[:, :, 0], axis=0)
    med_train = np.median(train_ratio[:, :, last], axis=0)
    holds, holds_rms = med_ratio <= 1 / k, med_ratio <= 1 / k ** 2
    verdicts = [paper.verdict_claim(bool(h)) for h in holds]
    reasons, counts = np.unique(study.stop_reason.astype(str), return_counts=True)
    n_net = int(study.test_mse.size)
    n_plateau = int((study.stop_reason == "plateau").sum())
    dens = vol.density(max(sizes))
    rule = f"uncorrected MSE at {max(sizes)} poses in the smallest volume"
    out = {"nb06_claim": paper.FIG7_CLAIM, "nb06_n_draws": f7.n_draws, "nb06_sizes": [int(n) for n in sizes],
           "nb06_max_n": int(max(sizes)), "nb06_min_n": int(min(sizes)), "nb06_volumes": [float(v) for v in volumes],
           "nb06_small_volume": float(volumes[small]), "nb06_n_test": len(vol.test[volumes[0]].q),
           "nb06_holdout_pct": 100 * fit.holdout, "nb06_patience": int(fit.patience),
           "nb06_min_delta": fit.min_delta, "nb06_max_epochs": int(fit.epochs),
           "nb06_claim_factor": k, "nb06_claim_factor_rms": k ** 2,
           "nb06_fraction_reach": [float(f) for f in (ratio[:, :, last] <= 1 / k).mean(axis=0)],
           "nb06_fraction_reach_rms": [float(f) for f in (ratio[:, :, last] <= 1 / k ** 2).mean(axis=0)],
           "nb06_fraction_beat": [float(f) for f in (ratio[:, :, last] < 1).mean(axis=0)],
           "nb06_best_ratio": [float(b) for b in ratio[:, :, last].min(axis=0)],
           "nb06_verdict_fig7": paper.verdict_claim(bool(holds[small]), f"median random network at least {k:g}× below the {rule}"),
           "nb06_verdict_fig7_rms": paper.verdict_claim(bool(holds_rms[small]),
                                                        f"median random network at least {k ** 2:g}× below the {rule}"),
           "nb06_verdict_by_volume": verdicts, "nb06_verdict_small": verdicts[small],
           "nb06_verdict_full": verdicts[full],
           "nb06_n_networks": n_net, "nb06_stop_reasons": {str(r): int(c) for r, c in zip(reasons, counts)},
           "nb06_n_plateau": n_plateau,
           "nb06_uncorrected": [float(u) for u in vol.uncorrected], "nb06_density": [float(d) for d in dens],
           "nb06_density_ratio": float(dens[small] / dens[full]),
           "nb06_median_test": np.median(study.test_mse[R], axis=0).tolist(),
           "nb06_median_train": np.median(study.train_mse[R], axis=0).tolist(),
           "nb06_median_ratio": [float(r) for r in med_ratio], "nb06_median_ratio_first": [float(r) for r in med_first],
           "nb06_median_train_ratio": [float(r) for r in med_train],
           "nb06_densest_is_best": bool(int(np.argmin(med_ratio)) == small),
           "nb06_median_falls": [bool(f) for f in med_ratio < med_first],
           "nb06_small_median_ratio": float(med_ratio[small]), "nb06_small_median_factor": float(1 / med_ratio[small]),
           "nb06_small_train_ratio": float(med_train[small]),
           "nb06_small_fraction_reach": float(100 * (ratio[:, small, last] <= 1 / k).mean()),
           "nb06_lm_small": float(f7.lm[small, last]),
           "nb06_lm_vs_median_small": float(med_ratio[small] * vol.uncorrected[small] / f7.lm[small, last]),
           "nb06_noise_floor": robocal.data.TRACKER_NOISE_MM ** 2,
           "nb06_verdict_md": Markdown(" ".join(
               f"±{v:g}: {verdicts[i]}." if v < 1 else f"whole range: {verdicts[i]}."
               for i, v in enumerate(volumes))),
           "nb06_small_verdict_md": Markdown(f"**{verdicts[small]}**")}
    # density apart from box size: the same density reached in two boxes, compared
    med_all = np.median(ratio, axis=0)                      # (volume, size)
    dens_all = np.array([[vol.density(n)[i] for n in sizes] for i in range(len(volumes))])
    pairs = density_comparison(f7)
    out["nb06_density_pairs"] = [list(p) for p in pairs]
    out["nb06_density_md"] = Markdown(density_sentence(pairs))
    out["nb06_median_ratio_grid"] = med_all.tolist()
    out["nb06_density_grid"] = dens_all.tolist()
    if f7.paper_network:
        out["nb06_paper_net_ratio"] = [float(r) for r in study.test_mse[-1, :, last] / vol.uncorrected]
    return out
