"""Studies on measured data: how accuracy grows with the data, and honest validation splits.

* :func:`pose_density_study` -- the paper's data-density question (its Sect. 3, Fig. 7, on
  simulated robots) asked of real measurements: held-out accuracy of several models
  (frames only, LM, LM + joint maps, hybrid) against the number of training poses,
  over several seeds, always on the same test poses.
* :func:`plateau_sessions` and :func:`blocked_splits` -- sessions of a measurement
  series found from a logged quantity that stays constant within a session (the
  temperature of series C), and leave-one-session-out splits over them.
* :func:`harmonics_curve` and :func:`choose_split_harmonics` -- the joint maps' number of
  harmonics chosen by cross-validation on splits *inside* the training poses, the
  candidate range widened until the choice is not at its upper edge.
* :func:`validation_study` -- per outer split, harmonics chosen on inner splits of its
  training block only, then every model reported on the outer test poses.

The multi-split loops take an ``executor`` (anything with ``submit(fn, *args)``
returning futures with ``result()``, e.g. :class:`concurrent.futures.ProcessPoolExecutor`);
the tasks are module-level functions and the results come back in task order, so an
executor changes the wall time, never the numbers. Units: millimetres and radians.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from robocal._validate import check_float, check_int, check_rng
from robocal.calibration.core import calibrate
from robocal.calibration.joint_maps import (
    CANDIDATES,
    RIDGE,
    JointMap,
    JointRangeWarning,
    joint_map_design,
)
from robocal.calibration.report import accuracy_report
from robocal.kinematics.serial import SerialRobot, check_joints, check_positions

#: The models a study can fit, in the order they build on each other.
MODELS = ("frames", "lm", "maps", "hybrid")
#: Statistics of :class:`robocal.AccuracyReport` a study tabulates.
STATS = ("mean", "rms", "p90", "max")

__all__ = ['PoseDensityStudy', 'SplitHarmonicsChoice', 'SplitResult', 'blocked_splits', 'choose_split_harmonics', 'harmonics_curve', 'harmonics_ladder', 'inner_splits', 'plateau_sessions', 'pose_density_study', 'random_splits', 'validation_study']


# --------------------------------------------------------------------------- helpers
def _run(executor, fn, tasks: list) -> list:
    """``fn(*args)`` for every task, through ``executor.submit`` when given; task order."""
    if executor is None:
        return [fn(*args) for args in tasks]
    futures = [executor.submit(fn, *args) for args in tasks]
    return [f.result() for f in futures]


def _data(robot, q, measured):
    if not isinstance(robot, SerialRobot):
        raise ValueError(f"robot: expected a SerialRobot, got {type(robot).__name__}")
    q = check_joints(q, robot.n_joints, "q")
    if q.ndim != 2:
        raise ValueError(f"q: expected joints (N, {robot.n_joints}) rad, got shape {q.shape}")
    m = check_positions(measured, len(q), "measured", f"positions ({len(q)}, 3) mm like q")
    return q, m


def _rows(rows, n: int, name: str) -> np.ndarray:
    r = np.asarray(rows)
    if r.ndim != 1 or r.dtype.kind not in "iu":
        raise ValueError(f"{name}: expected a 1-D array of row indices, got dtype {r.dtype}, "
                         f"shape {r.shape}")
    bad = (r < 0) | (r >= n)
    if bad.any():
        raise ValueError(f"{name}: row indices {r[bad][:5].tolist()} outside [0, {n})")
    if len(np.unique(r)) != len(r):
        raise ValueError(f"{name}: repeated row indices")
    return r.astype(int)


def fit_models(robot, q, measured, models=MODELS, harmonics="auto", rng=None,
               hybrid_options=None) -> dict:
    """Fit the study's models on one training set; name -> ``predict(q)`` callable.

    ``"frames"``: the nominal robot with base and tool estimated
    (``calibrate(method="frames")``); ``"lm"``: frames + the MDH errors by LM;
    ``"maps"``: LM + joint error maps; ``"hybrid"``: LM + maps + the residual
    network (``calibrate(method="hybrid")``). With ``"hybrid"`` the LM and maps
    models are its own first two stages; ``harmonics`` ("auto" or a number, 0 for
    none) sets the maps of both; ``hybrid_options`` go to the hybrid (e.g.
    ``epochs``). Also returns the fitted results under ``"_results"``.
    """
    unknown = sorted(set(models) - set(MODELS))
    if unknown:
        raise ValueError(f"models: unknown {unknown}; valid are {list(MODELS)}")
    frames = dict(base="estimate", tool="estimate")
    out, results = {}, {}
    if "frames" in models:
        results["frames"] = calibrate(robot, q, measured, method="frames", **frames)
        out["frames"] = results["frames"].predict
    if "hybrid" in models:
        hy = calibrate(robot, q, measured, method="hybrid", rng=rng, harmonics=harmonics,
                       **frames, **(hybrid_options or {}))
        results["hybrid"] = hy
        out.update(lm=hy.parametric.predict, maps=hy.predict_map, hybrid=hy.predict)
    elif "lm" in models or "maps" in models:
        lm = calibrate(robot, q, measured, method="lm", **frames)
        results["lm"] = lm
        out["lm"] = lm.predict
        if "maps" in models:
            from robocal.calibration.joint_maps import fit_joint_map, select_harmonics
            h = select_harmonics(lm.robot, q, measured) if harmonics == "auto" else harmonics
            if h:
                jmap = fit_joint_map(lm.robot, q, measured, h)
                results["maps"] = jmap
                out["maps"] = lambda x, j=jmap, r=lm.robot: j.predict(r, x)
            else:
                out["maps"] = lm.predict
    out = {k: out[k] for k in models}
    out["_results"] = results
    return out


def _reports(fitted: dict, q, measured) -> dict:
    with warnings.catch_warnings():        # test poses beyond a small training set's range
        warnings.simplefilter("ignore", JointRangeWarning)
        return {k: accuracy_report(f(q), measured) for k, f in fitted.items()
                if not k.startswith("_")}


# --------------------------------------------------------------------------- density
@dataclass(frozen=True)
class PoseDensityStudy:
    """Held-out accuracy against training-set size (see :func:`pose_density_study`).

    Attributes
    ----------
    sizes : tuple of int
        Training poses, increasing.
    seeds : tuple of int
        One random draw of training poses (and network seed) each.
    models : tuple of str
    reports : dict
        ``reports[model][i][k]``: the :class:`robocal.AccuracyReport` of ``model``
        trained on ``sizes[i]`` poses with ``seeds[k]``, on the test poses (None
        above the model's ``max_sizes`` entry).
    n_test : int
        Test poses (the same for every size and seed).
    """

    sizes: tuple
    seeds: tuple
    models: tuple
    reports: dict = field(repr=False)
    n_test: int = 0

    def values(self, model: str, stat: str = "mean") -> np.ndarray:
        """(n_sizes, n_seeds) array of one statistic (mm), e.g. ``"mean"`` or ``"p90"``."""
        if model not in self.reports:
            raise ValueError(f"model: expected one of {list(self.reports)}, got {model!r}")
        if stat not in STATS:
            raise ValueError(f"stat: expected one of {list(STATS)}, got {stat!r}")
        return np.array([[np.nan if r is None else getattr(r, stat) for r in row]
                         for row in self.reports[model]], dtype=float)

    def curve(self, model: str, stat: str = "mean") -> np.ndarray:
        """The seed mean of :meth:`values`: (n_sizes,) mm."""
        return self.values(model, stat).mean(axis=1)

    def poses_to_reach(self, model: str, level: float, stat: str = "mean") -> float:
        """Training poses at which the seed-mean curve first reaches ``level`` mm.

        Linear interpolation of log(error) against log(poses) (a power law between
        them) across the two sizes that bracket the first crossing; ``sizes[0]`` when the smallest size already reaches it
        (then the true number is at most that), NaN when no size reaches it.

        >>> s = PoseDensityStudy((10, 100), (0,), ("lm",), {"lm": [[_Stat(1.0)], [_Stat(0.1)]]})
        >>> round(s.poses_to_reach("lm", 0.316), 1)
        31.6
        """
        if not level > 0:
            raise ValueError(f"level: expected an accuracy > 0 mm, got {level!r}")
        c = self.curve(model, stat)
        hit = np.flatnonzero(c <= level)
        if hit.size == 0:
            return float("nan")
        k = int(hit[0])
        if k == 0:
            return float(self.sizes[0])
        x0, x1 = np.log(self.sizes[k - 1]), np.log(self.sizes[k])
        t = (np.log(c[k - 1]) - np.log(level)) / (np.log(c[k - 1]) - np.log(c[k]))
        return float(np.exp(x0 + t * (x1 - x0)))

    def stops_improving(self, model: str, stat: str = "mean", rel: float = 0.05) -> int:
        """The smallest size from which the seed-mean curve stays within ``rel`` of its
        best value (its minimum over all sizes): where more data stops paying."""
        c = self.curve(model, stat)
        c = c[np.isfinite(c)]           # the sizes the model was run at
        ok = c <= (1.0 + rel) * c.min()
        k = next(i for i in range(len(c)) if ok[i:].all())
        return int(self.sizes[k])


@dataclass(frozen=True)
class _Stat:      # a stand-in report for the doctest above
    mean: float


def density_task(robot, q_train, m_train, q_test, m_test, models, hybrid_options,
                 seed) -> dict:
    """One cell of :func:`pose_density_study`: fit ``models`` on the training poses, report on
    the test poses; model -> :class:`robocal.AccuracyReport`."""
    if not models:
        return {}
    fitted = fit_models(robot, q_train, m_train, models, rng=seed,
                        hybrid_options=hybrid_options)
    return _reports(fitted, q_test, m_test)


def pose_density_study(robot, q, measured, sizes, test, pool=None, seeds=(0, 1, 2),
                  models=MODELS, hybrid_options=None, max_sizes=None,
                  executor=None) -> PoseDensityStudy:
    """Held-out accuracy of calibration models against the number of training poses.

    For every seed the ``pool`` is shuffled once (``np.random.default_rng(seed)``)
    and size ``n`` trains on its first ``n`` poses, so the training sets of one seed
    are nested; every model is scored on the same ``test`` poses. A size equal to
    the whole pool trains every seed on the same poses: there the deterministic
    models (frames, LM, maps) are fitted once and their reports shared.

    Parameters
    ----------
    robot : SerialRobot
        Nominal robot; the measurements are a probe in a tracker's frame (the
        frames are estimated, ``base=tool="estimate"``).
    q : (N, n) array
        Joints, rad.
    measured : (N, 3) array
        Measured probe positions, mm.
    sizes : sequence of int
        Training poses, increasing, each at most ``len(pool)``.
    test : (T,) int array
        Rows scored; never trained on.
    pool : (P,) int array, optional
        Rows the training sets are drawn from (default: all rows not in ``test``).
    seeds : sequence of int
        One draw (and network seed) each.
    models : sequence of str
        Of :data:`MODELS`.
    hybrid_options : dict, optional
        Options of ``calibrate(method="hybrid")``, e.g. ``{"epochs": 100}``.
    max_sizes : dict, optional
        model -> largest size it is fitted at (e.g. ``{"hybrid": 1000}`` to spare
        the network's training time); its reports above are None.
    executor : optional
        ``executor.submit(fn, *args)``; None runs the tasks one after another.

    Returns
    -------
    PoseDensityStudy

    Examples
    --------
    >>> from robocal import kr6r900, make_dataset, random_errors
    >>> r = kr6r900(); true = r.with_errors(random_errors(r, rng=0))
    >>> d = make_dataset(r, true, 200, rng=1, noise=0.01)
    >>> s = pose_density_study(r, d.q, d.measured_position, [30, 150], np.arange(150, 200),
    ...                   seeds=[0], models=["frames", "lm"])
    >>> bool(s.curve("lm")[-1] < s.curve("frames")[-1])
    True
    """
    q, m = _data(robot, q, measured)
    test = _rows(test, len(q), "test")
    pool = np.setdiff1d(np.arange(len(q)), test) if pool is None else _rows(pool, len(q), "pool")
    if np.intersect1d(pool, test).size:
        raise ValueError(f"pool, test: {np.intersect1d(pool, test).size} rows are in both; "
                         "the test poses must never be trained on")
    sizes = tuple(int(n) for n in sizes)
    if not sizes or list(sizes) != sorted(set(sizes)) or sizes[0] < 3 or sizes[-1] > len(pool):
        raise ValueError(f"sizes: expected increasing distinct sizes in [3, {len(pool)}] (the "
                         f"pool), got {list(sizes)}")
    seeds = tuple(check_int(s, f"seeds[{i}]", minimum=0) for i, s in enumerate(seeds))
    models = tuple(models)
    if not seeds:
        raise ValueError("seeds: expected at least one seed")
    unknown = sorted(set(models) - set(MODELS))
    if unknown:
        raise ValueError(f"models: unknown {unknown}; valid are {list(MODELS)}")
    limits = dict(max_sizes or {})
    if set(limits) - set(models):
        raise ValueError(f"max_sizes: models {sorted(set(limits) - set(models))} are not in "
                         f"models {list(models)}")
    tasks, same = [], {}
    for s_idx, seed in enumerate(seeds):
        order = np.random.default_rng(seed).permutation(pool)
        for n in sizes:
            rows = order[:n]
            run = tuple(k for k in models if n <= limits.get(k, n))
            if n == len(pool) and s_idx > 0 and "hybrid" not in run:
                # the whole pool: every seed trains the same deterministic models on the
                # same poses, so the first seed's numbers are these seeds' numbers too
                same[len(tasks)] = sizes.index(n)
                run = ()
            tasks.append((robot, q[rows], m[rows], q[test], m[test], run, hybrid_options,
                          seed))
    done = _run(executor, density_task, tasks)
    for t, i in same.items():
        done[t] = done[i]
    reports = {k: [[done[s * len(sizes) + i].get(k) for s in range(len(seeds))]
                   for i in range(len(sizes))] for k in models}
    return PoseDensityStudy(sizes, seeds, models, reports, int(len(test)))


# --------------------------------------------------------------------------- sessions, splits
def plateau_sessions(values, min_fraction: float = 0.05, tol: float = 0.0) -> np.ndarray:
    """Sessions of a series from a logged value that is constant within a session.

    Rows are taken in file (time) order. Runs of consecutive rows whose value stays
    within ``tol`` of the run's first value are found; runs of at least
    ``min_fraction`` of the rows are the plateaus, and the rows between two
    plateaus (a warm-up, a sensor toggling between two readings) are split at the
    midpoint between them.

    Parameters
    ----------
    values : (N,) array
        E.g. the temperature log, in file order.
    min_fraction : float
        Shortest plateau, as a share of the rows, in (0, 0.5].
    tol : float
        Largest change within a run (same unit as ``values``).

    Returns
    -------
    (N,) int array
        Session label 0, 1, ... of every row, in time order.

    Raises
    ------
    ValueError
        Fewer than two plateaus (no sessions to block on), or bad arguments.

    Examples
    --------
    >>> t = np.r_[np.full(10, 21.7), [21.8, 21.9], np.full(12, 22.1), np.full(8, 22.0)]
    >>> plateau_sessions(t, 0.2).tolist()
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 2, 2, 2]
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or len(v) < 4 or not np.isfinite(v).all():
        raise ValueError(f"values: expected a finite 1-D log of at least 4 rows, got shape "
                         f"{v.shape}")
    if not 0 < min_fraction <= 0.5:
        raise ValueError(f"min_fraction: expected a share in (0, 0.5], got {min_fraction!r}")
    if not tol >= 0:
        raise ValueError(f"tol: expected a number >= 0, got {tol!r}")
    starts = [0]
    for i in range(1, len(v)):
        if abs(v[i] - v[starts[-1]]) > tol:
            starts.append(i)
    bounds = list(zip(starts, starts[1:] + [len(v)]))
    need = max(2, int(np.ceil(min_fraction * len(v))))
    plateaus = [(s, e) for s, e in bounds if e - s >= need]
    if len(plateaus) < 2:
        raise ValueError(f"values: found {len(plateaus)} plateau(s) of at least {need} rows "
                         f"(min_fraction={min_fraction}); no sessions to block on")
    labels = np.empty(len(v), dtype=int)
    cut = 0
    for k, ((_, e), (s_next, _)) in enumerate(zip(plateaus, plateaus[1:])):
        mid = (e + s_next) // 2
        labels[cut:mid] = k
        cut = mid
    labels[cut:] = len(plateaus) - 1
    return labels


def blocked_splits(labels) -> list:
    """Leave-one-group-out splits: for every group, (train rows, test rows).

    >>> [(tr.tolist(), te.tolist()) for tr, te in blocked_splits([0, 0, 1, 2, 2])]
    [([2, 3, 4], [0, 1]), ([0, 1, 3, 4], [2]), ([0, 1, 2], [3, 4])]
    """
    lab = np.asarray(labels)
    if lab.ndim != 1 or len(lab) == 0:
        raise ValueError(f"labels: expected a 1-D array of group labels, got shape {lab.shape}")
    if lab.dtype.kind == "f" and not np.all(np.isfinite(lab)):
        bad = np.flatnonzero(~np.isfinite(lab))[:10].tolist()
        raise ValueError(f"labels: NaN/inf group labels in rows {bad}")
    groups = np.unique(lab)
    if len(groups) < 2:
        raise ValueError(f"labels: expected at least two groups, got {groups.tolist()}")
    return [(np.flatnonzero(lab != g), np.flatnonzero(lab == g)) for g in groups]


def random_splits(rows, folds: int = 3, rng=None) -> list:
    """K-fold splits of ``rows`` (indices) in a random order: (train rows, test rows) each.

    >>> [len(te) for _, te in random_splits(np.arange(10), 3, rng=0)]
    [4, 3, 3]
    """
    rows = np.asarray(rows)
    if isinstance(folds, bool) or not isinstance(folds, (int, np.integer)) or \
            not 2 <= folds <= len(rows):
        raise ValueError(f"folds: expected an integer in [2, {len(rows)}], got {folds!r}")
    parts = np.array_split(check_rng(rng).permutation(rows), folds)
    return [(np.sort(np.concatenate(parts[:k] + parts[k + 1:])), np.sort(p))
            for k, p in enumerate(parts)]


def inner_splits(train, labels=None, folds: int = 3, rng=None) -> list:
    """Validation splits inside a training block (row indices of the whole series).

    With ``labels`` (a session per row of the series) and at least two sessions in
    ``train``: leave one of those sessions out; otherwise ``folds`` random folds.
    """
    train = np.asarray(train)
    if labels is not None:
        lab = np.asarray(labels)[train]
        if len(np.unique(lab)) >= 2:
            return [(train[tr], train[te]) for tr, te in blocked_splits(lab)]
    return random_splits(train, folds, rng)


# --------------------------------------------------------------------------- harmonics
def _split_lm(robot, q, m, train) -> SerialRobot:
    """Frames and LM fitted on one split's training rows: the calibrated robot."""
    return calibrate(robot, q[train], m[train], method="lm", base="estimate",
                     tool="estimate").robot


def _curve_one(lm_robot, q, m, train, val, candidates, ridge) -> np.ndarray:
    """Mean held-out distance (mm) of LM + maps for every candidate H (0: LM alone)."""
    r = lm_robot
    qt, mt, qv, mv = q[train], m[train], q[val], m[val]
    errs = []
    h_max = max([int(c) for c in candidates] + [1])
    A = joint_map_design(r, qt, h_max).reshape(3 * len(qt), -1)
    b = (mt - r.fk(qt)[:, :3, 3]).ravel()
    AtA, Atb = A.T @ A, A.T @ b
    del A
    n = r.n_joints
    cols = np.arange(AtA.shape[1]).reshape(n, h_max, 2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JointRangeWarning)
        for h in (int(c) for c in candidates):
            if h == 0:
                p = r.fk(qv)[:, :3, 3]
            else:
                idx = cols[:, :h].ravel()
                M = AtA[np.ix_(idx, idx)]
                lam = ridge * np.trace(M) / len(M)
                coef = np.linalg.solve(M + lam * np.eye(len(M)), Atb[idx])
                p = JointMap(coef.reshape(n, h, 2)).predict(r, qv)
            errs.append(float(np.mean(np.linalg.norm(p - mv, axis=1))))
    return np.array(errs)


def _check_splits(splits) -> list:
    splits = [(np.asarray(tr), np.asarray(va)) for tr, va in splits]
    if not splits:
        raise ValueError("splits: expected at least one (train, validation) split")
    return splits


def harmonics_curve(robot, q, measured, splits, candidates=CANDIDATES, ridge: float = RIDGE,
                    executor=None, lm_robots=None) -> np.ndarray:
    """Cross-validation curve of the joint maps' harmonics.

    For every split (train rows, validation rows): frames and LM fitted on the train
    rows (unless ``lm_robots`` gives them), then a joint map of every candidate H on
    the LM residual, scored by the mean distance on the validation rows. The maps of
    the curve are the first Gauss-Newton step of :func:`robocal.calibration.fit_joint_map` (the
    linear fit at the commanded joints), so one design matrix serves every candidate.

    Returns
    -------
    (n_splits, n_candidates) array, mm (candidate 0 is LM alone).
    """
    q, m = _data(robot, q, measured)
    cands = [int(c) for c in candidates]
    if not cands or min(cands) < 0:
        raise ValueError(f"candidates: expected harmonics >= 0, got {cands}")
    ridge = check_float(ridge, "ridge", minimum=0)
    splits = _check_splits(splits)
    if lm_robots is None:
        lm_robots = _run(executor, _split_lm, [(robot, q, m, tr) for tr, _ in splits])
    tasks = [(lr, q, m, tr, va, cands, ridge) for lr, (tr, va) in zip(lm_robots, splits)]
    return np.array(_run(executor, _curve_one, tasks))


@dataclass(frozen=True)
class SplitHarmonicsChoice:
    """Outcome of :func:`choose_split_harmonics`.

    candidates : tuple of int (0: no map); errors : (n_splits, n_candidates) mm;
    chosen : int, the candidate with the lowest split-mean error; limit : int, the
    most harmonics allowed (``max_share`` of the smallest training split's
    equations as coefficients); at_edge : bool, the choice is the largest
    candidate (the widening hit ``limit``, or ``widen=False``).
    """

    candidates: tuple
    errors: np.ndarray = field(repr=False)
    chosen: int
    limit: int
    at_edge: bool

    @property
    def curve(self) -> np.ndarray:
        """Split-mean error per candidate, mm."""
        return self.errors.mean(axis=0)


def harmonics_ladder(candidates, limit: int, factor: float = 1.5) -> list:
    """``candidates`` (with 0) up to ``limit``, then widened: each next value ``factor``
    times the last (at least one more), ending at ``limit``.

    >>> harmonics_ladder((2, 4, 8, 16, 24, 32), 80)
    [0, 2, 4, 8, 16, 24, 32, 48, 72, 80]
    """
    if not factor > 1:
        raise ValueError(f"factor: expected a number > 1, got {factor!r}")
    limit = check_int(limit, "limit", minimum=1)
    ladder = sorted({0} | {int(c) for c in candidates if 0 < int(c) <= limit})
    while ladder[-1] < limit:
        ladder.append(min(int(limit), max(ladder[-1] + 1, int(round(ladder[-1] * factor)))))
    return ladder


def choose_split_harmonics(robot, q, measured, splits, candidates=CANDIDATES, widen: bool = True,
                     factor: float = 1.5, max_share: float = 0.5, ridge: float = RIDGE,
                     executor=None) -> SplitHarmonicsChoice:
    """Choose the joint maps' harmonics on ``splits``, widening the range as needed.

    Starts from ``candidates`` (0, no map, is always included). While the best
    candidate is the largest one and ``widen`` is set, the next value of
    :func:`harmonics_ladder` (``factor`` times larger) joins the range and the
    curve is extended, up to ``limit``: at most ``max_share`` of the smallest
    training split's 3 N equations become the 2 n H coefficients (the ridge keeps
    the fits determined; the curve shows where they start to overfit). Frames and
    LM are fitted once per split.

    Examples
    --------
    >>> from robocal import kr6r900, make_dataset, random_errors
    >>> r = kr6r900(); d = make_dataset(r, r.with_errors(random_errors(r, rng=0)), 120, rng=1)
    >>> c = choose_split_harmonics(r, d.q, d.measured_position, random_splits(np.arange(120), 2, 0),
    ...                      candidates=(1, 2), widen=False)
    >>> c.candidates, c.errors.shape
    ((0, 1, 2), (2, 3))
    """
    q, m = _data(robot, q, measured)
    splits = _check_splits(splits)
    if not 0 < max_share <= 1:
        raise ValueError(f"max_share: expected a share in (0, 1], got {max_share!r}")
    n_min = min(len(tr) for tr, _ in splits)
    limit = max(1, int(max_share * 3 * n_min // (2 * robot.n_joints)))
    start = sorted({0} | {int(c) for c in candidates if 0 < int(c) <= limit})
    ladder = harmonics_ladder(start, limit, factor) if widen else start
    lm_robots = _run(executor, _split_lm, [(robot, q, m, tr) for tr, _ in splits])
    errors = harmonics_curve(robot, q, m, splits, start, ridge, executor, lm_robots)
    k = len(start)
    while widen and k < len(ladder) and int(np.argmin(errors.mean(axis=0))) == k - 1:
        errors = np.hstack([errors, harmonics_curve(robot, q, m, splits, [ladder[k]], ridge,
                                                    executor, lm_robots)])
        k += 1
    best = int(np.argmin(errors.mean(axis=0)))
    return SplitHarmonicsChoice(tuple(ladder[:k]), errors, int(ladder[best]), int(limit),
                           best == k - 1)


# --------------------------------------------------------------------------- validation
@dataclass(frozen=True)
class SplitResult:
    """One outer split of :func:`validation_study`: its name, sizes, the harmonics
    chosen on its inner splits, and the test reports of every model."""

    name: str
    n_train: int
    n_test: int
    choice: SplitHarmonicsChoice
    reports: dict
    result: object = field(default=None, repr=False, compare=False)


def validation_task(robot, q, m, name, train, test, inner, candidates, models,
                    hybrid_options, seed, keep) -> SplitResult:
    """One outer split: choose H on ``inner`` splits (rows inside ``train``), fit the
    models on ``train`` with it, report on ``test``."""
    if np.intersect1d(np.concatenate([np.concatenate(s) for s in inner]), test).size:
        raise ValueError(f"split {name!r}: inner splits use test rows")
    choice = choose_split_harmonics(robot, q, m, inner, candidates)
    fitted = fit_models(robot, q[train], m[train], models, harmonics=choice.chosen, rng=seed,
                        hybrid_options=hybrid_options)
    res = fitted["_results"].get("hybrid") if keep else None
    return SplitResult(str(name), int(len(train)), int(len(test)), choice,
                       _reports(fitted, q[test], m[test]), res)


def validation_study(robot, q, measured, splits, labels=None, folds: int = 3,
                     candidates=CANDIDATES, models=MODELS, hybrid_options=None, rng=0,
                     keep_results: bool = False, executor=None) -> list:
    """Outer splits with the maps' harmonics chosen on inner splits of each training block.

    Parameters
    ----------
    robot, q, measured
        Nominal robot, joints (N, n) rad, probe positions (N, 3) mm.
    splits : dict
        name -> (train rows, test rows) of the outer splits (random or blocked).
    labels : (N,) int array, optional
        Session of every row: inner splits leave one session of the training
        block out when it holds two or more (:func:`inner_splits`), else
        ``folds`` random folds.
    candidates : sequence of int
        Start of the harmonics range (:func:`choose_split_harmonics` widens it).
    models, hybrid_options
        As :func:`fit_models`.
    rng : int
        Seeds the inner random folds and the networks (split ``k`` uses ``rng + k``).
    keep_results : bool
        Keep each split's fitted hybrid in ``SplitResult.result``.
    executor : optional
        ``executor.submit(fn, *args)``; None runs the splits one after another.

    Returns
    -------
    list of SplitResult, in the order of ``splits``.
    """
    q, m = _data(robot, q, measured)
    if not isinstance(splits, dict) or not splits:
        raise ValueError("splits: expected a dict name -> (train rows, test rows)")
    tasks = []
    for k, (name, (train, test)) in enumerate(splits.items()):
        train, test = _rows(train, len(q), f"splits[{name!r}] train"), \
            _rows(test, len(q), f"splits[{name!r}] test")
        if np.intersect1d(train, test).size:
            raise ValueError(f"splits[{name!r}]: train and test share rows")
        inner = inner_splits(train, labels, folds, rng=int(rng) + k)
        tasks.append((robot, q, m, name, train, test, inner, tuple(candidates), tuple(models),
                      hybrid_options, int(rng) + k, bool(keep_results)))
    return _run(executor, validation_task, tasks)
