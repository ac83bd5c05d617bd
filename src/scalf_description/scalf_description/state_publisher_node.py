"""State publisher node (robot_state_publisher equivalent): a thin adapter around
`StatePublisherCore`, for visualisation and tools. No controller reads what it publishes.

- /robot_description (std_msgs/String, reliable, transient local, depth 1): the URDF of the
  robot parameter file, published once at start.
- /tf_static (tf2_msgs/TFMessage, transient local, depth 1): every fixed joint (feet,
  imu_link, range_link), once at start.
- /tf: from /joint_states the 12 joints' parent -> child transforms, from /odom (the
  estimate) odom -> base_link, and with `ground_truth_frame` set, from /ground_truth/odom
  odom -> that frame (sim evaluation only); each with its input's stamp, at most
  `publish_frequency` per stream (by stamp: the first input of each window, the same tick
  for the three; 0 = every input), as robot_state_publisher's parameter of that name. A
  re-sent tick (same stamp) is not published again. The inputs are taken as CDR bytes
  (`raw=True`) and only the published ones are deserialized: at 500 Hz and 50 Hz, nine in
  ten are not.

A /joint_states message without the 12 joints, with non-finite positions, or a pose that is
not finite is skipped, with one warning per kind of problem.
"""

from __future__ import annotations

from typing import Callable

from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from scalf_description.cdr import header_stamp_ns
from scalf_description.ros_params import (
    ConfigError, declare_all, declare_dataclass, load_robot, robot_params_param, run_node,
    share_file, spin_events, stamp_to_ns)
from scalf_description.state_publisher_core import (
    BadInput, StatePublisherConfig, StatePublisherCore, frame_mismatch)
from scalf_description.tf_convert import TfMessageFiller, odometry_pose

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# /tf carries up to three messages per tick (joints, odom, ground truth): 1500 keeps 500
# ticks (1 s of sim time at 500 Hz with publish_frequency 0, 10 s at 50 Hz) for a reader
# that falls behind, such as the recorder on a loaded machine; with 100 (33 ticks at 500 Hz)
# a recorder stall lost /tf ticks from a bag (docs/recording.md).
TF_QOS = QoSProfile(depth=1500, reliability=ReliabilityPolicy.RELIABLE)


class StatePublisherNode(Node):
    """ROS adapter of StatePublisherCore."""

    def __init__(self) -> None:
        super().__init__("state_publisher")
        self.p = declare_all(self, [robot_params_param()])
        robot = load_robot(self.p["robot_params_file"])
        cfg = declare_dataclass(self, StatePublisherConfig,
                                share_file("scalf_description", "config/state_publisher.yaml"),
                                {"publish_frequency": (0.0, 10000.0)})
        try:
            self.core = StatePublisherCore(robot, cfg)
        except ValueError as exc:
            raise ConfigError(f"state publisher configuration: {exc}") from None
        self.cfg = cfg
        self.warned: set[str] = set()
        self.fill_joints, self.fill_odom, self.fill_gt = (TfMessageFiller() for _ in range(3))
        self.pub_tf = self.create_publisher(TFMessage, "/tf", TF_QOS)
        self.pub_description = self.create_publisher(String, "/robot_description", LATCHED)
        self.pub_static = self.create_publisher(TFMessage, "/tf_static", LATCHED)
        self.pub_description.publish(String(data=self.core.urdf))
        self.pub_static.publish(TfMessageFiller().fill(self.core.static_transforms(),
                                                       self.get_clock().now().to_msg()))
        self._take(JointState, "/joint_states", "joints", self._on_joints)
        self._take(Odometry, "/odom", "odom", self._on_odom)
        if cfg.ground_truth_frame:
            self._take(Odometry, "/ground_truth/odom", "ground_truth", self._on_gt)
        rate = (f"at most {cfg.publish_frequency:g} Hz each" if cfg.publish_frequency > 0.0
                else "every input")
        self.get_logger().info(
            f"robot '{robot.name}': {len(self.core.tree.links)} links, "
            f"{len(self.core.static_transforms())} static transforms; /tf from /joint_states, "
            f"/odom{' and /ground_truth/odom' if cfg.ground_truth_frame else ''}, {rate}")

    def _take(self, msg_type: type, topic: str, stream: str,
              callback: Callable[[object], None]) -> None:
        """Subscribe to `topic` as CDR bytes; deserialize and pass on the messages the core
        will publish (`StatePublisherCore.due`), drop the others unread."""
        def on_raw(data: bytes) -> None:
            try:
                due = self.core.due(stream, header_stamp_ns(data))
            except ValueError as exc:
                self._warn_once(f"{topic}:cdr", f"{topic}: {exc}")
                return
            if due:
                callback(deserialize_message(data, msg_type))

        self.create_subscription(msg_type, topic, on_raw, RELIABLE, raw=True)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self.warned:
            self.warned.add(key)
            self.get_logger().warning(f"{text} (skipped; reported once)")

    def _on_joints(self, msg: JointState) -> None:
        try:
            out = self.core.joint_tick(stamp_to_ns(msg.header.stamp), msg.name, msg.position)
        except BadInput as exc:
            self._warn_once(f"joints:{exc.kind}", f"/joint_states: {exc}")
            return
        if out is not None:
            self.pub_tf.publish(self.fill_joints.fill(out, msg.header.stamp))

    def _on_pose(self, msg: Odometry, topic: str, tick, filler: TfMessageFiller,
                 want_child: str | None) -> None:
        text = frame_mismatch(topic, msg.header.frame_id, msg.child_frame_id,
                              self.cfg.odom_frame, want_child)
        if text is not None and f"{topic}:frames" not in self.warned:
            self.warned.add(f"{topic}:frames")
            self.get_logger().warning(text)
        position, quat = odometry_pose(msg)
        try:
            out = tick(stamp_to_ns(msg.header.stamp), position, quat)
        except BadInput as exc:
            self._warn_once(f"{topic}:{exc.kind}", f"{topic}: {exc}")
            return
        if out is not None:
            self.pub_tf.publish(filler.fill(out, msg.header.stamp))

    def _on_odom(self, msg: Odometry) -> None:
        self._on_pose(msg, "/odom", self.core.odom_tick, self.fill_odom, self.cfg.base_frame)

    def _on_gt(self, msg: Odometry) -> None:
        # the sim's child frame is its base_link; only the parent is checked
        self._on_pose(msg, "/ground_truth/odom", self.core.ground_truth_tick, self.fill_gt,
                      None)


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_description state_publisher`."""
    run_node(StatePublisherNode, spin_events, args)


if __name__ == "__main__":
    main()
