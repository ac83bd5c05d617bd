"""Recorder, replay and analysis over ROS (`ros2 run scalf_tools record|replay`, analyze.sh).

One recorded run is shared by the module (`run`): the recorder and the estimator start
first, then the sim with `stop_after` = 2 s; the test's PD commander closes the lockstep loop
(sim -> estimator -> commander -> sim: it answers tick k once the estimator has published
tick k) only once the recorder has matched every topic, so the bag must hold every message
published from then on. The probe counts what was published, independently of the recorder.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import struct
import subprocess
import threading
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, Range

from harness import ROOT, Child, Graph, Probe, next_domain_id, wait_for
from ros_helpers import PdCommander
from scalf_msgs.msg import FootContacts, TorsoState
from scalf_tools.bag import RosbagsBag, SalvagedBag, open_bag

PERIOD_NS = 2_000_000          # 500 Hz control (the sim's default)
STOP_AFTER = 2.0               # [s] sim time
TICKS = int(round(STOP_AFTER * 1e9 / PERIOD_NS))   # ticks after tick 0: 1000
SIM_TOPICS = {"/clock": Clock, "/joint_states": JointState, "/imu": Imu,
              "/foot_contacts": FootContacts, "/ground_truth/odom": Odometry,
              "/terrain_range": Range}
EST_TOPICS = {"/odom": Odometry, "/torso_state": TorsoState}
NOT_REPLAYED = "^/(rosout|parameter_events)$"
QOS = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)


def stamp_of(cdr: bytes) -> int:
    """Header stamp (or Clock value) of a little-endian CDR message whose first field is a
    builtin_interfaces/Time [ns]."""
    sec, nsec = struct.unpack_from("<iI", cdr, 4)
    return sec * 1_000_000_000 + nsec


@dataclass
class RecordedRun:
    """What the module's recorded run left behind."""

    bag: Path
    published: dict[str, list[tuple[int, bytes]]]   # probe: (stamp, payload) per topic
    commands: int                                   # /joint_commands the test published
    recorder_log: str
    wall_s: float                                   # wall time of the 1000 lockstep ticks
    tmp: Path


class GatedCommander(PdCommander):
    """PdCommander that answers tick k only after the estimator's output of tick k
    (/torso_state, and /odom once the filter is ready), so the estimator is in the lockstep
    loop, sees every tick and publishes before the sim moves on; and only while the recorder
    (/record/progress) is at most LAG_TICKS behind. A passive subscriber starved by the OS
    for longer than the publishers' history (10 to 100 messages) loses messages
    (docs/recording.md); the gate keeps this test about the recorder, not the machine."""

    LAG_TICKS = 5

    def __init__(self, probe: Probe) -> None:
        super().__init__(probe, enabled=True)
        self._gate = threading.Lock()
        self._js: dict[int, JointState] = {}
        self._est: dict[int, bool] = {}      # stamp -> ready
        self._odom: set[int] = set()
        self._progress = -1
        self.open = False
        probe.node.create_subscription(TorsoState, "/torso_state", self._on_ts, QOS)
        probe.node.create_subscription(Odometry, "/odom", self._on_odom, QOS)
        probe.node.create_subscription(Clock, "/record/progress", self._on_progress, QOS)

    def _on_progress(self, msg: Clock) -> None:
        with self._gate:
            self._progress = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
            stamps = list(self._js)
        for stamp in stamps:
            self._fire(stamp)

    def _on_js(self, msg: JointState) -> None:  # the base class's /joint_states callback
        self._fire(self._put(self._js, msg, msg))

    def _on_ts(self, msg: TorsoState) -> None:
        self._fire(self._put(self._est, msg, bool(msg.ready)))

    def _on_odom(self, msg: Odometry) -> None:
        with self._gate:
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            self._odom.add(stamp)
        self._fire(stamp)

    def _put(self, store: dict, msg, value) -> int:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self._gate:
            store[stamp] = value
        return stamp

    def start(self) -> None:
        """Open the gate (and answer the tick that is waiting)."""
        with self._gate:
            self.open = True
            stamps = list(self._js)
        for stamp in stamps:
            self._fire(stamp)

    def _fire(self, stamp: int) -> None:
        with self._gate:
            ready = self._est.get(stamp)
            if (not self.open or stamp not in self._js or ready is None
                    or (ready and stamp not in self._odom)
                    or self._progress < stamp - self.LAG_TICKS * PERIOD_NS):
                return
            msg = self._js.pop(stamp)
        super()._on_js(msg)  # computes, publishes; ignores a stamp it already answered


def _raw_recorder(probe: Probe, topics: dict[str, type]) -> tuple[dict[str, list], list]:
    """Raw subscriptions of the probe: ({topic: [(stamp, payload)]}, subscriptions)."""
    got: dict[str, list] = defaultdict(list)
    subs = [probe.node.create_subscription(
        typ, topic, lambda data, t=topic: got[t].append((stamp_of(data), data)), QOS,
        raw=True) for topic, typ in topics.items()]
    return got, subs


def _matched(child: Child, topic: str, what: str = "matched") -> bool:
    """The recorder said it matched a publisher of `topic` ("receiving": got a message)."""
    return re.search(rf"{what} {re.escape(topic)}$", child.log(), re.M) is not None


def _signal(child: Child, sig: int, timeout: float = 20.0) -> int:
    """Send `sig` to a child ourselves (the Graph counts SIGTERM/SIGKILL as problems)."""
    child.stopped_by_us = True
    os.killpg(child.proc.pid, sig)
    return child.proc.wait(timeout=timeout)


def _stop_graph(g: Graph) -> list[str]:
    problems = g.stop()
    if problems:
        for c in g.children:
            print(f"----- log of {c.name} -----\n{c.log()[-4000:]}")
    return problems


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> RecordedRun:
    """Record sim + estimator + the test's PD commander for exactly TICKS lockstep ticks."""
    tmp = tmp_path_factory.mktemp("record")
    g = Graph(domain_id=next_domain_id(), log_dir=tmp)
    probe = Probe(g.domain_id)
    try:
        published, subs = _raw_recorder(probe, {**SIM_TOPICS, **EST_TOPICS})
        cmd = GatedCommander(probe)
        rec = g.start("scalf_tools", "record", params={
            "output": str(tmp / "bag"), "chunk_size": 65536, "flush_period": 0.2})
        g.start("scalf_estimator", "estimator")
        wait_for(lambda: all(_matched(rec, t) for t in (*EST_TOPICS, "/joint_commands")),
                 60.0, "the recorder to match the estimator's and the test's publishers")
        g.start("scalf_sim", "sim", params={"stop_after": STOP_AFTER, "command_timeout": 5.0})
        # The sim re-sends tick 0 until the first command: wait until it reaches the recorder
        # on every topic (reader-side "matched" alone is too early: the writer may not send
        # to the new reader for some ms more).
        wait_for(lambda: all(_matched(rec, t, "receiving") for t in (*SIM_TOPICS,
                                                                     "/torso_state")),
                 60.0, "tick 0 of every sim topic and the estimator's output at the recorder")
        wait_for(lambda: all(published[t] for t in (*SIM_TOPICS, "/torso_state")), 60.0,
                 "tick 0 at the probe and the estimator's first output")
        wait_for(lambda: cmd.pub.get_subscription_count() >= 2, 30.0,
                 "the sim and the recorder to match the commander's publisher")
        wait_for(lambda: all(s.get_publisher_count() > 0 for s in subs), 30.0,
                 "the probe to match every publisher")
        cmd.start()
        t0 = time.monotonic()
        last = TICKS * PERIOD_NS
        wait_for(lambda: all(published[t] and published[t][-1][0] == last
                             for t in ("/joint_states", "/odom", "/torso_state")),
                 180.0, f"{TICKS} lockstep ticks")
        wall = time.monotonic() - t0
        g.stop_child(rec, signal.SIGINT, timeout=20.0)
        assert rec.proc.returncode == 0, rec.log()[-3000:]
        yield RecordedRun(tmp / "bag", {t: list(v) for t, v in published.items()}, cmd.count,
                          rec.log(), wall, tmp)
    finally:
        probe.close()
        problems = _stop_graph(g)
    assert not problems, problems


def _by_topic(bag_path: Path) -> dict[str, list]:
    out: dict[str, list] = defaultdict(list)
    with open_bag(bag_path) as bag:
        for topic in bag.topics:
            out[topic] = list(bag.raw_messages(topic))
    return out


def test_every_published_message_is_in_the_bag(run: RecordedRun) -> None:
    """Per topic, the bag holds what the probe saw published (every lockstep tick exactly
    once), with gap-free publication sequence numbers; nothing is lost at SIGINT."""
    bag = _by_topic(run.bag)
    print(f"{TICKS} lockstep ticks in {run.wall_s:.2f} s wall with the recorder running; "
          f"bag {sum(len(v) for v in bag.values())} messages, "
          f"{sum(f.stat().st_size for f in run.bag.iterdir()) / 1e6:.2f} MB")
    print(run.recorder_log.strip().splitlines()[-len(bag) - 1])
    for topic in (*SIM_TOPICS, *EST_TOPICS):
        recorded = bag[topic]
        stamps = [stamp_of(m.data) for m in recorded]
        assert stamps == [m.log_time for m in recorded], f"{topic}: log_time is the sim time"
        seqs = np.array([m.sequence for m in recorded])
        assert np.all(np.diff(seqs) == 1), f"{topic}: publication sequence gap"
        lockstep_bag = [(s, m.data) for s, m in zip(stamps, recorded) if s > 0]
        lockstep_pub = [(s, d) for s, d in run.published[topic] if s > 0]
        assert lockstep_bag == lockstep_pub, f"{topic}: bag differs from what was published"
        if topic in SIM_TOPICS or topic == "/torso_state":
            assert [s for s, _ in lockstep_bag] == [k * PERIOD_NS for k in range(1, TICKS + 1)]
            assert stamps[0] == 0, f"{topic}: tick 0 recorded"
        if topic in EST_TOPICS:
            assert seqs[0] == 1, f"{topic}: the recorder saw the publisher's first message"
    cmds = bag["/joint_commands"]
    assert len(cmds) == run.commands == TICKS + 1, "every command the test published"
    assert [m.sequence for m in cmds] == list(range(1, run.commands + 1))
    assert "lost (sequence gaps): 0" in run.recorder_log
    meta = (run.bag / "metadata.yaml").read_text()
    for topic, msgs in bag.items():
        assert re.search(rf"name: {re.escape(topic)}\n(?:.*\n)*?\s+message_count: "
                         rf"{len(msgs)}\n", meta), f"metadata.yaml count of {topic}"


def test_rosbags_reads_every_type_with_definitions_and_qos(run: RecordedRun) -> None:
    """rosbags' AnyReader opens the bag and deserialises every message, scalf_msgs included,
    from the embedded definitions; hashes equal rosidl's; QoS profiles are recorded."""
    from rosbags.highlevel import AnyReader

    counts: dict[str, int] = defaultdict(int)
    with AnyReader([run.bag]) as reader:
        for conn in reader.connections:
            assert conn.msgdef.data, f"{conn.topic}: no embedded definition"
            pkg, _, name = conn.msgtype.split("/")
            desc = next(p for p in (Path(prefix) / "share" / pkg / "msg" / f"{name}.json"
                                    for prefix in os.environ["AMENT_PREFIX_PATH"].split(
                                        os.pathsep)) if p.exists())  # rosidl's hashes
            hashes = {h["type_name"]: h["hash_string"]
                      for h in json.loads(desc.read_text())["type_hashes"]}
            assert conn.digest == hashes[conn.msgtype], f"{conn.msgtype}: RIHS01 hash"
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.msgtype] += 1
            if conn.msgtype == "scalf_msgs/msg/FootContacts":
                assert len(msg.force) == 4 and len(msg.contact) == 4
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        total = sum(c.msgcount for c in reader.connections)
    from mcap.reader import make_reader  # the reference MCAP library (what Foxglove uses)

    with open(next(run.bag.glob("*.mcap")), "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary.statistics.message_count == total
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert counts["scalf_msgs/msg/FootContacts"] > TICKS
    assert counts["scalf_msgs/msg/TorsoState"] > TICKS
    for t in ("sensor_msgs/msg/JointState", "sensor_msgs/msg/Imu", "nav_msgs/msg/Odometry",
              "rosgraph_msgs/msg/Clock", "sensor_msgs/msg/Range", "rcl_interfaces/msg/Log"):
        assert counts[t] > 0, t
    assert qos["/joint_states"][0].reliability.name == "RELIABLE"
    assert qos["/rosout"][0].durability.name == "TRANSIENT_LOCAL"
    assert all(len(q) >= 1 for t, q in qos.items()), "every topic has its publishers' QoS"


@pytest.mark.single_executor_probe  # its (msg, info) callback
def test_replay_offset_duration_loop_rate_and_generated_clock(run: RecordedRun, graph,
                                                               probe) -> None:
    """A 0.2 s window from 1.0 s, looped, at rate 0.5, with a generated /clock: each pass
    holds exactly that window's ticks, never plays faster than the recorded timing / rate,
    and /clock carries the bag time of the messages; SIGINT ends the loop cleanly."""
    got, subs = _raw_recorder(probe, {"/joint_states": JointState, "/clock": Clock})
    sent: list[int] = []  # source (publication) timestamps of the replayed /joint_states
    probe.node.create_subscription(JointState, "/joint_states",
                                   lambda _, info: sent.append(info["source_timestamp"]),
                                   QOS, raw=True)
    rep = graph.start("scalf_tools", "replay", params={
        "bag": str(run.bag), "topics": "[/joint_states]", "start_offset": 1.0,
        "duration": 0.2, "loop": True, "rate": 0.5, "clock": "generated",
        "wait_topics": "[/joint_states]"})
    window = [k * PERIOD_NS for k in range(500, 600)]    # 1.000 .. 1.198 s
    wait_for(lambda: len(got["/joint_states"]) >= 3 * len(window), 60.0, "three passes")
    graph.stop_child(rep, signal.SIGINT)
    assert rep.proc.returncode in (0, -signal.SIGINT), rep.log()[-2000:]
    stamps = [s for s, _ in got["/joint_states"]]
    passes = [stamps[i:i + len(window)] for i in range(0, 3 * len(window), len(window))]
    assert all(p == window for p in passes), "each pass is the window, in order"
    n = len(window)
    for i in range(3):
        wall = (sent[i * n + n - 1] - sent[i * n]) * 1e-9
        print(f"pass {i}: {wall:.3f} s wall for {(n - 1) * PERIOD_NS * 1e-9:.3f} s of bag")
        assert wall >= 0.99 * (n - 1) * PERIOD_NS * 1e-9 / 0.5, "not faster than rate 0.5"
    clocks = sorted({s for s, _ in got["/clock"]})
    assert set(window) <= set(clocks) and all(c in window for c in clocks)
    with open_bag(run.bag) as bag:
        payload = {stamp_of(m.data): m.data for m in bag.raw_messages("/joint_states")}
    assert all(d == payload[s] for s, d in got["/joint_states"]), "recorded bytes"


def test_truncated_mcap_reads_the_intact_part(run: RecordedRun, tmp_path: Path) -> None:
    """A .mcap cut at 60 % (a crash): rosbags refuses it with a clear error; open_bag reads
    every intact chunk, which is exactly the start of the recording."""
    from rosbags.highlevel import AnyReader

    cut = tmp_path / "cut"
    shutil.copytree(run.bag, cut)
    mcap = next(cut.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(len(data) * 0.6)])
    with pytest.raises(Exception) as err:
        with AnyReader([cut]):
            pass
    print(f"rosbags: {err.value}")
    full = _by_topic(run.bag)
    with open_bag(cut, quiet=True) as bag:
        assert isinstance(bag, SalvagedBag)
        print("\n".join(bag.problems))
        assert any("truncated at byte" in p for p in bag.problems)
        n = 0
        for topic, info in bag.topics.items():
            got = [m.data for m in bag.raw_messages(topic)]
            assert got == [m.data for m in full[topic][:len(got)]], topic
            n += len(got)
            for m in bag.messages([topic]):
                bag.deserialize(m)
        total = sum(len(v) for v in full.values())
        print(f"salvaged {n} of {total} messages")
        assert 0.4 * total < n < total


def test_replay_is_byte_for_byte_and_a_crash_loses_one_chunk(run: RecordedRun, graph,
                                                             tmp_path: Path) -> None:
    """Replaying the bag while recording it again gives the same payloads and stamps (one
    topic remapped); the re-recorder stopped with SIGTERM closes its bag; one killed with
    SIGKILL mid-replay leaves a bag whose intact part is the start of the stream."""
    rec = graph.start("scalf_tools", "record", name="record_b", params={
        "output": str(tmp_path / "again"), "exclude": NOT_REPLAYED})
    crash = graph.start("scalf_tools", "record", name="record_c", params={
        "output": str(tmp_path / "crash"), "exclude": NOT_REPLAYED, "chunk_size": 16384,
        "flush_period": 0.1})
    wait_for(lambda: "recording to" in rec.log() and "recording to" in crash.log(), 30.0,
             "the recorders")
    rep = graph.start("scalf_tools", "replay", "--ros-args", "-r",
                      "/terrain_range:=/replayed/terrain_range",
                      params={"bag": str(run.bag), "exclude": NOT_REPLAYED,
                              "wait_topics": "['*']", "wait_count": 2, "rate": 1.0})
    crash_meta = tmp_path / "crash" / "metadata.yaml"
    wait_for(lambda: crash_meta.exists() and int(re.search(
        r"^  message_count: (\d+)", crash_meta.read_text(), re.M).group(1)) > 2000, 60.0,
        "the crashing recorder to flush 2000 messages")
    assert _signal(crash, signal.SIGKILL) == -signal.SIGKILL
    wait_for(lambda: rep.proc.poll() is not None, 60.0, "the replay to end")
    assert rep.proc.returncode == 0, rep.log()[-3000:]
    wait_for(lambda: _matched(rec, "/replayed/terrain_range"), 5.0, "remapped topic")
    assert _signal(rec, signal.SIGTERM) == 0, rec.log()[-3000:]
    original, again = _by_topic(run.bag), _by_topic(tmp_path / "again")
    replayed = {t for t in original if not re.match(NOT_REPLAYED, t)}
    assert set(again) == (replayed - {"/terrain_range"}) | {"/replayed/terrain_range"}
    for topic in replayed:
        mine = again["/replayed/terrain_range" if topic == "/terrain_range" else topic]
        assert [m.data for m in mine] == [m.data for m in original[topic]], topic
        assert [m.log_time for m in mine] == [m.log_time for m in original[topic]], topic
    print(rep.log().strip().splitlines()[-1])
    with open_bag(tmp_path / "crash", quiet=True) as bag:
        assert isinstance(bag, SalvagedBag)
        assert any("without a summary/footer" in p or "truncated" in p for p in bag.problems)
        flushed = int(re.search(r"^  message_count: (\d+)", crash_meta.read_text(),
                                re.M).group(1))
        n = 0
        for topic in bag.topics:
            got = [m.data for m in bag.raw_messages(topic)]
            src = original[topic.replace("/replayed", "")]
            assert got == [m.data for m in src[:len(got)]], topic
            n += len(got)
        print(f"killed recorder: metadata.yaml says {flushed} flushed, {n} salvaged")
        assert n >= flushed > 0


def test_estimator_replay_regression(run: RecordedRun, graph, probe) -> None:
    """The recorded sensor topics replayed (lockstep, as fast as the estimator goes) into a
    freshly started estimator reproduce the recorded /odom bit for bit."""
    got, subs = _raw_recorder(probe, {"/odom": Odometry})
    graph.start("scalf_estimator", "estimator")
    wait_for(lambda: subs[0].get_publisher_count() > 0, 60.0, "the estimator's /odom")
    rep = graph.start("scalf_tools", "replay", params={
        "bag": str(run.bag), "topics": "[/joint_states, /imu, /foot_contacts, /clock]",
        "wait_topics": "[/joint_states, /imu, /foot_contacts]", "rate": 0.0,
        "sync_topic": "/torso_state", "sync_timeout": 2.0})
    wait_for(lambda: rep.proc.poll() is not None, 120.0, "the replay to end")
    assert rep.proc.returncode == 0, rep.log()[-3000:]
    with open_bag(run.bag) as bag:
        assert isinstance(bag, RosbagsBag)
        recorded = [m.data for m in bag.raw_messages("/odom")]
    wait_for(lambda: len(got["/odom"]) >= len(recorded), 10.0, "every /odom of the replay")
    print(rep.log().strip().splitlines()[-1])
    replayed = [d for _, d in got["/odom"]]
    assert len(replayed) == len(recorded) > TICKS * 0.9  # /odom from the filter's start
    same = sum(a == b for a, b in zip(replayed, recorded))
    print(f"/odom: {same} of {len(recorded)} messages bitwise equal")
    assert replayed == recorded


def test_analyze_recorded_run(run: RecordedRun, tmp_path: Path) -> None:
    """scripts/analyze.sh writes metrics.json and the plots; absent topics give null metrics
    with reasons; on a truncated copy it still runs and says what was lost."""
    out = tmp_path / "analysis"
    res = subprocess.run([str(ROOT / "scripts" / "analyze.sh"), str(run.bag), "--out",
                          str(out)], capture_output=True, text=True, timeout=120)
    print(res.stdout, res.stderr)
    assert res.returncode == 0
    report = json.loads((out / "metrics.json").read_text())
    m = report["metrics"]
    est = m["estimator_error"]
    with open_bag(run.bag) as bag:
        odom_stamps = {stamp_of(x.data) for x in bag.raw_messages("/odom")}
    assert est["matched"] == len(odom_stamps) > TICKS * 0.9
    assert est["position_m"]["z"]["max_abs"] < 0.05
    lat = m["control_loop_latency"]
    assert lat["joint_states_to_joint_commands_ms"]["n"] == TICKS
    assert 0.0 < lat["joint_states_to_joint_commands_ms"]["median"] < 100.0
    assert 0.0 < lat["real_time_factor"] < 10.0
    assert m["qp_solve_time"] is None and "force_distribution" in report["null_reasons"][
        "qp_solve_time"]
    assert m["velocity_tracking"] is None and report["null_reasons"]["velocity_tracking"]
    assert m["falls"]["count"] == 0 and m["attitude"]["height_m"]["min"] > 0.7
    for name, path in report["plots"].items():
        assert path is not None, (name, report["plot_null_reasons"].get(name))
        assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    cut = tmp_path / "cut"
    shutil.copytree(run.bag, cut)
    mcap = next(cut.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    res = subprocess.run([str(ROOT / "scripts" / "analyze.sh"), str(cut), "--out",
                          str(tmp_path / "cut_analysis"), "--no-plots"],
                         capture_output=True, text=True, timeout=120)
    print(res.stdout, res.stderr)
    assert res.returncode == 0 and "truncated" in res.stderr
    cut_report = json.loads((tmp_path / "cut_analysis" / "metrics.json").read_text())
    assert cut_report["bag"]["salvaged"] is True
    assert 0 < cut_report["metrics"]["estimator_error"]["matched"] < est["matched"]
