"""Torso / leg trajectory planner node: a thin adapter around `PlannerCore` (eq. 2-6).

For every tick k with /gait_state, /torso_state and /joint_states of that tick it publishes
/leg_targets stamped t_k (swing foot targets in the leg frames, torso targets). The VMC uses
them at tick k+1.
"""

from __future__ import annotations

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from scalf_description.liveliness import watch
from scalf_description.kinematics import LegKinematics
from scalf_description.params import joint_order
from scalf_description.ros_params import (
    LOCKSTEP_QOS, ConfigError, declare_all, declare_dataclass, load_robot, robot_params_param,
    run_node, share_file, spin_events, stamp_to_ns)
from scalf_gait_fsm.gait_state_msg import gait_state_from_msg
from scalf_gait_fsm.odom_state_msg import odom_state_from_msg
from scalf_msgs.msg import GaitState, LegTargets, TorsoState
from scalf_planner.leg_targets_msg import fill_leg_targets_msg
from scalf_planner.planner_core import PlannerConfig, PlannerCore


class PlannerNode(Node):
    """ROS adapter of PlannerCore."""

    def __init__(self) -> None:
        super().__init__("planner")
        self.p = declare_all(self, [robot_params_param()])
        robot = load_robot(self.p["robot_params_file"])
        cfg = declare_dataclass(self, PlannerConfig,
                                share_file("scalf_planner", "config/planner.yaml"))
        try:
            self.core = PlannerCore(robot, cfg)
        except ValueError as exc:
            raise ConfigError(f"planner configuration: {exc}") from None
        self.kin = LegKinematics(robot)
        self.idx: np.ndarray | None = None
        self.names: list[str] = []
        self.gait: dict[int, GaitState] = {}
        self.odom: dict[int, TorsoState] = {}
        self.js: dict[int, JointState] = {}
        self.last_ns = -1
        self.msg = LegTargets()
        self.msg.header.frame_id = "base_link"
        self.pub = self.create_publisher(LegTargets, "/leg_targets", LOCKSTEP_QOS)
        self.create_subscription(GaitState, "/gait_state", lambda m: self._on(self.gait, m),
                                 LOCKSTEP_QOS)
        self.create_subscription(TorsoState, "/torso_state", lambda m: self._on(self.odom, m),
                                 LOCKSTEP_QOS)
        self.create_subscription(JointState, "/joint_states", lambda m: self._on(self.js, m),
                                 LOCKSTEP_QOS,
                                 event_callbacks=watch(self, "/joint_states", "the sim"))

    def _on(self, buf: dict, msg) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        if ns <= self.last_ns:
            return
        buf[ns] = msg
        if ns in self.gait and ns in self.odom and ns in self.js:
            self._step(ns)

    def _feet_body(self, js: JointState) -> np.ndarray | None:
        names = list(js.name)
        if names != self.names:
            try:
                self.idx = joint_order(names)
            except ValueError:
                return None
            self.names = names
        return self.kin.foot_in_body_all(np.asarray(js.position, dtype=float)[self.idx])

    def _step(self, ns: int) -> None:
        gait, odom, js = self.gait.pop(ns), self.odom.pop(ns), self.js.pop(ns)
        for buf in (self.gait, self.odom, self.js):
            for k in [k for k in buf if k < ns]:
                del buf[k]
        self.last_ns = ns
        lt = self.core.step(gait_state_from_msg(gait, ns * 1e-9),
                            odom_state_from_msg(odom, None, self._feet_body(js)))
        self.msg.header.stamp = gait.header.stamp
        self.pub.publish(fill_leg_targets_msg(self.msg, lt))


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_planner planner`."""
    run_node(PlannerNode, spin_events, args)


if __name__ == "__main__":
    main()
