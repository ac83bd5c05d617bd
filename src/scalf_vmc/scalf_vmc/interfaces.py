"""Input dataclasses of the VMC core and attitude helpers (pure Python, no rclpy).

Frames (docs/conventions.md, REP-103): world `odom` (z up), body `base_link` at the torso
centre B, leg frames {O_i} parallel to the body frame. The controller works in the
yaw-aligned frame H: origin at B, z along world z (gravity is -z), x the heading of the
body projected on the ground plane. R_rp = Ry(pitch) Rx(roll) maps body -> H vectors;
Euler angles are ZYX (yaw, pitch, roll) as in REP-103: R_body->world = Rz Ry Rx.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class TorsoEstimate:
    """The VMC's view of the torso estimate (/torso_state, never ground truth)."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))  # B in world [m]
    quat_wxyz: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    lin_vel_world: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [m/s], world
    ang_vel_body: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [rad/s], body
    # Height of B above the ground [m]; None: position[2] (flat ground at z = 0).
    height: float | None = None
    # Rate of `height` [m/s]; None: lin_vel_world[2].
    height_rate: float | None = None
    # Ground slope under the robot, pitch about the yaw-aligned frame's y axis (REP-103:
    # ground falling away ahead > 0, like a nose-down attitude); /torso_state.terrain_pitch.
    # [rad]
    terrain_pitch: float = 0.0


@dataclass
class TorsoTargets:
    """Torso targets of eq. 10. Velocities in H (x heading, y left), angles ZYX [rad]."""

    height: float | None = None  # h_d [m]; None: the robot's stand height H_s
    height_rate: float = 0.0  # hdot_d [m/s]
    vx: float = 0.0  # xdot_d [m/s], H frame
    vy: float = 0.0  # ydot_d [m/s], H frame
    roll: float = 0.0  # alpha_d [rad]
    pitch: float = 0.0  # beta_d [rad]
    yaw_rate: float = 0.0  # omega_d [rad/s], about world z
    roll_rate: float = 0.0  # alphadot_d [rad/s]
    pitch_rate: float = 0.0  # betadot_d [rad/s]
    # Scale of the horizontal velocity terms of eq. 10 (k_x, k_fx, k_y, k_fy). Stance feet
    # can push only during t_stand, so a gait with flight needs 1 / (2 f t_stand) > 1 to
    # give the same impulse per cycle as trot (scalf_vmc.bridge.velocity_force_scale). [-]
    velocity_force_scale: float = 1.0


@dataclass
class VmcFootTargets:
    """The VMC's input of the planner's foot targets: (4, 3) per leg in the leg frames
    {O_i}, order RF LF RH LH [m, m/s].

    Used by the swing spring-damper (eq. 12) and, while the gains ramp, by stance legs."""

    position: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros((4, 3)))


@dataclass
class Attitude:
    """Roll, pitch, yaw (ZYX) and the body -> H rotation R_rp (3, 3)."""

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    r_rp: np.ndarray = field(default_factory=lambda: np.eye(3))

    def update(self, quat_wxyz: np.ndarray) -> Attitude:
        """Set from a (w, x, y, z) quaternion (normalised here), in place; returns self."""
        w, x, y, z = (float(v) for v in quat_wxyz)
        n = math.sqrt(w * w + x * x + y * y + z * z)
        if not n > 0.0 or not math.isfinite(n):
            raise ValueError(f"invalid quaternion {quat_wxyz!r}")
        w, x, y, z = w / n, x / n, y / n, z / n
        # Rotation matrix body -> world.
        r00 = 1.0 - 2.0 * (y * y + z * z)
        r10 = 2.0 * (x * y + w * z)
        r20 = 2.0 * (x * z - w * y)
        r21 = 2.0 * (y * z + w * x)
        r22 = 1.0 - 2.0 * (x * x + y * y)
        self.yaw = math.atan2(r10, r00)
        self.pitch = math.asin(max(-1.0, min(1.0, -r20)))
        self.roll = math.atan2(r21, r22)
        rp_matrix(self.roll, self.pitch, self.r_rp)
        return self


def rp_matrix(roll: float, pitch: float, out: np.ndarray | None = None) -> np.ndarray:
    """R_rp = Ry(pitch) Rx(roll): body -> yaw-aligned frame H."""
    if out is None:
        out = np.empty((3, 3))
    sa, ca = math.sin(roll), math.cos(roll)
    sb, cb = math.sin(pitch), math.cos(pitch)
    out[0, 0], out[0, 1], out[0, 2] = cb, sb * sa, sb * ca
    out[1, 0], out[1, 1], out[1, 2] = 0.0, ca, -sa
    out[2, 0], out[2, 1], out[2, 2] = -sb, cb * sa, cb * ca
    return out


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(w, x, y, z) quaternion of R = Rz(yaw) Ry(pitch) Rx(roll) (tests, tools)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])
