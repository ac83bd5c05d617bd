"""Recorder node: every selected topic, as serialized CDR, into a rosbag2 MCAP bag.

`ros2 run scalf_tools record --ros-args -p output:=bags/run1 [-p topics:="[/imu,/odom]"]
[-p regex:='^/ground_truth'] [-p exclude:='^/rosout$']` (or `scripts/record.sh OUT_DIR
[topics...]`). Neither `topics` nor `regex`: all topics. The graph is polled every
`discovery_period` s, so topics that appear later are recorded from then on.

- Subscriptions are raw (no deserialization) and match the publishers' QoS: reliable if all
  publishers are reliable, transient local if all are (`recorder_core.subscription_qos`),
  keep-last `queue_depth` deep. Their offered QoS profiles go into the bag.
- Timestamps: sim time at publication (`recorder_core.SimTimeStamper`, from /clock);
  `time_source:=wall` uses the publishers' wall-clock source timestamps instead.
- The node drains its subscriptions in its own wait-set loop (not an executor): about a
  third of the CPU per message of rclpy's SingleThreadedExecutor, and it receives the
  message info (source timestamp, publication sequence number) the bag keeps. Gaps in a
  single publisher's sequence numbers are counted as lost messages and reported.
- Chunks reach the file when full (`chunk_size`) and at least every `flush_period` s;
  metadata.yaml is rewritten then, so a crash loses at most the open chunk.
- SIGINT / SIGTERM: stop subscribing, drain what DDS has already delivered, write the
  summary and metadata.yaml, exit 0.
- Topics: `~/topics` (e.g. /record/topics; diagnostic_msgs/DiagnosticStatus, transient
  local, on change; not recorded): each followed topic and its state, subscribed, matched
  or receiving (`recorder_status`). The scenario runner waits on it; the log says the same.
- Progress: `~/progress` (rosgraph_msgs/Clock, e.g. /record/progress; not recorded) carries
  the newest /clock the recorder has taken. A passive subscriber that the OS starves for
  longer than the publishers' history (sim: depth 100 = 200 ms at 500 Hz, other nodes 10)
  loses messages (docs/recording.md); a test can bound the recorder's lag by waiting on it.
"""

from __future__ import annotations

import signal
import struct
import sys
import time
from dataclasses import dataclass
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from scalf_description.ros_params import ConfigError, P, bounded_cleanup, declare_all
from scalf_tools.bag import BagError, BagWriter, make_qos
from scalf_tools.msg_utils import msg_class
from scalf_tools.node_utils import declare_string_array
from scalf_tools.bag.recorder_core import (LossCounter, SimTimeStamper, Stamped, TopicFilter,
                                       subscription_qos)
from scalf_tools.bag.recorder_status import state_of
from scalf_tools.bag.typesupport import TypeRegistry, UnknownTypeError

PARAMS = [
    P("output", "", "bag directory to create (must not exist) [path]", read_only=True),
    P("regex", "", "record topics matching this regex (with `topics`: either) [-]",
      read_only=True),
    P("exclude", "", "never record topics matching this regex [-]", read_only=True),
    P("include_hidden", False, "also record hidden topics (a name part starting with _)",
      read_only=True),
    P("discovery_period", 0.2, "graph poll period for new topics [s wall]", 0.01, 10.0),
    P("queue_depth", 5000, "keep-last depth of every subscription [messages]", 1, 1_000_000,
      read_only=True),
    P("chunk_size", 1 << 20, "MCAP chunk size [bytes]", 1024, 1 << 30, read_only=True),
    # each chunk keeps an entry of the MCAP writer's summary index in memory until the bag
    # is closed: the period bounds the loss at a crash, a longer one the memory
    # (docs/recording.md)
    P("flush_period", 5.0, "write the open chunk and metadata.yaml at least this often "
      "[s wall]", 0.05, 3600.0),
    P("compression", "lz4", "chunk compression: none, lz4 (zstd if zstandard is installed)",
      read_only=True),
    P("fsync", False, "fsync the file at every flush (survives power loss, slower)",
      read_only=True),
    P("time_source", "sim", "message timestamps: sim (/clock) or wall", read_only=True),
    P("clock_hold", 2.0, "longest wait for the /clock published after a message [s wall]",
      0.0, 60.0),
    P("drain_time", 0.3, "on SIGINT/SIGTERM, keep draining until this long without a "
      "message [s wall]", 0.0, 10.0),
]

def clock_ns(cdr: bytes) -> int:
    """Sim time [ns] of a serialized rosgraph_msgs/Clock (CDR, either endianness)."""
    fmt = "<iI" if cdr[1] == 1 else ">iI"
    sec, nsec = struct.unpack_from(fmt, cdr, 4)
    return sec * 1_000_000_000 + nsec


def qos_names(profile: QoSProfile) -> tuple[str, str]:
    """(reliability, durability) of a QoS profile as lower-case names (`subscription_qos`)."""
    return (ReliabilityPolicy(profile.reliability).name.lower(),
            DurabilityPolicy(profile.durability).name.lower())


def _bag_qos(profile: QoSProfile) -> Any:
    """A publisher's offered profile as a rosbags Qos."""
    return make_qos(ReliabilityPolicy(profile.reliability).name,
                    DurabilityPolicy(profile.durability).name,
                    HistoryPolicy(profile.history).name, profile.depth,
                    profile.deadline.nanoseconds, profile.lifespan.nanoseconds,
                    LivelinessPolicy(profile.liveliness).name,
                    profile.liveliness_lease_duration.nanoseconds)


@dataclass
class _Sub:
    topic: str
    msgtype: str
    sub: Any
    qos: tuple[str, str]
    record: bool
    offered: list[Any]
    publishers: int
    registered: bool = False
    matched: bool = False
    received: bool = False
    count: int = 0


class Recorder(Node):
    """Subscribes raw to the selected topics and writes them to a bag."""

    def __init__(self) -> None:
        super().__init__("record")
        self.p = declare_all(self, PARAMS)
        topics = declare_string_array(self, "topics", "topics to record (with `regex`: "
                                      "either); none: all")
        if not self.p["output"]:
            raise ConfigError("parameter 'output' (the bag directory to create) is required")
        if self.p["time_source"] not in ("sim", "wall"):
            raise ConfigError(f"parameter 'time_source' must be sim or wall, got "
                              f"'{self.p['time_source']}'")
        try:
            self.filter = TopicFilter(list(topics or []), self.p["regex"], self.p["exclude"],
                                      self.p["include_hidden"])
        except ValueError as exc:
            raise ConfigError(f"parameter 'regex' or 'exclude': {exc}") from None
        self.types = TypeRegistry()
        try:
            self.writer = BagWriter(self.p["output"], self.p["chunk_size"],
                                    self.p["compression"], self.p["fsync"], custom_data={
                                        "scalf.log_time": "sim time (/clock) at publication"
                                        if self.p["time_source"] == "sim" else
                                        "publisher wall clock (DDS source timestamp)",
                                        "scalf.publish_time": "publisher wall clock (DDS "
                                        "source timestamp), ns since the Unix epoch",
                                        "scalf.recorder": "scalf_tools record"})
        except BagError as exc:
            raise ConfigError(f"parameter 'output': {exc}") from None
        self.subs: dict[str, _Sub] = {}
        self.stamper = SimTimeStamper(int(self.p["clock_hold"] * 1e9))
        self.loss = LossCounter()
        self.warned: set[str] = set()
        self.stop_requested = False
        self._ws = None
        self._ws_dirty = True
        self._next_poll = 0.0
        self._last_flush = time.monotonic()
        self._unflushed = 0
        self.t_start = time.monotonic()
        self.t_first_msg: float | None = None
        self.t_last_msg = 0.0
        self._progress_msg = Clock()
        self._progress_ns = -1
        self._pub_progress = self.create_publisher(
            Clock, "~/progress", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.progress_topic = self._pub_progress.topic_name
        self._pub_topics = self.create_publisher(DiagnosticStatus, "~/topics", QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._topics_dirty = True
        what = ("all topics" if not self.filter.topics and not self.p["regex"] else
                f"topics {self.filter.topics} regex {self.p['regex']!r}")
        if self.p["exclude"]:
            what += f", excluding {self.p['exclude']!r}"
        self.get_logger().info(f"recording to {self.writer.path} ({what}); timestamps: "
                               f"{self.p['time_source']} time")

    # ---------------------------------------------------------------------------- graph
    def poll_graph(self) -> None:
        """Subscribe to new matching topics; follow QoS changes of known ones; say when a
        subscription first matched a publisher ("matched T": the subscription knows the
        publisher; the publisher may take a little longer to send to it) and when its first
        message arrived ("receiving T": data flows; scripts can wait for that line)."""
        for s in self.subs.values():
            if not s.matched and s.sub.get_publisher_count() > 0:
                s.matched = self._topics_dirty = True
                self.get_logger().info(f"matched {s.topic}")
        for name, types in self.get_topic_names_and_types():
            if name in (self.progress_topic, self._pub_topics.topic_name):
                continue
            record = self.filter.matches(name)
            needed = record or (name == "/clock" and self.p["time_source"] == "sim")
            if not needed:
                continue
            if len(types) != 1:
                self._warn_once(f"types:{name}", f"{name} has several types {types}: skipped")
                continue
            pubs = self.get_publishers_info_by_topic(name)
            qos = subscription_qos(qos_names(i.qos_profile) for i in pubs)
            known = self.subs.get(name)
            if known is not None:
                known.publishers = len(pubs)
                if not known.registered:
                    known.offered = [_bag_qos(i.qos_profile) for i in pubs]
                if pubs and known.qos != qos:
                    self.get_logger().warning(
                        f"{name}: publishers now offer {qos}; re-subscribing (was {known.qos})")
                    self._take_all(known)
                    self.destroy_subscription(known.sub)
                    known.sub = self._subscribe(name, known.msgtype, qos)
                    known.qos = qos
                    self._ws_dirty = True
                continue
            if not pubs:
                # Only subscribers so far (a controller discovered before the publisher):
                # nothing to record yet, and no offered QoS to copy into the bag; the next
                # graph poll subscribes once a publisher shows up.
                continue
            msgtype = types[0]
            try:
                if record:
                    self.types.ensure(msgtype)
                    self._check_hash(name, msgtype, pubs)
                sub = self._subscribe(name, msgtype, qos)
            except (ValueError, UnknownTypeError) as exc:
                self._warn_once(f"type:{name}", f"{name} [{msgtype}] not recorded: {exc}")
                continue
            self.subs[name] = _Sub(name, msgtype, sub, qos, record,
                                   [_bag_qos(i.qos_profile) for i in pubs], len(pubs))
            self._ws_dirty = self._topics_dirty = True
            self.get_logger().info(f"subscribed {name} [{msgtype}] {qos[0]} {qos[1]}"
                                   f"{'' if record else ' (for timestamps only)'}")

    def _subscribe(self, name: str, msgtype: str, qos: tuple[str, str]) -> Any:
        profile = QoSProfile(depth=self.p["queue_depth"],
                             reliability=ReliabilityPolicy[qos[0].upper()],
                             durability=DurabilityPolicy[qos[1].upper()])
        return self.create_subscription(msg_class(msgtype), name, lambda *_: None, profile,
                                        raw=True)

    def _check_hash(self, name: str, msgtype: str, pubs: list[Any]) -> None:
        _, mine = self.types.definition(msgtype)
        for info in pubs:
            theirs = str(info.topic_type_hash)
            if theirs.startswith("RIHS01_") and theirs != mine:
                self._warn_once(f"hash:{name}", f"{name}: the publisher's type hash {theirs} "
                                f"differs from the installed definition's {mine} "
                                f"({self.types.source.get(msgtype, '?')})")

    # ---------------------------------------------------------------------------- data
    def _wait_set(self) -> Any:
        if self._ws_dirty or self._ws is None:
            self._ws = _rclpy.WaitSet(len(self.subs), 0, 0, 0, 0, 0, self.context.handle)
            self._ws_dirty = False
        self._ws.clear_entities()
        for s in self.subs.values():
            self._ws.add_subscription(s.sub.handle)
        return self._ws

    def spin_once(self, timeout: float) -> int:
        """Wait for data (at most `timeout` s), take everything queued; return the count."""
        if self.subs:
            self._wait_set().wait(int(timeout * 1e9))
        else:
            time.sleep(timeout)
        n = 0
        before = self._progress_ns
        for s in list(self.subs.values()):
            n += self._take_all(s)
        self._write(self.stamper.poll(time.monotonic_ns()))
        if self._progress_ns > before:
            self._progress_msg.clock.sec, self._progress_msg.clock.nanosec = divmod(
                self._progress_ns, 1_000_000_000)
            self._pub_progress.publish(self._progress_msg)
        if self._topics_dirty:
            self._publish_topics()
        return n

    def _publish_topics(self) -> None:
        self._topics_dirty = False
        msg = DiagnosticStatus(name=self.get_fully_qualified_name(),
                               message=f"recording to {self.writer.path}")
        msg.values = [KeyValue(key=s.topic, value=state_of(s.matched, s.received))
                      for s in self.subs.values()]
        self._pub_topics.publish(msg)

    def _take_all(self, s: _Sub) -> int:
        n = 0
        handle = s.sub.handle
        while True:
            got = handle.take_message(s.sub.msg_type, True)
            if got is None:
                return n
            data, info = got
            n += 1
            self.t_last_msg = time.monotonic()
            if self.t_first_msg is None:
                self.t_first_msg = self.t_last_msg
            if not s.received:
                s.received = self._topics_dirty = True
                self.get_logger().info(f"receiving {s.topic}")
            now = time.monotonic_ns()
            src = info.get("source_timestamp") or time.time_ns()
            seq = info.get("publication_sequence_number")
            item = (s, data, src, seq)
            if s.topic == "/clock" and self.p["time_source"] == "sim":
                try:
                    sim = clock_ns(data)
                except (struct.error, IndexError):
                    self._warn_once("clock", "a /clock message could not be parsed: ignored")
                    continue
                ready = self.stamper.add_clock(sim, src, now, item if s.record else None)
                self._progress_ns = max(self._progress_ns, sim)
            elif self.p["time_source"] == "sim":
                ready = self.stamper.add(item, src, now)
            else:
                ready = self._wall([item])
            self._write(ready)

    @staticmethod
    def _wall(items: list[tuple]) -> list[Stamped]:
        return [Stamped(it[2], it[2], it) for it in items]

    def _write(self, ready: list[Any]) -> None:
        for st in ready:
            s, data, src, seq = st.item
            if not s.record:
                continue
            if not s.registered:
                text, rihs = self.types.definition(s.msgtype)
                self.writer.add_topic(s.topic, s.msgtype, text, rihs, s.offered)
                s.registered = True
            gap = self.loss.see(s.topic, seq, s.publishers)
            if gap:
                self._warn_once(f"lost:{s.topic}", f"{s.topic}: {gap} message(s) missed "
                                "(publication sequence gap); further gaps are only counted")
            self.writer.write(s.topic, st.stamp_ns, data, src, seq or 0)
            s.count += 1
            self._unflushed += 1

    def periodic(self) -> None:
        """Graph poll and time-based flush."""
        now = time.monotonic()
        if now >= self._next_poll:
            self.poll_graph()
            self._next_poll = now + self.p["discovery_period"]
        if self._unflushed and now - self._last_flush >= self.p["flush_period"]:
            self.writer.flush()
            self._unflushed = 0
            self._last_flush = now

    def finish(self) -> None:
        """Drain what DDS already delivered, release held messages, close the bag."""
        quiet, t_end = time.monotonic(), time.monotonic() + 10.0
        while time.monotonic() - quiet < self.p["drain_time"] and time.monotonic() < t_end:
            if self.spin_once(0.02):
                quiet = time.monotonic()
        self._write(self.stamper.flush())
        self.writer.close()
        wall = (self.t_last_msg - self.t_first_msg) if self.t_first_msg else 0.0  # receipt
        n = self.writer.message_count
        mb = self.writer.bytes_written / 1e6
        span = (self.writer.end_ns - (self.writer.start_ns or 0)) * 1e-9
        rate = f"{n / wall:.0f} msg/s" if wall > 0 else "-"
        lost = self.loss.total
        print(f"[record] closed {self.writer.path}: {n} messages on {len(self.writer.topics)} "
              f"topics, {mb:.2f} MB, {span:.3f} s of bag time, {wall:.2f} s wall ({rate}); "
              f"lost (sequence gaps): {lost}"
              + (f" {self.loss.lost}" if lost else ""), flush=True)
        for t in sorted(self.writer.topics.values(), key=lambda t: t.name):
            print(f"[record]   {t.name}: {t.count}", flush=True)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self.warned:
            self.warned.add(key)
            self.get_logger().warning(text)


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_tools record`."""
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - bad --ros-args
        print(f"[FATAL] could not start: {exc}".splitlines()[0], file=sys.stderr)
        sys.exit(2)
    stop = {"sig": None}

    def on_signal(signum: int, _frame: Any) -> None:
        stop["sig"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = None
    code = 0
    try:
        node = Recorder()
        while stop["sig"] is None:
            node.spin_once(0.05)
            node.periodic()
        node.get_logger().info(f"{signal.Signals(stop['sig']).name}: finishing the bag")
    except ConfigError as exc:
        print(f"[FATAL] {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.finish()
        with bounded_cleanup():  # the bag is closed: only rmw's clean-up is left
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    sys.exit(code)


if __name__ == "__main__":
    main()
