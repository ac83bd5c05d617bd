"""Replay node: re-publishes a bag's serialized messages with the recorded timing.

`ros2 run scalf_tools replay --ros-args -p bag:=bags/run1 [-p rate:=2.0]
[-p topics:="[/imu,/joint_states]"] [-p start_offset:=3.0] [-p loop:=true]
[-r /imu:=/replay/imu]` (or `scripts/replay.sh BAG [options]`).

- Payloads are the recorded CDR bytes, published unchanged (`Publisher.publish(bytes)`), in
  log_time order with the recorded spacing divided by `rate` (`rate:=0`: as fast as possible).
- /clock: `clock:=recorded` (default) replays the recorded /clock messages like any topic;
  `generated` publishes the bag time on /clock before each message that advances it (the
  recorded /clock is then not replayed); `off` publishes no /clock.
- Topic selection: `topics` and/or `regex` (neither: all), minus `exclude`. Remapping is
  ROS remapping: `--ros-args -r /from:=/to` renames the replayed topics.
- `wait_topics`: wait (up to `wait_timeout` s) until each of these replayed topics has
  `wait_count` subscribers before playing (`['*']`: every replayed topic), so that nothing
  is published before a late-starting node has matched.
- `sync_topic` (offline regression): after publishing all messages of one bag instant
  (equal log_time), wait until a message on `sync_topic` with header stamp >= that time
  arrived (at most `sync_timeout` s). With `rate:=0` a node under test then runs exactly as
  fast as it can, and never drops input because the replay outran it.
- Each publisher keeps its recorded QoS (reliability, durability) with depth `queue_depth`.
  At the end the node waits (up to `ack_timeout` s) until reliable subscribers acknowledged
  everything, then exits 0. SIGINT stops it at once.
"""

from __future__ import annotations

import struct
import time
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from scalf_description.liveliness import with_lease
from scalf_description.ros_params import STOP, ConfigError, P, declare_all, run_node
from scalf_tools.bag import Bag, BagError, open_bag
from scalf_tools.msg_utils import msg_class
from scalf_tools.node_utils import declare_string_array
from scalf_tools.bag.replay_core import Timing, publisher_qos, select_topics

PARAMS = [
    P("bag", "", "bag directory or .mcap file to replay [path]", read_only=True),
    P("rate", 1.0, "playback speed factor; 0 = as fast as possible [-]", 0.0, 1000.0),
    P("regex", "", "replay topics matching this regex (with `topics`: either) [-]",
      read_only=True),
    P("exclude", "", "never replay topics matching this regex [-]", read_only=True),
    P("start_offset", 0.0, "skip this much bag time from the start [s]", 0.0, 1.0e9,
      read_only=True),
    P("duration", 0.0, "replay only this much bag time, 0 = to the end [s]", 0.0, 1.0e9,
      read_only=True),
    P("loop", False, "start over at the end"),
    P("clock", "recorded", "/clock: recorded, generated or off", read_only=True),
    P("wait_count", 1, "subscribers each of wait_topics needs [-]", 1, 1000, read_only=True),
    P("wait_timeout", 30.0, "longest wait for the subscribers of wait_topics [s]", 0.0,
      3600.0),
    P("queue_depth", 1000, "keep-last depth of every publisher [messages]", 1, 1_000_000,
      read_only=True),
    P("ack_timeout", 5.0, "at the end, wait this long for reliable acknowledgements [s]",
      0.0, 600.0),
    P("sync_topic", "", "lockstep replay: after each bag instant, wait for a message on this "
      "topic stamped at least that time ('' = off) [-]", read_only=True),
    P("sync_timeout", 1.0, "longest wait for sync_topic per bag instant [s wall]", 0.001,
      600.0),
]


class Replay(Node):
    """Publishes the messages of one bag."""

    def __init__(self) -> None:
        super().__init__("replay")
        self.p = declare_all(self, PARAMS)
        topics = declare_string_array(self, "topics", "topics to replay (with `regex`: "
                                      "either); none: all")
        self.wait_topics = declare_string_array(self, "wait_topics", "replayed topics that "
                                                "need a subscriber before playing; ['*']: all")
        if not self.p["bag"]:
            raise ConfigError("parameter 'bag' (the bag to replay) is required")
        if self.p["clock"] not in ("recorded", "generated", "off"):
            raise ConfigError(f"parameter 'clock' must be recorded, generated or off, got "
                              f"'{self.p['clock']}'")
        try:
            self.bag: Bag = open_bag(self.p["bag"])
        except (BagError, OSError) as exc:
            raise ConfigError(f"parameter 'bag': {exc}") from None
        for problem in self.bag.problems:
            self.get_logger().warning(problem)
        try:
            self.selected = select_topics(list(self.bag.topics), topics, self.p["regex"],
                                          self.p["exclude"], self.p["clock"])
        except ValueError as exc:
            raise ConfigError(f"parameter 'topics', 'regex' or 'exclude': {exc}") from None
        self.pubs: dict[str, Any] = {}
        for topic in list(self.selected):
            info = self.bag.topics[topic]
            try:
                cls = msg_class(info.msgtype)
            except ValueError as exc:
                self.get_logger().warning(f"{topic} not replayed: {exc}")
                self.selected.remove(topic)
                continue
            rel, dur = publisher_qos([(q.reliability.name.lower(), q.durability.name.lower())
                                      for q in info.qos])
            # With the lockstep hops' liveliness lease: a node's reader that asks for it
            # matches only a writer that offers it (every reader matches one that does).
            qos = with_lease(QoSProfile(depth=self.p["queue_depth"],
                                        reliability=ReliabilityPolicy[rel.upper()],
                                        durability=DurabilityPolicy[dur.upper()]))
            self.pubs[topic] = self.create_publisher(cls, topic, qos)
        self.clock_pub = None
        if self.p["clock"] == "generated":
            from rosgraph_msgs.msg import Clock
            self.clock_pub = self.create_publisher(Clock, "/clock", QoSProfile(
                depth=self.p["queue_depth"], reliability=ReliabilityPolicy.RELIABLE))
            self._clock_msg = Clock()
        self.published = 0
        self.sync_max = -1
        self.sync_timeouts = 0
        self._executor = None
        if self.p["sync_topic"]:
            from rclpy.executors import SingleThreadedExecutor

            self._executor = SingleThreadedExecutor(context=self.context)
            self._executor.add_node(self)
        self.get_logger().info(
            f"replaying {self.p['bag']}: {len(self.pubs)} topics "
            f"({sum(self.bag.topics[t].count for t in self.pubs)} messages), rate "
            f"{self.p['rate']:g}, from {self.p['start_offset']:g} s, clock {self.p['clock']}"
            f"{', looping' if self.p['loop'] else ''}")

    def wait_for_subscribers(self) -> None:
        """Block until every topic of `wait_topics` (bag or remapped names) has `wait_count`
        subscribers, or `wait_timeout` passed."""
        by_name = dict(self.pubs)
        by_name.update({pub.topic_name: pub for pub in self.pubs.values()})
        want = list(self.pubs.values()) if self.wait_topics == ["*"] else []
        if self.wait_topics != ["*"]:
            missing = []
            for t in self.wait_topics:
                t = t if t.startswith("/") else "/" + t
                if t in by_name:
                    want.append(by_name[t])
                else:
                    missing.append(t)
            if missing:
                raise ConfigError(f"parameter 'wait_topics': {missing} are not replayed "
                                  f"(replayed: {sorted(by_name)})")
        deadline = time.monotonic() + self.p["wait_timeout"]
        while self.running:
            lacking = [pub.topic_name for pub in want
                       if pub.get_subscription_count() < self.p["wait_count"]]
            if not lacking:
                return
            if time.monotonic() > deadline:
                self.get_logger().warning(f"no subscriber on {lacking} after "
                                          f"{self.p['wait_timeout']:g} s: playing anyway")
                return
            time.sleep(0.02)

    def setup_sync(self) -> None:
        """Subscribe to `sync_topic` once it is in the graph (its type comes from there)."""
        if self._executor is None:
            return
        types: list[str] = []
        name = self.resolve_topic_name(self.p["sync_topic"])
        deadline = time.monotonic() + self.p["wait_timeout"]
        while self.running:
            types = dict(self.get_topic_names_and_types()).get(name)
            if types:
                break
            if time.monotonic() > deadline:
                raise ConfigError(f"parameter 'sync_topic': {name} did not appear in "
                                  f"{self.p['wait_timeout']:g} s")
            time.sleep(0.05)
        sub = self.create_subscription(msg_class(types[0]), name, self._on_sync, QoSProfile(
            depth=100, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        while self.running and sub.get_publisher_count() == 0:
            if time.monotonic() > deadline:
                raise ConfigError(f"parameter 'sync_topic': no publisher of {name} matched")
            time.sleep(0.02)

    def _on_sync(self, data: bytes) -> None:
        """Any message type whose first field is a std_msgs/Header (or a Time): its stamp."""
        if len(data) >= 12:
            fmt = "<iI" if data[1] == 1 else ">iI"
            sec, nsec = struct.unpack_from(fmt, data, 4)
            self.sync_max = max(self.sync_max, sec * 1_000_000_000 + nsec)

    def _wait_sync(self, t_ns: int) -> None:
        deadline = time.monotonic() + self.p["sync_timeout"]
        while self.sync_max < t_ns and self.running:
            if time.monotonic() > deadline:
                self.sync_timeouts += 1
                if self.sync_timeouts == 1:
                    self.get_logger().warning(
                        f"no {self.p['sync_topic']} stamped >= {t_ns * 1e-9:.6f} s within "
                        f"{self.p['sync_timeout']:g} s: going on (further timeouts counted)")
                return
            self._executor.spin_once(timeout_sec=0.01)

    def play_once(self) -> bool:
        """One pass over the bag; False if stopped."""
        start = self.bag.start_time + int(round(self.p["start_offset"] * 1e9))
        stop = (start + int(round(self.p["duration"] * 1e9))) if self.p["duration"] else None
        timing = Timing(start, self.p["rate"], time.monotonic())
        last_clock = -1
        group = None
        for m in self.bag.messages(list(self.pubs), start=start, stop=stop):
            if self._executor is not None and group is not None and m.log_time != group:
                self._wait_sync(group)
            group = m.log_time
            while True:
                if not self.running:
                    return False
                wait = timing.due(m.log_time) - time.monotonic()
                if wait <= 0.0:
                    break
                time.sleep(min(wait, 0.1))
            if self.clock_pub is not None and m.log_time > last_clock:
                self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(
                    m.log_time, 1_000_000_000)
                self.clock_pub.publish(self._clock_msg)
                last_clock = m.log_time
            self.pubs[m.topic].publish(m.data)
            self.published += 1
        if self._executor is not None and group is not None:
            self._wait_sync(group)
        return True

    @property
    def running(self) -> bool:
        """False once SIGINT/SIGTERM arrived (run_node sets STOP) or rclpy shut down."""
        return self.context.ok() and not STOP.is_set()

    def finish(self) -> None:
        """Wait for reliable acknowledgements (not after SIGINT), then report."""
        if self.running and self.p["ack_timeout"] > 0:
            timeout = Duration(nanoseconds=int(self.p["ack_timeout"] * 1e9))
            for topic, pub in self.pubs.items():
                if pub.get_subscription_count() and not pub.wait_for_all_acked(timeout):
                    self.get_logger().warning(f"{topic}: not all messages acknowledged")
        sync = (f"; {self.sync_timeouts} sync timeouts" if self._executor is not None else "")
        print(f"[replay] published {self.published} messages{sync}", flush=True)


def _spin(node: Replay) -> None:
    node.setup_sync()
    node.wait_for_subscribers()
    while True:
        before = node.published
        if not node.play_once() or not node.p["loop"] or node.published == before:
            break
    node.finish()


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_tools replay`."""
    run_node(Replay, _spin, args)


if __name__ == "__main__":
    main()
