"""What SimCore's readers return, and the legacy IMU noise of the ideal profile (no rclpy).

Quaternions are (w, x, y, z); frames as in docs/conventions.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterator, Mapping

import mujoco
import numpy as np


@dataclass(frozen=True)
class ImuNoise:
    """IMU noise model: white noise per sample plus a constant bias (fixed part + a random
    part drawn at reset from the seeded generator)."""

    gyro_std: float = 0.0                                  # [rad/s]
    accel_std: float = 0.0                                 # [m/s^2]
    quat_std: float = 0.0                                  # orientation noise [rad]
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)   # [rad/s]
    accel_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m/s^2]
    gyro_bias_std: float = 0.0                             # random bias, drawn at reset
    accel_bias_std: float = 0.0

    def __post_init__(self) -> None:
        for k in ("gyro_std", "accel_std", "quat_std", "gyro_bias_std", "accel_bias_std"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"ImuNoise.{k} must be finite and >= 0, got {v}")
        for k in ("gyro_bias", "accel_bias"):
            v = np.asarray(getattr(self, k), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"ImuNoise.{k} must be 3 finite numbers, got {v}")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> "ImuNoise":
        """From a parameter mapping (unknown keys -> ValueError); a scalar bias applies to
        each axis."""
        if not d:
            return cls()
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"ImuNoise: unknown keys {unknown}; known: {sorted(known)}")
        kw = {k: (tuple(float(x) for x in np.broadcast_to(np.asarray(v, float), (3,)))
                  if k.endswith("_bias") else float(v))
              for k, v in d.items()}
        return cls(**kw)


class _Unpackable:
    """Readings unpack like tuples in field order: q, qd, effort = sim.joint_state()."""

    def __iter__(self) -> Iterator[Any]:
        return iter(tuple(getattr(self, f) for f in self.__dataclass_fields__))


@dataclass(frozen=True)
class JointState(_Unpackable):
    """Joint measurements, (12,) each, JOINT_NAMES order."""

    q: np.ndarray        # [rad]
    qd: np.ndarray       # [rad/s]
    effort: np.ndarray   # applied actuator torque after clamping [N m]


@dataclass(frozen=True)
class ImuReading(_Unpackable):
    """IMU at the torso centre, body frame."""

    quat: np.ndarray     # (4,) w, x, y, z, body -> world
    gyro: np.ndarray     # (3,) angular velocity, body frame [rad/s]
    accel: np.ndarray    # (3,) specific force, body frame (+g up at rest) [m/s^2]


@dataclass(frozen=True)
class ContactReading(_Unpackable):
    """Per foot (LEG_NAMES order): contact flag and ground reaction force ON the foot."""

    contact: np.ndarray  # (4,) bool
    force: np.ndarray    # (4, 3) world frame [N]


@dataclass(frozen=True)
class GroundTruth(_Unpackable):
    """Torso state from the simulator (evaluation only, never for controllers)."""

    position: np.ndarray       # (3,) world [m]
    quat: np.ndarray           # (4,) w, x, y, z
    lin_vel_world: np.ndarray  # (3,) [m/s]
    ang_vel_body: np.ndarray   # (3,) [rad/s]

    @property
    def lin_vel_body(self) -> np.ndarray:
        """(3,) linear velocity in the body frame (nav_msgs/Odometry twist) [m/s]."""
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, self.quat)
        return mat.reshape(3, 3).T @ self.lin_vel_world
