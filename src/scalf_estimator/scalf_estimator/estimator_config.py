"""Parameters of the torso state estimator (``EstimatorConfig``) and their loader.

Shared by the estimator's parts and read by the node (declared as ROS parameters) and the
in-process harness; units and meaning of every field: config/estimator.yaml. The node's own
parameters in the same file (the contact debounce and trust bounds it applies before the
core) are ``EstimatorNodeParams``, for the harness.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

from scalf_description.config_loader import (
    config_from_mapping, params_section, read_params_file, required_config)


@dataclass
class EstimatorConfig:
    """Noise parameters and thresholds (see config/estimator.yaml for units and meaning)."""

    accel_noise: float = 0.02
    position_process_noise: float = 0.002
    foot_stance_process_noise: float = 0.01
    foot_stance_process_noise_z: float = 0.03
    foot_swing_process_noise: float = 10.0
    foot_position_meas_noise: float = 0.01
    foot_velocity_meas_noise: float = 0.1
    foot_velocity_meas_noise_z: float = 1.0
    foot_height_meas_noise: float = 0.2
    foot_liftoff_height_meas_noise: float = 0.002
    low_trust_inflation: float = 100.0
    stance_trust_min: float = 0.1
    touchdown_ramp_time: float = 0.02
    foothold_trust_min: float = 0.5
    foot_rolling: bool = True
    slip_detection: bool = True
    slip_velocity_noise: float = 0.05
    slip_chi2_gate: float = 16.27
    slip_clear_time: float = 0.02
    slip_reference_time_constant: float = 0.1
    height_gate: float = 0.1
    contact_fault_distance: float = 0.1
    imu_max_hold_time: float = 0.05
    imu_fault_accel_noise: float = 5.0
    imu_leg_mismatch_distance: float = 0.025
    imu_leg_mismatch_time_constant: float = 0.1
    imu_quat_norm_tol: float = 0.1
    imu_accel_max: float = 300.0
    imu_gyro_max: float = 40.0
    gyro_bias: Sequence[float] = (0.0, 0.0, 0.0)
    accel_bias: Sequence[float] = (0.0, 0.0, 0.0)
    imu_position_body: Sequence[float] = (0.0, 0.0, 0.0)
    attitude_time_constant: float = 0.2
    attitude_reset_angle: float = 0.2
    attitude_reset_time: float = 0.2
    min_stance_feet_ready: int = 2
    ground_height_init: float = 0.0
    initial_velocity_std: float = 0.5
    startup_velocity_time_constant: float = 0.5
    initial_position_std: float = 0.001
    ground_blend_time: float = 0.02
    terrain_time_constant: float = 0.1
    terrain_prior_weight: float = 0.001
    terrain_roll_prior_ratio: float = 10.0
    dt_max: float = 0.2

    def __post_init__(self) -> None:
        """Store the 3-vectors as tuples of floats (a params file gives lists)."""
        for name in ("gyro_bias", "accel_bias", "imu_position_body"):
            vec = tuple(float(x) for x in getattr(self, name))
            if len(vec) != 3:
                raise ValueError(f"{name} must have 3 entries, got {vec}")
            setattr(self, name, vec)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "EstimatorConfig":
        """Build from a mapping (e.g. ``ros__parameters``); unknown keys raise ValueError
        (the node's own parameters, ``EstimatorNodeParams``, are skipped)."""
        return config_from_mapping(cls, values, to_float=False, ignore=_NODE_PARAM_NAMES)


@dataclass(frozen=True)
class EstimatorNodeParams:
    """The estimator node's own parameters in config/estimator.yaml, not EstimatorConfig:
    the node debounces the contact flags and weighs them by the normal load before the core
    (``scalf_estimator.contacts``)."""

    contact_debounce_ticks: int   # a contact counts after this many consecutive ticks [-]
    trust_force_low: float        # no contact trust below this normal load [N]
    trust_force_high: float       # full contact trust above this normal load [N]


_NODE_PARAM_NAMES = frozenset(f.name for f in fields(EstimatorNodeParams))


def default_config_path() -> Path:
    """Path of the package's ``config/estimator.yaml`` (installed share or source tree)."""
    from scalf_description.params import package_config

    return package_config("scalf_estimator", "estimator.yaml", __file__)


def load_estimator_config(path: str | Path | None = None) -> EstimatorConfig:
    """Read an estimator ROS 2 params file (``<node>: ros__parameters:``) into a config."""
    p, doc = read_params_file(path, default_config_path)
    return EstimatorConfig.from_dict(params_section(doc, None, where=str(p), required=True))


def load_estimator_node_params(path: str | Path | None = None) -> EstimatorNodeParams:
    """The node's own parameters of an estimator params file (default: the package's)."""
    p, doc = read_params_file(path, default_config_path)
    return required_config(EstimatorNodeParams,
                           params_section(doc, None, where=str(p), required=True), label=str(p))
