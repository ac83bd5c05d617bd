"""Foxglove bridge node: the configured topics of the running graph, live, to the Foxglove app.

`ros2 run scalf_tools foxglove_bridge [--ros-args -p port:=8765 -p host:=127.0.0.1]` (or
`scripts/foxglove_bridge.sh`, `scripts/bringup.sh --foxglove`); then open ws://127.0.0.1:8765
in Foxglove with the layout config/foxglove_layout.json (docs/foxglove.md).

- Parameters: config/foxglove_bridge.yaml (installed; its values are also the defaults):
  host, port, time_source, topics and max_rate.<topic> (`bridge_core`).
- Every configured topic that has a publisher gets a raw subscription (CDR bytes, no
  deserialization) with the publishers' reliability, transient local for the latched
  /robot_description and /tf_static (`bridge_core.bridge_qos`); the graph is polled every
  `discovery_period` s, so topics that appear later are served from then on.
- Log time of each message: the newest /clock taken (time_source sim; 0 before the first)
  or the time the message was received (wall).
- Like the recorder, the node drains its subscriptions in its own wait-set loop (no
  executor). A port in use (or any server start failure) is one line and exit status 2.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from scalf_description.ros_params import STOP, ConfigError, P, declare_all, run_node, share_file
from scalf_tools.bag.record_node import qos_names
from scalf_tools.bag.typesupport import UnknownTypeError
from scalf_tools.foxglove.bridge_core import (TIME_SOURCES, BridgeConfig, BridgeCore,
                                              BridgeError, bridge_qos, check_topic,
                                              rate_key, read_config_file, read_stamp)
from scalf_tools.msg_utils import msg_class

CLOCK = "/clock"
_FILE_KEYS = ("host", "port", "time_source", "discovery_period", "queue_depth",
              "default_max_rate", "topics")


@dataclass
class _Sub:
    topic: str
    msgtype: str
    sub: Any
    qos: tuple[str, str]
    served: bool
    received: bool = False


class FoxgloveBridge(Node):
    """Raw subscriptions of the configured topics, logged to the Foxglove server."""

    def __init__(self) -> None:
        super().__init__("foxglove_bridge")
        path = share_file("scalf_tools", "config/foxglove_bridge.yaml")
        try:
            d = read_config_file(path)
            missing = [k for k in _FILE_KEYS if k not in d]
        except BridgeError as exc:
            raise ConfigError(str(exc)) from None
        if missing:
            raise ConfigError(f"bridge parameter file '{path}': no {', '.join(missing)}")
        self.p = declare_all(self, [
            P("host", str(d["host"]), "interface to listen on (0.0.0.0: every one) [-]",
              read_only=True),
            P("port", int(d["port"]), "WebSocket port, 0 = any free one [-]", 0, 65535,
              read_only=True),
            P("time_source", str(d["time_source"]), "message log time: sim (newest /clock) "
              "or wall (receipt) [-]", read_only=True),
            P("discovery_period", float(d["discovery_period"]), "graph poll period [s wall]",
              0.01, 60.0),
            P("queue_depth", int(d["queue_depth"]), "keep-last depth of every subscription "
              "[messages]", 1, 100_000, read_only=True),
            P("default_max_rate", float(d["default_max_rate"]), "max_rate of a topic "
              "without its own entry [Hz]", 0.0, 100_000.0, read_only=True),
            P("topics", [str(t) for t in d["topics"]], "topics to serve [-]", read_only=True),
        ])
        try:
            for t in self.p["topics"]:
                check_topic(t)  # before its max_rate parameter is named after it
        except BridgeError as exc:
            raise ConfigError(f"parameter 'topics': {exc}") from None
        if self.p["time_source"] not in TIME_SOURCES:
            raise ConfigError(f"parameter 'time_source' must be sim or wall, got "
                              f"'{self.p['time_source']}'")
        rates = declare_all(self, [
            P(rate_key(t), float(d["max_rate"].get(t, self.p["default_max_rate"])),
              f"most messages per second of message time served on {t}, 0 = all [Hz]",
              0.0, 100_000.0, read_only=True) for t in self.p["topics"]])
        try:
            config = BridgeConfig(self.p["host"], self.p["port"],
                                  {t: rates[rate_key(t)] for t in self.p["topics"]})
            self.core = BridgeCore(config)
            port = self.core.start()
        except BridgeError as exc:
            raise ConfigError(f"parameter 'port' or 'host': {exc}" if "listen" in str(exc)
                              else f"parameters of node 'foxglove_bridge': {exc}") from None
        self.subs: dict[str, _Sub] = {}
        self.warned: set[str] = set()
        self.clock = 0
        self._ws: Any = None
        self._ws_dirty = True
        self._next_poll = 0.0
        self.get_logger().info(
            f"serving ws://{config.host}:{port} ({len(config.topics)} topics when they "
            f"appear; log time: {self.p['time_source']})")

    # ---------------------------------------------------------------------------- graph
    def poll_graph(self) -> None:
        """Subscribe to configured topics that have publishers; follow QoS changes."""
        wanted = set(self.core.config.topics)
        if self.p["time_source"] == "sim":
            wanted.add(CLOCK)
        for name, types in self.get_topic_names_and_types():
            if name not in wanted:
                continue
            if len(types) != 1:
                self._warn_once(f"types:{name}", f"{name} has several types {types}: skipped")
                continue
            pubs = self.get_publishers_info_by_topic(name)
            if not pubs:
                continue  # only subscribers so far: no QoS to match yet
            qos = bridge_qos(name, (qos_names(i.qos_profile) for i in pubs))
            known = self.subs.get(name)
            if known is not None:
                if known.qos != qos:
                    self.get_logger().info(f"{name}: publishers now offer {qos}; "
                                           f"re-subscribing (was {known.qos})")
                    self.destroy_subscription(known.sub)
                    known.sub, known.qos = self._subscribe(name, known.msgtype, qos), qos
                    self._ws_dirty = True
                continue
            self._add(name, types[0], qos)

    def _add(self, name: str, msgtype: str, qos: tuple[str, str]) -> None:
        served = name in self.core.config.rates
        try:
            msg_class(msgtype)  # importable, before the channel is advertised
            if served:
                self.core.add_topic(name, msgtype)
            sub = self._subscribe(name, msgtype, qos)
        except (ValueError, UnknownTypeError) as exc:
            self._warn_once(f"type:{name}", f"{name} [{msgtype}] not served: {exc}")
            return
        self.subs[name] = _Sub(name, msgtype, sub, qos, served)
        self._ws_dirty = True
        rate = self.core.config.rates.get(name, 0.0)
        self.get_logger().info(
            f"subscribed {name} [{msgtype}] {qos[0]} {qos[1]}, "
            + (("every message" if not rate else f"at most {rate:g} Hz") if served
               else "for the log time only"))

    def _subscribe(self, name: str, msgtype: str, qos: tuple[str, str]) -> Any:
        profile = QoSProfile(depth=self.p["queue_depth"],
                             reliability=ReliabilityPolicy[qos[0].upper()],
                             durability=DurabilityPolicy[qos[1].upper()])
        return self.create_subscription(msg_class(msgtype), name, lambda *_: None, profile,
                                        raw=True)

    # ---------------------------------------------------------------------------- data
    def spin_once(self, timeout: float) -> int:
        """Wait for data (at most `timeout` s), serve everything queued; return the count."""
        if not self.subs:
            STOP.wait(timeout)
            return 0
        if self._ws_dirty or self._ws is None:
            self._ws = _rclpy.WaitSet(len(self.subs), 0, 0, 0, 0, 0, self.context.handle)
            self._ws_dirty = False
        self._ws.clear_entities()
        for s in self.subs.values():
            self._ws.add_subscription(s.sub.handle)
        self._ws.wait(int(timeout * 1e9))
        n = 0
        clock = self.subs.get(CLOCK)  # first: the log time of the rest of this round
        for s in ([clock] if clock else []) + [s for s in self.subs.values() if s is not clock]:
            n += self._take_all(s)
        return n

    def _take_all(self, s: _Sub) -> int:
        n = 0
        sim = self.p["time_source"] == "sim"
        while True:
            got = s.sub.handle.take_message(s.sub.msg_type, True)
            if got is None:
                return n
            data, info = got
            n += 1
            if not s.received:
                s.received = True
                self.get_logger().info(f"receiving {s.topic}")
            if s.topic == CLOCK and sim:
                stamp = read_stamp(data, 4)  # rosgraph_msgs/Clock: the Time at offset 4
                if stamp is None:
                    self._warn_once("clock", "a /clock message could not be parsed: ignored")
                else:
                    self.clock = stamp
            if s.served:
                log_time = self.clock if sim else (info.get("received_timestamp")
                                                   or time.time_ns())
                self.core.offer(s.topic, data, log_time)

    def periodic(self) -> None:
        """Graph poll every `discovery_period`."""
        now = time.monotonic()
        if now >= self._next_poll:
            self.poll_graph()
            self._next_poll = now + self.p["discovery_period"]

    def destroy_node(self) -> None:
        """Stop the server, then the node."""
        if getattr(self, "core", None) is not None:
            self.core.close()
        super().destroy_node()

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self.warned:
            self.warned.add(key)
            self.get_logger().warning(text)


def _spin(node: FoxgloveBridge) -> None:
    while node.context.ok() and not STOP.is_set():
        node.spin_once(0.05)
        node.periodic()


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_tools foxglove_bridge`."""
    run_node(FoxgloveBridge, _spin, args)


if __name__ == "__main__":
    main()
