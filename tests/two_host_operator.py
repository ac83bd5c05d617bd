"""The workstation of tests/integration/test_two_hosts.py: run in its own network namespace.

`drive`: request trot at 0.3 m/s on /gait_request and /cmd_vel until /gait_state says trot and
/odom has moved 0.2 m (exit 0), or `--timeout` s of wall time pass (exit 1).
`silent`: listen for `--timeout` s; exit 0 if no /odom, /gait_state or /joint_states arrived
(exit 1 if any did). Prints one JSON line with what it saw.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from scalf_msgs.msg import GaitRequest, GaitState

QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=("drive", "silent"))
    ap.add_argument("--timeout", type=float, default=120.0)
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("two_host_operator")
    seen = {"/odom": 0, "/gait_state": 0, "/joint_states": 0}
    state: dict[str, float | int | None] = {"x0": None, "x": None, "gait": None}

    def on_odom(m: Odometry) -> None:
        seen["/odom"] += 1
        state["x"] = m.pose.pose.position.x
        if state["x0"] is None:
            state["x0"] = state["x"]

    def on_gait(m: GaitState) -> None:
        seen["/gait_state"] += 1
        state["gait"] = int(m.gait)

    def on_js(_: JointState) -> None:
        seen["/joint_states"] += 1

    node.create_subscription(Odometry, "/odom", on_odom, QOS)
    node.create_subscription(GaitState, "/gait_state", on_gait, QOS)
    node.create_subscription(JointState, "/joint_states", on_js, QOS)
    gait_pub = node.create_publisher(GaitRequest, "/gait_request", QOS)
    cmd_pub = node.create_publisher(Twist, "/cmd_vel", QOS)

    def done() -> bool:
        return (state["gait"] == GaitState.TROT and state["x0"] is not None
                and float(state["x"]) - float(state["x0"]) > 0.2)

    t_end = time.monotonic() + a.timeout
    next_send = 0.0
    while time.monotonic() < t_end and not (a.mode == "drive" and done()):
        if a.mode == "drive" and time.monotonic() >= next_send:
            req, cmd = GaitRequest(), Twist()
            req.gait = GaitRequest.TROT
            cmd.linear.x = 0.3
            gait_pub.publish(req)
            cmd_pub.publish(cmd)
            next_send = time.monotonic() + 0.5
        rclpy.spin_once(node, timeout_sec=0.05)
    ok = done() if a.mode == "drive" else not any(seen.values())
    print(json.dumps({"mode": a.mode, "ok": ok, "seen": seen, **state}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
