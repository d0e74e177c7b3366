"""Calibration as a pure step: :func:`calibrate` and its methods, frames,
identifiability, compensation of commands, reports and saved results.
"""
from .compensation import CompensationWarning, compensate
from .core import METHODS, calibrate, check_options, make_problem
from .fit import WorseFitError, WorseFitWarning, parameter_names
from .frames import (
                     FrameFit,
                     RegistrationWarning,
                     UndeterminedFramesWarning,
                     apply_frames,
                     estimate_frames,
                     fit_frames,
                     kabsch,
                     probe_positions,
)
from .geometric import (
                     IdentifiedParameters,
                     RidgeChoice,
                     fit_geometric,
                     fit_lm,
                     identified_parameters,
)
from .hybrid import (
                     HYBRID_CONFIG,
                     HarmonicsChoice,
                     HybridCalibrationResult,
                     MappedCalibrationResult,
                     NetworkChoice,
                     fit_hybrid,
                     fit_hybrid_cv,
)
from .identification import Identifiability, identifiability, observability, select_poses
from .joint_maps import (
                     JointMap,
                     JointRangeWarning,
                     fit_joint_map,
                     joint_error,
                     joint_map_design,
                     select_harmonics,
)
from .nonparametric import (
                     NN_CONFIG,
                     NN_DEFAULTS,
                     NNCalibrationResult,
                     fit_nn,
                     nn_features,
                     paper_split,
                     position_joints,
)
from .persistence import load_result, save_result
from .problem import Fit, Problem, fit_de, fit_ga, mse_mm2
from .registration import reregister_base, reregister_frames
from .report import AccuracyReport, accuracy_report
from .results import CalibrationResult, UndeterminedWarning, position_errors

__all__ = ['accuracy_report', 'AccuracyReport', 'apply_frames', 'calibrate', 'CalibrationResult', 'check_options', 'compensate', 'CompensationWarning', 'estimate_frames', 'Fit', 'fit_de', 'fit_frames', 'fit_ga', 'fit_geometric', 'fit_hybrid', 'fit_hybrid_cv', 'fit_joint_map', 'fit_lm', 'fit_nn', 'FrameFit', 'HarmonicsChoice', 'HYBRID_CONFIG', 'HybridCalibrationResult', 'identifiability', 'Identifiability', 'identified_parameters', 'IdentifiedParameters', 'joint_error', 'joint_map_design', 'JointMap', 'JointRangeWarning', 'kabsch', 'load_result', 'make_problem', 'mse_mm2', 'MappedCalibrationResult', 'METHODS', 'NetworkChoice', 'NN_CONFIG', 'NN_DEFAULTS', 'nn_features', 'NNCalibrationResult', 'observability', 'paper_split', 'parameter_names', 'position_errors', 'position_joints', 'probe_positions', 'Problem', 'RegistrationWarning', 'reregister_base', 'reregister_frames', 'RidgeChoice', 'save_result', 'select_harmonics', 'select_poses', 'UndeterminedFramesWarning', 'UndeterminedWarning', 'WorseFitError', 'WorseFitWarning']
