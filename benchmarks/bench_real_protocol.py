"""The few-pose protocol of issue 11 (an external protocol) on the real UR10: series A,
train on N random grid poses, test on all the others, several seeds, *mean* distance in mm.

For each training size N and seed s the poses are split by
``np.random.default_rng(s).permutation``: the first N train, the other
11 911 - N test. Models (all with the base and tool estimated from the training
poses only):

* frames  -- nominal UR10 + base and probe offset (``method="frames"``);
* LM      -- ``method="lm"`` on positions (frames estimated first, then held);
* geo pos -- ``method="geometric"``: MDH errors + base + tool jointly, positions only,
  ridge toward the nominal table chosen by leave-one-pose-out CV inside the N poses;
* geo 6D  -- the same on positions *and* orientations, weighted by the tracker's
  median standard deviations of series B-D (series A has none; same tracker and
  T-Mac): sigma_position mm, sigma_orientation rad, printed below the table;
* hybrid_cv -- ``method="hybrid_cv"``: geo 6D, then joint error maps with the
  harmonics chosen by 5-fold CV inside the N poses, then a residual network (32x32 or
  64x64x64) tried on one of those folds; each stage only where it is significantly
  better there, else the result falls back to the stage before (geo 6D at worst);
* hybrid (optional, ``--network-hybrid``) -- today's ``method="hybrid"`` (LM, maps, network).

The "external" column is *not* measured here: it gives the figures of an external
protocol as the project's issue 11 reports them ("an external, published protocol on
the UR10 data ... the peer reports"), 80 poses: nominal + fitted frames 0.761 mm,
48-parameter geometric fit 0.421 +- 0.005 mm, learned correction about 0.74 mm. Issue 11
does not name the source, and we could not locate it, so the figures are quoted from the
issue only (they are not attributed to the data's authors) and kept apart from the
measured columns.

Run: ``python benchmarks/bench_real_protocol.py`` (default 80 poses x 10 seeds, 300 x 3,
2000 x 2; about 10 min on a shared 2-core machine), or e.g. ``--sizes 80 --seeds 3``.
"""
import argparse
import os
import time

# one BLAS thread: on a shared machine OpenBLAS's threads fight over the cores and a
# (12000, 36) Gram matrix takes 100 times longer; set the variable yourself to override
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import robocal  # noqa: E402

#: figures of an external protocol as issue 11 reports them (source not named there, not
#: located here); printed beside the measured columns, never computed
PEER = {80: {"frames": 0.761, "geometric": "0.421 ± 0.005", "learned": "≈ 0.74"}}
DEFAULT_SEEDS = {80: 10, 300: 3, 2000: 2}
MODELS = ("frames", "lm", "geo_pos", "geo_6d", "hybrid_cv")


def tracker_sigmas(path=None):
    """Median tracker standard deviations of series B-D: (mm, rad)."""
    data = [robocal.load_ipa(path, series=s) for s in "BCD"]
    return (float(np.median(np.concatenate([d.position_std for d in data]))),
            float(np.median(np.concatenate([d.orientation_std for d in data]))))


def run_split(robot, d, n, seed, sigmas, network_hybrid=False):
    """Mean test distance (mm) of every model for one split, and extras."""
    idx = np.random.default_rng(seed).permutation(len(d))
    tr, te = idx[:n], idx[n:]
    q, m = d.q[tr], d.measured_position[tr]
    common = dict(base="estimate", tool="estimate")
    sp, so = sigmas
    pose = dict(orientation=d.orientation[tr], sigma_position=sp, sigma_orientation=so)
    out, extra = {}, {}

    def score(name, res):
        out[name] = float(np.mean(np.linalg.norm(res.predict(d.q[te]) - d.measured_position[te], axis=1)))

    score("frames", robocal.calibrate(robot, q, m, method="frames", **common))
    score("lm", robocal.calibrate(robot, q, m, method="lm", **common))
    score("geo_pos", robocal.calibrate(robot, q, m, method="geometric", rng=seed,
                                       sigma_position=sp, **common))
    hyb = robocal.calibrate(robot, q, m, method="hybrid_cv", rng=seed, **pose, **common)
    score("geo_6d", hyb.parametric)
    score("hybrid_cv", hyb)
    extra["harmonics"] = hyb.harmonics
    extra["network"] = "x".join(map(str, hyb.network_choice.hidden or ())) or "none"
    extra["ridge"] = hyb.parametric.info["ridge"]
    if network_hybrid:
        score("hybrid", robocal.calibrate(robot, q, m, method="hybrid", rng=seed, **common))
    return out, extra


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[80, 300, 2000])
    ap.add_argument("--seeds", type=int, default=None,
                    help="seeds 0..K-1 for every size (default 10 / 3 / 2 for 80 / 300 / 2000)")
    ap.add_argument("--network-hybrid", action="store_true",
                    help="also today's method='hybrid' (LM + maps + network; slow)")
    ap.add_argument("--data", default=None, help="ipa-robot-accuracy folder")
    args = ap.parse_args(argv)
    if not robocal.ipa_data_available(args.data):
        print("ipa-robot-accuracy data not found (see robocal.data.ipa); nothing to run")
        return None
    robot = robocal.ur10()
    d = robocal.load_ipa(args.data, series="A")
    sigmas = tracker_sigmas(args.data)
    models = MODELS + (("hybrid",) if args.network_hybrid else ())
    table = {}
    for n in args.sizes:
        k = args.seeds if args.seeds is not None else DEFAULT_SEEDS.get(n, 3)
        rows, extras = [], []
        t0 = time.perf_counter()
        for seed in range(k):
            r, e = run_split(robot, d, n, seed, sigmas, args.network_hybrid)
            rows.append(r)
            extras.append(e)
            print(f"  N={n} seed {seed}: " + ", ".join(f"{m} {r[m]:.4f}" for m in models) +
                  f" | harmonics {e['harmonics']}, network {e['network']}, ridge {e['ridge']:g}",
                  flush=True)
        table[n] = {m: np.array([r[m] for r in rows]) for m in models}
        table[n]["harmonics"] = [e["harmonics"] for e in extras]
        table[n]["network"] = [e["network"] for e in extras]
        table[n]["ridge"] = [e["ridge"] for e in extras]
        table[n]["seconds"] = time.perf_counter() - t0
        table[n]["seeds"] = k
    print()
    print(f"UR10 series A ({len(d)} grid poses): train on N random poses, test on the other "
          f"{len(d)} - N; mean distance (mm), mean over seeds [min - max]")
    print(f"weights of geo 6D / hybrid_cv: sigma_position {sigmas[0]:.4f} mm, sigma_orientation "
          f"{sigmas[1] * 1e3:.4f} mrad (median tracker sigma of series B-D)")
    head = ("| N | seeds | " + " | ".join(models) + " | external protocol as reported in "
            "issue 11 (source not located; not measured) |")
    print(head)
    print("|" + "---|" * (len(models) + 3))
    for n, t in table.items():
        cells = [f"{t[m].mean():.3f} [{t[m].min():.3f}–{t[m].max():.3f}]" for m in models]
        peer = PEER.get(n)
        peer_s = (f"frames {peer['frames']}, geometric {peer['geometric']}, learned "
                  f"{peer['learned']}") if peer else "—"
        print(f"| {n} | {t['seeds']} | " + " | ".join(cells) + f" | {peer_s} |")
    print()
    for n, t in table.items():
        worse = int(np.sum(t["hybrid_cv"] > t["geo_6d"] + 1e-12))
        worse_lm = int(np.sum(t["hybrid_cv"] > t["lm"] + 1e-12))
        print(f"N={n}: hybrid_cv harmonics {t['harmonics']}, networks {t['network']}, geo 6D "
              f"ridges {t['ridge']}; hybrid_cv worse than its geometric stage on "
              f"{worse} seeds, worse than LM on {worse_lm}; {t['seconds']:.0f} s")
    return table


if __name__ == "__main__":
    main()
