"""The sim bridge's safe behaviours over ROS (issue 20), with `ros2 run scalf_sim sim` and a
joint-PD commander in the test: the /estop service damps from the tick it arrives at until
it is released, and bad /joint_commands are rejected, their ticks damped, each kind said in
one line, while the recorder keeps every message."""

from __future__ import annotations

import re
import signal
import threading

import numpy as np
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from harness import wait_for
from scalf_description.params import JOINT_NAMES, load_robot_params
from scalf_description.ros_params import LOCKSTEP_QOS
from scalf_tools.bag import open_bag

KD = 80.0          # sim.yaml damping_kd [N m s/rad]
KP_PD, KD_PD = 3000.0, 80.0   # the commander's stand PD (kd distinguishes it from damping)
PERIOD_NS = 2_000_000
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Commander:
    """Answers every /joint_states tick with a joint-PD stand command of its stamp, or with
    the bad command `bad[tick]`; keeps each tick's state and the bytes it published."""

    def __init__(self, probe, bad: dict | None = None) -> None:
        robot = load_robot_params()
        self.home, self.limits = robot.home_q, np.asarray(robot.torque_limits, dtype=float)
        self.bad = bad or {}
        self.states: dict[int, tuple[np.ndarray, np.ndarray]] = {}   # tick -> (qd, effort)
        self.sent: dict[int, np.ndarray] = {}                       # tick -> PD command
        self.published: list[bytes] = []
        self.enabled = False
        self.lock = threading.Lock()
        self.pub = probe.node.create_publisher(JointState, "/joint_commands", LOCKSTEP_QOS)
        probe.node.create_subscription(JointState, "/joint_states", self._on_js, QOS)

    def _on_js(self, msg: JointState) -> None:
        tick = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) // PERIOD_NS
        with self.lock:
            if not self.enabled or tick in self.states:
                return
            self.states[tick] = (np.array(msg.velocity), np.array(msg.effort))
        cmd = JointState()
        cmd.header.stamp = msg.header.stamp
        if tick in self.bad:
            cmd.name, cmd.effort = self.bad[tick]
        else:
            tau = KP_PD * (self.home - np.array(msg.position)) - KD_PD * np.array(msg.velocity)
            cmd.name, cmd.effort = list(JOINT_NAMES), tau.tolist()
            self.sent[tick] = tau
        with self.lock:
            self.published.append(serialize_message(cmd))
        self.pub.publish(cmd)

    def newest(self) -> int:
        with self.lock:
            return max(self.states, default=-1)

    def damped(self, tick: int) -> bool:
        """The effort measured at tick+1 is the sim's damping of tick's velocity."""
        with self.lock:
            qd, _ = self.states[tick]
            _, eff = self.states[tick + 1]
        return bool(np.allclose(eff, -KD * qd, rtol=1e-9, atol=1e-6))

    def commanded(self, tick: int) -> bool:
        """The effort measured at tick+1 is the commander's PD command of tick (saturated at
        the torque limits)."""
        with self.lock:
            _, eff = self.states[tick + 1]
            return tick in self.sent and bool(np.allclose(
                eff, np.clip(self.sent[tick], -self.limits, self.limits), atol=1e-6))


def _sim(graph):
    return graph.start("scalf_sim", "sim", params={"command_timeout": 5.0})


def _estop(probe, client, engage: bool) -> str:
    fut = client.call_async(SetBool.Request(data=engage))
    wait_for(fut.done, 10.0, "the /estop answer")
    resp = fut.result()
    assert resp.success, resp.message
    return resp.message


def test_estop_damps_from_the_tick_it_arrives_until_released(graph, probe) -> None:
    sim = _sim(graph)
    states: list[bool] = []
    probe.node.create_subscription(Bool, "/estop_state", lambda m: states.append(m.data),
                                   LATCHED)
    cmd = Commander(probe)
    cmd.enabled = True
    client = probe.node.create_client(SetBool, "/estop")
    wait_for(client.service_is_ready, 30.0, "the /estop service")
    wait_for(lambda: cmd.newest() >= 100, 60.0, "100 lockstep ticks")
    assert all(cmd.commanded(k) for k in range(50, 99)), "the PD commands act before"
    answer = _estop(probe, client, True)
    print(answer)
    m = re.search(r"e-stop engaged at t = [\d.]+ s \(tick (\d+)\)", answer)
    assert m, answer
    n = int(m.group(1))
    wait_for(lambda: cmd.newest() >= n + 200, 60.0, "200 ticks after the e-stop")
    first = next(k for k in range(n - 5, n + 10) if cmd.damped(k))
    print(f"e-stop requested at tick {n}; first damped step: tick {first} "
          f"(latency {first - n} ticks; seen in the effort of tick {first + 1})")
    assert first - n <= 1, "damping within one tick of the request"
    assert all(cmd.damped(k) for k in range(first, n + 199)), "latched: every tick damped"
    assert "already engaged since tick" in _estop(probe, client, True)
    answer = _estop(probe, client, False)
    m = re.search(r"e-stop released at t = [\d.]+ s \(tick (\d+)\)", answer)
    assert m, answer
    r = int(m.group(1))
    wait_for(lambda: cmd.newest() >= r + 50, 60.0, "50 ticks after the release")
    assert all(cmd.commanded(k) for k in range(r + 2, r + 49)), "commands act again"
    wait_for(lambda: states[-1:] == [False] and True in states, 10.0, "/estop_state")
    assert states[0] is False and states.count(True) == 1, states
    log = sim.log()
    assert log.count("e-stop engaged at") == 1 and log.count("e-stop released at") == 1


BAD = {  # tick -> (names, efforts)
    100: (list(JOINT_NAMES), [0.0] * 5 + [float("nan")] + [0.0] * 6),
    110: (list(JOINT_NAMES), [float("inf")] + [0.0] * 11),
    120: (list(JOINT_NAMES), [0.0] * 11),
    130: (list(JOINT_NAMES[:11]) + ["tail"], [0.0] * 12),
    140: (list(JOINT_NAMES), [0.0] * 2 + [1e9] + [0.0] * 9),
    150: (list(JOINT_NAMES), [-1e7] + [0.0] * 11),
}
LINES = {100: "with a NaN effort", 110: "with an infinite effort", 120: "has 11 efforts",
         130: "must name the joints", 140: "is beyond 2 x its torque limit"}


def test_bad_joint_commands_are_rejected_damped_said_once_and_recorded(graph, probe,
                                                                      tmp_path) -> None:
    cmd = Commander(probe, bad=BAD)
    rec = graph.start("scalf_tools", "record", params={
        "output": str(tmp_path / "bag"), "flush_period": 0.2, "regex": "^/joint_commands$"})
    wait_for(lambda: "matched /joint_commands" in rec.log(), 60.0, "the recorder")
    sim = _sim(graph)
    cmd.enabled = True
    wait_for(lambda: cmd.newest() >= 200, 60.0, "200 lockstep ticks")
    for k in BAD:
        assert cmd.damped(k), f"tick {k}: the bad command's tick was damped"
        assert cmd.commanded(k - 1) and not cmd.damped(k - 1), f"tick {k - 1}: commanded"
    assert all(cmd.commanded(k) for k in range(160, 199)), "good commands act again"
    log = sim.log()
    for k, text in LINES.items():
        lines = [ln for ln in log.splitlines() if text in ln]
        assert len(lines) == 1 and "rejected, joint damping for its tick" in lines[0], \
            (k, lines)
    graph.stop_child(sim, signal.SIGINT, timeout=20.0)
    assert "/joint_commands rejected (ticks damped): names 1, length 1, nan 1, inf 1, " \
        "huge 2" in sim.log(), sim.log()[-2000:]
    with cmd.lock:
        published = list(cmd.published)
    assert cmd.pub.wait_for_all_acked(Duration(seconds=10.0)), "the recorder acked them all"
    graph.stop_child(rec, signal.SIGINT, timeout=20.0)
    assert rec.proc.returncode == 0, rec.log()[-3000:]
    with open_bag(tmp_path / "bag") as bag:
        recorded = [m.data for m in bag.raw_messages("/joint_commands")]
    print(f"published {len(published)} commands ({len(BAD)} bad); the bag has "
          f"{len(recorded)}; {rec.log().strip().splitlines()[-2]}")
    assert sorted(map(_key, recorded)) == sorted(map(_key, published)), \
        "the bag keeps every command, bad or not"


def _key(data: bytes) -> tuple:
    """A command's content (CDR padding bytes may differ between writers)."""
    m = deserialize_message(data, JointState)
    return (m.header.stamp.sec, m.header.stamp.nanosec, tuple(m.name),
            tuple(repr(float(x)) for x in m.effort))
