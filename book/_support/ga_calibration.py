"""Chapter 3's experiments: Table 1's data sets, robocal's GA beside LM and DE, the unit hypotheses.

Every experiment of the chapter is one function here that returns its results;
the tables come back as ``(header, rows)`` for :func:`_support.show_table`, the
figures as matplotlib figures, and the numbers the chapter publishes as a
``{glue key: value}`` mapping for :func:`_support.glue_all`. The paper's own GA
(its runs, its sweep table and figure) lives in :mod:`_support.paper_ga`.

Examples
--------
>>> paper_ga_caps(None, 10000)
{1000: 1641, 100: 4451, 10: 10000}
>>> paper_ga_caps({"10": 1500, "100": 400}, 10000)
{10: 1500, 100: 400}
>>> reached_text(None, 400), reached_text(12, 400)
('not reached within 400', '12')
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import robocal
from robocal import paper

from . import paper_ga

AXIS, POSE, RMS = robocal.data.MSE_READINGS       # "per-axis mm^2", "per-pose mm^2", "RMS mm"
#: the unit readings of "MSE ... [mm]" as short glue-key parts
SHORT = {AXIS: "axis", POSE: "pose", RMS: "rms"}
PAPER_MSE = dict(paper.TABLE1_AFTER)          # Table 1, "MSE after optimization [mm]"
PAPER_BEFORE = dict(paper.TABLE1_BEFORE)      # Table 1, "MSE before optimization [mm]"
#: the chapter's unit reading wherever it sets a number beside the paper's
TABLE1_READING = ("per-axis mm² (mean over test poses and x, y, z of the squared position error, "
                  "noise-free test positions; a hypothesis, see chapter 3)")
#: the noise settings of the unit hypotheses: label -> (short key, training sd, test sd) in mm
NOISE_SETTINGS = {"training 0.018 mm, test noise-free": ("train", paper.TRACKER_ERROR_MM, 0.0),
                  "training and test 0.018 mm": ("both", paper.TRACKER_ERROR_MM, paper.TRACKER_ERROR_MM),
                  "noise-free": ("none", 0.0, 0.0)}
#: the step-and-encoding variants of robocal's GA: label -> (glue-key part, options of calibrate)
VARIANTS = {"table errors, fixed decaying step": ("decay", dict(encoding="raw", adapt="decay", decay=0.999)),
            "table errors, adaptive step": ("raw", dict(encoding="raw")),
            "identifiable coordinates, adaptive step": ("ident", {})}


def paper_ga_caps(caps, cap: int) -> dict:
    """Generation caps of the paper's GA per size: ``caps`` (keys may be text), or Table 1's at most ``cap``."""
    if caps is None:
        caps = {n: min(g, cap) for n, g in paper.TABLE1_GENERATIONS.items()}
    out = {int(k): int(v) for k, v in caps.items()}
    bad = {n: g for n, g in out.items() if g < 1}
    if bad:
        raise ValueError(f"paper_ga_generations: expected caps of at least 1 generation, got {bad}")
    return out


def reached_text(generation, cap) -> str:
    """A generation count as text, or ``"not reached within <cap>"`` for None."""
    return f"{generation}" if generation is not None else f"not reached within {cap}"


def _neg(value):
    return -1 if value is None else value


# --- Table 1's data sets ----------------------------------------------------------------------------

@dataclass
class Sets:
    """The chapter's data: training sets scaled to the paper's before row, their robots, the test poses.

    ``scaled[reading, n]`` is ``make_scaled_dataset``'s ``(data, true robot, scale)``; the
    chapter's own sets are the per-axis ones (``train``, ``trues``), scored on ``q_test``
    against ``truth[n]``, the noise-free positions of robot ``n``.
    """

    robot: object
    true_errors: np.ndarray
    q_test: np.ndarray
    sizes: list
    scaled: dict
    train: dict = field(init=False)
    trues: dict = field(init=False)
    truth: dict = field(init=False)

    def __post_init__(self):
        self.train = {n: self.scaled[AXIS, n][0] for n in self.sizes}
        self.trues = {n: self.scaled[AXIS, n][1] for n in self.sizes}
        self.truth = {n: self.trues[n].fk(self.q_test)[:, :3, 3] for n in self.sizes}

    def test_errors(self, positions, n) -> dict:
        """Error measures of model ``positions`` at the test poses against robot ``n``'s truth."""
        return robocal.position_errors(positions, self.truth[n])

    def before_test(self, n) -> dict:
        """Error measures of the nominal model at the test poses against robot ``n``."""
        return self.test_errors(self.robot.fk(self.q_test)[:, :3, 3], n)


def scaled_sets(robot, true_errors, sizes, q_test, data_seed: int) -> Sets:
    """Chapter 2's error table scaled, per size and unit reading, to the paper's before row.

    One draw of poses and 0.018 mm tracker noise per size (``rng=data_seed + n``), the same
    for every reading; only the size of the errors changes.
    """
    scaled = {(r, n): robocal.data.make_scaled_dataset(robot, true_errors, n, PAPER_BEFORE[n], r,
                                                       rng=data_seed + n)
              for r in SHORT for n in sizes}
    return Sets(robot, np.asarray(true_errors), np.asarray(q_test), list(sizes), scaled)


def scale_table(sets: Sets) -> tuple:
    """``((header, rows), values)``: the scale and the training before value per reading and size."""
    header = ['reading of "MSE ... [mm]"', *(f"{n} poses: scale (before)" for n in sets.sizes)]
    rows, values = [], {}
    for r, key in SHORT.items():
        cells = []
        for n in sets.sizes:
            d, _, s = sets.scaled[r, n]
            b = robocal.data.error_measure(d.error, r)
            cells.append(f"×{s:.3f} ({b:.6g})")
            values.update({f"t1_scale_{key}_{n}": s, f"t1_before_{key}_{n}": b,
                           f"t1_before_relerr_{key}_{n}": abs(b / PAPER_BEFORE[n] - 1)})
        rows.append([r, *cells])
    for n in sets.sizes:
        values[f"ga_train_before_mse_axis_{n}"] = robocal.data.error_measure(sets.train[n].error, AXIS)
        values[f"ga_test_before_mse_axis_{n}"] = sets.before_test(n)["mse_axis"]
    before = sets.before_test(max(sets.sizes))
    values.update(ga_before_mse_axis=before["mse_axis"], ga_before_rms=before["rms"],
                  ga_n_test=len(sets.q_test))
    return (header, rows), values


# --- robocal's GA, Levenberg-Marquardt and differential evolution -----------------------------------

def run_methods(sets: Sets, population: int, generations: int, de_maxiter: int, seed: int,
                progress: bool = True) -> dict:
    """``{n: {"ga": result, "lm": result, "de": result}}``: the three calibrations of each training set.

    The test poses are passed as validation data: they are recorded every generation
    (Fig. 5) and stop nothing.
    """
    sizes = sets.sizes
    if progress:
        from tqdm.auto import tqdm
        sizes = tqdm(sizes, desc="training sets")
    robot, out = sets.robot, {}
    for n in sizes:
        d, val = sets.train[n], dict(q_val=sets.q_test, measured_val=sets.truth[n])
        out[n] = {"ga": robocal.calibrate(robot, d.q, d.measured_position, method="ga", rng=seed,
                                          population=population, generations=generations, **val),
                  "lm": robocal.calibrate(robot, d.q, d.measured_position, method="lm", **val),
                  "de": robocal.calibrate(robot, d.q, d.measured_position, method="de", rng=seed,
                                          maxiter=de_maxiter, **val)}
    return out


def _time_to_paper(res, n):
    # seconds until the test MSE per axis first reached the paper's value (None: never)
    hit = np.flatnonzero(res.history["val_mse"] / 3 <= PAPER_MSE[n])
    return float(res.history["seconds"][hit[0]]) if hit.size else None


def _de_stop(res):
    # differential evolution stops on its own tolerance or on our generation cap (never on time)
    return "maxiter" if "maximum number of iterations" in res.info.get("message", "").lower() else "converged"


def method_summary(sets: Sets, results: dict) -> dict:
    """``{(n, method): test errors, seconds, to_paper (s), generations, stop}`` of :func:`run_methods`."""
    out = {}
    for n in sets.sizes:
        for m, res in results[n].items():
            stop = {"ga": res.info.get("stop_reason", ""), "lm": "converged", "de": _de_stop(res)}[m]
            out[n, m] = dict(sets.test_errors(res.predict(sets.q_test), n), seconds=res.seconds,
                             to_paper=_time_to_paper(res, n), stop=stop,
                             generations=res.info.get("generations", len(res.history["train_mse"]) - 1))
    return out


def methods_table(sets: Sets, summary: dict) -> tuple:
    """``(header, rows)``: per-axis test MSE (mm²), time and stop of the three methods per size."""
    header = ["training poses", "before (test)", "paper: MSE after", "paper: time", "GA: MSE after",
              "GA: generations (stop)", "GA: time (s)", "GA: time to paper's MSE (s)", "LM: MSE after",
              "LM: time (s)", "DE: MSE after", "DE: time (s) (stop)"]
    rows = []
    for n in sets.sizes:
        g, lm, de = summary[n, "ga"], summary[n, "lm"], summary[n, "de"]
        rows.append([n, f"{sets.before_test(n)['mse_axis']:.3g}", f"{PAPER_MSE[n]:.2e}",
                     f"{paper.TABLE1_MINUTES[n]} min", f"{g['mse_axis']:.2e}", f"{g['generations']} ({g['stop']})",
                     f"{g['seconds']:.2f}", "never" if g["to_paper"] is None else f"{g['to_paper']:.2f}",
                     f"{lm['mse_axis']:.2e}", f"{lm['seconds']:.3f}", f"{de['mse_axis']:.2e}",
                     f"{de['seconds']:.1f} ({de['stop']})"])
    return header, rows


def _ten_pose_remark(g, n):
    from IPython.display import Markdown

    if g["mse_axis"] <= PAPER_MSE[n]:
        return Markdown(f"ours, {g['mse_axis']:.2e} mm², is below the paper's {PAPER_MSE[n]:.2e}.")
    text = (f"ours, {g['mse_axis']:.2e} mm², is above the paper's {PAPER_MSE[n]:.2e} although "
            "it is the least-squares optimum of this draw")
    if g["to_paper"] is not None:
        text += (f"; the GA's test error passed the paper's value after {g['to_paper']:.2f} s and "
                 "then rose again as the fit followed the noise (the early-stopping regime)")
    return Markdown(text + ".")


def methods_values(sets: Sets, results: dict, summary: dict) -> dict:
    """The glue values of :func:`method_summary`: ``<method>_mse_axis_<n>``, ``ga_stops``, ..."""
    sizes, v = sets.sizes, {}
    for n in sizes:
        for m in ("ga", "lm", "de"):
            s = summary[n, m]
            v.update({f"{m}_mse_axis_{n}": s["mse_axis"], f"{m}_rms_{n}": s["rms"],
                      f"{m}_seconds_{n}": s["seconds"], f"{m}_time_to_paper_{n}": float(_neg(s["to_paper"]))})
        v.update({f"ga_generations_{n}": int(summary[n, "ga"]["generations"]), f"ga_stop_{n}": summary[n, "ga"]["stop"],
                  f"de_stop_{n}": summary[n, "de"]["stop"], f"ga_train_mse_{n}": results[n]["ga"].train_mse,
                  f"lm_train_mse_{n}": results[n]["lm"].train_mse})
    ga = [summary[n, "ga"] for n in sizes]
    v.update(ga_stops=", ".join(sorted({g["stop"] for g in ga})),
             ga_max_seconds_all=max(g["seconds"] for g in ga), ga_min_seconds_all=min(g["seconds"] for g in ga),
             ga_max_to_paper=max(float(_neg(g["to_paper"])) for g in ga),
             ga_all_reach_paper=all(g["to_paper"] is not None for g in ga),
             lm_max_seconds_all=max(summary[n, "lm"]["seconds"] for n in sizes),
             ga_lm_max_rel_diff=max(abs(summary[n, "ga"]["mse_axis"] / summary[n, "lm"]["mse_axis"] - 1)
                                    for n in sizes),
             ga_ten_pose_remark=_ten_pose_remark(summary[sizes[0], "ga"], sizes[0]))
    for n in sizes[1:]:
        v[f"ga_below_paper_{n}"] = PAPER_MSE[n] / summary[n, "ga"]["mse_axis"]
    return v


def plot_fig5(results: dict, summary: dict, sizes):
    """Fig. 5 redone: robocal's GA's recorded test error per generation, with the paper's and LM's levels."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for k, n in enumerate(sizes):
        h = results[n]["ga"].history
        ax.semilogy(np.arange(len(h["val_mse"])), h["val_mse"] / 3, color=f"C{k}", label=f"{n} poses")
        ax.axhline(PAPER_MSE[n], color=f"C{k}", ls="--", lw=1)
        ax.axhline(summary[n, "lm"]["mse_axis"], color=f"C{k}", ls=":", lw=1)
    ax.set(xlabel="generation", ylabel="test MSE per axis (mm$^2$)",
           title="GA, population 30: dashed = paper's Table 1, dotted = least-squares optimum")
    ax.legend()
    fig.tight_layout()
    return fig


def plot_history(results: dict, poses: int):
    """Training and test error of GA, DE and LM against wall-clock time for one training set."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.8))
    for m, style in (("ga", "-"), ("de", "--"), ("lm", "o-")):
        h = results[poses][m].history
        t = np.maximum(h["seconds"], 1e-4)
        ax.loglog(t, h["train_mse"] / 3, style, color="C0", label=f"{m} train", ms=3)
        ax.loglog(t, h["val_mse"] / 3, style, color="C1", label=f"{m} test", ms=3)
    ax.axhline(PAPER_MSE[poses], color="grey", ls=":", label="paper, after")
    ax.set(xlabel="seconds", ylabel="MSE per axis (mm$^2$)", title=f"{poses} training poses")
    ax.legend(ncol=2, fontsize=8)
    fig.tight_layout()
    return fig


# --- Table 1: the paper's rows beside ours, with the verdicts ---------------------------------------

def table1_rows(sets: Sets, results: dict, pga_runs: dict) -> dict:
    """``{n: ...}``: robocal's GA, LM and the paper's GA (step chosen on training MSE) on robot ``n``."""
    t1 = {}
    for n in sets.sizes:
        monitor = paper_ga.test_monitor(sets.robot, sets.trues[n], sets.q_test)
        ours, lm = results[n]["ga"], results[n]["lm"]
        hit = np.flatnonzero(ours.history["val_mse"] / 3 <= PAPER_MSE[n])
        p = paper_ga.summary(pga_runs, n, PAPER_MSE[n])
        t1[n] = dict(ga_after=monitor(robocal.kinematics.flatten_errors(ours.errors)),
                     ga_generations=int(ours.info["generations"]), ga_stop=ours.info["stop_reason"],
                     ga_seconds=ours.seconds, ga_to_paper=int(hit[0]) if hit.size else None,
                     lm_after=monitor(robocal.kinematics.flatten_errors(lm.errors)),
                     pga_after=p["after"], pga_best_test=p["best_test"], pga_generations=p["generations"],
                     pga_stop=p["stop"], pga_seconds=p["seconds"], pga_to_paper=p["to_paper"], pga_sigma=p["sigma"])
    return t1


def verdicts(sets: Sets, summary: dict, t1: dict) -> dict:
    """The verdicts of Table 1 per size: ``verdict_table1[_paper_ga|_before]_<n>`` (text)."""
    out = {}
    for n in sets.sizes:
        ga, pga = summary[n, "ga"]["mse_axis"], t1[n]["pga_after"]
        out[f"verdict_table1_{n}"] = (paper.verdict_value(ga, PAPER_MSE[n])
                                      + ("; ours below the paper's" if ga < PAPER_MSE[n] else "; ours above the paper's")
                                      + ": the least-squares optimum of these poses, set by the tracker noise "
                                        "and their number")
        out[f"verdict_table1_paper_ga_{n}"] = paper.verdict_value(pga, PAPER_MSE[n]) + (
            "; above the paper's: its fixed step stalls before the optimum" if pga > PAPER_MSE[n]
            else "; below the paper's")
        before = robocal.data.error_measure(sets.train[n].error, AXIS)
        out[f"verdict_table1_before_{n}"] = f"set to the paper's value, not compared (×{before / PAPER_BEFORE[n]:.2f})"
    return out


def table1_text(sets: Sets, t1: dict, caps: dict, verdict: dict) -> str:
    """Markdown: the paper's Table 1 (from :mod:`robocal.paper`) with our rows and verdicts under its rows."""
    from .tables import table1_markdown

    train_before = {n: robocal.data.error_measure(sets.train[n].error, AXIS) for n in sets.sizes}
    ours = {
        "before": [("ours: before, per-axis mm² (training set, errors scaled)", lambda n: f"{train_before[n]:.6g}"),
                   ("ours: before, per-axis mm² (test poses)", lambda n: f"{sets.before_test(n)['mse_axis']:.3g}"),
                   ("**verdict**", lambda n: verdict[f"verdict_table1_before_{n}"])],
        "after": [("ours: after, robocal's GA (per-axis mm², test)", lambda n: f"{t1[n]['ga_after']:.2e}"),
                  ("**verdict**, robocal's GA", lambda n: verdict[f"verdict_table1_{n}"]),
                  ("ours: after, the paper's GA (per-axis mm², test)", lambda n: f"{t1[n]['pga_after']:.2e}"),
                  ("**verdict**, the paper's GA", lambda n: verdict[f"verdict_table1_paper_ga_{n}"]),
                  ("ours: after, Levenberg–Marquardt (per-axis mm², test)", lambda n: f"{t1[n]['lm_after']:.2e}")],
        "generations": [
            ("ours: robocal's GA, generations run (stop)", lambda n: f"{t1[n]['ga_generations']} ({t1[n]['ga_stop']})"),
            ("ours: robocal's GA, generations to the paper's after",
             lambda n: reached_text(t1[n]["ga_to_paper"], t1[n]["ga_generations"])),
            ("ours: the paper's GA, generations to the paper's after",
             lambda n: reached_text(t1[n]["pga_to_paper"], caps[n]))],
        "minutes": [("ours: robocal's GA, seconds", lambda n: f"{t1[n]['ga_seconds']:.2f}"),
                    ("ours: the paper's GA, seconds (generations run)",
                     lambda n: f"{t1[n]['pga_seconds']:.1f} ({t1[n]['pga_generations']})")]}
    return table1_markdown(ours)


def table1_values(sets: Sets, t1: dict, caps: dict, pga_runs: dict) -> dict:
    """The glue values of :func:`table1_rows` (``t1_*``, ``pga_*``) and the 1000-pose robot's errors."""
    v = {}
    for n in sets.sizes:
        r = t1[n]
        v.update({f"t1_ga_mse_axis_{n}": r["ga_after"], f"t1_lm_mse_axis_{n}": r["lm_after"],
                  f"t1_ga_generations_{n}": r["ga_generations"], f"t1_ga_stop_{n}": r["ga_stop"],
                  f"t1_ga_seconds_{n}": r["ga_seconds"], f"t1_ga_generations_to_paper_{n}": _neg(r["ga_to_paper"]),
                  f"t1_ga_reached_text_{n}": reached_text(r["ga_to_paper"], r["ga_generations"]),
                  f"pga_sigma_{n}": float(r["pga_sigma"]), f"pga_mse_axis_{n}": r["pga_after"],
                  f"pga_best_test_{n}": r["pga_best_test"], f"pga_generations_{n}": int(r["pga_generations"]),
                  f"pga_generations_to_paper_{n}": int(_neg(r["pga_to_paper"])),
                  f"pga_reached_{n}": r["pga_to_paper"] is not None,
                  f"pga_reached_text_{n}": reached_text(r["pga_to_paper"], caps[n]), f"pga_cap_{n}": int(caps[n]),
                  f"pga_stop_{n}": r["pga_stop"], f"pga_seconds_{n}": r["pga_seconds"],
                  f"pga_ratio_to_paper_{n}": r["pga_after"] / PAPER_MSE[n],
                  f"pga_ratio_to_lm_{n}": r["pga_after"] / r["lm_after"]})
    e = sets.scaled[AXIS, max(sets.sizes)][2] * sets.true_errors   # the largest set's robot's errors
    v.update(pga_total_seconds=sum(x["result"].seconds for x in pga_runs.values()),
             t1_ga_n_reached=sum(t1[n]["ga_to_paper"] is not None for n in sets.sizes),
             pga_n_reached=sum(t1[n]["pga_to_paper"] is not None for n in sets.sizes),
             t1_true_max_length=float(np.abs(e[:, [1, 3]]).max()), t1_true_max_angle=float(np.abs(e[:, [0, 2]]).max()),
             t1_true_negative=int(np.sum(e < 0)), table1_reading=TABLE1_READING)
    return v


# --- the paper's GA on errors inside its initialisation range ---------------------------------------

def init_range_runs(robot, q_test, error_seed: int, data_seed: int, generations: int, sigmas, seed: int,
                    monitor_every: int) -> dict:
    """The paper's GA on a robot whose errors are drawn from its initialisation range (noise-free, 100 poses).

    Returns ``{"data": dataset, "runs": {sigma: GAResult}}``.
    """
    errors = np.random.default_rng(error_seed + 1).uniform(*paper.GA_INIT_RANGE, size=(6, 4))
    true_init = robot.with_errors(errors)
    data = robocal.make_dataset(robot, true_init, 100, rng=data_seed + 3, noise=0.0)
    monitor = paper_ga.test_monitor(robot, true_init, q_test)
    runs = {s: robocal.ga.evolve_paper(paper_ga.population_objective(robot, data), 24, rng=seed,
                                       generations=generations, sigma=s, monitor=monitor, monitor_every=monitor_every)
            for s in sigmas}
    return {"data": data, "runs": runs}


def _level(res) -> float:
    # median recorded test error over the second half of a run
    mon = res.history["monitor"]
    return float(np.median(mon[len(mon) // 2:]))


def plot_init_range(init: dict):
    """Recorded test error of each fixed step of :func:`init_range_runs` against generation."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4))
    for sigma, res in init["runs"].items():
        h = res.history
        ax.semilogy(h["monitor_generation"], h["monitor"], lw=0.8, label=f"fixed step sigma = {sigma:g}")
    ax.axhline(PAPER_MSE[100], color="grey", ls="--", label="paper, after (100 poses)")
    lo, hi = paper.GA_INIT_RANGE
    ax.set(xlabel="generation", ylabel="test MSE per axis (mm$^2$)",
           title=f"paper's GA, errors drawn from [{lo:.0e}, {hi:.0e}], noise-free, 100 poses")
    ax.legend()
    fig.tight_layout()
    return fig


def init_range_values(init: dict, generations: int) -> dict:
    """The glue values of :func:`init_range_runs`: levels per step, before error, a remark (Markdown)."""
    from IPython.display import Markdown

    levels = {s: _level(r) for s, r in init["runs"].items()}
    small, large = min(levels), max(levels)
    if levels[small] < levels[large]:
        remark = ("the smaller step levels off lower: with a fixed step and no elite the level is set by "
                  "the step rather than by the data, so the after values of such a GA say as much about "
                  "its settings as about the calibration.")
    else:
        remark = (f"the smaller step has not yet levelled off below the larger one within {generations} "
                  "generations: a fixed step trades the speed of travel against the level it can settle at.")
    err = init["data"].error
    v = {f"pga_init_level_step{int(round(-np.log10(s)))}": lv for s, lv in levels.items()}
    v.update(pga_init_remark=Markdown(remark), pga_init_before_axis=robocal.data.error_measure(err, AXIS),
             pga_init_before_rms=robocal.data.error_measure(err, RMS), pga_init_generations=generations)
    return v


# --- unit hypotheses --------------------------------------------------------------------------------

#: the readings of the first draws table (``robocal.position_errors`` keys)
DRAW_READINGS = {"mse_axis": "mean over poses and axes of the squared error (mm^2)",
                 "mse": "mean over poses of the squared distance (mm^2)",
                 "rms": "root of that (mm)", "mean": "mean distance (mm)"}


def optimum_draws(sets: Sets, n_draws: int, rng) -> dict:
    """``{n: {reading: array}}``: LM's test errors over independent draws of the training poses.

    ``n_draws`` draws per size (a quarter, at least 2, for the largest, whose spread is small).
    """
    rng = np.random.default_rng(rng)
    out = {}
    for n in sets.sizes:
        k = n_draws if n < 1000 else max(2, n_draws // 4)
        vals = []
        for _ in range(k):
            d = robocal.make_dataset(sets.robot, sets.trues[n], n, rng=rng)
            vals.append(sets.test_errors(robocal.calibrate(sets.robot, d.q, d.measured_position).predict(sets.q_test), n))
        out[n] = {r: np.array([v[r] for v in vals]) for r in DRAW_READINGS}
    return out


def draws_table(draws: dict, sizes) -> tuple:
    """``((header, rows), values)``: the median optimum over draws against the paper's after, per reading."""
    from IPython.display import Markdown

    header = ["reading", *(f"{n} poses: optimum (median of {len(draws[n]['rms'])} draws) / paper" for n in sizes)]
    rows, ratio = [], {}
    for r, text in DRAW_READINGS.items():
        med = {n: float(np.median(draws[n][r])) for n in sizes}
        ratio[r] = {n: med[n] / PAPER_MSE[n] for n in sizes}
        rows.append([f"`{r}`: {text}", *(f"{med[n]:.2e} / {PAPER_MSE[n]:.2e} = {ratio[r][n]:.2f}" for n in sizes)])
    possible = [r for r in DRAW_READINGS if all(ratio[r][n] <= 1.5 for n in sizes)]
    matching = min(possible, key=lambda r: abs(np.log(ratio[r][sizes[0]]))) if possible else "none"
    lo, hi = np.percentile(draws[sizes[0]]["mse_axis"], [10, 90])
    values = {"ga_unit_reading": matching, "ga_unit_reading_md": Markdown(f"`{matching}`"),
              "ga_draw_median_mse_axis_10": float(np.median(draws[sizes[0]]["mse_axis"])),
              "ga_draw_p10_mse_axis_10": float(lo), "ga_draw_p90_mse_axis_10": float(hi),
              "ga_ratio_rms_10": ratio["rms"][sizes[0]], "ga_ratio_mse_10": ratio["mse"][sizes[0]]}
    return (header, rows), values


def unit_hypotheses(sets: Sets, n_draws: int, rng, n_test: int) -> dict:
    """``{(reading, noise label): {"opt": {n: best optimum}, "worst": ratio, "verdict": text}}``.

    For each reading and noise setting (:data:`NOISE_SETTINGS`), errors scaled to the paper's
    before row in that reading, LM on ``n_draws`` training draws per size (one for 1000 poses),
    scored on ``n_test`` test poses with the setting's test noise. **contradicted**: the best
    optimum lies above the paper's after value at some size.
    """
    rng = np.random.default_rng(rng)
    robot, out = sets.robot, {}
    for r in SHORT:
        for label, (_, sd_train, sd_test) in NOISE_SETTINGS.items():
            opt = {}
            for n in sets.sizes:
                vals = []
                for _ in range(n_draws if n < 1000 else 1):
                    d, true_h, _ = robocal.data.make_scaled_dataset(robot, sets.true_errors, n, PAPER_BEFORE[n], r,
                                                                    rng=rng, noise=sd_train)
                    t = robocal.make_dataset(robot, true_h, n_test, rng=rng, noise=sd_test)
                    fit = robocal.calibrate(robot, d.q, d.measured_position, method="lm")
                    vals.append(robocal.data.error_measure(fit.predict(t.q) - t.measured_position, r))
                opt[n] = float(np.min(vals))
            worst = max(opt[n] / PAPER_MSE[n] for n in sets.sizes)
            out[r, label] = dict(opt=opt, worst=worst, verdict="contradicted" if worst > 1 else "consistent")
    return out


def hypotheses_table(hyp: dict, sizes) -> tuple:
    """``((header, rows), values)``: each reading and noise setting against the paper's after row."""
    header = ["reading", "tracker noise", *(f"{n} poses: best optimum / paper after" for n in sizes), "after row"]
    rows, v = [], {}
    for (r, label), h in hyp.items():
        rows.append([r, label, *(f"{h['opt'][n]:.2e} / {PAPER_MSE[n]:.2e}" for n in sizes),
                     f"**{h['verdict']}** (×{h['worst']:.2g})"])
        key = f"hyp_{SHORT[r]}_{NOISE_SETTINGS[label][0]}"
        v.update({f"{key}_verdict": h["verdict"], f"{key}_worst": h["worst"]})
        for n in sizes:
            v.update({f"{key}_opt_{n}": h["opt"][n], f"{key}_ratio_{n}": h["opt"][n] / PAPER_MSE[n]})
    v.update(hyp_none_max_ratio=max(hyp[r, "noise-free"]["worst"] for r in SHORT),
             hyp_noise_floor_axis=paper.TRACKER_ERROR_MM ** 2,
             hyp_consistent="; ".join(f"{r.replace('mm^2', 'mm²')} with {label}" for (r, label), h in hyp.items()
                                      if h["verdict"] == "consistent"))
    return (header, rows), v


def init_before_table(robot, n_draws: int, error_seed: int, data_seed: int) -> tuple:
    """``((header, rows), values)``: the before value of errors drawn from the GA's initialisation range.

    ``n_draws`` error sets, each scored on the same 1000 poses, under every reading, against
    the range of the paper's before row.
    """
    rng = np.random.default_rng(error_seed + 2)
    q = robocal.sample_joints(robot, 1000, rng=data_seed + 4)
    ideal = robot.fk(q)[:, :3, 3]
    before = {r: [] for r in SHORT}
    for _ in range(n_draws):
        diff = robot.with_errors(rng.uniform(*paper.GA_INIT_RANGE, size=(6, 4))).fk(q)[:, :3, 3] - ideal
        for r in SHORT:
            before[r].append(robocal.data.error_measure(diff, r))
    lo_p, hi_p = min(PAPER_BEFORE.values()), max(PAPER_BEFORE.values())
    lo, hi = paper.GA_INIT_RANGE
    header = ["reading", f"before, errors ~ U[{lo:.0e}, {hi:.0e}] (median; 10th–90th percentile of {n_draws} error sets)",
              "paper's before row", f"inside the paper's range {lo_p}–{hi_p}?"]
    rows, v = [], {}
    for r, key in SHORT.items():
        x = np.array(before[r])
        med, p10, p90 = np.median(x), *np.percentile(x, [10, 90])
        inside = bool(lo_p <= med <= hi_p)
        rows.append([r, f"{med:.3g} ({p10:.3g} … {p90:.3g})", f"{lo_p} … {hi_p}", "yes" if inside else "no"])
        v.update({f"hyp_init_before_{key}": float(med), f"hyp_init_before_inside_{key}": inside,
                  f"hyp_init_before_{key}_inside_text": "inside" if inside else "outside"})
    return (header, rows), v


# --- robocal's GA: step and encoding ----------------------------------------------------------------

def step_and_encoding(robot, data, generations: int, seed: int, progress: bool = True) -> dict:
    """``{label: result}``: robocal's GA on ``data`` in each of :data:`VARIANTS`, patience rule off."""
    items = VARIANTS.items()
    if progress:
        from tqdm.auto import tqdm
        items = tqdm(items, desc="step and encoding")
    return {label: robocal.calibrate(robot, data.q, data.measured_position, method="ga", rng=seed,
                                     generations=generations, patience=None, **opts)
            for label, (_, opts) in items}


def plot_step_and_encoding(plain: dict, lm_train_mse: float, n: int):
    """Training RMS against wall-clock time of each variant, with the least-squares optimum."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4))
    for label, res in plain.items():
        ax.loglog(np.maximum(res.history["seconds"], 1e-4), np.sqrt(res.history["train_mse"]), label=label)
    ax.axhline(np.sqrt(lm_train_mse), color="grey", ls=":", label="least-squares optimum")
    ax.set(xlabel="seconds", ylabel="training RMS error (mm)", title=f"{n} poses, population 30")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def step_and_encoding_table(plain: dict, lm_train_mse: float) -> tuple:
    """``((header, rows), values)``: generations, time, stop and training RMS of each variant."""
    header = ["genes, step", "generations", "time (s)", "stop", "training RMS (mm)"]
    rows, v = [], {"ga_lm_train_rms_10": float(np.sqrt(lm_train_mse))}
    for label, res in plain.items():
        key, rms = VARIANTS[label][0], float(np.sqrt(res.train_mse))
        rows.append([label, res.info["generations"], f"{res.seconds:.2f}", res.info["stop_reason"], f"{rms:.4f}"])
        v.update({f"ga_plain_{key}_rms": rms, f"ga_plain_{key}_stop": res.info["stop_reason"],
                  f"ga_plain_{key}_seconds": float(res.seconds), f"ga_plain_{key}_generations": int(res.info["generations"])})
    rows.append(["least-squares optimum (LM)", "", "", "", f"{v['ga_lm_train_rms_10']:.4f}"])
    return (header, rows), v
