"""Serial and planar robots: modified-DH forward kinematics, rotations, analytic
Jacobians, robot files and URDF. Millimetres and radians.
"""
from .jacobians import joint_jacobian, pose_jacobian, position_jacobian
from .planar import (
                     ArticulatedPlanarRobot,
                     LinearPlanarRobot,
                     PlanarData,
                     articulated_data,
                     articulated_ideal_position,
                     articulated_joint_positions,
                     articulated_measured_position,
                     linear_data,
                     linear_ideal_position,
                     linear_joint_positions,
                     linear_measured_position,
                     random_articulated_robot,
                     random_linear_robot,
                     sample_data,
)
from .robot_file import check_rigid, load_robot, read_robot_file, robot_from_table
from .rotations import (
                     pose_to_xyzrpy,
                     rotation_to_rpy,
                     rotvec_to_rotation,
                     rpy_to_rotation,
                     skew,
                     xyzrpy_to_pose,
)
from .serial import (
                     MDH_COLUMNS,
                     SerialRobot,
                     check_joints,
                     check_limits,
                     deg2rad,
                     error_names,
                     fk_tables,
                     fk_tables_positions,
                     flatten_errors,
                     joint_angles,
                     joint_frames,
                     kr6r900,
                     mdh_transform,
                     rad2deg,
                     skeleton_points,
                     unflatten_errors,
                     within_limits,
)
from .ur import standard_dh_fk, standard_to_mdh, ur10
from .urdf import from_urdf, to_urdf

__all__ = ['articulated_data', 'articulated_ideal_position', 'articulated_joint_positions', 'articulated_measured_position', 'ArticulatedPlanarRobot', 'check_joints', 'check_limits', 'check_rigid', 'deg2rad', 'error_names', 'fk_tables', 'fk_tables_positions', 'flatten_errors', 'from_urdf', 'joint_angles', 'joint_frames', 'joint_jacobian', 'kr6r900', 'linear_data', 'linear_ideal_position', 'linear_joint_positions', 'linear_measured_position', 'LinearPlanarRobot', 'load_robot', 'MDH_COLUMNS', 'mdh_transform', 'PlanarData', 'pose_jacobian', 'pose_to_xyzrpy', 'position_jacobian', 'rad2deg', 'random_articulated_robot', 'random_linear_robot', 'read_robot_file', 'robot_from_table', 'rotation_to_rpy', 'rotvec_to_rotation', 'rpy_to_rotation', 'sample_data', 'SerialRobot', 'skeleton_points', 'skew', 'standard_dh_fk', 'standard_to_mdh', 'to_urdf', 'unflatten_errors', 'ur10', 'within_limits', 'xyzrpy_to_pose']
