"""robocal: parametric and non-parametric robot calibration.

A reproduction, and extension, of Turković, Švaco and Jerbić (2020),
*Intelligent Algorithms for Non-parametric Robot Calibration*.
Units everywhere: millimetres and radians; an MSE is in mm^2 per pose.

The names a user needs are here (``robocal.__all__``); the rest is one import
deeper, by concept: :mod:`robocal.kinematics`, :mod:`robocal.data`,
:mod:`robocal.ga`, :mod:`robocal.nn`, :mod:`robocal.calibration`, with the
paper's numbers in :mod:`robocal.paper` and seeded tasks on executors in
:mod:`robocal.parallel`. The command line (:mod:`robocal.cli`) loads on first use.
"""
from . import calibration, data, ga, kinematics, nn, paper, parallel
from ._validate import ArgumentTypeError
from .calibration import (
    METHODS,
    AccuracyReport,
    CalibrationResult,
    CompensationWarning,
    HybridCalibrationResult,
    MappedCalibrationResult,
    NNCalibrationResult,
    UndeterminedWarning,
    accuracy_report,
    calibrate,
    compensate,
    estimate_frames,
    identifiability,
    load_result,
    mse_mm2,
    position_errors,
    save_result,
)
from .data import (
    Dataset,
    Measurements,
    ipa_data_available,
    load_ipa,
    make_dataset,
    measure,
    random_errors,
    read_measurements,
    sample_joints,
    train_test_split,
    write_measurements,
)
from .filecheck import FileFormatError
from .ga import GAOptions, GAResult, evolve
from .kinematics import (
    SerialRobot,
    deg2rad,
    from_urdf,
    kr6r900,
    load_robot,
    pose_to_xyzrpy,
    rad2deg,
    to_urdf,
    ur10,
    xyzrpy_to_pose,
)
from .nn import (
    NetworkConfig,
    SearchSpace,
    TrainedNetwork,
    mse_axis_mm2,
    search_networks,
    train_network,
)

__version__ = "0.2.0"

__all__ = [
    # robots and poses
    "SerialRobot", "kr6r900", "ur10", "load_robot", "from_urdf", "to_urdf", "deg2rad", "rad2deg",
    "pose_to_xyzrpy", "xyzrpy_to_pose",
    # data
    "Dataset", "make_dataset", "sample_joints", "random_errors", "measure", "train_test_split",
    "load_ipa", "ipa_data_available", "Measurements", "read_measurements", "write_measurements",
    # calibration and its results
    "calibrate", "METHODS", "CalibrationResult", "NNCalibrationResult", "HybridCalibrationResult",
    "MappedCalibrationResult", "position_errors", "mse_mm2", "mse_axis_mm2", "accuracy_report",
    "AccuracyReport", "compensate", "estimate_frames", "identifiability", "save_result",
    "load_result",
    # genetic algorithm and networks
    "evolve", "GAOptions", "GAResult", "NetworkConfig", "train_network", "TrainedNetwork",
    "search_networks", "SearchSpace",
    # what the checks raise and warn
    "FileFormatError", "ArgumentTypeError", "UndeterminedWarning", "CompensationWarning",
    # one import deeper, by concept
    "calibration", "data", "ga", "kinematics", "nn", "paper", "parallel",
]


_OPT_IN = ("cli",)


def __getattr__(name):
    """Load the command line module (``robocal.cli``) on first use."""
    if name in _OPT_IN:
        import importlib
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'robocal' has no attribute {name!r}")
