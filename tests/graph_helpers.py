"""Helpers for full-graph integration tests: start the graph, command it, read the results."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from scipy.spatial.transform import Rotation

from harness import wait_for
from scalf_msgs.msg import GaitRequest, GaitState
from scalf_tools.graph import CONTROL_GRAPH

QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)  # a slow probe loses nothing
# VMC parameters for a graph without the gait FSM and planner: it holds a stand, not waiting
# for them at its start.
NO_GAIT_NODES = {"expect_gait_inputs": False}
NODES = tuple((n.package, n.name) for n in CONTROL_GRAPH)  # (package, executable), start order


def ns_of(msg) -> int:
    """Header stamp in integer nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def wait_for_gait_nodes(node, timeout: float = 60.0) -> None:
    """Wait until `node` (a probe's) sees the estimator, FSM and planner subscribed and
    publishing on their contract topics: the VMC can then be started last."""
    def names(topic: str, subs: bool) -> set[str]:
        infos = (node.get_subscriptions_info_by_topic(topic) if subs
                 else node.get_publishers_info_by_topic(topic))
        return {i.node_name for i in infos}

    wait_for(lambda: {"estimator", "gait_fsm"} <= names("/foot_contacts", True)
             and {"gait_fsm", "planner"} <= names("/torso_state", True)
             and "planner" in names("/gait_state", True)
             and "gait_fsm" in names("/gait_state", False)
             and "planner" in names("/leg_targets", False)
             and "estimator" in names("/torso_state", False), timeout,
             "the estimator, FSM and planner in the graph")


def start_full_graph(graph, sim_params: dict | None = None) -> None:
    """Start every node of the graph with `ros2 run` (lockstep), in start order (the VMC,
    whose first command starts the run, last)."""
    params = {"command_timeout": 2.0}
    params.update(sim_params or {})
    for pkg, exe in NODES:
        graph.start(pkg, exe, params=params if exe == "sim" else None)


class Operator:
    """Publishes /gait_request and /cmd_vel from the test; reads ground truth."""

    def __init__(self, probe) -> None:
        self.probe = probe
        self.gait_pub = probe.node.create_publisher(GaitRequest, "/gait_request", QOS)
        self.cmd_pub = probe.node.create_publisher(Twist, "/cmd_vel", QOS)
        probe.subscribe("/ground_truth/odom", Odometry, QOS)

    def clock(self) -> float:
        """Sim time of the newest ground truth [s]."""
        m = self.probe.last("/ground_truth/odom")
        return ns_of(m) * 1e-9 if m is not None else 0.0

    def wait_until(self, t: float, timeout: float = 300.0) -> None:
        """Wait for sim time t."""
        wait_for(lambda: self.clock() >= t, timeout, f"sim time {t:.1f} s")

    def gait(self, gait: int) -> None:
        """Request a gait (GaitRequest constant)."""
        wait_for(lambda: self.gait_pub.get_subscription_count() > 0, 30.0, "the gait FSM")
        m = GaitRequest()
        m.gait = gait
        self.gait_pub.publish(m)

    def cmd(self, vx: float = 0.0, vy: float = 0.0, wz: float = 0.0) -> None:
        """Send a velocity command."""
        m = Twist()
        m.linear.x, m.linear.y, m.angular.z = float(vx), float(vy), float(wz)
        self.cmd_pub.publish(m)

    def window(self, t0: float, t1: float) -> dict[str, np.ndarray]:
        """Ground truth between sim times t0 and t1: t, pos, vel (world), rpy."""
        rows = {ns_of(m): m for m in self.probe.snapshot("/ground_truth/odom")
                if t0 * 1e9 <= ns_of(m) <= t1 * 1e9}
        ms = [rows[k] for k in sorted(rows)]
        q = np.array([[m.pose.pose.orientation.x, m.pose.pose.orientation.y,
                       m.pose.pose.orientation.z, m.pose.pose.orientation.w] for m in ms])
        rot = Rotation.from_quat(q)
        vb = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y,
                        m.twist.twist.linear.z] for m in ms])
        wb = np.array([[m.twist.twist.angular.x, m.twist.twist.angular.y,
                        m.twist.twist.angular.z] for m in ms])
        return {"t": np.array(sorted(rows)) * 1e-9,
                "pos": np.array([[m.pose.pose.position.x, m.pose.pose.position.y,
                                  m.pose.pose.position.z] for m in ms]),
                "vel": rot.apply(vb), "rpy": rot.as_euler("xyz"),
                "wz": rot.apply(wb)[:, 2]}


def estimator_errors(probe, t0: float, t1: float) -> tuple[float, float]:
    """(horizontal velocity RMS error [m/s], max height error [m]) of the estimator against
    ground truth between sim times t0 and t1. Needs /ground_truth/odom, /odom (twist in
    base_link) and /torso_state (height above ground; flat ground at z = 0) recorded."""
    def world_vel(m) -> np.ndarray:
        o, v = m.pose.pose.orientation, m.twist.twist.linear
        return Rotation.from_quat([o.x, o.y, o.z, o.w]).apply([v.x, v.y, v.z])

    def in_window(topic: str) -> dict:
        return {ns_of(m): m for m in probe.snapshot(topic) if t0 * 1e9 <= ns_of(m) <= t1 * 1e9}
    gt, est, ts = (in_window(t) for t in ("/ground_truth/odom", "/odom", "/torso_state"))
    keys = sorted(set(gt) & set(est) & set(ts))
    if not keys:
        raise AssertionError("no common ticks of ground truth and estimate")
    dv = np.array([(world_vel(gt[k]) - world_vel(est[k]))[:2] for k in keys])
    dz = np.array([gt[k].pose.pose.position.z - ts[k].height_above_ground for k in keys])
    return float(np.sqrt(np.mean(np.sum(dv ** 2, axis=1)))), float(np.abs(dz).max())


def trot(op: Operator, probe, vx: float = 0.0, timeout: float = 120.0) -> float:
    """Request a trot at vx; wait until /gait_state (subscribed by the caller) trots at it.
    Returns that sim time: the FSM's start-up is wall time, the test's timeline sim time."""
    op.gait(GaitRequest.TROT)
    wait_for(lambda: op.cmd_pub.get_subscription_count() > 0, 30.0, "the FSM's /cmd_vel")
    op.cmd(vx)

    def trotting() -> bool:
        m = probe.last("/gait_state")
        return m is not None and m.gait == GaitState.TROT and m.cmd_vel.linear.x >= vx - 1e-9
    wait_for(trotting, timeout, f"a trot at {vx} m/s")
    return op.clock()


def start_graph(graph, probe, sim: dict | None = None, vmc: dict | None = None) -> None:
    """The full graph (lockstep), extra parameters for the sim and the VMC. The sim, the
    estimator, FSM and planner at once (the sim re-sends tick 0 until the first command),
    then the VMC, whose first command starts the run, once the probe has tick 0 and sees
    their publishers: the probe records the run from its first tick."""
    graph.start("scalf_sim", "sim", params={"command_timeout": 2.0, **(sim or {})})
    for pkg, exe in NODES[1:-1]:
        graph.start(pkg, exe)
    wait_for(lambda: probe.count("/ground_truth/odom") > 0, 60.0, "tick 0 at the probe")
    wait_for(lambda: all(probe.node.count_publishers(t) for t in (
        "/torso_state", "/gait_state", "/leg_targets")), 60.0, "the estimator, FSM, planner")
    graph.start("scalf_vmc", "vmc", params=vmc or None)
