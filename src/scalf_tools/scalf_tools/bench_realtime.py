"""Realtime benchmark operator: trot the running realtime graph and measure its deadlines.

`ros2 run scalf_tools bench_realtime [--ros-args -p duration:=30.0 -p vx:=0.5]` (normally
through scripts/bench_realtime.sh). It requests a trot and `vx`, waits until /gait_state
reports the trot and `settle` more seconds (wall), then takes the sim's cumulative deadline
counters (/sim/realtime_stats, scalf_sim.realtime_stats) at the start and the end of
`duration` wall seconds and prints the window's figures, plus what the robot did in ground
truth. It measures, it does not judge: exit 0 whenever it could measure, 1 when it could not
(no realtime sim, no trot). `output` names a JSON file for the result.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import sys
import time
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from scalf_description.ros_params import P, declare_all, run_node
from scalf_msgs.msg import GaitRequest, GaitState
from scalf_sim.realtime_stats import DeadlineSnapshot, snapshot_from_pairs

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
PARAMS = [
    P("duration", 30.0, "measured window [s wall]", 1.0, 3600.0),
    P("settle", 3.0, "wait after the trot is reported, before the window [s wall]", 0.0,
      600.0),
    P("vx", 0.5, "forward command during the trot [m/s]", -0.8, 4.0),
    P("gait", 1, "gait to request (GaitRequest: 1 trot, 2 flying trot, 3 auto)", 0, 3),
    P("start_timeout", 120.0, "longest wait for the sim and the trot [s wall]", 1.0, 3600.0),
    P("output", "", "write the result as JSON here (empty: do not) [path]"),
    P("graph_pid", 0, "pid whose descendants are the graph (bringup.sh): their CPU use over "
      "the window is reported; 0 = not measured", 0, 2**31 - 1),
]


def _cpu_times(pid: int) -> dict[str, tuple[Any, float]]:
    """{name: (process, user+system CPU seconds)} of the descendants of `pid`."""
    if pid <= 0:
        return {}
    import psutil

    out: dict[str, tuple[Any, float]] = {}
    try:
        procs = psutil.Process(pid).children(recursive=True)
    except psutil.Error:
        return {}
    for proc in procs:
        try:
            name, t = proc.name(), proc.cpu_times()
        except psutil.Error:
            continue
        if name not in ("sleep", "bash"):
            out[f"{name}:{proc.pid}"] = (proc, t.user + t.system)
    return out


def _cpu_percent(before: dict[str, tuple[Any, float]], wall: float) -> dict[str, float]:
    """Per-process CPU use [% of one core] since `before`."""
    import psutil

    out = {}
    for key, (proc, t0) in before.items():
        try:
            t = proc.cpu_times()
        except psutil.Error:
            continue
        out[key.split(":")[0]] = round(100.0 * (t.user + t.system - t0) / wall, 1)
    return out


class BenchOperator(Node):
    """Drives the trot and collects /sim/realtime_stats and ground truth."""

    def __init__(self) -> None:
        super().__init__("bench_realtime")
        self.p = declare_all(self, PARAMS)
        self.pub_gait = self.create_publisher(GaitRequest, "/gait_request", RELIABLE)
        self.pub_cmd = self.create_publisher(Twist, "/cmd_vel", RELIABLE)
        self.snaps: list[tuple[float, DeadlineSnapshot]] = []
        self.gait_raw: bytes | None = None
        self.gt_raw: bytes | None = None
        self.create_subscription(DiagnosticStatus, "/sim/realtime_stats", self._on_stats,
                                 RELIABLE)
        self.create_subscription(GaitState, "/gait_state", self._on_gait, RELIABLE, raw=True)
        self.create_subscription(Odometry, "/ground_truth/odom", self._on_gt, RELIABLE,
                                 raw=True)

    def _on_stats(self, msg: DiagnosticStatus) -> None:
        self.snaps.append((time.monotonic(),
                           snapshot_from_pairs([(kv.key, kv.value) for kv in msg.values])))

    def _on_gait(self, data: bytes) -> None:
        self.gait_raw = data

    def _on_gt(self, data: bytes) -> None:
        self.gt_raw = data

    def gait(self) -> GaitState | None:
        """The newest /gait_state."""
        return None if self.gait_raw is None else deserialize_message(self.gait_raw, GaitState)

    def ground_truth(self) -> Odometry | None:
        """The newest /ground_truth/odom."""
        return None if self.gt_raw is None else deserialize_message(self.gt_raw, Odometry)

    def command(self, gait: int | None, vx: float) -> None:
        """Publish a gait request (unless None) and a forward command."""
        if gait is not None:
            m = GaitRequest()
            m.header.stamp = self.get_clock().now().to_msg()
            m.gait = gait
            self.pub_gait.publish(m)
        c = Twist()
        c.linear.x = float(vx)
        self.pub_cmd.publish(c)


def _spin_until(node: BenchOperator, cond: Any, timeout: float,
                every: Any = None) -> bool:
    """Spin until cond() or timeout [s wall]; call every() about 10 times a second."""
    end = time.monotonic() + timeout
    next_call = 0.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        if every is not None and time.monotonic() >= next_call:
            next_call = time.monotonic() + 0.1
            every()
        if cond():
            return True
    return False


def _sim_time(msg: Any) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def measure(node: BenchOperator) -> dict[str, Any]:
    """The benchmark programme; returns the result (with `error` if it could not run)."""
    p = node.p
    if not _spin_until(node, lambda: node.snaps and node.pub_gait.get_subscription_count(),
                       p["start_timeout"]):
        return {"error": "no /sim/realtime_stats or no gait_fsm: is a realtime graph "
                         "running on this ROS_DOMAIN_ID?"}
    node.command(p["gait"], 0.0)
    wanted = {0: (0,), 1: (1,), 2: (2,), 3: (1, 2)}[p["gait"]]
    if not _spin_until(node, lambda: (g := node.gait()) is not None and g.gait in wanted,
                       p["start_timeout"]):
        return {"error": f"the gait FSM did not reach gait {p['gait']}"}
    node.command(None, p["vx"])
    _spin_until(node, lambda: False, p["settle"])
    n0 = len(node.snaps)
    _spin_until(node, lambda: len(node.snaps) > n0, 10.0)
    if len(node.snaps) <= n0:
        return {"error": "/sim/realtime_stats stopped"}
    t_a, a = node.snaps[-1]
    gt_a = node.ground_truth()
    heights: list[float] = []

    def sample() -> None:
        g = node.ground_truth()
        if g is not None:
            heights.append(g.pose.pose.position.z)
        node.command(None, p["vx"])  # keep the command fresh (it is the newest anyway)

    load_a = os.getloadavg()
    cpu_a = _cpu_times(p["graph_pid"])
    _spin_until(node, lambda: time.monotonic() - t_a >= p["duration"], p["duration"] + 30.0,
                sample)
    n1 = len(node.snaps)
    _spin_until(node, lambda: len(node.snaps) > n1, 10.0)
    t_b, b = node.snaps[-1]
    cpu = _cpu_percent(cpu_a, time.monotonic() - t_a)
    gt_b, gs = node.ground_truth(), node.gait()
    w = b.since(a)
    window = [s for t, s in node.snaps if t_a < t <= t_b]
    p99 = [s.latency_p99 for s in window if s.latency_samples]
    p50 = [s.latency_p50 for s in window if s.latency_samples]
    sim_dt = (_sim_time(gt_b) - _sim_time(gt_a)) if gt_a and gt_b else math.nan
    dist = (math.hypot(gt_b.pose.pose.position.x - gt_a.pose.pose.position.x,
                       gt_b.pose.pose.position.y - gt_a.pose.pose.position.y)
            if gt_a and gt_b else math.nan)
    return {
        "wall_s": round(t_b - t_a, 2), "periods": w.periods, "steps": w.steps,
        "fresh": w.fresh, "one_tick_late": w.one_late, "older": w.older, "damped": w.damped,
        "not_stepped": max(0, w.periods - w.steps), "missed": w.missed,
        "missed_percent": round(100.0 * w.missed_fraction, 3),
        "realtime_factor": round(w.steps / w.periods, 3) if w.periods else None,
        "latency_ms_p50_median": round(1e3 * statistics.median(p50), 3) if p50 else None,
        "latency_ms_p99_worst_second": round(1e3 * max(p99), 3) if p99 else None,
        "sim_time_s": round(sim_dt, 2), "distance_m": round(dist, 2),
        "mean_speed_mps": round(dist / sim_dt, 3) if sim_dt and sim_dt > 0 else None,
        "min_height_m": round(min(heights), 3) if heights else None,
        "gait_at_end": int(gs.gait) if gs else None,
        "loadavg_1min_start_end": [round(load_a[0], 2), round(os.getloadavg()[0], 2)],
        "cpu_percent_per_node": cpu,
    }


def _run(node: BenchOperator) -> None:
    result = measure(node)
    node.command(None, 0.0)
    text = json.dumps(result)
    if node.p["output"]:
        with open(node.p["output"], "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    if "error" in result:
        print(f"[bench] could not measure: {result['error']}", file=sys.stderr, flush=True)
        sys.exit(1)
    print(f"[bench] {result['wall_s']:.1f} s wall of trot: {result['periods']} control periods,"
          f" {result['missed']} missed = {result['missed_percent']:.2f} % (one tick late "
          f"{result['one_tick_late']}, older {result['older']}, damped {result['damped']}, "
          f"not stepped "
          f"{result['not_stepped']}); {result['realtime_factor']}x real time; round trip "
          f"p50 {result['latency_ms_p50_median']} ms, worst 1-s p99 "
          f"{result['latency_ms_p99_worst_second']} ms", flush=True)
    print(f"[bench] robot: {result['distance_m']} m in {result['sim_time_s']} s sim time "
          f"({result['mean_speed_mps']} m/s), lowest torso {result['min_height_m']} m, "
          f"gait at the end {result['gait_at_end']}; load average "
          f"{result['loadavg_1min_start_end']}; CPU % of one core: "
          f"{result['cpu_percent_per_node'] or 'not measured'}", flush=True)
    print(f"[bench] json {text}", flush=True)


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_tools bench_realtime`."""
    run_node(BenchOperator, _run, args)


if __name__ == "__main__":
    main()
