"""Integration tests of the sim bridge, started with `ros2 run scalf_sim sim`."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, Range

from harness import wait_for
from ros_helpers import PdCommander
from scalf_description.params import JOINT_NAMES
from scalf_msgs.msg import FootContacts

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
CONTRACT = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/imu": "sensor_msgs/msg/Imu",
    "/foot_contacts": "scalf_msgs/msg/FootContacts",
    "/ground_truth/odom": "nav_msgs/msg/Odometry",
    "/terrain_range": "sensor_msgs/msg/Range",
    "/joint_commands": "sensor_msgs/msg/JointState",
    "/disturbance": "geometry_msgs/msg/WrenchStamped",
}


def _t(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _sim(graph, **params):
    defaults = {"command_timeout": 0.5}
    defaults.update(params)
    return graph.start("scalf_sim", "sim", params=defaults)


def test_contract_topics_and_joint_names(graph, probe) -> None:
    """Every contract topic appears with its type; 12 joints are named by leg and joint."""
    _sim(graph)
    for topic, typ in [("/joint_states", JointState), ("/imu", Imu),
                       ("/foot_contacts", FootContacts), ("/ground_truth/odom", Odometry),
                       ("/terrain_range", Range), ("/clock", Clock)]:
        probe.subscribe(topic, typ, QOS)
    wait_for(lambda: all(probe.count(t) for t in ("/joint_states", "/imu", "/foot_contacts",
                                                   "/ground_truth/odom", "/terrain_range",
                                                   "/clock")),
             30.0, "every sensor topic")
    types = wait_for(lambda: (lambda tt: tt if all(t in tt for t in CONTRACT) else None)(
        probe.topic_types()), 10.0, "every contract topic in the graph")
    for topic, typ in CONTRACT.items():
        assert typ in types[topic], (topic, types[topic])
    js = probe.last("/joint_states")
    assert list(js.name) == list(JOINT_NAMES) and len(js.name) == 12
    assert {n.split("_", 1)[0] for n in js.name} == {"rf", "lf", "rh", "lh"}
    assert len(js.position) == len(js.velocity) == len(js.effort) == 12
    gt = probe.last("/ground_truth/odom")
    assert gt.header.frame_id == "odom" and gt.child_frame_id == "base_link"
    assert abs(gt.pose.pose.position.z - 0.81) < 0.05


def test_lockstep_waits_then_steps_and_damps_on_timeout(graph, probe) -> None:
    """No command, no step; commands step it; when they stop the sim damps and goes on."""
    sim = _sim(graph, command_timeout=0.3)
    probe.subscribe("/clock", Clock, QOS)
    probe.subscribe("/joint_states", JointState, QOS)
    wait_for(lambda: probe.count("/clock") >= 3, 30.0, "re-sent ticks while waiting")
    # Several re-sends while waiting, and time has not moved.
    assert all(c.clock.sec == 0 and c.clock.nanosec == 0 for c in probe.snapshot("/clock"))
    cmd = PdCommander(probe)
    wait_for(lambda: cmd.count >= 200, 30.0, "200 lockstep ticks")
    stamps = [_t(m) for m in probe.snapshot("/joint_states")]
    steps = np.diff(sorted(set(stamps)))
    assert np.allclose(steps, 0.002), "lockstep ticks are one control period apart"
    cmd.enabled = False
    t_stop = _t(probe.last("/joint_states"))
    wait_for(lambda: "applying joint damping" in sim.log(), 10.0, "the damping error")
    wait_for(lambda: _t(probe.last("/joint_states")) > t_stop + 0.5, 10.0,
             "the sim to keep stepping while damped")
    assert sim.log().count("applying joint damping") == 1, "logged once"
    # Commands return: lockstep resumes.
    cmd.enabled = True
    wait_for(lambda: "commands are back" in sim.log(), 10.0, "the sim to resume on commands")


def test_disturbance_pushes_torso_in_its_direction(graph, probe) -> None:
    """A lateral /disturbance moves the torso in +y."""
    _sim(graph)
    probe.subscribe("/ground_truth/odom", Odometry, QOS)
    cmd = PdCommander(probe)
    wait_for(lambda: cmd.count >= 250, 30.0, "0.5 s of standing")
    y0 = probe.last("/ground_truth/odom").pose.pose.position.y
    pub = probe.node.create_publisher(WrenchStamped, "/disturbance", QOS)
    w = WrenchStamped()
    w.wrench.force.y = 3000.0
    pub.publish(w)
    n0 = cmd.count
    wait_for(lambda: cmd.count >= n0 + 200, 30.0, "0.4 s after the push")
    y1 = probe.last("/ground_truth/odom").pose.pose.position.y
    assert y1 - y0 > 0.01, (y0, y1)


def _trajectory(graph, probe, ticks: int) -> np.ndarray:
    probe.subscribe("/ground_truth/odom", Odometry, QOS)
    cmd = PdCommander(probe)
    wait_for(lambda: cmd.count >= ticks, 60.0, f"{ticks} ticks")
    cmd.enabled = False
    # The sim publishes a tick's ground truth after its /joint_states: the answer to the last
    # tick can come before that tick's ground truth has reached the probe (CI: 299 of 300).
    wait_for(lambda: len({_t(m) for m in probe.snapshot("/ground_truth/odom")}) >= ticks, 10.0,
             f"the ground truth of {ticks} ticks")
    odo = probe.snapshot("/ground_truth/odom")
    rows = {}
    for m in odo:
        p = m.pose.pose
        rows[_t(m)] = (p.position.x, p.position.y, p.position.z, p.orientation.x,
                       p.orientation.y, p.orientation.z, p.orientation.w)
    return np.array([rows[t] for t in sorted(rows)][:ticks])


def test_two_lockstep_runs_are_identical(graph, probe, tmp_path) -> None:
    """Two identical lockstep runs (each a fresh sim) give identical ground truth."""
    from harness import Graph, Probe, next_domain_id

    _sim(graph, spawn="crouch")
    a = _trajectory(graph, probe, 300)
    g2 = Graph(domain_id=next_domain_id(), log_dir=tmp_path / "second")
    (tmp_path / "second").mkdir()
    p2 = Probe(g2.domain_id)
    try:
        g2.start("scalf_sim", "sim", params={"spawn": "crouch", "command_timeout": 0.5})
        b = _trajectory(g2, p2, 300)
    finally:
        p2.close()
        problems = g2.stop()
    assert not problems, problems
    assert a.shape == b.shape == (300, 7)
    assert np.abs(a[:, 2].max() - a[:, 2].min()) > 1e-3, "the torso moved (crouch spawn)"
    assert np.array_equal(a, b)
