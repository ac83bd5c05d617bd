"""The nodes outside the control loop die and restart during a live lockstep trot (issue 20):
the recorder and the state publisher. Nothing in the loop depends on them, so the robot
trots on; what they leave behind (the recorder's bag) stays readable, and a restarted one
does its job again. The rows of docs/robustness.md, "When a node dies, stalls or restarts".
"""

from __future__ import annotations

import ast
import os
import re
import signal

import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from graph_helpers import QOS, Operator, start_graph, trot
from harness import wait_for
from scalf_msgs.msg import GaitState
from scalf_description.cdr import header_stamp_ns
from scalf_tools.bag import RosbagsBag, SalvagedBag, open_bag

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
RECORDED = "^/(clock|joint_commands|ground_truth/odom)$"


def _kill(child) -> None:
    """SIGKILL a child's process group (a crash the test causes, not one it reports)."""
    child.stopped_by_us = True
    os.killpg(child.proc.pid, signal.SIGKILL)
    child.proc.wait(timeout=10.0)


def _ticks(bag_path) -> tuple[type, np.ndarray]:
    """The bag's class and the ticks of its /ground_truth/odom messages [s]: their header
    stamps (the sim time of the tick), sorted and unique. Not the log times: the recorder
    stamps a message with the last /clock it took, which can be one tick behind."""
    with open_bag(bag_path, quiet=True) as bag:
        kind = type(bag)
        t = sorted({header_stamp_ns(m.data) for m in bag.raw_messages("/ground_truth/odom")})
    return kind, np.array(t) * 1e-9


def _assert_up(op: Operator, t0: float, t1: float) -> None:
    w = op.window(t0, t1)
    assert len(w["t"]) > 0.9 * (t1 - t0) * 500, "ground truth of every tick"
    z_min = float(w["pos"][:, 2].min())
    tilt = float(np.degrees(np.abs(w["rpy"][:, :2])).max())
    print(f"  [{t0:.2f}, {t1:.2f}] s: min z {z_min:.3f} m, max |roll|,|pitch| {tilt:.1f} deg")
    assert z_min > 0.6 and tilt < 10.0, "the robot stayed up"


def _stop_recorder_trotting(graph, op: Operator, rec, t_from: float) -> float:
    """SIGINT the recorder (a clean close, exit 0); check that the graph ran and the robot
    stayed up from sim time `t_from` on. Returns the sim time after the close."""
    graph.stop_child(rec, signal.SIGINT, timeout=20.0)
    assert rec.proc.returncode == 0, rec.log()[-3000:]
    t_end = op.clock()
    graph.assert_running()
    _assert_up(op, t_from, t_end)
    return t_end


def test_recorder_sigkill_leaves_its_bag_readable_and_a_new_one_records(graph, probe,
                                                                        tmp_path) -> None:
    """SIGKILL of the recorder during a trot: the graph trots on (no node waits for it,
    the sim does not damp); the killed recorder's bag reads (its intact part: every tick
    until shortly before the kill); a recorder started afterwards records the running
    graph into a new bag, every tick from the first it receives."""
    op = Operator(probe)
    probe.subscribe("/gait_state", GaitState, QOS, keep=5)
    rec = graph.start("scalf_tools", "record", params={
        "output": str(tmp_path / "bag"), "flush_period": 0.2, "regex": RECORDED})
    wait_for(lambda: "recording to" in rec.log(), 30.0, "the recorder")
    start_graph(graph, probe)
    op.wait_until(0.3, 90.0)
    op.wait_until(trot(op, probe, 0.5) + 1.0)
    t_kill = op.clock()
    _kill(rec)
    op.wait_until(t_kill + 1.0)
    rec2 = graph.start("scalf_tools", "record", name="record_restarted", params={
        "output": str(tmp_path / "bag2"), "flush_period": 0.2, "regex": RECORDED})
    wait_for(lambda: "receiving /ground_truth/odom" in rec2.log(), 60.0,
             "the new recorder to receive the running graph")
    t_new = op.clock()   # its discovery and matching take a second or so under load
    op.wait_until(t_new + 1.5)
    t_end = _stop_recorder_trotting(graph, op, rec2, t_kill - 0.5)
    assert "applying joint damping" not in next(
        c for c in graph.children if c.name == "sim").log(), "the sim kept its commands"
    assert probe.last("/gait_state").gait == GaitState.TROT, "still trotting"
    kind, old = _ticks(tmp_path / "bag")
    kind2, new = _ticks(tmp_path / "bag2")
    print(f"killed at {t_kill:.2f} s: its bag ({kind.__name__}) {old[0]:.2f}..{old[-1]:.2f} s, "
          f"{len(old)} ticks; new recorder from {t_new:.2f} s: ({kind2.__name__}) "
          f"{new[0]:.2f}..{new[-1]:.2f} s, {len(new)} ticks")
    assert kind is SalvagedBag, "a killed recorder writes no summary: the intact part"
    assert old[0] < 0.1 and old[-1] > t_kill - 1.0, "the run until shortly before the kill"
    assert len(old) >= 0.98 * (round((old[-1] - old[0]) * 500) + 1), "every tick of it"
    assert kind2 is RosbagsBag, "the new recorder's bag is closed and whole"
    assert new[0] <= t_new + 0.2 and new[-1] > t_end - 1.0, "from its first message on"
    assert len(new) >= 0.98 * (round((new[-1] - new[0]) * 500) + 1), "every tick of it"


def test_stalled_recorder_loses_what_it_counts_and_the_graph_trots_on(graph, probe,
                                                                      tmp_path) -> None:
    """SIGSTOP of the recorder during a trot while 1 s of sim time (500 ticks) passes, then
    SIGCONT: the graph does not wait for it (the writers keep the last 100 samples per
    topic, reliable), so the recorder misses ticks, and its closing line counts exactly the
    ticks missing from the bag (DDS sequence gaps)."""
    op = Operator(probe)
    probe.subscribe("/gait_state", GaitState, QOS, keep=5)
    rec = graph.start("scalf_tools", "record", params={
        "output": str(tmp_path / "bag"), "regex": RECORDED})
    wait_for(lambda: "recording to" in rec.log(), 30.0, "the recorder")
    start_graph(graph, probe)
    op.wait_until(0.3, 90.0)
    op.wait_until(trot(op, probe, 0.5) + 0.5)
    t_stop = op.clock()
    os.killpg(rec.proc.pid, signal.SIGSTOP)
    try:
        wait_for(lambda: op.clock() > t_stop + 1.0, 60.0, "1 s of sim time without the recorder")
        t_cont = op.clock()
    finally:
        os.killpg(rec.proc.pid, signal.SIGCONT)
    op.wait_until(t_cont + 1.0)
    t_end = _stop_recorder_trotting(graph, op, rec, t_stop - 0.5)
    m = re.search(r"lost \(sequence gaps\): (\d+)(?: (\{.*\}))?", rec.log())
    assert m, rec.log()[-2000:]
    lost = ast.literal_eval(m.group(2)) if m.group(2) else {}
    kind, t = _ticks(tmp_path / "bag")
    span = round((t[-1] - t[0]) * 500) + 1
    missing = span - len(t)
    print(f"recorder stopped at {t_stop:.2f} s for {t_cont - t_stop:.2f} s of sim time: "
          f"/ground_truth/odom {len(t)} of {span} ticks in the bag, {missing} "
          f"missing; the recorder counted {lost}")
    assert missing > 0, "the stimulus: the recorder fell behind the writers' history"
    assert lost.get("/ground_truth/odom") == missing, "it counts exactly what it lost"
    assert t[0] < 0.1 and t[-1] > t_end - 1.0


def test_state_publisher_sigkill_and_restart_during_a_trot(graph, probe) -> None:
    """SIGKILL of the state publisher during a trot: /tf stops and nothing else notices
    (the robot trots on); a restarted one publishes /robot_description and /tf_static
    again to a reader that joins after it (latched) and /tf from the running graph."""
    op = Operator(probe)
    probe.subscribe("/gait_state", GaitState, QOS, keep=5)
    probe.subscribe("/tf", TFMessage, QOS)
    sp = graph.start("scalf_description", "state_publisher")
    start_graph(graph, probe)
    op.wait_until(0.3, 90.0)
    op.wait_until(trot(op, probe, 0.5) + 0.5)
    wait_for(lambda: probe.count("/tf") > 10, 30.0, "/tf")
    _kill(sp)
    n_dead = probe.count("/tf")
    t_kill = op.clock()
    op.wait_until(t_kill + 1.0)
    assert probe.count("/tf") - n_dead <= 3, "no /tf while it is dead (what was in flight)"
    sp2 = graph.start("scalf_description", "state_publisher", name="state_publisher_2")
    wait_for(lambda: "static transforms" in sp2.log(), 30.0, "the new state publisher")
    probe.subscribe("/robot_description", String, LATCHED)
    probe.subscribe("/tf_static", TFMessage, LATCHED)
    wait_for(lambda: probe.count("/robot_description") and probe.count("/tf_static"), 30.0,
             "the latched topics for a reader that joined after the restart")
    t_new = op.clock()
    wait_for(lambda: probe.count("/tf") > n_dead + 30, 60.0, "/tf again")
    stamps = [m.transforms[0].header.stamp for m in probe.snapshot("/tf")[-30:]]
    newest = max(s.sec + s.nanosec * 1e-9 for s in stamps)
    t_end = op.clock()
    graph.assert_running()
    print(f"state publisher killed at {t_kill:.2f} s, restarted at {t_new:.2f} s: /tf "
          f"{probe.count('/tf')} messages, newest stamp {newest:.2f} s; "
          f"{len(probe.last('/robot_description').data)} bytes of URDF")
    assert "<robot" in probe.last("/robot_description").data
    assert len(probe.last("/tf_static").transforms) >= 6, "feet, imu_link, range_link"
    assert newest > t_kill + 1.0, "/tf of the running graph after the restart"
    _assert_up(op, t_kill - 0.5, t_end)
    assert probe.last("/gait_state").gait == GaitState.TROT, "still trotting"
