"""The scenario runner's rclpy node: /clock, /record/progress and (for `when` events) /odom
in; the scenario's events (/gait_request, /cmd_vel, /disturbance, /sim/release_pendulum)
out. `PoseWatch` is its /odom callback: the estimated pose to `scenario.triggers`, which
decides when a `when` event fires (no rclpy import, tested on constructed messages)."""

from __future__ import annotations

import os
from typing import Any, Callable

from scalf_tools.dds_env import localhost_dds_env
from scalf_tools.scenario.model import GAITS, Event, Scenario
from scalf_tools.scenario.triggers import PoseTriggers, yaw_of_quat


def odom_sample(msg: Any) -> tuple[float, float, float, float]:
    """(stamp [s], x, y, yaw) of a nav_msgs/Odometry (odom -> base_link)."""
    st, p, q = msg.header.stamp, msg.pose.pose.position, msg.pose.pose.orientation
    return (st.sec + st.nanosec * 1e-9, float(p.x), float(p.y),
            yaw_of_quat(q.w, q.x, q.y, q.z))


class PoseWatch:
    """The runner's /odom callback: fires the scenario's `when` events on the estimate."""

    def __init__(self, sc: Scenario, apply: Callable[[Event, float], None],
                 clock: Callable[[], float]) -> None:
        """apply(event, stamp) publishes an event's action; clock() is the newest /clock."""
        self.sc = sc
        self.triggers = PoseTriggers(sc.conditions())
        self.apply = apply
        self.clock = clock
        self.fired: list[dict[str, Any]] = []   # the report's entries, in firing order

    def on_odom(self, msg: Any) -> None:
        """Feed one /odom sample; apply each event whose condition it met."""
        t, x, y, yaw = odom_sample(msg)
        for i in self.triggers.update(t, x, y, yaw):
            e = self.sc.events[i]
            self.apply(e, t)
            self.fired.append({"index": i, "t": None, "what": e.describe(),
                               "when": e.when.describe(),  # type: ignore[union-attr]
                               "fired_at": t, "published_at": self.clock()})

    def unfired(self) -> list[dict[str, Any]]:
        """The `when` events that have not fired."""
        return self.sc.unfired(self.triggers.pending())


class Operator:
    """The runner's rclpy node: /clock, /record/progress and /record/topics in; events out."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from geometry_msgs.msg import Twist, WrenchStamped
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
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
        self.rec_topics: dict[str, str] = {}   # topic -> the recorder's state of it
        self.node.create_subscription(DiagnosticStatus, "/record/topics", self._on_topics,
                                      QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                 durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.pending: list[Any] = []
        self.qos = qos
        self.watch: PoseWatch | None = None
        self.odom_sub: Any = None

    def watch_pose(self, sc: Scenario) -> PoseWatch | None:
        """Subscribe /odom (the estimator's QoS: reliable, volatile, depth 100) if the
        scenario has `when` events, and fire them from it; None if it has none."""
        if not sc.conditions():
            return None
        from nav_msgs.msg import Odometry

        self.watch = PoseWatch(sc, self.apply, lambda: self.sim_time)
        self.odom_sub = self.node.create_subscription(Odometry, "/odom", self.watch.on_odom,
                                                      self.qos)
        return self.watch

    def apply(self, e: Event, t: float) -> None:
        """Publish a (non-push) event's action at sim time t (a /gait_request's stamp)."""
        if e.action == "gait":
            self.gait(e.value, t)
        elif e.action == "cmd_vel":
            self.cmd(e.value)
        elif e.action == "release_pendulum":
            self.release_pendulum()
        else:
            raise ValueError(f"Operator.apply: {e.action!r} is published before the run")

    def _on_clock(self, msg: Any) -> None:
        self.sim_ns = max(self.sim_ns, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def _on_progress(self, msg: Any) -> None:
        self.rec_ns = max(self.rec_ns, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def _on_topics(self, msg: Any) -> None:
        self.rec_topics = {kv.key: kv.value for kv in msg.values}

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
