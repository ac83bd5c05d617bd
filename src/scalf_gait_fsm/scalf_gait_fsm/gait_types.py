"""Value types shared by the gait FSM, its node and the message converters (SCalf-III
paper §2.2.1, §2.3.3, §2.3.4). No rclpy.

The gaits and gait requests, the torso state the FSM reads (OdomState), the state it
outputs (GaitFsmOutput) and the quaternion <-> roll, pitch, yaw conversions.
Frames REP-103 (z up), leg order RF, LF, RH, LH = 0..3, G1 = {LF, RH} = {1, 2},
G2 = {RF, LH} = {0, 3} (docs/conventions.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Sequence

LEG_NAMES: tuple[str, ...] = ("rf", "lf", "rh", "lh")
G1: tuple[int, int] = (1, 2)  # {LF, RH}
G2: tuple[int, int] = (0, 3)  # {RF, LH}
_EPS = 1e-9


class Gait(IntEnum):
    """Active gait (values match scalf_msgs/GaitState)."""

    STAND = 0
    TROT = 1
    FLYING_TROT = 2


class RequestedGait(IntEnum):
    """Requested gait; AUTO lets the FSM choose (values match scalf_msgs/GaitState)."""

    STAND = 0
    TROT = 1
    FLYING_TROT = 2
    AUTO = 3


_GAIT_TEXT = {Gait.STAND: "stand", Gait.TROT: "trot", Gait.FLYING_TROT: "flying trot"}


def _parse_request(r: Any) -> RequestedGait:
    if isinstance(r, RequestedGait):
        return r
    if isinstance(r, str):
        key = r.strip().upper().replace(" ", "_").replace("-", "_")
        if key in RequestedGait.__members__:
            return RequestedGait[key]
        raise ValueError(f"unknown gait request {r!r}")
    if isinstance(r, (int,)) and not isinstance(r, bool):
        return RequestedGait(int(r))  # ValueError if out of range
    raise ValueError(f"unknown gait request {r!r}")


def quat_to_rpy(q_wxyz: Sequence[float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad], ZYX intrinsic (REP-103), from a (w, x, y, z) quaternion."""
    w, x, y, z = (float(v) for v in q_wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n <= 0.0 or not math.isfinite(n):
        raise ValueError(f"quat_to_rpy: invalid quaternion {q_wxyz!r}")
    w, x, y, z = w / n, x / n, y / n, z / n
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def rpy_to_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) quaternion of ZYX intrinsic roll, pitch, yaw [rad]."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


@dataclass
class OdomState:
    """Torso state estimate (from /odom) plus optional sensing the cores use.

    lin_vel / ang_vel are in base_link (nav_msgs/Odometry twist, REP-105);
    orientation is (w, x, y, z) of base_link in odom. terrain_inclination is the terrain
    inclination under the feet and ahead (the downward range sensor, §2.3.4 (b);
    `scalf_gait_fsm.terrain_ahead`) [rad, >= 0] (None: not measured);
    terrain_ahead_known is False when the range sensor gave no valid reading, so the
    inclination is the one under the feet only.
    feet_body is the (4, 3) foot positions in base_link from forward kinematics (None: not
    known); the planner uses it for the virtual slope and the lift-off positions.
    height_above_ground is the estimator's torso height over the ground under it [m] (None:
    not known); the fall monitor uses it.
    """

    position: Sequence[float] = (0.0, 0.0, 0.0)
    orientation: Sequence[float] = (1.0, 0.0, 0.0, 0.0)
    lin_vel: Sequence[float] = (0.0, 0.0, 0.0)
    ang_vel: Sequence[float] = (0.0, 0.0, 0.0)
    terrain_inclination: float | None = None
    feet_body: Any = None
    terrain_ahead_known: bool = True
    height_above_ground: float | None = None

    def rpy(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) [rad]."""
        return quat_to_rpy(self.orientation)

    def is_finite(self) -> bool:
        """All required numbers are finite (the optional ones may be None)."""
        vals = [*self.position, *self.orientation, *self.lin_vel, *self.ang_vel]
        if self.terrain_inclination is not None:
            vals.append(self.terrain_inclination)
        return all(math.isfinite(float(v)) for v in vals)


@dataclass(frozen=True)
class GaitFsmOutput:
    """Output of GaitFsm.step. Per-leg tuples are in the order RF, LF, RH, LH.

    The fields up to cmd_vel are those of scalf_msgs/GaitState, in its order (t is the
    header stamp); the ones after it have defaults, so a GaitFsmOutput can be rebuilt from the
    message alone (the planner then estimates the phase rates itself)."""

    t: float                                   # time of this state [s]
    gait: Gait                                 # active gait
    requested: RequestedGait                   # last valid request (may be AUTO)
    step_frequency: float                      # f of the active gait [Hz]
    t_stand: float                             # eq. 1 [s]
    t_swing: float                             # eq. 1 [s]
    t_sky: float                               # eq. 1 [s]
    v_takeoff: float                           # eq. 1, v_to >= 0 [m/s]
    v_touchdown: float                         # eq. 1, v_td <= 0 [m/s]
    cycle_phase: float                         # [0, 1), G1 nominal touch-down at 0
    stance: tuple[bool, bool, bool, bool]      # leg in stance
    leg_phase: tuple[float, float, float, float]   # in the current stance / swing [0, 1]
    gain_ramp: tuple[float, float, float, float]   # 0 swing gains .. 1 stance gains
    transition_in_progress: bool
    transition_reason: str                     # last transition, or refusal; last transition
    cmd_vel: tuple[float, float, float]        # (vx, vy, wz) after limiting [m/s, rad/s]
    clock_rate: float | None = None            # d(cycle phase)/dt incl. accelerator [1/s]
    leg_phase_rate: tuple[float, float, float, float] | None = None  # [1/s], 0 if held
    transition_target: Gait | None = None      # gait being switched to (= gait if none)
    events: tuple[str, ...] = ()               # leg and gait events of this step
    warnings: tuple[str, ...] = ()             # new warnings of this step (once per kind)
    fallen: bool = False                       # a fall is latched (the gait is STAND)
    fall_reason: str = ""                      # what detected it ("" when not fallen)

    @property
    def flight(self) -> bool:
        """No leg in stance (the flying-trot vacant phase)."""
        return not any(self.stance)


__all__ = [
    "G1", "G2", "LEG_NAMES", "Gait", "GaitFsmOutput", "OdomState", "RequestedGait", "quat_to_rpy",
    "rpy_to_quat",
]
