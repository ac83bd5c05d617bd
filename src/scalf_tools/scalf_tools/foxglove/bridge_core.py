"""The ROS-free part of the Foxglove bridge: served topics, schemas, rate limits, the server.

No rclpy. `BridgeCore` runs a Foxglove WebSocket server (foxglove-sdk) with one channel per
served topic: schema `pkg/msg/Type`, encoding `ros2msg`, data the ros2msg definition with
its dependencies (`TypeRegistry.definition`, as in the bags this project writes), message
encoding `cdr`. Messages are logged as the CDR bytes a raw rclpy subscription hands over,
4-byte encapsulation header included (what rosbag2 stores in MCAP and Foxglove decodes).

Rate limits: a topic serves at most `max_rate` messages per second of message time, by
the header stamp (types that start with a std_msgs/Header or builtin_interfaces/Time; for
tf2_msgs/TFMessage the first transform's), else by the log time. Every message with the same
stamp as the last one served is served too, so every publisher of one tick on /tf gets
through. Latched topics (`LATCHED`) are never limited; their last `LATCHED_KEEP` distinct
messages are logged again whenever a client subscribes (the SDK itself does not latch).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import foxglove
import yaml
from rosbags.typesys.base import Nodetype

from scalf_tools.bag.recorder_core import subscription_qos
from scalf_tools.bag.typesupport import TypeRegistry

LATCHED = frozenset({"/robot_description", "/tf_static"})
LATCHED_KEEP = 8  # distinct messages kept per latched topic for late subscribers
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
TIME_SOURCES = ("sim", "wall")
_STAMP_TYPES = ("std_msgs/msg/Header", "builtin_interfaces/msg/Time")


class BridgeError(ValueError):
    """A configuration the bridge cannot serve, or a server that cannot start (one line)."""


def rate_key(topic: str) -> str:
    """Parameter name of a topic's max rate: '/ground_truth/odom' -> max_rate.ground_truth.odom."""
    return "max_rate." + topic.strip("/").replace("/", ".")


def check_topic(topic: str) -> str:
    """`topic` if it is an absolute ROS topic name, else BridgeError."""
    parts = topic.split("/")
    if (parts[0] != "" or len(parts) < 2
            or not all(p.replace("_", "a").isalnum() for p in parts[1:])):
        raise BridgeError(f"topic {topic!r} is not an absolute ROS topic name")
    return topic


def read_config_file(path: str | Path) -> dict[str, Any]:
    """The `/**` ros__parameters of a bridge parameter file, with `max_rate` flattened to
    {topic: Hz} ('ground_truth: {odom: 50}' -> {'/ground_truth/odom': 50.0})."""
    try:
        doc = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
        params = dict(doc["/**"]["ros__parameters"])
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise BridgeError(f"bridge parameter file '{path}': {exc}".splitlines()[0]) from None

    def flat(prefix: str, node: Any) -> dict[str, float]:
        if not isinstance(node, dict):
            return {prefix: float(node)}
        out: dict[str, float] = {}
        for key, value in node.items():
            out.update(flat(f"{prefix}/{key}", value))
        return out

    try:
        params["max_rate"] = flat("", params.get("max_rate") or {})
    except (TypeError, ValueError) as exc:
        raise BridgeError(f"bridge parameter file '{path}': max_rate: {exc}") from None
    return params


@dataclass(frozen=True)
class BridgeConfig:
    """Where to listen and what to serve: {topic: max rate [Hz], 0 = every message}."""

    host: str
    port: int
    rates: dict[str, float]

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise BridgeError(f"port must be 0-65535, got {self.port}")
        if not self.rates:
            raise BridgeError("no topics to serve")
        for topic, rate in self.rates.items():
            check_topic(topic)
            if not rate >= 0.0:
                raise BridgeError(f"{rate_key(topic)} must be >= 0 Hz, got {rate}")
            if topic in LATCHED and rate != 0.0:
                raise BridgeError(f"{rate_key(topic)} must be 0: {topic} is latched, every "
                                  "message is served")

    @property
    def topics(self) -> list[str]:
        """Served topics in configuration order."""
        return list(self.rates)


class RateLimiter:
    """At most `max_rate` accepted times per second (0: all), drift-free; a time equal to the
    last accepted one is accepted too, and a time before it restarts the limiter."""

    def __init__(self, max_rate: float) -> None:
        self.period_ns = int(round(1e9 / max_rate)) if max_rate > 0 else 0
        self._due: int | None = None
        self._last: int | None = None

    def accept(self, t_ns: int) -> bool:
        """True if a message at time `t_ns` [ns] is to be served."""
        if not self.period_ns:
            return True
        if self._last is not None and self._due is not None:
            if t_ns == self._last:
                return True
            if self._last < t_ns < self._due:
                return False
        if (self._last is None or self._due is None or t_ns < self._last
                or t_ns - self._due >= self.period_ns):
            self._due = t_ns + self.period_ns  # first, back in time, or after a gap
        else:
            self._due += self.period_ns  # on schedule: the mean rate is max_rate
        self._last = t_ns
        return True


def bridge_qos(topic: str, offered: Iterable[tuple[str, str]]) -> tuple[str, str]:
    """(reliability, durability) of the bridge's subscription: the publishers' reliability;
    transient local only for a latched topic whose publishers all offer it (the latched
    sample), volatile otherwise (a live view needs no history)."""
    rel, dur = subscription_qos(offered)
    return rel, dur if topic in LATCHED else "volatile"


def stamp_offset(registry: TypeRegistry, msgtype: str) -> int | None:
    """Byte offset in the CDR message (encapsulation header included) of the stamp the rate
    limit uses: 4 for a type starting with a Header or Time, 8 for a sequence of those
    (TFMessage: the first transform's), else None."""
    name = registry.ensure(msgtype)
    fields = registry.store.fielddefs[name][1]
    if not fields:
        return None
    kind, detail = fields[0][1]
    if kind == Nodetype.NAME and detail in _STAMP_TYPES:
        return 4
    if kind == Nodetype.SEQUENCE and detail[0][0] == Nodetype.NAME:
        inner = registry.store.fielddefs[detail[0][1]][1]
        if inner and inner[0][1][0] == Nodetype.NAME and inner[0][1][1] in _STAMP_TYPES:
            return 8
    return None


def read_stamp(cdr: bytes, offset: int | None) -> int | None:
    """The stamp [ns] at `offset` of a CDR message (either endianness), or None."""
    if offset is None or len(cdr) < offset + 8:
        return None
    if offset == 8 and struct.unpack_from("<I" if cdr[1] == 1 else ">I", cdr, 4)[0] == 0:
        return None  # an empty sequence: no first element
    sec, nsec = struct.unpack_from("<iI" if cdr[1] == 1 else ">iI", cdr, offset)
    return sec * 1_000_000_000 + nsec


def schema_of(registry: TypeRegistry, msgtype: str) -> foxglove.Schema:
    """The Foxglove schema of a ROS 2 message type."""
    name = registry.ensure(msgtype)
    text, _ = registry.definition(name)
    return foxglove.Schema(name=name, encoding=SCHEMA_ENCODING, data=text.encode())


@dataclass
class _Served:
    msgtype: str
    channel: foxglove.Channel
    limiter: RateLimiter
    offset: int | None
    latched: tuple[tuple[bytes, int], ...] = ()
    served: int = 0
    dropped: int = 0


class BridgeCore:
    """The Foxglove WebSocket server and one channel per served topic."""

    def __init__(self, config: BridgeConfig, registry: TypeRegistry | None = None) -> None:
        self.config = config
        self.registry = registry or TypeRegistry()
        self.context = foxglove.Context()
        self.server: Any = None
        self.topics: dict[str, _Served] = {}

    def start(self, name: str = "scalf foxglove_bridge") -> int:
        """Start listening; return the port (the chosen one if the config says 0)."""
        try:
            self.server = foxglove.start_server(name=name, host=self.config.host,
                                                port=self.config.port, context=self.context,
                                                server_listener=self)
        except RuntimeError as exc:
            raise BridgeError(f"cannot listen on {self.config.host}:{self.config.port}: "
                              f"{str(exc).removeprefix('FoxgloveError: ')}") from None
        return int(self.server.port)

    @property
    def url(self) -> str:
        """ws://host:port of the running server."""
        return f"ws://{self.config.host}:{self.server.port}"

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Advertise a configured topic with its type (raises UnknownTypeError, BridgeError)."""
        if topic not in self.config.rates:
            raise BridgeError(f"{topic} is not a served topic")
        if topic in self.topics:
            raise BridgeError(f"{topic} is advertised already")
        channel = foxglove.Channel(topic, schema=schema_of(self.registry, msgtype),
                                   message_encoding=MESSAGE_ENCODING, context=self.context)
        self.topics[topic] = _Served(self.registry.ensure(msgtype), channel,
                                     RateLimiter(self.config.rates[topic]),
                                     stamp_offset(self.registry, msgtype))

    def offer(self, topic: str, cdr: bytes, log_time_ns: int) -> bool:
        """Serve one CDR message of an advertised topic unless its rate limit drops it."""
        s = self.topics[topic]
        stamp = read_stamp(cdr, s.offset)
        if not s.limiter.accept(log_time_ns if stamp is None else stamp):
            s.dropped += 1
            return False
        if topic in LATCHED:
            kept = tuple(m for m in s.latched if m[0] != cdr)[-(LATCHED_KEEP - 1):]
            s.latched = kept + ((bytes(cdr), int(log_time_ns)),)
        s.served += 1
        if s.channel.has_sinks():
            s.channel.log(bytes(cdr), log_time=int(log_time_ns))
        return True

    def has_subscribers(self, topic: str) -> bool:
        """True if a client is subscribed to an advertised topic."""
        return topic in self.topics and self.topics[topic].channel.has_sinks()

    # foxglove ServerListener (called on the server's thread)
    def on_subscribe(self, client: Any, channel: Any) -> None:
        """Hand a latched topic's kept messages to the new subscriber (the clients
        subscribed before get them again; for latched data that is harmless)."""
        s = self.topics.get(channel.topic)
        if s is not None:
            for cdr, log_time in s.latched:
                s.channel.log(cdr, log_time=log_time)

    def close(self) -> None:
        """Stop the server and close the channels."""
        for s in self.topics.values():
            s.channel.close()
        if self.server is not None:
            self.server.stop()
            self.server = None
