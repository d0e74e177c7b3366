"""Chapter 3's run of the paper's GA as written (``robocal.ga.evolve_paper``), its mutation step swept.

Every run goes to its generation cap: the test error is recorded every few
generations and never stops a run. Of the steps swept, the one reported in
Table 1's after row is the one with the lowest final *training* MSE, so the test
poses choose nothing.

Examples
--------
>>> choose_step({1e-3: 2.0, 1e-4: 0.5, 1e-5: 0.7})
0.0001
"""
from __future__ import annotations

import numpy as np

import robocal


def population_objective(robot, data):
    """Training MSE per axis (mm²) of a population of raw 24-gene individuals."""
    q, target = data.q, data.measured_position

    def evaluate(genes):
        pos = robocal.kinematics.fk_tables_positions(robot, robot.mdh + genes.reshape(-1, 6, 4), q)
        return np.mean((pos - target) ** 2, axis=(1, 2))
    return evaluate


def test_monitor(robot, true_robot, q_test):
    """Per-axis test MSE (mm²) of one raw individual against the noise-free truth (recorded only)."""
    target = true_robot.fk(q_test)[:, :3, 3]

    def monitor(genes):
        pos = robocal.kinematics.fk_tables_positions(robot, robot.mdh + genes.reshape(1, 6, 4), q_test)[0]
        return float(np.mean((pos - target) ** 2))
    return monitor


def choose_step(train_mse: dict) -> float:
    """The step whose run ended with the lowest training MSE."""
    return min(train_mse, key=train_mse.get)


def sweep(robot, train: dict, trues: dict, q_test, sizes, generations: dict, population: int, sigmas,
          seed: int, monitor_every: int, progress: bool = True) -> dict:
    """``{(n, sigma): {"result": GAResult, "after": test MSE}}``: the paper's GA for every size and step.

    ``after`` is the per-axis test MSE of the run's best individual (by training MSE),
    measured once the run has ended.
    """
    jobs = [(n, s) for n in sizes for s in sigmas]
    if progress:
        from tqdm.auto import tqdm
        jobs = tqdm(jobs, desc="the paper's GA (size, step)")
    out = {}
    for n, s in jobs:
        monitor = test_monitor(robot, trues[n], q_test)
        r = robocal.ga.evolve_paper(population_objective(robot, train[n]), 24, rng=seed,
                                    generations=generations[n], population=population, sigma=s,
                                    monitor=monitor, monitor_every=monitor_every)
        out[n, s] = {"result": r, "after": monitor(r.best)}
    return out


def summary(runs: dict, n: int, paper_after: float) -> dict:
    """The run of size ``n`` with the step chosen on training MSE, and what its recorded test error did."""
    steps = {s: v for (m, s), v in runs.items() if m == n}
    train = {s: float(np.min(v["result"].history["best"])) for s, v in steps.items()}
    s = choose_step(train)
    r = steps[s]["result"]
    mon = np.asarray(r.history["monitor"])
    hit = np.flatnonzero(mon <= paper_after)
    return {"sigma": s, "result": r, "after": steps[s]["after"], "best_test": float(mon.min()),
            "train": train[s], "generations": int(r.generations), "stop": r.stop_reason, "seconds": r.seconds,
            "to_paper": int(r.history["monitor_generation"][hit[0]]) if hit.size else None}


def sweep_table(runs: dict, sizes, paper_after: dict) -> tuple:
    """``(header, rows)``: final training and test MSE of every (size, step), the chosen step marked."""
    header = ["training poses", "mutation step σ", "best training MSE (mm², per axis)",
              "its test MSE", "test / paper's after", "generations (stop)"]
    rows = []
    for n in sizes:
        chosen = summary(runs, n, paper_after[n])["sigma"]
        for (m, s), v in runs.items():
            if m != n:
                continue
            r, test = v["result"], v["after"]
            mark = " (chosen on training MSE)" if s == chosen else ""
            rows.append([n, f"{s:g}{mark}", f"{np.min(r.history['best']):.3g}", f"{test:.3g}",
                         f"{test / paper_after[n]:.3g}", f"{r.generations} ({r.stop_reason})"])
    return header, rows


def plot_sweep(runs: dict, sizes, paper_after: dict, lm_after: dict, paper_generations: dict):
    """Recorded test error against generation, one panel per size, one line per step; the legend below."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(sizes), figsize=(min(11.0, 3.6 * len(sizes) + 1.5), 3.8), squeeze=False, sharey=True)
    for ax, n in zip(axes[0], sizes):
        for k, ((m, s), v) in enumerate((key, v) for key, v in runs.items() if key[0] == n):
            h = v["result"].history
            ax.semilogy(h["monitor_generation"], h["monitor"], color=f"C{k}", lw=0.9, label=f"step σ = {s:g}")
        ax.axhline(paper_after[n], color="k", ls="--", lw=1, label="paper's after (Table 1)")
        ax.axhline(lm_after[n], color="k", ls=":", lw=1, label="least-squares optimum (LM)")
        ax.axvline(paper_generations[n], color="grey", ls="-.", lw=0.8, label="paper's generations")
        ax.set(xlabel="generation", xscale="log", title=f"{n} training poses")
    axes[0, 0].set_ylabel("test MSE per axis (mm²), recorded")
    h, lab = axes[0, 0].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0.12, 1, 1))   # the legend below the panels: the figure stays 11 in wide
    fig.legend(h, lab, fontsize=11, loc="lower center", ncol=min(len(lab), 3), frameon=False)
    return fig
