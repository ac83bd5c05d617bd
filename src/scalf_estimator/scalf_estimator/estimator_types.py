"""The estimate the torso state estimator returns (``EstimatorOutput``), its fault bits
(scalf_msgs/TorsoState.faults) and the leg count the estimator's parts share.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NUM_LEGS = 4

# Bits of scalf_msgs/TorsoState.faults.
FAULT_NONE = 0
FAULT_IMU_DROPOUT = 1
FAULT_CONTACT = 2
FAULT_SLIP = 4


@dataclass
class EstimatorOutput:
    """One estimate. World = ``odom``, body = ``base_link``; SI units."""

    t: float
    ready: bool
    position: np.ndarray  # torso position, world [m]
    velocity_world: np.ndarray  # torso linear velocity, world [m/s]
    velocity_body: np.ndarray  # torso linear velocity, body [m/s]
    quat_wxyz: np.ndarray  # orientation body -> world (w, x, y, z)
    angular_velocity_body: np.ndarray  # [rad/s]
    height_above_ground: float  # torso z minus the ground plane height under it [m]
    ground_height: float  # ground plane height under the torso, world z [m]
    terrain_pitch: float  # virtual slope pitch, yaw frame, filtered; uphill < 0 [rad]
    terrain_roll: float  # virtual slope roll, yaw frame, filtered [rad]
    stance: np.ndarray  # (4,) bool: feet used as stance measurements
    trust: np.ndarray  # (4,) effective contact trust used [0..1]
    slipping: np.ndarray  # (4,) bool: stance foot flagged slipping, de-weighted
    contact_fault: np.ndarray  # (4,) bool: contact claimed but foot far above the ground
    foot_position_world: np.ndarray  # (4, 3) [m]
    foot_velocity_world: np.ndarray  # (4, 3) kinematic foot velocity estimate [m/s]
    position_covariance: np.ndarray  # (3, 3) [m^2]
    velocity_covariance: np.ndarray  # (3, 3) world [m^2/s^2]
    imu_dropout: bool  # this IMU sample was rejected (holding the last good one)
    imu_fault: bool  # IMU rejected for longer than imu_max_hold_time
    joint_fault: bool  # joint sample not finite: leg measurements skipped
    faults: int = field(default=FAULT_NONE)  # bitmask of scalf_msgs/TorsoState FAULT_*
    imu_leg_mismatch: bool = False  # legs and IMU disagree beyond a foot's compression
