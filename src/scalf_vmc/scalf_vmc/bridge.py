"""Conversions shared by the VMC node and the in-process harness (no rclpy).

Both paths must turn the estimator's numbers into the VMC's inputs with the same arithmetic,
so that a run over ROS and the same run in one process give the same trajectory.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from scalf_description.kinematics import LegKinematics
from scalf_description.params import RobotParams
from scalf_vmc.interfaces import TorsoEstimate
from scalf_vmc.leg_control import clamp_torques


def quat_to_matrix(q_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix (body -> world) of a (w, x, y, z) quaternion."""
    w, x, y, z = (float(v) for v in q_wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def torso_estimate_from_fields(position: np.ndarray, quat_wxyz: np.ndarray,
                               vel_body: np.ndarray, ang_vel_body: np.ndarray,
                               height_above_ground: float,
                               terrain_pitch: float = 0.0) -> TorsoEstimate:
    """VMC input from what /odom (twist in base_link) and /torso_state carry."""
    q = np.asarray(quat_wxyz, dtype=float)
    r = quat_to_matrix(q)
    tp = float(terrain_pitch)
    return TorsoEstimate(position=np.asarray(position, dtype=float), quat_wxyz=q,
                         lin_vel_world=r @ np.asarray(vel_body, dtype=float),
                         ang_vel_body=np.asarray(ang_vel_body, dtype=float),
                         height=float(height_above_ground),
                         terrain_pitch=tp if math.isfinite(tp) else 0.0)


def torso_estimate_from_msg(ts: Any) -> TorsoEstimate:
    """VMC input from a scalf_msgs/TorsoState (the node's and the in-process harness's)."""
    o, v = ts.orientation, ts.velocity_body
    return torso_estimate_from_fields(
        np.array(ts.position, dtype=float), np.array([o[3], o[0], o[1], o[2]], dtype=float),
        np.array([v.x, v.y, v.z]), np.array(ts.angular_velocity, dtype=float),
        ts.height_above_ground, ts.terrain_pitch)


def velocity_force_scale(step_frequency: float, t_stand: float) -> float:
    """1 / (2 f t_stand): the stance-time share of trot over that of the current gait.

    Trot (t_stand = 1 / (2 f)) gives 1; a flight phase shortens t_stand and raises it.
    """
    if step_frequency > 0.0 and t_stand > 0.0:
        return 1.0 / (2.0 * step_frequency * t_stand)
    return 1.0


class StandSupervisor:
    """Joint-space PD hold of the home pose, used until the estimator is ready.

    The VMC needs a torso estimate; before the first ground contact there is none, so the
    legs are held at the stand pose (a 2 cm spawn drop lands on them).

    `start_ramp` turns it into a stand-up: the PD set-point moves from the current joint
    angles to the home pose along a cosine over `duration`: a step to the home pose from
    the folded legs of a collapsed robot throws the torso up (docs/architecture.md §3).
    `crouch` is the fall behaviour: a soft PD toward the crouch pose, mostly damping.
    """

    def __init__(self, robot: RobotParams, kp: float = 3000.0, kd: float = 80.0,
                 crouch_kp: float = 300.0, crouch_kd: float = 150.0) -> None:
        self.home = np.array(robot.home_q, dtype=float)
        self.crouch_pose = LegKinematics(robot).crouch_q()
        self.crouch_kp, self.crouch_kd = crouch_kp, crouch_kd
        self.limits = np.array(robot.torque_limits, dtype=float)
        self.kp, self.kd = kp, kd
        self._tau = np.zeros(12)
        self._clamped = np.zeros(12, dtype=bool)
        self._start = self.home.copy()
        self._duration = 0.0
        self._elapsed = 0.0

    @property
    def ramping(self) -> bool:
        """True while a stand-up ramp runs."""
        return self._elapsed < self._duration

    def start_ramp(self, q: np.ndarray, duration: float) -> None:
        """Stand up from the joint angles `q` over `duration` [s] of `hold` dt."""
        self._start = np.array(q, dtype=float)
        self._duration, self._elapsed = float(duration), 0.0

    def stop_ramp(self) -> None:
        """End a running ramp (the set-point is the home pose again)."""
        self._duration = self._elapsed = 0.0

    def crouch(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Fall behaviour: soft PD toward the crouch pose plus damping, clamped; ends a
        running stand-up ramp."""
        self.stop_ramp()
        tau = self.crouch_kp * (self.crouch_pose - np.asarray(q)) - \
            self.crouch_kd * np.asarray(qd)
        clamp_torques(tau, self.limits, self._clamped)
        return tau

    def hold(self, q: np.ndarray, qd: np.ndarray, dt: float = 0.0) -> np.ndarray:
        """PD torques toward the home pose (or the ramp's set-point), clamped to the torque
        limits; `dt` [s] advances a running ramp."""
        target = self.home
        if self.ramping:
            self._elapsed = min(self._elapsed + dt, self._duration)
            s = 0.5 - 0.5 * np.cos(np.pi * self._elapsed / self._duration)
            target = self._start + s * (self.home - self._start)
        np.multiply(self.kp, target - q, out=self._tau)
        self._tau -= self.kd * np.asarray(qd)
        clamp_torques(self._tau, self.limits, self._clamped)
        return self._tau.copy()


class FallResponse:
    """The VMC's answer to the gait FSM's fall latch, tick by tick (node and harness): while
    fallen the supervisor's crouch; when the latch clears, a stand-up ramp over
    `standup_time` from the current pose."""

    def __init__(self, supervisor: StandSupervisor, standup_time: float) -> None:
        self.supervisor = supervisor
        self.standup_time = float(standup_time)
        self.active = False

    def update(self, fallen: bool, q: np.ndarray) -> str:
        """Feed this tick's fallen flag; 'fell' or 'reset' on a change, else ''."""
        if fallen == self.active:
            return ""
        self.active = fallen
        if fallen:
            return "fell"
        self.supervisor.start_ramp(q, self.standup_time)
        return "reset"
