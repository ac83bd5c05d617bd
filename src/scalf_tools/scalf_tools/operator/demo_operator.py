"""Demo operator: drives a running graph through a short trot programme and reports.

Programme (sim time): stand until 1 s, trot in place, 1.0 m/s from 3 s, 2.0 m/s from 9 s,
yaw 0.3 rad/s from 15 s, stop at 19 s, stand at 22 s, done at 24 s. It prints a progress
line per sim second and a summary table measured from /ground_truth/odom (evaluation only:
this is a tool, not a controller).
"""

from __future__ import annotations

import math
import sys

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from scalf_description.ros_params import P, declare_all, run_node, spin_events
from scalf_msgs.msg import GaitRequest, GaitState
from scalf_tools.evaluation.criteria import FALL_HEIGHT

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
# (start time [s], gait or None, (vx, vy, wz) or None, label)
PROGRAMME = [
    (1.0, GaitRequest.TROT, (0.0, 0.0, 0.0), "trot in place"),
    (3.0, None, (1.0, 0.0, 0.0), "trot 1.0 m/s"),
    (9.0, None, (2.0, 0.0, 0.0), "trot 2.0 m/s"),
    (15.0, None, (0.0, 0.0, 0.3), "turn 0.3 rad/s"),
    (19.0, None, (0.0, 0.0, 0.0), "stop"),
    (22.0, GaitRequest.STAND, None, "stand"),
]
END = 24.0
GAITS = {0: "stand", 1: "trot", 2: "flying trot"}


class DemoOperator(Node):
    """Sends the programme by sim time and collects speed statistics per segment."""

    def __init__(self) -> None:
        super().__init__("demo_operator")
        self.p = declare_all(self, [P("time_scale", 1.0, "programme time scale [-]", 0.1,
                                      10.0)])
        self.pub_gait = self.create_publisher(GaitRequest, "/gait_request", RELIABLE)
        self.pub_cmd = self.create_publisher(Twist, "/cmd_vel", RELIABLE)
        self.create_subscription(Odometry, "/ground_truth/odom", self._on_gt, RELIABLE)
        self.create_subscription(GaitState, "/gait_state", self._on_gait, RELIABLE)
        self.step = 0
        self.gait = "?"
        self.last_print = -1
        self.seg: dict[str, list[float]] = {}
        self.label = "stand"
        self.min_z = math.inf
        self.done = False

    def _on_gait(self, msg: GaitState) -> None:
        self.gait = GAITS.get(msg.gait, str(msg.gait))

    def _on_gt(self, msg: Odometry) -> None:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        scale = self.p["time_scale"]
        while self.step < len(PROGRAMME) and t >= PROGRAMME[self.step][0] * scale:
            _, gait, cmd, label = PROGRAMME[self.step]
            if gait is not None:
                m = GaitRequest()
                m.gait = gait
                self.pub_gait.publish(m)
            if cmd is not None:
                c = Twist()
                c.linear.x, c.linear.y, c.angular.z = cmd
                self.pub_cmd.publish(c)
            self.label = label
            self.step += 1
        v = msg.twist.twist.linear
        self.seg.setdefault(self.label, []).append(v.x)
        z = msg.pose.pose.position.z
        self.min_z = min(self.min_z, z)
        if int(t) != self.last_print:
            self.last_print = int(t)
            p = msg.pose.pose.position
            print(f"[demo] t={t:5.1f} s  {self.label:<15} gait={self.gait:<11} "
                  f"x={p.x:6.2f} y={p.y:6.2f} z={z:.3f} vx={v.x:5.2f}", flush=True)
        if t >= END * scale and not self.done:
            self.done = True
            self._summary()
            raise SystemExit(0 if self.min_z > FALL_HEIGHT else 1)

    def _summary(self) -> None:
        print("\n[demo] segment            mean vx (body, m/s)   samples")
        for label, vs in self.seg.items():
            print(f"[demo] {label:<18} {sum(vs) / len(vs):8.3f}          {len(vs):6d}")
        print(f"[demo] lowest torso height {self.min_z:.3f} m "
              f"({'no fall' if self.min_z > FALL_HEIGHT else 'FELL'})", flush=True)


def _spin(node: DemoOperator) -> None:
    try:
        spin_events(node)
    except SystemExit as exc:
        sys.exit(exc.code)


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_tools demo_operator`."""
    run_node(DemoOperator, _spin, args)


if __name__ == "__main__":
    main()
