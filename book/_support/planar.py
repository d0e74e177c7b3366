"""Chapter 1's experiment: the paper's Fig. 4 on planar robots, its baselines and its floor.

The chapter sets the parameters; everything it runs is here, so that its cells
call one function each and show a table or a figure:

* :func:`fig4_study` trains the paper's 2 x 50 tanh network for every number of
  links, robot and seed, beside the two corrections that need no network;
* :func:`floor_study` estimates, for the same robots, the error no function of
  the ideal position can remove (nearest neighbours and a polynomial fit);
* :func:`error_target_study` trains the same network on the error instead of the
  measured position;
* :func:`size_study` varies the number of training samples;
* ``*_table`` return ``(header, rows)`` for :func:`_support.show_table`,
  ``plot_*`` draw the figures and :func:`fig4_values` the numbers the prose glues.

Examples
--------
>>> setup = PlanarSetup(n_links_max=2, n_seeds=1)
>>> setup.n_links.tolist(), setup.rep_n
([1, 2], 2)
>>> where(np.array([False, True, True]), np.array([1, 2, 3]))
'at N = 2, 3'
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

import robocal
from robocal import paper

from .tables import range_text

#: "two orders of magnitude": the factor in MSE that Fig. 4's claim is tested against
CLAIM_FACTOR = 100.0
#: the two robots, and the id each adds to its seeds
KINDS = {"linear": 0, "articulated": 1}
#: mm^2: bottom of the log plots; smaller values (round-off) are drawn on it
LOW = 1e-8


@dataclass(frozen=True)
class PlanarSetup:
    """The chapter's parameters (its ``parameters`` cell), in mm and degrees as given there."""

    n_links_max: int = 6
    n_seeds: int = 3
    n_train: int = 1000
    n_test: int = 1000
    epochs: int = 2000
    patience: int = 30
    min_delta: float = 1e-2
    link_length: float = 200.0
    linear_error: float = 1.0
    length_error: float = 1.0
    angle_error_deg: float = 0.1
    angle_range_deg: tuple = (0.0, 90.0)
    error_target_seeds: int = 1
    n_floor: int = 40000
    data_sizes: tuple = (250, 1000, 4000)
    seed: int = 2020

    def __post_init__(self):
        if self.n_links_max < 1 or self.n_seeds < 1:
            raise ValueError(f"n_links_max, n_seeds: expected >= 1, got {self.n_links_max}, {self.n_seeds}")
        object.__setattr__(self, "angle_range_deg", tuple(float(v) for v in self.angle_range_deg))
        object.__setattr__(self, "data_sizes", tuple(int(v) for v in self.data_sizes))

    @property
    def n_links(self) -> np.ndarray:
        return np.arange(1, self.n_links_max + 1)

    @property
    def rep_n(self) -> int:
        """The number of links whose training curves are drawn (and of the data-size check)."""
        return min(3, self.n_links_max)

    @property
    def config(self) -> robocal.NetworkConfig:
        """The paper's 2 x 50 tanh network, full-batch L-BFGS on the MSE, holdout stop."""
        return robocal.nn.mlp.LBFGS_CONFIG.replace(epochs=self.epochs, patience=self.patience,
                                                   min_delta=self.min_delta)

    def robot(self, kind: str, n: int, rng):
        """A random robot of ``kind`` with ``n`` links (new errors from ``rng``)."""
        if kind == "linear":
            return robocal.kinematics.random_linear_robot(n, rng, error_scale=self.linear_error,
                                                          stroke=(0.0, self.link_length))
        if kind == "articulated":
            return robocal.kinematics.random_articulated_robot(
                n, rng, length=self.link_length, length_error=self.length_error,
                angle_error=float(robocal.deg2rad(self.angle_error_deg)),
                angle_range=robocal.deg2rad(np.asarray(self.angle_range_deg)))
        raise ValueError(f"kind: expected one of {list(KINDS)}, got {kind!r}")

    def case(self, kind: str, n: int, s: int, n_train: int | None = None):
        """One robot (seed ``s``) with its training and test samples."""
        rng = np.random.default_rng([self.seed, n, s, KINDS[kind]])
        robot = self.robot(kind, n, rng)
        n_train = self.n_train if n_train is None else n_train
        return (robocal.kinematics.sample_data(robot, n_train, rng),
                robocal.kinematics.sample_data(robot, self.n_test, rng))


def fit(setup: PlanarSetup, case, key, residual: bool = False, record: bool = False) -> dict:
    """One network trained to its holdout plateau on ``case``; scores per coordinate in mm².

    ``residual``: the target is the error P_m - P_i instead of P_m. ``record``:
    also log the test MSE step by step (recorded only; the stop is decided on
    holdout rows carved from the training samples).
    """
    train, test = case
    offset = (lambda d: d.ideal) if residual else (lambda d: 0.0)
    val = dict(x_val=test.ideal, y_val=test.measured - offset(test)) if record else {}
    net = robocal.train_network(train.ideal, train.measured - offset(train), setup.config,
                                rng=np.random.default_rng([setup.seed, *key]), **val)
    h = net.history
    return {"test": robocal.nn.mse_axis_mm2(net.predict(test.ideal) + offset(test), test.measured),
            "train": float(h.train_mse_axis_mm2[h.best_epoch]),
            "holdout": float(h.holdout_mse_axis_mm2[h.best_epoch]),
            "stop": h.stop_reason, "epochs": h.epochs, "best": h.best_epoch, "history": h}


def _progress(items, desc, progress):
    if not progress:
        return items
    from tqdm.auto import tqdm
    return tqdm(items, desc=desc)


@dataclass
class Fig4Study:
    """Every Fig. 4 network and baseline, by ``(kind, n, seed)``."""

    setup: PlanarSetup
    cases: dict
    results: dict
    seconds: float

    def table(self, kind: str, key: str) -> np.ndarray:
        """``(n_links, n_seeds)`` array of one score (``"test"``, ``"constant"``, ...)."""
        s = self.setup
        return np.array([[self.results[kind, n, i][key] for i in range(s.n_seeds)] for n in s.n_links])

    def med(self, kind: str, key: str) -> np.ndarray:
        """Median over the seeds of one score, per number of links."""
        return np.median(self.table(kind, key), axis=1)

    def ratio(self, kind: str) -> np.ndarray:
        """Median test MSE at N over the median at N = 1."""
        m = self.med(kind, "test")
        return m / m[0]

    def seed_ratios(self, kind: str) -> np.ndarray:
        """``(n_links, n_seeds)``: each seed's test MSE at N over its own at N = 1."""
        t = self.table(kind, "test")
        return t / t[0]

    @property
    def stops(self) -> list:
        return [r["stop"] for r in self.results.values()]


def fig4_study(setup: PlanarSetup, kinds=tuple(KINDS), into: Fig4Study | None = None,
               progress: bool = True) -> Fig4Study:
    """Train one network per robot kind, number of links and seed, with both baselines.

    ``kinds`` limits the run to some robots; ``into`` adds them to an earlier
    study of the same setup (so a chapter can split the work over cells).
    """
    unknown = set(kinds) - set(KINDS)
    if unknown:
        raise ValueError(f"kinds: expected some of {list(KINDS)}, got {sorted(unknown)}")
    if into is not None and into.setup != setup:
        raise ValueError("into: a study of another setup")
    runs = [(k, n, s) for k in kinds for n in setup.n_links for s in range(setup.n_seeds)]
    cases = {run: setup.case(*run) for run in runs}
    t0 = time.perf_counter()
    results = {}
    for run in _progress(runs, "Fig. 4 networks", progress):
        kind, n, s = run
        results[run] = {**fit(setup, cases[run], (KINDS[kind], n, s), record=(n == setup.rep_n and s == 0)),
                        **robocal.kinematics.planar.correction_baselines(*cases[run])}
    seconds = time.perf_counter() - t0
    if into is not None:
        return Fig4Study(setup, {**into.cases, **cases}, {**into.results, **results}, into.seconds + seconds)
    return Fig4Study(setup, cases, results, seconds)


def where(mask, n_links, among=None) -> str:
    """``"at every N"``, ``"at no N"`` or ``"at N = 3, 4"`` for the links where ``mask`` holds."""
    n_links = np.asarray(n_links)
    among = np.ones(len(n_links), bool) if among is None else np.asarray(among)
    ns, suffix = n_links[np.asarray(mask) & among].tolist(), "" if among.all() else " ≥ 3"
    if not ns:
        return f"at no N{suffix}"
    if len(ns) == among.sum():
        return f"at every N{suffix}"
    return "at N = " + ", ".join(map(str, ns))


# --- the irreducible floor ---------------------------------------------------------------------

def floor_nearest(data) -> float:
    """Per-coordinate irreducible MSE, E|e_i - e_nn(i)|² / 4 for ideal-position neighbours."""
    half = len(data.ideal) // 2
    _, j = cKDTree(data.ideal[:half]).query(data.ideal[half:])
    diff = data.error[half:] - data.error[:half][j]
    return float(np.mean(np.sum(diff ** 2, axis=1)) / 4)


def floor_polynomial(data, degree: int = 6) -> float:
    """Per-coordinate held-out residual MSE of a polynomial fit of the error to (x, y)."""
    half = len(data.ideal) // 2
    p = data.ideal / np.abs(data.ideal).max()
    feats = np.stack([p[:, 0] ** a * p[:, 1] ** b for a in range(degree + 1)
                      for b in range(degree + 1 - a)], axis=1)
    coef, *_ = np.linalg.lstsq(feats[:half], data.error[:half], rcond=None)
    return robocal.nn.mse_axis_mm2(feats[half:] @ coef, data.error[half:])


@dataclass
class FloorStudy:
    """The two floor estimates, ``(n_links, n_seeds)`` each, for the Fig. 4 articulated robots."""

    nearest: np.ndarray
    polynomial: np.ndarray


def floor_study(fig4: Fig4Study, progress: bool = True) -> FloorStudy:
    """The floor of every articulated Fig. 4 robot, from ``n_floor`` fresh poses."""
    s = fig4.setup
    nearest = np.zeros((len(s.n_links), s.n_seeds))
    poly = np.zeros_like(nearest)
    for i, n in enumerate(_progress(s.n_links, "irreducible floor", progress)):
        for k in range(s.n_seeds):
            robot = fig4.cases["articulated", n, k][0].robot
            data = robocal.kinematics.sample_data(robot, s.n_floor, np.random.default_rng([s.seed, n, k, 99]))
            nearest[i, k], poly[i, k] = floor_nearest(data), floor_polynomial(data)
    return FloorStudy(nearest, poly)


@dataclass
class ErrorTargetStudy:
    """The same networks trained on the error P_m - P_i (first ``error_target_seeds`` seeds)."""

    seeds: list
    results: dict
    test: np.ndarray = field(repr=False)
    train: np.ndarray = field(repr=False)


def error_target_study(fig4: Fig4Study, progress: bool = True) -> ErrorTargetStudy:
    s = fig4.setup
    seeds = list(range(min(s.n_seeds, s.error_target_seeds)))
    runs = [("articulated", n, k) for n in s.n_links for k in seeds]
    res = {run: fit(s, fig4.cases[run], (7, run[1], run[2]), residual=True)
           for run in _progress(runs, "error-target networks", progress)}
    test = np.array([[res["articulated", n, k]["test"] for k in seeds] for n in s.n_links])
    train = np.array([[res["articulated", n, k]["train"] for k in seeds] for n in s.n_links])
    return ErrorTargetStudy(seeds, res, test, train)


def size_study(fig4: Fig4Study, progress: bool = True) -> dict:
    """``{(kind, n_train): result}`` at N = ``rep_n``, seed 0; n_train = the Fig. 4 size reuses Fig. 4."""
    s = fig4.setup
    runs = [(k, m) for k in KINDS for m in s.data_sizes]
    return {(k, m): fig4.results[k, s.rep_n, 0] if m == s.n_train else
            fit(s, s.case(k, s.rep_n, 0, n_train=m), (11, KINDS[k], m))
            for k, m in _progress(runs, "data sizes", progress)}


# --- tables --------------------------------------------------------------------------------------

def _stop_text(fig4, kind, n):
    rs = [fig4.results[kind, n, s] for s in range(fig4.setup.n_seeds)]
    reasons = sorted({r["stop"] for r in rs})
    return f"{'/'.join(reasons)}, {min(r['epochs'] for r in rs)}–{max(r['epochs'] for r in rs)}"


def fig4_table(fig4: Fig4Study, kind: str) -> tuple:
    """``(header, rows)``: medians over the seeds, MSE per coordinate in mm², and the ratio's spread."""
    header = ["N", "no correction", "constant correction", "network, training rows",
              "network, holdout rows", "network, test", "test / constant",
              "test / test at N = 1 (seeds: range)", "stop, L-BFGS steps"]
    ratio, seeds = fig4.ratio(kind), fig4.seed_ratios(kind)
    rows = []
    for i, n in enumerate(fig4.setup.n_links):
        g = {key: fig4.med(kind, key)[i] for key in ("uncorrected", "constant", "train", "holdout", "test")}
        spread = "" if seeds.shape[1] == 1 or i == 0 else f" ({range_text(seeds[i], '.3g')})"
        rows.append([n, *(f"{g[key]:.3g}" for key in ("uncorrected", "constant", "train", "holdout", "test")),
                     f"{g['test'] / g['constant']:.3g}", f"{ratio[i]:.3g}{spread}", _stop_text(fig4, kind, n)])
    return header, rows


def floor_table(fig4: Fig4Study, floors: FloorStudy, target: ErrorTargetStudy) -> tuple:
    """``(header, rows)``: articulated robot, the floors beside both networks (medians, MSE in mm²)."""
    S = target.seeds
    A = {key: np.median(fig4.table("articulated", key)[:, S], 1)
         for key in ("uncorrected", "constant", "train", "test")}
    header = ["N", "no correction", "constant correction", "floor (neighbours)", "floor (polynomial)",
              "position network: train / test", "error network: train / test"]
    rows = [[n, f"{A['uncorrected'][i]:.3g}", f"{A['constant'][i]:.3g}",
             f"{np.median(floors.nearest[i, S]):.2g}", f"{np.median(floors.polynomial[i, S]):.2g}",
             f"{A['train'][i]:.2g} / {A['test'][i]:.2g}",
             f"{np.median(target.train[i]):.2g} / {np.median(target.test[i]):.2g}"]
            for i, n in enumerate(fig4.setup.n_links)]
    return header, rows


def size_table(fig4: Fig4Study, sizes: dict) -> tuple:
    """``(header, rows)``: training rows / test MSE (mm²) against the number of training samples."""
    header = ["training samples", "linear robot: train / test", "articulated robot: train / test"]
    rows = [[m, *(f"{sizes[k, m]['train']:.3g} / {sizes[k, m]['test']:.3g}" for k in KINDS)]
            for m in fig4.setup.data_sizes]
    return header, rows


# --- figures -------------------------------------------------------------------------------------

def _exaggerated(robot, factor):
    # the same robot with its errors multiplied by `factor`, for drawing
    if isinstance(robot, robocal.kinematics.LinearPlanarRobot):
        return robocal.kinematics.LinearPlanarRobot(offsets=robot.offsets * factor, stroke=robot.stroke)
    return robocal.kinematics.ArticulatedPlanarRobot(lengths=robot.lengths, dlengths=robot.dlengths * factor,
                                                     dtheta=robot.dtheta * factor,
                                                     angle_range=robot.angle_range)


def draw_robot(ax, robot, q, factor=1.0, title=""):
    """The ideal arm (black) and the erroneous one (red), errors exaggerated by ``factor``."""
    shown = _exaggerated(robot, factor)
    ideal = shown.joint_positions(q)
    real = shown.joint_positions(q, measured=True)
    ax.plot(*ideal.T, "-o", color="black", lw=2.5, ms=6, label="ideal (nominal model)")
    ax.plot(*real.T, "--o", color="tab:red", lw=1.8, ms=4, label="with errors (measured)")
    ax.annotate("", xy=real[-1], xytext=ideal[-1], arrowprops=dict(arrowstyle="->", color="tab:blue", lw=1.5))
    ax.plot(0, 0, "ks", ms=10)
    shift = np.linalg.norm(robot.measured(q) - robot.ideal(q))
    ax.set_title(f"{title}\nend-point error {shift:.2f} mm (drawn x{factor:g})")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)


def plot_robots(setup: PlanarSetup, factor: float = 40.0):
    """Fig. 3: a linear and an articulated robot with four links, errors exaggerated."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    rng = np.random.default_rng(setup.seed)
    lin4, art4 = setup.robot("linear", 4, rng), setup.robot("articulated", 4, rng)
    draw_robot(axes[0], lin4, np.array([0.8, 0.6, 0.5, 0.7]) * setup.link_length, factor, "linear robot, N = 4")
    draw_robot(axes[1], art4, robocal.deg2rad(np.array([15.0, 35.0, 40.0, 30.0])), factor,
               "articulated robot, N = 4")
    axes[0].legend(loc="lower right")
    fig.suptitle("Fig. 3 (reproduced): ideal and erroneous planar robots")
    fig.tight_layout()
    return fig


def plot_fig4(fig4: Fig4Study, floors: FloorStudy | None = None):
    """Fig. 4: test MSE against N (both robots), and each robot beside its baselines (and floor)."""
    import matplotlib.pyplot as plt

    s = fig4.setup
    shown = lambda v: np.maximum(v, LOW)  # noqa: E731
    fig, axes = plt.subplots(1, 3, figsize=(11, 4.2), sharey=True)
    colors = {"linear": "tab:blue", "articulated": "tab:red"}
    for kind in KINDS:
        v, m = fig4.table(kind, "test"), fig4.med(kind, "test")
        axes[0].errorbar(s.n_links, m, yerr=[m - v.min(1), v.max(1) - m], fmt="-o", capsize=4,
                         color=colors[kind], label=f"{kind} robot")
    axes[0].set_title("network test MSE")
    for ax, kind in zip(axes[1:], KINDS):
        c = colors[kind]
        ax.plot(s.n_links, fig4.med(kind, "test"), "-o", color=c, label="network, test")
        ax.plot(s.n_links, fig4.med(kind, "train"), "--x", color=c, label="network, training rows")
        ax.plot(s.n_links, shown(fig4.med(kind, "constant")), ":s", color="tab:gray", label="constant correction")
        ax.plot(s.n_links, fig4.med(kind, "uncorrected"), "-.", color="black", label="no correction")
        if kind == "articulated" and floors is not None:
            ax.plot(s.n_links, shown(np.median(floors.nearest, 1)), "-", color="tab:green", lw=3, alpha=0.5,
                    label="floor: no function of $P_i$ does better")
        ax.set_title(f"{kind} robot")
        if np.any(fig4.med(kind, "constant") < LOW):
            ax.annotate(f"constant correction exact\n(MSE < {LOW:g} mm², drawn at the axis)",
                        (s.n_links[len(s.n_links) // 2], LOW), xytext=(0, 18), textcoords="offset points",
                        ha="center", fontsize=11, color="tab:gray")
    for ax in axes:
        ax.set_yscale("log")
        ax.set_xlabel("number of links N")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("MSE per coordinate (mm²)")
    axes[0].set_ylim(bottom=LOW / 3)
    handles = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=4, fontsize=11,
               bbox_to_anchor=(0.5, -0.02))
    fig.suptitle(f"Fig. 4, our run: median over {s.n_seeds} seed(s) (bars: range), "
                 f"{s.n_train} training samples per robot")
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    return fig


def plot_curves(fig4: Fig4Study):
    """Training curves of both robots' networks at N = ``rep_n``, seed 0."""
    import matplotlib.pyplot as plt

    s = fig4.setup
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    for ax, kind in zip(axes, KINDS):
        r = fig4.results[kind, s.rep_n, 0]
        h = r["history"]
        steps = np.arange(1, h.epochs + 1)
        ax.plot(steps, h.train_mse_axis_mm2, label="training rows (fitted)")
        ax.plot(steps, h.holdout_mse_axis_mm2, label="holdout rows (decide the stop)")
        ax.plot(steps, h.val_mse_axis_mm2, "--", label="test set (recorded only)")
        ax.axvline(h.best_epoch + 1, color="gray", lw=1, label="weights kept")
        ax.axhline(max(r["constant"], LOW), color="tab:gray", ls=":", label="constant correction")
        ax.set_yscale("log")
        ax.set_xlabel(f"L-BFGS step ({robocal.nn.mlp.LBFGS_ITERATIONS} iterations each)")
        ax.set_title(f"{kind} robot, N = {s.rep_n}: {h.stop_reason} after {h.epochs} steps")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("MSE per coordinate (mm²)")
    h, lab = axes[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=3, fontsize=11)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return fig


def arm_figure(robot_kind="articulated", n_links=3, link_length_mm=200.0, theta1_deg=20.0,
               theta_deg=30.0, extension_pct=70.0, length_error_mm=1.0, angle_error_deg=0.2,
               exaggerate=30.0, pattern_seed=2021):
    """One arm with errors of a fixed pattern (``pattern_seed``) scaled by the sizes given."""
    import matplotlib.pyplot as plt

    n = int(n_links)
    pattern = np.random.default_rng(pattern_seed).normal(size=(3, max(n, 6)))
    if robot_kind == "linear":
        robot = robocal.kinematics.LinearPlanarRobot(offsets=length_error_mm * pattern[:2, :n].T,
                                                     stroke=(0.0, link_length_mm))
        q = np.full(n, extension_pct / 100 * link_length_mm)
    else:
        robot = robocal.kinematics.ArticulatedPlanarRobot(
            lengths=np.full(n, link_length_mm), dlengths=length_error_mm * pattern[0, :n],
            dtheta=robocal.deg2rad(angle_error_deg) * pattern[1, :n])
        q = robocal.deg2rad(np.r_[theta1_deg, np.full(n - 1, theta_deg)])
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    draw_robot(ax, robot, q, exaggerate, f"{robot_kind} robot, N = {n}")
    ax.legend(loc="best")
    return fig


def arm_widget(pattern_seed: int = 2021):
    """:func:`arm_figure` for a few values of its controls, drawn now (works without Python)."""
    import functools

    import ipywidgets as widgets

    from . import widgets as support_widgets

    return support_widgets.figure_widget(
        functools.partial(arm_figure, pattern_seed=pattern_seed),
        robot_kind=widgets.Dropdown(options=["articulated", "linear"], value="articulated", description="robot"),
        n_links=widgets.SelectionSlider(options=[1, 2, 3], value=3, description="links N"),
        theta_deg=widgets.SelectionSlider(options=[-60.0, 30.0, 90.0], value=30.0, description="θ2..N (deg)"),
        length_error_mm=widgets.SelectionSlider(options=[0.5, 1.0, 2.0], value=1.0, description="δl, δx (mm)"),
    )


# --- the numbers the chapter glues ---------------------------------------------------------------

def fig4_verdict(fig4: Fig4Study, floors: FloorStudy) -> dict:
    """Fig. 4's claim by its rule, where it holds, and what the floor says where it does not.

    The rule: the articulated network's median test MSE at N is at least
    :data:`CLAIM_FACTOR` times its value at N = 1. Returns ``holds`` (every
    N >= 3), ``holds_at`` / ``short_at`` (the N >= 3 where it does / does not),
    ``floor_short_at`` (the N >= 3 where even the floor is below the factor:
    there no function of the ideal position could show it) and the verdict text.
    """
    n = fig4.setup.n_links
    big = n >= 3
    art = fig4.ratio("articulated")
    floor_ratio = np.median(floors.nearest, 1) / fig4.med("articulated", "test")[0]
    meets, floor_meets = art >= CLAIM_FACTOR, floor_ratio >= CLAIM_FACTOR
    holds_at, short_at = n[big & meets].tolist(), n[big & ~meets].tolist()
    floor_short = n[big & ~floor_meets].tolist()
    if not short_at:
        text = "holds at every N ≥ 3"
    elif not holds_at:
        text = "does not hold at any N ≥ 3"
    else:
        text = f"holds {where(meets, n, big)}; short {where(~meets, n, big)}"
    if short_at and set(short_at) <= set(floor_short):
        text += ", as its measured information floor is"
    return {"holds": not short_at, "holds_at": holds_at, "short_at": short_at,
            "floor_short_at": floor_short, "floor_over_n1": floor_ratio, "text": text}


def fig4_values(fig4: Fig4Study, floors: FloorStudy, target: ErrorTargetStudy, sizes: dict) -> dict:
    """Every number the chapter's prose and its test read, under its glue key."""
    from IPython.display import Markdown

    s = fig4.setup
    out = {"n_links_max": int(s.n_links_max), "n_seeds": int(s.n_seeds), "n_train": int(s.n_train),
           "n_test": int(s.n_test), "n_floor": int(s.n_floor), "curve_n": int(s.rep_n),
           "holdout_pct": 100 * s.config.holdout, "patience": int(s.config.patience),
           "min_delta_pct": 100 * s.config.min_delta, "epoch_cap": int(s.config.epochs),
           "link_length_mm": s.link_length, "fig4_n_links": s.n_links.tolist()}
    big = s.n_links >= 3
    for kind, short in (("linear", "lin"), ("articulated", "art")):
        for key in ("test", "train", "holdout", "uncorrected", "constant"):
            out[f"fig4_{short}_{key}_mse"] = [float(v) for v in fig4.med(kind, key)]
        ratio = fig4.ratio(kind)
        out[f"fig4_{short}_ratio_vs_1"] = [float(v) for v in ratio]
        out[f"fig4_{short}_ratio_min_3up"] = float(ratio[big].min())
        out[f"fig4_{short}_seed_ratios"] = fig4.seed_ratios(kind).tolist()
    stops = fig4.stops
    out.update(fig4_stop_reasons=sorted(set(stops)), fig4_n_plateau=int(stops.count("plateau")),
               fig4_n_networks=len(stops), fig4_seconds=float(fig4.seconds),
               fig4_capped=[list(map(str, run)) for run, r in fig4.results.items() if r["stop"] != "plateau"],
               fig4_test_over_train_max=float(max(r["test"] / r["train"] for r in fig4.results.values())),
               fig4_lin_mse_max=float(fig4.med("linear", "test").max()),
               fig4_lin_const_max=float(fig4.med("linear", "constant").max()))
    raw_rms = np.sqrt(2 * np.array([fig4.med(k, "uncorrected") for k in KINDS]))
    out["raw_rms_range_text"] = Markdown(range_text(raw_rms, ".1f"))
    verdict = fig4_verdict(fig4, floors)
    out.update(fig4_claim=paper.FIG4_CLAIM, fig4_claim_factor=CLAIM_FACTOR,
               verdict_fig4=paper.verdict_claim(verdict["holds"], "articulated test MSE at every N ≥ 3 at "
                                                f"least {CLAIM_FACTOR:.0f}× its value at N = 1"),
               verdict_fig4_md=Markdown(verdict["text"]), fig4_verdict_text=verdict["text"],
               fig4_art_ratios_3up=", ".join(f"{v:.0f}×" for v in fig4.ratio("articulated")[big]),
               fig4_holds_at=verdict["holds_at"],
               fig4_short_at=verdict["short_at"], fig4_floor_short_at=verdict["floor_short_at"],
               fig4_art_ratio_text=Markdown(", ".join(f"{v:.0f}×" for v in fig4.ratio("articulated")[big])))
    # the other reading: two orders of magnitude in the RMS distance, 100² in MSE
    art = fig4.ratio("articulated")
    rms_meets = art >= CLAIM_FACTOR ** 2
    out["fig4_verdict_rms_text"] = ("holds at every N ≥ 3" if rms_meets[big].all() else
                                    f"holds {where(rms_meets, s.n_links, big)}" if rms_meets[big].any() else
                                    "does not hold at any N ≥ 3") + f" ({CLAIM_FACTOR ** 2:.0f}× in MSE)"
    const = fig4.med("articulated", "test") / fig4.med("articulated", "constant")
    out["fig4_art_beats_const_text"] = Markdown(where(const < 1, s.n_links))
    # the training curves (N = rep_n, seed 0)
    for kind in KINDS:
        h = fig4.results[kind, s.rep_n, 0]["history"]
        out[f"curve_{kind}_steps"] = int(h.epochs)
        out[f"curve_{kind}_best"] = int(h.best_epoch + 1)
        out[f"curve_{kind}_stop"] = h.stop_reason
        out[f"curve_{kind}_first_over_best"] = float(h.holdout_mse_axis_mm2[0] / h.holdout_mse_axis_mm2[h.best_epoch])
    # check 1: the linear robot's error is one constant vector
    train, test = fig4.cases["linear", s.n_links_max, 0]
    x = robocal.nn.Normalizer.fit(train.ideal, s.config.norm_range).transform(train.ideal)
    y = robocal.nn.Normalizer.fit(train.measured, s.config.norm_range).transform(train.measured)
    out["linear_error_spread_mm"] = float(test.error.std(axis=0).max())
    out["linear_norm_gap"] = float(np.abs(x - y).max())
    # checks 2 and 3: the floor and the error-target network
    S = target.seeds
    floor_med = np.median(floors.nearest[:, S], 1)
    pos_test = np.median(fig4.table("articulated", "test")[:, S], 1)
    resid = np.median(target.test, 1)
    out.update(art_floor_nn=[float(v) for v in floor_med],
               art_floor_poly=[float(v) for v in np.median(floors.polynomial[:, S], 1)],
               art_floor_agreement=float(np.max(np.abs(floors.polynomial[big] / floors.nearest[big] - 1))),
               art_check_seeds=len(S), art_check_position_mse=[float(v) for v in pos_test],
               art_residual_mse=[float(v) for v in resid],
               art_residual_train_mse=[float(v) for v in np.median(target.train, 1)],
               art_residual_stop_reasons=sorted({r["stop"] for r in target.results.values()}),
               art_floor_over_n1_3up=[float(v) for v in verdict["floor_over_n1"][big]],
               art_floor_over_n1_text=Markdown(", ".join(f"{v:.0f}×" for v in verdict["floor_over_n1"][big])),
               art_net_over_floor_max=float((pos_test[big] / floor_med[big]).max()),
               art_resid_over_floor_max=float((resid[big] / floor_med[big]).max()))
    # check 4: more data
    size_art = np.array([sizes["articulated", m]["test"] for m in s.data_sizes])
    out.update(data_sizes=list(s.data_sizes),
               size_articulated_mse=[float(v) for v in size_art],
               size_linear_mse=[float(sizes["linear", m]["test"]) for m in s.data_sizes],
               size_stop_reasons=sorted({r["stop"] for r in sizes.values()}),
               size_art_floor=float(floors.nearest[s.rep_n - 1, 0]),
               size_test_over_train_max=float(max(r["test"] / r["train"] for r in sizes.values())))
    return out
