"""Calibration as a pure step: nominal robot + measurements -> result.

:func:`calibrate` validates its inputs, dispatches to a method of
:data:`METHODS` and returns a frozen :class:`CalibrationResult`; the robot
passed in is never changed.  Units: millimetres and radians; MSE in mm^2
(the mean over poses of the squared flange-position distance), RMS and mean
distances in mm.

Joints outside the joint limits are rejected (``ValueError`` from
:func:`robocal.kinematics.check_limits`), following the kinematics module's choice:
forward kinematics computes any ``q``, but data that claims to come from the
robot must lie inside its limits.
"""
from __future__ import annotations

import dataclasses
import inspect
import time
import warnings
from types import MappingProxyType

import numpy as np

from .._validate import POSE_TOL, check_choice, check_float, check_int, check_rng, distinct_poses
from ..data.simulation import sample_joints
from ..kinematics.jacobians import position_jacobian
from ..kinematics.robot_file import check_rigid
from ..kinematics.serial import (
    SerialRobot,
    as_real_array,
    check_joints,
    check_limits,
    check_millimetres,
    check_positions,
)
from .frames import FrameFit, _with_frames, apply_frames, estimate_frames, fit_frames
from .geometric import fit_geometric, fit_lm
from .hybrid import METHOD_OF, SELECT, fit_hybrid, fit_hybrid_cv
from .identification import Identifiability, identifiability
from .nonparametric import OUTPUTS, fit_nn
from .problem import Fit, Problem, fit_de, fit_ga
from .results import CalibrationResult, UndeterminedWarning

#: The frame trap: measurements farther than this RMS (mm) from the modelled flange warn.
FRAME_TRAP_MM = 100.0
#: Methods that claim to identify MDH table errors: warned when the poses cannot determine them.
TABLE_METHODS = ("lm", "ga", "de", "hybrid")
#: Poses whose identification problem has a condition number more than this many times that
#: of generic poses of the same robot warn (ill-conditioned data, not an ill-posed robot).
CONDITION_RATIO = 1e3


def _fit_frames(problem, rng=None, **options) -> Fit:
    """Base and tool frames only (:func:`robocal.calibration.fit_frames`), with the
    framed robot as the calibrated one."""
    fit = fit_frames(problem, rng, **options)
    framed = apply_frames(problem.robot, fit.info["base"], fit.info["tool"])
    return dataclasses.replace(fit, robot=framed)


#: method name -> ``function(problem, rng, **options)`` returning a
#: :class:`~robocal.calibration.Fit` (wrapped into a
#: :class:`CalibrationResult`) or a finished result object with a ``seconds``
#: field (returned as it is, e.g. the "nn" method's).  New methods are added here.
METHODS = MappingProxyType({"lm": fit_lm, "ga": fit_ga, "de": fit_de, "nn": fit_nn,
                            "frames": _fit_frames, "hybrid": fit_hybrid,
                            "geometric": fit_geometric, "hybrid_cv": fit_hybrid_cv})


def _positions(measured, n_rows: int, name: str) -> np.ndarray:
    """(N, 3) or (N, 4, 4) measurements -> (N, 3) positions in mm, validated."""
    m = as_real_array(measured, name, f"flange positions ({n_rows}, 3) mm")
    if m.shape[1:] == (4, 4) and m.ndim == 3:
        m = m[:, :3, 3]
    return check_positions(m, n_rows, name, f"flange positions ({n_rows}, 3) mm or poses "
                                            f"({n_rows}, 4, 4) mm matching the joints")


def _joints(robot, q, name: str) -> np.ndarray:
    q = check_joints(q, robot.n_joints, name)
    if q.ndim != 2 or len(q) == 0:
        raise ValueError(f"{name}: expected joint values of shape (N, {robot.n_joints}) rad, "
                         f"N >= 1, got shape {q.shape}")
    return check_limits(robot, q, name)


def _check_units(robot, q, pos, name: str) -> None:
    """Reject measurements that look like metres on a robot sized in mm."""
    check_millimetres(robot, q, pos, name)


def _check_count(robot, q, ident: Identifiability) -> None:
    """Need 3N >= the number of identifiable parameters of the robot, N counting
    distinct poses: poses within :data:`robocal._validate.POSE_TOL` rad (largest
    joint difference) of another count as one; repeated poses only warn."""
    n, rows = distinct_poses(q, POSE_TOL)
    if rows:
        warnings.warn(f"q: {len(rows)} duplicated poses (rows {rows[:10]}) within {POSE_TOL:g} "
                      f"rad of an earlier pose: {n} distinct poses; they count as repeat "
                      "measurements, not as new poses", UserWarning, stacklevel=4)
    if 3 * n >= 4 * robot.n_joints:
        return
    full = _full_rank(robot)
    if 3 * n < full:
        raise ValueError(f"q: {n} distinct poses give {3 * n} position equations, fewer "
                         f"than the {full} identifiable parameters; need at least "
                         f"{-(-full // 3)} poses, all distinct (poses within {POSE_TOL:g} rad "
                         "of each other count as one)")


def _full_rank(robot) -> int:
    """Rank of the identification problem on many generic poses (what good data determines)."""
    return _generic(robot).rank


def _generic(robot) -> Identifiability:
    """:func:`identifiability` of 8n generic poses of ``robot`` (what good data determines),
    cached by the robot's numbers (the same robot is calibrated again and again)."""
    key = tuple(np.ascontiguousarray(a).tobytes() for a in
                (robot.mdh, robot.base, robot.flange, robot.limits, robot.joint_sign))
    if key not in _GENERIC:
        if len(_GENERIC) > 32:
            _GENERIC.clear()
        _GENERIC[key] = identifiability(robot, sample_joints(robot, 8 * robot.n_joints, rng=0))
    return _GENERIC[key]


_GENERIC: dict = {}


def _weakest(robot, q, ident: Identifiability) -> list:
    """Names of the parameters that dominate the weakest determined direction."""
    J = position_jacobian(robot, q).reshape(-1, 4 * robot.n_joints)
    scale = np.linalg.norm(J, axis=0)
    v = np.linalg.svd(J / np.where(scale > 0, scale, 1.0), full_matrices=False)[2][ident.rank - 1]
    order = np.argsort(-np.abs(v))
    return [ident.names[i] for i in order[:4] if abs(v[i]) > 0.2 * abs(v[order[0]])]


def _warn_undetermined(robot, q, ident: Identifiability, method: str) -> None:
    """Warn when the training poses determine fewer table errors than generic poses do,
    naming the undetermined directions and the condition number."""
    full = _generic(robot)
    full_condition = full.condition
    if ident.rank >= full.rank:
        if ident.condition > CONDITION_RATIO * full_condition:
            warnings.warn(f"q: the identification problem is ill-conditioned (condition number "
                          f"{ident.condition:.3g} of the column-scaled Jacobian, more than "
                          f"{CONDITION_RATIO:g} times the {full_condition:.3g} of generic poses "
                          f"of this robot): the weakest combination, of "
                          f"{_weakest(robot, q, ident)}, is barely determined by "
                          "these poses -- noise is amplified along it; spread the poses",
                          UndeterminedWarning, stacklevel=3)
        return
    lost = [nm for nm, f_gen, f_data in zip(full.names, full.free, ident.free)
            if f_gen and not f_data]
    cond = ident.condition
    warnings.warn(f"q: the poses determine only {ident.rank} of the {full.rank} identifiable "
                  f"error combinations (condition number {cond:.3g} of the column-scaled "
                  f"identification Jacobian on the determined ones); undetermined: "
                  f"{lost[:12]}{' ...' if len(lost) > 12 else ''} -- method {method!r} fits "
                  "them from no data; add poses that move every joint",
                  UndeterminedWarning, stacklevel=3)


def make_problem(robot, q, measured, q_val=None, measured_val=None) -> Problem:
    """Validate the inputs of :func:`calibrate` and bundle them (mm, rad)."""
    if not isinstance(robot, SerialRobot):
        raise ValueError(f"robot: expected a SerialRobot, got {type(robot).__name__}")
    q = _joints(robot, q, "q")
    position = _positions(measured, len(q), "measured")
    _check_units(robot, q, position, "measured")
    ident = identifiability(robot, q)
    _check_count(robot, q, ident)
    if (q_val is None) != (measured_val is None):
        raise ValueError("q_val, measured_val: give both or neither")
    if q_val is not None:
        q_val = _joints(robot, q_val, "q_val")
        measured_val = _positions(measured_val, len(q_val), "measured_val")
        _check_units(robot, q_val, measured_val, "measured_val")
    return Problem(robot, q, position, ident, q_val, measured_val)


#: The method of ``calibrate(method=None)``: the joint frame + table fit when the frames
#: are estimated, else the table fit.
DEFAULT_METHOD = MappingProxyType({"estimated": "geometric", "otherwise": "lm"})


def calibrate(robot, q, measured, method=None, rng=None, q_val=None, measured_val=None,
              base=None, tool=None, **options) -> CalibrationResult:
    """Identify the MDH table errors of ``robot`` from measured flange positions.

    Parameters
    ----------
    robot : SerialRobot
        Nominal model (not modified).
    q : (N, n) array
        Joint values of the measured poses, rad, inside the joint limits.
    measured : (N, 3) or (N, 4, 4) array
        Measured flange positions (or poses; only positions are used), mm.
    method : None or {"lm", "ga", "de", "nn", "frames", "hybrid", "geometric", "hybrid_cv"}
        None (default): "geometric" (the joint frame + table fit) when
        ``base=tool="estimate"``, else "lm" (:data:`DEFAULT_METHOD`).
        "lm" and "geometric" are masks of the one least-squares fit
        (:mod:`robocal.calibration.fit`): "lm" the MDH table with the frames
        held, "geometric" the table, base and tool jointly; both hold what the
        poses do not determine at nominal (``info["identified"]``) and take
        ``fix=[...]`` (names of :func:`robocal.calibration.parameter_names`).
        A key of :data:`METHODS` ("nn": :func:`robocal.calibration.fit_nn`,
        returns its own result type; "frames": base and tool frames only,
        :func:`robocal.calibration.fit_frames`; "hybrid": the one hybrid,
        :func:`robocal.calibration.fit_hybrid`, a geometric stage, joint error
        maps and a residual network, its own result type
        :class:`robocal.HybridCalibrationResult`, with ``select="fixed"``
        (default: LM, a map of ``harmonics``, always a network) or
        ``select="cv"``; "hybrid_cv" is ``method="hybrid", select="cv"``: the
        "geometric" stage, then joint maps and a network only as far as
        cross-validation inside the training poses supports them,
        :func:`robocal.calibration.fit_hybrid_cv`; "geometric": MDH errors, base
        and full tool pose jointly from positions and, with ``orientation=``,
        orientations, weighted by ``sigma_position`` mm / ``sigma_orientation``
        rad, optionally a ridge toward the nominal table chosen inside the
        training poses (``prior="cv"``), :func:`robocal.calibration.fit_geometric`).
    rng : seed or numpy Generator
        For the population methods (lm is deterministic).
    q_val, measured_val : optional
        A validation set (same forms); its MSE is recorded in the history.
    base, tool : None, "estimate" or (4, 4) array
        None (default): the robot's own base and flange frames hold (simulated
        data). "estimate" (both): the measurements are a probe in a tracker's
        frame; :func:`robocal.estimate_frames` first identifies the tracker ->
        base transform and the probe offset in the flange frame from the
        training poses, then the method calibrates that framed robot
        (``info["frames"]`` holds the :class:`robocal.calibration.FrameFit`). A known
        frame as a rigid transform (4, 4) mm: ``base`` = the robot's world
        frame in the measuring frame (used as ``base @ robot.base``),
        ``tool`` = the measured point's frame in the flange frame
        (``robot.flange @ tool``); either may be None (identity), and
        ``info["frames_given"]`` records them.
    **options
        Method options, all checked before anything is fitted (an unknown
        name or a bad value is a ``ValueError`` naming it): lm -- ``max_nfev``
        (200), ``tol`` (1e-12, the tolerance of scipy's
        least squares on the cost, the step and the gradient), ``fix``,
        ``sigma_position`` (mm), ``on_worse`` ("warn" or "raise"); geometric -- those
        and ``orientation``, ``sigma_orientation``, ``prior``, ``ridges``, ``folds``
        (:func:`robocal.calibration.fit_geometric`); ga -- ``population``
        (30), ``generations``, ``max_seconds``, ``target`` (training MSE,
        mm^2), ``bounds`` ((0.02 rad, 2 mm)), ``encoding`` ("identifiable" or
        "raw") and any :class:`robocal.GAOptions` field; de --
        ``max_seconds``, ``target``, ``maxiter``, ``popsize``, ``bounds``,
        ``encoding``, scipy options; nn -- ``inputs``, ``output`` and any
        :class:`robocal.NetworkConfig` field; hybrid -- those of nn and lm plus
        ``harmonics`` ("auto", 0 for no joint maps, or a number) and ``ridge``.

    Returns
    -------
    CalibrationResult (or the method's own result type, see ``method``)
        Every one keeps the result contract (:mod:`robocal.calibration.results`):
        ``predict``, ``compensate``, ``robot`` and ``nominal`` in the frame of
        the measurements, ``history`` with "train_mse", "val_mse" (mm^2 per
        pose) and "seconds", ``train_mse``, ``summary()``.

    Raises
    ------
    ValueError
        Naming the argument: non-numeric, complex, NaN/inf (with the rows),
        empty or misshaped ``q``/``measured``, joints outside the limits (a
        hint when they look like degrees), positions that look like metres,
        fewer distinct poses than identifiable parameters, an unknown
        ``method`` or option.

    Warns
    -----
    UserWarning
        Duplicated poses (rows listed), exact or within
        :data:`robocal._validate.POSE_TOL` (1e-4 rad) of an earlier pose: they
        are kept as repeat measurements but count as one pose.
        :class:`UndeterminedWarning` (a ``UserWarning``) for the table methods
        (lm, ga, de, hybrid) when the poses determine fewer error combinations
        than generic poses do (naming the undetermined ones and the condition
        number). And the frame trap: measurements more
        than :data:`FRAME_TRAP_MM` RMS from where the given frames put the
        flange (positions in a tracker's frame, or an unknown tool), with the
        hint to pass ``base="estimate", tool="estimate"`` (not for the
        "frames" method, which estimates them).

    Examples
    --------
    >>> from robocal import kr6r900, random_errors, make_dataset
    >>> r = kr6r900()
    >>> data = make_dataset(r, r.with_errors(random_errors(r, rng=1)), 50, rng=2, noise=0)
    >>> res = calibrate(r, data.q, data.measured_position)
    >>> res.train_mse < 1e-16
    True
    """
    if method is None:
        method = DEFAULT_METHOD["estimated" if _is_estimate(base) else "otherwise"]
    if not isinstance(method, str) or method not in METHODS:
        raise ValueError(f"method: expected one of {sorted(METHODS)}, got {method!r}")
    method, options = _hybrid_select(method, options)
    check_rng(rng, "rng")
    check_options(method, options)        # every option, before anything is fitted
    t0 = time.perf_counter()
    framed, frames = _estimated_frames(robot, q, measured, base, tool)
    problem = make_problem(framed, q, measured, q_val, measured_val)
    if method in TABLE_METHODS:
        _warn_undetermined(problem.robot, problem.q, problem.ident, method)
    if not isinstance(frames, FrameFit) and method != "frames":
        _warn_frame_trap(problem)
    fit = _run_method(method, problem, rng, options)
    seconds = time.perf_counter() - t0
    frame_info = {}
    if isinstance(frames, FrameFit):
        frame_info["frames"] = frames
    elif frames is not None:
        frame_info["frames_given"] = frames
    if not isinstance(fit, Fit):   # a method with its own result type
        return dataclasses.replace(fit, seconds=seconds, info={**fit.info, **frame_info})
    history = {k: np.asarray(v, dtype=float) for k, v in fit.history.items()}
    calibrated = fit.robot if fit.robot is not None else framed.with_errors(fit.errors)
    info = {**fit.info, **frame_info, "n_train": len(problem.q),
            "n_val": 0 if problem.q_val is None else len(problem.q_val)}
    return CalibrationResult(method, calibrated, _nominal_of(method, framed, calibrated, info),
                             np.array(fit.errors), history, seconds, problem.ident,
                             tuple(fit.parameters), info)


def _hybrid_select(method: str, options: dict) -> tuple:
    """``method="hybrid", select=...`` as the method name of its choice ("hybrid" or
    "hybrid_cv", the one hybrid's two choices); ``select`` is an option of "hybrid" only."""
    if "select" not in options:
        return method, options
    if method != "hybrid":
        raise ValueError(f"select: an option of method 'hybrid' (its fixed or cross-validated "
                         f"choice), not of {method!r}")
    options = dict(options)
    select = options.pop("select")
    if not isinstance(select, str) or select not in SELECT:
        raise ValueError(f"select: expected one of {list(SELECT)}, got {select!r}")
    return METHOD_OF[select], options


def _nominal_of(method: str, framed: SerialRobot, calibrated: SerialRobot,
                info: dict) -> SerialRobot:
    """The nominal table in the frames of the calibrated robot (the result contract's
    ``nominal``): the framed robot the method started from; for "frames" the robot with
    its fitted frames; for "geometric" the table with its jointly fitted base and tool."""
    if method == "frames":
        return calibrated
    if method == "geometric":
        return SerialRobot(framed.mdh, np.asarray(info["base"], float),
                           np.asarray(info["tool"], float), framed.limits, framed.joint_sign,
                           framed.name)
    return framed


def _run_method(method: str, problem: Problem, rng, options: dict):
    """Call ``METHODS[method]`` (its option names were checked by :func:`check_options`)."""
    return METHODS[method](problem, rng, **options)


def _network_fields() -> set:
    from ..nn.mlp import NetworkConfig
    return {f.name for f in dataclasses.fields(NetworkConfig)}


def _de_options() -> set:
    from scipy.optimize import differential_evolution
    taken = {"func", "bounds", "args", "rng", "seed", "callback", "vectorized", "updating",
             "maxiter", "popsize", "tol", "polish", "workers", "x0"}
    return set(inspect.signature(differential_evolution).parameters) - taken


def _stage_options(module) -> set:
    """The options a staged method hands to its stages: every ``*_OPTIONS`` tuple of
    its module (for "hybrid": ``LM_OPTIONS``, ``MAP_OPTIONS``, ...)."""
    return {name for key, value in vars(module).items()
            if key.endswith("_OPTIONS") and isinstance(value, tuple) for name in value}


def _option_names(method: str):
    """The option names ``method`` accepts: its signature, plus what its ``**options`` hand on."""
    from ..ga import algorithm as ga
    from . import hybrid as calibration_hybrid
    fn = METHODS[method]
    params = inspect.signature(fn).parameters.values()
    names = {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    names -= {"problem", "rng", "select"}
    if not any(p.kind == p.VAR_KEYWORD for p in params):
        return names
    if method == "frames":
        return set(inspect.signature(fit_frames).parameters) - {"problem", "rng"}
    extra = {"ga": lambda: {f.name for f in dataclasses.fields(ga.GAOptions)},
             "de": _de_options, "nn": _network_fields,
             "hybrid": lambda: _stage_options(calibration_hybrid) | _network_fields(),
             "hybrid_cv": lambda: set(inspect.signature(fit_geometric).parameters) - {
                 "problem", "rng"}}
    if method not in extra:
        raise RuntimeError(f"method {method!r} takes **options that check_options cannot list")
    return names | extra[method]()


def _harmonics(v, name):
    if isinstance(v, str):
        return check_choice(v, name, ("auto",))
    return check_int(v, name, minimum=0)


#: option -> check(value, name) for the numeric options of the methods (the ones a
#: method's own constructor does not check: GAOptions and NetworkConfig check theirs).
OPTION_CHECKS = MappingProxyType({
    "max_nfev": lambda v, n: check_int(v, n, minimum=1),
    "maxiter": lambda v, n: check_int(v, n, minimum=1),
    "popsize": lambda v, n: check_int(v, n, minimum=1),
    "num_threads": lambda v, n: check_int(v, n, minimum=1, allow_none=True),
    "max_seconds": lambda v, n: check_float(v, n, minimum=0, strict=True, allow_none=True,
                                            unit="s"),
    "target": lambda v, n: check_float(v, n, minimum=0, allow_none=True, unit="mm^2"),
    "ridge": lambda v, n: check_float(v, n, minimum=0),
    "harmonics": _harmonics,
    "k": lambda v, n: check_float(v, n, minimum=0, strict=True),
    "f_scale": lambda v, n: check_float(v, n, minimum=0, strict=True, allow_none=True,
                                        unit="mm"),
})


def check_options(method: str, options: dict) -> None:
    """Refuse an unknown or ill-valued option of ``method`` before any fitting starts.

    Names are checked against what the method accepts (its signature, plus
    :class:`robocal.GAOptions` fields for "ga", scipy's
    ``differential_evolution`` options for "de", :class:`robocal.NetworkConfig`
    fields for "nn" and "hybrid", the LM and joint-map options for "hybrid");
    numbers by :data:`OPTION_CHECKS`; GA and network settings by building
    their option objects. ``ValueError`` (``TypeError`` for a wrong type) naming
    the option. ``method="hybrid", select="cv"`` is checked as "hybrid_cv".
    """
    method, options = _hybrid_select(method, options)
    if method == "nn" and "target" in options:
        raise ValueError("target: the 'nn' option that says what the network predicts is "
                         "called output ('residual' or 'pose'); target is a goal MSE in mm^2 "
                         "(ga, de)")
    names = _option_names(method)
    unknown = sorted(set(options) - names)
    if unknown:
        raise ValueError(f"options: unknown option(s) {unknown} for method {method!r}; "
                         f"valid are {sorted(names)}")
    for name, value in options.items():
        if name == "tol":
            check_float(value, name, minimum=0, strict=method in ("lm", "hybrid", "geometric"))
        elif name == "output" and method == "nn":
            check_choice(value, name, OUTPUTS)
        elif name in ("inputs", "config"):
            continue
        elif name == "harmonics" and method == "hybrid_cv":
            continue        # a list of candidates, checked by calibration_hybrid_cv
        elif name in OPTION_CHECKS:
            OPTION_CHECKS[name](value, name)
    if method == "ga":
        from ..ga.algorithm import GAOptions
        fields = {f.name for f in dataclasses.fields(GAOptions)}
        GAOptions(**{k: v for k, v in options.items() if k in fields})
    if method in ("nn", "hybrid"):
        from ..nn.mlp import NetworkConfig
        config = options.get("config")
        if config is not None and not isinstance(config, NetworkConfig):
            raise ValueError(f"config: expected a NetworkConfig, got {type(config).__name__}")
        fields = {k: v for k, v in options.items() if k in _network_fields()}
        if fields:
            (config or NetworkConfig()).replace(**fields)


def _is_estimate(x) -> bool:
    return isinstance(x, str) and x == "estimate"


def _describe(x) -> str:
    return repr(x) if x is None or isinstance(x, str) else f"an array of shape {np.shape(x)}"


def _warn_frame_trap(problem) -> None:
    """Warn when the measurements sit far (> FRAME_TRAP_MM RMS) from the model's flange."""
    d = problem.robot.fk(problem.q)[:, :3, 3] - problem.measured
    rms = float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
    if rms > FRAME_TRAP_MM:
        warnings.warn(f"measured: the measurements lie {rms:.0f} mm RMS from where the robot's "
                      f"base and flange frames put the flange (more than {FRAME_TRAP_MM:g} mm); "
                      "positions in a measuring device's frame or an unknown tool look like "
                      "this -- pass base='estimate', tool='estimate' to identify the frames "
                      "(or the known frames as 4x4 arrays)", UserWarning, stacklevel=3)


def _estimated_frames(robot, q, measured, base, tool):
    """The robot to calibrate: as given, with known (4, 4) frames, or with estimated
    tracker and probe frames. Returns (robot, None | FrameFit | dict of given frames)."""
    if base is None and tool is None:
        return robot, None
    if _is_estimate(base) != _is_estimate(tool):
        raise ValueError(f"base, tool: 'estimate' identifies both frames together; pass "
                         f"both as 'estimate', got base={_describe(base)}, tool={_describe(tool)}")
    if not isinstance(robot, SerialRobot):
        raise ValueError(f"robot: expected a SerialRobot, got {type(robot).__name__}")
    if not _is_estimate(base):
        given = {}
        for name, T in (("base", base), ("tool", tool)):
            if isinstance(T, str):
                raise ValueError(f"{name}: expected None, 'estimate' or a rigid transform "
                                 f"(4, 4) mm, got {T!r}")
            given[name] = np.eye(4) if T is None else check_rigid(T, name)
        return _with_frames(robot, given["base"], given["tool"]), given
    qq = _joints(robot, q, "q")
    pos = _positions(measured, len(qq), "measured")
    _check_units(robot, qq, pos, "measured")
    frames = estimate_frames(robot, qq, pos)
    return apply_frames(robot, frames.base, frames.tool), frames
