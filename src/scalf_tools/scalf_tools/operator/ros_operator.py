"""The scenario runner's rclpy node: /clock and /record/progress in; the scenario's events
(/gait_request, /cmd_vel, /disturbance, /sim/release_pendulum) out."""

from __future__ import annotations

import os
from typing import Any

from scalf_tools.dds_env import localhost_dds_env
from scalf_tools.scenario.model import GAITS


class Operator:
    """The runner's rclpy node: /clock and /record/progress in; events out."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from geometry_msgs.msg import Twist, WrenchStamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_srvs.srv import Trigger

        from scalf_msgs.msg import GaitRequest

        self.rclpy = rclpy
        os.environ.update(localhost_dds_env(os.environ))  # as the graph's nodes (run_graph)
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node("scenario_runner", context=self.ctx)
        try:  # /clock comes every tick: per-event Python overhead matters (2 cores)
            from rclpy.experimental import EventsExecutor
            self.executor = EventsExecutor(context=self.ctx)
        except ImportError:  # pragma: no cover - older rclpy
            from rclpy.executors import SingleThreadedExecutor
            self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        from rclpy.task import Future
        self.never = Future()
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.Twist, self.WrenchStamped, self.GaitRequest = Twist, WrenchStamped, GaitRequest
        self.Trigger = Trigger
        self.pub_gait = self.node.create_publisher(GaitRequest, "/gait_request", qos)
        self.pub_cmd = self.node.create_publisher(Twist, "/cmd_vel", qos)
        self.pub_push = self.node.create_publisher(WrenchStamped, "/disturbance", qos)
        self.release = self.node.create_client(Trigger, "/sim/release_pendulum")
        self.sim_ns = -1
        self.rec_ns = -1
        self.node.create_subscription(Clock, "/clock", self._on_clock, qos)
        self.node.create_subscription(Clock, "/record/progress", self._on_progress, qos)
        self.pending: list[Any] = []

    def _on_clock(self, msg: Any) -> None:
        self.sim_ns = max(self.sim_ns, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def _on_progress(self, msg: Any) -> None:
        self.rec_ns = max(self.rec_ns, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def spin(self, timeout: float) -> None:
        """Process callbacks for `timeout` s (natively: no Python per spin of an event)."""
        self.executor.spin_until_future_complete(self.never, timeout_sec=timeout)

    @property
    def sim_time(self) -> float:
        """Newest /clock [s] (-1 before the first)."""
        return self.sim_ns * 1e-9 if self.sim_ns >= 0 else -1.0

    def _stamp(self, header: Any, t: float) -> None:
        ns = int(round(t * 1e9))
        header.stamp.sec, header.stamp.nanosec = divmod(ns, 1_000_000_000)

    def gait(self, name: str, t: float) -> None:
        """Publish a /gait_request."""
        m = self.GaitRequest()
        m.gait = GAITS[name]
        self._stamp(m.header, t)
        self.pub_gait.publish(m)

    def cmd(self, v: tuple[float, float, float]) -> None:
        """Publish a /cmd_vel."""
        m = self.Twist()
        m.linear.x, m.linear.y, m.angular.z = (float(x) for x in v)
        self.pub_cmd.publish(m)

    def push(self, t: float, push: Any) -> None:
        """Publish a /disturbance stamped t (the sim applies it from that tick)."""
        m = self.WrenchStamped()
        self._stamp(m.header, t)
        m.header.frame_id = "odom"
        f, q = m.wrench.force, m.wrench.torque
        f.x, f.y, f.z = push.force
        q.x, q.y, q.z = push.torque
        self.pub_push.publish(m)

    def release_pendulum(self) -> Any:
        """Call /sim/release_pendulum (asynchronously); returns the future."""
        fut = self.release.call_async(self.Trigger.Request())
        self.pending.append(fut)
        return fut

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        try:
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown(context=self.ctx)
