"""Foxglove bridge without a ROS graph: the served-topic table, rate limits, schemas, and a
round trip through the foxglove-sdk server and `ws_client` on a free localhost port."""

from __future__ import annotations

import time
from typing import Callable

import pytest

from harness import ROOT
from scalf_tools.bag.typesupport import TypeRegistry, share_dirs
from scalf_tools.foxglove.bridge_core import (LATCHED, BridgeConfig, BridgeCore, BridgeError,
                                              RateLimiter, bridge_qos, rate_key,
                                              read_config_file, read_stamp, stamp_offset)
from scalf_tools.foxglove.ws_client import FoxgloveClient

CONFIG = ROOT / "src" / "scalf_tools" / "config" / "foxglove_bridge.yaml"
MS = 1_000_000
TF = "tf2_msgs/msg/TFMessage"
TS = "geometry_msgs/msg/TransformStamped"

# The types of the served topics (docs/architecture.md §2; /robot_description and the tf
# topics are the usual ROS ones).
TOPIC_TYPES = {
    "/robot_description": "std_msgs/msg/String",
    "/tf": TF,
    "/tf_static": TF,
    "/joint_states": "sensor_msgs/msg/JointState",
    "/odom": "nav_msgs/msg/Odometry",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/gait_state": "scalf_msgs/msg/GaitState",
    "/torso_state": "scalf_msgs/msg/TorsoState",
    "/foot_contacts": "scalf_msgs/msg/FootContacts",
    "/force_distribution": "scalf_msgs/msg/ForceDistribution",
    "/torso_wrench": "geometry_msgs/msg/WrenchStamped",
    "/ground_truth/odom": "nav_msgs/msg/Odometry",
    "/clock": "rosgraph_msgs/msg/Clock",
}


@pytest.fixture(scope="module")
def reg() -> TypeRegistry:
    return TypeRegistry(dirs=[ROOT / "src", *share_dirs()])


def default_config(port: int = 0) -> BridgeConfig:
    p = read_config_file(CONFIG)
    return BridgeConfig(p["host"], port, {t: p["max_rate"].get(t, p["default_max_rate"])
                                          for t in p["topics"]})


def wait_until(cond: Callable[[], bool], timeout: float = 3.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "condition not met in time"
        time.sleep(0.005)


def tf_cdr(reg: TypeRegistry, stamp_ns: int, frames: list[tuple[str, float]]) -> bytes:
    """A serialized TFMessage (rosbags: tf2_msgs is not importable in the venv)."""
    reg.ensure(TF)
    T = reg.store.types
    sec, nsec = divmod(stamp_ns, 10**9)
    transforms = [T[TS](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=nsec), frame_id="odom"),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=-2.0, z=0.55),
            rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.6, w=0.8)))
        for child, x in frames]
    return bytes(reg.store.serialize_cdr(T[TF](transforms=transforms), TF))


def _refs(ftype: tuple) -> list[str]:
    """Message types a rosbags field type refers to (through arrays and sequences)."""
    kind, detail = ftype
    if kind.name == "NAME":
        return [detail]
    return _refs(detail[0]) if kind.name in ("ARRAY", "SEQUENCE") else []


# ------------------------------------------------------------------------------ config
def test_packaged_config_serves_the_default_topics() -> None:
    cfg = default_config()
    assert cfg.host == "127.0.0.1"
    assert read_config_file(CONFIG)["port"] == 8765
    assert cfg.topics == list(TOPIC_TYPES)
    for topic in LATCHED:
        assert cfg.rates[topic] == 0.0
    assert cfg.rates["/tf"] == cfg.rates["/joint_states"] == 50.0
    assert cfg.rates["/ground_truth/odom"] == 50.0  # the nested key
    assert rate_key("/ground_truth/odom") == "max_rate.ground_truth.odom"


@pytest.mark.parametrize("rates, match", [
    ({"/tf_static": 10.0}, "max_rate.tf_static must be 0"),
    ({"/tf": -1.0}, "max_rate.tf must be >= 0"),
    ({"/tf": float("nan")}, "max_rate.tf must be >= 0"),
    ({"tf": 1.0}, "not an absolute ROS topic name"),
    ({"/": 1.0}, "not an absolute ROS topic name"),
    ({"/a//b": 1.0}, "not an absolute ROS topic name"),
    ({"/a.b": 1.0}, "not an absolute ROS topic name"),
    ({}, "no topics"),
])
def test_bad_config_is_one_clear_error(rates: dict, match: str) -> None:
    with pytest.raises(BridgeError, match=match):
        BridgeConfig("127.0.0.1", 8765, rates)
    with pytest.raises(BridgeError, match="port must be 0-65535"):
        BridgeConfig("127.0.0.1", 70000, {"/tf": 1.0})


def test_subscription_qos() -> None:
    """Latched topics: transient local when every publisher offers it; the rest volatile."""
    tl, vol = ("reliable", "transient_local"), ("reliable", "volatile")
    assert bridge_qos("/robot_description", [tl]) == tl
    assert bridge_qos("/tf_static", [tl, vol]) == vol
    assert bridge_qos("/joint_states", [tl]) == vol
    assert bridge_qos("/tf", [("best_effort", "volatile"), vol]) == ("best_effort", "volatile")


# ------------------------------------------------------------------------- rate limits
def test_rate_limiter_holds_the_mean_rate() -> None:
    """500 Hz stamps for 2 s: 50 Hz serves exactly 100, 30 Hz 60, 0 Hz all 1000."""
    stamps = [k * 2 * MS for k in range(1000)]
    for rate, n in ((50.0, 100), (30.0, 60), (0.0, 1000)):
        lim = RateLimiter(rate)
        assert sum(lim.accept(t) for t in stamps) == n, rate


def test_rate_limiter_same_stamp_backwards_and_gaps() -> None:
    lim = RateLimiter(50.0)
    assert lim.accept(100 * MS)
    assert lim.accept(100 * MS)          # a second publisher of the same tick
    assert not lim.accept(102 * MS)
    assert not lim.accept(119 * MS)
    assert lim.accept(120 * MS)
    assert lim.accept(5 * MS)            # time went back (sim restarted): serve, restart
    assert not lim.accept(7 * MS)
    assert lim.accept(500 * MS)          # after a gap: the schedule starts again there
    assert not lim.accept(519 * MS)
    assert lim.accept(520 * MS)


# ----------------------------------------------------------------------------- schemas
def test_schema_of_every_served_topic(reg: TypeRegistry) -> None:
    """name pkg/msg/Type, encoding ros2msg, data a complete definition (rosbags parses it)."""
    from rosbags.typesys import get_types_from_msg

    from scalf_tools.foxglove.bridge_core import schema_of

    for topic, msgtype in TOPIC_TYPES.items():
        schema = schema_of(reg, msgtype)
        assert (schema.name, schema.encoding) == (msgtype, "ros2msg"), topic
        types = get_types_from_msg(schema.data.decode(), msgtype)
        refs = {ref for _, fields in types.values() for _, ftype in fields
                for ref in _refs(ftype)}
        assert msgtype in types and refs <= set(types), (topic, refs - set(types))


def test_stamp_offsets_and_reading(reg: TypeRegistry) -> None:
    from rclpy.serialization import serialize_message
    from geometry_msgs.msg import Twist, TwistStamped

    assert stamp_offset(reg, "scalf_msgs/msg/FootContacts") == 4
    assert stamp_offset(reg, "rosgraph_msgs/msg/Clock") == 4
    assert stamp_offset(reg, TF) == 8
    assert stamp_offset(reg, "geometry_msgs/msg/Twist") is None
    assert stamp_offset(reg, "std_msgs/msg/String") is None
    msg = TwistStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 4_000_000
    assert read_stamp(serialize_message(msg), 4) == 3_004_000_000
    assert read_stamp(serialize_message(Twist()), None) is None
    assert read_stamp(tf_cdr(reg, 7 * MS, [("base_link", 1.0)]), 8) == 7 * MS
    assert read_stamp(tf_cdr(reg, 7 * MS, []), 8) is None


# -------------------------------------------------------------------------- round trip
def test_round_trip_through_the_server(reg: TypeRegistry) -> None:
    """A TFMessage and a TransformStamped logged by the core reach a ws_client subscriber:
    schema name and encoding as advertised, payload the same CDR (deserializes to the same
    values), log time kept; the rate limit applies; a latched /tf_static logged before the
    client connected is handed to it when it subscribes."""
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import deserialize_message, serialize_message

    cfg = BridgeConfig("127.0.0.1", 0, {"/tf": 50.0, "/tf_static": 0.0, "/pose": 0.0})
    core = BridgeCore(cfg, reg)
    port = core.start()
    try:
        assert port > 0 and core.url == f"ws://127.0.0.1:{port}"
        core.add_topic("/tf", TF)
        core.add_topic("/tf_static", TF)
        core.add_topic("/pose", TS)
        static = tf_cdr(reg, 0, [("imu_link", 0.1)])
        assert core.offer("/tf_static", static, 11)       # before any client
        with FoxgloveClient(core.url) as client:
            chans = client.channels(timeout=0.0)
            assert client.server_info is not None
            got = client.receive("/tf_static", 1, timeout=3.0)
            assert [(m.schema_name, m.schema_encoding, m.payload, m.log_time)
                    for m in got] == [(TF, "ros2msg", static, 11)]
            chans = client.channels()
            assert chans["/tf"].encoding == "cdr" and chans["/tf"].schema_name == TF
            assert chans["/tf"].schema == reg.definition(TF)[0]

            client.subscribe("/tf")
            client.subscribe("/pose")
            wait_until(lambda: core.has_subscribers("/tf") and core.has_subscribers("/pose"))
            first = tf_cdr(reg, 100 * MS, [("base_link", 1.5)])
            other = tf_cdr(reg, 100 * MS, [("rf_foot", 0.3)])  # same tick, other publisher
            assert core.offer("/tf", first, 100 * MS)
            assert core.offer("/tf", other, 100 * MS)
            for k in range(1, 10):                              # 2 ms apart: limited
                assert not core.offer("/tf", tf_cdr(reg, (100 + 2 * k) * MS,
                                                    [("base_link", 9.0)]), 0)
            last = tf_cdr(reg, 120 * MS, [("base_link", 2.5)])
            assert core.offer("/tf", last, 120 * MS)
            got = client.receive("/tf", 3, timeout=3.0)
            assert [m.payload for m in got] == [first, other, last]
            assert [m.log_time for m in got] == [100 * MS, 100 * MS, 120 * MS]
            back = reg.store.deserialize_cdr(got[0].payload, TF).transforms[0]
            assert back.child_frame_id == "base_link"
            assert (back.transform.translation.x, back.transform.rotation.z) == (1.5, 0.6)

            ts = TransformStamped()
            ts.header.frame_id, ts.child_frame_id = "odom", "base_link"
            ts.header.stamp.sec = 12
            ts.transform.translation.x, ts.transform.rotation.w = 0.25, 1.0
            assert core.offer("/pose", serialize_message(ts), 12 * 10**9)
            (m,) = client.receive("/pose", 1, timeout=3.0)
            assert (m.schema_name, m.schema_encoding) == (TS, "ros2msg")
            assert deserialize_message(m.payload, TransformStamped) == ts
        assert core.topics["/tf"].served == 3 and core.topics["/tf"].dropped == 9
    finally:
        core.close()


def test_port_in_use_is_one_line_error(reg: TypeRegistry) -> None:
    first = BridgeCore(BridgeConfig("127.0.0.1", 0, {"/tf": 1.0}), reg)
    port = first.start()
    try:
        second = BridgeCore(BridgeConfig("127.0.0.1", port, {"/tf": 1.0}), reg)
        with pytest.raises(BridgeError, match=f"cannot listen on 127.0.0.1:{port}: .*in use"
                           ) as exc:
            second.start()
        assert "\n" not in str(exc.value)
    finally:
        first.close()


# ------------------------------------------------------------------------------ layout
LAYOUT = ROOT / "src" / "scalf_tools" / "config" / "foxglove_layout.json"
PANEL_TYPES = {"3D", "Plot", "StateTransitions", "RawMessages"}


def _leaves(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict) and node["direction"] in ("row", "column"), node
    assert 0 < node["splitPercentage"] < 100, node
    return _leaves(node["first"]) + _leaves(node["second"])


def _message_paths(config: dict) -> list[tuple[str, str]]:
    """(panel id, message path) of every topic or field the layout's panels read."""
    out = []
    for pid, cfg in config.items():
        kind = pid.split("!")[0]
        out += [(pid, p["value"]) for p in cfg.get("paths", [])]
        if kind == "RawMessages":
            out.append((pid, cfg["topicPath"]))
        if kind == "3D":
            out += [(pid, t) for t in cfg.get("topics", {})]
            out += [(pid, layer["topic"]) for layer in cfg.get("layers", {}).values()
                    if layer.get("sourceType") == "topic"]
    return out


def _resolve(types: dict, msgtype: str, fields: list[str]) -> str:
    """Walk `a.b[2].c` through parsed ros2msg definitions; return the leaf's base type."""
    import re

    kind, detail = "NAME", msgtype
    for part in fields:
        m = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part)
        assert m and kind == "NAME", f"{part!r} of {msgtype}: not a field of a message"
        ftypes = dict(types[detail][1])
        assert m[1] in ftypes, f"{detail} has no field {m[1]!r} ({sorted(ftypes)})"
        kind, detail = ftypes[m[1]][0].name, ftypes[m[1]][1]
        if m[2] is not None:
            assert kind in ("ARRAY", "SEQUENCE"), f"{detail}.{m[1]} is not an array"
            if kind == "ARRAY":
                assert int(m[2]) < detail[1], f"{m[1]}[{m[2]}] out of range {detail[1]}"
            kind, detail = detail[0][0].name, detail[0][1]
    return detail[0] if kind == "BASE" else detail


def test_layout_reads_only_served_topics_and_existing_fields(reg: TypeRegistry) -> None:
    """The layout parses; its panel tree holds every configured panel once; the 3D panel is
    in odom following base_link with the URDF from /robot_description; every topic it reads
    is served by the bridge, and every field path exists in the ros2msg definition the
    bridge advertises (parsed back with rosbags), ending in a number or bool where plotted."""
    import json

    from rosbags.typesys import get_types_from_msg

    doc = json.loads(LAYOUT.read_text(encoding="utf-8"))
    config = doc["configById"]
    assert sorted(_leaves(doc["layout"])) == sorted(config)
    assert {pid.split("!")[0] for pid in config} == PANEL_TYPES
    three_d = next(cfg for pid, cfg in config.items() if pid.startswith("3D!"))
    assert (three_d["fixedFrame"], three_d["followTf"]) == ("odom", "base_link")
    assert any(layer["layerId"] == "foxglove.Urdf" and layer["topic"] == "/robot_description"
               for layer in three_d["layers"].values())

    served = default_config().topics
    paths = _message_paths(config)
    assert len(paths) > 30
    plotted = {"/foot_contacts", "/force_distribution", "/gait_state", "/odom", "/cmd_vel"}
    assert plotted <= {p.split(".")[0] for _, p in paths}
    for pid, path in paths:
        topic, *fields = path.split(".")
        assert topic in served, f"{pid}: {topic} is not served by the bridge"
        msgtype = TOPIC_TYPES[topic]
        types = get_types_from_msg(reg.definition(msgtype)[0], msgtype)
        leaf = _resolve(types, msgtype, fields)
        if fields and not pid.startswith("RawMessages"):
            assert leaf in ("bool", "uint8", "uint32", "int32", "float64"), (pid, path, leaf)
