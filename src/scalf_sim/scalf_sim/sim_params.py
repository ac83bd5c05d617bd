"""The sim node's parameters that the in-process harness passes to SimCore (no rclpy).

They are the entries of config/sim.yaml the sim node is started with (`--params-file`), so a
harness built from `load_sim_node_params()` has the node's defaults: rates, spawn and the
ideal profile's IMU noise.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from scalf_sim import profile

# sim parameter -> key of SimCore's imu_noise (`readings.ImuNoise`), as sim_node.py passes them
IMU_NOISE_PARAMS: dict[str, str] = {
    "imu_gyro_noise": "gyro_std", "imu_accel_noise": "accel_std",
    "imu_gyro_bias": "gyro_bias", "imu_accel_bias": "accel_bias",
    "imu_orientation_noise": "quat_std"}


@dataclass(frozen=True)
class SimNodeParams:
    """The sim node's rates, spawn and IMU noise in config/sim.yaml."""

    control_rate: float           # [Hz]
    physics_rate: float           # [Hz]
    spawn: str                    # stand | crouch
    spawn_drop: float             # spawn height above the stand pose [m]
    imu_gyro_noise: float         # [rad/s] std
    imu_accel_noise: float        # [m/s^2] std
    imu_gyro_bias: float          # [rad/s], each axis
    imu_accel_bias: float         # [m/s^2], each axis
    imu_orientation_noise: float  # [rad] std

    def imu_noise(self) -> dict[str, float]:
        """SimCore's imu_noise mapping of these values."""
        return {key: getattr(self, name) for name, key in IMU_NOISE_PARAMS.items()}


def load_sim_node_params(path: str | Path | None = None) -> SimNodeParams:
    """SimNodeParams of a sim params file (default: the package's config/sim.yaml); every
    field is required."""
    from scalf_description.config_loader import params_section, read_params_file, required_config

    p, doc = read_params_file(path, profile.default_config_path, "sim parameter file")
    return required_config(SimNodeParams, params_section(doc, None, where=str(p), required=True),
                           label=str(p))


__all__ = ["IMU_NOISE_PARAMS", "SimNodeParams", "load_sim_node_params"]
