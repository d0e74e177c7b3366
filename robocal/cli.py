"""The ``robocal`` command line: calibrate, report, compensate, export.

::

    robocal calibrate MEASUREMENTS.csv --robot ROBOT --unit {rad,deg} --out PREFIX
                      [--method METHOD] [--frames {given,estimate}] [--holdout 0.2] [--seed 0]
                      [--fix NAME,...] [--max-rms MM] [--sigma-position MM]
                      [--sigma-orientation DEG] [--force] [-q]
    robocal report RESULT.json [--test MEASUREMENTS.csv --unit {rad,deg} [--plot FIGURE.png]]
    robocal compensate RESULT.json TARGETS.csv --unit {rad,deg} --out COMMANDS.csv [--force]
    robocal export RESULT.json --urdf OUT.urdf [--name NAME] [--template INPUT.urdf]
                   [--effort E] [--velocity V]
    robocal import-ur calibration.conf --model ur10 --out ROBOT.toml
    robocal --version

``ROBOT`` is ``kr6r900``, ``ur10``, a TOML robot file or a URDF
(:func:`robocal.load_robot`); measurement files are robocal's CSV format
(:mod:`robocal.calibration.persistence`). Reports go to stdout, progress to stderr (silenced
with ``-q``). Nothing is ever overwritten. Exit status: 0 success, 2 usage
or bad input (the message names the argument or the file and line), 1 a
failure while computing or writing.
"""
from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .calibration.report import accuracy_report

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2
PROG = "robocal"


class UsageError(ValueError):
    """Bad command-line input (exit status 2)."""


class FitRefused(RuntimeError):
    """A fit or a compensation whose result is refused (exit status 1, nothing written)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        raise UsageError(f"{self.prog.removeprefix(PROG).strip() or 'usage'}: {message}")


# --------------------------------------------------------------------------- helpers
def _progress(args, message: str) -> None:
    if not getattr(args, "quiet", False):
        print(f"{PROG}: {message}", file=sys.stderr, flush=True)


def shown(text) -> str:
    """``text`` safe for a terminal: control characters (escape codes, NUL) as escapes."""
    text = str(text)
    return text if text.isprintable() else "".join(
        c if c.isprintable() else repr(c)[1:-1] for c in text)


def _name(value, option) -> Path:
    """A typed file name, refused when it cannot be one (empty, control characters, a BOM)."""
    if not value:
        raise UsageError(f"{option}: empty file name")
    if value.startswith("\ufeff"):
        raise UsageError(f"{option}: {shown(value)!r} starts with a byte-order mark (text "
                         "copied from a file?); type the name again")
    if not value.isprintable():
        raise UsageError(f"{option}: {shown(value)!r} holds control characters; not a file "
                         "name robocal reads or writes")
    return Path(value)


def _in_path(value, option, what="file") -> Path:
    path = _name(value, option)
    if path.is_symlink() and not path.exists():
        raise UsageError(f"{option}: {shown(value)}: a link to a missing file")
    if not path.exists():
        raise UsageError(f"{option}: {shown(value)}: no such {what}")
    if path.is_dir():
        raise UsageError(f"{option}: {shown(value)}: is a folder, not a {what}")
    return path


def _out_path(value, option="--out", suffix=".json") -> Path:
    _name(value, option)
    if value.endswith(("/", "\\")) or Path(value).name in ("", ".", "..") or Path(value).is_dir():
        raise UsageError(f"{option}: {shown(value)!r} names a folder; give a file name")
    path = Path(value if not suffix or value.endswith(suffix) else value + suffix)
    if path.is_symlink() and not path.exists():
        raise UsageError(f"{option}: {shown(path)} is a link to a missing file; robocal "
                         "writes no file through it")
    if path.is_dir():
        raise UsageError(f"{option}: {shown(path)} is a folder; give a file name")
    if path.exists():
        raise UsageError(f"{option}: {shown(path)} exists; robocal never overwrites a file -- "
                         f"choose another {option} or move the old file away")
    if not path.parent.is_dir():
        raise UsageError(f"{option}: folder {shown(path.parent)} does not exist")
    return path


def _robot_arg(value):
    from .kinematics.robot_file import BUILT_IN
    if value in BUILT_IN:
        return value
    if Path(value).suffix.lower() not in (".toml", ".urdf", ".xacro"):
        raise UsageError(f"--robot: expected one of {sorted(BUILT_IN)}, a .toml robot file or a "
                         f".urdf file, got {shown(value)!r}")
    return _in_path(value, "--robot", "robot file")


_PYTHON_HINTS = (("pass base='estimate', tool='estimate'", "pass --frames estimate"),
                 ("unit='rad'", "--unit rad"), ("unit='deg'", "--unit deg"),
                 ("base='estimate'", "--frames estimate"), ("fix=", "--fix "))


def one_line(message) -> str:
    """A warning as one terminal line, its Python hints worded as this command line's flags."""
    text = " ".join(str(message).split())
    for python, flag in _PYTHON_HINTS:
        text = text.replace(python, flag)
    return shown(text)


def distance_stats(predicted, measured) -> dict:
    """Position-error statistics in mm: n, rms, mean, p90 (90th percentile), max.

    >>> distance_stats(np.zeros((2, 3)), [[3.0, 4.0, 0.0], [0.0, 0.0, 0.0]])["rms"]
    3.5355339059327378
    """
    r = accuracy_report(predicted, measured)
    return {"n": r.n, "rms": r.rms, "mean": r.mean, "p90": r.p90, "max": r.max}


def lm_uncertainties(result, q, measured) -> dict:
    """1-sigma standard errors (rad, mm) of a geometric result's ``free`` parameters.

    From the identification Jacobian at the calibrated table and the residual
    variance, ``s^2 (J^T J)^-1`` with ``s^2 = SSR / (3N - p)``; an estimate
    that assumes independent, equal-variance position noise.
    """
    from .kinematics.jacobians import position_jacobian
    from .kinematics.serial import error_names
    free = np.flatnonzero(result.identifiability.free)
    J = position_jacobian(result.robot, q).reshape(3 * len(q), -1)[:, free]
    r = (result.predict(q) - measured).ravel()
    dof = r.size - free.size
    if dof <= 0:
        return {}
    cov = float(r @ r) / dof * np.linalg.pinv(J.T @ J)
    names = np.asarray(error_names(result.robot.n_joints))[free]
    return dict(zip(names.tolist(), np.sqrt(np.clip(np.diag(cov), 0, None)).tolist()))


def _parameters(result, q, measured) -> list:
    """Rows (name, value, std or None, unit) of what the result identified."""
    from .calibration.results import CalibrationResult
    from .kinematics.serial import error_names
    rows = []
    result = getattr(result, "parametric", result)      # a hybrid's LM step
    ident = (getattr(result, "info", {}) or {}).get("identified")
    if isinstance(result, CalibrationResult) and getattr(ident, "std", None) is not None:
        return _fit_parameters(result, ident)
    if isinstance(result, CalibrationResult) and result.method != "frames":
        names = error_names(result.robot.n_joints)
        # the table's errors as the equivalent errors of the identifiable (free) set
        values = result.identifiability.equivalent(np.asarray(result.errors, float).ravel())
        std = lm_uncertainties(result, q, measured)
        for i in np.flatnonzero(result.identifiability.free):
            unit = "rad" if names[i][1:].startswith(("alpha", "theta")) else "mm"
            rows.append((names[i], float(values[i]), std.get(names[i]), unit))
    fit = (getattr(result, "info", {}) or {}).get("frames")
    if fit is not None and hasattr(fit, "std"):
        rows += _frame_rows(fit)
    return rows


def _frame_rows(fit) -> list:
    """The frames estimated alone (a :class:`~robocal.calibration.FrameFit`) as rows: base
    roll/pitch/yaw (deg; the 1-sigma carried over from the rotation vector's covariance),
    base and tool xyz (mm)."""
    rpy, std = _rpy_with_std(fit.base[:3, :3], fit.covariance[:3, :3])
    rows = [(f"base_{k}", v, e, "deg") for k, v, e in zip(("roll", "pitch", "yaw"), rpy, std)]
    values = np.concatenate([fit.base[:3, 3], fit.tool])
    return rows + [(name, float(v), float(e), "mm")
                   for name, v, e in zip(fit.parameters[3:], values, fit.std[3:])]


def _rpy_with_std(R0, cov) -> tuple:
    """Roll, pitch, yaw of ``R0`` (deg, R = Rz Ry Rx) and their 1-sigma from ``cov`` (3, 3),
    the covariance of a left rotation vector increment (rad^2); std None without ``cov``."""
    from .kinematics.rotations import rotation_to_rpy, rotvec_to_rotation
    rpy = rotation_to_rpy(R0)
    values = [float(np.rad2deg(v)) for v in rpy]
    if cov is None:
        return values, [None] * 3
    J = np.column_stack([(rotation_to_rpy(rotvec_to_rotation(h) @ R0) - rpy) / 1e-7
                         for h in np.eye(3) * 1e-7])
    std = np.sqrt(np.clip(np.diag(J @ cov @ J.T), 0, None))
    return values, [float(np.rad2deg(e)) for e in std]


#: A frame parameter less well determined than this (1 sigma) is warned about.
POOR_FRAME = MappingProxyType({"mm": 1.0, "deg": 0.1, "rad": float(np.deg2rad(0.1))})


def _undetermined(params) -> list:
    poor = [f"{n} +- {s:.3g} {u.split()[0]}" for n, _, s, u in params
            if n.startswith(("base_", "tool_")) and s is not None
            and s > POOR_FRAME.get(u.split()[0], np.inf)]
    return [f"poorly determined frames ({', '.join(poor)}; above {POOR_FRAME['mm']:g} mm or "
            f"{POOR_FRAME['deg']:g} deg): measure poses that turn every joint further"
            ] if poor else []


def _fit_parameters(result, ident) -> list:
    """Rows of the one fit (``info["identified"]``): every fitted parameter with its value
    and 1-sigma, those the poses do not determine marked (held at nominal along the
    undetermined directions), the jointly fitted base rotation as roll/pitch/yaw (deg),
    then the frames the fit held."""
    n = result.robot.n_joints
    values = np.concatenate([np.asarray(result.errors, float).ravel(), np.full(12, np.nan)])
    info = result.info
    k0 = 4 * n
    if "base" in info:
        values[k0 + 3:k0 + 6] = np.asarray(info["base"])[:3, 3]
        # the probe in the flange: the estimated offset, then the fit's step from it
        start = getattr(info.get("frames"), "tool", np.zeros(3))
        values[k0 + 9:] = start + np.asarray(info.get("tool_step", np.eye(4)))[:3, 3]
    rows = []
    for k, name in enumerate(ident.names):
        status = ident.status[name]
        if status == "not fitted":
            continue
        if name == "base_rx":
            rows += _base_rpy_rows(info, ident, k)
        if name in ("base_rx", "base_ry", "base_rz"):
            continue
        unit = "rad" if name[1:].startswith(("alpha", "theta")) or "_r" in name else "mm"
        v = None if np.isnan(values[k]) else float(values[k])
        if status == "determined":
            rows.append((name, v, float(ident.std[k]), unit))
        elif status == "weak":
            rows.append((name, v, float(ident.std[k]), f"{unit}  weak"))
        else:
            rows.append((name, v, None, f"{unit}  {status}"))
    fit = info.get("frames")
    if "base" not in info and fit is not None and hasattr(fit, "std"):
        rows += _frame_rows(fit)
    return rows


def _base_rpy_rows(info, ident, k) -> list:
    """The fitted base rotation (``ident`` columns k..k+2, a left rotation vector) as
    roll/pitch/yaw rows (deg): the weakest status of the three, with its 1-sigma where the
    poses determine all three."""
    names = ident.names[k:k + 3]
    status = [ident.status[nm] for nm in names]
    worst = next((s for s in ("undetermined", "fixed", "weak") if s in status), "determined")
    cov = getattr(ident, "covariance", None)
    cov = None if cov is None or worst in ("undetermined", "fixed") else cov[k:k + 3, k:k + 3]
    rpy, std = _rpy_with_std(np.asarray(info["base"])[:3, :3], cov)
    unit = "deg" if worst == "determined" else f"deg  {worst}"
    return [(f"base_{a}", v, e, unit) for a, v, e in zip(("roll", "pitch", "yaw"), rpy, std)]


def _format_stats(label: str, s: dict) -> str:
    s = {k: float("nan") if v is None else v for k, v in s.items()}   # NaN is stored as null
    return (f"  {label:<24}{s['n']:>6}{s['rms']:>10.4f}{s['mean']:>10.4f}"
            f"{s['p90']:>10.4f}{s['max']:>10.4f}")


def _report_lines(title, stats: dict, params: list, warns: list) -> list:
    lines = [title, f"  {'position error (mm)':<24}{'n':>6}{'rms':>10}{'mean':>10}"
                    f"{'p90':>10}{'max':>10}"]
    lines += [_format_stats(label, s) for label, s in stats.items()]
    if params:
        lines.append("identified parameters (rad, mm; +- 1 sigma from the Jacobian and residuals):")
        framed = False
        for name, value, std, unit in params:
            if name.startswith(("base_", "tool_")) and not framed:
                framed = True
                lines.append("  frames (base: the robot in the measuring frame, roll/pitch/yaw "
                             "R = Rz Ry Rx; tool: the probe in the flange):")
            v = "-" if value is None else f"{value:+.6e}"
            s = "" if std is None else f" +- {std:.2e}"
            lines.append(f"  {name:<10} {v:>14}{s} {unit}")
    if warns:
        lines.append("warnings:")
        lines += [f"  - {w}" for w in warns]
    return [shown(line) for line in lines]


def _inside(robot, q):
    from .kinematics.serial import LIMIT_TOL
    lim = robot.limits
    return ((q >= lim[:, 0] - LIMIT_TOL) & (q <= lim[:, 1] + LIMIT_TOL)).all(axis=-1)


def _read(path, unit, robot, name):
    """The measurements of ``path``, refused (naming ``name`` and --unit) when their joints
    do not fit ``robot``: another number of columns, or values outside its joint limits."""
    from .data.measurements import read_measurements
    try:
        m = read_measurements(path, unit)
    except ValueError as e:
        raise UsageError(f"{name}: {one_line(e)}") from None
    if m.q.shape[1] != robot.n_joints:
        raise UsageError(f"{name}: {shown(path)} has {m.q.shape[1]} joint columns, the robot "
                         f"{shown(robot.name)!r} has {robot.n_joints} joints")
    out = np.flatnonzero(~_inside(robot, m.q))
    if out.size:
        other = "deg" if unit == "rad" else "rad"
        q_other = np.deg2rad(m.q) if unit == "rad" else np.rad2deg(m.q)
        hint = (f"the values fit with --unit {other}" if _inside(robot, q_other).all()
                else "check --unit, --robot and the order of the joint columns")
        raise UsageError(f"{name}: {shown(path)}: {out.size} of {len(m)} rows (the first: "
                         f"data row {out[0] + 1}) lie outside the joint limits of "
                         f"{shown(robot.name)!r} read with --unit {unit}; {hint}")
    return m


def _split(n: int, holdout: float, seed: int):
    if not 0.0 <= holdout < 1.0:
        raise UsageError(f"--holdout: expected a fraction in [0, 1), got {holdout}")
    if seed < 0:
        raise UsageError(f"--seed: expected an integer >= 0, got {seed}")
    n_val = int(round(holdout * n))
    order = np.random.default_rng(np.random.SeedSequence([seed, 1])).permutation(n)
    return np.sort(order[n_val:]), np.sort(order[:n_val])


# --------------------------------------------------------------------------- commands
#: The methods that fit measured orientations with the positions (``orientation=``).
ORIENTATION_METHODS = ("geometric", "hybrid_cv")


def _fix_methods() -> list:
    """The methods that hold chosen parameters (``calibrate(..., fix=[...])``)."""
    from .calibration.core import METHODS, _option_names
    return [m for m in sorted(METHODS) if "fix" in _option_names(m)]


def _fit(calibrate, robot, q, m, args, **kw):
    """``calibrate`` with the command line's options, its warnings caught (one line each)."""
    if args.fix:
        kw["fix"] = [f.strip() for f in args.fix.split(",") if f.strip()]
        can = _fix_methods()
        if args.method not in can:
            raise UsageError(f"--fix: --method {args.method} cannot hold parameters; "
                             f"--method {', '.join(can)} can")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = calibrate(robot, q, m, method=args.method, rng=np.random.default_rng(
                np.random.SeedSequence([args.seed, 2])), **kw)
        except ValueError as e:
            if "fix" in kw and str(e).startswith("fix:"):
                raise UsageError(f"--fix: {one_line(e).removeprefix('fix:').strip()}") from None
            raise
    return result, list(dict.fromkeys(one_line(w.message) for w in caught))


def _check_frames(args, robot, q, m) -> None:
    """The tracker-frame trap: positions far from the robot's flange that a fit of the frames
    alone explains are in a measuring device's frame."""
    from .guards import MAX_RMS_MM, frames_only_rms, rms
    if args.frames != "given" or args.method == "frames" or args.force:
        return
    nominal = rms(robot.fk(q)[:, :3, 3] - m)
    framed = frames_only_rms(robot, q, m)
    if nominal > 10 * MAX_RMS_MM and framed * 10 < nominal:
        raise UsageError(f"--frames given: the positions lie {nominal:.0f} mm RMS from the "
                         f"robot's flange, {framed:.3g} mm once base and tool frames are fitted: "
                         "they are in a measuring device's frame -- pass --frames estimate "
                         "(or --force to calibrate in the robot's frames anyway)")


def cmd_calibrate(args) -> int:
    from .calibration import calibrate
    from .calibration.persistence import save_result
    from .guards import check_fit, rms
    from .kinematics.robot_file import load_robot
    source = _in_path(args.measurements, "MEASUREMENTS", "measurement file")
    robot_arg = _robot_arg(args.robot)
    out = _out_path(args.out)
    if not (args.max_rms > 0 and args.sigma_position > 0 and args.sigma_orientation > 0):
        raise UsageError("--max-rms, --sigma-position, --sigma-orientation: expected numbers > 0")
    robot = load_robot(robot_arg)
    data = _read(source, args.unit, robot, "MEASUREMENTS")
    train, val = _split(len(data), args.holdout, args.seed)
    q, m = data.q[train], data.measured_position[train]
    kw = {"base": "estimate", "tool": "estimate"} if args.frames == "estimate" else {}
    if args.method is None:
        from .calibration.core import DEFAULT_METHOD
        args.method = DEFAULT_METHOD["estimated" if kw else "otherwise"]
    _check_frames(args, robot, q, m)
    if len(val):
        kw.update(q_val=data.q[val], measured_val=data.measured_position[val])
    orientation = getattr(data, "orientation", None)
    if orientation is not None and args.method in ORIENTATION_METHODS:
        kw.update(orientation=orientation[train], sigma_position=args.sigma_position,
                  sigma_orientation=np.deg2rad(args.sigma_orientation))
    _progress(args, f"calibrating {shown(robot.name or args.robot)} with {args.method} on "
                    f"{len(train)} poses ({len(val)} held out) ...")
    t0 = time.perf_counter()
    result, warns = _fit(calibrate, robot, q, m, args, **kw)
    if orientation is not None and "orientation" not in kw:
        warns.append(f"{shown(data.path)} holds orientations; --method {args.method} fits "
                     "positions only (--method geometric uses both)")
    _progress(args, f"done in {time.perf_counter() - t0:.1f} s")
    check = check_fit(robot, q, m, rms(result.predict(q) - m), sigma=args.sigma_position,
                      limit=args.max_rms, unit=args.unit)
    if not check.ok:
        if not args.force:
            raise FitRefused(f"{shown(data.path)}: {check.message()}; nothing written "
                             "(--force writes it anyway)")
        warns.append(check.message())
    for w in warns:
        _progress(args, f"warning: {w}")
    stats = {}
    for part, rows in (("training", train), ("holdout", val)):
        if len(rows):
            qq, mm = data.q[rows], data.measured_position[rows]
            stats[f"nominal, {part}"] = distance_stats(result.nominal.fk(qq)[:, :3, 3], mm)
            stats[f"calibrated, {part}"] = distance_stats(result.predict(qq), mm)
    params = _parameters(result, q, m)
    warns += _undetermined(params)
    summary = {"measurements": str(data.path.resolve()), "unit": args.unit,
               "robot": robot_arg if isinstance(robot_arg, str) else str(robot_arg.resolve()),
               "method": args.method, "frames": args.frames, "seed": args.seed,
               "holdout": args.holdout, "train_rows": train.tolist(),
               "holdout_rows": val.tolist(), "stats_mm": stats, "warnings": warns,
               "parameters": [{"name": p[0], "value": p[1], "std": p[2], "unit": p[3]}
                              for p in params]}
    save_result(result, out, data=summary)
    title = (f"{PROG} calibrate: {shown(robot.name or args.robot)}, method {args.method}, "
             f"{len(train)} training poses, {len(val)} held out (seed {args.seed})")
    print("\n".join(_report_lines(title, stats, params, warns)))
    print(f"wrote {shown(out)}")
    return EXIT_OK


def _load(value, option="RESULT"):
    from .calibration.persistence import load_result, read_result_document
    path = _in_path(value, option, "result file")
    result = load_result(path)
    return result, _stored_report(read_result_document(path).get("summary", {}), path)


def _stored_report(summary: dict, path) -> dict:
    """The summary block's parts the reports print, checked (a tampered file is named)."""
    from .filecheck import FileFormatError

    def num(v, none=True):
        return (v is None and none) or (isinstance(v, (int, float)) and not isinstance(v, bool))

    def check(where, value, ok, expected):
        if not ok(value):
            raise FileFormatError(path, f"expected {expected}", field=where,
                                  prefix="not a robocal result ")
        return value

    def items(where, value, ok, expected):         # a list (or dict) checked item by item
        for k, v in (value.items() if isinstance(value, dict) else enumerate(value)):
            check(f"{where}[{k!r}]", v, ok, expected)
        return value

    data = check("summary.data", summary.get("data") or {}, dict.__instancecheck__, "a dict")
    stats = items("summary.data.stats_mm", check("summary.data.stats_mm", data.get(
        "stats_mm", {}), dict.__instancecheck__, "a dict"), lambda st: isinstance(st, dict) and all(
        num(st.get(k), k != "n") for k in ("n", "rms", "mean", "p90", "max")),
        "n, rms, mean, p90, max (numbers)")
    params = items("summary.data.parameters", check("summary.data.parameters", data.get(
        "parameters", []), list.__instancecheck__, "a list"), lambda p: isinstance(p, dict) and
        all(isinstance(p.get(k), str) for k in ("name", "unit")) and num(p.get("value")) and
        num(p.get("std")), "name, value, std, unit")
    warns = check("summary.data.warnings", data.get("warnings", []), lambda w: isinstance(
        w, list) and all(isinstance(x, str) for x in w), "a list of strings")
    robot = check("summary.robot", summary.get("robot") or {}, dict.__instancecheck__, "a dict")
    train, kind = data.get("train_rows", []), summary.get("type")
    return {"stats": stats, "measurements": data.get("measurements"), "unit": data.get("unit"),
            "robot_file": data.get("robot"), "warnings": warns,
            "train_rows": train if isinstance(train, list) and all(num(i, False) for i in train)
            else [], "parameters": [(q["name"], q["value"], q["std"], q["unit"]) for q in params],
            "robot": str(robot.get("name", "?")), "type": kind if isinstance(kind, str) else None}


def _training_rows(stored, test) -> int:
    """How many rows of ``test`` are training rows of the result (same joints and position),
    when the training file named in the result is still there."""
    from .data.measurements import read_measurements
    try:
        train = read_measurements(stored["measurements"], stored["unit"])
        rows = np.asarray(stored["train_rows"], int)
        rows = rows[(rows >= 0) & (rows < len(train))]
        train = np.hstack([train.q, train.measured_position])[rows]
    except (TypeError, ValueError, OSError):
        return 0
    seen = {tuple(np.round(r, 9)) for r in train}
    return sum(tuple(np.round(r, 9)) in seen for r in np.hstack([test.q, test.measured_position]))


def iso9283(q, measured, predicted, tol=1e-4) -> dict | None:
    """ISO 9283-style position accuracy and repeatability (mm) over the poses measured more
    than once (rows whose joints agree within ``tol`` rad): per pose, AP = distance from the
    model's position to the barycentre of the measurements, RP = mean + 3 sigma of their
    distances to it; None without such poses."""
    keys = np.round(np.asarray(q) / tol).astype(np.int64)
    _, group, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    ap, rp = [], []
    for g in np.flatnonzero(counts > 1):
        rows = np.flatnonzero(group.ravel() == g)
        centre = measured[rows].mean(axis=0)
        ap.append(np.linalg.norm(centre - predicted[rows[0]]))
        dist = np.linalg.norm(measured[rows] - centre, axis=1)
        rp.append(dist.mean() + 3 * dist.std(ddof=1))
    return None if not ap else {"poses": len(ap), "repeats": int(counts[counts > 1].max()),
                                "AP_max": float(max(ap)), "RP_max": float(max(rp))}


def cmd_report(args) -> int:
    from .guards import MAX_RMS_MM, frames_only_rms
    if args.test is not None:
        test_path = _in_path(args.test, "--test", "measurement file")
        if args.unit is None:
            raise UsageError("--unit: required with --test (the joint unit of the file, rad "
                             "or deg; never guessed)")
    if args.plot is not None:
        plot = _out_path(args.plot, "--plot", "")
        if args.test is None or plot.suffix.lower() not in (".png", ".pdf", ".svg"):
            raise UsageError("--plot: expected a .png, .pdf or .svg file name, with --test")
    result, stored = _load(args.result)
    stats, warns, notes = dict(stored["stats"]), list(stored["warnings"]), []
    if args.test is not None:
        test = _read(test_path, args.unit, result.robot, "--test")
        x = test.measured_position
        stats["nominal, test"] = distance_stats(result.nominal.fk(test.q)[:, :3, 3], x)
        stats["calibrated, test"] = distance_stats(result.predict(test.q), x)
        shared = _training_rows(stored, test)
        if shared:
            warns.append(f"{shared} of {len(test)} rows of --test {shown(args.test)} are "
                         "training rows of this result: the test line is no independent check")
        if stats["calibrated, test"]["rms"] > MAX_RMS_MM:
            refit = frames_only_rms(result.robot, test.q, x)
            warns.append(f"--test {shown(args.test)} lies {stats['calibrated, test']['rms']:.4g} "
                         f"mm RMS from the calibrated model, {refit:.3g} mm once its frames are "
                         "fitted again: another tracker set-up, another robot or another --unit?")
        iso = {k: iso9283(test.q, x, f(test.q)) for k, f in (
            ("nominal", lambda q: result.nominal.fk(q)[:, :3, 3]), ("calibrated", result.predict))}
        if iso["nominal"]:
            notes.append(f"ISO 9283-style, over {iso['nominal']['poses']} poses of --test measured "
                         f"up to {iso['nominal']['repeats']} times: accuracy AP max "
                         f"{iso['nominal']['AP_max']:.3g} mm nominal, "
                         f"{iso['calibrated']['AP_max']:.3g} mm calibrated; repeatability RP "
                         f"max {iso['nominal']['RP_max']:.3g} mm")
    title = (f"{PROG} report: {args.result}: {stored['type'] or type(result).__name__}, "
             f"method {getattr(result, 'method', '?')}, robot {stored['robot']}")
    print("\n".join(_report_lines(title, stats, stored["parameters"], warns) + notes))
    if args.plot is not None:
        from .plot import error_figure
        error_figure(plot, x, result.nominal.fk(test.q)[:, :3, 3], result.predict(test.q),
                     result.nominal.base[:3, 3], f"{shown(args.result)} on {shown(args.test)}")
        print(f"wrote {shown(plot)}")
    return EXIT_OK


def cmd_compensate(args) -> int:
    from .calibration.compensation import compensate
    from .data.measurements import write_measurements
    from .guards import MAX_RMS_MM, rms
    result, _ = _load(args.result)
    source = _in_path(args.targets, "TARGETS", "measurement file")
    out = _out_path(args.out, "--out", ".csv")
    robot = result.robot
    targets = _read(source, args.unit, robot, "TARGETS")
    x = targets.measured_position
    seed = rms(result.nominal.fk(targets.q)[:, :3, 3] - x)
    if seed > 20 * MAX_RMS_MM and not args.force:       # the seeds are not near the targets
        raise UsageError(f"TARGETS: {shown(source)}: the nominal joints lie {seed:.0f} mm RMS from "
                         "their targets: is --unit right, are the targets in the frame the "
                         "result was calibrated in? (--force compensates anyway)")
    _progress(args, f"compensating {len(targets)} targets ...")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")     # the misses are counted below
        q_cmd = compensate(result, robot, targets.q, x)
    reached = result.predict(q_cmd)
    gap = distance_stats(reached, x)
    outside = int(np.count_nonzero(~_inside(robot, q_cmd)))
    missed = int(np.count_nonzero(np.linalg.norm(reached - x, axis=1) > args.max_miss))
    line = (f"{PROG} compensate: {len(q_cmd)} commands; modelled distance to the targets: "
            f"max {gap['max']:.3g} mm, rms {gap['rms']:.3g} mm")
    if (missed or outside) and not args.force:
        raise FitRefused(f"{line}; {missed} miss by more than --max-miss {args.max_miss:g} mm, "
                         f"{outside} lie outside the joint limits: nothing written (check "
                         "--unit and TARGETS; --force writes them anyway)")
    write_measurements(out, q_cmd, reached, args.unit)
    print(line)
    for n, what in ((missed, f"miss their targets by more than {args.max_miss:g} mm"),
                    (outside, "lie outside the joint limits")):
        if n:
            print(f"warning: {n} commands {what}")
    print(f"wrote {shown(out)}")
    return EXIT_OK


def cmd_export(args) -> int:
    from .data.simulation import sample_joints
    from .filecheck import atomic_write
    from .kinematics.robot_file import BUILT_IN, load_robot
    from .kinematics.serial import SerialRobot
    from .kinematics.urdf import from_urdf, to_urdf
    source = args.result
    if source not in BUILT_IN:
        _in_path(source, "RESULT", "result or robot file")
    out = _out_path(args.urdf, "--urdf", "")
    template = None if args.template is None else _in_path(args.template, "--template", "URDF")
    if source in BUILT_IN or Path(source).suffix.lower() in (".toml", ".urdf", ".xacro"):
        robot = what = load_robot(source)
        from_file = source
    else:
        what, stored = _load(source)
        robot = what if isinstance(what, SerialRobot) else getattr(what, "robot", None)
        from_file = stored["robot_file"]
    if template is None and isinstance(from_file, str) and from_file.lower().endswith(".urdf") \
            and Path(from_file).is_file():
        template = Path(from_file)            # keep the input's names, meshes and limits
    text = to_urdf(what, name=args.name, effort=args.effort, velocity=args.velocity,
                   template=template)
    q = sample_joints(robot, 1000, rng=0)
    back = from_urdf(text).fk(q)
    fk = robot.fk(q)
    diff = float(np.abs(back[:, :3, 3] - fk[:, :3, 3]).max())
    rot = float(np.abs(back[:, :3, :3] - fk[:, :3, :3]).max())
    if not (diff < 1e-6 and rot < 1e-9):
        raise FitRefused(f"the URDF read back misses the robot by {diff:.3g} mm (rotation "
                         f"{rot:.3g}): nothing written")
    atomic_write(out, text)
    print(f"{PROG} export: {shown(robot.name or source)}, {robot.n_joints} revolute joints; read "
          f"back, the URDF's FK matches to {diff:.2g} mm (rotation {rot:.2g}) on 1000 random "
          "joints")
    if template is not None:
        print(f"(joint and link names, meshes and limits as in {shown(template)})")
    print(f"wrote {shown(out)}")
    return EXIT_OK


def cmd_import_ur(args) -> int:
    from .data.simulation import sample_joints
    from .filecheck import atomic_write
    from .kinematics.robot_file import read_robot_file, robot_from_table, robot_toml
    from .kinematics.ur import read_ur_calibration, read_ur_kinematics_yaml, standard_dh_fk, ur_dh
    source = _in_path(args.file, "FILE", "UR calibration file")
    out = _out_path(args.out, "--out", ".toml")
    q = None
    if source.suffix.lower() in (".yaml", ".yml"):
        robot = read_ur_kinematics_yaml(source)
        q = sample_joints(robot, 1000, rng=0)
        vendor = robot.fk(q)
    else:
        table = read_ur_calibration(source, args.model)
        robot = robot_from_table(table, "standard", limits=[[-2 * np.pi, 2 * np.pi]] * 6)
        q = sample_joints(robot, 1000, rng=0)
        vendor = standard_dh_fk(table, q)
    atomic_write(out, robot_toml(robot, f"{args.model.upper()} with the calibration of "
                                        f"{source.name}: UR's DH base to its DH frame 6"))
    back = read_robot_file(out)
    diff = float(np.abs(back.fk(q)[:, :3, 3] - vendor[:, :3, 3]).max())
    if diff > 1e-6:
        out.unlink()
        raise FitRefused(f"the robot file's FK differs from the vendor's by {diff:.3g} mm")
    nominal = standard_dh_fk(ur_dh(args.model), q)
    moved = np.linalg.norm(vendor[:, :3, 3] - nominal[:, :3, 3], axis=1)
    print(f"{PROG} import-ur: {args.model} calibration of {shown(source)}: it moves the flange by "
          f"{np.sqrt(np.mean(moved ** 2)):.3g} mm RMS (max {moved.max():.3g} mm) from the "
          f"nominal {args.model} on 1000 random joints; the robot file's FK matches the "
          f"file's kinematics to {diff:.2g} mm")
    print(f"wrote {shown(out)}")
    return EXIT_OK


# --------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``robocal`` command."""
    from . import __version__
    from .calibration.core import METHODS
    from .guards import MAX_RMS_MM, SIGMA_ORIENTATION_RAD, SIGMA_POSITION_MM
    p = _Parser(prog=PROG, description="Robot calibration from measured flange positions "
                "(millimetres, radians). Run 'robocal COMMAND --help' for each command.")
    p.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    c = sub.add_parser("calibrate", help="calibrate a robot from a measurement CSV",
                       description="Calibrate ROBOT from MEASUREMENTS (CSV: q1..qn, x, y, z; "
                       "positions in mm) and write the result to PREFIX.json.")
    c.add_argument("measurements", metavar="MEASUREMENTS.csv")
    c.add_argument("--robot", required=True,
                   help="kr6r900, ur10, a TOML robot file or a URDF file")
    c.add_argument("--unit", required=True, choices=("rad", "deg"),
                   help="unit of the joint columns (required: never guessed)")
    c.add_argument("--out", required=True, metavar="PREFIX",
                   help="result file name (.json is added); never overwritten")
    c.add_argument("--method", default=None, choices=sorted(METHODS),
                   help="default: geometric (table, base and tool jointly) with --frames "
                        "estimate, else lm (the table); or ga, de, frames, nn, hybrid, hybrid_cv")
    c.add_argument("--frames", default="given", choices=("given", "estimate"),
                   help="given: the robot's base and flange frames hold (default); estimate: "
                        "the positions are a probe in a tracker's frame, identify both frames")
    c.add_argument("--holdout", type=float, default=0.0, metavar="FRACTION",
                   help="fraction of the poses held out for validation (default 0)")
    c.add_argument("--seed", type=int, default=0, help="seed of the holdout split and of the "
                   "population methods (default 0)")
    c.add_argument("--fix", metavar="NAME,...", help="hold these parameters at their start "
                   "values (the nominal table, the estimated frames): table errors as the report "
                   "prints them (e.g. dtheta1,dd1), frames as base_rx..base_z, tool_rx..tool_z "
                   "(robocal.calibration.parameter_names); with --method "
                   f"{', '.join(_fix_methods())}")
    c.add_argument("--max-rms", type=float, default=MAX_RMS_MM, metavar="MM",
                   help=f"refuse a fit that leaves more than this RMS (default {MAX_RMS_MM:g} mm: "
                        "a geometric calibration of an industrial arm leaves under 1 mm)")
    c.add_argument("--sigma-position", type=float, default=SIGMA_POSITION_MM, metavar="MM",
                   help=f"the tracker's position noise per axis (default {SIGMA_POSITION_MM:g} mm: "
                        "the median of the tracker's own standard deviations in the "
                        "ipa-robot-accuracy UR10 data, series B-D)")
    c.add_argument("--sigma-orientation", type=float, metavar="DEG",
                   default=float(np.rad2deg(SIGMA_ORIENTATION_RAD)),
                   help="the tracker's orientation noise per axis, with orientation columns "
                        f"(default {np.rad2deg(SIGMA_ORIENTATION_RAD):g} deg, same source)")
    c.add_argument("--force", action="store_true", help="write the result even when the "
                   "checks refuse it (the warning is stored with it)")
    c.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    c.set_defaults(run=cmd_calibrate)
    r = sub.add_parser("report", help="print the report of a saved result",
                       description="Print the report stored with RESULT; with --test, also "
                       "its errors on another measurement CSV.")
    r.add_argument("result", metavar="RESULT.json")
    r.add_argument("--test", metavar="MEASUREMENTS.csv", help="measurements to test on")
    r.add_argument("--unit", choices=("rad", "deg"), help="joint unit of the --test file")
    r.add_argument("--plot", metavar="FIGURE.png", help="with --test: write a figure of the "
                   "errors before and after (distribution, per axis, against reach)")
    r.set_defaults(run=cmd_report)
    k = sub.add_parser("compensate", help="joint commands that reach target positions",
                       description="For each row of TARGETS (q1..qn: the nominal inverse-"
                       "kinematics joints, x, y, z: the target in mm, in the frame the result "
                       "was calibrated in) write corrected joint commands and their modelled "
                       "positions to COMMANDS.csv.")
    k.add_argument("result", metavar="RESULT.json")
    k.add_argument("targets", metavar="TARGETS.csv")
    k.add_argument("--unit", required=True, choices=("rad", "deg"),
                   help="joint unit of TARGETS.csv, also used for COMMANDS.csv")
    k.add_argument("--out", required=True, metavar="COMMANDS.csv", help="never overwritten")
    k.add_argument("--max-miss", type=float, default=0.01, metavar="MM",
                   help="refuse commands whose modelled position misses its target by more "
                        "(default 0.01 mm)")
    k.add_argument("--force", action="store_true", help="write the commands even when some "
                   "miss or lie outside the joint limits")
    k.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    k.set_defaults(run=cmd_compensate)
    e = sub.add_parser("export", help="write a URDF of a calibrated result or a robot",
                       description="Write the calibrated robot of RESULT (or a robot: "
                       "kr6r900, ur10, a .toml or .urdf file) as URDF (metres, radians), "
                       "checked by reading it back.")
    e.add_argument("result", metavar="RESULT")
    e.add_argument("--urdf", required=True, metavar="OUT.urdf", help="never overwritten")
    e.add_argument("--name", help="the URDF robot name (default: the robot's name)")
    e.add_argument("--template", metavar="INPUT.urdf", help="write into this URDF of the same "
                   "chain, keeping its names, meshes and limits (default: the result's --robot "
                   "when it is a URDF)")
    e.add_argument("--effort", type=float, metavar="NM", help="the <limit effort> of every "
                   "joint (default the template's, else 0: robocal does not know it)")
    e.add_argument("--velocity", type=float, metavar="RAD_S", help="the <limit velocity> of "
                   "every joint (default the template's, else 0)")
    e.set_defaults(run=cmd_export)
    from .kinematics.ur import UR_MODELS
    u = sub.add_parser("import-ur", help="a robot file from a UR controller's calibration",
                       description="Turn the factory calibration a Universal Robots controller "
                       "stores (calibration.conf: delta_theta, delta_a, delta_d, delta_alpha) "
                       "or the ROS driver's ur_calibration file (.yaml) into a robot file, for "
                       "--robot (calibrate with it, or compare its report with the nominal "
                       "model's).")
    u.add_argument("file", metavar="FILE")
    u.add_argument("--model", required=True, choices=sorted(UR_MODELS),
                   help="the robot model, whose nominal table the deltas correct")
    u.add_argument("--out", required=True, metavar="ROBOT.toml", help="never overwritten")
    u.set_defaults(run=cmd_import_ur)
    return p


def main(argv=None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); return the exit status.

    >>> main(["--help"])  # doctest: +ELLIPSIS
    usage: robocal [-h] [--version] COMMAND ...
    ...
    0
    """
    parser = build_parser()
    try:
        with warnings.catch_warnings():
            warnings.showwarning = lambda message, *a, **k: print(
                f"{PROG}: warning: {one_line(message)}", file=sys.stderr)
            args = parser.parse_args(argv)
            if args.command is None:
                parser.print_help(sys.stderr)
                return EXIT_USAGE
            return args.run(args)
    except SystemExit as e:          # --help, --version
        return int(e.code or 0)
    except FitRefused as e:
        print(f"{PROG}: refused: {e}", file=sys.stderr)
        return EXIT_FAILURE
    except np.linalg.LinAlgError as e:
        print(f"{PROG}: failed: {e}", file=sys.stderr)
        return EXIT_FAILURE
    except (UsageError, ValueError, FileNotFoundError, FileExistsError, IsADirectoryError,
            NotADirectoryError, PermissionError, UnicodeDecodeError) as e:
        print(f"{PROG}: error: {shown(e)}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:          # e.g. piped into head
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_FAILURE
    except Exception as e:           # a failure while computing or writing
        print(f"{PROG}: failed: {type(e).__name__}: {shown(e)}", file=sys.stderr)
        return EXIT_FAILURE
