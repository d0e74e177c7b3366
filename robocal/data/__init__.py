"""Data: simulated robots and measurements, non-geometric errors, measurement
files, and the IPA UR10 laser-tracker data set. Millimetres and radians.
"""
from .ipa import IPAData, load_ipa
from .ipa import data_available as ipa_data_available
from .measurements import Measurements, read_measurements, write_measurements
from .nongeometric import (
                           GRAVITY,
                           KR6_MASSES,
                           Trajectories,
                           backlash_offsets,
                           backlash_play,
                           compliance_offsets,
                           effective_joints,
                           gravity_torques,
                           make_compliant_dataset,
                           make_trajectories,
                           motion_signs,
                           random_walk,
)
from .simulation import (
                           MSE_READINGS,
                           PAPER_ERROR_RANGE,
                           PAPER_SPLIT,
                           TRACKER_NOISE_MM,
                           Dataset,
                           error_measure,
                           make_dataset,
                           make_scaled_dataset,
                           make_train_test,
                           measure,
                           random_errors,
                           sample_joints,
                           train_test_split,
)

__all__ = ['backlash_offsets', 'backlash_play', 'compliance_offsets', 'Dataset', 'effective_joints', 'error_measure', 'GRAVITY', 'gravity_torques', 'ipa_data_available', 'IPAData', 'KR6_MASSES', 'load_ipa', 'make_compliant_dataset', 'make_dataset', 'make_scaled_dataset', 'make_train_test', 'make_trajectories', 'measure', 'Measurements', 'motion_signs', 'MSE_READINGS', 'PAPER_ERROR_RANGE', 'PAPER_SPLIT', 'random_errors', 'random_walk', 'read_measurements', 'sample_joints', 'TRACKER_NOISE_MM', 'train_test_split', 'Trajectories', 'write_measurements']
