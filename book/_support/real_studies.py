"""Chapter 7b's studies on the real UR10 data: density, sessions, new set-ups, chosen poses.

The experiments are :mod:`_support.real_data`'s (density and validation studies) and
robocal's public API; this module runs them the way the chapter does and returns
what its page shows: tables as ``(header, rows)``, figures, and the values the
chapter glues (``dict``, keys ``b7_*``). Without the data the chapter glues
:func:`values_without_data`. Units: millimetres and radians.

Examples
--------
>>> reach_text(float("nan"), [30, 100], 100)
'more than the 100 poses tried'
>>> reach_text(30.0, [30, 100], 100), reach_text(412.3, [30, 100, 1000], 1000)
('at most 30 poses', 'about 412 poses')
>>> selection_verdict([True, True], 2, 2)
'beat every random draw at every size'
>>> print(selection_verdict([False, False], 1, 2))
beat the random draws' mean at 1 of 2 sizes only
>>> values_without_data()["b7_stop_sentence"], str(values_without_data()["b7_lm_best"])
('not run (no data)', 'nan')
"""
from __future__ import annotations

import json
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import robocal

from . import real_data
from . import ur10 as _ur10

#: the page's note when the data is absent (chapter 7's)
NO_DATA = _ur10.NO_DATA
#: the four series of the data
load_all = _ur10.load_all
#: the models as the page names them
NAMES = {"frames": "frames only", "lm": "LM", "maps": "joint maps", "hybrid": "hybrid"}
#: numbers the chapter publishes with the data; NaN without it
KEYS = ("b7_floor_lo", "b7_floor_hi", "b7_n_test", "b7_n_pool", "b7_size_max", "b7_seconds_density",
        "b7_frames_best", "b7_lm_best", "b7_maps_best", "b7_hybrid_best", "b7_lm_over_frames",
        "b7_maps_best_over_floor", "b7_hybrid_minus_lm_small", "b7_size_min", "b7_hybrid_max_size",
        "b7_c_sessions", "b7_c_n_used", "b7_c_t1", "b7_c_t2", "b7_c_t3", "b7_c_n1", "b7_c_n2", "b7_c_n3",
        "b7_c_blocked_maps", "b7_c_random_maps", "b7_c_blocked_lm", "b7_c_random_lm", "b7_c_blocked_hybrid",
        "b7_c_random_hybrid", "b7_c_h_min", "b7_c_h_max", "b7_c_n_edge", "b7_c_limit_min",
        "b7_c_blocked_over_random", "b7_seconds_validation", "b7_x_base_lm_mean", "b7_x_frames_lm_mean",
        "b7_x_base_hybrid_mean", "b7_x_frames_hybrid_mean", "b7_x_inside_share_min",
        "b7_x_inside_share_max", "b7_x_own_mean", "b7_x_gain_inside", "b7_x_gain_outside", "b7_sel_wins",
        "b7_sel_n_sizes", "b7_sel_best_gain", "b7_sel_worst_gain", "b7_seconds_selection", "b7_final_mean",
        "b7_final_p90", "b7_final_max", "b7_final_rms", "b7_final_same", "b7_conv_best_epoch", "b7_conv_size")
#: sentences the chapter publishes with the data; "not run (no data)" without it
TEXT_KEYS = ("b7_stop_sentence", "b7_reach_sentence", "b7_x_warning", "b7_sel_verdict", "b7_reach_text_maps_2",
             "b7_reach_text_hybrid_1", "b7_reach_text_lm_2", "b7_c_range_verdict", "b7_c_blocked_verdict",
             "b7_x_tool_verdict", "b7_x_own_verdict", "b7_density_verdict", "b7_small_verdict",
             "b7_c_edge_sentence", "b7_conv_stop")


def values_without_data() -> dict:
    """Every key of :data:`KEYS` as NaN and of :data:`TEXT_KEYS` as "not run (no data)"."""
    return {**{k: float("nan") for k in KEYS}, **{k: "not run (no data)" for k in TEXT_KEYS}}


# --------------------------------------------------------------------------- 1. density

@dataclass
class DensityRun:
    """The density study of series A with what the chapter shows beside it."""

    study: real_data.PoseDensityStudy
    sizes: list
    test: np.ndarray
    pool: np.ndarray
    floor: tuple
    seconds: float


def noise_floor(data: dict) -> tuple:
    """``(lo, hi)``: the smallest and largest median |σ| of the tracker over series B-D (mm)."""
    sigma = [float(np.median(np.linalg.norm(data[s].position_std, axis=1))) for s in "BCD"]
    return min(sigma), max(sigma)


def density_study(robot, data: dict, sizes, seeds, n_test: int, hybrid_max_size: int, net: dict) -> DensityRun:
    """:func:`real_data.pose_density_study` on series A: ``n_test`` fixed random test poses
    (``default_rng(2020)``), training poses drawn from the rest (the pool)."""
    A = data["A"]
    order = np.random.default_rng(2020).permutation(len(A))
    test, pool = np.sort(order[:n_test]), np.sort(order[n_test:])
    sizes = [n for n in sizes if n <= len(pool)]
    t0 = time.perf_counter()
    study = real_data.pose_density_study(robot, A.q, A.measured_position, sizes, test, pool, seeds=seeds,
                                         hybrid_options=net, max_sizes={"hybrid": hybrid_max_size})
    return DensityRun(study, sizes, test, pool, noise_floor(data), time.perf_counter() - t0)


def reach_text(n: float, sizes, top: int) -> str:
    """Words for :meth:`PoseDensityStudy.poses_to_reach`'s ``n`` (NaN: not reached up to ``top``)."""
    if not np.isfinite(n):
        return f"more than the {top:,} poses tried"
    if n == sizes[0]:
        return f"at most {sizes[0]} poses"
    return f"about {n:,.0f} poses"


def _reach(run: DensityRun, model: str, level: float) -> str:
    st = run.study
    top = max(s for s, v in zip(run.sizes, st.curve(model)) if np.isfinite(v))
    return reach_text(st.poses_to_reach(model, level), run.sizes, top)


def density_table(run: DensityRun) -> tuple:
    """``(header, rows)``: held-out mean and p90 distance per model and size, seed mean (min–max)."""
    rows = []
    for model in run.study.models:
        for stat in ("mean", "p90"):
            cells = ["—" if not np.isfinite(r).all() else
                     f"{r.mean():.3f}" + (f" ({r.min():.3f}–{r.max():.3f})" if len(r) > 1 else "")
                     for r in run.study.values(model, stat)]
            rows.append([f"{NAMES[model]}, {stat}", *cells])
    return ["held-out distance (mm)", *(f"{n:,}" for n in run.sizes)], rows


def stops_table(run: DensityRun) -> tuple:
    """``(header, rows)``: where each model stops improving, its best mean, and the poses it
    needs for a mean of 0.2 and 0.1 mm."""
    st = run.study
    rows = [[NAMES[m], f"{st.stops_improving(m):,}", f"{np.nanmin(st.curve(m)):.3f}", _reach(run, m, 0.2),
             _reach(run, m, 0.1)] for m in st.models]
    return ["model", "stops improving at (poses)", "best mean (mm)", "mean 0.2 mm takes", "mean 0.1 mm takes"], rows


def density_values(run: DensityRun, hybrid_max_size: int) -> dict:
    """The curves, the best values, where each model stops and the sentences that follow."""
    st, sizes = run.study, run.sizes
    out = {"b7_floor_lo": run.floor[0], "b7_floor_hi": run.floor[1], "b7_seconds_density": run.seconds,
           "b7_n_test": float(len(run.test)), "b7_n_pool": float(len(run.pool)), "b7_size_max": float(max(sizes)),
           "b7_hybrid_max_size": float(min(hybrid_max_size, max(sizes))), "b7_density_sizes": list(sizes),
           "b7_size_min": float(sizes[0])}
    for m in st.models:
        out[f"b7_curve_{m}_mean"] = st.curve(m, "mean").tolist()
        out[f"b7_curve_{m}_p90"] = st.curve(m, "p90").tolist()
        out[f"b7_{m}_best"] = float(np.nanmin(st.curve(m)))
        out[f"b7_stop_{m}"] = st.stops_improving(m)
        for level in (0.2, 0.1):
            out[f"b7_reach_{m}_{int(level * 10)}"] = st.poses_to_reach(m, level)
    out["b7_stop_sentence"] = "; ".join(f"{NAMES[m]} at {st.stops_improving(m):,} poses (mean "
                                        f"{np.nanmin(st.curve(m)):.3f} mm at best)" for m in st.models)
    out["b7_reach_sentence"] = "; ".join(f"{NAMES[m]}: 0.2 mm {_reach(run, m, 0.2)}, 0.1 mm {_reach(run, m, 0.1)}"
                                         for m in st.models)
    for m, level in (("maps", 0.2), ("hybrid", 0.1), ("lm", 0.2)):
        out[f"b7_reach_text_{m}_{int(level * 10)}"] = _reach(run, m, level)
    out.update(b7_lm_over_frames=float(np.nanmin(st.curve("frames")) / np.nanmin(st.curve("lm"))),
               b7_maps_best_over_floor=float(np.nanmin(st.curve("maps")) / run.floor[1]),
               b7_hybrid_minus_lm_small=float(st.curve("hybrid")[0] - st.curve("lm")[0]))
    out["b7_small_verdict"] = (
        "with so few poses, what the network learns does not carry over to new poses and the hybrid loses "
        "to its own geometric stage" if st.curve("hybrid")[0] > st.curve("lm")[0] else
        "even there the hybrid does not lose to its geometric stage")
    lm_stop, maps_stop = st.stops_improving("lm"), st.stops_improving("maps")
    out["b7_density_verdict"] = (f"LM stops improving at {lm_stop:,} poses and the joint maps at {maps_stop:,}: "
                                 + ("the flexible model needs more data before it saturates" if maps_stop > lm_stop
                                    else "the flexible model saturates no later than the geometric one"))
    return out


def plot_density(run: DensityRun):
    """Mean and p90 held-out distance against the training poses, seeds as bands, the tracker's
    noise as a grey band; the legend below the panels."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.6))
    for ax, stat in zip(axes, ("mean", "p90")):
        for i, model in enumerate(run.study.models):
            v = run.study.values(model, stat)
            ok = np.isfinite(v).all(axis=1)
            s = np.array(run.sizes)[ok]
            ax.loglog(s, v[ok].mean(axis=1), "o-", color=f"C{i}", label=NAMES[model])
            ax.fill_between(s, v[ok].min(axis=1), v[ok].max(axis=1), color=f"C{i}", alpha=0.2)
        ax.axhspan(*run.floor, color="grey", alpha=0.3, label="tracker noise (B-D)")
        for level in (0.2, 0.1):
            ax.axhline(level, color="k", lw=0.6, ls=":")
        ax.set(xlabel="training poses", ylabel=f"held-out {stat} distance (mm)",
               title=f"series A, {len(run.test)} fixed test poses ({stat})")
    fig.legend(*axes[0].get_legend_handles_labels(), fontsize=11, loc="lower center", ncol=5)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig


def convergence_check(robot, data: dict, run: DensityRun, hybrid_max_size: int, net: dict, seed: int) -> dict:
    """A hybrid trained like the study's at its largest hybrid size (seed ``seed``'s draw): its
    network's stop reason and best epoch, to tell a converged network from a capped one."""
    A = data["A"]
    n = max(s for s in run.sizes if s <= hybrid_max_size)
    rows = np.random.default_rng(seed).permutation(run.pool)[:n]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", robocal.calibration.JointRangeWarning)
        conv = robocal.calibrate(robot, A.q[rows], A.measured_position[rows], method="hybrid", rng=seed,
                                 base="estimate", tool="estimate", **net)
    return {"b7_conv_size": float(n), "b7_conv_stop": conv.network.info["stop_reason"],
            "b7_conv_best_epoch": float(conv.network.info["best_epoch"])}


# --------------------------------------------------------------------------- 2. sessions

@dataclass
class SeriesC:
    """The poses of series C used in section 2 (file order kept) and their sessions."""

    used: np.ndarray
    q: np.ndarray
    measured: np.ndarray
    temperature: np.ndarray
    sessions: np.ndarray


def series_c(data: dict, share: float) -> SeriesC:
    """A random ``share`` of series C (``default_rng(5)``, file order kept), with the sessions
    :func:`real_data.plateau_sessions` finds in its temperature log."""
    C = data["C"]
    used = np.sort(np.random.default_rng(5).choice(len(C), int(round(share * len(C))), replace=False))
    t = C.temperature[used]
    return SeriesC(used, C.q[used], C.measured_position[used], t, real_data.plateau_sessions(t))


def session_values(c: SeriesC) -> dict:
    """The sessions' count, sizes and median temperatures (°C)."""
    n = int(c.sessions.max() + 1)
    out = {"b7_c_n_used": float(len(c.used)), "b7_c_sessions": float(n)}
    for k in range(min(n, 3)):
        out[f"b7_c_t{k + 1}"] = float(np.median(c.temperature[c.sessions == k]))
        out[f"b7_c_n{k + 1}"] = float(np.sum(c.sessions == k))
    return out


def plot_sessions(c: SeriesC):
    """Series C's temperature against the file order, one colour per session; legend outside."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 2.8))
    for k in range(int(c.sessions.max() + 1)):
        rows = np.flatnonzero(c.sessions == k)
        ax.plot(c.used[rows], c.temperature[rows], ".", ms=2,
                label=f"session {k + 1}: {len(rows)} poses, {np.median(c.temperature[rows]):.2f} °C")
    ax.set(xlabel="pose (file order)", ylabel="temperature (°C)", title="series C")
    ax.legend(fontsize=11, loc="upper left", bbox_to_anchor=(1.02, 1), markerscale=4)
    fig.tight_layout()
    return fig


def c_splits(c: SeriesC, n_random: int) -> dict:
    """Outer splits: each session left out in turn, then ``n_random`` random 80/20 splits
    (``default_rng(100 + k)``)."""
    splits = {f"session {k + 1} left out": s for k, s in enumerate(real_data.blocked_splits(c.sessions))}
    for k in range(n_random):
        perm = np.random.default_rng(100 + k).permutation(len(c.used))
        n_te = len(c.used) // 5
        splits[f"random {k + 1}"] = (np.sort(perm[n_te:]), np.sort(perm[:n_te]))
    return splits


def validation(robot, c: SeriesC, splits: dict, folds: int, net: dict) -> tuple:
    """``(results, seconds)`` of :func:`real_data.validation_study` on the splits, hybrids kept."""
    t0 = time.perf_counter()
    results = real_data.validation_study(robot, c.q, c.measured, splits, folds=folds, hybrid_options=net, rng=0,
                                         keep_results=True)
    return results, time.perf_counter() - t0


def validation_table(results: list) -> tuple:
    """``(header, rows)``: per outer split, the harmonics tried and chosen, and every model's
    held-out mean / p90 distance (mm)."""
    rows = []
    for r in results:
        c = r.choice
        rows.append([r.name, f"{r.n_train} / {r.n_test}", f"{c.candidates[1]}–{c.candidates[-1]} (limit {c.limit})",
                     f"{c.chosen}{' (edge)' if c.at_edge else ''}",
                     *(f"{r.reports[m].mean:.3f} / {r.reports[m].p90:.3f}" for m in real_data.MODELS)])
    return ["outer split", "train / test poses", "harmonics tried", "chosen",
            *(f"{NAMES[m]}: mean / p90 (mm)" for m in real_data.MODELS)], rows


def _groups(results: list) -> dict:
    return {"blocked": [r for r in results if r.name.startswith("session")],
            "random": [r for r in results if r.name.startswith("random")]}


def blocked_table(results: list) -> tuple:
    """``(header, rows)``: mean held-out distance of LM, maps and hybrid, blocked against random."""
    g = _groups(results)
    rows = [[NAMES[m], *(f"{np.mean([r.reports[m].mean for r in g[k]]):.3f}" if g[k] else "—"
                         for k in ("blocked", "random"))] for m in ("lm", "maps", "hybrid")]
    return ["model", "session left out (mean, mm)", "random split (mean, mm)"], rows


def validation_values(results: list, seconds: float) -> dict:
    """The choices of harmonics, the blocked and random means and the sentences that follow."""
    g = _groups(results)
    out = {"b7_seconds_validation": seconds}
    for name, group in g.items():
        for m in ("lm", "maps", "hybrid"):
            out[f"b7_c_{name}_{m}"] = float(np.mean([r.reports[m].mean for r in group]))
    chosen = [r.choice.chosen for r in results]
    n_edge = sum(r.choice.at_edge for r in results)
    ratio = float(np.mean([r.reports["maps"].mean for r in g["blocked"]])
                  / np.mean([r.reports["maps"].mean for r in g["random"]]))
    out.update(b7_c_chosen=chosen, b7_c_at_edge=[bool(r.choice.at_edge) for r in results],
               b7_c_h_min=float(min(chosen)), b7_c_h_max=float(max(chosen)), b7_c_n_edge=float(n_edge),
               b7_c_edge_below_limit=float(sum(r.choice.at_edge and r.choice.chosen < r.choice.limit
                                               for r in results)),
               b7_c_limit_min=float(min(r.choice.limit for r in results)), b7_c_blocked_over_random=ratio)
    out["b7_c_edge_sentence"] = (
        "No choice is the largest candidate tried: in every split the inner curve turned inside the widened range"
        if n_edge == 0 else f"In {n_edge} of the {len(results)} splits the choice is still the largest candidate "
        "tried, where the widening reached its limit")
    out["b7_c_range_verdict"] = (
        "every choice lies above the default range's top of 32, so the widening was needed"
        if min(chosen) > max(robocal.calibration.joint_maps.CANDIDATES) else
        "some choices lie inside the default range (up to 32)")
    out["b7_c_blocked_verdict"] = ("a random split flatters the joint maps by more than 5 %" if ratio > 1.05 else
                                   "a random split hardly flatters the joint maps here (less than 5 %)")
    return out


def plot_harmonics(results: list):
    """Each split's inner validation curve against the harmonics, its choice starred; legend outside."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.8))
    for i, r in enumerate(results):
        c = r.choice
        ax.plot(c.candidates, c.curve, "o-", color=f"C{i}", ms=3, label=r.name)
        ax.plot([c.chosen], [c.curve[list(c.candidates).index(c.chosen)]], "*", ms=12, color=f"C{i}")
    ax.set(xlabel="harmonics H (0: no map)", ylabel="inner validation mean (mm)", yscale="log",
           title="choosing the harmonics inside each training block (★ chosen)")
    ax.legend(fontsize=11, loc="upper left", bbox_to_anchor=(1.02, 1))
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------- 3. new set-ups

def cross_series(robot, data: dict, hybrid_C, register_n: int) -> tuple:
    """``(cross, first_warning)``: the calibration of C (LM and hybrid) moved to A, B and D by
    ``reregister_base`` (6 numbers) and ``reregister_frames`` (9) on ``register_n`` random poses
    (``default_rng(7)``), held-out mean distance overall, inside and outside C's joint range."""
    jmap = hybrid_C.joint_map
    cross, messages = {}, []
    with warnings.catch_warnings():   # repeated poses of B and D count once; the note says no more
        warnings.filterwarnings("ignore", message="q: .* duplicated poses")
        for s in "ABD":
            row, caught = _cross_one(robot, data[s], hybrid_C, jmap, register_n)
            messages += caught
            cross[s] = row
    return cross, (messages[0] if messages else "no warning")


def _cross_one(robot, e, hybrid_C, jmap, register_n: int) -> tuple:
    """One series of :func:`cross_series`: its row and the joint-range warnings' messages."""
    perm = np.random.default_rng(7).permutation(len(e))
    reg, held = perm[:register_n], perm[register_n:]
    own = robocal.calibrate(robot, e.q[held], e.measured_position[held], method="frames",
                            base="estimate", tool="estimate")
    inside = (~jmap.outside_range(e.q[held]).any(axis=1) if jmap is not None else np.ones(len(held), bool))
    row = {"own": own.report(e.q[held], e.measured_position[held]).mean, "inside": float(inside.mean()),
           "n_inside": int(inside.sum())}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", robocal.calibration.JointRangeWarning)
        for name, model in (("lm", hybrid_C.parametric), ("hybrid", hybrid_C)):
            for how, move in (("base", robocal.calibration.reregister_base),
                              ("frames", robocal.calibration.reregister_frames)):
                moved = move(model, e.q[reg], e.measured_position[reg])
                d = np.linalg.norm(moved.predict(e.q[held]) - e.measured_position[held], axis=1)
                row[f"{how}_{name}"] = float(d.mean())
                row[f"{how}_{name}_in"] = float(d[inside].mean()) if inside.any() else np.nan
                row[f"{how}_{name}_out"] = float(d[~inside].mean()) if (~inside).any() else np.nan
    return row, [str(w.message) for w in caught if issubclass(w.category, robocal.calibration.JointRangeWarning)]


def cross_table(cross: dict) -> tuple:
    """``(header, rows)``: held-out mean distance per series and registration, and the share of
    poses inside C's joint range."""
    header = ["series", "own frames, nominal geometry", "LM of C, base only (6)", "LM of C, base + tool (9)",
              "hybrid of C, base only (6)", "hybrid of C, base + tool (9)", "poses inside C's joint range"]
    rows = [[s, *(f"{c[k]:.3f}" for k in ("own", "base_lm", "frames_lm", "base_hybrid", "frames_hybrid")),
             f"{100 * c['inside']:.0f} % ({c['n_inside']})"] for s, c in cross.items()]
    return header, rows


def cross_values(cross: dict, warning: str) -> dict:
    """Means over the series, the shares inside C's range, the maps' gain inside and outside it
    over LM (both with 9 parameters) and the sentences that follow."""
    cs = list(cross.values())
    out = {f"b7_x_{k}_mean": float(np.mean([c[k] for c in cs]))
           for k in ("base_lm", "frames_lm", "base_hybrid", "frames_hybrid", "own")}
    out.update(b7_x_inside_share_min=float(100 * min(c["inside"] for c in cs)),
               b7_x_inside_share_max=float(100 * max(c["inside"] for c in cs)))
    for where in ("in", "out"):
        gain = [c[f"frames_lm_{where}"] - c[f"frames_hybrid_{where}"] for c in cs
                if np.isfinite(c[f"frames_hybrid_{where}"])]
        out[f"b7_x_gain_{where}side"] = float(np.mean(gain)) if gain else float("nan")
    b_lm, f_lm = out["b7_x_base_lm_mean"], out["b7_x_frames_lm_mean"]
    out["b7_x_tool_verdict"] = (
        "re-registering the tool recovers a good part of the loss (more than 0.05 mm)" if f_lm < b_lm - 0.05 else
        "re-registering the tool as well changes little (less than 0.05 mm): a re-mounted probe is not what "
        "keeps the calibration of C from transferring")
    out["b7_x_own_verdict"] = ("still worse than" if min(f_lm, out["b7_x_frames_hybrid_mean"]) > out["b7_x_own_mean"]
                               else "better than")
    out["b7_x_warning"] = warning
    out["b7_x_cross"] = {s: {k: round(float(v), 4) for k, v in c.items()} for s, c in cross.items()}
    return out


def plot_joint_ranges(data: dict, jmap):
    """Each series' range of every joint, and the range C's joint maps were fitted on (grey)."""
    import matplotlib.pyplot as plt

    lo, hi = jmap.joint_range
    fig, axes = plt.subplots(2, 3, figsize=(10.5, 5.6), sharey=True)
    for j, ax in enumerate(axes.ravel()):
        for i, s in enumerate("ABCD"):
            q = data[s].q[:, j]
            ax.plot([np.degrees(q.min()), np.degrees(q.max())], [i, i], lw=6, color=f"C{i}")
        ax.axvspan(np.degrees(lo[j]), np.degrees(hi[j]), color="grey", alpha=0.25)
        ax.set(title=f"joint {j + 1}", xlabel="deg")
    for ax in axes[:, 0]:
        ax.set_yticks(range(4), [f"series {s}" for s in "ABCD"])
    fig.suptitle("joint ranges of the series; grey: the range C's joint maps were fitted on\n"
                 "(the range check compares angles modulo a turn)")
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------- 4. chosen poses

def selection_study(robot, data: dict, run: DensityRun, sizes, n_candidates: int, n_random: int) -> tuple:
    """``(selection, seconds)``: D-optimal poses (``select_poses``) against ``n_random`` random
    subsets of the same ``n_candidates`` candidates of series A's pool, each calibrated by LM
    with frames estimated and scored on the density study's test poses; with the D criterion
    of every set on the candidates' scale."""
    A = data["A"]
    t0 = time.perf_counter()
    cand = np.sort(np.random.default_rng(11).choice(run.pool, n_candidates, replace=False))

    def held_out_mean(rows):
        res = robocal.calibrate(robot, A.q[rows], A.measured_position[rows], method="lm",
                                base="estimate", tool="estimate")
        return res.report(A.q[run.test], A.measured_position[run.test]).mean

    free = robocal.identifiability(robot, A.q[cand]).free
    J = robocal.kinematics.position_jacobian(robot, A.q[cand])[..., free]
    scale = np.sqrt(np.einsum("nkp,nkp->p", J, J))

    def d_value(rows):
        return robocal.calibration.observability(robot, A.q[rows], "D", free=free, scale=scale)

    selection = {}
    for n in sizes:
        chosen = cand[robocal.calibration.select_poses(robot, A.q[cand], n)]
        draws = [np.random.default_rng(1000 + k).choice(cand, n, replace=False) for k in range(n_random)]
        selection[n] = {"selected": held_out_mean(chosen), "random": [held_out_mean(r) for r in draws],
                        "D_sel": d_value(chosen), "D_rand": float(np.mean([d_value(r) for r in draws]))}
    return selection, time.perf_counter() - t0


def selection_table(selection: dict) -> tuple:
    """``(header, rows)``: per size, the D-optimal set's and the random sets' held-out mean and
    the D criterion of both."""
    rows = []
    for n, v in selection.items():
        r = np.array(v["random"])
        rows.append([n, f"{v['selected']:.3f}", f"{r.mean():.3f} ({r.min():.3f}–{r.max():.3f})",
                     f"{v['D_sel']:.2f} / {v['D_rand']:.2f}"])
    return ["poses", "D-optimal: held-out mean (mm)", "random: mean (min–max) (mm)",
            "D criterion (candidates' scale), selected / random mean"], rows


def selection_verdict(beats_all: list, wins: int, n_sizes: int) -> str:
    """Words for how the D-optimal sets fared against the random ones."""
    if all(beats_all):
        return "beat every random draw at every size"
    if wins == n_sizes:
        return "beat the random draws' mean at every size"
    if wins == 0:
        return "do not beat random poses: they do worse than the random draws' mean at every size"
    return f"beat the random draws' mean at {wins} of {n_sizes} sizes only"


def selection_values(selection: dict, seconds: float) -> dict:
    """Wins against the random mean, the gains (random mean minus selected, mm) and the verdict."""
    wins = sum(v["selected"] < np.mean(v["random"]) for v in selection.values())
    gains = [np.mean(v["random"]) - v["selected"] for v in selection.values()]
    return {"b7_sel_wins": float(wins), "b7_sel_n_sizes": float(len(selection)),
            "b7_sel_best_gain": float(max(gains)), "b7_sel_worst_gain": float(min(gains)),
            "b7_seconds_selection": seconds,
            "b7_sel": {int(n): {"selected": v["selected"], "random_mean": float(np.mean(v["random"])),
                                "random_min": float(np.min(v["random"]))} for n, v in selection.items()},
            "b7_sel_verdict": selection_verdict([v["selected"] < np.min(v["random"]) for v in selection.values()],
                                                wins, len(selection))}


# --------------------------------------------------------------------------- 5. the report

def saved_report(result, q, measured, split: tuple, name: str) -> tuple:
    """``(report, lines, values)``: the accuracy report of ``result`` on the split's test poses,
    saved with the result (``robocal.save_result``, ``data=`` the report) into a temporary
    folder, loaded back and reported again; ``values["b7_final_same"]`` is 1.0 when the reloaded
    model gives the same report and the stored summary carries it."""
    with warnings.catch_warnings():   # test poses beyond C's joint range: section 3 counts them
        warnings.simplefilter("ignore", robocal.calibration.JointRangeWarning)
        return _saved_report(result, q, measured, split, name)


def _saved_report(result, q, measured, split: tuple, name: str) -> tuple:
    train, test = split
    report = result.report(q[test], measured[test])
    with tempfile.TemporaryDirectory() as tmp:
        path = robocal.save_result(result, Path(tmp) / "ur10_series_C_hybrid.json",
                                   data={"series": "C", "split": name, "n_train": int(len(train)),
                                         "n_test": int(len(test)), "test_report_mm": report.as_dict()})
        size_kb = path.stat().st_size / 1024
        loaded = robocal.load_result(path)
        stored = json.loads(path.read_text())["summary"]["data"]["test_report_mm"]
    again = loaded.report(q[test], measured[test])
    same = bool(np.allclose(list(again.as_dict().values())[1:5], list(report.as_dict().values())[1:5], rtol=0,
                            atol=1e-12) and abs(stored["mean"] - report.mean) < 1e-12 and again.n == report.n)
    lines = [*report.lines("hybrid of series C, held-out poses"),
             f"saved {size_kb:.0f} kB; loaded model's report equals the original: {same}; stored summary: mean "
             f"{stored['mean']:.4f}, p90 {stored['p90']:.4f} mm; joint range kept: "
             f"{loaded.joint_map.joint_range is not None}"]
    values = {f"b7_final_{k}": float(getattr(report, k)) for k in ("mean", "p90", "max", "rms")}
    values["b7_final_same"] = float(same)
    return report, lines, values
