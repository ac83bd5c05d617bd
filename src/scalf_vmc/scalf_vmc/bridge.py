"""Conversions shared by the VMC node and the in-process harness (no rclpy).

Both paths must turn the estimator's numbers into the VMC's inputs with the same arithmetic,
so that a run over ROS and the same run in one process give the same trajectory.
"""

from __future__ import annotations

import numpy as np

from scalf_description.params import RobotParams
from scalf_vmc.interfaces import TorsoState
from scalf_vmc.leg_control import clamp_torques


def quat_to_matrix(q_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix (body -> world) of a (w, x, y, z) quaternion."""
    w, x, y, z = (float(v) for v in q_wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def torso_state_from_estimate(position: np.ndarray, quat_wxyz: np.ndarray,
                              vel_body: np.ndarray, ang_vel_body: np.ndarray,
                              height_above_ground: float) -> TorsoState:
    """VMC input from what /odom (twist in base_link) and /torso_state carry."""
    q = np.asarray(quat_wxyz, dtype=float)
    r = quat_to_matrix(q)
    return TorsoState(position=np.asarray(position, dtype=float), quat_wxyz=q,
                      lin_vel_world=r @ np.asarray(vel_body, dtype=float),
                      ang_vel_body=np.asarray(ang_vel_body, dtype=float),
                      height=float(height_above_ground))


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
    """

    def __init__(self, robot: RobotParams, kp: float = 3000.0, kd: float = 80.0) -> None:
        self.home = np.array(robot.home_q, dtype=float)
        self.limits = np.array(robot.torque_limits, dtype=float)
        self.kp, self.kd = kp, kd
        self._tau = np.zeros(12)
        self._clamped = np.zeros(12, dtype=bool)

    def hold(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """PD torques toward the home pose, clamped to the torque limits."""
        np.multiply(self.kp, self.home - q, out=self._tau)
        self._tau -= self.kd * np.asarray(qd)
        clamp_torques(self._tau, self.limits, self._clamped)
        return self._tau.copy()
