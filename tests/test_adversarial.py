"""Adversarial and property-based checks of every public entry point (issue 14).

Three parts:

* a **registry** (:data:`CASES`): for every public callable of ``robocal`` at
  least one bad call, the argument its error must name and the error type;
  :func:`test_every_public_callable_has_an_adversarial_case` fails when a new
  public function has no entry (only the types listed in :data:`EXEMPT`, with
  the reason, are excused);
* **generated bad inputs** (hypothesis): arrays holding NaN/inf/huge values,
  of the wrong dtype or the wrong shape, bad scalars (text, bools, NaN,
  negatives, fractions) for every numeric option, bad seeds;
* **degenerate data** judged by the data, not by equality: near-duplicate
  poses, poses that move one joint only, points on a line, targets out of
  reach, models that return NaN.

The rule checked everywhere: the error is a ``ValueError`` or ``TypeError``
whose message starts with the argument's name. Small robots and data; the
file runs in well under a minute.
"""
import inspect
import types
import warnings

import benchlib
import numpy as np
import peers
import pytest
from _support import density, real_data
from _support import widgets as support_widgets
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import robocal
from robocal import ArgumentTypeError, CompensationWarning, UndeterminedWarning
from robocal._validate import (
    check_array,
    check_choice,
    check_float,
    check_int,
    check_rng,
    distinct_poses,
)
from robocal.calibration import RegistrationWarning, UndeterminedFramesWarning
from robocal.calibration import problem as cm

ROBOT = robocal.kr6r900()
TRUE = ROBOT.with_errors(robocal.random_errors(ROBOT, rng=1))
Q = robocal.sample_joints(ROBOT, 30, rng=2)
POS = TRUE.fk(Q)[:, :3, 3]
SETTINGS = settings(max_examples=15, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
BAD = (ValueError, TypeError)
FILE_BAD = BAD + (FileNotFoundError,)      # a missing file: FileNotFoundError naming it


class Model:
    """The true robot as a calibration model (predict only)."""

    def predict(self, q):
        return TRUE.fk(q)[..., :3, 3]


class NaNModel:
    def predict(self, q):
        return np.full(np.shape(q)[:-1] + (3,), np.nan)


class Ensemble:
    def predict(self, x):
        return np.zeros((2, len(x), 1))


def _write(path, text):
    with open(path, "w") as f:
        f.write(text)
    return True


def _problem():
    ident = robocal.identifiability(ROBOT, Q)
    return cm.Problem(ROBOT, Q, POS, ident)


def _lm_result():
    return robocal.calibrate(ROBOT, Q, POS, method="lm")


def _planar():
    return robocal.kinematics.random_articulated_robot(2, rng=0)


NAN_Q = Q.copy()
NAN_Q[3, 2] = np.nan
TEXT = "abc"
Z3 = np.zeros((4, 3))

# --------------------------------------------------------------------------- registry
#: public name -> [(argument the message starts with, bad call)]; every call must raise
#: ValueError or TypeError with a message starting with that name.
CASES = {
    "ArticulatedPlanarRobot": [("lengths", lambda: robocal.kinematics.ArticulatedPlanarRobot([np.nan, 1.0]))],
    "LinearPlanarRobot": [("offsets", lambda: robocal.kinematics.LinearPlanarRobot(np.full((2, 2), np.inf)))],
    "GAOptions": [("population", lambda: robocal.GAOptions(population="30")),
                  ("generations", lambda: robocal.GAOptions(generations=2.5)),
                  ("max_seconds", lambda: robocal.GAOptions(max_seconds=-1)),
                  ("target", lambda: robocal.GAOptions(target=np.nan))],
    "NetworkConfig": [("epochs", lambda: robocal.NetworkConfig(epochs="many")),
                      ("learning_rate", lambda: robocal.NetworkConfig(learning_rate="fast")),
                      ("hidden", lambda: robocal.NetworkConfig(hidden=(10, 2.5))),
                      ("activation", lambda: robocal.NetworkConfig(activation=["tanh"]))],
    "SearchSpace": [("layers", lambda: robocal.SearchSpace(layers=(3, 1)))],
    "SerialRobot": [("base", lambda: robocal.SerialRobot(ROBOT.mdh, 2 * np.eye(4), np.eye(4),
                                                         ROBOT.limits, ROBOT.joint_sign)),
                    ("limits", lambda: robocal.SerialRobot(ROBOT.mdh, np.eye(4), np.eye(4),
                                                           ROBOT.limits[:, ::-1],
                                                           ROBOT.joint_sign)),
                    ("limits", lambda: robocal.SerialRobot(
                        ROBOT.mdh, np.eye(4), np.eye(4),
                        np.where(np.eye(6, 2) > 0, np.nan, ROBOT.limits), ROBOT.joint_sign))],
    "accuracy_report": [("measured", lambda: robocal.accuracy_report(Z3, np.zeros(3))),
                        ("predicted", lambda: robocal.accuracy_report(Z3 + 1e200, Z3))],
    "apply_frames": [("base", lambda: robocal.calibration.apply_frames(ROBOT, 2 * np.eye(4), np.zeros(3)))],
    "articulated_data": [("n_samples", lambda: robocal.kinematics.articulated_data(2, -1, rng=0))],
    "articulated_ideal_position": [("theta", lambda: robocal.kinematics.articulated_ideal_position(
        [[np.nan, 0.0]], [1.0, 1.0]))],
    "articulated_joint_positions": [("theta", lambda: robocal.kinematics.articulated_joint_positions(
        [[TEXT, 0.0]], [1.0, 1.0]))],
    "articulated_measured_position": [("theta", lambda: robocal.kinematics.articulated_measured_position(
        [[np.inf, 0.0]], [1.0, 1.0], [0.0, 0.0], [0.0, 0.0]))],
    "backlash_offsets": [("backlash", lambda: robocal.data.backlash_offsets(np.ones((3, 6)), np.nan))],
    "backlash_play": [("q", lambda: robocal.data.backlash_play(NAN_Q, 0.001))],
    "build_mlp": [("n_in", lambda: robocal.nn.build_mlp(0, 3))],
    "calibrate": [("rng", lambda: robocal.calibrate(ROBOT, Q, POS, method="ga", rng="abc")),
                  ("max_nfev", lambda: robocal.calibrate(ROBOT, Q, POS, max_nfev=0)),
                  ("q", lambda: robocal.calibrate(ROBOT, Q.astype(str), POS))],
    "check_options": [("max_nfev", lambda: robocal.calibration.check_options("lm", {"max_nfev": -1}))],
    "check_joints": [("q", lambda: robocal.kinematics.check_joints([["0.1"] * 6], 6))],
    "check_limits": [("q", lambda: robocal.kinematics.check_limits(ROBOT, np.rad2deg(Q)))],
    "check_rigid": [("tool", lambda: robocal.kinematics.check_rigid(2 * np.eye(4), "tool"))],
    "commanded_directions": [("q", lambda: robocal.nn.commanded_directions(NAN_Q))],
    "compensate": [("q_nominal", lambda: robocal.compensate(Model(), ROBOT, np.rad2deg(Q[:2]))),
                   ("iterations", lambda: robocal.compensate(Model(), ROBOT, Q[:2],
                                                             iterations="many")),
                   ("tol", lambda: robocal.compensate(Model(), ROBOT, Q[:2], tol=np.nan)),
                   ("model", lambda: robocal.compensate(NaNModel(), ROBOT, Q[:2]))],
    "compliance_offsets": [("compliance", lambda: robocal.data.compliance_offsets(ROBOT, Q, TEXT))],
    "coverage": [("truth", lambda: robocal.nn.coverage(np.full((3, 3), np.nan), Z3[:3],
                                                    Z3[:3] + 1))],
    "cx_blend": [("rng", lambda: robocal.ga.cx_blend(Z3, Z3, rng=1.5))],
    "cx_line": [("rng", lambda: robocal.ga.cx_line(Z3, Z3, rng=True))],
    "cx_sbx": [("rng", lambda: robocal.ga.cx_sbx(Z3, Z3, rng="seed"))],
    "cx_uniform": [("rng", lambda: robocal.ga.cx_uniform(Z3, Z3, rng=-3))],
    "deg2rad": [("deg", lambda: robocal.deg2rad("ninety"))],
    "direction_features": [("q", lambda: robocal.nn.direction_features(NAN_Q, np.ones((30, 6))))],
    "effective_joints": [("q", lambda: robocal.data.effective_joints(ROBOT, NAN_Q))],
    "ensemble_spread": [("x", lambda: robocal.nn.ensemble_spread(Ensemble(), [[np.nan]]))],
    "error_measure": [("reading", lambda: robocal.data.error_measure(Z3, reading="per furlong"))],
    "error_names": [("n_joints", lambda: robocal.kinematics.error_names("six"))],
    "estimate_frames": [("measured", lambda: robocal.estimate_frames(ROBOT, Q, POS * 1e200)),
                        ("k", lambda: robocal.estimate_frames(ROBOT, Q, POS, k=np.nan))],
    "evolve": [("population", lambda: robocal.evolve(lambda p: p.sum(1), [0], [1],
                                                     population=10.5)),
               ("rng", lambda: robocal.evolve(lambda p: p.sum(1), [0], [1], rng="abc"))],
    "evolve_paper": [("generations", lambda: robocal.ga.evolve_paper(lambda p: p.sum(1), 2,
                                                                  generations=-3))],
    "figure_png": [("fig", lambda: support_widgets.figure_png("not a figure"))],
    "with_text": [("png", lambda: support_widgets.with_text(b"not a png", {"k": "v"}))],
    "figure_widget": [("draw", lambda: support_widgets.figure_widget("not callable"))],
    "fit_de": [("maxiter", lambda: robocal.calibration.fit_de(_problem(), maxiter=0))],
    "fit_ga": [("population", lambda: robocal.calibration.fit_ga(_problem(), population=1))],
    "fit_lm": [("max_nfev", lambda: robocal.calibration.fit_lm(_problem(), max_nfev=0))],
    "make_problem": [("robot", lambda: robocal.calibration.make_problem("kr6", Q, POS))],
    "rotvec_to_rotation": [("w", lambda: robocal.kinematics.rotvec_to_rotation(np.zeros(2)))],
    "skew": [("v", lambda: robocal.kinematics.skew([np.nan, 0.0, 0.0]))],
    "fit_frames": [("k", lambda: robocal.calibration.fit_frames(_problem(), k=-1))],
    "fit_gp": [("x", lambda: robocal.nn.fit_gp(np.full((5, 2), np.nan), np.zeros((5, 1))))],
    "fit_hybrid": [("options", lambda: robocal.calibration.fit_hybrid(_problem(), epochz=2))],
    "fit_joint_map": [("measured", lambda: robocal.calibration.fit_joint_map(ROBOT, Q, POS.T, 2))],
    "fit_nn": [("epochs", lambda: robocal.calibration.fit_nn(_problem(), epochs=-1))],
    "fit_sequence": [("windows", lambda: robocal.nn.fit_sequence(np.full((10, 3, 2), np.nan),
                                                              np.zeros((10, 3))))],
    "fk_rates": [("repeat", lambda: benchlib.fk_rates(ROBOT, Q, repeat=0))],
    "fk_tables": [("tables", lambda: robocal.kinematics.fk_tables(ROBOT, np.full((1, 6, 4), np.nan), Q))],
    "fk_tables_positions": [("q", lambda: robocal.kinematics.fk_tables_positions(ROBOT, ROBOT.mdh[None],
                                                                      NAN_Q))],
    "flatten_errors": [("errors", lambda: robocal.kinematics.flatten_errors(np.zeros((6, 3))))],
    "from_urdf": [("URDF text: tip", lambda: robocal.from_urdf(robocal.to_urdf(ROBOT), tip="nowhere"))],
    "gravity_torques": [("q", lambda: robocal.data.gravity_torques(ROBOT, NAN_Q))],
    "identifiability": [("q", lambda: robocal.identifiability(ROBOT, NAN_Q))],
    "init_uniform": [("rng", lambda: robocal.ga.init_uniform([0], [1], 3, rng="x"))],
    "joint_angles": [("q", lambda: robocal.kinematics.joint_angles(ROBOT, NAN_Q))],
    "joint_error": [("q", lambda: robocal.calibration.joint_error(np.zeros((6, 5, 2)), NAN_Q))],
    "joint_frames": [("q", lambda: robocal.kinematics.joint_frames(ROBOT, np.zeros(5)))],
    "joint_jacobian": [("q", lambda: robocal.kinematics.joint_jacobian(ROBOT, [[TEXT] * 6]))],
    "joint_map_design": [("harmonics", lambda: robocal.calibration.joint_map_design(ROBOT, Q, -2))],
    "kabsch": [("points", lambda: robocal.calibration.kabsch(np.outer(np.arange(5.0), [1, 2, 3]),
                                                 np.outer(np.arange(5.0), [1, 2, 3])))],
    "linear_data": [("n_samples", lambda: robocal.kinematics.linear_data(2, 2.5, rng=0))],
    "linear_ideal_position": [("d", lambda: robocal.kinematics.linear_ideal_position([[np.nan, 1.0]]))],
    "linear_joint_positions": [("d", lambda: robocal.kinematics.linear_joint_positions([[TEXT, 1.0]]))],
    "linear_measured_position": [("d", lambda: robocal.kinematics.linear_measured_position(
        [[np.inf, 1.0]], np.zeros((2, 2))))],
    "load_ipa": [("series", lambda: robocal.load_ipa(series="Z"))],
    # few poses (issue 11): geometry from full poses, the CV hybrid, what poses determine
    "fit_geometric": [("sigma_position", lambda: robocal.calibration.fit_geometric(_problem(),
                                                                        sigma_position=-1.0)),
                      ("max_nfev", lambda: robocal.calibration.fit_geometric(_problem(), max_nfev="many")),
                      ("fix", lambda: robocal.calibration.fit_geometric(_problem(), fix=["dq1"]))],
    "parameter_names": [("n_joints", lambda: robocal.calibration.parameter_names(-1))],
    "fit_hybrid_cv": [("harmonics", lambda: robocal.calibration.fit_hybrid_cv(_problem(), harmonics=[-2])),
                      ("folds", lambda: robocal.calibration.fit_hybrid_cv(_problem(), folds=1))],
    "identified_parameters": [("q", lambda: robocal.calibration.identified_parameters(ROBOT, NAN_Q))],
    "pose_jacobian": [("q", lambda: robocal.kinematics.pose_jacobian(ROBOT, NAN_Q))],
    "reregister_frames": [("q", lambda: robocal.calibration.reregister_frames(_lm_result(), NAN_Q, POS)),
                          ("max_nfev", lambda: robocal.calibration.reregister_frames(_lm_result(), Q, POS,
                                                                         max_nfev=0))],
    # scale-out (issue 13): seeded tasks on an executor
    "run_tasks": [("executor", lambda: robocal.parallel.run_tasks(print, [(1,)], executor=object())),
                  ("num_threads", lambda: robocal.parallel.run_tasks(print, [(1,)], num_threads=0)),
                  ("fn", lambda: robocal.parallel.run_tasks("print", [(1,)]))],
    "sweep": [("rng", lambda: robocal.parallel.sweep(print, [1], rng="abc"))],
    "task_seeds": [("rng", lambda: robocal.parallel.task_seeds(1.5, 3)),
                   ("shape", lambda: robocal.parallel.task_seeds(0, -3))],
    "density_study": [("train_sets", lambda: density.density_study([], [], [], sizes=[1],
                                                                   rng=0))],
    "retrain": [("train_sets", lambda: density.retrain([], [], [], [1], (0, 0, 0), rng=0))],
    # studies on measured data (chapter 7b)
    "pose_density_study": [("sizes", lambda: real_data.pose_density_study(
                               ROBOT, Q, POS, sizes=[-5], test=np.arange(20, 30))),
                           ("seeds[0]", lambda: real_data.pose_density_study(
                               ROBOT, Q, POS, sizes=[10], test=np.arange(20, 30), seeds="a"))],
    "blocked_splits": [("labels", lambda: real_data.blocked_splits([np.nan, 1.0])),
                       ("labels", lambda: real_data.blocked_splits([1, 1, 1]))],
    "random_splits": [("folds", lambda: real_data.random_splits(np.arange(10), folds="3")),
                      ("rng", lambda: real_data.random_splits(np.arange(10), rng="abc"))],
    "inner_splits": [("folds", lambda: real_data.inner_splits(np.arange(10), folds=1))],
    "plateau_sessions": [("values", lambda: real_data.plateau_sessions([1.0, np.nan, 2.0])),
                         ("min_fraction", lambda: real_data.plateau_sessions(np.ones(10),
                                                                           min_fraction=2))],
    "harmonics_ladder": [("limit", lambda: real_data.harmonics_ladder([2, 4], limit=-3))],
    "harmonics_curve": [("ridge", lambda: real_data.harmonics_curve(
                            ROBOT, Q, POS, real_data.random_splits(np.arange(30), rng=0),
                            ridge=-1))],
    "choose_split_harmonics": [("factor", lambda: real_data.choose_split_harmonics(
                                   ROBOT, Q, POS, real_data.random_splits(np.arange(30), rng=0),
                                   factor=0.5))],
    "validation_study": [("q", lambda: real_data.validation_study(
                             ROBOT, NAN_Q, POS, {"a": (np.arange(20), np.arange(20, 30))}))],
    "load_result": [("x.json", lambda: _write("x.json", "[]") and robocal.load_result("x.json"))],
    "load_robot": [("spec", lambda: robocal.load_robot(3.5))],
    "make_compliant_dataset": [("n", lambda: robocal.data.make_compliant_dataset(ROBOT, TRUE, -5, 0.0,
                                                                            rng=0))],
    "make_dataset": [("noise", lambda: robocal.make_dataset(ROBOT, TRUE, 5, rng=0,
                                                            noise=np.nan)),
                     ("rng", lambda: robocal.make_dataset(ROBOT, TRUE, 5, rng=1.5))],
    "make_scaled_dataset": [("before", lambda: robocal.data.make_scaled_dataset(
        ROBOT, robocal.random_errors(ROBOT, rng=0), 5, np.nan, rng=0))],
    "make_train_test": [("n_train", lambda: robocal.data.make_train_test(ROBOT, TRUE, "5", 5))],
    "make_trajectories": [("n_steps", lambda: robocal.data.make_trajectories(ROBOT, TRUE, 2, -1,
                                                                        0.001, rng=0))],
    "mapped": [("fitness_one", lambda: robocal.ga.mapped("not callable"))],
    "mdh_transform": [("alpha", lambda: robocal.kinematics.mdh_transform(TEXT, 0, 0, 0))],
    "measure": [("noise", lambda: robocal.measure(TRUE, Q, rng=0, noise=-1))],
    "motion_signs": [("q", lambda: robocal.data.motion_signs(NAN_Q))],
    "mse_mm2": [("predicted", lambda: robocal.mse_mm2(Z3[:, :2], Z3)),
                ("predicted, measured", lambda: robocal.mse_mm2(Z3, np.zeros((5, 3))))],
    "mse_axis_mm2": [("b", lambda: robocal.nn.mse_axis_mm2(Z3, np.zeros((4, 1))))],
    "mut_correlated": [("rng", lambda: robocal.ga.mut_correlated(Z3, Z3, 0.1, rng="x"))],
    "mut_gaussian": [("sigma", lambda: robocal.ga.mut_gaussian(Z3, np.nan))],
    "nn_features": [("inputs", lambda: robocal.calibration.nn_features(ROBOT, Q, inputs="elbows"))],
    "observability": [("criterion", lambda: robocal.calibration.observability(ROBOT, Q, criterion="Z"))],
    "one_fifth_rule": [("success_rate", lambda: robocal.ga.one_fifth_rule(0.1, np.nan))],
    "optimiser_race": [("n_poses", lambda: peers.optimiser_race(-5))],
    "paper_split": [("n_train", lambda: robocal.calibration.paper_split(
        robocal.make_dataset(ROBOT, TRUE, 20, rng=0), n_train=-1))],
    "pose_to_xyzrpy": [("T", lambda: robocal.pose_to_xyzrpy(np.full((4, 4), np.nan)))],
    "position_errors": [("predicted", lambda: robocal.position_errors(POS, POS[0])),
                        ("measured", lambda: robocal.position_errors(POS, POS[:, :1]))],
    "position_jacobian": [("point", lambda: robocal.kinematics.position_jacobian(ROBOT, Q, [np.nan] * 3))],
    "position_joints": [("q", lambda: robocal.calibration.position_joints(ROBOT, NAN_Q))],
    "probe_positions": [("flange", lambda: robocal.calibration.probe_positions(np.zeros((3, 3)), np.eye(4),
                                                                   np.zeros(3)))],
    "rad2deg": [("rad", lambda: robocal.rad2deg("pi"))],
    "random_articulated_robot": [("n_links", lambda: robocal.kinematics.random_articulated_robot(0))],
    "random_errors": [("angle", lambda: robocal.random_errors(ROBOT, rng=0, angle=np.nan))],
    "random_linear_robot": [("n_links", lambda: robocal.kinematics.random_linear_robot(-2))],
    "random_walk": [("step", lambda: robocal.data.random_walk(ROBOT, 2, 3, rng=0, step=np.nan))],
    "rbf_kernel": [("signal", lambda: robocal.nn.rbf_kernel(Z3, Z3, np.ones(3), np.nan))],
    "read_measurements": [("unit", lambda: robocal.read_measurements("x.csv", "furlong"))],
    "read_robot_file": [("/no/such/robot.toml", lambda: robocal.kinematics.read_robot_file("/no/such/robot.toml"))],
    "repair_reflect": [("lower", lambda: robocal.ga.repair_reflect(Z3, [np.nan] * 3, [1] * 3))],
    "reregister_base": [("q", lambda: robocal.calibration.reregister_base(_lm_result(), np.rad2deg(Q[:3]),
                                                              POS[:3])),
                        ("measured", lambda: robocal.calibration.reregister_base(_lm_result(), Q[:4],
                                                                     POS[::-1][:4]))],
    "robot_from_table": [("base", lambda: robocal.kinematics.robot_from_table(ROBOT.mdh, base=2 * np.eye(4))),
                         ("limits", lambda: robocal.kinematics.robot_from_table(ROBOT.mdh,
                                                                     limits=[["-pi", "pi"]] * 6)),
                         ("table", lambda: robocal.kinematics.robot_from_table(ROBOT.mdh.astype(str)))],
    "rotation_to_rpy": [("R", lambda: robocal.kinematics.rotation_to_rpy(np.full((3, 3), np.nan)))],
    "rpy_to_rotation": [("rpy", lambda: robocal.kinematics.rpy_to_rotation([TEXT, 0, 0]))],
    "sample_data": [("n_samples", lambda: robocal.kinematics.sample_data(_planar(), -1, rng=0))],
    "sample_joints": [("n", lambda: robocal.sample_joints(ROBOT, "3", rng=0)),
                      ("rng", lambda: robocal.sample_joints(ROBOT, 3, rng=-1))],
    "save_result": [("result", lambda: robocal.save_result(object(), "never.json"))],
    "search_networks": [("population", lambda: robocal.search_networks(
        Z3, Z3, population="16")), ("rng", lambda: robocal.search_networks(Z3, Z3, rng="abc"))],
    "sel_best": [("k", lambda: robocal.ga.sel_best(np.arange(5.0), -1))],
    "sel_tournament": [("rng", lambda: robocal.ga.sel_tournament(np.arange(5.0), 2, rng=2.5))],
    "sel_truncation": [("rng", lambda: robocal.ga.sel_truncation(np.arange(5.0), 2, 3, rng="x"))],
    "select_harmonics": [("measured", lambda: robocal.calibration.select_harmonics(ROBOT, Q, POS[:5]))],
    "select_poses": [("n", lambda: robocal.calibration.select_poses(ROBOT, Q, 2.5)),
                     ("criterion", lambda: robocal.calibration.select_poses(ROBOT, Q, 5, criterion=["D"]))],
    "sequence_windows": [("k", lambda: robocal.nn.sequence_windows(np.zeros((3, 10, 6)), 0))],
    "skeleton_points": [("q", lambda: robocal.kinematics.skeleton_points(ROBOT, NAN_Q))],
    "split_validation": [("val_fraction", lambda: robocal.nn.split_validation(Z3, Z3, np.nan))],
    "standard_dh_fk": [("dh", lambda: robocal.kinematics.standard_dh_fk(np.full((6, 4), np.nan),
                                                             np.zeros(6)))],
    "standard_to_mdh": [("dh", lambda: robocal.kinematics.standard_to_mdh(np.full((6, 3), 1.0)))],
    "to_urdf": [("effort", lambda: robocal.to_urdf(ROBOT, effort="strong"))],
    "torch_generator": [("rng", lambda: robocal.nn.torch_generator("abc"))],
    "train_batched": [("x", lambda: robocal.nn.train_batched(np.full((5, 1), np.nan),
                                                          np.zeros((5, 1)), n_members=1))],
    "train_network": [("x", lambda: robocal.train_network(np.full((5, 1), np.inf),
                                                          np.zeros((5, 1)))),
                      ("rng", lambda: robocal.train_network(np.zeros((5, 1)), np.zeros((5, 1)),
                                                            robocal.NetworkConfig(epochs=1),
                                                            rng="abc"))],
    "train_population": [("y", lambda: robocal.nn.train_population(np.zeros((5, 1)),
                                                                  [[TEXT]] * 5, n_members=1))],
    "train_test_split": [("n_train", lambda: robocal.train_test_split(
        robocal.make_dataset(ROBOT, TRUE, 10, rng=0), -3))],
    "training_speedup": [("members", lambda: benchlib.training_speedup(members=0))],
    "unflatten_errors": [("flat", lambda: robocal.kinematics.unflatten_errors(np.zeros(23)))],
    "within_limits": [("q", lambda: robocal.kinematics.within_limits(ROBOT, NAN_Q))],
    "write_measurements": [("q", lambda: robocal.write_measurements("never.csv", NAN_Q, POS,
                                                                    "rad"))],
    "xyzrpy_to_pose": [("p", lambda: robocal.xyzrpy_to_pose([np.nan] * 6))],
}

#: Public callables without a bad-input case, and why. Result types are built by the
#: functions above from validated inputs (constructing one by hand is not an entry point);
#: the robot factories and availability probes take no data.
EXEMPT = {
    # result / record types (frozen dataclasses returned by the entry points)
    "AccuracyReport": "result type", "Population": "result type",
    "CalibrationResult": "result type", "Fit": "result type (of the fit_* functions)",
    "Problem": "record type (make_problem checks what goes in)", "Dataset": "result type", "FrameFit": "result type",
    "GAResult": "result type", "GaussianProcess": "result type",
    "HybridCalibrationResult": "result type", "IPAData": "result type",
    "Identifiability": "result type", "JointMap": "result type",
    "Measurements": "result type", "NNCalibrationResult": "result type",
    "Normalizer": "result type", "PlanarData": "result type", "SearchResult": "result type",
    "SequenceModel": "result type", "TrainedNetwork": "result type",
    "TrainingHistory": "result type", "Trajectories": "result type",
    # the error and warning classes the checks raise
    "ArgumentTypeError": "exception type", "CompensationWarning": "warning type",
    "RegistrationWarning": "warning type", "UndeterminedFramesWarning": "warning type",
    "UndeterminedWarning": "warning type", "JointRangeWarning": "warning type",
    "WorseFitWarning": "warning type", "WorseFitError": "exception type",
    "FileFormatError": "exception type", "TaskError": "exception type (a failed task)",
    # result types of the few-pose fits, the scale-out and the studies
    "DensityStudy": "result type", "PoseDensityStudy": "result type",
    "HarmonicsChoice": "result type", "SplitHarmonicsChoice": "result type",
    "IdentifiedParameters": "result type", "MappedCalibrationResult": "result type",
    "NetworkChoice": "result type", "RidgeChoice": "result type", "SplitResult": "result type",
    # factories without arguments and probes that answer True/False for any input
    "kr6r900": "no arguments", "ur10": "no arguments",
    "ipa_data_available": "answers True/False (a missing folder is False, not an error)",
    "peer_available": "answers True/False (an unknown peer is not installed)",
}


#: Every module whose ``__all__`` is public API: the package, its subpackages and
#: the opt-in modules.
PUBLIC_MODULES = ("robocal", "robocal.kinematics", "robocal.data", "robocal.ga", "robocal.nn",
                  "robocal.calibration", "robocal.parallel",
                  # the book's studies and widgets (book/_support) and the benchmarks' library
                  "_support.density", "_support.real_data", "_support.widgets", "benchlib")


def _public_callables(extra=()):
    import importlib
    found = {}
    for name in PUBLIC_MODULES + tuple(extra):
        mod = importlib.import_module(name)
        for n in mod.__all__:
            obj = getattr(mod, n)
            if isinstance(obj, types.ModuleType) or not callable(obj):
                continue
            assert found.get(n, obj) is obj, f"{n} names two different objects"
            found[n] = obj
    return sorted(found)


def test_every_public_callable_has_an_adversarial_case():
    public = set(_public_callables())
    missing = sorted(public - set(CASES) - set(EXEMPT))
    assert not missing, f"public callables without an adversarial case in CASES: {missing}"
    stale = sorted((set(CASES) | set(EXEMPT)) - public)
    assert not stale, f"CASES/EXEMPT name callables robocal no longer has: {stale}"
    assert not set(CASES) & set(EXEMPT)


def test_the_registry_check_catches_a_new_function(monkeypatch):
    """The completeness test above can fail: a new public function without a case is found."""
    monkeypatch.setattr(robocal.calibration, "brand_new_entry_point", lambda x: x, raising=False)
    monkeypatch.setattr(robocal.calibration, "__all__",
                        [*robocal.calibration.__all__, "brand_new_entry_point"])
    assert "brand_new_entry_point" in set(_public_callables()) - set(CASES) - set(EXEMPT)


def _flat_cases():
    return [pytest.param(arg, call, id=f"{name}-{k}-{arg}")
            for name, cases in sorted(CASES.items()) for k, (arg, call) in enumerate(cases)]


@pytest.mark.parametrize("arg, call", _flat_cases())
def test_registry_case_names_the_argument(arg, call, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(FILE_BAD) as info:
            call()
    message = str(info.value)
    assert message.startswith(arg), f"expected the message to start with {arg!r}: {message}"


# --------------------------------------------------------------------------- strategies
def bad_values(kind):
    """Arrays spoiled by one entry: NaN, +-inf or (for positions) a huge number."""
    specials = [np.nan, np.inf, -np.inf] + ([1e200, -1e15] if kind == "positions" else [])
    return st.sampled_from(specials)


def spoiled(a, kind):
    return st.tuples(st.integers(0, a.shape[0] - 1), st.integers(0, a.shape[1] - 1),
                     bad_values(kind)).map(lambda t: _set(a, *t))


def _set(a, i, j, v):
    b = np.array(a, dtype=float)
    b[i, j] = v
    return b, i


WRONG_DTYPE = st.sampled_from(["strings", "complex", "object", "bools", "ragged"])


def wrong_dtype(a, kind):
    if kind == "strings":
        return a.astype(str)
    if kind == "complex":
        return a + 1j
    if kind == "object":
        return np.array([[object()] * a.shape[1]] * len(a), dtype=object)
    if kind == "bools":
        return a > 0
    return [list(r) for r in a[:-1]] + [list(a[-1, :-1])]


def wrong_shape(a):
    return st.sampled_from([a.T, a[:, :-1], a[0], a[..., None], np.empty((0, a.shape[1])),
                            a.ravel()])


BAD_INT = st.one_of(st.text(max_size=3), st.booleans(), st.integers(max_value=-1),
                    st.floats(allow_nan=True, allow_infinity=True).filter(
                        lambda f: not (np.isfinite(f) and float(f).is_integer())),
                    st.just(None).map(lambda _: [3]))
BAD_FLOAT = st.one_of(st.text(max_size=3), st.booleans(), st.just(np.nan), st.just(-np.inf),
                      st.just([1.0]))
BAD_RNG = st.one_of(st.text(min_size=1, max_size=3), st.booleans(),
                    st.integers(max_value=-1), st.floats(allow_nan=True).filter(
                        lambda f: not float(f).is_integer() if np.isfinite(f) else True),
                    st.just(object()))


# --------------------------------------------------------------------------- arrays
@SETTINGS
@given(data=st.data(), which=st.sampled_from(["q", "measured"]))
def test_calibrate_names_the_spoiled_row(data, which):
    source = Q if which == "q" else POS
    bad, row = data.draw(spoiled(source, "joints" if which == "q" else "positions"))
    args = {"q": Q, "measured": POS, which: bad}
    with pytest.raises(ValueError, match=rf"^{which}: .*\b{row}\b"):
        robocal.calibrate(ROBOT, args["q"], args["measured"])


@SETTINGS
@given(kind=WRONG_DTYPE, which=st.sampled_from(["q", "measured", "targets"]))
def test_wrong_dtypes_are_refused_by_name(kind, which):
    if which == "targets":
        with pytest.raises(ValueError, match=r"^targets: expected"):
            robocal.compensate(Model(), ROBOT, Q[:5], wrong_dtype(POS[:5], kind))
        return
    args = {"q": Q, "measured": POS}
    args[which] = wrong_dtype(args[which], kind)
    with pytest.raises(ValueError, match=rf"^{which}: expected"):
        robocal.calibrate(ROBOT, args["q"], args["measured"])


@SETTINGS
@given(data=st.data())
def test_wrong_shapes_never_broadcast(data):
    bad = data.draw(wrong_shape(POS))
    for call, name in ((lambda m: robocal.calibrate(ROBOT, Q, m), "measured"),
                       (lambda m: robocal.position_errors(POS, m), "measured|predicted, measured"),
                       (lambda m: robocal.accuracy_report(POS, m), "measured"),
                       (lambda m: robocal.calibration.kabsch(POS, m), "points, reference|reference")):
        with pytest.raises(ValueError, match=rf"^({name})"):
            call(bad)


@SETTINGS
@given(scale=st.sampled_from([1e9, 1e12, 1e200, 1e-3]), shift=st.sampled_from([0.0, 6.0]))
def test_implausible_magnitudes_and_units_are_refused(scale, shift):
    """1e9, 1e12, 1e200 times the positions, and metres seen by a tracker 6 m away."""
    m = POS * scale + shift
    with pytest.raises(ValueError, match=r"^measured: "):
        robocal.calibrate(ROBOT, Q, m)
    with pytest.raises(ValueError, match=r"^measured: "):
        robocal.estimate_frames(ROBOT, Q, m)
    with pytest.raises(ValueError, match=r"^targets: "):
        robocal.compensate(Model(), ROBOT, Q[:5], m[:5])


def test_metres_with_a_distant_tracker_name_the_unit():
    m = (POS + [6000.0, -2000.0, 500.0]) / 1000.0          # metres, tracker 6 m away
    with pytest.raises(ValueError, match=r"^measured: .*metres"):
        robocal.calibrate(ROBOT, Q, m, base="estimate", tool="estimate")


# --------------------------------------------------------------------------- scalars
NUMERIC_OPTIONS = {
    "lm": ["max_nfev", "tol"],
    "ga": ["population", "generations", "max_seconds", "target"],
    "de": ["maxiter", "popsize", "max_seconds", "target"],
    "nn": ["epochs", "batch_size", "learning_rate", "holdout"],
    "hybrid": ["max_nfev", "harmonics", "ridge", "epochs"],
    "frames": ["k", "max_nfev"],
}


@SETTINGS
@given(data=st.data(), method=st.sampled_from(sorted(NUMERIC_OPTIONS)))
def test_numeric_options_are_checked_before_fitting(data, method):
    option = data.draw(st.sampled_from(NUMERIC_OPTIONS[method]))
    value = data.draw(BAD_FLOAT if option in ("tol", "max_seconds", "target", "learning_rate",
                                              "holdout", "ridge", "k") else BAD_INT)
    if option == "harmonics" and value == "auto":
        return
    with pytest.raises(BAD, match=rf"^{option}: expected"):
        robocal.calibrate(ROBOT, Q, POS, method=method, rng=0, **{option: value})


@SETTINGS
@given(rng=BAD_RNG)
def test_bad_seeds_are_refused_everywhere(rng):
    for call in (lambda: robocal.calibrate(ROBOT, Q, POS, method="ga", rng=rng),
                 lambda: robocal.sample_joints(ROBOT, 3, rng=rng),
                 lambda: robocal.evolve(lambda p: p.sum(1), [0], [1], rng=rng),
                 lambda: robocal.nn.torch_generator(rng)):
        with pytest.raises(BAD, match=r"^rng: expected a seed"):
            call()


def test_a_torch_generator_is_not_a_seed():
    import torch
    with pytest.raises(TypeError, match=r"^rng: expected a seed .* got .*Generator"):
        robocal.calibrate(ROBOT, Q, POS, method="ga", rng=torch.Generator())


@pytest.mark.parametrize("good", [None, 0, 7, np.int64(3), [1, 2], np.random.SeedSequence(4),
                                  np.random.default_rng(5)])
def test_good_seeds_still_pass(good):
    assert isinstance(check_rng(good), np.random.Generator)
    g = np.random.default_rng(9)
    assert check_rng(g) is g                               # a shared generator keeps advancing


def test_the_shared_checks():
    assert check_int(4.0, "n") == 4 and check_float(np.float32(0.5), "x") == 0.5
    for bad in ("3", True, None, [3]):
        with pytest.raises(ArgumentTypeError, match="^n: expected an integer"):
            check_int(bad, "n")
    with pytest.raises(ValueError, match=r"^n: expected an integer >= 1, got 0"):
        check_int(0, "n", minimum=1)
    with pytest.raises(ValueError, match=r"^x: expected a finite number > 0 mm, got 0"):
        check_float(0, "x", minimum=0, strict=True, unit="mm")
    with pytest.raises(ValueError, match=r"^how: expected one of \['a', 'b'\]"):
        check_choice(["a"], "how", ("a", "b"))
    with pytest.raises(ValueError, match=r"^p: magnitude|^p: .*above 1e\+06 mm in rows \[1\]"):
        check_array([[0, 0, 0], [0, 2e6, 0]], "p", (None, 3), max_abs=1e6, unit="mm")
    assert issubclass(ArgumentTypeError, TypeError) and issubclass(ArgumentTypeError, ValueError)


# --------------------------------------------------------------------------- messages
def test_a_misspelt_hybrid_option_is_named_before_the_lm_stage(monkeypatch):
    ran = []
    monkeypatch.setattr("robocal.calibration.fit_lm",
                        lambda *a, **k: ran.append(1) or cm.fit_lm(*a, **k))
    with pytest.raises(ValueError, match=r"^options: .*'epoch'.* for method 'hybrid'"):
        robocal.calibrate(ROBOT, Q, POS, method="hybrid", epoch=2)
    assert not ran                                   # refused before anything was fitted


def test_bad_joint_limits_say_what_is_wrong():
    lim = ROBOT.limits.copy()
    lim[2] = lim[2, ::-1]
    with pytest.raises(ValueError, match=r"^limits: low > high in rows \[2\]"):
        robocal.SerialRobot(ROBOT.mdh, np.eye(4), np.eye(4), lim, ROBOT.joint_sign)
    lim = ROBOT.limits.copy()
    lim[4, 0] = np.nan
    with pytest.raises(ValueError, match=r"^limits: NaN joint limits in rows \[4\]"):
        robocal.SerialRobot(ROBOT.mdh, np.eye(4), np.eye(4), lim, ROBOT.joint_sign)


def test_a_model_returning_nan_is_blamed_not_q():
    with pytest.raises(ValueError, match=r"^model: predict\(q\) returned NaN/inf"):
        robocal.compensate(NaNModel(), ROBOT, Q[:3])


def test_the_calibrate_docstring_lists_only_accepted_lm_options():
    doc = inspect.getdoc(robocal.calibrate)
    assert "ftol" not in doc
    robocal.calibrate(ROBOT, Q, POS, method="lm", tol=1e-12, max_nfev=50)


def test_text_joints_are_refused_even_when_they_parse():
    with pytest.raises(ValueError, match=r"^q: expected real numbers"):
        robocal.calibrate(ROBOT, Q.astype(str), POS)
    with pytest.raises(ValueError, match=r"^q: expected real numbers"):
        ROBOT.fk(np.array(["0.1"] * 6))


# --------------------------------------------------------------------------- degenerate data
@SETTINGS
@given(jitter=st.floats(1e-9, 5e-5), seed=st.integers(0, 2**16))
def test_near_duplicate_poses_count_as_one(jitter, seed):
    rng = np.random.default_rng(seed)
    q = np.clip(Q[:1] + jitter * rng.uniform(-1, 1, (40, 6)), *ROBOT.limits.T)
    m = TRUE.fk(q)[:, :3, 3]
    with pytest.warns(UserWarning, match=r"39 duplicated poses"), \
            pytest.raises(ValueError, match=r"^q: 1 distinct pose"):
        robocal.calibrate(ROBOT, q, m)
    assert distinct_poses(q)[0] == 1


def test_poses_apart_by_more_than_the_tolerance_are_distinct():
    assert distinct_poses(np.array([[0.0] * 6, [2e-4] + [0.0] * 5]))[0] == 2
    assert distinct_poses(np.array([[0.0] * 6, [5e-5] + [0.0] * 5]))[0] == 1


def test_poses_that_move_too_few_joints_warn_what_is_undetermined():
    q = np.repeat(Q[:1], 40, axis=0)
    q[:, 1] = np.linspace(-1.5, -0.5, 40)         # joints 2 and 3 only
    q[:, 2] = np.linspace(0.5, 1.5, 40)[::-1] ** 2 - 0.5
    with pytest.warns(UndeterminedWarning, match=r"^q: the poses determine only \d+ of the "
                                                  r"\d+ .*undetermined: \["):
        robocal.calibrate(ROBOT, q, TRUE.fk(q)[:, :3, 3])


def test_poses_in_a_tiny_joint_box_warn_that_the_fit_is_ill_conditioned():
    q = Q[:1] + np.random.default_rng(1).uniform(-0.03, 0.03, (60, 6))
    ident = robocal.identifiability(ROBOT, q)
    generic = robocal.identifiability(ROBOT, Q)
    assert ident.rank == generic.rank and ident.condition > 1e3 * generic.condition
    with pytest.warns(UndeterminedWarning, match=r"^q: the identification problem is "
                                                  r"ill-conditioned \(condition number"):
        robocal.calibrate(ROBOT, q, TRUE.fk(q)[:, :3, 3])
    assert robocal.identifiability(ROBOT, Q).condition < 100        # generic poses: well posed


def test_generic_poses_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robocal.calibrate(ROBOT, Q, POS)


def test_frames_from_poses_differing_only_in_the_last_joint_warn():
    r = robocal.ur10()
    q = np.repeat(robocal.sample_joints(r, 1, rng=0), 20, axis=0)
    q[:, 5] = np.linspace(-3, 3, 20)
    m = robocal.calibration.probe_positions(r.fk(q), np.eye(4), [10.0, 20.0, 100.0]) + [1000.0, 0, 0]
    with pytest.warns(UndeterminedFramesWarning, match=r"^q: the 20 poses do not determine "
                                                       r"the frames \(condition number"):
        robocal.estimate_frames(r, q, m)


def test_frames_from_generic_poses_do_not_warn():
    r = robocal.ur10()
    q = robocal.sample_joints(r, 20, rng=0)
    m = robocal.calibration.probe_positions(r.fk(q), np.eye(4), [10.0, 20.0, 100.0]) + [1000.0, 0, 0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robocal.estimate_frames(r, q, m)


@SETTINGS
@given(direction=arrays(float, 3, elements=st.floats(-1, 1)).filter(
    lambda d: np.linalg.norm(d) > 0.1), n=st.integers(3, 8))
def test_kabsch_refuses_collinear_points(direction, n):
    p = np.outer(np.linspace(0, 100, n), direction)
    with pytest.raises(ValueError, match=r"^points: the \d+ points are collinear"):
        robocal.calibration.kabsch(p, p + 1.0)


# --------------------------------------------------------------------------- checked outputs
def test_unreachable_targets_warn_with_the_largest_miss():
    targets = TRUE.fk(Q[:4])[:, :3, 3]
    targets[2] = [5000.0, 0.0, 0.0]                    # 5 m away: out of reach
    with pytest.warns(CompensationWarning, match=r"^compensate: 1 of 4 targets missed by more "
                                                 r"than 0.01 mm \(largest miss \d+"):
        robocal.compensate(Model(), ROBOT, Q[:4], targets)
    with pytest.raises(ValueError, match=r"^compensate: .*targets missed"):
        robocal.compensate(Model(), ROBOT, Q[:4], targets, strict=True)


def test_reachable_targets_are_met_silently():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        q = robocal.compensate(Model(), ROBOT, Q[:5])
    assert np.abs(TRUE.fk(q)[:, :3, 3] - ROBOT.fk(Q[:5])[:, :3, 3]).max() < 1e-6


def test_commands_outside_the_limits_warn():
    q0 = Q[:1].copy()
    q0[0, 0] = ROBOT.limits[0, 1] - 1e-9               # on the limit of joint 1
    target = ROBOT.fk(q0)[:, :3, 3]
    step = robocal.kinematics.joint_jacobian(ROBOT, q0)[0, :3, 0]   # move further along joint 1
    with pytest.warns(CompensationWarning, match=r"commands outside the joint limits"):
        robocal.compensate(Model(), ROBOT, q0, target + 5.0 * step / np.linalg.norm(step),
                           orientation="free")


def test_compensation_refuses_joints_in_degrees_or_outside_the_limits():
    with pytest.raises(ValueError, match=r"^q_nominal: joint values outside .*degrees"):
        robocal.compensate(Model(), ROBOT, np.rad2deg(Q[:3]))


def test_reregistration_checks_its_points():
    res = _lm_result()
    with pytest.raises(ValueError, match=r"^q: joint values outside the joint limits"):
        robocal.calibration.reregister_base(res, np.rad2deg(Q[:3]), POS[:3])
    with pytest.raises(ValueError, match=r"^measured: the rigid re-registration misses"):
        robocal.calibration.reregister_base(res, Q[:4], POS[::-1][:4])
    shifted = POS[:5] + [0.0, 0.0, 2.0]
    shifted[0] += 12.0                                  # one point 12 mm off
    with pytest.warns(RegistrationWarning, match=r"^measured: .*misses its 5 points"):
        robocal.calibration.reregister_base(res, Q[:5], shifted)
    with pytest.raises(ValueError, match=r"^measured: "):
        robocal.calibration.reregister_base(res, Q[:5], POS[:5] * 1e12)


# --------------------------------------------------------------------------- the CLI
@pytest.mark.parametrize("option, value", [("--seed", "-1"), ("--holdout", "nan"),
                                           ("--holdout", "1.5"), ("--seed", "abc")])
def test_cli_numeric_options_are_named(tmp_path, capsys, option, value):
    from robocal.cli import main
    robocal.write_measurements(tmp_path / "m.csv", Q, POS, unit="rad")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            code = main(["calibrate", str(tmp_path / "m.csv"), "--robot", "kr6r900", "--unit",
                         "rad", "--out", str(tmp_path / "res"), option, value])
        except SystemExit as e:        # argparse: a value that is not a number
            code = e.code
    err = capsys.readouterr().err
    assert code != 0 and option in err
    assert not list(tmp_path.glob("res*"))             # nothing written
