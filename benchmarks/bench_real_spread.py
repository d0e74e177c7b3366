"""Why the 80-pose geometric fit of issue 11 varies from draw to draw (UR10, series A).

Protocol of issue 11: draw ``d`` trains on ``np.random.default_rng(d).permutation(11911)[:80]``
and tests on all the other poses (mean distance, mm). The fit is that of
``calibrate(method="geometric", orientation=..., sigma_position=..., sigma_orientation=...)``
(MDH errors + base + full tool pose on 6-D residuals), re-implemented here on the package's
private Gauss-Newton pieces so that the *solver* can be swapped:

* ``tsvd k``  -- truncated SVD of the column-scaled identification Jacobian, rank ``k``
  chosen by linearised leave-one-pose-out (LOO) or 5-fold CV inside the 80 poses;
* ``prior``   -- a Gaussian prior toward the nominal table with one scale for lengths (mm)
  and one for angles (rad), "manufacturing tolerances" from a 4 x 4 grid
  (0.03 - 1 mm, 0.03 - 1 mrad, in units of the fit's own residual level), chosen by LOO
  (minimum, or only where significantly better than no prior);
* ``subset``  -- reduced parameter sets (no twists; joint offsets + d only);
* ``robust``  -- IRLS with Huber (c = 1.5) / Cauchy (c = 2.4) weights on each pose's whitened
  6-D residual norm (in units of its median);
* diagnostics: each draw's floor (the same model fitted on *all* poses, scored on the draw's
  test poses -- it sees the test poses and is a diagnostic only), the training residual RMS,
  the largest pose residual / RMS, and the mean position prediction variance over the grid
  (training joints only) as a design measure.

Test errors are printed for every candidate so that the choice made on the training poses can
be compared with the hindsight best ("oracle", which looks at the test poses and is not a
method). Run: ``python benchmarks/bench_real_spread.py [--draws 10]`` (about 1 min).
"""
import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import robocal  # noqa: E402
from robocal.calibration import geometric as cp  # noqa: E402
from robocal.calibration.core import _estimated_frames  # noqa: E402

N_TRAIN = 80


def setup(data_path=None):
    a = robocal.load_ipa(data_path, series="A")
    sig = [robocal.load_ipa(data_path, series=s) for s in "BCD"]
    sp = float(np.median(np.concatenate([d.position_std for d in sig])))
    so = float(np.median(np.concatenate([d.orientation_std for d in sig])))
    return a, sp, so


def problem(a, rows, sp, so):
    framed, _ = _estimated_frames(robocal.ur10(), a.q[rows], a.measured_position[rows], "estimate",
                                  "estimate")
    n = len(rows)
    return framed, cp._Data(a.q[rows], a.measured_position[rows], a.orientation[rows],
                            np.full((n, 3), 1 / sp), np.full((n, 3), 1 / so))


def linearise(robot, data, st):
    act = cp._active(robot.n_joints, True)
    r, J = cp._residual_jacobian(robot, data, st.errors, st.base, st.tool)
    return r, J[:, act], act


def gain(J, kind, arg):
    """Column scales and the generalised inverse G (scaled coordinates) of one solver."""
    sc = np.linalg.norm(J, axis=0)
    sc = np.where(sc > 1e-12 * sc.max(), sc, 1.0)
    Js = J / sc
    if kind == "tsvd":
        _, s, vt = np.linalg.svd(Js, full_matrices=False)
        k = min(arg, int(np.sum(s > 1e-6 * s[0])))   # never beyond the numerical rank
        G = (vt[:k].T / s[:k] ** 2) @ vt[:k]
    elif kind == "subset":
        G = np.zeros((Js.shape[1],) * 2)
        G[np.ix_(arg, arg)] = np.linalg.pinv(Js[:, arg].T @ Js[:, arg], rcond=1e-12,
                                             hermitian=True)
    else:                                             # "prior": arg = prior std per column
        # pinv, not inv: a loose prior leaves the exact redundancies (d2/d3/d4, joint 1 with
        # the base, joint 6 with the tool) minimum-norm, as the plain fit does
        G = np.linalg.pinv(Js.T @ Js + np.diag(1 / (arg * sc) ** 2), rcond=1e-12,
                           hermitian=True)
    return sc, G


def fit(robot, data, kind="tsvd", arg=36, iterations=15):
    n = robot.n_joints
    st = cp._start(robot, data)
    for _ in range(iterations):
        r, J, act = linearise(robot, data, st)
        sc, G = gain(J, kind, arg)
        g = (J / sc).T @ r
        if kind == "prior":                            # pull the MDH errors toward 0
            x = np.zeros(J.shape[1])
            x[:4 * n] = st.errors
            g = g + x * sc / (arg * sc) ** 2
        step = np.zeros(4 * n + 12)
        step[act] = -(G @ g) / sc
        st = cp._apply_step(st, step, n)
        if np.max(np.abs(step[act] * sc)) < 1e-10:
            break
    return st


def loo_sq(robot, data, st, kind, arg):
    """Linearised leave-one-pose-out squared position errors (N,) mm^2."""
    r, J, _ = linearise(robot, data, st)
    sc, G = gain(J, kind, arg)
    Jb = (J / sc).reshape(len(data.q), 6, -1)
    H = np.einsum("nik,njk->nij", Jb @ G, Jb)
    e = np.linalg.solve(np.eye(6) - H, r.reshape(-1, 6)[..., None])[..., 0][:, :3] / data.w_pos
    return np.sum(e * e, axis=1)


def kfold_sq(robot, data, kind, arg, folds=5, seed=0):
    ids = np.random.default_rng(seed).permutation(np.arange(len(data.q)) % folds)
    sq = np.zeros(len(data.q))
    for f in range(folds):
        st = fit(robot, data.rows(np.flatnonzero(ids != f)), kind, arg)
        he = np.flatnonzero(ids == f)
        d = predict(robot, st, data.q[he]) - data.position[he]
        sq[he] = np.sum(d * d, axis=1)
    return sq


def predict(robot, st, q):
    return cp._end_robot(robot, st.errors, st.base, st.tool).fk(q)[:, :3, 3]


def irls(robot, data, kind, c, outer=6):
    w = np.ones(len(data.q))
    for _ in range(outer):
        sw = np.sqrt(w)[:, None]
        st = fit(robot, cp._Data(data.q, data.position, data.orientation, data.w_pos * sw,
                                 data.w_ori * sw))
        r, _, _ = linearise(robot, data, st)
        u = np.linalg.norm(r.reshape(-1, 6), axis=1)
        u = u / np.median(u)
        w = np.where(u <= c, 1.0, c / u) if kind == "huber" else 1 / (1 + (u / c) ** 2)
    return st


def significant(sq, best, ref):
    """True when candidate ``best`` is significantly better than ``ref`` (paired, 2 SE)."""
    d = sq[ref] - sq[best]
    return d.mean() > 2 * d.std(ddof=1) / np.sqrt(len(d))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=10)
    ap.add_argument("--data", default=None)
    ap.add_argument("--plain-only", action="store_true",
                    help="only the plain fit and the diagnostics (e.g. with --draws 50: the "
                         "draws' standard deviation and the range to expect of 10 draws)")
    args = ap.parse_args(argv)
    if not robocal.ipa_data_available(args.data):
        print("ipa-robot-accuracy data not found; nothing to run")
        return None
    a, sp, so = setup(args.data)
    names = cp.parameter_names(6)
    is_angle = np.array([nm.startswith(("dalpha", "dtheta")) for nm in names[:24]])
    no_alpha = np.array([not nm.startswith("dalpha") for nm in names[:36]])
    theta_d = np.array([not nm.startswith(("dalpha", "da")) for nm in names[:36]])
    ranks = list(range(20, 31))
    tols = [(sl, sa) for sl in (0.03, 0.1, 0.3, 1.0) for sa in (3e-5, 1e-4, 3e-4, 1e-3)]
    rob_all, dat_all = problem(a, np.arange(len(a)), sp, so)
    st_all = fit(rob_all, dat_all)
    qw = a.q[::10]
    cols = ("plain", "tsvd_loo", "tsvd_5fold", "prior_loo_min", "prior_loo_sig",
            "no_alpha", "theta_d", "huber", "cauchy", "oracle_tsvd", "oracle_prior")
    rows = []
    for draw in range(args.draws):
        idx = np.random.default_rng(draw).permutation(len(a))
        tr, te = idx[:N_TRAIN], idx[N_TRAIN:]
        robot, data = problem(a, tr, sp, so)

        def test(st):
            return float(np.mean(np.linalg.norm(predict(robot, st, a.q[te]) - a.measured_position[te],
                                                 axis=1)))
        out = {}
        plain = fit(robot, data)
        out["plain"] = test(plain)
        if not args.plain_only:
            t_k = [test(fit(robot, data, "tsvd", k)) for k in ranks]
            l_k = [loo_sq(robot, data, fit(robot, data, "tsvd", k), "tsvd", k) for k in ranks]
            out["tsvd_loo"] = t_k[int(np.argmin([v.mean() for v in l_k]))]
            f_k = [kfold_sq(robot, data, "tsvd", k).mean() for k in ranks[-5:]]
            out["tsvd_5fold"] = t_k[len(ranks) - 5 + int(np.argmin(f_k))]
            f = np.sqrt(np.mean(linearise(robot, data, plain)[0].reshape(-1, 6)[:, :3] ** 2))
            t_p, l_p = [], []
            for sl, sa in tols:
                sig = np.full(36, np.inf)
                sig[:24] = np.where(is_angle, sa, sl) / f   # tolerance in the residual's units
                st = fit(robot, data, "prior", sig)
                t_p.append(test(st))
                l_p.append(loo_sq(robot, data, st, "prior", sig))
            l_plain = loo_sq(robot, data, plain, "tsvd", 36)
            b = int(np.argmin([v.mean() for v in l_p]))
            out["prior_loo_min"] = t_p[b] if l_p[b].mean() < l_plain.mean() else out["plain"]
            out["prior_loo_sig"] = (t_p[b] if significant({0: l_p[b], 1: l_plain}, 0, 1)
                                    else out["plain"])
            out["no_alpha"] = test(fit(robot, data, "subset", no_alpha))
            out["theta_d"] = test(fit(robot, data, "subset", theta_d))
            out["huber"] = test(irls(robot, data, "huber", 1.5))
            out["cauchy"] = test(irls(robot, data, "cauchy", 2.4))
            out["oracle_tsvd"] = min(t_k + [out["plain"]])
            out["oracle_prior"] = min(t_p + [out["plain"]])
        # diagnostics
        floor = float(np.mean(np.linalg.norm(predict(rob_all, st_all, a.q[te]) - a.measured_position[te],
                                             axis=1)))
        rp = np.linalg.norm(linearise(robot, data, plain)[0].reshape(-1, 6)[:, :3], axis=1) * sp
        r, J, act = linearise(robot, data, plain)
        sc, G = gain(J, "tsvd", 36)
        Jw = cp.pose_jacobian(cp._end_robot(robot, plain.errors, plain.base, plain.tool),
                              qw)[:, :3][:, :, act].reshape(-1, 36) / sc
        pv = float(np.einsum("ij,jk,ik->i", Jw, G, Jw).mean())
        out.update(floor=floor, train_rms=float(np.sqrt(np.mean(rp ** 2))),
                   max_over_rms=float(rp.max() / np.sqrt(np.mean(rp ** 2))), design_pv=pv)
        rows.append(out)
        print(f"draw {draw}: " + ", ".join(f"{k} {v:.4g}" for k, v in out.items()), flush=True)
    print()
    print(f"series A, {N_TRAIN} training poses, draws 0-{args.draws - 1}: mean test distance (mm)")
    print("| solver | mean | min | max | max - min |\n|---|---|---|---|---|")
    for c in (("plain",) if args.plain_only else cols):
        v = np.array([r[c] for r in rows])
        print(f"| {c} | {v.mean():.4f} | {v.min():.4f} | {v.max():.4f} | {np.ptp(v):.4f} |")
    e = np.array([r["plain"] for r in rows])
    ten = [np.ptp(np.random.default_rng(i).choice(e, 10, replace=False)) for i in range(2000)]
    print(f"plain: standard deviation over the draws {e.std(ddof=1):.4f} mm; max - min of 10 of "
          f"them (2000 random subsets): median {np.median(ten):.4f} mm, share <= 0.01 mm "
          f"{np.mean(np.asarray(ten) <= 0.01):.3f}" if len(e) >= 10 else "")
    for k in ("floor", "train_rms", "max_over_rms", "design_pv"):
        v = np.array([r[k] for r in rows])
        print(f"{k}: {v.min():.4g} - {v.max():.4g}, correlation with the plain test error "
              f"{np.corrcoef(e, v)[0, 1]:+.2f}")
    return rows


if __name__ == "__main__":
    main()
