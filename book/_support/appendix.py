"""The appendix's measurements: forward kinematics against peers, the optimiser race, compiled
network training, user mistakes.

Each ``*_section`` runs one measurement through ``benchmarks/benchlib`` and
returns a dict: what the figure needs, a ``values`` dict of what the page
glues, and the verdict in words. Timings are shown, never asserted by tests.

Examples
--------
>>> race_ratio(2.0, 1.0, 2.0, 1.0), race_ratio(None, 1.0, 15.0, 1.0), race_ratio(None, None, 15.0, 15.0)
(2.0, 15.0, -1.0)
>>> fmt_seconds(None, "15 s")
'not within 15 s'
>>> race_cap(15.0, None), race_cap(None, 300), race_cap(15.0, 300)
('15 s', '300 generations', '15 s or 300 generations')
>>> speed = {(16, 16): {"sequential": 3.0, "batched": 0.25, "ratio": 12.0, "max_weight_diff": 1e-12}}
>>> training_table({"speed": speed})[1]
[['(16, 16)', '3.00', '0.25', '×12.0', '1.0e-12']]
"""
from __future__ import annotations

import os
import warnings

import numpy as np

import robocal

#: display names of the race's optimisers
NAMES = {"ga": "GA", "de": "DE", "cma": "CMA-ES", "deap": "DEAP"}
#: the race's goals: peer time / GA time must pass these
RACE_GOALS = {"de": lambda r: r > 1, "deap": lambda r: r > 1, "cma": lambda r: r >= 0.5}


def load_note() -> str:
    """The machine's load while measuring (other work on the cores slows every timing)."""
    if not hasattr(os, "getloadavg"):
        return ""
    return f" (measured with a load average of {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)"


def verdict(met: bool) -> str:
    return "**met**" if met else "**not met**"


def fmt_seconds(t, cap: str) -> str:
    """A time to target (s), or ``"not within <cap>"``."""
    return f"{t:.2f}" if t is not None else f"not within {cap}"


def race_cap(max_seconds, max_generations) -> str:
    """The race's limit in words: seconds, generations or both."""
    parts = ([f"{max_seconds:g} s"] if max_seconds is not None else []) + \
        ([f"{max_generations} generations"] if max_generations is not None else [])
    return " or ".join(parts)


def race_ratio(peer, ga, peer_ran, ga_ran) -> float:
    """Peer time / GA time to target (> 1: the GA is faster); a method that never reached it
    counts as the seconds it ran (``peer_ran``, ``ga_ran``), so the ratio is a bound; -1 if
    neither did."""
    if ga is None and peer is None:
        return -1.0
    return (peer_ran if peer is None else peer) / (ga_ran if ga is None else ga)


def installed_peers(bench) -> dict:
    """``{peer: installed}`` for every peer library of the benchmarks."""
    return {name: bench.peer_available(name) for name in bench.PEERS}


# --- forward kinematics --------------------------------------------------------------------------

def fk_section(bench, robot, q, repeat: int) -> dict:
    """Peers checked against robocal on 300 poses, then timed on ``q``: rates, deviations, verdict."""
    from IPython.display import Markdown

    diff = bench.check_peer_fk(robot, q[:300])      # label -> max deviation from robocal, mm
    rates = bench.fk_rates(robot, q, repeat=repeat)  # label -> poses/s, installed peers only
    ours, ets, pkl = bench.FK_LABELS
    if ets in rates:
        r = rates[ours] / rates[ets]
        text = (f"robocal computed {r:.1f}× the poses per second of `ETS.eval` on this run: "
                f"the goal of 3× is {verdict(r >= 3)}{load_note()}.")
    else:
        text = ("roboticstoolbox is not installed, so the goal could not be checked on this run "
                "(`pip install -r requirements-bench.txt`).")
    text += (f" pytorch-kinematics: robocal is {rates[ours] / rates[pkl]:.1f}× faster." if pkl in rates
             else " pytorch-kinematics is not installed.")
    values = {"fk_poses": int(len(q)), "fk_rate_robocal": float(rates[ours]),
              "fk_rate_ets": float(rates.get(ets, np.nan)), "fk_rate_pk": float(rates.get(pkl, np.nan)),
              "fk_ratio_ets": float(rates[ours] / rates[ets]) if ets in rates else np.nan,
              "fk_ratio_pk": float(rates[ours] / rates[pkl]) if pkl in rates else np.nan,
              "fk_max_deviation": float(max(diff.values(), default=0.0)),
              "fk_cpu_count": int(bench.thread_settings()["cpu_count"]), "fk_verdict": Markdown(text)}
    return {"rates": rates, "deviation": diff, "values": values}


def fk_table(fk: dict) -> tuple:
    rows = [[label, f"{rate:.3e}", f"{fk['deviation'][label]:.1e}" if label in fk["deviation"] else "—"]
            for label, rate in fk["rates"].items()]
    return ["library", "full 4x4 poses per second", "max deviation from robocal (mm)"], rows


def plot_fk(fk: dict):
    import matplotlib.pyplot as plt

    rates = fk["rates"]
    labels = list(rates)
    fig, ax = plt.subplots(figsize=(7, 2.8))
    ax.barh(labels, [rates[k] for k in labels], color=["C0", "C1", "C2"][:len(labels)])
    for k, label in enumerate(labels):
        ax.text(rates[label], k, f" {rates[label]:.2e}", va="center", fontsize=11)
    ax.set_xscale("log")
    ax.set_xlim(right=max(rates.values()) * 6)
    ax.set_xlabel("full 4x4 poses per second (log)")
    ax.set_title(f"forward kinematics of the KR 6 R900, {fk['values']['fk_poses']:,} poses")
    ax.invert_yaxis()
    fig.tight_layout()
    return fig


# --- the optimiser race --------------------------------------------------------------------------

def race_section(bench, sizes, max_seconds, rng, max_generations=None, progress: bool = True) -> dict:
    """``bench.optimiser_race`` for every size; times to target, ratios to the GA, the table and verdict.

    ``max_seconds`` and ``max_generations`` cap each optimiser (either may be None); a cap of
    generations gives the same histories, and the same verdict on who reaches the target, under
    any load; only the seconds differ."""
    from IPython.display import Markdown

    items = sizes
    if progress:
        from tqdm.auto import tqdm
        items = tqdm(sizes, desc="race sizes")
    races = {n: bench.optimiser_race(n, max_seconds=max_seconds, max_generations=max_generations,
                                     rng=rng, stop_at_target=True) for n in items}
    methods = [m for m in bench.RACE_METHODS if m in races[sizes[0]]]
    missing = [m for m in bench.RACE_METHODS if m not in methods]
    peers = [m for m in RACE_GOALS if m in methods]
    times = {n: {m: races[n][m].time_to_target for m in methods} for n in sizes}
    ran = {n: {m: float(races[n][m].seconds[-1]) for m in methods} for n in sizes}
    ratios = {n: {m: race_ratio(times[n][m], times[n]["ga"], ran[n][m], ran[n]["ga"]) for m in peers}
              for n in sizes}
    cap = race_cap(max_seconds, max_generations)
    header = ["poses", "target (mm²)", *(f"{NAMES[m]} (s)" for m in methods), *(f"{NAMES[m]} / GA" for m in peers)]
    rows, met = [], []
    for n in sizes:
        cells = [fmt_seconds(times[n][m], cap) for m in methods]
        for m in peers:
            r, ok = ratios[n][m], bool(RACE_GOALS[m](ratios[n][m]))
            bound = "≥ " if times[n][m] is None else "≤ " if times[n]["ga"] is None else ""
            cells.append(f"{bound}{r:.2f} ({'met' if ok else 'not met'})" if r > 0 else "neither")
            met.append(ok)
        rows.append([n, f"{races[n]['ga'].target:.2e}", *cells])
    text = (f"Over the {len(sizes)} training-set size(s) of this run, {sum(met)} of the {len(met)} "
            f"comparisons met their goal{load_note()}")
    text += "." if all(met) else "; the table says which did not."
    if missing:
        text += f" Not run (peer not installed): {', '.join(missing)}."
    values = {"race_max_seconds": -1.0 if max_seconds is None else float(max_seconds),
              "race_max_generations": -1 if max_generations is None else int(max_generations),
              "race_cap": cap, "race_sizes": [int(n) for n in sizes],
              "race_targets": [float(races[n]["ga"].target) for n in sizes], "race_verdict": Markdown(text)}
    for m in methods:
        values[f"race_generations_{m}"] = [len(races[n][m].val_mse) for n in sizes]
    for m in bench.RACE_METHODS:   # -1: not run (peer missing) or never reached the target
        values[f"race_time_{m}"] = [-1.0 if times[n].get(m) is None else float(times[n][m]) for n in sizes]
        if m != "ga":
            values[f"race_ratio_{m}"] = [float(ratios[n].get(m, -1.0)) for n in sizes]
    for m in methods:   # the histories of the smallest size, thinned to at most 200 points
        r = races[sizes[0]][m]
        keep = np.unique(np.linspace(0, len(r.seconds) - 1, 200).astype(int))
        for key in ("seconds", "train_mse", "val_mse"):
            values[f"race_{key}_{m}"] = [float(v) for v in np.asarray(getattr(r, key))[keep]]
    return {"races": races, "methods": methods, "table": (header, rows), "values": values}


def plot_race(race: dict):
    """Validation MSE against wall seconds, one panel per size; the legend below the panels."""
    import matplotlib.pyplot as plt

    races, methods = race["races"], race["methods"]
    sizes = list(races)
    fig, axes = plt.subplots(1, len(sizes), figsize=(min(11.0, 3.8 * len(sizes) + 1), 3.6), squeeze=False)
    for ax, n in zip(axes[0], sizes):
        for k, m in enumerate(methods):
            r = races[n][m]
            ax.plot(r.seconds, r.val_mse, color=f"C{k}", label=NAMES[m])
            if r.time_to_target is not None:
                ax.plot(r.time_to_target, r.target, "o", color=f"C{k}")
        ax.axhline(races[n][methods[0]].target, color="k", ls="--", lw=1, label="Table 1 target")
        ax.set(xscale="log", yscale="log", xlabel="wall seconds (log)", title=f"{n} training poses")
    axes[0][0].set_ylabel("validation MSE (mm², log)")
    h, lab = axes[0][0].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0.12, 1, 1))   # the legend below the panels: the figure stays 11 in wide
    fig.legend(h, lab, fontsize=11, loc="lower center", ncol=min(len(lab), 3), frameon=False)
    return fig


# --- training many networks --------------------------------------------------------------------

#: the goal: the compiled population trainer this many times faster than the torch loop
TRAINING_GOAL = 10


def training_section(bench, hidden, members: int, epochs: int, repeats: int, rng) -> dict:
    """``bench.training_speedup`` per hidden layout: its timings, the glue values and the verdict."""
    from IPython.display import Markdown

    speed = bench.training_speedup(hidden=tuple(tuple(h) for h in hidden), members=members,
                                   epochs=epochs, repeats=repeats, rng=rng)
    parts = [f"×{s['ratio']:.1f} for hidden layers {h}, goal {verdict(s['ratio'] >= TRAINING_GOAL)}"
             for h, s in speed.items()]
    text = f"Compiled training on this run{load_note()}: " + "; ".join(parts) + "."
    values = {"train_hidden": [list(h) for h in speed],
              "train_sequential_s": [float(s["sequential"]) for s in speed.values()],
              "train_batched_s": [float(s["batched"]) for s in speed.values()],
              "train_ratio": [float(s["ratio"]) for s in speed.values()],
              "train_max_weight_diff": float(max(s["max_weight_diff"] for s in speed.values())),
              "train_verdict": Markdown(text)}
    return {"speed": speed, "members": int(members), "epochs": int(epochs), "values": values}


def training_table(training: dict) -> tuple:
    """``(header, rows)``: per hidden layout the two times, their ratio and the weight difference."""
    rows = [[f"{h}", f"{s['sequential']:.2f}", f"{s['batched']:.2f}", f"×{s['ratio']:.1f}",
             f"{s['max_weight_diff']:.1e}"] for h, s in training["speed"].items()]
    return ["hidden layers", "torch, one after another (s)", "compiled population (s)", "ratio",
            "largest weight difference"], rows


def plot_training(training: dict):
    """Seconds to train the population both ways, one pair of bars per hidden layout."""
    import matplotlib.pyplot as plt

    speed = training["speed"]
    fig, ax = plt.subplots(figsize=(7, 2.8))
    y = np.arange(len(speed))
    ax.barh(y - 0.2, [s["sequential"] for s in speed.values()], 0.4, label="torch, one after another")
    ax.barh(y + 0.2, [s["batched"] for s in speed.values()], 0.4, label="compiled population")
    ax.set_yticks(y, [f"hidden {h}" for h in speed])
    ax.invert_yaxis()
    ax.set_xlabel(f"seconds to train {training['members']} networks x {training['epochs']} epochs")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


# --- mistakes, live ------------------------------------------------------------------------------

def mistakes(robot) -> tuple:
    """The mistakes a new user makes most, each with robocal's answer.

    Returns ``((header, rows), values)``: the table of mistakes and answers, and
    the glue values ``mistake_messages`` and ``duplicate_warning``.
    """
    true = robot.with_errors(robocal.random_errors(robot, rng=1))
    data = robocal.make_dataset(robot, true, 30, rng=2)
    q, measured = data.q, data.measured_position
    q_nan = q.copy()
    q_nan[4, 2] = np.nan
    calls = {"positions in metres": lambda: robocal.calibrate(robot, q, measured / 1000),
             "measured positions transposed": lambda: robocal.calibrate(robot, q, measured.T),
             "a misspelt method": lambda: robocal.calibrate(robot, q, measured, method="levenberg"),
             "joints in degrees": lambda: robocal.calibrate(robot, np.rad2deg(q), measured),
             "a NaN in the joints": lambda: robocal.calibrate(robot, q_nan, measured)}
    rows, messages = [], []
    for what, call in calls.items():
        try:
            call()
        except ValueError as err:
            rows.append([what, "ValueError", str(err)])
            messages.append(str(err))
        else:
            raise AssertionError(f"{what}: no error")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = robocal.calibrate(robot, np.vstack([q, q[:2]]), np.vstack([measured, measured[:2]]))
    rows.append(["two poses measured twice", caught[0].category.__name__,
                 f"{caught[0].message} (the calibration still runs: training MSE {res.train_mse:.1e} mm²)"])
    rows = [[w, k, " ".join(m.split()).replace("|", "\\|")] for w, k, m in rows]
    return ((["mistake", "answer", "message"], rows),
            {"mistake_messages": messages, "duplicate_warning": str(caught[0].message)})
