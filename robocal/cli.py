"""The ``robocal`` command line: calibrate, report, compensate, export.

::

    robocal calibrate MEASUREMENTS.csv --robot ROBOT --unit {rad,deg} --out PREFIX
                      [--method lm] [--frames {given,estimate}] [--holdout 0.2] [--seed 0] [-q]
    robocal report RESULT.json [--test MEASUREMENTS.csv --unit {rad,deg}]
    robocal compensate RESULT.json TARGETS.csv --unit {rad,deg} --out COMMANDS.csv
    robocal export RESULT.json --urdf OUT.urdf [--name NAME]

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

import numpy as np

from .calibration.frames import FRAME_PARAMETERS
from .calibration.report import accuracy_report

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2
PROG = "robocal"


class UsageError(ValueError):
    """Bad command-line input (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        raise UsageError(f"{self.prog.removeprefix(PROG).strip() or 'usage'}: {message}")


# --------------------------------------------------------------------------- helpers
def _progress(args, message: str) -> None:
    if not getattr(args, "quiet", False):
        print(f"{PROG}: {message}", file=sys.stderr, flush=True)


def _out_path(prefix: str, suffix: str = ".json") -> Path:
    path = Path(prefix if prefix.endswith(suffix) else prefix + suffix)
    if path.exists():
        raise UsageError(f"--out: {path} exists; robocal never overwrites a file -- choose "
                         "another --out or move the old file away")
    if not path.parent.is_dir():
        raise UsageError(f"--out: folder {path.parent} does not exist")
    return path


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
        values = np.concatenate([np.zeros(3), fit.base[:3, 3], fit.tool])
        for name, v, s in zip(fit.parameters, values, fit.std):
            unit = "rad" if name.startswith("base_r") else "mm"
            rows.append((name, float(v) if unit == "mm" else None, float(s), unit))
    return rows


def _fit_parameters(result, ident) -> list:
    """Rows of the one fit (``info["identified"]``): every fitted parameter with its value
    and 1-sigma, those the poses do not determine marked (held at nominal along the
    undetermined directions), then the frames the fit held."""
    n = result.robot.n_joints
    values = np.concatenate([np.asarray(result.errors, float).ravel(), np.full(12, np.nan)])
    info = result.info
    if "base" in info:
        values[4 * n + 3:4 * n + 6] = np.asarray(info["base"])[:3, 3]
        # the probe in the flange: the estimated offset, then the fit's step from it
        start = getattr(info.get("frames"), "tool", np.zeros(3))
        values[4 * n + 9:] = start + np.asarray(info.get("tool_step", np.eye(4)))[:3, 3]
    rows = []
    for k, name in enumerate(ident.names):
        status = ident.status[name]
        if status == "not fitted":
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
        values = np.concatenate([np.zeros(3), fit.base[:3, 3], fit.tool])
        for name, v, s in zip(fit.parameters, values, fit.std):
            unit = "rad" if name.startswith("base_r") else "mm"
            rows.append((name, float(v) if unit == "mm" else None, float(s), unit))
    return rows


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
        for name, value, std, unit in params:
            if name == FRAME_PARAMETERS[0]:
                lines.append("  frames (base: the robot in the measuring frame, rotation vector; "
                             "tool: the probe in the flange):")
            v = "(rotation)" if value is None else f"{value:+.6e}"
            s = "" if std is None else f" +- {std:.2e}"
            lines.append(f"  {name:<10} {v:>14}{s} {unit}")
    if warns:
        lines.append("warnings:")
        lines += [f"  - {w}" for w in warns]
    return lines


def _predict_nominal(result, robot, estimated: bool):
    """Positions of the nominal model: every result's ``nominal`` is the nominal table in
    the frames of its measurements (the estimated ones when ``estimated``)."""
    nominal = result.nominal if estimated else robot
    return lambda q: nominal.fk(q)[:, :3, 3]


def _read(path, unit, robot, name):
    from .data.measurements import read_measurements
    m = read_measurements(path, unit)
    if m.q.shape[1] != robot.n_joints:
        raise UsageError(f"{name}: {path} has {m.q.shape[1]} joint columns, the robot "
                         f"{robot.name!r} has {robot.n_joints} joints")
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
def cmd_calibrate(args) -> int:
    from .calibration import calibrate
    from .calibration.persistence import save_result
    from .kinematics.robot_file import load_robot
    out = _out_path(args.out)
    robot = load_robot(args.robot)
    data = _read(args.measurements, args.unit, robot, "MEASUREMENTS")
    train, val = _split(len(data), args.holdout, args.seed)
    q, m = data.q[train], data.measured_position[train]
    frames = {"base": "estimate", "tool": "estimate"} if args.frames == "estimate" else {}
    if args.method is None:
        from .calibration.core import DEFAULT_METHOD
        args.method = DEFAULT_METHOD["estimated" if frames else "otherwise"]
    extra = {} if not len(val) else {"q_val": data.q[val], "measured_val": data.measured_position[val]}
    _progress(args, f"calibrating {robot.name or args.robot} with {args.method} on {len(train)} "
                    f"poses ({len(val)} held out) ...")
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = calibrate(robot, q, m, method=args.method,
                           rng=np.random.default_rng(np.random.SeedSequence([args.seed, 2])),
                           **frames, **extra)
    warns = list(dict.fromkeys(str(w.message) for w in caught))
    for w in warns:
        _progress(args, f"warning: {w}")
    _progress(args, f"done in {time.perf_counter() - t0:.1f} s")
    nominal = _predict_nominal(result, robot, args.frames == "estimate")
    stats = {"nominal, training": distance_stats(nominal(q), m),
             "calibrated, training": distance_stats(result.predict(q), m)}
    if len(val):
        stats["nominal, holdout"] = distance_stats(nominal(data.q[val]), data.measured_position[val])
        stats["calibrated, holdout"] = distance_stats(result.predict(data.q[val]),
                                                      data.measured_position[val])
    params = _parameters(result, q, m)
    summary = {"measurements": str(data.path), "unit": args.unit, "robot": str(args.robot),
               "method": args.method, "frames": args.frames, "seed": args.seed,
               "holdout": args.holdout, "train_rows": train.tolist(),
               "holdout_rows": val.tolist(), "stats_mm": stats, "warnings": warns,
               "parameters": [{"name": p[0], "value": p[1], "std": p[2], "unit": p[3]}
                              for p in params]}
    save_result(result, out, data=summary)
    title = (f"{PROG} calibrate: {robot.name or args.robot}, method {args.method}, "
             f"{len(train)} training poses, {len(val)} held out (seed {args.seed})")
    print("\n".join(_report_lines(title, stats, params, warns)))
    print(f"wrote {out}")
    return EXIT_OK


def _load(path):
    from .calibration.persistence import load_result, read_result_document
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"RESULT: {path}: no such file")
    result = load_result(path)
    return result, _stored_report(read_result_document(path).get("summary", {}), path)


def _stored_report(summary: dict, path) -> dict:
    """The summary block's parts the reports print, checked (a tampered file is named)."""
    from .filecheck import FileFormatError

    def bad(field, expected):
        raise FileFormatError(path, f"expected {expected}", field=field,
                              prefix="not a robocal result ")

    def number(v, none=False):
        return (v is None and none) or (isinstance(v, (int, float)) and not isinstance(v, bool))

    data = summary.get("data") or {}
    if not isinstance(data, dict):
        bad("summary.data", "a dict")
    stats = data.get("stats_mm", {})
    if not isinstance(stats, dict):
        bad("summary.data.stats_mm", "a dict")
    for label, st in stats.items():
        if not isinstance(st, dict) or not all(number(st.get(k), k != "n")
                                               for k in ("n", "rms", "mean", "p90", "max")):
            bad(f"summary.data.stats_mm[{label!r}]", "n, rms, mean, p90, max (numbers)")
    params = data.get("parameters", [])
    if not isinstance(params, list):
        bad("summary.data.parameters", "a list")
    for i, q in enumerate(params):
        if not isinstance(q, dict) or not isinstance(q.get("name"), str) or \
                not isinstance(q.get("unit"), str) or not number(q.get("value"), True) or \
                not number(q.get("std"), True):
            bad(f"summary.data.parameters[{i}]", "name, value, std, unit")
    warns = data.get("warnings", [])
    if not isinstance(warns, list) or not all(isinstance(w, str) for w in warns):
        bad("summary.data.warnings", "a list of strings")
    robot = summary.get("robot") or {}
    if not isinstance(robot, dict):
        bad("summary.robot", "a dict")
    kind = summary.get("type")
    return {"stats": stats,
            "parameters": [(q["name"], q["value"], q["std"], q["unit"]) for q in params],
            "warnings": warns, "robot": str(robot.get("name", "?")),
            "type": kind if isinstance(kind, str) else None}


def cmd_report(args) -> int:
    result, stored = _load(args.result)
    stats = dict(stored["stats"])
    params = stored["parameters"]
    if args.test:
        if args.unit is None:
            raise UsageError("--unit: required with --test (the joint unit of the file, rad "
                             "or deg; never guessed)")
        robot = result.robot
        test = _read(args.test, args.unit, robot, "--test")
        stats["calibrated, test"] = distance_stats(result.predict(test.q), test.measured_position)
    title = (f"{PROG} report: {args.result}: {stored['type'] or type(result).__name__}, "
             f"method {getattr(result, 'method', '?')}, robot {stored['robot']}")
    print("\n".join(_report_lines(title, stats, params, stored["warnings"])))
    return EXIT_OK


def cmd_compensate(args) -> int:
    from .calibration.compensation import compensate
    from .data.measurements import write_measurements
    from .kinematics.serial import within_limits
    result, _ = _load(args.result)
    out = _out_path(args.out, ".csv")
    robot = result.robot
    targets = _read(args.targets, args.unit, robot, "TARGETS")
    _progress(args, f"compensating {len(targets)} targets ...")
    q_cmd = compensate(result, robot, targets.q, targets.measured_position)
    reached = result.predict(q_cmd)
    gap = distance_stats(reached, targets.measured_position)
    outside = int(np.count_nonzero(~within_limits(robot, q_cmd)))
    write_measurements(out, q_cmd, reached, args.unit)
    print(f"{PROG} compensate: {len(q_cmd)} commands; modelled distance to the targets: "
          f"max {gap['max']:.3g} mm, rms {gap['rms']:.3g} mm")
    if outside:
        print(f"warning: {outside} commands lie outside the joint limits")
    print(f"wrote {out}")
    return EXIT_OK


def cmd_export(args) -> int:
    from .data.simulation import sample_joints
    from .filecheck import atomic_write
    from .kinematics.robot_file import BUILT_IN, load_robot
    from .kinematics.serial import SerialRobot
    from .kinematics.urdf import from_urdf, to_urdf
    source = args.result
    if source in BUILT_IN or Path(source).suffix.lower() in (".toml", ".urdf"):
        robot = load_robot(source)
        what = robot
    else:
        what, _ = _load(source)
        robot = what if isinstance(what, SerialRobot) else getattr(what, "robot", None)
    out = Path(args.urdf)
    if out.exists():
        raise UsageError(f"--urdf: {out} exists; robocal never overwrites a file")
    text = to_urdf(what, name=args.name)
    q = sample_joints(robot, 1000, rng=0)
    back = from_urdf(text).fk(q)
    fk = robot.fk(q)
    diff = float(np.abs(back[:, :3, 3] - fk[:, :3, 3]).max())
    rot = float(np.abs(back[:, :3, :3] - fk[:, :3, :3]).max())
    atomic_write(out, text)
    print(f"{PROG} export: {robot.name or source}, {robot.n_joints} revolute joints; read back, "
          f"the URDF's FK matches to {diff:.2g} mm (rotation {rot:.2g}) on 1000 random joints")
    print(f"wrote {out}")
    return EXIT_OK


# --------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``robocal`` command."""
    from .calibration.core import METHODS
    p = _Parser(prog=PROG, description="Robot calibration from measured flange positions "
                "(millimetres, radians). Run 'robocal COMMAND --help' for each command.")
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
    c.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    c.set_defaults(run=cmd_calibrate)
    r = sub.add_parser("report", help="print the report of a saved result",
                       description="Print the report stored with RESULT; with --test, also "
                       "its errors on another measurement CSV.")
    r.add_argument("result", metavar="RESULT.json")
    r.add_argument("--test", metavar="MEASUREMENTS.csv", help="measurements to test on")
    r.add_argument("--unit", choices=("rad", "deg"), help="joint unit of the --test file")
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
    k.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    k.set_defaults(run=cmd_compensate)
    e = sub.add_parser("export", help="write a URDF of a calibrated result or a robot",
                       description="Write the calibrated robot of RESULT (or a robot: "
                       "kr6r900, ur10, a .toml or .urdf file) as URDF (metres, radians), "
                       "checked by reading it back.")
    e.add_argument("result", metavar="RESULT")
    e.add_argument("--urdf", required=True, metavar="OUT.urdf", help="never overwritten")
    e.add_argument("--name", help="the URDF robot name (default: the robot's name)")
    e.set_defaults(run=cmd_export)
    return p


def main(argv=None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); return the exit status.

    >>> main(["--help"])  # doctest: +ELLIPSIS
    usage: robocal [-h] COMMAND ...
    ...
    0
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help(sys.stderr)
            return EXIT_USAGE
        return args.run(args)
    except SystemExit as e:          # --help
        return int(e.code or 0)
    except np.linalg.LinAlgError as e:
        print(f"{PROG}: failed: {e}", file=sys.stderr)
        return EXIT_FAILURE
    except (UsageError, ValueError, FileNotFoundError, FileExistsError, IsADirectoryError,
            NotADirectoryError, PermissionError, UnicodeDecodeError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:          # e.g. piped into head
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_FAILURE
    except Exception as e:           # a failure while computing or writing
        print(f"{PROG}: failed: {type(e).__name__}: {e}", file=sys.stderr)
        return EXIT_FAILURE
