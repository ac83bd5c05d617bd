"""Bag writing/reading (`scalf_tools.bag`) and the pure recorder/replay cores."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from harness import ROOT
from scalf_tools.bag import BagWriter, RosbagsBag, SalvagedBag, make_qos, open_bag
from scalf_tools.bag.recorder_core import (LossCounter, SimTimeStamper, TopicFilter,
                                       subscription_qos)
from scalf_tools.bag.replay_core import Timing, publisher_qos, select_topics
from scalf_tools.bag.typesupport import TypeRegistry, share_dirs

FC = "scalf_msgs/msg/FootContacts"
MS = 1_000_000


@pytest.fixture(scope="module")
def reg() -> TypeRegistry:
    return TypeRegistry(dirs=[ROOT / "src", *share_dirs()])


def _fc(reg: TypeRegistry, k: int) -> bytes:
    T = reg.store.types
    msg = T[FC](header=T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=k * 2 * MS), frame_id="odom"),
        contact=np.array([True, False, True, False]),
        force=[T["geometry_msgs/msg/Vector3"](x=1.0, y=2.0, z=float(k)) for _ in range(4)])
    return bytes(reg.store.serialize_cdr(msg, FC))


def _bag(reg: TypeRegistry, path: Path, n: int, flush_every: int = 0, close: bool = True,
         chunk_size: int = 1 << 20, compression: str = "lz4") -> BagWriter:
    w = BagWriter(path, chunk_size=chunk_size, compression=compression)
    w.add_topic("/foot_contacts", FC, *reg.definition(FC),
                [make_qos("reliable", "transient_local")])
    for k in range(n):
        w.write("/foot_contacts", k * 2 * MS, _fc(reg, k), publish_time=10**18 + k,
                sequence=k + 1)
        if flush_every and (k + 1) % flush_every == 0:
            w.flush()
    if close:
        w.close()
    return w


def test_bag_round_trip_through_rosbags(reg: TypeRegistry, tmp_path: Path) -> None:
    """rosbags reads our bag: custom type from the embedded definition, QoS, counts; the
    MCAP publish_time and sequence survive."""
    from rosbags.highlevel import AnyReader

    _bag(reg, tmp_path / "b", 300, chunk_size=4096)
    with AnyReader([tmp_path / "b"]) as r:
        (conn,) = r.connections
        assert conn.msgtype == FC and "MSG: geometry_msgs/Vector3" in conn.msgdef.data
        assert conn.ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
        msgs = [r.deserialize(raw, conn.msgtype) for _, _, raw in r.messages()]
    assert [m.force[2].z for m in msgs] == list(range(300))
    meta = (tmp_path / "b" / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in meta and "message_count: 300" in meta
    assert "scalf.bag_closed: 'true'" in meta
    with open_bag(tmp_path / "b") as bag:
        assert isinstance(bag, RosbagsBag)
        raw = list(bag.raw_messages("/foot_contacts"))
    assert [m.sequence for m in raw] == list(range(1, 301))
    assert [m.publish_time for m in raw] == [10**18 + k for k in range(300)]


def test_metadata_is_the_text_pyyaml_writes(reg: TypeRegistry, tmp_path: Path) -> None:
    """metadata.yaml is written with libyaml's dumper (speed): the same text as
    yaml.safe_dump of the same data, which rosbag2 and rosbags read."""
    import yaml

    w = _bag(reg, tmp_path / "b", 10)
    text = (tmp_path / "b" / "metadata.yaml").read_text()
    assert text == yaml.safe_dump(yaml.safe_load(text), sort_keys=False)
    assert text == yaml.safe_dump(w._metadata(), sort_keys=False)


def test_raw_messages_of_several_topics_in_one_pass(reg: TypeRegistry, tmp_path: Path) -> None:
    """raw_messages([a, b]) gives each topic's messages as raw_messages(a) does, with their
    topic names, from a closed bag and from a salvaged one (no close)."""
    for close in (True, False):
        w = BagWriter(tmp_path / f"b{close}", chunk_size=2048)
        for topic in ("/a", "/b", "/c"):
            w.add_topic(topic, FC, *reg.definition(FC), [make_qos("reliable", "volatile")])
        for k in range(120):
            w.write(("/a", "/b", "/c")[k % 3], k * MS, _fc(reg, k), publish_time=10**18 + k,
                    sequence=k + 1)
        if close:
            w.close()
        else:
            w.flush()   # a crash: no summary, the bag is salvaged
        with open_bag(tmp_path / f"b{close}", quiet=True) as bag:
            assert isinstance(bag, RosbagsBag if close else SalvagedBag)
            both = list(bag.raw_messages(["/a", "/c"]))
            one = {t: list(bag.raw_messages(t)) for t in ("/a", "/c")}
        assert len(both) == 80 and {m.topic for m in both} == {"/a", "/c"}
        for t in ("/a", "/c"):
            assert [(m.sequence, m.data) for m in both if m.topic == t] == \
                [(m.sequence, m.data) for m in one[t]]
            assert all(m.topic == t and m.msgtype == FC for m in one[t])


def test_crash_loses_only_the_open_chunk(reg: TypeRegistry, tmp_path: Path) -> None:
    """No close (a crash): metadata.yaml of the last flush exists; everything flushed is
    read back, nothing of the open chunk; rosbags alone refuses the file."""
    w = _bag(reg, tmp_path / "b", 250, flush_every=100, close=False)
    assert w.message_count == 250
    meta = (tmp_path / "b" / "metadata.yaml").read_text()
    assert re.search(r"^  message_count: 200$", meta, re.M), "metadata.yaml of the flush"
    assert "scalf.bag_closed: 'false'" in meta
    with pytest.raises(Exception):
        RosbagsBag(tmp_path / "b")
    with open_bag(tmp_path / "b", quiet=True) as bag:
        assert isinstance(bag, SalvagedBag)
        assert "without a summary/footer" in " ".join(bag.problems)
        got = [bag.deserialize(m).force[0].z for m in bag.messages()]
    assert got == list(range(200))


def test_corrupt_chunk_is_skipped(reg: TypeRegistry, tmp_path: Path) -> None:
    """One byte flipped in the middle chunk: rosbags' CRC check fails while reading, the
    bag is salvaged without that chunk and says so."""
    _bag(reg, tmp_path / "b", 300, flush_every=100, compression="none")
    mcap = next((tmp_path / "b").glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    pos = bytes(data).find(_fc(reg, 150))           # message 150 is in the second chunk
    assert pos > 0
    data[pos + 40] ^= 0xFF
    mcap.write_bytes(bytes(data))
    with open_bag(tmp_path / "b", quiet=True) as bag:
        assert isinstance(bag, SalvagedBag)
        text = " ".join(bag.problems)
        assert "rosbags cannot read" in text and "CRC mismatch" in text
        got = [bag.deserialize(m).force[0].z for m in bag.messages()]
    assert got == list(range(100)) + list(range(200, 300))


def test_not_an_mcap(tmp_path: Path) -> None:
    """Garbage in place of the .mcap: a clear message, nothing read."""
    d = tmp_path / "b"
    d.mkdir()
    (d / "b_0.mcap").write_bytes(b"not a bag at all")
    with open_bag(d, quiet=True) as bag:
        assert not list(bag.messages())
        assert any("not an MCAP file" in p for p in bag.problems)


# ------------------------------------------------------------------ sim-time stamping
def test_stamper_uses_the_clock_before_publication() -> None:
    """Stamp = the newest /clock published (source time) before the message, whatever the
    order in which the recorder takes them."""
    st = SimTimeStamper(hold_ns=10**9)
    assert st.add_clock(0, source_ts=100, now_ns=0) == []
    assert st.add("js0", source_ts=110, now_ns=1) == [], "held until the next clock"
    out = st.add_clock(2 * MS, source_ts=200, now_ns=2)
    assert [(s.item, s.stamp_ns) for s in out] == [("js0", 0)]
    # a message published before clock 2 ms but taken after clock 4 ms
    st.add_clock(4 * MS, source_ts=300, now_ns=3)
    out = st.add("late", source_ts=150, now_ns=4)
    assert [(s.item, s.stamp_ns) for s in out] == [("late", 0)]
    # a clock taken after a message published after it
    assert st.add("early", source_ts=410, now_ns=5) == []
    assert st.add_clock(6 * MS, source_ts=400, now_ns=6) == []
    out = st.add_clock(8 * MS, source_ts=500, now_ns=7)
    assert [(s.item, s.stamp_ns) for s in out] == [("early", 6 * MS)]


def test_stamper_releases_in_publication_order_and_after_the_hold() -> None:
    st = SimTimeStamper(hold_ns=1000)
    st.add_clock(0, 100, 0)
    st.add("b", 130, 10)
    st.add("a", 120, 11)
    assert st.poll(now_ns=500) == []
    out = st.poll(now_ns=1011)                  # both waited the hold: newest clock
    assert [(s.item, s.stamp_ns) for s in out] == [("a", 0), ("b", 0)]
    assert st.pending == 0


def test_stamper_before_the_first_clock_and_flush() -> None:
    st = SimTimeStamper(hold_ns=10**9)
    st.add("rosout", 50, 0)
    st.add_clock(7 * 10**9, 100, 1)             # the recorder joined a running sim
    st.add_clock(7 * 10**9 + 2 * MS, 200, 2)
    st.add("tail", 250, 3)
    out = st.flush()
    assert [(s.item, s.stamp_ns) for s in out] == [("tail", 7 * 10**9 + 2 * MS)]
    st2 = SimTimeStamper(hold_ns=10**9)
    out = st2.add("x", 50, 0) + st2.add_clock(5 * 10**9, 100, 1, item="clock")
    out += st2.add_clock(5 * 10**9 + 2 * MS, 200, 2)
    assert [(s.item, s.stamp_ns) for s in out] == [("x", 5 * 10**9), ("clock", 5 * 10**9)]
    assert SimTimeStamper().stamp_of(123) == 0, "no /clock at all: 0"


def test_stamper_keeps_enough_clock_history() -> None:
    """A message taken hundreds of ticks late still gets its own tick (within `keep_ns` of
    source time); older clocks are forgotten."""
    st = SimTimeStamper(hold_ns=10**8, keep_ns=10**9)
    for k in range(5000):                       # 10 s of 500 Hz clocks, 1 s kept
        st.add_clock(k * 2 * MS, source_ts=k * 2 * MS, now_ns=k)
    assert st.stamp_of(4800 * 2 * MS + 10) == 4800 * 2 * MS
    assert len(st._clock_src) < 2500
    assert st.stamp_of(10) == st._clock_val[0], "older than kept: the oldest clock kept"


# ------------------------------------------------------------------ loss, filter, QoS
def test_loss_counter() -> None:
    lc = LossCounter()
    assert [lc.see("/a", s, 1) for s in (5, 6, 9, 10)] == [0, 0, 2, 0]
    assert lc.see("/a", 1, 1) == 0, "a restarted publisher is not a loss"
    assert lc.see("/b", 1, 2) == 0 and lc.see("/b", 7, 1) == 0, "several publishers: unchecked"
    assert lc.total == 2 and lc.lost == {"/a": 2}


def test_topic_filter() -> None:
    assert TopicFilter().matches("/imu") and not TopicFilter().matches("/_hidden/x")
    f = TopicFilter(["imu", "/odom"], regex="^/ground_truth", exclude="^/rosout$")
    assert [f.matches(t) for t in ("/imu", "/odom", "/ground_truth/odom", "/rosout", "/x")] \
        == [True, True, True, False, False]
    assert not TopicFilter(exclude="odom").matches("/ground_truth/odom")
    with pytest.raises(ValueError):
        TopicFilter(regex="(")


def test_qos_choices() -> None:
    assert subscription_qos([]) == ("reliable", "volatile")
    assert subscription_qos([("reliable", "transient_local")] * 2) == ("reliable",
                                                                       "transient_local")
    assert subscription_qos([("reliable", "volatile"), ("best_effort", "transient_local")]) \
        == ("best_effort", "volatile")
    assert publisher_qos([("reliable", "transient_local")]) == ("reliable", "transient_local")
    assert publisher_qos([("best_effort", "volatile")]) == ("best_effort", "volatile")


def test_replay_selection_and_timing() -> None:
    topics = ["/clock", "/imu", "/odom", "/rosout"]
    assert select_topics(topics, [], exclude="^/rosout$") == ["/clock", "/imu", "/odom"]
    assert select_topics(topics, ["/imu", "/clock"], clock_mode="generated") == ["/imu"]
    assert select_topics(topics, [], regex="^/(imu|odom)$") == ["/imu", "/odom"]
    with pytest.raises(ValueError, match="not in the bag"):
        select_topics(topics, ["/nope"])
    t = Timing(start_ns=10 * 10**9, rate=2.0, wall0=100.0)
    assert t.due(12 * 10**9) == pytest.approx(101.0)
    assert Timing(0, 0.0, 5.0).due(10**12) == 5.0, "rate 0: as fast as possible"


def test_registry_finds_installed_and_source_definitions(reg: TypeRegistry) -> None:
    """Custom types from .msg files (with dependencies), standard ones too; RIHS01 hashes
    equal rosidl's where its type description is installed."""
    import json

    text, rihs = reg.definition(FC)
    assert text.startswith("uint8 RF=0") and "MSG: std_msgs/Header" in text
    assert reg.source[FC].endswith("FootContacts.msg")
    for prefix in share_dirs():
        desc = prefix / "scalf_msgs" / "msg" / "FootContacts.json"
        if desc.exists():
            assert json.loads(desc.read_text())["type_hashes"][0]["hash_string"] == rihs
    with pytest.raises(ValueError, match="no definition"):
        reg.ensure("nope_msgs/msg/Nothing")
