"""Chapter 7's lead result: few-pose calibration of the real UR10 on a peer's own draws.

The protocol is the one a published peer ran on series A of the ipa-robot-accuracy
data (the citation is :data:`PEER_SOURCE`, taken from ``../shared/peers/README.md``):
all rows of ``Series_A/measurements_grid.csv`` in file order; draw ``s`` trains on
``np.random.default_rng(1000 + s).permutation(n)[:80]`` and tests on every other
pose; the score is the mean Euclidean position error over the test poses, then the
mean and standard deviation (``np.std``, ddof 0) over the draws.

Examples
--------
>>> train, test = protocol_draw(10, 3, 0)
>>> len(train), len(test), sorted([*train, *test]) == list(range(10))
(3, 7, True)
>>> bool(np.all(protocol_draw(11911, 80, 0)[0] == np.random.default_rng(1000).permutation(11911)[:80]))
True
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass

import numpy as np

import robocal

#: the draws' seeds: draw s uses default_rng(SEED_BASE + s)
SEED_BASE = 1000
#: where the peer's figures come from (../shared/peers/README.md)
PEER_SOURCE = ("Mishchenko & Gavrilin, LawKAN code and reproduction artefacts, repository "
               "`occamolab/lawkan`, file `repro/json/X10_fk_calib_real.20261005-030254.json` at commit "
               "`90e3451646abc80b9de20a2162e6917227f31c9b`, fields "
               "`ipa_A.aggregate.N80.nominal_gap.pos_mean` and `ipa_A.aggregate.N80.screw_dense.pos_mean`")
#: the peer's published figures at N = 80 (mean ± std over its 10 draws, mm)
PEER_N80 = {"frames": (0.7613, 0.0057), "geometric": (0.4213, 0.0052)}
#: the peer's learned corrections on the same data (other seeds, 50-54; `G2a_ur10_isolated` artefact)
PEER_LEARNED = {"jointly with the geometry": (0.736, 0.169), "on the frozen geometric model": (0.433, 0.021),
                "geometry alone, same seeds": (0.429, 0.006)}
#: the peer's geometric figure at N = 80, as the book quotes it
PEER_TEXT = "{:.4f} ± {:.4f} mm (the peer's 48-parameter fit, N = 80)".format(*PEER_N80["geometric"])
MODELS = ("frames", "lm", "geometric", "hybrid_cv")
NAMES = {"frames": "nominal UR10 + fitted base and tool frames",
         "lm": "LM on positions (frames held)",
         "geometric": "joint frame + table fit: positions and orientations, base and tool jointly",
         "hybrid_cv": "cross-validated hybrid: + maps / network where CV inside the 80 poses supports them"}
SHORT = {"frames": "frames", "lm": "lm", "geometric": "geo", "hybrid_cv": "hyb"}


def protocol_draw(n_rows: int, n_train: int, s: int) -> tuple:
    """``(train, test)`` row indices of draw ``s``: the peer's permutation, split at ``n_train``."""
    if not 0 < n_train < n_rows:
        raise ValueError(f"n_train: expected 0 < n_train < {n_rows} rows, got {n_train}")
    perm = np.random.default_rng(SEED_BASE + s).permutation(n_rows)
    return perm[:n_train], perm[n_train:]


def _mean_distance(model, q, measured, outside: list | None = None) -> float:
    """Mean test distance; joint-range warnings are counted into ``outside`` instead of printed."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", robocal.calibration.JointRangeWarning)
        pred = model.predict(q)
    for w in caught:
        m = re.search(r"(\d+) of (\d+) poses", str(w.message))
        if issubclass(w.category, robocal.calibration.JointRangeWarning) and m and outside is not None:
            outside.append(int(m.group(1)))
        elif not issubclass(w.category, robocal.calibration.JointRangeWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return float(np.mean(np.linalg.norm(pred - measured, axis=1)))


@dataclass
class FewPoseStudy:
    n_train: int
    n_test: int
    draws: list
    scores: dict          # model -> [mean test distance per draw], mm
    floor: list           # the all-pose fit on each draw's test poses (a diagnostic), mm
    choices: list         # (harmonics, network hidden) the hybrid chose per draw
    outside: list         # per draw: test poses with a joint outside the range its maps were fitted on
    identified: object    # draw 0's identification table
    sigma_position: float
    sigma_orientation: float


def few_pose_study(robot, A, sigma_position: float, sigma_orientation: float, n_train: int = 80,
                   draws=range(10), progress: bool = True) -> FewPoseStudy:
    """Frames, LM, the joint frame + table fit and the CV hybrid on each of the peer's draws of series A."""
    draws = list(draws)
    kw = dict(base="estimate", tool="estimate")
    geo = dict(orientation=None, sigma_position=sigma_position, sigma_orientation=sigma_orientation)
    # a diagnostic, not a result: the same geometric model fitted on ALL poses (test poses included)
    geo_all = robocal.calibrate(robot, A.q, A.measured_position, method="geometric", prior="none",
                                **{**geo, "orientation": A.orientation}, **kw)
    scores = {m: [] for m in MODELS}
    floor, choices, outside, identified = [], [], [], None
    items = draws
    if progress:
        from tqdm.auto import tqdm
        items = tqdm(draws, desc=f"{n_train}-pose draws")
    for s in items:
        tr, te = protocol_draw(len(A), n_train, s)
        fits = {"frames": robocal.calibrate(robot, A.q[tr], A.measured_position[tr], method="frames", **kw),
                "lm": robocal.calibrate(robot, A.q[tr], A.measured_position[tr], method="lm", **kw)}
        hy = robocal.calibrate(robot, A.q[tr], A.measured_position[tr], method="hybrid_cv", rng=SEED_BASE + s,
                               **{**geo, "orientation": A.orientation[tr]}, **kw)
        fits.update(geometric=hy.parametric, hybrid_cv=hy)
        beyond = []
        for m in MODELS:
            scores[m].append(_mean_distance(fits[m], A.q[te], A.measured_position[te], beyond))
        outside.append(max(beyond, default=0))
        floor.append(_mean_distance(geo_all, A.q[te], A.measured_position[te]))
        choices.append((hy.harmonics, hy.network_choice.hidden))
        if identified is None:
            identified = hy.parametric.info["identified"]
    return FewPoseStudy(n_train, len(A) - n_train, draws, scores, floor, choices, outside, identified,
                        sigma_position, sigma_orientation)


def _mean_std(v) -> str:
    return f"{np.mean(v):.4f} ± {np.std(v):.4f}"


def summary_table(study: FewPoseStudy) -> tuple:
    """``(header, rows)``: ours (mean ± std over the draws, ddof 0) beside the peer's published figures."""
    peer = {"frames": "{:.4f} ± {:.4f}".format(*PEER_N80["frames"]),
            "geometric": "{:.4f} ± {:.4f} (a 48-parameter product-of-exponentials fit)".format(*PEER_N80["geometric"]),
            "lm": "—",
            "hybrid_cv": "learned corrections, other seeds: {:.3f} ± {:.3f} on the frozen geometry".format(
                *PEER_LEARNED["on the frozen geometric model"])}
    header = [f"series A, {study.n_train} training poses, {len(study.draws)} draws",
              "ours: mean test distance (mm), mean ± std over the draws", "range over the draws",
              "the peer, published (same protocol)"]
    rows = [[NAMES[m], _mean_std(v), f"{min(v):.3f} – {max(v):.3f}", peer[m]] for m, v in study.scores.items()]
    return header, rows


def draw_table(study: FewPoseStudy) -> tuple:
    """``(header, rows)``: every draw, every model, and what the hybrid chose."""
    header = ["draw s (seed 1000 + s)", "frames", "LM", "joint frame + table fit", "CV hybrid",
              "hybrid's choice (harmonics, network)", "test poses beyond the maps' joint range"]
    rows = [[s, *(f"{study.scores[m][i]:.4f}" for m in MODELS),
             "geometric fit only" if h == 0 and n is None else f"{h}, {n}", study.outside[i]]
            for i, (s, (h, n)) in enumerate(zip(study.draws, study.choices))]
    return header, rows


def identified_text(study: FewPoseStudy) -> str:
    """One paragraph: draw 0's rank, and its parameters by status (``IdentifiedParameters.by_status``)."""
    ident = study.identified
    by = ident.by_status()
    named = (("determined", "determined alone"), ("combination", "only in combinations"),
             ("weak", "weak (partly the prior's)"), ("not fitted", "not fitted (held at the nominal value)"))
    parts = [f"{label}: {', '.join(by.get(key, [])) or 'none'}" for key, label in named]
    return (f"**What {study.n_train} grid poses determine** (draw 0, positions and orientations; rank "
            f"{ident.rank} of {ident.n_parameters}): " + "; ".join(parts) + ".")


def plot_draws(study: FewPoseStudy):
    """Each draw's mean test distance per model, the peer's mean ± std as bands; legend outside."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4))
    x = np.arange(len(study.draws))
    for k, m in enumerate(MODELS):
        ax.plot(x, study.scores[m], "o-", color=f"C{k}", label=NAMES[m].split(":")[0])
    for m, color in (("frames", "C0"), ("geometric", "C2")):
        mu, sd = PEER_N80[m]
        ax.axhspan(mu - sd, mu + sd, color=color, alpha=0.15)
        ax.axhline(mu, color=color, ls="--", lw=1, label=f"the peer, {m}: mean ± std")
    ax.set(xlabel="draw s", ylabel="mean test distance (mm)", xticks=x)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=11, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    return fig


KEYS = ("ur10_proto_n_test", "ur10_proto_sigma_p", "ur10_proto_sigma_o_mrad", "ur10_proto_frames_mean",
        "ur10_proto_lm_mean", "ur10_proto_lm_min", "ur10_proto_lm_max", "ur10_proto_geo_mean",
        "ur10_proto_geo_min", "ur10_proto_geo_max", "ur10_proto_hyb_mean", "ur10_proto_hyb_min",
        "ur10_proto_hyb_max", "ur10_proto_fallbacks", "ur10_proto_rank", "ur10_proto_n_params",
        "ur10_proto_n_determined", "ur10_proto_hyb_worse", "ur10_proto_geo_std", "ur10_proto_floor_min",
        "ur10_proto_floor_max", "ur10_proto_excess_min", "ur10_proto_excess_max", "ur10_proto_geo_spread",
        "ur10_proto_lm_spread", "ur10_proto_geo_vs_ext", "ur10_proto_narrower", "ur10_proto_hyb_vs_geo",
        "ur10_proto_frames_std", "ur10_proto_hyb_std", "ur10_proto_outside_max")
MD_KEYS = ("ur10_proto_geo_vs_ext_md", "ur10_proto_spread_md", "ur10_proto_hyb_vs_geo_md")


def values(study: FewPoseStudy) -> dict:
    """Every number the chapter's prose and its test read; the comparisons' words follow from signs."""
    from IPython.display import Markdown

    sc = study.scores
    out = {"ur10_proto_n_test": float(study.n_test), "ur10_proto_sigma_p": study.sigma_position,
           "ur10_proto_sigma_o_mrad": 1e3 * study.sigma_orientation, "ur10_proto_draws": list(study.draws),
           "ur10_peer_geo_text": PEER_TEXT, "ur10_proto_outside_max": float(max(study.outside, default=0))}
    for m, key in SHORT.items():
        out[f"ur10_proto_{key}_mean"] = float(np.mean(sc[m]))
        out[f"ur10_proto_{key}_min"] = float(np.min(sc[m]))
        out[f"ur10_proto_{key}_max"] = float(np.max(sc[m]))
        out[f"ur10_proto_{key}_std"] = float(np.std(sc[m]))     # ddof 0, as the peer reports
    ident = study.identified
    excess = np.asarray(sc["geometric"]) - np.asarray(study.floor)
    geo_mean, hyb_mean = out["ur10_proto_geo_mean"], out["ur10_proto_hyb_mean"]
    spread = {m: float(np.max(v) - np.min(v)) for m, v in sc.items()}
    ext, ext_sd = PEER_N80["geometric"]
    vs_ext = -1 if geo_mean < ext - ext_sd else 1 if geo_mean > ext + ext_sd else 0
    narrower = int(spread["geometric"] < spread["lm"])
    hyb_vs_geo = 0 if abs(hyb_mean - geo_mean) <= 1e-12 else int(np.sign(hyb_mean - geo_mean))
    out.update(ur10_proto_fallbacks=float(sum(h == 0 and n is None for h, n in study.choices)),
               ur10_proto_hyb_worse=float(sum(h > g + 1e-12 for h, g in zip(sc["hybrid_cv"], sc["geometric"]))),
               ur10_proto_rank=float(ident.rank), ur10_proto_n_params=float(ident.n_parameters),
               ur10_proto_n_determined=float(len(ident.by_status().get("determined", []))),
               ur10_proto_floor_min=float(np.min(study.floor)), ur10_proto_floor_max=float(np.max(study.floor)),
               ur10_proto_excess_min=float(np.min(excess)), ur10_proto_excess_max=float(np.max(excess)),
               ur10_proto_geo_spread=spread["geometric"], ur10_proto_lm_spread=spread["lm"],
               ur10_proto_geo_vs_ext=float(vs_ext), ur10_proto_narrower=float(narrower),
               ur10_proto_hyb_vs_geo=float(hyb_vs_geo),
               ur10_proto_geo_vs_ext_md=Markdown({-1: "below the peer's band (mean ± std)",
                                                  1: "above the peer's band (mean ± std)",
                                                  0: "inside the peer's band (mean ± std)"}[vs_ext]),
               ur10_proto_spread_md=Markdown(["not narrower", "narrower"][narrower]),
               ur10_proto_hyb_vs_geo_md=Markdown({-1: "lower than", 0: "equal to", 1: "higher than"}[hyb_vs_geo]))
    return out


def values_without_data() -> dict:
    """The same keys when the data is absent: NaN numbers and a sentence saying so."""
    from IPython.display import Markdown

    return {**{k: float("nan") for k in KEYS}, **{k: Markdown("(not computed: no data)") for k in MD_KEYS},
            "ur10_proto_draws": [], "ur10_peer_geo_text": PEER_TEXT}
