"""Chapter 5's experiment: the network search on the virtual KR 6 and what it is judged by.

Everything here calls robocal's public API (:func:`robocal.search_networks`,
:func:`robocal.train_network`, :func:`robocal.calibrate`); this module only
arranges the runs, the tables and the figures of the chapter.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import robocal
from robocal import paper

from .tables import markdown_table, paper_mse_readings

AXIS = 3   # per-axis MSE = MSE / 3


@dataclass(frozen=True)
class Poses:
    """The robot and the chapter's poses: networks learn from ``fit``, ``val`` scores the
    genomes (carved from the paper's 315 training poses), ``test`` (the paper's 51) stays unseen."""

    robot: object
    fit: object
    val: object
    test: object


def poses(error_seed: int, data_seed: int) -> Poses:
    """Chapter 2's virtual KR 6 with its errors, 366 poses split 315 / 51 (Sect. 2), the 315
    split 4:1 into the poses the networks learn from and the validation poses."""
    robot = robocal.kr6r900()
    true = robot.with_errors(robocal.random_errors(robot, rng=error_seed))
    data = robocal.make_dataset(robot, true, sum(robocal.data.PAPER_SPLIT), rng=data_seed)
    train, test = robocal.train_test_split(data, *robocal.data.PAPER_SPLIT, rng=data_seed)
    perm = np.random.default_rng(data_seed).permutation(len(train))
    n_val = len(train) // 5
    return Poses(robot, train.subset(perm[n_val:]), train.subset(perm[:n_val]), test)


def space(max_epochs: int, patience: int):
    """The search space of the chapter and the paper's own network inside it."""
    base = robocal.nn.mlp.PAPER_CONFIG.replace(patience=patience)
    sp = robocal.SearchSpace(epochs=(min(100, max_epochs), max_epochs), batch_sizes=(32, 64, 128),
                             base=base)
    return sp, base.replace(epochs=max_epochs)


def genome_table(sp) -> str:
    """The genes and their values, as Markdown."""
    rows = [("layers", f"{sp.layers[0]} … {sp.layers[1]}"),
            ("neurons per layer", f"{sp.neurons[0]} … {sp.neurons[1]} (log), one gene per possible layer"),
            ("activation", ", ".join(sp.activations)), ("optimizer", ", ".join(sp.optimizers)),
            ("loss", ", ".join(sp.losses)), ("batch size", ", ".join(map(str, sp.batch_sizes))),
            ("normalisation range", ", ".join(f"[{a:g}, {b:g}]" for a, b in sp.norm_ranges)),
            ("epochs (cap)", f"{sp.epochs[0]} … {sp.epochs[1]} (log)"),
            ("learning rate", f"{sp.learning_rate[0]:g} … {sp.learning_rate[1]:g} (log)")]
    return markdown_table(["gene", "values"], rows)


def search(p: Poses, sp, paper_net, *, population, generations, seed, progress=None):
    """:func:`robocal.search_networks` on the chapter's poses (the paper's network in the first
    population); ``progress(generation, history)`` after every generation."""
    return robocal.search_networks(p.fit.ideal_position, p.fit.measured_position,
                                   p.val.ideal_position, p.val.measured_position, sp, rng=seed,
                                   population=population, generations=generations,
                                   initial=[paper_net], callback=progress)


def _mse(pred, d) -> float:
    return float(robocal.position_errors(pred, d.measured_position)["mse"])


def references(p: Poses, res, paper_net, *, ga_generations, seed) -> dict:
    """Training / validation / test MSE (mm^2) of no calibration, the paper's network, the best
    network (trained again from its seed, the test MSE recorded per epoch), robocal's GA and LM
    on the same poses. Returns the scores, the best network, the GA result and its seconds."""
    lm = robocal.calibrate(p.robot, p.fit.q, p.fit.measured_position, method="lm")
    t0 = time.perf_counter()
    gap = robocal.calibrate(p.robot, p.fit.q, p.fit.measured_position, method="ga", rng=seed,
                            q_val=p.val.q, measured_val=p.val.measured_position,
                            generations=ga_generations, population=paper.GA_POPULATION)
    ga_seconds = time.perf_counter() - t0
    net = robocal.train_network(p.fit.ideal_position, p.fit.measured_position, res.best,
                                rng=res.best_seed, x_val=p.test.ideal_position,
                                y_val=p.test.measured_position)
    sets = (p.fit, p.val, p.test)
    scores = {
        "uncalibrated (nominal model)": [_mse(d.ideal_position, d) for d in sets],
        "the paper's network (first population)": [res.records[paper_net]["train_mse"],
                                                   res.records[paper_net]["fitness"], np.nan],
        "best GA-tuned network": [_mse(net.predict(d.ideal_position), d) for d in sets],
        "parametric, robocal's GA": [_mse(gap.predict(d.q), d) for d in sets],
        "parametric, LM": [_mse(lm.predict(d.q), d) for d in sets],
    }
    return {"scores": scores, "net": net, "ga": gap, "ga_seconds": ga_seconds}


def scores_table(scores) -> str:
    rows = [(name, *(("—" if np.isnan(v) else f"{v:.4g}") for v in s),
             "—" if np.isnan(s[2]) else f"{s[2] / AXIS:.4g}") for name, s in scores.items()]
    return markdown_table(["model", "training MSE (mm²)", "validation MSE (mm²)", "test MSE (mm²)",
                           "test, per axis (mm²)"], rows)


def improvement(history) -> dict:
    """The paper's "no new improvement", measured on the best validation MSE per generation:
    the factor from the first generation to the last, the generation of the last improvement,
    and the factor gained over the second half of the generations."""
    best = np.asarray(history["best"], float)
    g = len(best) - 1
    gains = np.flatnonzero(np.diff(best) < 0) + 1
    return {"generations": g, "first": float(best[0]), "last": float(best[-1]),
            "factor": float(best[0] / best[-1]), "last_gain": int(gains[-1]) if len(gains) else 0,
            "half": float(best[g // 2] / best[-1]), "n_gains": int(len(gains))}


def improvement_verdict(gain: dict, early: float = 1.1, late: float = 1.05) -> str:
    """The paper's "no new improvement" judged on :func:`improvement`: did the best fall by more
    than ``early`` over the run, and by more than ``late`` over its second half?"""
    if gain["factor"] <= early:
        return "as in the paper, the search did not improve"
    if gain["half"] < late:
        return (f"the search improved early and then stalled (last gain in generation "
                f"{gain['last_gain']}): the paper's statement holds for the later generations only")
    return "the paper's statement does not hold for this search: it still improves late in the run"


def fig6(ax, res, refs, budget_note: str) -> None:
    """Per generation the best and median validation MSE of the networks beside robocal's GA,
    LM, no calibration and the paper's 0.73 (per-axis mm^2)."""
    s = refs["scores"]
    gens = np.arange(len(res.history["best"]))
    ax.semilogy(gens, res.history["best"] / AXIS, "o-", ms=2, color="C0", label="best network (validation)")
    ax.semilogy(gens, res.history["median"] / AXIS, "-", alpha=0.5, color="C0",
                label="network population median")
    g = np.asarray(refs["ga"].history["val_mse"]) / AXIS
    ax.semilogy(np.arange(len(g)), g, color="C2", label="parametric: robocal's GA (validation)")
    ax.axhline(s["parametric, LM"][1] / AXIS, color="k", ls="--", label="parametric: LM (validation)")
    ax.axhline(s["uncalibrated (nominal model)"][1] / AXIS, color="C3", ls=":",
               label="uncalibrated (validation)")
    ax.axhline(paper.NETWORK_SEARCH_BEST_MSE, color="C1", ls="-.",
               label=f"paper: best network, {paper.NETWORK_SEARCH_BEST_MSE} (Sect. 3), as per-axis mm²")
    ax.set(xlabel="generation (linear up to 10, logarithmic beyond)", ylabel="per-axis MSE (mm²)",
           xlim=(-0.3, max(len(g), len(gens))), title=f"validation poses; {budget_note}")
    ax.set_xscale("symlog", linthresh=10)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2)


def diversity(ax, res, population) -> None:
    """Distinct categorical genotypes and configurations per generation, the gene spread,
    restarts marked."""
    h = res.history
    gens = np.arange(len(h["best"]))
    ax.plot(gens, h["genotypes"], "-", label="distinct categorical genotypes")
    ax.plot(gens, h["distinct"], "--", alpha=0.6, label="distinct configurations")
    for g in gens[h["restart"] > 0]:
        ax.axvline(g, color="grey", lw=0.8, ls=":")
    ax.set(xlabel="generation (dotted: restarts)", ylabel=f"count (population {population})",
           ylim=(0, population + 1))
    ax2 = ax.twinx()
    ax2.plot(gens, h["spread"], color="C2", label="mean gene spread (right)")
    ax2.set(ylabel="mean std of the genes", ylim=(0, 0.4))
    ax.legend(*[sum(z, []) for z in zip(ax.get_legend_handles_labels(),
                                        ax2.get_legend_handles_labels())], fontsize=8, loc="lower left")


def training_curve(ax, net, uncal_test) -> None:
    """The best network's per-axis MSE per epoch on its fitted, held-out and test poses."""
    h = net.history
    ep = np.arange(h.epochs)
    ax.semilogy(ep, h.train_mse_axis_mm2, label="fitted training poses")
    ax.semilogy(ep, h.holdout_mse_axis_mm2, label="held-out training poses (stop)")
    ax.semilogy(ep, h.val_mse_axis_mm2, label="test poses (recorded only)")
    ax.axvline(h.best_epoch, color="k", lw=0.8, ls=":", label=f"kept: epoch {h.best_epoch} ({h.stop_reason})")
    ax.axhline(uncal_test / AXIS, color="C3", ls=":", label="uncalibrated (test)")
    ax.set(xlabel="epoch", ylabel="per-axis MSE (mm²)")
    ax.legend(fontsize=8)


def seed_spread(p: Poses, config, seeds) -> np.ndarray:
    """Test MSE (mm^2) of ``config`` trained with each training seed (the compiled trainer)."""
    nets = robocal.nn.train_population(p.fit.ideal_position, p.fit.measured_position, config,
                                       rng=list(seeds))
    return np.array([_mse(n.predict(p.test.ideal_position), p.test) for n in nets])


def readings(best_test: float, uncal_test: float, spread) -> tuple[str, dict]:
    """The paper's 0.73 under each unit reading beside our best network's test per-axis MSE
    (and its range over training seeds): a Markdown table and the verdict per reading."""
    ours = best_test / AXIS
    lo, hi = np.min(spread) / AXIS, np.max(spread) / AXIS
    verdicts, rows = {}, []
    for name, r in paper_mse_readings().items():
        v = r["axis"]
        verdicts[name] = paper.verdict_value(ours, v)
        seeds = {paper.verdict_value(s, v).split(" ")[0] for s in (lo, hi)}
        rows.append((name, f"{v:.3g}", f"{3 * v:.3g}", f"{r['rms']:.3g}", f"{ours:.3g}",
                     f"{lo / v:.2g}–{hi / v:.2g}", verdicts[name]
                     + ("" if len(seeds) == 1 else "; flips between seeds")))
    rows.append(("uncalibrated, test", f"{uncal_test / AXIS:.3g}", f"{uncal_test:.3g}",
                 f"{np.sqrt(uncal_test):.3g}", "", "", ""))
    return markdown_table(["reading of the paper's 0.73", "as per-axis MSE (mm²)", "as MSE (mm²)",
                           "as RMS (mm)", "ours (test, per axis, mm²)", "ours / paper over seeds",
                           "verdict"], rows), verdicts


def families(res) -> dict:
    """The best configuration of every family (layers, activation, optimizer), best first."""
    best = {}
    for c, f in res.evaluated:
        best.setdefault((len(c.hidden), c.activation, c.optimizer), (c, f))
    return best


def top_table(res, n: int = 10) -> str:
    rows = []
    for c, f in res.evaluated[:n]:
        r = res.records[c]
        rows.append((f"{f:.4g}", f"{r['train_mse']:.4g}", r["stop_reason"], r["epochs"], c.hidden,
                     c.activation, c.optimizer, c.loss, c.batch_size, c.norm_range, c.epochs,
                     f"{c.learning_rate:g}"))
    return markdown_table(["validation MSE (mm²)", "training MSE (mm²)", "stop", "epochs", "hidden",
                           "activation", "optimizer", "loss", "batch", "range", "cap", "lr"], rows)


def families_table(res, n: int = 15) -> str:
    rows = [(k[0], k[1], k[2], f"{f:.4g}", f"{f / res.best_fitness:.2f}")
            for k, (c, f) in list(families(res).items())[:n]]
    return markdown_table(["layers", "activation", "optimizer", "best validation MSE (mm²)", "× best"],
                          rows)
