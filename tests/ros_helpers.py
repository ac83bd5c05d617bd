"""Test-side ROS helpers: a joint-PD commander that closes the sim's lockstep loop."""

from __future__ import annotations

import threading
from typing import Callable

import numpy as np

from scalf_description.params import JOINT_NAMES, load_robot_params

KP = 4000.0  # [N m/rad] PD stand of the tests (not a controller of the product)
KD = 100.0   # [N m s/rad]


class PdCommander:
    """Answers every /joint_states with a PD-to-home /joint_commands of the same stamp."""

    def __init__(self, probe, kp: float = KP, kd: float = KD,
                 extra: Callable[[int], None] | None = None, enabled: bool = True) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.params = load_robot_params()
        self.kp, self.kd = kp, kd
        self.enabled = enabled  # False: start answering later (set `enabled`)
        self.count = 0
        self.lock = threading.Lock()
        self.extra = extra
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._JointState = JointState
        from scalf_description.ros_params import LOCKSTEP_QOS  # the sim's reader

        self.pub = probe.node.create_publisher(JointState, "/joint_commands", LOCKSTEP_QOS)
        probe.node.create_subscription(JointState, "/joint_states", self._on_js, qos)
        self.last_stamp_ns = -1

    def _on_js(self, msg) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if not self.enabled or stamp == self.last_stamp_ns:
            return
        self.last_stamp_ns = stamp
        q = np.asarray(msg.position)
        qd = np.asarray(msg.velocity)
        tau = self.kp * (self.params.home_q - q) - self.kd * qd
        cmd = self._JointState()
        cmd.header.stamp = msg.header.stamp
        cmd.name = list(JOINT_NAMES)
        cmd.effort = tau.tolist()
        self.pub.publish(cmd)
        with self.lock:
            self.count += 1
        if self.extra is not None:
            self.extra(stamp)
